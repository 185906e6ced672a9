"""Orbit-mode controller (thesis section 3.2) in closed loop on kinematic plants."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from carote.control import LinkShape, Obstacle, Sphere, clearances
from carote.errors import CaroteError, ConfigurationError, UnknownJointError
from carote.kinematics import KinematicState, frame_pose, jacobian
from carote.robots import MobileManipulator, youbot
from carote.teleop import (
    CommandError,
    OrbitCommand,
    OrbitController,
    OrbitLimits,
    OrbitParams,
    orbit_position,
    spherical_coordinates,
)
from carote.teleop.levels import OrbitPeriod
from carote.teleop.secondary_tasks import BaseAlignmentTask
from carote.teleop.self_motion import SelfCollisionMotion

from .conftest import get_robot

TARGET = np.array([1.1, 0.0, 0.30])  # low enough for the youBot to look down 12 deg at it
DT = 0.01


def _run(
    robot: MobileManipulator,
    controller: OrbitController,
    q: np.ndarray,
    commands,
    target=TARGET,
    obstacles=(),
):  # type: ignore[no-untyped-def]
    """Integrate the kinematic plant; returns the final q and the per-step diagnostics."""
    log = []
    for k, command in enumerate(commands):
        out = controller.step(q, command, target, DT, obstacles=obstacles)
        assert np.all(np.abs(out.u) <= robot.velocity_limit + 1e-12), k
        q = robot.integrate(q, out.u, DT)
        assert robot.within_limits(q, tolerance=1e-9), k
        log.append(out.diagnostics)
    return q, log


def test_spherical_coordinates_round_trip() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        command = OrbitCommand(rng.uniform(-180, 180), rng.uniform(-80, 80), rng.uniform(0.2, 1.5))
        back = spherical_coordinates(TARGET, orbit_position(TARGET, command))
        assert back.longitude_deg == pytest.approx(command.longitude_deg, abs=1e-9)
        assert back.latitude_deg == pytest.approx(command.latitude_deg, abs=1e-9)
        assert back.radius_m == pytest.approx(command.radius_m, abs=1e-12)


def test_reaches_the_orbit_and_stays_on_it_during_a_transverse_orbit() -> None:
    """RCM error < 5 mm within 3 s, bounded by 1.5 cm during the orbit; limits always hold."""
    robot = youbot()
    controller = OrbitController(robot, OrbitParams(locked_joints=("arm_joint_5",)))
    approach = [OrbitCommand(180.0, 0.0, 0.5)] * 300
    sweep = [
        OrbitCommand(
            180.0 + 30.0 * math.sin(2 * math.pi * k * DT / 8.0), 12.0 * min(1.0, k * DT), 0.5
        )
        for k in range(800)
    ]
    q, log = _run(robot, controller, robot.home(), approach + sweep)
    assert log[0].rcm_error_m > 0.05  # it starts off the manifold
    assert log[299].rcm_error_m < 5e-3
    assert max(d.rcm_error_m for d in log[300:]) < 1.5e-2
    assert max(d.tip_error_m for d in log[400:]) < 5e-3
    pose = frame_pose(robot, q, "ee")
    to_target = (TARGET - pose[:3, 3]) / np.linalg.norm(TARGET - pose[:3, 3])
    assert to_target @ pose[:3, 2] > 0.999  # the camera looks at the target


def test_forward_then_backward_orbit_is_repeatable() -> None:
    robot = youbot()
    controller = OrbitController(
        robot, OrbitParams(locked_joints=("arm_joint_5",), manipulability_gain=0.0)
    )
    settle = [OrbitCommand(180.0, 0.0, 0.5)] * 400
    q_start, _ = _run(robot, controller, robot.home(), settle)
    there = [OrbitCommand(180.0 + 0.1 * k, 0.0, 0.5) for k in range(300)]
    back = [OrbitCommand(210.0 - 0.1 * k, 0.0, 0.5) for k in range(300)]
    q_end, _ = _run(robot, controller, q_start, there + back + settle)
    start = frame_pose(robot, q_start, "ee")[:3, 3]
    end = frame_pose(robot, q_end, "ee")[:3, 3]
    assert np.linalg.norm(end - start) < 1e-2
    assert np.abs(q_end - q_start).max() < 0.05


def test_radius_changes_move_the_camera_along_the_axis() -> None:
    robot = youbot()
    controller = OrbitController(robot, OrbitParams(locked_joints=("arm_joint_5",)))
    commands = [OrbitCommand(180.0, 0.0, 0.5)] * 300 + [OrbitCommand(180.0, 0.0, 0.65)] * 400
    _, log = _run(robot, controller, robot.home(), commands)
    assert log[-1].radius_m == pytest.approx(0.65, abs=5e-3)
    assert max(d.rcm_error_m for d in log[300:]) < 1.5e-2


def test_obstacle_on_the_path_keeps_positive_clearance() -> None:
    """Collision avoidance at top priority (eq. 3.5): the same orbit that hits the obstacle when the
    controller is blind to it keeps a positive clearance when it is not (Problem 3)."""
    from carote.control import minimum_clearance

    robot = youbot()
    links = [LinkShape("ee", Sphere(0.05)), LinkShape("arm_link_4", Sphere(0.05))]
    obstacle = Obstacle(Sphere(0.08), np.array([0.75, 0.28, 0.30]), "ball")
    commands = [OrbitCommand(180.0, 0.0, 0.5)] * 300 + [
        OrbitCommand(180.0 - 0.12 * k, 0.0, 0.5) for k in range(500)
    ]
    params = OrbitParams(locked_joints=("arm_joint_5",))
    guarded = OrbitController(robot, params, links=links)
    _, log = _run(robot, guarded, robot.home(), commands, obstacles=[obstacle])
    assert min(d.min_clearance_m for d in log) > 0.05  # type: ignore[type-var]
    # Blocked, the tip falls behind the command, but the camera keeps looking at the target.
    assert max(d.tip_error_m for d in log) > 0.1
    assert max(d.rcm_error_m for d in log[300:]) < 0.03, max(d.rcm_error_m for d in log[300:])
    blind = OrbitController(robot, params, links=links)
    q = robot.home()
    blind_clearance = []
    for command in commands:
        q = robot.integrate(q, blind.step(q, command, TARGET, DT).u, DT)
        blind_clearance.append(minimum_clearance(robot, q, links, [obstacle]).distance)
    assert min(blind_clearance) < 0.0  # without the collision task the orbit goes through it


def test_third_party_arm_on_a_unicycle_base() -> None:
    robot = get_robot("tiago-unicycle")
    q = robot.neutral()
    q[: robot.n_a] = np.clip(
        q[: robot.n_a] + 0.4, robot.position_lower[: robot.n_a], robot.position_upper[: robot.n_a]
    )
    pose = frame_pose(robot, q, robot.ee_frame)
    target = pose[:3, 3] + 0.5 * pose[:3, 2]
    command = spherical_coordinates(target, pose[:3, 3] + np.array([0.0, 0.05, 0.05]))
    controller = OrbitController(robot, OrbitParams(limits=OrbitLimits(latitude_max_deg=85.0)))
    _, log = _run(
        robot,
        controller,
        q,
        [OrbitCommand(command.longitude_deg, command.latitude_deg, 0.5)] * 400,
        target,
    )
    assert log[-1].rcm_error_m < 5e-3
    assert log[-1].tip_error_m < 5e-3


def test_bad_commands_and_stale_commands() -> None:
    robot = youbot()
    controller = OrbitController(robot)
    q = robot.home()
    for bad, reason in (
        (OrbitCommand(float("nan"), 0.0, 0.5), "orbit command must be finite"),
        (OrbitCommand(0.0, 0.0, 0.0), "orbit radius must be positive"),
        (OrbitCommand(0.0, 90.0, 0.5), r"\|latitude\| must be below 90 deg"),
    ):
        with pytest.raises(CommandError, match=reason):
            controller.step(q, bad, TARGET, DT)
    with pytest.raises(CommandError, match="outside the limits"):
        controller.step(q, OrbitCommand(180.0, 85.0, 0.5), TARGET, DT)
    clamping = OrbitController(robot, OrbitParams(clamp_commands=True))
    out = clamping.step(q, OrbitCommand(180.0, 85.0, 3.0), TARGET, DT)
    assert out.diagnostics.command_clamped
    stale = controller.step(q, OrbitCommand(180.0, 0.0, 0.5), TARGET, DT, command_age_s=1.0)
    assert stale.diagnostics.stopped
    assert np.all(stale.u == 0.0)
    with pytest.raises(UnknownJointError, match="unknown joint 'wrist'; valid joints are"):
        OrbitController(robot, OrbitParams(locked_joints=("wrist",)))
    with pytest.raises(ConfigurationError, match="position_gain must be positive"):
        OrbitParams(position_gain=0.0)
    with pytest.raises(ConfigurationError, match=r"latitude_max_deg must lie in \(0, 90\)"):
        OrbitLimits(latitude_max_deg=95.0)


def test_lost_target_holds_still_then_resumes() -> None:
    robot = youbot()
    controller = OrbitController(robot)
    q = robot.home()
    command = OrbitCommand(180.0, 10.0, 0.5)
    moving = controller.step(q, command, TARGET, DT)
    assert np.any(moving.u != 0.0)
    assert not moving.diagnostics.target_lost
    lost = controller.step(q, command, None, DT)
    assert lost.diagnostics.target_lost
    assert lost.diagnostics.stopped
    assert np.all(lost.u == 0.0)
    again = controller.step(q, command, TARGET, DT)
    assert not again.diagnostics.target_lost
    assert np.allclose(again.u, moving.u, atol=1e-9)


def test_cartesian_velocity_input_drives_the_camera_around_the_target() -> None:
    """A 6-D-mouse style input: sideways 0.1 m/s plus a push toward the target (dropped)."""
    from carote.teleop import integrate_orbit_velocity, project_twist_to_orbit

    robot = youbot()
    controller = OrbitController(robot, OrbitParams(locked_joints=("arm_joint_5",)))
    command = OrbitCommand(180.0, 0.0, 0.5)
    q, _ = _run(robot, controller, robot.home(), [command] * 300)
    log = []
    for _ in range(300):
        pose = frame_pose(robot, q, "ee")
        twist = project_twist_to_orbit(
            0.1 * pose[:3, 1] + 0.2 * pose[:3, 2], np.zeros(3), pose[:3, 2]
        )
        command = integrate_orbit_velocity(TARGET, command, twist.linear_mps, DT)
        out = controller.step(q, command, TARGET, DT)
        q = robot.integrate(q, out.u, DT)
        assert robot.within_limits(q, tolerance=1e-9)
        log.append(out.diagnostics)
    assert command.radius_m == 0.5  # the push along the sagittal axis changed nothing
    assert abs(command.longitude_deg - 180.0) + abs(command.latitude_deg) > 5.0  # it moved
    assert max(d.rcm_error_m for d in log) < 1e-2
    assert log[-1].tip_error_m < 1e-2


def _period(robot: MobileManipulator, q: np.ndarray) -> OrbitPeriod:
    """The shared quantities of one period at ``q`` (target and command are placeholders)."""
    state = KinematicState(robot, q)
    evaluation = state.manipulability("ee")
    command = OrbitCommand(180.0, 0.0, 0.5)
    return OrbitPeriod(
        state, np.zeros(3), command, 0.01, 1.0, evaluation.pose, evaluation.jacobian, evaluation, ()
    )


def test_base_alignment_row_matches_finite_differences() -> None:
    rng = np.random.default_rng(7)
    for robot in (youbot(), get_robot("youbot-unicycle")):
        task = BaseAlignmentTask(OrbitParams(base_alignment_gain=1.0))
        for _ in range(5):
            q = robot.random_configuration(rng)
            u = rng.normal(size=robot.n_u)

            def heading(
                qq: np.ndarray,
                robot: MobileManipulator = robot,
                task: BaseAlignmentTask = task,
            ) -> float:
                return task.evaluate(_period(robot, qq)).error

            result = task.evaluate(_period(robot, q))
            (level,) = result.levels
            row = level.jacobian
            assert level.rate[0] == pytest.approx(-result.error)
            h = 1e-6
            fd = heading(robot.integrate(q, h * u, 1.0)) - heading(robot.integrate(q, -h * u, 1.0))
            assert row[0, :-1] @ u == pytest.approx(fd / (2 * h), rel=1e-4, abs=1e-6)


def test_base_alignment_turns_the_base_toward_the_arm_without_losing_the_orbit() -> None:
    robot = youbot()
    q0 = robot.home()
    q0[robot.n_a + 2] = 0.4  # base turned away from where the arm works
    commands = [OrbitCommand(180.0, 0.0, 0.5)] * 600
    errors = {}
    for gain in (0.0, 1.0):
        params = OrbitParams(locked_joints=("arm_joint_5",), base_alignment_gain=gain)
        controller = OrbitController(robot, params)
        q, log = _run(robot, controller, q0.copy(), commands)
        assert log[-1].rcm_error_m < 5e-3
        assert log[-1].tip_error_m < 5e-3
        assert log[-1].orbit_scale == pytest.approx(1.0)
        pose = frame_pose(robot, q, "ee")
        d = pose[:2, 3] - q[robot.n_a : robot.n_a + 2]
        errors[gain] = abs(math.remainder(math.atan2(d[1], d[0]) - q[robot.n_a + 2], 2 * math.pi))
        if gain > 0.0:
            assert log[-1].base_alignment_rad == pytest.approx(
                math.copysign(errors[gain], log[-1].base_alignment_rad), abs=1e-2
            )
    assert errors[1.0] < 0.05
    assert errors[1.0] < 0.5 * errors[0.0]


def test_base_alignment_needs_a_mobile_base() -> None:
    with pytest.raises(CaroteError, match="planar mobile base"):
        OrbitController(get_robot("youbot-fixed"), OrbitParams(base_alignment_gain=1.0))


def test_command_weights_shift_the_motion_between_arm_and_base() -> None:
    """Weighted least norm (eq. 2.20): the heavier group moves less, the orbit still holds."""
    robot = youbot()
    approach = [OrbitCommand(180.0, 5.0, 0.5)] * 300
    sweep = [OrbitCommand(180.0 + 20.0 * math.sin(k * DT), 5.0, 0.5) for k in range(500)]
    motion = {}
    for weights in ((1.0, 1.0, 1.0), (1.0, 25.0, 25.0), (25.0, 1.0, 1.0)):
        params = OrbitParams(locked_joints=("arm_joint_5",), command_weights=weights)
        controller = OrbitController(robot, params)
        q, _ = _run(robot, controller, robot.home(), approach)
        arm = base = 0.0
        for command in sweep:
            out = controller.step(q, command, TARGET, DT)
            q = robot.integrate(q, out.u, DT)
            arm += float(np.abs(out.u[: robot.n_a]).sum()) * DT
            base += float(np.abs(out.u[robot.n_a :]).sum()) * DT
        assert out.diagnostics.rcm_error_m < 5e-3
        assert out.diagnostics.tip_error_m < 5e-3
        motion[weights] = (arm, base)
    plain, heavy_base, heavy_arm = motion.values()
    assert heavy_arm[0] < 0.2 * plain[0]
    assert heavy_base[1] < 0.9 * plain[1]
    assert heavy_base[0] > plain[0]


def test_command_weights_are_validated() -> None:
    for bad in ((1.0, 0.0, 1.0), (1.0, 1.0), (1.0, float("nan"), 1.0)):
        with pytest.raises(CaroteError, match="command_weights"):
            OrbitParams(command_weights=bad)  # type: ignore[arg-type]


def test_self_collision_push_is_the_repulsive_gradient_of_the_shoulder_distance() -> None:
    robot = youbot()
    k, d0 = 2.0, 0.6
    params = OrbitParams(self_collision_threshold_m=d0, self_collision_gain=k)
    term = SelfCollisionMotion(params)
    q = robot.home()

    def distance(qq: np.ndarray) -> float:
        return term.evaluate(_period(robot, qq)).distance_m

    result = term.evaluate(_period(robot, q))
    push, d = result.motion, result.distance_m
    np.testing.assert_array_equal(term.reference(_period(robot, q)), push)
    assert push is not None
    assert 0.0 < d < d0
    h = 1e-6
    grad = np.array(
        [
            (distance(robot.integrate(q, h * e, 1.0)) - distance(robot.integrate(q, -h * e, 1.0)))
            / (2 * h)
            for e in np.eye(robot.n_u)
        ]
    )
    np.testing.assert_allclose(push, k / d**2 * (1.0 / d - 1.0 / d0) * grad, atol=1e-6)


def test_self_collision_threshold_reconfigures_without_moving_the_camera() -> None:
    """Fig. 3.10's mechanism: a larger threshold pushes the end effector away from the shoulder."""
    robot = youbot()
    commands = [OrbitCommand(180.0, 15.0, 0.5)] * 800
    final = {}
    for threshold in (0.0, 0.6):
        params = OrbitParams(
            locked_joints=("arm_joint_5",),
            self_collision_threshold_m=threshold,
            self_collision_gain=2.0,
        )
        q, log = _run(robot, OrbitController(robot, params), robot.home(), commands)
        assert log[-1].rcm_error_m < 1e-3
        assert log[-1].tip_error_m < 1e-3
        offset = frame_pose(robot, q, "ee")[:3, 3] - frame_pose(robot, q, "arm_link_2")[:3, 3]
        final[threshold] = (float(np.linalg.norm(offset)), q)
    assert final[0.6][0] > final[0.0][0] + 1e-3
    assert np.linalg.norm(final[0.6][1][:4] - final[0.0][1][:4]) > 0.1  # the arm reconfigured


