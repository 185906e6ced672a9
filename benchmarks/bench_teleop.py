"""Orbit controller: one control step of the youBot with five obstacles (targets of issue 9)."""

from __future__ import annotations

import numpy as np

from carote.control import Box, Capsule, LinkShape, Obstacle, Sphere
from carote.experiments.orbit import experiment_params
from carote.robots import youbot
from carote.teleop import OrbitCommand, OrbitController, OrbitParams, ServoGuard
from harness import Case

robot = youbot()
links = [
    LinkShape("ee", Sphere(0.05)),
    LinkShape("arm_link_4", Capsule(0.04, 0.06), np.array([0.0, 0.0, 0.065])),
    LinkShape("arm_link_3", Capsule(0.04, 0.06), np.array([0.0, 0.0, 0.065])),
]
obstacles = [
    Obstacle(Sphere(0.08), np.array([0.75, 0.30, 0.30]), "ball"),
    Obstacle(Box((0.1, 0.1, 0.3)), np.array([0.9, -0.5, 0.3]), "box"),
    Obstacle(Sphere(0.1), np.array([0.3, 0.6, 0.5]), "lamp"),
    Obstacle(Capsule(0.05, 0.4), np.array([1.5, 0.4, 0.4]), "pole"),
    Obstacle(Box((0.3, 0.3, 0.02)), np.array([1.1, 0.0, 0.1]), "table"),
]
controller = OrbitController(robot, OrbitParams(locked_joints=("arm_joint_5",)), links=links)
target = np.array([1.1, 0.0, 0.30])
q = robot.home()
command = OrbitCommand(180.0, 0.0, 0.5)
for _ in range(50):  # settle on the orbit first
    q = robot.integrate(q, controller.step(q, command, target, 0.01, obstacles=obstacles).u, 0.01)

# The same scene with a ball moved inside the influence distance (0.15 m) of two links, so
# the collision rows and the active-set re-solves of eq. 3.5 are part of the step.
near_obstacles = [
    Obstacle(Sphere(0.05), np.array([0.60, 0.16, 0.32]), "ball"),
    Obstacle(Box((0.1, 0.1, 0.02)), np.array([0.55, 0.0, 0.12]), "shelf"),
    *obstacles[2:],
]
near_controller = OrbitController(robot, OrbitParams(locked_joints=("arm_joint_5",)), links=links)

CASES = [
    Case(
        "teleop: orbit controller step, 5 obstacles x 3 links",
        lambda: controller.step(q, command, target, 0.01, obstacles=obstacles),
        target_us=150.0,
    ),
    Case(
        "teleop: orbit controller step, 5 obstacles, 2 pairs within 0.15 m",
        lambda: near_controller.step(q, command, target, 0.01, obstacles=near_obstacles),
        target_us=400.0,
    ),
    Case(
        "teleop: orbit controller step, no obstacles",
        lambda: controller.step(q, command, target, 0.01),
    ),
]


split_controller = OrbitController(robot, experiment_params(), links=links)
CASES.insert(
    1,
    Case(
        "teleop: orbit step, experiment params (split task), 5 obstacles",
        lambda: split_controller.step(q, command, target, 0.01, obstacles=obstacles),
        target_us=200.0,
    ),
)


# The robot-side guard of every orbit run (issue 13): the servos' coupled response predicted
# from the rigid-body model, at a state where joints 2-4 move and the command steps.
guard = ServoGuard(
    robot,
    0.01,
    0.002,
    60.0,
    (10.0,) * 5,
    effort_limits=(9.5, 9.5, 6.0, 2.0, 1.0, 300.0, 300.0, 100.0),
)
guard_rates = np.array([0.1, -0.5, 0.4, 0.6, 0.0, 0.05, 0.0, 0.02])
guard_command = np.array([0.0, -1.5, 1.2, 1.5, 0.0, 0.1, 0.0, 0.1])
CASES.append(
    Case(
        "teleop: robot-side servo guard (ServoGuard.limit), one period, motors 2 and 4 saturating",
        lambda: guard.limit(q, guard_rates, guard_command),
    )
)
# A period of an orbit run without a saturated motor (most of them): the linear path alone.
guard_rates_free = np.array([0.05, -0.2, 0.2, 0.2, 0.0, 0.02, 0.0, 0.01])
guard_command_free = np.array([0.06, -0.25, 0.25, 0.25, 0.0, 0.03, 0.0, 0.01])
CASES.append(
    Case(
        "teleop: robot-side servo guard (ServoGuard.limit), one period, no motor saturating",
        lambda: guard.limit(q, guard_rates_free, guard_command_free),
    )
)


def _simulate_cyclic(seconds: float = 3.0) -> float:
    """The fig. 3.9a operator in MuJoCo, no rendering: controller, robot-side guard and 5
    physics steps per 10 ms, as in ``carote experiment orbit``."""
    from carote.experiments.orbit import load_scenario, scripted_command
    from carote.sim import YoubotPlant, build_youbot_scene

    scenario = load_scenario("fig3.9a")
    plant = YoubotPlant(build_youbot_scene(target_position=scenario.target), control_dt=0.01)
    orbit = OrbitController(plant.robot, experiment_params())
    servo = ServoGuard(
        plant.robot,
        0.01,
        plant.physics_dt,
        plant.servo_bandwidth,
        (10.0,) * 5,
        effort_limits=plant.effort_limits,
    )
    for k in range(round(seconds / 0.01)):
        state = plant.state()
        command = scripted_command(scenario, k * 0.01)
        u = orbit.step(state.q, command, state.target, 0.01).u
        plant.step(servo.limit(state.q, state.dq, u)[0])
    return seconds


def _real_time_note() -> str:
    import time

    from carote.experiments.orbit import load_scenario

    seconds = load_scenario("fig3.9a").duration_s
    started = time.perf_counter()
    simulated = _simulate_cyclic(seconds)
    elapsed = time.perf_counter() - started
    return (
        f"the {simulated:.0f} s cyclic task of fig. 3.9a simulated in {elapsed:.2f} s: "
        f"{simulated / elapsed:.1f}x real time"
    )


CASES.append(
    Case(
        "teleop: 3 s of the fig. 3.9a task in MuJoCo (closed loop, no rendering)",
        _simulate_cyclic,
        note=_real_time_note,
    )
)
