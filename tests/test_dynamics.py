"""Rigid-body dynamics wrappers: consistency between RNEA, CRBA, ABA and energy."""

from __future__ import annotations

import numpy as np

from carote.dynamics import (
    forward_dynamics,
    gravity,
    inverse_dynamics,
    mass_matrix,
    nonlinear_effects,
)
from carote.kinematics import coordinate_jacobian, frame_bias_acceleration
from carote.robots import MobileManipulator


def test_dynamics_are_consistent(robot: MobileManipulator, rng: np.random.Generator) -> None:
    for _ in range(5):
        q = robot.random_configuration(rng)
        dq, ddq = rng.normal(size=robot.n), rng.normal(size=robot.n)
        B = mass_matrix(robot, q)
        np.testing.assert_allclose(B, B.T, atol=1e-12)
        assert np.linalg.eigvalsh(B)[0] > 0.0
        tau = inverse_dynamics(robot, q, dq, ddq)
        np.testing.assert_allclose(tau, B @ ddq + nonlinear_effects(robot, q, dq), atol=1e-9)
        np.testing.assert_allclose(forward_dynamics(robot, q, dq, tau), ddq, atol=1e-8)
        np.testing.assert_allclose(
            nonlinear_effects(robot, q, np.zeros(robot.n)), gravity(robot, q)
        )


def test_gravity_is_the_gradient_of_potential_energy(
    robot: MobileManipulator, rng: np.random.Generator
) -> None:
    import pinocchio as pin

    def potential(q: np.ndarray) -> float:
        return float(
            pin.computePotentialEnergy(
                robot.pinocchio_model, robot.pinocchio_data, robot.to_pinocchio(q)
            )
        )

    q = robot.random_configuration(rng)
    numeric = np.array(
        [(potential(q + 1e-6 * e) - potential(q - 1e-6 * e)) / 2e-6 for e in np.eye(robot.n)]
    )
    np.testing.assert_allclose(gravity(robot, q), numeric, atol=1e-6)


def test_bias_acceleration_matches_finite_differences(
    robot: MobileManipulator, rng: np.random.Generator
) -> None:
    """d/dt (J(q) dq) at constant dq equals frame_bias_acceleration (used by eq. 2.54)."""
    for _ in range(5):
        q = robot.random_configuration(rng)
        dq = rng.normal(size=robot.n)
        h = 1e-6
        numeric = (
            coordinate_jacobian(robot, q + h * dq, robot.ee_frame) @ dq
            - coordinate_jacobian(robot, q - h * dq, robot.ee_frame) @ dq
        ) / (2 * h)
        np.testing.assert_allclose(
            frame_bias_acceleration(robot, q, dq, robot.ee_frame), numeric, atol=1e-6
        )