def test_self_collision_needs_a_known_shoulder_frame() -> None:
    with pytest.raises(CaroteError, match="nowhere"):
        OrbitController(
            youbot(), OrbitParams(self_collision_threshold_m=0.5, shoulder_frame="nowhere")
        )


@pytest.mark.parametrize("split", [False, True])
def test_rcm_first_changes_nothing_where_every_row_is_met(split: bool) -> None:
    """The RCM rows above the tip rows: where SNS meets both, the same command to rounding."""
    robot = youbot()
    params = OrbitParams(locked_joints=("arm_joint_5",), split_task=split)
    q, _ = _run(
        robot, OrbitController(robot, params), robot.home(), [OrbitCommand(175, 5, 0.5)] * 200
    )
    command = OrbitCommand(165.0, 10.0, 0.55)
    first = OrbitController(robot, replace(params, rcm_first=True)).step(q, command, TARGET, DT)
    together = OrbitController(robot, params).step(q, command, TARGET, DT)
    assert first.diagnostics.levels == ("orbit-rcm", "orbit-tip")
    assert all(scale == 1.0 for scale in first.diagnostics.task_scales)
    assert all(scale == 1.0 for scale in together.diagnostics.task_scales)
    np.testing.assert_allclose(first.u, together.u, atol=1e-9)


