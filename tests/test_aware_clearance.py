"""The clearance self-motion (issue 15, recovery): manipulability plus clearance potentials.

The term is eq. 2.69 over the commands; with the gain at 0 the controller is today's, bit for
bit (a kinematic closed loop); a mapped contact switches the aware controller's self-motion to
the combination.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from carote.aware import ContactAwareController, ContactAwareParams, ContactEvent
from carote.control import Obstacle, Sphere, clearances
from carote.control.link_shapes import link_shapes
from carote.experiments.carote_run import AWARE_LINK_SHAPES, CONTROL_DT
from carote.experiments.orbit import experiment_params, load_scenario, scripted_command
from carote.kinematics import KinematicState, frame_pose
from carote.robots import youbot
from carote.teleop import OrbitController, OrbitParams, orbit_position
from carote.teleop.levels import OrbitPeriod
from carote.teleop.self_motion import ClearanceMotion

#: The orbit of the unseen-pillar scenario, held at its first waypoint.
HOLD = """
[operator]
waypoints = [[180.0, 0.0, 0.5, 10.0]]
"""


#: The links whose clearance the null space can change (the wrist and the end effector are tied
#: to the held camera).
MOVABLE = ("arm_link_2", "arm_link_3")


def _loop(
    params: OrbitParams, obstacle: Obstacle, steps: int
) -> tuple[list[float], list[float], list[np.ndarray]]:
    """Clearance from ``obstacle``, tip error and commands over a kinematic closed loop."""
    robot = youbot()
    links = link_shapes(AWARE_LINK_SHAPES)
    scenario = load_scenario(HOLD, "hold")
    target = np.asarray(scenario.target, dtype=np.float64)
    controller = OrbitController(robot, params, links=links)
    q = _converged(robot)
    distance, tip, commands = [], [], []
    for k in range(steps):
        command = scripted_command(scenario, k * CONTROL_DT)
        u = controller.step(q, command, target, CONTROL_DT, obstacles=[obstacle]).u
        q = robot.integrate(q, u, CONTROL_DT)
        commands.append(u)
        pairs = clearances(robot, q, links, [obstacle])
        distance.append(min(c.distance for c in pairs if c.link in MOVABLE))
        pose = frame_pose(robot, q, robot.ee_frame)
        tip.append(float(np.linalg.norm(orbit_position(target, command) - pose[:3, 3])))
    return distance, tip, commands


def _converged(robot: object) -> np.ndarray:
    """The configuration after 3 s of the held orbit without obstacles (kinematic loop)."""
    from carote.robots import MobileManipulator

    assert isinstance(robot, MobileManipulator)
    scenario = load_scenario(HOLD, "hold")
    target = np.asarray(scenario.target, dtype=np.float64)
    controller = OrbitController(robot, experiment_params())
    q = robot.home()
    for k in range(300):
        command = scripted_command(scenario, k * CONTROL_DT)
        q = robot.integrate(q, controller.step(q, command, target, CONTROL_DT).u, CONTROL_DT)
    return np.asarray(q)


def _obstacle_beside_the_forearm(gap_m: float) -> Obstacle:
    """A 2 cm sphere ``gap_m`` [m] above the forearm's capsule (in the arm's plane)."""
    robot = youbot()
    q = _converged(robot)
    pose = frame_pose(robot, q, "arm_link_3")
    middle = pose[:3, :3] @ np.array([0.0, 0.0, 0.065]) + pose[:3, 3]
    radius = 0.02
    centre = middle + np.array([0.0, 0.04 + gap_m + radius, 0.0])  # the capsule radius 0.04
    return Obstacle(Sphere(radius), centre, "beside")


def _params(clearance_gain: float) -> OrbitParams:
    # The collision level (eq. 3.5) reaches only 1 cm, so what moves the arm is the self-motion.
    return replace(
        experiment_params(),
        collision_influence_m=0.01,
        collision_band_m=0.0,
        clearance_gain=clearance_gain,
        clearance_influence_m=0.08,
    )


def _period(q: np.ndarray, obstacles: list[Obstacle]) -> OrbitPeriod:
    """A period with what :class:`ClearanceMotion` reads (the state and the obstacles)."""
    robot = youbot()
    state = KinematicState(robot, q)
    nothing: Any = None
    return OrbitPeriod(
        state, np.zeros(3), nothing, CONTROL_DT, 0.0, nothing, nothing, nothing, obstacles
    )


def test_the_clearance_motion_is_the_repulsive_field_over_the_commands() -> None:
    """eq. 2.69 per pair within ``d0``, summed; its distance rate is positive; bounded."""
    robot = youbot()
    q = _converged(robot)
    links = link_shapes(AWARE_LINK_SHAPES)
    obstacle = _obstacle_beside_the_forearm(0.03)
    params = _params(1e-6)
    params = replace(params, clearance_max_speed_fraction=10.0)  # the bound out of the way
    motion = ClearanceMotion(params, links).reference(_period(q, [obstacle]))
    assert motion is not None
    pairs = [c for c in clearances(robot, q, links, [obstacle]) if c.distance < 0.08]
    d0, k = 0.08, 1e-6
    expected = sum(k / c.distance**2 * (1 / c.distance - 1 / d0) * c.jacobian for c in pairs)
    np.testing.assert_allclose(motion, expected, rtol=1e-9, atol=1e-12)
    nearest = min(pairs, key=lambda c: c.distance)
    assert float(nearest.jacobian @ motion) > 0.0  # it moves the nearest pair apart
    bounded = ClearanceMotion(_params(1.0), links).reference(_period(q, [obstacle]))
    assert bounded is not None
    assert np.max(np.abs(bounded) / robot.velocity_limit) == pytest.approx(0.25)
    assert ClearanceMotion(_params(0.0), links).reference(_period(q, [obstacle])) is None
    far = Obstacle(Sphere(0.02), obstacle.pose[:3, 3] + np.array([0.0, 1.0, 0.0]), "far")
    assert ClearanceMotion(_params(1e-6), links).reference(_period(q, [far])) is None


def test_without_the_gain_the_controller_is_todays_exactly() -> None:
    obstacle = _obstacle_beside_the_forearm(0.03)
    off = _loop(_params(0.0), obstacle, 40)[2]
    params = _params(0.0)
    today = OrbitController(youbot(), params, links=link_shapes(AWARE_LINK_SHAPES))
    assert today.params.clearance_gain == 0.0
    robot = youbot()
    scenario = load_scenario(HOLD, "hold")
    target = np.asarray(scenario.target, dtype=np.float64)
    q = _converged(robot)
    for k, u_off in enumerate(off):
        u = today.step(
            q, scripted_command(scenario, k * CONTROL_DT), target, CONTROL_DT, 0.0, [obstacle]
        ).u
        np.testing.assert_array_equal(u, u_off)
        q = robot.integrate(q, u, CONTROL_DT)


def test_a_mapped_contact_switches_the_self_motion_to_the_combination() -> None:
    """Before a contact: manipulability alone; once one is mapped: plus clearance (eq. 2.69)."""
    robot = youbot()
    params = ContactAwareParams(clearance_gain=2e-5, clearance_influence_m=0.07)
    controller = OrbitController(robot, experiment_params(), links=link_shapes(AWARE_LINK_SHAPES))
    aware = ContactAwareController(controller, monitor=None, params=params)
    assert aware.free_params.clearance_gain == 0.0
    event = ContactEvent(
        1.0,
        "arm_joint_3",
        "arm_link_3",
        np.array([0.5, 0.3, 0.3]),
        np.array([0, -9.0, 0]),
        0,
        np.zeros(5),
    )
    aware.map.insert(event)
    aware.switch_self_motion(True)
    assert controller.params.clearance_gain == pytest.approx(2e-5)
    assert controller.params.clearance_influence_m == pytest.approx(0.07)
    aware.switch_self_motion(False)
    assert controller.params == aware.free_params
