"""``carote report contact``: claims beside our numbers, failures said so, bad input named."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from carote.cli import main
from carote.experiments.report_contact import ContactSummaryError, claims, render_contact_report


def _summary(test_accuracy: float, heldout: float, extras: float) -> dict[str, object]:
    return {
        "tables": {"4.1": {"rows": 35, "matched": 35, "markdown": "/x/table4_1.md"}},
        "figures": {},
        "run": {"data": ["/data"], "baseline_cell": [8, 5]},
        "sweep": {
            "episodes": 6,
            "courses": ["a", "b"],
            "test_courses": ["b"],
            "cells_done": 1,
            "cells_total": 35,
            "grid": {"name": "coarse"},
        },
        "headline": {
            "thesis_best": {
                "N": 8,
                "h": 5,
                "test_accuracy_pct": test_accuracy,
                "cv_accuracy_pct": 80.0,
                "test_balanced_accuracy_pct": 70.0,
                "test_prior_pct": 20.0,
                "majority_pct": 80.0,
                "selected": 96,
                "features": 512,
                "active_subsets": 3,
                "B": 32,
                "C1": 0.5,
                "C": 4.0,
                "gamma": 2.0**-6,
                "leaves": [0, 1],
                "wpd_s_per_window": 2e-5,
            },
            "honest_best": {
                "N": 7,
                "h": 3,
                "cv_balanced_accuracy_pct": 90.0,
                "test_balanced_accuracy_pct": 88.0,
                "heldout_balanced_accuracy_pct": heldout,
                "heldout_accuracy_pct": 90.0,
                "heldout_prior_pct": 25.0,
                "selected": 40,
                "features": 184,
                "active_subsets": 2,
            },
            "thesis_protocol_test_range_pct": [70.0, test_accuracy],
        },
        "baselines": {
            "fgm_rbf_svm": {"honest": {"heldout": {"balanced_accuracy": heldout / 100}}},
            "fgm_rbf_svm_extras": {"honest": {"heldout": {"balanced_accuracy": extras / 100}}},
            "peak_threshold": {"honest": {"heldout": {"balanced_accuracy": 0.6}}},
        },
    }


def test_claims_hold_or_fail_on_our_numbers() -> None:
    good = {c.text: c.holds for c in claims(_summary(86.0, 92.0, 96.0))}
    assert good["Best test accuracy (thesis protocol, model kept on the test split) >= 84.31 %"]
    assert any(v is True and "95 %" in k for k, v in good.items())
    bad = {c.text: c.holds for c in claims(_summary(79.0, 85.0, 84.0))}
    assert (
        bad["Best test accuracy (thesis protocol, model kept on the test split) >= 84.31 %"]
        is False
    )
    assert any(v is False and "majority" in k for k, v in bad.items())  # 79 < 80 %
    assert any(v is False and "improve" in k for k, v in bad.items())  # extras 84 < 85


def test_report_page_names_failed_claims(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "contact"
    folder.mkdir()
    (folder / "summary.json").write_text(json.dumps(_summary(79.0, 85.0, 96.0)))
    assert main(["report", "contact", "--out", str(tmp_path)]) == 0
    page = (folder / "report_contact.html").read_text()
    assert str(folder / "report_contact.html") in capsys.readouterr().out
    assert "Claims that do not hold" in page
    assert "does not hold" in page
    assert "84.31 %" in page
    assert "79.00 %" in page


def test_missing_or_corrupt_summary_is_one_error(tmp_path: Path) -> None:
    with pytest.raises(ContactSummaryError, match="no contact summary"):
        render_contact_report(tmp_path)
    (tmp_path / "contact").mkdir()
    (tmp_path / "contact" / "summary.json").write_text("{not json")
    with pytest.raises(ContactSummaryError, match="not valid JSON"):
        render_contact_report(tmp_path)


def test_data_tables_need_data(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["experiment", "contact", "--table", "4.3", "--out", str(tmp_path)])
    assert code == 2
    error = capsys.readouterr().err
    assert error.startswith("carote: error: ")
    assert "--data" in error
    assert "4.1" in error
