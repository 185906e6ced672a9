"""The scripts in examples/ run as documented and print what their docstrings promise."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(name: str) -> str:
    result = subprocess.run(
        [sys.executable, str(EXAMPLES / name)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_every_example_is_covered() -> None:
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == [
        "01_youbot_kinematics.py",
        "02_orbit_teleoperation.py",
    ]


def test_kinematics_example_raises_manipulability_without_moving_the_gripper() -> None:
    lines = re.findall(
        r"w = ([0-9.]+)\s+gripper drift = ([0-9.e+-]+) m", _run("01_youbot_kinematics.py")
    )
    w = [float(v) for v, _ in lines]
    assert len(w) == 7
    assert w[-1] > w[0]
    assert max(float(d) for _, d in lines) < 1e-3


def test_orbit_example_stays_on_target_and_clear_of_the_ball() -> None:
    output = _run("02_orbit_teleoperation.py")
    rows = re.findall(r"RCM error = ([0-9.e+-]+) m .* clearance = ([0-9.]+) m", output)
    assert len(rows) == 9
    assert all(float(rcm) < 1e-3 for rcm, _ in rows[1:])
    assert min(float(clearance) for _, clearance in rows) > 0.1
    assert "joint limits respected: True" in output
