"""Orbit-mode teleoperation of the youBot on a kinematic plant, with an obstacle nearby.

The operator's command is a point on a sphere around the target (longitude, latitude [deg],
radius [m], thesis eq. 3.6); the controller keeps the camera axis through the target (the RCM
constraint, eq. 3.2), moves the camera along the sphere, keeps the arm clear of a ball at top
priority, and uses the remaining freedom to raise manipulability. Parameters come from a YAML
text, as they would from a file passed to ``carote experiment orbit --params``.

Run: ``python examples/02_orbit_teleoperation.py``.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from carote.control import Capsule, LinkShape, Obstacle, Sphere
from carote.robots import youbot
from carote.teleop import OrbitCommand, OrbitController, load_orbit_params

PARAMETERS = """
locked_joints: [arm_joint_5]   # the wrist roll is not actuated, as in the thesis
split_task: true               # sagittal plane first, then its normal (section 3.2.4)
acceleration_limits: [10, 10, 10, 10, 10]
"""


def main() -> None:
    robot = youbot()
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "orbit.yaml"
        path.write_text(PARAMETERS)
        params = load_orbit_params(path)
    links = [
        LinkShape("ee", Sphere(0.05)),
        LinkShape("arm_link_3", Capsule(0.04, 0.06), np.array([0.0, 0.0, 0.065])),
    ]
    ball = Obstacle(Sphere(0.06), np.array([0.70, -0.30, 0.45]), "ball")
    controller = OrbitController(robot, params, links=links)
    target = np.array([1.1, 0.0, 0.30])
    q, dt = robot.home(), 0.01
    for step in range(801):
        t = step * dt
        longitude = 180.0 + 25.0 * math.sin(2.0 * math.pi * max(t - 3.0, 0.0) / 5.0)
        command = OrbitCommand(longitude, 10.0, 0.5)
        out = controller.step(q, command, target, dt, obstacles=[ball])
        d = out.diagnostics
        if step % 100 == 0:
            print(
                f"t = {t:4.1f} s   lon = {longitude:6.1f} deg   RCM error = {d.rcm_error_m:.2e} m"
                f"   tip error = {d.tip_error_m:.2e} m   clearance = {d.min_clearance_m:.3f} m"
                f"   w = {d.manipulability:.3f}"
            )
        q = robot.integrate(q, out.u, dt)
    print("joint limits respected:", robot.within_limits(q))


if __name__ == "__main__":
    main()
