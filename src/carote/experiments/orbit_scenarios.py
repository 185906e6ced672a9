"""Built-in scenarios of the chapter-3 experiments, in the scenario-file format (TOML).

Longitudes are measured about the world z axis from +x; the robot starts at the origin facing +x
and the target stands 1.1 m ahead, so longitude 180 deg puts the camera between robot and target.
The target is 0.30 m high: from there the youBot can still look down at +12 deg latitude (from
0.45 m its joint-4 range forbids it).
"""

from __future__ import annotations

_TARGET = "[target]\nposition = [1.1, 0.0, 0.30]\n"


def _transverse(latitude: float) -> str:
    return (
        f"[operator]\nwaypoints = [[180.0, {latitude}, 0.5, 3.0], [150.0, {latitude}, 0.5, 4.0], "
        f"[210.0, {latitude}, 0.5, 8.0], [180.0, {latitude}, 0.5, 4.0]]\n" + _TARGET
    )


SCENARIOS: dict[str, str] = {
    "fig3.3": _transverse(-12.0),
    "fig3.4": _transverse(12.0),
    "fig3.5": "[operator]\nwaypoints = [[180.0, -15.0, 0.5, 3.0], [180.0, 15.0, 0.5, 6.0], "
    "[180.0, -15.0, 0.5, 6.0], [180.0, 0.0, 0.5, 3.0]]\n" + _TARGET,
    "fig3.6": "[operator]\nwaypoints = [[180.0, 0.0, 0.8, 3.0], [180.0, 0.0, 0.5, 5.0], "
    "[180.0, 0.0, 0.8, 5.0]]\n" + _TARGET,
    "fig3.7": "[operator]\nwaypoints = [[180.0, -10.0, 0.8, 3.0], [165.0, -5.0, 0.5, 5.0], "
    "[195.0, -10.0, 0.65, 5.0]]\n" + _TARGET,
    "fig3.8": "[operator]\nwaypoints = [[180.0, 0.0, 0.5, 3.0], [150.0, 10.0, 0.5, 5.0], "
    "[210.0, -10.0, 0.5, 8.0], [180.0, 0.0, 0.5, 4.0]]\n" + _TARGET,
    "fig3.9a": "[operator]\nwaypoints = [[180.0, 0.0, 0.5, 3.0], [165.0, 8.0, 0.55, 4.0], "
    "[180.0, 12.0, 0.6, 4.0], [195.0, 8.0, 0.55, 4.0], [180.0, 0.0, 0.5, 4.0], "
    "[165.0, -8.0, 0.55, 4.0], [180.0, -12.0, 0.6, 4.0], [195.0, -8.0, 0.55, 3.0]]\n" + _TARGET,
    "fig3.9b": "[operator]\nwaypoints = [[180.0, 0.0, 0.5, 3.0], [205.0, 10.0, 0.6, 5.0], "
    "[205.0, 10.0, 0.6, 3.0]]\n" + _TARGET,
    "fig3.10": "[operator]\nwaypoints = [[180.0, 15.0, 0.5, 20.0]]\n"
    + _TARGET
    + "[controller]\nself_collision_gain = 2.0\n"
    + '[sweep]\nparameter = "self_collision_threshold_m"\ntimes = [4.0, 18.0]\n'
    + "values = [0.3, 0.7]\n",
    "fig3.11": "[operator]\nwaypoints = [[180.0, 15.0, 0.9, 3.0], [180.0, 15.0, 0.5, 6.0], "
    "[180.0, 15.0, 0.5, 3.0]]\n"
    # 0.9 m out and 15 deg above a target at 0.3 m, the camera would sit at 0.53 m, where the
    # youBot looks 15 deg down only with its wrist pitch at its limit (the orbit task then loses
    # rank and SNS scales it to zero); a lower target keeps the whole approach within reach.
    + "[target]\nposition = [1.1, 0.0, 0.20]\n"
    + "[render]\nframes = 6\n",
    "fig3.12": "[operator]\nwaypoints = [[180.0, -15.0, 0.5, 3.0], [180.0, 15.0, 0.5, 6.0], "
    "[180.0, 15.0, 0.5, 3.0]]\n" + _TARGET + "[render]\nframes = 6\n",
    "fig3.13": "[operator]\nwaypoints = [[210.0, -15.0, 0.5, 3.0], [150.0, -15.0, 0.5, 8.0], "
    "[150.0, -15.0, 0.5, 3.0]]\n"
    # The camera sits below the target at -15 deg: a higher target keeps it within reach.
    + "[target]\nposition = [1.1, 0.0, 0.45]\n"
    + "[controller]\nbase_alignment_gain = 1.0\n[render]\nframes = 6\n",
    "obstacle": "[operator]\nwaypoints = [[180.0, 0.0, 0.5, 3.0], [140.0, 0.0, 0.5, 6.0]]\n"
    + _TARGET
    + '[[obstacles]]\ntype = "sphere"\ncenter = [0.75, 0.28, 0.30]\nsize = [0.08]\n',
    "noise": _transverse(-12.0)
    + "[disturbances]\nlocalization_noise_m = 0.003\noutlier_rate = 0.02\nseed = 7\n",
    "delay": _transverse(-12.0).replace("]]\n", "], [180.0, -12.0, 0.5, 5.0]]\n", 1)
    + "[disturbances]\ndelay_s = 0.1\njitter_s = 0.02\ndrop_rate = 0.05\nseed = 7\n"
    + "[controller]\nrcm_gain = 4.0\nposition_gain = 1.0\n",
}

#: What the thesis reports for each scenario (section 3.3), for the report page.
CLAIMS: dict[str, str] = {
    "fig3.3": "transverse orbit at -12 deg: RCM error bounded, manipulability kept high",
    "fig3.4": "transverse orbit at +12 deg: as fig. 3.3",
    "fig3.5": "sagittal orbit: the RCM constraint holds while the camera rises and falls",
    "fig3.6": "approach: the radius follows the operator, errors decay exponentially",
    "fig3.7": "approach with orbiting: as fig. 3.6",
    "fig3.8": "geodesic orbit: smooth motion along the manifold",
    "fig3.9a": "cyclic 3D task: the tip follows the cycle with the camera on the target",
    "fig3.9b": "point to point: exponential convergence to the new orbit point",
    "fig3.10": "static task, self-collision threshold swept up: manipulability decreases "
    "monotonically, task errors stay below 1.5 cm",
    "fig3.11": "sagittal approach (rho 0.9 -> 0.5 m): the task drives first, then the "
    "manipulability self-motion reconfigures arm and base (image strip)",
    "fig3.12": "sagittal orbit (phi -15 -> 15 deg): same pattern as fig. 3.11 (image strip)",
    "fig3.13": "transverse orbit (lambda 30 -> -30 deg): the base-alignment task reconfigures "
    "the base once the task error is small (image strip)",
    "obstacle": "collision avoidance has priority: positive clearance throughout",
    "noise": "localization noise: the controller stays stable",
    "delay": "100 ms delay with jitter: stable and converging (gains chosen with K RTT < 1); "
    "the operator holds still for the last 5 s",
}
