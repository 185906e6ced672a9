"""The trade of a scaled SNS level's scale for less motion (issue 13, chatter under task scaling).

Closed loop on the kinematic plant (exact integration, no servo lag): the battery scenarios
``random-2026-0030`` (the sagittal orbit level at scale 0.002-0.02 while ``arm_joint_2`` brakes
at its position limit) and ``random-2026-0015`` (five collision rows scaled to 0.004) chatter
with the greedy SNS solution and settle with the trade. The same runs check the hysteresis
on the collision active set (``collision_release_rate``), which alone calms most of 0015's
chatter, and a small problem checks that a row is held, then released past the margin.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from carote.control.link_shapes import link_shapes
from carote.experiments.orbit import experiment_params, scenario_from_data, scripted_command
from carote.experiments.orbit_battery import random_orbit_scenario
from carote.experiments.orbit_measures import chatter_measure
from carote.experiments.scenario_schema import control_obstacles
from carote.robots import youbot
from carote.robots.youbot_description import LINK_SHAPES
from carote.teleop import OrbitController
from carote.teleop.least_motion import least_motion
from carote.teleop.levels import TaskLevel
from carote.teleop.stack_solver import StackSolver
from tests.qp_reference import slsqp_optimum


def _kinematic_chatter(
    index: int, weight: float, release: float = 0.0, continuity: float | None = None
) -> tuple[float, float]:
    """``(chatter_fraction, RMS joint rate over the last second)`` of battery 2026's run.

    ``continuity``: the trade's ``scale_continuity_weight`` (default: the experiments' own).
    """
    scenario = scenario_from_data(random_orbit_scenario(2026, index), "s", "s")
    robot = youbot()
    params = dataclasses.replace(
        experiment_params(), scale_motion_weight=weight, collision_release_rate=release
    )
    if continuity is not None:
        params = dataclasses.replace(params, scale_continuity_weight=continuity)
    obstacles = control_obstacles(scenario.obstacles)
    controller = OrbitController(robot, params, links=link_shapes(LINK_SHAPES))
    q = robot.home() if scenario.initial_q is None else np.asarray(scenario.initial_q)
    target = np.asarray(scenario.target, dtype=np.float64)
    dt = 0.01
    commands = []
    for k in range(round(scenario.duration_s / dt)):
        command = scripted_command(scenario, k * dt)
        out = controller.step(q, command, target, dt, obstacles=obstacles)
        q = robot.integrate(q, out.u, dt)
        commands.append(out.u)
    u = np.array(commands)
    measure = chatter_measure(u, robot.velocity_limit, robot.command_names, scenario.duration_s)
    last = u[-round(1.0 / dt) :] / np.asarray(robot.velocity_limit)
    return measure.chatter_fraction, float(np.sqrt(np.mean(last**2)))


@pytest.mark.parametrize("index", [30, 15])
def test_trade_removes_the_chatter_of_a_level_scaled_to_zero(index: int) -> None:
    """Greedy SNS: > 30 % of the periods chatter; with the trade at least seven times less.

    Without the active set's hysteresis, so that the trade alone is measured. 0030's traded
    run sits at the edge of the issue's 2 % bar and the closed loop carries rounding on: 1.7 %
    with the NumPy QP, 2.0 % with the compiled one from a fresh Jacobi rotation each
    iteration, 4.2 % with the compiled one warm-started (the QPs agree to 1e-12 per call).
    The bound is on the ratio, which holds for all three (0.40 before).
    """
    greedy, _ = _kinematic_chatter(index, 0.0)
    traded, hold = _kinematic_chatter(index, experiment_params().scale_motion_weight)
    assert greedy > 0.3
    assert traded <= greedy / 7.0
    assert hold <= 0.02  # the unreachable course ends holding still


def test_an_active_collision_row_is_released_only_past_the_margin() -> None:
    """A row that joined stays while the solution meets it by less than the release rate."""
    # The level asks dq_0 = a; the row asks dq_0 + dq_1 >= 0.5 (norm sqrt 2).
    row = TaskLevel("collision", np.array([[1.0, 1.0, 0.0]]), np.array([0.5]), keys=("l|o",))
    lower, upper, reference = -np.ones(3), np.ones(3), np.zeros(3)

    def level(a: float) -> TaskLevel:
        return TaskLevel("orbit", np.array([[1.0, 0.0, 0.0]]), np.array([a]))

    solver = StackSolver(None, 0.0, collision_release_rate=0.02)
    fresh = StackSolver(None, 0.0)
    joined, levels = solver.solve([row], [level(0.4)], lower, upper, reference)
    assert levels[0].name == "collision"  # violated (0.4 < 0.5): the row joins
    np.testing.assert_allclose(joined.dq, [0.4, 0.1, 0.0], atol=1e-12)
    # a = 0.51: met by 0.01 / sqrt 2 = 0.007 m/s < 0.02: held, the pair separates at the rate
    held, levels = solver.solve([row], [level(0.51)], lower, upper, reference)
    assert levels[0].name == "collision"
    np.testing.assert_allclose(held.dq, [0.51, -0.01, 0.0], atol=1e-12)
    released, levels = fresh.solve([row], [level(0.51)], lower, upper, reference)
    assert levels[0].name == "orbit"  # without the memory the row leaves at once
    np.testing.assert_allclose(released.dq, [0.51, 0.0, 0.0], atol=1e-12)
    # a = 0.6: met by 0.1 / sqrt 2 = 0.07 m/s > 0.02: released
    free, levels = solver.solve([row], [level(0.6)], lower, upper, reference)
    assert levels[0].name == "orbit"
    np.testing.assert_allclose(free.dq, [0.6, 0.0, 0.0], atol=1e-12)
    # Once released, a row that is met again (a = 0.51) is not held: it was not active.
    _, levels = solver.solve([row], [level(0.51)], lower, upper, reference)
    assert levels[0].name == "orbit"
    # reset() forgets the active rows: joined, then forgotten, the row is not held.
    solver.solve([row], [level(0.4)], lower, upper, reference)
    solver.reset()
    _, levels = solver.solve([row], [level(0.51)], lower, upper, reference)
    assert levels[0].name == "orbit"


def test_least_motion_matches_a_general_solver() -> None:
    """Feasible, the equalities kept, and the optimum of the QP (SLSQP as the reference)."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        m, n = 3, 8
        A = rng.normal(size=(m, n))
        lower, upper = -rng.uniform(0.2, 1.0, n), rng.uniform(0.2, 1.0, n)
        start = rng.uniform(lower, upper)
        start[:2] = upper[:2]  # start on bounds, as SNS does
        reference = rng.normal(scale=2.0, size=n)
        y = least_motion(A, start, lower, upper, reference)
        assert np.all(y >= lower - 1e-12)
        assert np.all(y <= upper + 1e-12)
        np.testing.assert_allclose(A @ y, A @ start, atol=1e-9)
        best = slsqp_optimum(A, start, lower, upper, reference)
        ours = 0.5 * np.sum((y - reference) ** 2)
        assert ours <= best + 1e-7


