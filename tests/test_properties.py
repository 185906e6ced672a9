"""Invariants checked with hypothesis on random configurations and commands."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from carote.kinematics import frame_pose, jacobian
from carote.robots import youbot

from .conftest import get_robot

SEEDS = st.integers(min_value=0, max_value=2**32 - 1)
ROBOTS = st.sampled_from(
    ["youbot-holonomic", "youbot-unicycle", "ur5-holonomic", "tiago-unicycle", "kinova-unicycle"]
)
MOBILE_ROBOTS = ROBOTS
PROPERTY_SETTINGS = settings(max_examples=60, deadline=None)


@PROPERTY_SETTINGS
@given(name=ROBOTS, seed=SEEDS)
def test_null_space_projector_annihilates_the_task(name: str, seed: int) -> None:
    """For a redundant robot, J N = 0 with N = I - J^+ J (position and full tasks)."""
    robot = get_robot(name)
    rng = np.random.default_rng(seed)
    q = robot.random_configuration(rng)
    for rows in (slice(0, 3), slice(0, 6)):
        J = jacobian(robot, q, robot.ee_frame)[rows]
        if J.shape[0] >= J.shape[1]:
            continue
        N = np.eye(robot.n_u) - np.linalg.pinv(J) @ J
        assert np.abs(J @ N).max() < 1e-10
        assert np.abs(N @ N - N).max() < 1e-10


@PROPERTY_SETTINGS
@given(name=st.sampled_from(["youbot-unicycle", "tiago-unicycle", "kinova-unicycle"]), seed=SEEDS)
def test_unicycle_command_map_satisfies_pfaffian_constraint(name: str, seed: int) -> None:
    """A(q)^T G(q) = 0: every command respects the no-side-slip constraint (eq. 2.4)."""
    robot = get_robot(name)
    q = robot.random_configuration(np.random.default_rng(seed))
    A = robot.pfaffian(q)
    assert A.shape == (robot.n, 1)
    assert np.abs(A.T @ robot.command_map(q)).max() < 1e-15
    assert np.linalg.norm(A) > 0.99


@PROPERTY_SETTINGS
@given(name=MOBILE_ROBOTS, seed=SEEDS, dt=st.floats(min_value=1e-3, max_value=2.0))
def test_integrate_composes(name: str, seed: int, dt: float) -> None:
    """Two half steps of a constant command equal one full step."""
    robot = get_robot(name)
    rng = np.random.default_rng(seed)
    q = robot.random_configuration(rng)
    u = rng.normal(size=robot.n_u) * 2.0
    once = robot.integrate(q, u, dt)
    twice = robot.integrate(robot.integrate(q, u, dt / 2), u, dt / 2)
    np.testing.assert_allclose(twice, once, atol=1e-12)


@PROPERTY_SETTINGS
@given(name=MOBILE_ROBOTS, seed=SEEDS, omega=st.floats(min_value=-1e-6, max_value=1e-6))
def test_integrate_is_smooth_through_zero_turn_rate(name: str, seed: int, omega: float) -> None:
    """Near-zero yaw rates (series branch) agree with straight-line motion to O(omega)."""
    robot = get_robot(name)
    rng = np.random.default_rng(seed)
    q = robot.random_configuration(rng)
    u = rng.normal(size=robot.n_u)
    u[-1] = omega
    straight = u.copy()
    straight[-1] = 0.0
    moved = robot.integrate(q, u, 1.0)
    reference = robot.integrate(q, straight, 1.0)
    assert np.abs(moved - reference).max() <= 2.0 * abs(omega) * (1.0 + np.abs(u).max()) + 1e-15


@PROPERTY_SETTINGS
@given(
    seed=SEEDS,
    shift=st.tuples(st.floats(min_value=-50, max_value=50), st.floats(min_value=-50, max_value=50)),
)
def test_youbot_kinematics_invariant_to_base_translation(
    seed: int, shift: tuple[float, float]
) -> None:
    """Translating the base moves every frame by the same amount and leaves J unchanged."""
    robot = youbot()
    rng = np.random.default_rng(seed)
    q = robot.random_configuration(rng)
    moved = q.copy()
    moved[robot.n_a : robot.n_a + 2] += shift
    offset = np.array([shift[0], shift[1], 0.0])
    for frame in ("ee", "arm_link_3", "base_link"):
        before, after = frame_pose(robot, q, frame), frame_pose(robot, moved, frame)
        np.testing.assert_allclose(after[:3, :3], before[:3, :3], atol=1e-12)
        np.testing.assert_allclose(after[:3, 3], before[:3, 3] + offset, atol=1e-10)
        np.testing.assert_allclose(
            jacobian(robot, moved, frame), jacobian(robot, q, frame), atol=1e-10
        )


@PROPERTY_SETTINGS
@given(name=ROBOTS, seed=SEEDS)
def test_random_configurations_lie_within_limits(name: str, seed: int) -> None:
    robot = get_robot(name)
    q = robot.random_configuration(np.random.default_rng(seed))
    assert robot.within_limits(q)
    assert np.all(q >= robot.position_lower)
    assert np.all(q <= robot.position_upper)
