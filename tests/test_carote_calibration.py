"""The shipped detector calibration is what the contact-free chapter-3 runs give today."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from carote.experiments.carote_calibration import (
    CALIBRATION_FLOOR_NM,
    SHIPPED_CALIBRATION,
    calibrated_detector,
    compute_calibrated_detector,
    write_shipped_calibration,
)


def test_the_shipped_thresholds_are_reproduced_by_the_free_runs() -> None:
    computed = compute_calibrated_detector().thresholds
    shipped = calibrated_detector().thresholds
    assert SHIPPED_CALIBRATION.is_file()
    assert shipped.samples == computed.samples
    assert shipped.joint_names == computed.joint_names
    # if this fails after a controller change: python -m carote.experiments.carote_calibration
    np.testing.assert_allclose(shipped.thresholds, computed.thresholds, rtol=1e-9, atol=0.0)


def test_other_margins_are_computed_and_the_written_file_loads_back(tmp_path: Path) -> None:
    from carote.observers import ContactThresholds

    base = calibrated_detector().thresholds
    wider = calibrated_detector(margin=6.0).thresholds
    # margin * quantile + floor: doubling the margin doubles the part above the floor
    np.testing.assert_allclose(
        wider.thresholds - CALIBRATION_FLOOR_NM,
        2.0 * (base.thresholds - CALIBRATION_FLOOR_NM),
        rtol=1e-9,
    )
    path = tmp_path / "calibration" / "detector.json"
    written = write_shipped_calibration(path).thresholds
    loaded = ContactThresholds.load(path, base.robot, base.joint_names)
    assert np.array_equal(loaded.thresholds, written.thresholds)  # JSON floats round-trip