def test_split_task_moves_the_camera_as_the_unsplit_task() -> None:
    """Where both halves are met, the split orbit task asks the same tip and RCM motion."""
    robot = youbot()
    params = OrbitParams(locked_joints=("arm_joint_5",))
    q, _ = _run(
        robot, OrbitController(robot, params), robot.home(), [OrbitCommand(175, 5, 0.5)] * 200
    )
    command = OrbitCommand(165.0, 10.0, 0.55)  # a fresh error in every direction
    whole = OrbitController(robot, params)
    split = OrbitController(robot, OrbitParams(locked_joints=("arm_joint_5",), split_task=True))
    out_whole = whole.step(q, command, TARGET, DT)
    out_split = split.step(q, command, TARGET, DT)
    assert out_whole.diagnostics.task_scales == (1.0,)
    assert out_split.diagnostics.task_scales == (1.0, 1.0)
    J = jacobian(robot, q, "ee")
    np.testing.assert_allclose(J[:3] @ out_split.u, J[:3] @ out_whole.u, atol=1e-9)
    # The RCM point: p + alpha L z moves by J_v u - alpha L [z]_x J_w u + L z d(alpha)/dt.
    pose = frame_pose(robot, q, "ee")
    z = pose[:3, 2]
    L = params.axis_length_m
    alpha_whole, alpha_split = whole.alpha, split.alpha
    assert alpha_whole is not None
    assert alpha_split is not None
    start_alpha = max(float(z @ (TARGET - pose[:3, 3])) / L, 0.0)

    def rcm_rate(u: np.ndarray, alpha_next: float) -> np.ndarray:
        spin = J[3:] @ u
        return (
            J[:3] @ u
            + start_alpha * L * np.cross(spin, z)
            + L * z * (alpha_next - start_alpha) / DT
        )

    np.testing.assert_allclose(
        rcm_rate(out_split.u, alpha_split), rcm_rate(out_whole.u, alpha_whole), atol=1e-8
    )
    assert not np.allclose(out_split.u, out_whole.u, atol=1e-6)  # the self-motions differ


