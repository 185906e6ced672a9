"""The robot-side guard that predicts its coupled servos (carote.teleop.ServoGuard) on MuJoCo."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from carote.errors import ConfigurationError
from carote.experiments.orbit_measures import LimitMonitor
from carote.sim import YoubotPlant, build_youbot_scene
from carote.teleop import ServoGuard, limit_command


@pytest.fixture(scope="module")
def plant() -> YoubotPlant:
    return YoubotPlant(build_youbot_scene(), control_dt=0.01)


def _guard(plant: YoubotPlant) -> ServoGuard:
    return ServoGuard(
        plant.robot,
        plant.control_dt,
        plant.physics_dt,
        plant.servo_bandwidth,
        (10.0,) * 5,
        effort_limits=plant.effort_limits,
    )


def _step_start(plant: YoubotPlant, guarded: bool, periods: int = 40) -> dict[str, Any]:
    """Joints 2-4 commanded from rest to full rate at once (the start of fig. 3.4)."""
    robot = plant.robot
    state = plant.reset(robot.home())
    guard = _guard(plant)
    command = np.zeros(robot.n_u)
    command[1:4] = (-1.571, 1.2, 1.571)
    worst_rate, worst_position = 0.0, 0.0
    for _ in range(periods):
        if guarded:
            u, _ = guard.limit(state.q, state.dq, command)
        else:
            u, _ = limit_command(
                robot,
                state.q,
                command,
                plant.control_dt,
                state.dq,
                plant.servo_bandwidth,
                (10.0,) * 5,
            )
        state = plant.step(u)
        trace = plant.last_period
        arm = slice(0, robot.n_a)
        worst_rate = max(
            worst_rate, float((np.abs(trace.dq[:, arm]) - robot.velocity_limit[arm]).max())
        )
        low = robot.position_lower[arm] - trace.q[:, arm]
        high = trace.q[:, arm] - robot.position_upper[arm]
        worst_position = max(worst_position, float(np.maximum(low, high).max()))
    return {"rate_excess": worst_rate, "position_excess": worst_position, "q": state.q}


def test_the_coupled_servos_pass_a_velocity_limit_unless_the_guard_predicts_them(
    plant: YoubotPlant,
) -> None:
    decoupled = _step_start(plant, guarded=False)
    predicted = _step_start(plant, guarded=True)
    assert decoupled["rate_excess"] > 0.1  # arm_joint_4 dragged past 1.571 rad/s by joints 2-3
    assert predicted["rate_excess"] <= 1e-3
    assert predicted["position_excess"] <= 1e-3
    # The guard does not freeze the arm: it travels within 10 % of the decoupled run.
    travel = np.abs(predicted["q"] - plant.robot.home())[:5].sum()
    assert travel > 0.9 * np.abs(decoupled["q"] - plant.robot.home())[:5].sum()


def test_the_servo_model_predicts_the_plant_within_two_mrad_per_second(plant: YoubotPlant) -> None:
    """With the reference held for one period and no motor saturated, the rates the guard's model
    ``dq_k = r + D^k (dq_0 - r)`` predicts match MuJoCo's at every physics step."""
    import mujoco

    robot = plant.robot
    guard = _guard(plant)
    rng = np.random.default_rng(5)
    for _ in range(4):
        q = robot.home().copy()
        q[:4] += rng.uniform(-0.2, 0.2, 4)
        plant.reset(q)
        rates = np.zeros(robot.n)
        rates[:5] = rng.uniform(-1.2, 1.2, 5)
        plant.data.qvel[plant._dof] = rates
        mujoco.mj_forward(plant.model, plant.data)
        u = np.concatenate([rates[:5] + rng.uniform(-0.1, 0.1, 5), np.zeros(3)])
        reference = robot.command_map(q) @ u
        from carote.dynamics import mass_matrix

        powers = guard._steps(mass_matrix(robot, q))
        predicted = reference[None] + powers @ (rates - reference)
        plant.step(u)
        assert np.abs(predicted - plant.last_period.dq).max() < 2e-3