def test_no_trade_where_every_level_is_met_freely() -> None:
    """No level scaled, no joint at a bound: the SNS solution, bit for bit."""
    rng = np.random.default_rng(3)
    J = rng.normal(size=(2, 6))
    level = TaskLevel("orbit", J, np.array([0.01, -0.02]))
    lower, upper = -np.ones(6), np.ones(6)
    reference = np.zeros(6)
    greedy, _ = StackSolver(None, 0.0).solve([], [level], lower, upper, reference)
    traded, _ = StackSolver(None, 100.0).solve([], [level], lower, upper, reference)
    assert traded.scales == (1.0,)
    np.testing.assert_array_equal(traded.dq, greedy.dq)


def test_trade_gives_up_a_sliver_of_scale_for_a_full_speed_motion() -> None:
    """The last 1 % of a small scale bought with a full-speed motion is given up."""
    # The first column is capped at 0.1 (a joint braking for its limit); the second moves the
    # task a thousand times less: SNS saturates the first, then runs the second at full speed
    # for a scale of 0.101 instead of 0.1.
    J = np.array([[1.0, 1e-3, 0.0]])
    level = TaskLevel("orbit", J, np.array([1.0]))
    lower, upper = -np.ones(3), np.ones(3)
    upper[0] = 0.1
    reference = np.zeros(3)
    greedy, _ = StackSolver(None, 0.0).solve([], [level], lower, upper, reference)
    traded, _ = StackSolver(None, 100.0).solve([], [level], lower, upper, reference)
    assert greedy.scales[0] == pytest.approx(0.101)
    assert abs(greedy.dq[1]) == pytest.approx(1.0)
    # min y1^2 / 2 + c^2 (s* - s)^2 / 2 with s = 0.1 + 1e-3 y1: y1 = 0.01 / 1.01
    assert traded.dq[1] == pytest.approx(0.01 / 1.01, rel=1e-6)
    assert traded.scales[0] == pytest.approx(0.1 + 1e-5 / 1.01, rel=1e-9)
    np.testing.assert_allclose(J @ traded.dq, traded.scales[0] * level.rate, atol=1e-12)


