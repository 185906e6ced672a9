"""Manipulability measures and ellipsoids: definitions, duality and behaviour at singularities."""

from __future__ import annotations

import numpy as np
import pytest

from carote.kinematics import (
    command_gradient,
    evaluate_manipulability,
    inverse_condition,
    jacobian,
    manipulability,
    manipulability_ellipsoid,
    manipulability_gradient,
)
from carote.robots import MobileManipulator, youbot
from carote.robots.youbot_description import CANDLE


def test_w_is_the_root_of_det_j_jt(robot: MobileManipulator, rng: np.random.Generator) -> None:
    for rows, index in (("position", slice(0, 3)), ("orientation", slice(3, 6))):
        q = robot.random_configuration(rng)
        J = jacobian(robot, q, robot.ee_frame)[index]
        expected = np.sqrt(max(np.linalg.det(J @ J.T), 0.0))
        assert manipulability(robot, q, robot.ee_frame, rows) == pytest.approx(expected, rel=1e-9)


def test_ellipsoid_axes_and_duality(robot: MobileManipulator, rng: np.random.Generator) -> None:
    q = robot.random_configuration(rng)
    ellipsoid = manipulability_ellipsoid(robot, q, robot.ee_frame, "position")
    U, sigma = ellipsoid.axes, ellipsoid.velocity_lengths
    np.testing.assert_allclose(U.T @ U, np.eye(3), atol=1e-12)
    J = jacobian(robot, q, robot.ee_frame)[:3]
    np.testing.assert_allclose(U @ np.diag(sigma**2) @ U.T, J @ J.T, atol=1e-12)
    assert np.all(np.diff(sigma) <= 0)
    np.testing.assert_allclose(ellipsoid.force_lengths * sigma, 1.0, rtol=1e-12)
    assert np.prod(sigma) == pytest.approx(manipulability(robot, q, robot.ee_frame), rel=1e-9)
    # The velocity ellipsoid's boundary: unit joint-rate commands J^+ r map onto it (eq. 2.28).
    direction = U[:, 0] * sigma[0]
    assert np.linalg.norm(np.linalg.pinv(J) @ direction) == pytest.approx(1.0, rel=1e-9)


def test_inverse_condition(robot: MobileManipulator, rng: np.random.Generator) -> None:
    q = robot.random_configuration(rng)
    sigma = np.linalg.svd(jacobian(robot, q, robot.ee_frame)[:3], compute_uv=False)
    value = inverse_condition(robot, q, robot.ee_frame, "position")
    assert 0.0 < value <= 1.0
    assert value == pytest.approx((sigma[-1] / sigma[0]) ** 2, rel=1e-12)


def test_more_rows_than_commands_has_zero_manipulability() -> None:
    robot = youbot("fixed")  # 5 joints cannot move all 6 pose directions
    q = robot.home()
    assert manipulability(robot, q, "ee", "full") == 0.0
    assert inverse_condition(robot, q, "ee", "full") == 0.0
    assert np.abs(manipulability_gradient(robot, q, "ee", "full")).max() < 1e-12
    assert np.isinf(manipulability_ellipsoid(robot, q, "ee", "full").force_lengths[-1])


def test_gradient_at_a_singularity_is_finite_and_exact() -> None:
    """At the candle pose joints 1 and 5 are aligned: the orientation task is singular (w = 0),
    yet dH0/dq is defined and exact through the adjugate, where det(A) A^-1 is not."""
    robot = youbot("fixed")
    q = np.array(CANDLE)
    rows = "orientation"
    evaluation = evaluate_manipulability(robot, q, "ee", rows)
    assert evaluation.w == pytest.approx(0.0, abs=1e-12)
    assert np.all(np.isfinite(evaluation.gradient))
    step = 1e-6
    numeric = np.array(
        [
            (
                manipulability(robot, q + step * e, "ee", rows) ** 2
                - manipulability(robot, q - step * e, "ee", rows) ** 2
            )
            / (2 * step)
            for e in np.eye(robot.n)
        ]
    )
    np.testing.assert_allclose(evaluation.gradient, numeric, atol=1e-8)


def test_gradient_ascent_raises_manipulability(robot: MobileManipulator) -> None:
    """A small step along the command-space gradient increases H0 (first-order claim)."""
    q = (
        robot.home()
        if robot.name == "youbot"
        else robot.random_configuration(np.random.default_rng(11))
    )
    evaluation = evaluate_manipulability(robot, q, robot.ee_frame)
    u = command_gradient(robot, q, evaluation.gradient)
    if np.linalg.norm(u) < 1e-9:
        pytest.skip("configuration already at a stationary point of H0")
    dt = 1e-4 / np.linalg.norm(u)
    after = evaluate_manipulability(robot, robot.integrate(q, u, dt), robot.ee_frame)
    assert after.h0 > evaluation.h0
    assert after.h0 - evaluation.h0 == pytest.approx(dt * float(u @ u), rel=1e-2)