def test_split_task_maximizes_the_sagittal_manipulability() -> None:
    robot = youbot()
    params = OrbitParams(locked_joints=("arm_joint_5",), split_task=True)
    controller = OrbitController(robot, params)
    q, log = _run(robot, controller, robot.home(), [OrbitCommand(180.0, -12.0, 0.5)] * 300)
    out = controller.step(q, OrbitCommand(180.0, -12.0, 0.5), TARGET, DT)
    z = frame_pose(robot, q, "ee")[:3, 2]
    s = np.array([z[0], z[1], 0.0]) / np.hypot(z[0], z[1])
    P = np.vstack([s, [0.0, 0.0, 1.0]])
    J_plane = P @ jacobian(robot, q, "ee")[:3]
    assert out.diagnostics.manipulability == pytest.approx(
        math.sqrt(np.linalg.det(J_plane @ J_plane.T)), rel=1e-9
    )
    assert log[-1].rcm_error_m < 5e-3
    # Transverse orbit (longitude only): the sagittal-plane measure stays constant (fig. 3.3).
    sweep = [OrbitCommand(180.0 - 30.0 * min(1.0, k * DT / 4.0), -12.0, 0.5) for k in range(600)]
    q, log = _run(robot, controller, q, sweep)
    w = np.array([d.manipulability for d in log])
    assert (w.max() - w.min()) / w.mean() < 0.02
    assert max(d.rcm_error_m for d in log) < 1.5e-2
    assert log[-1].tip_error_m < 5e-3