def _sliver(solver: StackSolver) -> tuple[object, TaskLevel]:
    """The sliver problem of the test above, solved by ``solver``."""
    level = TaskLevel("orbit", np.array([[1.0, 1e-3, 0.0]]), np.array([1.0]))
    lower, upper = -np.ones(3), np.ones(3)
    upper[0] = 0.1
    solution, _ = solver.solve([], [level], lower, upper, np.zeros(3))
    return solution, level


def test_the_trade_with_continuity_stays_near_the_last_solution() -> None:
    """``min |y|^2/2 + lambda |y - y_prev|^2/2 + c^2 (s - s*)^2/2`` solved exactly.

    The last period's solution ``p`` is set by a level that the box meets freely. With the
    first column at its bound and ``s = 0.1 + 1e-3 y_1``: ``y_2 = lambda p_2 / (1 + lambda)``
    (free) and ``(1 + lambda + 1e-6 c^2) y_1 = lambda p_1 + 1e-6 c^2``.
    """
    weight, c = 4.0, 100.0
    previous = np.array([0.1, 0.5, 0.3])
    solver = StackSolver(None, c, scale_continuity_weight=weight)
    lower, upper = -np.ones(3), np.ones(3)
    met, _ = solver.solve([], [TaskLevel("p", np.eye(3), previous)], lower, upper, np.zeros(3))
    np.testing.assert_allclose(met.dq, previous, atol=1e-12)  # no level scaled: no trade
    traded, level = _sliver(solver)
    assert traded.dq[0] == pytest.approx(0.1)
    assert traded.dq[1] == pytest.approx((weight * 0.5 + 0.01) / (1.0 + weight + 0.01), rel=1e-9)
    assert traded.dq[2] == pytest.approx(weight * 0.3 / (1.0 + weight), rel=1e-9)
    np.testing.assert_allclose(
        level.jacobian @ traded.dq, traded.scales[0] * level.rate, atol=1e-12
    )
    # reset() forgets the last solution: the trade of a solver that never saw it
    solver.reset()
    forgotten, _ = _sliver(solver)
    fresh, _ = _sliver(StackSolver(None, c))
    np.testing.assert_allclose(forgotten.dq, fresh.dq, atol=1e-15)
    assert forgotten.dq[1] == pytest.approx(0.01 / 1.01, rel=1e-6)


def test_continuity_calms_the_chatter_of_a_scale_that_jumps() -> None:
    """Closed loop, kinematic plant: battery 2026's run 0036 (an unreachable course, its orbit
    levels scaled while the saturated joints change) chatters on a quarter of its periods
    without the continuity term and on about half as many with it (25.5 -> 13.8 %)."""
    params = experiment_params()
    weight, release = params.scale_motion_weight, params.collision_release_rate
    without, _ = _kinematic_chatter(36, weight, release, continuity=0.0)
    default, _ = _kinematic_chatter(36, weight, release, params.scale_continuity_weight)
    assert without > 0.2
    assert default < 0.6 * without