def test_bad_parameters(plant: YoubotPlant) -> None:
    robot = plant.robot
    with pytest.raises(ConfigurationError, match="must divide control_dt"):
        ServoGuard(robot, 0.01, 0.003, 60.0)
    with pytest.raises(ConfigurationError, match=r"velocity_margin must lie in \[0, 0.5\)"):
        ServoGuard(robot, 0.01, 0.002, 60.0, velocity_margin=0.5)
    with pytest.raises(ConfigurationError, match="effort_limits must be positive"):
        ServoGuard(robot, 0.01, 0.002, 60.0, effort_limits=np.zeros(robot.n))
    with pytest.raises(ConfigurationError, match="ddq_max must be positive"):
        ServoGuard(robot, 0.01, 0.002, 60.0, ddq_max=(0.0,) * 5)


def test_a_zero_command_is_held_while_the_reference_brakes_the_coupled_servos(
    plant: YoubotPlant,
) -> None:
    """A stop (``u = 0``) stays a stop in the box; the servos' reference is what brakes."""
    robot = plant.robot
    guard = _guard(plant)
    rates = np.zeros(robot.n)
    rates[1:4] = (-1.0, 0.8, 1.0)
    reference, clipped = guard.limit(robot.home(), rates, np.zeros(robot.n_u))
    assert not clipped
    assert not guard.last_command.any()
    assert reference.any()  # the coupling is compensated, not a plain zero reference
    assert np.all(np.abs(reference) <= robot.velocity_limit + 1e-12)


def test_the_compiled_period_uses_the_servo_model_powers_bit_for_bit(plant: YoubotPlant) -> None:
    """The powers ``D^k`` that ``limit``'s compiled part builds are those of the NumPy model."""
    from carote.dynamics import mass_matrix

    robot = plant.robot
    guard = _guard(plant)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = robot.home().copy()
        q[:4] += rng.uniform(-0.3, 0.3, 4)
        rates = np.concatenate([rng.uniform(-1.0, 1.0, 5), rng.uniform(-0.2, 0.2, 3)])
        guard.limit(q, rates, rng.uniform(-1.0, 1.0, robot.n_u))
        expected = guard._steps(mass_matrix(robot, q))
        np.testing.assert_array_equal(guard._powers, expected)


def test_the_compiled_rigid_body_model_is_pinocchios(plant: YoubotPlant) -> None:
    """Step 5's own ``B(q)`` (composite bodies) and ``n(q, dq)`` (Newton-Euler) on the robot's
    tree match Pinocchio's at random states."""
    from carote.dynamics import mass_matrix, nonlinear_effects
    from carote.teleop import _servo_guard_kernel as kernel

    robot = plant.robot
    guard = _guard(plant)
    index, values = guard._chain_index, guard._chain_values
    joints = index.shape[0]
    kernel.guard_kernels()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = robot.home() + rng.uniform(-1.0, 1.0, robot.n)
        dq = rng.uniform(-2.0, 2.0, robot.n)
        rotations, origins = np.empty((joints, 3, 3)), np.empty((joints, 3))
        kernel._chain_poses(
            index, values, q, rotations, origins, np.empty((3, 3)), np.empty((4, 3))
        )
        subspaces, masses = np.empty((joints, 6)), np.empty(joints)
        moments, inertias = np.empty((joints, 3)), np.empty((joints, 3, 3))
        kernel._chain_bodies(
            index,
            values,
            rotations,
            origins,
            subspaces,
            masses,
            moments,
            inertias,
            np.empty((4, 3)),
        )
        bias = np.empty(robot.n)
        spatial = np.empty((3 * joints + 1, 6))
        kernel._chain_bias(
            index, subspaces, masses, moments, inertias, guard._gravity, dq, spatial, bias
        )
        inertia = np.empty((robot.n, robot.n))
        armature = guard._table[kernel.ROW_ARMATURE, : robot.n]
        kernel._chain_inertia(
            index, subspaces, masses, moments, inertias, armature, np.empty(6), inertia
        )
        np.testing.assert_allclose(inertia, mass_matrix(robot, q), atol=1e-12)
        np.testing.assert_allclose(bias, nonlinear_effects(robot, q, dq), atol=1e-12)