def test_split_task_falls_back_where_the_plane_is_undefined() -> None:
    from carote.teleop.sagittal_plane import sagittal_plane as _sagittal_plane

    assert _sagittal_plane(np.array([0.0, 0.0, 1.0])) is None
    plane = _sagittal_plane(np.array([0.6, 0.0, -0.8]))
    assert plane is not None
    rows = np.vstack([plane.sagittal, plane.transverse])
    np.testing.assert_allclose(rows @ rows.T, np.eye(6), atol=1e-12)  # an orthonormal split


def test_sagittal_plane_has_the_bits_of_its_array_construction() -> None:
    """The plane's rows in Python floats equal the NumPy construction (s = h / |h|) bit for bit."""
    from carote.teleop.sagittal_plane import norm3
    from carote.teleop.sagittal_plane import sagittal_plane as _sagittal_plane

    rng = np.random.default_rng(3)
    for _ in range(500):
        z = rng.normal(size=3)
        z /= np.linalg.norm(z)
        horizontal = np.array([z[0], z[1], 0.0])
        s = horizontal / norm3(horizontal)
        n = np.array([-s[1], s[0], 0.0])
        sagittal = np.zeros((4, 6))
        sagittal[0, :3] = sagittal[2, 3:] = s
        sagittal[1, 2] = sagittal[3, 5] = 1.0
        transverse = np.zeros((2, 6))
        transverse[0, :3] = transverse[1, 3:] = n
        plane = _sagittal_plane(z)
        assert plane is not None
        assert plane.sagittal.tobytes() == sagittal.tobytes()
        assert plane.transverse.tobytes() == transverse.tobytes()
        assert plane.manipulability_rows.tobytes() == sagittal[:2].tobytes()


