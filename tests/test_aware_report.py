"""``carote report carote``: the three runs side by side, from the result files only."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from carote.cli import main
from carote.errors import CaroteError, ResultFileError
from carote.experiments.report_carote import render_carote_report


def _run(peak: float, finished: bool) -> dict[str, object]:
    return {
        "contacts": 1,
        "peak_contact_force_n": peak,
        "time_in_contact_max_s": 0.05,
        "detection_delay_s": [0.001],
        "isolation_correct": [True],
        "finished": finished,
        "joint_limit_violations": 0,
        "velocity_limit_violations": 3,
    }


def _write(folder: Path, name: str, summary: dict[str, object]) -> None:
    (folder / name).mkdir()
    (folder / name / "summary.json").write_text(json.dumps(summary))


def test_the_page_sets_the_three_runs_and_the_battery_targets_side_by_side(
    tmp_path: Path,
) -> None:
    runs = {"unaware": _run(87.5, True), "aware": _run(17.25, True), "oracle": _run(0.0, True)}
    _write(tmp_path, "carote_unseen-pillar", {"scenario": "unseen-pillar", "runs": runs})
    battery = {
        "count": 2,
        "seed": 7,
        "done": 1,
        "scenarios": [{"scenario": "random-7", "runs": runs}],
        "targets_met": {"peak_force_ratio_min": 5.07, "peak_force_ratio_met": True},
        "false_reactions_free": {"fig3.3": 0},
    }
    _write(tmp_path, "carote_random_7_2", battery)
    assert main(["report", "carote", "--out", str(tmp_path)]) == 0
    page = (tmp_path / "report_carote.html").read_text()
    assert "<th>unaware</th><th>aware</th><th>oracle</th>" in page
    assert "<td>87.5</td><td>17.25</td><td>0</td>" in page  # peak force, the three runs
    assert "Battery: 1 of 2 random scenarios from seed 7" in page
    assert "5.07" in page
    assert "fig3.3: 0" in page
    assert "<b>missed</b>" in page  # the targets the battery's summary does not meet


def test_no_results_and_bad_results_are_errors(tmp_path: Path) -> None:
    with pytest.raises(CaroteError, match="no carote_"):
        render_carote_report(tmp_path)
    _write(tmp_path, "carote_x", {"scenario": "x", "runs": {"unaware": {}}})
    with pytest.raises(ResultFileError, match="runs must hold"):
        render_carote_report(tmp_path)
