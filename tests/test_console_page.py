"""The console's page without a browser: the robot's geoms, the status line, the scenario switch.

A viser server on a free port of 127.0.0.1 holds the scene; the tests look at what the page
would send (handles' values), not at a rendering.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("viser")

from carote.console.loop import ConsoleLoop
from carote.console.safety import GateDecision
from carote.console.scene_view import SceneView, robot_geoms
from carote.console.status_line import StatusContext, status_line, unreachable_text
from carote.experiments.orbit import builtin_scenario
from carote.teleop import OrbitCommand


@pytest.fixture(scope="module")
def server() -> Any:
    import viser

    started = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield started
    started.stop()


@pytest.fixture(scope="module")
def loop() -> ConsoleLoop:
    return ConsoleLoop(builtin_scenario("fig3.3"))


def test_every_visual_geom_of_the_robot_is_drawn(loop: ConsoleLoop) -> None:
    model: Any = loop.plant.model
    target = model.body("target").id
    robot_bodies = np.array([b for b in range(1, model.nbody) if b != target])
    geoms = robot_geoms(model, robot_bodies)
    expected = [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] in robot_bodies and model.geom_type[g] in (2, 3, 5, 6)
    ]
    assert [int(g.name.rsplit("_", 1)[1]) for g in geoms] == expected
    assert {g.body for g in geoms} >= {"base_link", "arm_link_1", "arm_link_5"}
    assert {g.kind for g in geoms} == {"box", "cylinder", "capsule"}


def test_body_frames_follow_the_configuration(server: Any, loop: ConsoleLoop) -> None:
    import mujoco

    view = SceneView(server, loop)
    snapshot = loop.snapshot
    assert view.update(snapshot)
    assert not view.update(snapshot)  # nothing changed: nothing sent
    q = np.array(snapshot.q)
    q[0] += 0.5  # the first arm joint
    moved = loop.show(q, snapshot.time_s, snapshot.decision.command)
    assert view.update(moved)
    data = mujoco.MjData(loop.plant.model)
    data.qpos[:] = moved.qpos
    mujoco.mj_kinematics(loop.plant.model, data)
    for name, position in view.body_positions().items():
        np.testing.assert_allclose(position, data.body(name).xpos, atol=1e-9)
    ee = data.site("ee").xpos
    np.testing.assert_allclose(view.actual.position, ee, atol=1e-9)
    loop.reset()


@dataclass(frozen=True)
class WithUnreachable:
    """Diagnostics stand-in carrying the (optional) ``unreachable`` field."""

    unreachable: object
    saturated: tuple[str, ...] = ("arm_joint_3",)
    stopped: bool = False
    target_lost: bool = False


def _snapshot(loop: ConsoleLoop, decision: GateDecision, diagnostics: Any = None) -> Any:
    return replace(loop.snapshot, decision=decision, diagnostics=diagnostics)


def test_status_line_says_why_the_robot_is_held(loop: ConsoleLoop) -> None:
    command = OrbitCommand(10.0, 5.0, 0.5)
    held = GateDecision(command, False, "not enabled", True, "radius NaN", 0.0, "page hidden")
    line = status_line(_snapshot(loop, held), StatusContext(input_links=0))
    assert "held: not enabled (page hidden)" in line
    assert "clamped" in line
    assert "refused:** radius NaN" in line
    assert "no input link" in line
    stale = GateDecision(command, False, "stale command", False, "", 0.7)
    assert "held: stale command" in status_line(_snapshot(loop, stale), StatusContext())


def test_status_line_shows_unreachable_limit_clips_and_contact(loop: ConsoleLoop) -> None:
    moving = GateDecision(OrbitCommand(10.0, 5.0, 0.5), True, "", False, "", 0.0)
    line = status_line(
        _snapshot(loop, moving, WithUnreachable("radius beyond the arm's reach")),
        StatusContext(contact="contact alarm: arm_link_3"),
    )
    assert "command unreachable: radius beyond the arm's reach" in line
    assert "limit clips: arm_joint_3" in line
    assert "contact alarm: arm_link_3" in line
    assert unreachable_text(WithUnreachable(True)) == "command unreachable"
    assert unreachable_text(WithUnreachable(False)) == ""
    assert unreachable_text(object()) == ""  # diagnostics without the field


def test_scenario_switch_rebuilds_the_loop_stopped(tmp_path: Any) -> None:
    from carote.console.server import ConsoleSession

    session = ConsoleSession(builtin_scenario("fig3.3"), port=0, camera=False, realtime=False)
    session.start()
    try:
        assert session.page.scenario is not None
        assert "fig3.5" in session.page.scenario.options
        first = session.loop
        session.switch_scenario("fig3.5")
        assert session.loop is not first
        assert session.loop.scenario.name == "fig3.5"
        assert session.page.loop is session.loop
        assert session.page.scenario.value == "fig3.5"  # the selector follows a switch
        decision = session.loop.gate.decide(session.loop.clock(), 0.0)
        assert not decision.moving
        expected = builtin_scenario("fig3.5").waypoints[0][:3]
        c = decision.command
        assert (c.latitude_deg, c.radius_m) == pytest.approx(expected[1:])
    finally:
        session.close()
