"""Issue 13, section 3: the box beside the path, closed loop in MuJoCo (plant limits, chatter)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from carote.experiments.orbit import parse_scenario, run_orbit

BOX_BESIDE_THE_PATH = """
[scenario]
claim = "a box beside the path: no chatter when the damper band switches on (issue 13)"

[operator]
waypoints = [[180.0, 0.0, 0.5, 3.0], [140.0, 0.0, 0.5, 6.0]]

[[obstacles]]
type = "box"
center = [0.6, 0.45, 0.3]
size = [0.04, 0.07, 0.05]
name = "box"
"""


def test_box_beside_the_path_in_mujoco(tmp_path: Path) -> None:
    """Before the one-row-a-round active set: chatter 0.118, RCM RMS 63 mm, 33 joint-limit and
    74 velocity-limit steps on the plant, arm_joint_4 reversing on 13 % of the periods."""
    scenario = parse_scenario(BOX_BESIDE_THE_PATH, "box-beside-the-path", "box.toml")
    summary = run_orbit(scenario, tmp_path, progress=False, plot=False)
    assert summary["chatter_fraction"] <= 0.02, summary["chatter_fraction"]
    assert summary["joint_limit_violations"] == 0
    assert summary["velocity_limit_violations"] == 0
    assert summary["min_clearance_m"] > 0.14
    assert summary["converged"]
    assert summary["rcm_error_max_m"] < 0.03
    u = np.load(tmp_path / "orbit_box-beside-the-path" / "timeseries.npz")["u"]
    steps = np.sign(np.diff(u[:, 3]))
    assert np.mean(steps[1:] * steps[:-1] < 0) < 0.05  # arm_joint_4 no longer alternates
    assert not (tmp_path / "orbit_box-beside-the-path" / "orbit.png").exists()  # plot=False
