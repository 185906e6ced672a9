"""Detector thresholds for the contact-aware loop, from contact-free chapter-3 runs.

The thresholds come from separate free-motion runs, never from the scenario being measured:
the sagittal orbit (fig. 3.5) and the approach with orbiting (fig. 3.7) run with today's
controller and the observer at the physics rate (eq. 2.29), and
:meth:`carote.observers.ContactDetector.calibrate` takes ``margin * quantile(|r_i|) + floor``.

Simulating the two runs takes 5-6 s of CPU (25 s on a busy machine), which every console
start and every ``carote experiment carote`` process paid. The thresholds of the default margin and floor are
therefore shipped (:data:`SHIPPED_CALIBRATION`, written by :func:`write_shipped_calibration`);
:func:`calibrated_detector` reads them, and a test recomputes them from the runs and checks the
file still holds what today's controller gives (regenerate it with
``python -m carote.experiments.carote_calibration`` after a change that moves the residuals).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from carote.observers import ContactDetector
    from carote.validation import FloatArray

__all__ = [
    "CALIBRATION_FLOOR_NM",
    "CALIBRATION_MARGIN",
    "CALIBRATION_SCENARIOS",
    "SHIPPED_CALIBRATION",
    "calibrated_detector",
    "calibration_residuals",
    "compute_calibrated_detector",
    "write_shipped_calibration",
]

#: The contact-free runs the thresholds come from.
CALIBRATION_SCENARIOS = ("fig3.5", "fig3.7")
#: Default safety factor on the 99.9 % quantile of ``|r_i|``.
CALIBRATION_MARGIN = 3.0
#: Default value added to every threshold [N m].
CALIBRATION_FLOOR_NM = 0.1
#: The thresholds of the default margin and floor, as :meth:`ContactThresholds.save` writes them.
SHIPPED_CALIBRATION = Path(__file__).with_name("calibration") / "youbot_arm_detector.json"


def compute_calibrated_detector(
    margin: float = CALIBRATION_MARGIN, floor: float = CALIBRATION_FLOOR_NM
) -> ContactDetector:
    """Calibrate the detector on the residuals of :data:`CALIBRATION_SCENARIOS` (simulated).

    Args:
        margin: Safety factor on the 99.9 % quantile of ``|r_i|``.
        floor: Added to every threshold [N m].
    """
    from carote.observers import ContactDetector, joint_child_links
    from carote.robots import youbot

    robot = youbot()
    return ContactDetector.calibrate(
        robot.name,
        robot.arm_joint_names,
        joint_child_links(robot),
        calibration_residuals(),
        margin=margin,
        floor=floor,
    )


@cache
def calibration_residuals() -> FloatArray:
    """The arm residuals ``(T, 5)`` [N m] of :data:`CALIBRATION_SCENARIOS`, simulated once."""
    from carote.experiments.carote_run import simulate
    from carote.experiments.orbit import load_scenario

    residuals: list[FloatArray] = []
    for name in CALIBRATION_SCENARIOS:
        simulate(load_scenario(name), "unaware", None, free_residuals=residuals)
    result = np.concatenate(residuals)
    result.setflags(write=False)
    return result


@cache
def calibrated_detector(
    margin: float = CALIBRATION_MARGIN, floor: float = CALIBRATION_FLOOR_NM
) -> ContactDetector:
    """The detector calibrated on :data:`CALIBRATION_SCENARIOS` (once per process).

    The default margin and floor read :data:`SHIPPED_CALIBRATION`; other values (or a missing
    file) simulate the runs (:func:`compute_calibrated_detector`).

    Args:
        margin: Safety factor on the 99.9 % quantile of ``|r_i|``.
        floor: Added to every threshold [N m].
    """
    from carote.observers import ContactDetector, ContactThresholds, joint_child_links
    from carote.robots import youbot

    shipped = margin == CALIBRATION_MARGIN and floor == CALIBRATION_FLOOR_NM
    if not shipped or not SHIPPED_CALIBRATION.is_file():
        return compute_calibrated_detector(margin, floor)
    robot = youbot()
    thresholds = ContactThresholds.load(SHIPPED_CALIBRATION, robot.name, robot.arm_joint_names)
    if (thresholds.margin, thresholds.floor) != (margin, floor):  # a file of other settings
        return compute_calibrated_detector(margin, floor)
    return ContactDetector(thresholds, joint_child_links(robot))


def write_shipped_calibration(path: str | Path = SHIPPED_CALIBRATION) -> ContactDetector:
    """Recompute the default calibration and write it to ``path`` (atomically)."""
    detector = compute_calibrated_detector()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    detector.thresholds.save(path)
    return detector


if __name__ == "__main__":
    written = write_shipped_calibration()
    print(f"wrote {SHIPPED_CALIBRATION}: {written.thresholds.thresholds.round(4).tolist()} N m")