def test_damped_least_squares_switches_on_only_near_a_singularity() -> None:
    """Arm straight up, wrist pitch at its limit: the sagittal orbit task is near singular."""
    robot = youbot()
    q = np.array([2.967, 1.136, -2.547, 3.573, 2.923, 0.014, 0.0, 0.0])
    command = OrbitCommand(180.0, 15.0, 0.75)
    damped = OrbitParams(locked_joints=("arm_joint_5",), split_task=True)
    out = OrbitController(robot, damped).step(q, command, TARGET, DT)
    assert out.diagnostics.damping[0] > 0.5 * damped.max_damping  # sagittal level: damped
    assert out.diagnostics.damping[1] == 0.0  # transverse level: regular
    assert np.all(np.isfinite(out.u))
    assert np.all(np.abs(out.u) <= robot.velocity_limit + 1e-12)
    exact = OrbitController(robot, replace(damped, singularity_threshold=0.0))
    assert exact.step(q, command, TARGET, DT).diagnostics.damping == (0.0, 0.0)
    # Away from singularities nothing is damped.
    home = OrbitController(robot, OrbitParams(locked_joints=("arm_joint_5",)))
    assert home.step(
        robot.home(), OrbitCommand(180.0, 0.0, 0.5), TARGET, DT
    ).diagnostics.damping == (0.0,)


def test_velocity_damper_bounds_the_approach_outside_the_influence_distance() -> None:
    """In the band d0 < d < d0 + delta a link approaches at most at xi (d - d0) / delta."""
    robot = youbot()
    links = [LinkShape("ee", Sphere(0.05))]
    params = OrbitParams(locked_joints=("arm_joint_5",))
    q, _ = _run(
        robot, OrbitController(robot, params), robot.home(), [OrbitCommand(180, 0, 0.5)] * 300
    )
    ee = frame_pose(robot, q, "ee")[:3, 3]
    d0, delta, xi = (
        params.collision_influence_m,
        params.collision_band_m,
        params.collision_approach_speed,
    )
    command = OrbitCommand(150.0, 0.0, 0.5)  # the orbit point moves toward the ball
    for gap in (0.16, 0.18, 0.195):  # link-obstacle distance inside the band
        # The ball sits on the orbit ahead of the camera.
        ahead = orbit_position(TARGET, OrbitCommand(172.0, 0.0, 0.5)) - ee
        centre = ee + ahead / np.linalg.norm(ahead) * (gap + 0.05 + 0.05)
        ball = [Obstacle(Sphere(0.05), centre, "ball")]
        pair = clearances(robot, q, links, ball)[0]
        assert pair.distance == pytest.approx(gap, abs=1e-9)
        for band in (delta, 0.0):
            controller = OrbitController(robot, replace(params, collision_band_m=band), links)
            controller.step(q, command, TARGET, DT, obstacles=ball)  # feed-forward primed
            u = controller.step(q, command, TARGET, DT, obstacles=ball).u
            approach = -float(pair.jacobian @ u)  # > 0: closing in
            if band > 0.0:
                assert approach <= xi * (gap - d0) / delta + 1e-9
            else:
                assert approach > xi * (gap - d0) / delta  # without the band: unbounded


def test_velocity_change_bound_is_optional_and_holds() -> None:
    """With limit_velocity_change, each arm command changes by at most a dt per period, except
    toward zero (a stop is always allowed); without it the approach changes faster."""
    robot = youbot()
    accelerations = (10.0,) * 5
    sweep = [OrbitCommand(180.0 + 20.0 * math.sin(k * DT), 5.0, 0.5) for k in range(400)]
    for limited in (True, False):
        params = OrbitParams(
            locked_joints=("arm_joint_5",),
            acceleration_limits=accelerations,
            limit_velocity_change=limited,
        )
        controller = OrbitController(robot, params)
        q, previous, worst = robot.home(), np.zeros(robot.n_a), 0.0
        for command in sweep:
            u = controller.step(q, command, TARGET, DT).u
            arm = u[: robot.n_a]
            braking = (arm * previous >= 0.0) & (np.abs(arm) <= np.abs(previous))
            change = np.where(braking, 0.0, np.abs(arm - previous))
            worst = max(worst, float(change.max()))
            previous, q = arm, robot.integrate(q, u, DT)
        if limited:
            assert worst <= 10.0 * DT + 1e-9
        else:
            assert worst > 10.0 * DT  # the approach from home changes faster than a dt


