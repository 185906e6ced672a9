"""The robot-side guard that predicts its coupled servos (carote.teleop.ServoGuard) on MuJoCo."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from carote.errors import ConfigurationError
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