def test_the_predicted_friction_and_stop_forces_are_mujocos(plant: YoubotPlant) -> None:
    """Step 5's soft friction and joint-limit stops, solved at the plant's state before each
    physics step of an adversarial sequence, give MuJoCo's constraint forces (``qfrc_constraint``)
    within 1e-3 N m: reversals (where the friction pushes along the motion) and joints pressed
    past their limits included."""
    from carote.dynamics import mass_matrix, nonlinear_effects
    from carote.teleop import _servo_guard_kernel as kernel

    robot = plant.robot
    parts = kernel.guard_kernels()
    rng = np.random.default_rng(11)
    q = robot.home().copy()
    low, high = robot.position_lower[: robot.n_a], robot.position_upper[: robot.n_a]
    q[: robot.n_a] = low + rng.uniform(0.02, 0.98, robot.n_a) * (high - low)
    state = plant.reset(q)
    guard = _guard(plant)
    table, scalars = guard._table, guard._scalars
    predicted: list[npt.NDArray[np.float64]] = []
    measured: list[npt.NDArray[np.float64]] = []
    pressed = 0

    def before(data: Any) -> None:
        position, rates = data.qpos[plant._qpos], data.qvel[plant._dof]
        smooth = (
            data.ctrl[plant._actuators]
            - nonlinear_effects(robot, position, rates)
            - table[kernel.ROW_VISCOUS, : robot.n] * rates
        )
        forces = np.empty(robot.n)
        parts["_constraint_forces"](
            np.linalg.inv(mass_matrix(robot, position)),
            smooth,
            position,
            rates,
            table,
            scalars,
            robot.n_a,
            np.zeros(robot.n),
            np.empty((kernel._ROW_FIELDS, 2 * robot.n_a)),
            np.empty(2 * robot.n_a, dtype=np.int64),
            forces,
        )
        predicted.append(forces)

    def after(data: Any) -> None:
        measured.append(data.qfrc_constraint[plant._dof].copy())

    for u in _adversarial_commands(rng, robot, 150):
        reference, _ = guard.limit(state.q, state.dq, u)
        state = plant.step(reference, before_physics_step=before, after_physics_step=after)
        trace = plant.last_period
        pressed += int(
            np.any(trace.q[:, : robot.n_a] > high) or np.any(trace.q[:, : robot.n_a] < low)
        )
    assert pressed > 0  # some periods press a joint against its stop
    np.testing.assert_allclose(np.array(predicted), np.array(measured), atol=1e-3)


def _adversarial_commands(
    rng: np.random.Generator, robot: Any, periods: int
) -> Iterator[npt.NDArray[np.float64]]:
    """Commands meant to break the guard: bang-bang at the speed limits, full-speed reversals
    every period, every arm joint pushed toward one of its position limits, random speeds."""
    speed = np.asarray(robot.velocity_limit)
    n_a, n_u = robot.n_a, robot.n_u
    u = np.zeros(n_u)
    sent = 0
    while sent < periods:
        kind, length = int(rng.integers(4)), int(rng.integers(1, 40))
        for k in range(length):
            if kind == 0:  # each command switching between -v and +v at random
                flip = rng.random(n_u) < 0.3
                u = np.where(flip, rng.choice([-1.0, 1.0], n_u) * speed, u)
            elif kind == 1:  # a reversal at full speed every period
                u = -u if u.any() else rng.choice([-1.0, 1.0], n_u) * speed
            elif kind == 2 and k == 0:  # a push toward a limit, held
                u = np.concatenate(
                    [
                        rng.choice([-1.0, 1.0], n_a) * speed[:n_a],
                        rng.uniform(-1.0, 1.0, n_u - n_a) * speed[n_a:],
                    ]
                )
            elif kind == 3:
                u = rng.uniform(-1.0, 1.0, n_u) * speed
            yield u.copy()
            sent += 1