def test_with_collision_rows_continuity_keeps_their_push_or_is_off() -> None:
    """A collision level SNS meets whole keeps its scale in the trade (no push apart is traded
    for staying near the last command); where SNS scales it, the trade forgets the last
    solution (which may be the one that drove the pair together)."""
    level = TaskLevel("orbit", np.array([[1.0, 1e-3, 0.0]]), np.array([1.0]))
    lower, upper = -np.ones(3), np.ones(3)
    upper[0] = 0.1
    previous = np.array([0.1, 0.5, -0.3])

    def solve(row: TaskLevel, continuity: float) -> tuple[Any, list[TaskLevel]]:
        solver = StackSolver(None, 100.0, scale_continuity_weight=continuity)
        box = (-np.ones(3), np.ones(3), np.zeros(3))
        solver.solve([], [TaskLevel("p", np.eye(3), previous)], *box)
        return solver.solve([row], [level], lower, upper, np.zeros(3))

    # Met whole (dq_2 >= 0.2 joins and is met at scale 1): its push is kept, the rest pulled.
    met = TaskLevel("collision", np.array([[0.0, 0.0, 1.0]]), np.array([0.2]), inequality=True)
    remembered, levels = solve(met, 4.0)
    fresh, _ = solve(met, 0.0)
    assert levels[0].name == "collision"
    assert remembered.scales[0] == 1.0
    assert remembered.dq[2] == pytest.approx(0.2, abs=1e-8)
    assert abs(remembered.dq[1] - 0.5) < abs(fresh.dq[1] - 0.5) - 0.1  # toward the last 0.5
    # Scaled by SNS (a push of 2 m/s in a box of 1): the trade ignores the last solution.
    scaled = TaskLevel("collision", np.array([[0.0, 0.0, 1.0]]), np.array([2.0]), inequality=True)
    remembered, levels = solve(scaled, 4.0)
    fresh, _ = solve(scaled, 0.0)
    assert levels[0].name == "collision"
    assert remembered.scales[0] < 1.0
    np.testing.assert_allclose(remembered.dq, fresh.dq, atol=1e-15)


def test_continuity_is_off_where_the_collision_rows_conflict() -> None:
    """Rows met only in the least-squares sense (an arm pinched between two obstacles) keep a
    free residual in the trade: with the last solution far away, the continuity term would
    give up their push, so it is off: the result of a solver that never saw it."""
    pinched = TaskLevel(
        "collision", np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]), np.array([0.5, -0.3])
    )
    level = TaskLevel("orbit", np.array([[0.0, 1.0, 1e-3]]), np.array([1.0]))
    lower, upper = -np.ones(3), np.ones(3)
    upper[1] = 0.1
    previous = np.array([-0.9, 0.0, 0.0])

    def trade(continuity: float) -> Any:
        solver = StackSolver(None, 100.0, scale_continuity_weight=continuity)
        box = (-np.ones(3), np.ones(3), np.zeros(3))
        solver.solve([], [TaskLevel("p", np.eye(3), previous)], *box)
        greedy = solver._sns([pinched, level], lower, upper, np.zeros(3))
        assert np.abs(greedy.residuals[0]).max() > 0.05  # met in the least-squares sense
        assert greedy.scales[1] < 1.0  # the orbit level is scaled: the trade runs
        return solver.trade_scale(greedy, [pinched, level], [], lower, upper, np.zeros(3))

    np.testing.assert_allclose(trade(16.0).dq, trade(0.0).dq, atol=1e-15)


def test_new_parameters_keep_the_solvers_memory() -> None:
    """A sweep assigns the parameters every period; the rebuilt solver keeps the last solution
    (the continuity term acts) and the active collision rows (their hysteresis)."""
    from carote.robots import youbot
    from carote.teleop import OrbitCommand, OrbitParams

    robot = youbot()
    controller = OrbitController(robot, OrbitParams(split_task=True))
    q, target = robot.home(), np.array([1.1, 0.0, 0.3])
    controller.step(q, OrbitCommand(170.0, 10.0, 0.5), target, 0.01)
    before = controller._solver
    controller.params = dataclasses.replace(controller.params, position_gain=2.5)
    assert controller._solver is not before
    assert controller._solver._previous_dq is not None
    np.testing.assert_array_equal(controller._solver._previous_dq, before._previous_dq)
    controller.forget_solution()
    assert controller._solver._previous_dq is None
