"""Convergence laws of the orbit task (issue 13, section 3) in closed loop on a kinematic plant.

The proportional law of eq. 3.4, the thesis's variable gain ``K(e)`` (section 3.3) and the
sliding-mode law with a boundary layer run the same course: the youBot from its home pose onto
the orbit, then a 20 degree step of the commanded longitude, with the commands applied at once
or 100 ms late (the halved gains of the built-in ``delay`` scenario).
"""

from __future__ import annotations

import collections
from typing import Any

import numpy as np
import pytest

from carote.errors import ConfigurationError
from carote.experiments.orbit_measures import chatter_measure, convergence_measure
from carote.robots import youbot
from carote.teleop import OrbitCommand, OrbitController, OrbitParams

TARGET = np.array([1.1, 0.0, 0.30])
DT = 0.01
BASE: dict[str, Any] = {"locked_joints": ("arm_joint_5",), "split_task": True}


def _course(params: OrbitParams, delay_steps: int = 0, steps: int = 600) -> dict[str, Any]:
    """Run the course; returns the convergence, chatter and error figures."""
    robot = youbot()
    controller = OrbitController(robot, params)
    q = robot.home()
    late = collections.deque([np.zeros(robot.n_u)] * delay_steps)
    rcm, tip, applied = [], [], []
    for k in range(steps):
        command = OrbitCommand(180.0 if k < 300 else 160.0, -12.0, 0.5)
        out = controller.step(q, command, TARGET, DT)
        late.append(out.u)
        u = late.popleft()
        q = robot.integrate(q, u, DT)
        # Late commands have no robot-side guard here, so only the undelayed loop is held to
        # the limits.
        assert delay_steps > 0 or robot.within_limits(q, tolerance=1e-9), k
        rcm.append(out.diagnostics.rcm_error_m)
        tip.append(out.diagnostics.tip_error_m)
        applied.append(u)
    t = np.arange(steps) * DT
    convergence = convergence_measure(t, np.array(rcm), np.array(tip))
    chatter = chatter_measure(
        np.array(applied), robot.velocity_limit, robot.command_names, steps * DT
    )
    return {
        "converged": convergence.converged,
        "time_s": convergence.convergence_time_s,
        "rms_m": convergence.rcm_error_rms_m,
        "chatter": chatter.chatter_fraction,
        "tip_after_step_m": max(tip[450:]),
    }


def test_sliding_mode_reaches_the_manifold_sooner_and_without_chatter() -> None:
    proportional = _course(OrbitParams(**BASE))
    sliding = _course(OrbitParams(**BASE, convergence_law="sliding-mode"))
    assert sliding["converged"]
    assert sliding["time_s"] < 2.0
    assert proportional["time_s"] is None or sliding["time_s"] < proportional["time_s"]
    assert sliding["chatter"] <= 0.02
    # After the step the proportional law still creeps (sub-mm tip error 1.5 s later); the
    # finite-time term has closed it.
    assert sliding["tip_after_step_m"] < 0.5 * proportional["tip_after_step_m"]


def test_under_delay_only_the_sliding_mode_law_converges() -> None:
    """100 ms of command delay with the ``delay`` scenario's gains (4 and 1 per second)."""
    delayed = {**BASE, "rcm_gain": 4.0, "position_gain": 1.0}
    proportional = _course(OrbitParams(**delayed), delay_steps=10)
    scheduled = _course(OrbitParams(**delayed, gain_threshold_m=0.02), delay_steps=10)
    sliding = _course(OrbitParams(**delayed, convergence_law="sliding-mode"), delay_steps=10)
    assert not proportional["converged"]
    assert not scheduled["converged"]
    assert sliding["converged"]
    assert sliding["rms_m"] < 1e-3
    assert sliding["chatter"] <= 0.02


def test_the_sliding_mode_term_is_a_saturated_sign() -> None:
    from carote.teleop.orbit_task import OrbitTask

    params = OrbitParams(convergence_law="sliding-mode", sliding_speed_mps=0.05)
    task = OrbitTask(params, np.arange(9), None)
    # Outside the 1 cm layer: K e + V e / |e|, so the rate's magnitude is K |e| + V.
    assert task._gain(8.0, 0.1) * 0.1 == pytest.approx(8.0 * 0.1 + 0.05)
    # Inside it: linear with gain K + V / phi, continuous at the layer's edge.
    assert task._gain(8.0, 0.002) == pytest.approx(8.0 + 0.05 / 0.01)
    assert task._gain(8.0, 0.01) == pytest.approx(task._gain(8.0, 0.0100001), rel=1e-4)
    with pytest.raises(ConfigurationError, match="convergence_law"):
        OrbitParams(convergence_law="bang-bang")