def test_level_row_matches_finite_differences() -> None:
    from carote.teleop.secondary_tasks import level_row as _level_row

    robot = get_robot("ur5-holonomic")
    rng = np.random.default_rng(4)
    for axis in (0, 1):
        for _ in range(5):
            q = robot.random_configuration(rng)
            u = rng.normal(size=robot.n_u)
            J_w = jacobian(robot, q, robot.ee_frame)[3:]
            row, value = _level_row(frame_pose(robot, q, robot.ee_frame)[:3, :3], J_w, axis)
            eps = 1e-6

            def h(qq: np.ndarray, column: int = axis) -> float:
                return float(frame_pose(robot, qq, robot.ee_frame)[2, column])

            fd = (h(robot.integrate(q, u, eps)) - h(robot.integrate(q, u, -eps))) / (2 * eps)
            assert row[: robot.n_u] @ u == pytest.approx(fd, abs=1e-7)
            assert value == pytest.approx(h(q), abs=1e-15)
            assert row[-1] == 0.0  # the RCM line parameter does not turn the camera


def test_level_task_keeps_the_camera_level_on_an_arm_with_a_wrist_roll() -> None:
    robot = get_robot("ur5-holonomic")
    q = robot.neutral()
    q[: robot.n_a] = np.array([0.3, -1.2, 1.5, -1.0, 1.2, 0.6])  # camera rolled
    pose = frame_pose(robot, q, robot.ee_frame)
    target = pose[:3, 3] + 0.5 * pose[:3, 2]
    command = spherical_coordinates(target, pose[:3, 3])
    commands = [OrbitCommand(command.longitude_deg, command.latitude_deg, 0.5)] * 400
    limits = OrbitLimits(latitude_max_deg=85.0)
    level = OrbitParams(limits=limits, level_gain=2.0, level_axis="x")
    _, log = _run(robot, OrbitController(robot, level), q, commands, target)
    assert abs(log[0].level_error) > 0.1
    assert abs(log[-1].level_error) < 1e-3
    assert log[-1].rcm_error_m < 5e-3
    assert log[-1].tip_error_m < 5e-3
    assert log[-1].levels == ("orbit", "camera-level")
    _, free = _run(robot, OrbitController(robot, OrbitParams(limits=limits)), q, commands, target)
    assert np.isnan(free[-1].level_error)  # the task is off by default


def test_level_task_is_idle_where_the_structure_keeps_the_camera_level() -> None:
    """The youBot with its wrist roll locked keeps the y axis horizontal by construction."""
    robot = youbot()
    params = OrbitParams(locked_joints=("arm_joint_5",), level_gain=2.0, level_axis="y")
    out = OrbitController(robot, params).step(robot.home(), OrbitCommand(180, 0, 0.5), TARGET, DT)
    assert out.diagnostics.level_error == pytest.approx(0.0, abs=1e-12)
    assert out.diagnostics.levels == ("orbit",)  # nothing to add: the row is zero


def test_diagnostics_name_the_levels_solved_and_how() -> None:
    """The collision level is reported by name when its rows were active, not inferred."""
    robot = youbot()
    links = [LinkShape("ee", Sphere(0.05))]
    controller = OrbitController(robot, OrbitParams(split_task=True, rcm_first=True), links=links)
    q, target = robot.home(), np.array([1.1, 0.0, 0.3])
    command = OrbitCommand(180.0, 0.0, 0.5)
    free = controller.step(q, command, target, 0.01).diagnostics
    orbit = ("orbit-rcm", "orbit-tip")
    assert free.levels == orbit
    assert len(free.sns_paths) == len(free.levels) == len(free.task_scales)
    assert set(free.sns_paths) <= {"compiled", "svd", "compiled-without-reference"}
    p_ee = frame_pose(robot, q, "ee")[:3, 3]
    # A ball right in front of the camera, which the orbit task drives toward the target.
    ball = Obstacle(Sphere(0.03), p_ee + np.array([0.12, 0.0, 0.0]), "ball")
    controller.reset()
    near = controller.step(q, command, target, 0.01, obstacles=[ball]).diagnostics
    assert near.min_clearance_m is not None
    assert near.min_clearance_m < 0.15
    if near.levels[0] == "collision":
        assert near.levels[1:] == orbit
    else:  # the rows were not violated: the orbit alone was solved
        assert near.levels == orbit
    together = OrbitController(robot, OrbitParams(split_task=True))
    assert together.step(q, command, target, 0.01).diagnostics.levels == (
        "orbit-sagittal",
        "orbit-transverse",
    )
    stopped = controller.step(q, command, target, 0.01, command_age_s=10.0).diagnostics
    assert stopped.stopped
    assert stopped.levels == ()


