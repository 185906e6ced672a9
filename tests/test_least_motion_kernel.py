"""The compiled least-motion QP against its NumPy reference and a general solver.

:func:`carote.teleop.least_motion.least_motion` (numba, one-sided Jacobi for the null space of
the free columns) and :func:`carote.teleop.least_motion.least_motion_reference` (NumPy, LAPACK's
SVD) run the same primal active set on a strictly convex QP, so they must reach the same unique
optimum: checked on random problems of the sizes the trade of scale for motion builds (up to a
dozen variables, a few equality rows), with locked variables, infinite bounds, rank-deficient
rows and no rows at all.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from carote.control.link_shapes import link_shapes
from carote.experiments.orbit import experiment_params, scenario_from_data, scripted_command
from carote.experiments.orbit_battery import random_orbit_scenario
from carote.experiments.scenario_schema import control_obstacles
from carote.robots import youbot
from carote.robots.youbot_description import LINK_SHAPES
from carote.teleop import OrbitController
from carote.teleop.least_motion import least_motion, least_motion_reference
from carote.teleop.stack_solver import StackSolver
from tests.qp_reference import slsqp_optimum


def _problem(
    rng: np.random.Generator, m: int, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A random QP: rows, a feasible start on some bounds, the box and a reference."""
    A = rng.normal(size=(m, n))
    if m >= 2 and rng.random() < 0.3:  # a repeated row: rank deficient, as parallel rows are
        A[1] = A[0]
    lower, upper = -rng.uniform(0.2, 1.0, n), rng.uniform(0.2, 1.0, n)
    if rng.random() < 0.3:
        lower[0] = upper[0] = 0.0  # a locked joint
    if rng.random() < 0.3:
        lower[-1], upper[-1] = -np.inf, np.inf  # a free residual variable
    start = rng.uniform(np.maximum(lower, -1.0), np.minimum(upper, 1.0))
    start[1:3] = np.where(np.isfinite(upper[1:3]), upper[1:3], start[1:3])  # on bounds, as SNS
    reference = rng.normal(scale=2.0, size=n)
    return A, start, lower, upper, reference


def _kinematic_chatter(index: int) -> None:
    """Battery 2026's run ``index`` with the controller alone on the kinematic plant."""
    scenario = scenario_from_data(random_orbit_scenario(2026, index), "s", "s")
    robot = youbot()
    params = dataclasses.replace(experiment_params(), collision_release_rate=0.0)
    controller = OrbitController(robot, params, links=link_shapes(LINK_SHAPES))
    obstacles = control_obstacles(scenario.obstacles)
    q = robot.home() if scenario.initial_q is None else np.asarray(scenario.initial_q)
    target = np.asarray(scenario.target, dtype=np.float64)
    for k in range(round(scenario.duration_s / 0.01)):
        command = scripted_command(scenario, k * 0.01)
        out = controller.step(q, command, target, 0.01, obstacles=obstacles)
        q = robot.integrate(q, out.u, 0.01)


@pytest.mark.parametrize("seed", range(4))
def test_compiled_matches_the_numpy_reference(seed: int) -> None:
    """Same optimum to rounding on 100 random problems, each feasible with the rows kept."""
    rng = np.random.default_rng(seed)
    for _ in range(100):
        m, n = int(rng.integers(0, 5)), int(rng.integers(3, 14))
        A, start, lower, upper, reference = _problem(rng, m, n)
        compiled = least_motion(A, start, lower, upper, reference)
        numpy = least_motion_reference(A, start, lower, upper, reference)
        np.testing.assert_allclose(compiled, numpy, rtol=0.0, atol=1e-9)
        assert np.all(compiled >= lower)
        assert np.all(compiled <= upper)
        np.testing.assert_allclose(A @ compiled, A @ start, atol=1e-9)


def test_compiled_reaches_the_optimum_of_a_general_solver() -> None:
    """No worse than SciPy's SLSQP on the same QP (the optimum is unique: strictly convex)."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        A, start, lower, upper, reference = _problem(rng, 3, 8)
        lower, upper = np.maximum(lower, -1.0), np.minimum(upper, 1.0)  # SLSQP wants finite
        y = least_motion(A, start, lower, upper, reference)
        assert (
            0.5 * np.sum((y - reference) ** 2)
            <= slsqp_optimum(A, start, lower, upper, reference) + 1e-7
        )


def test_an_iteration_cap_still_returns_a_feasible_point_no_farther() -> None:
    """Cut short after one iteration: feasible, rows kept, no farther than the start."""
    rng = np.random.default_rng(5)
    for _ in range(50):
        A, start, lower, upper, reference = _problem(rng, 2, 10)
        y = least_motion(A, start, lower, upper, reference, max_iterations=1)
        assert np.all(y >= lower)
        assert np.all(y <= upper)
        np.testing.assert_allclose(A @ y, A @ start, atol=1e-9)
        assert np.sum((y - reference) ** 2) <= np.sum((start - reference) ** 2) + 1e-12


@pytest.mark.parametrize("index", [30, 15])
def test_compiled_trade_matches_the_numpy_trade(index: int) -> None:
    """The whole trade, compiled, against :meth:`StackSolver.trade_scale_reference`.

    On the periods of battery 2026's runs 0030 (the sagittal level scaled near 0, a joint at
    its limit) and 0015 (five collision rows scaled, the floors of the rows checked), both
    recorded in the kinematic closed loop with the compiled trade.
    """
    calls: list[tuple[Any, ...]] = []
    original = StackSolver.trade_scale

    def record(self: StackSolver, *args: Any) -> Any:
        last = self._previous_dq  # the continuity term's memory at this call
        calls.append((self, None if last is None else last.copy(), *args))
        return original(self, *args)

    StackSolver.trade_scale = record  # type: ignore[method-assign]
    try:
        _kinematic_chatter(index)
    finally:
        StackSolver.trade_scale = original  # type: ignore[method-assign]
    assert len(calls) > 100
    for solver, last, *args in calls[::7]:
        solver._previous_dq = last
        compiled = solver.trade_scale(*args)
        numpy = solver.trade_scale_reference(*args)
        np.testing.assert_allclose(compiled.dq, numpy.dq, rtol=0.0, atol=1e-9)
        np.testing.assert_allclose(compiled.scales, numpy.scales, rtol=0.0, atol=1e-11)
        np.testing.assert_array_equal(compiled.saturated, numpy.saturated)