def _adversarial_run(plant: YoubotPlant, seed: int, periods: int) -> LimitMonitor:
    """One adversarial sequence through the guard into MuJoCo, from a random start inside the
    limits; the limits checked on the plant's state at every physics step."""
    robot = plant.robot
    rng = np.random.default_rng(seed)
    q = robot.home().copy()
    low, high = robot.position_lower[: robot.n_a], robot.position_upper[: robot.n_a]
    q[: robot.n_a] = low + rng.uniform(0.02, 0.98, robot.n_a) * (high - low)
    state = plant.reset(q)
    guard = _guard(plant)
    monitor = LimitMonitor(robot)
    for u in _adversarial_commands(rng, robot, periods):
        reference, _ = guard.limit(state.q, state.dq, u)
        state = plant.step(reference)
        monitor.check_period(plant.last_period)
    return monitor


#: Seeds of the adversarial sequences (all of 0-11, none left out).
_ADVERSARIAL_SEEDS = range(12)


def test_adversarial_commands_keep_the_plant_within_a_few_mrad_of_its_limits(
    plant: YoubotPlant,
) -> None:
    """Bang-bang, reversals and pushes toward the limits for 5 s each: the plant's own state.

    Without step 5 (the guard before issue 13's fix) the same sequences passed position limits by
    up to 16 mrad and velocity limits by up to 2.9 rad/s, on every seed; the strict bar is the
    test below.
    """
    monitors = [_adversarial_run(plant, seed, 500) for seed in _ADVERSARIAL_SEEDS]
    assert max(m.max_position_excess_rad for m in monitors) < 5e-3
    assert max(m.max_velocity_excess_radps for m in monitors) < 2e-2
    assert sum(m.position_violation_steps + m.velocity_violation_steps for m in monitors) < 150
    clean = sum(m.position_violation_steps + m.velocity_violation_steps == 0 for m in monitors)
    assert clean >= 8


def test_adversarial_commands_never_pass_a_limit(plant: YoubotPlant) -> None:
    """The bar of issue 13: 0 violation steps for any command sequence.

    With ``B(q)``, ``g(q)`` and ``C(q, dq_0)`` held fixed over the braking plan, the plan ending
    when its commands reached zero and the joints' friction left out of a saturated motor, seeds
    8, 10 and 11 passed ``arm_joint_4``'s limit by 1.9-3.1 mrad (59 steps).
    """
    for seed in _ADVERSARIAL_SEEDS:
        monitor = _adversarial_run(plant, seed, 500)
        assert monitor.position_violation_steps == 0, seed
        assert monitor.velocity_violation_steps == 0, seed


def test_the_check_passes_plans_clear_of_the_limits_and_cuts_the_others(
    plant: YoubotPlant,
) -> None:
    """Step 5 on one adversarial sequence: where it passes, the reference is steps 1-4's plan
    bit for bit; applying the plans alone (the guard before step 5) passes the limits, applying
    the checked references does not."""
    robot = plant.robot
    excess = {}
    for applied in ("plan", "checked"):
        rng = np.random.default_rng(0)
        q = robot.home().copy()
        low, high = robot.position_lower[: robot.n_a], robot.position_upper[: robot.n_a]
        q[: robot.n_a] = low + rng.uniform(0.02, 0.98, robot.n_a) * (high - low)
        state = plant.reset(q)
        guard = _guard(plant)
        monitor = LimitMonitor(robot)
        checks = []
        for u in _adversarial_commands(rng, robot, 300):
            reference, _ = guard.limit(state.q, state.dq, u)
            checks.append(guard.last_check)
            if guard.last_check == 0:
                np.testing.assert_array_equal(reference, guard.last_plan)
            state = plant.step(guard.last_plan if applied == "plan" else reference)
            monitor.check_period(plant.last_period)
        excess[applied] = (monitor.max_position_excess_rad, monitor.max_velocity_excess_radps)
        assert 0 in checks
        assert any(checks)
    assert max(excess["plan"]) > 5e-3
    assert max(excess["checked"]) < 1e-3