@pytest.mark.parametrize("rcm_first", [False, True])
def test_box_beside_the_path_does_not_chatter_when_the_damper_band_switches_on(
    rcm_first: bool,
) -> None:
    """Issue 13, section 3: a box (half-extents 4 x 7 x 5 cm) beside the path brings several
    links into the damper band together. Their nearly parallel rows, made equalities all at
    once, saturated the arm and scaled both orbit levels to 0, and the arm then alternated
    between that solution and the free one (chatter 0.27 here before the active set took one
    row per round). Closed loop on the kinematic plant. With ``rcm_first`` the box blocks the
    tip's sideways motion, so the tip level is scaled; the RCM level above it is not, and the
    camera stays on the target to a micrometre (15 mm with the rows together)."""
    from carote.control import Box
    from carote.control.link_shapes import link_shapes
    from carote.experiments.orbit import experiment_params
    from carote.experiments.orbit_measures import chatter_measure
    from carote.robots.youbot_description import LINK_SHAPES

    robot = youbot()
    box = Obstacle(Box((0.04, 0.07, 0.05)), np.array([0.6, 0.45, 0.3]), "box")
    commands = [OrbitCommand(180.0, 0.0, 0.5)] * 300 + [
        OrbitCommand(180.0 - 20.0 * (1.0 - math.cos(math.pi * k / 600)), 0.0, 0.5)
        for k in range(600)
    ]
    params = replace(experiment_params(), rcm_first=rcm_first)
    controller = OrbitController(robot, params, links=link_shapes(LINK_SHAPES))
    q = robot.home()
    rates, log = [], []
    for command in commands:
        out = controller.step(q, command, TARGET, DT, obstacles=[box])
        q = robot.integrate(q, out.u, DT)
        rates.append(out.u)
        log.append(out.diagnostics)
    collision = [k for k, d in enumerate(log) if d.levels and d.levels[0] == "collision"]
    assert len(collision) > 100  # the band is reached and stays reached for a while
    assert min(d.min_clearance_m for d in log) > 0.14  # type: ignore[type-var]
    chatter = chatter_measure(
        np.array(rates[300:]), robot.velocity_limit, robot.command_names, 6.0
    ).chatter_fraction
    assert chatter <= 0.02, chatter
    if not rcm_first:
        orbit_scales = np.array([log[k].orbit_scale for k in collision])
        assert orbit_scales.min() > 0.5, orbit_scales.min()  # no orbit level scaled to 0
        assert max(d.rcm_error_m for d in log[300:]) < 0.03
        return
    rcm_scales = [
        scale
        for k in collision
        for scale, name in zip(log[k].task_scales, log[k].levels, strict=True)
        if name.endswith("-rcm")
    ]
    assert len(rcm_scales) == len(collision)
    assert min(rcm_scales) > 0.5, min(rcm_scales)  # no RCM level scaled to 0
    assert max(d.rcm_error_m for d in log[300:]) < 1e-3


def test_active_set_search_matches_numpy_argmax_rule() -> None:
    """The collision active set joins, round by round, the rows NumPy's where/argmax picks."""
    from carote.redundancy import sns_stack
    from carote.teleop.levels import TaskLevel
    from carote.teleop.stack_solver import ACTIVE_SET_ROUNDS, StackSolver

    rng = np.random.default_rng(11)
    joined_several = False
    for _ in range(200):
        n = 9
        lower, upper = -rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n)
        equality = TaskLevel("orbit", rng.normal(size=(4, n)), rng.normal(size=4))
        rows = int(rng.integers(1, 5))
        inequality = TaskLevel(
            "collision", rng.normal(size=(rows, n)), rng.uniform(0.0, 2.0, rows), inequality=True
        )
        dq_null = rng.normal(size=n) * 0.1
        solution, levels = StackSolver(None).solve([inequality], [equality], lower, upper, dq_null)
        # The loop as it was written with NumPy's where and argmax.
        J_c, rates_c = inequality.jacobian, inequality.rate
        norms = np.maximum(np.linalg.norm(J_c, axis=1), 1e-12)
        active = np.zeros(rows, dtype=bool)
        reference = sns_stack([(equality.jacobian, equality.rate)], lower, upper, dq_null)
        for _ in range(ACTIVE_SET_ROUNDS):
            gaps = np.where(active, -np.inf, (rates_c - J_c @ reference.dq) / norms)
            worst = int(np.argmax(gaps))
            if not gaps[worst] > 1e-9:
                break
            active[worst] = True
            tasks = [(J_c[active], rates_c[active]), (equality.jacobian, equality.rate)]
            reference = sns_stack(tasks, lower, upper, dq_null)
        assert solution.dq.tobytes() == reference.dq.tobytes()
        assert len(levels) == 1 + (1 if active.any() else 0)
        joined_several |= int(active.sum()) > 1
    assert joined_several
