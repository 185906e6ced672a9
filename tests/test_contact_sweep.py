"""Algorithm 1's sweep: thesis tables transcribed, grids, one cell, Dask-free resumable sweep."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from carote.contact.errors import ContactInputError
from carote.contact.sweep import SweepBudget, SweepGrid, coarse_grid, full_grid, selected_leaves
from carote.contact.thesis_tables import (
    TABLE_4_1,
    TABLE_4_2,
    TABLE_4_3,
    thesis_b_multiples,
    thesis_best_cell,
)
from carote.errors import ConfigurationError
from carote.experiments.contact import ContactRun
from carote.experiments.contact_sweep import WindowSettings, load_sweep_data, run_sweep
from tests.test_contact_sweep_fixtures import write_collection

THESIS = Path(__file__).resolve().parents[2] / "shared" / "thesis.txt"
TINY = SweepGrid("tiny", (0.5, 8.0), (1.0, 16.0), (2.0**-6, 2.0**-2), max_b_values=1, folds=3)
BUDGET = SweepBudget(max_train=80, max_test=120, fgm_max_iterations=2)


def _thesis_rows(title: str, width: int) -> list[list[str]]:
    lines = THESIS.read_text(encoding="utf-8").splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(title))
    rows = []
    for line in lines[start + 1 : start + 60]:
        parts = line.split("\t")
        if len(parts) == width and parts[0].isdigit():
            rows.append(parts)
        elif rows and not line.strip():
            break
    return rows


@pytest.mark.skipif(not THESIS.exists(), reason="../shared/thesis.txt is not here")
def test_tables_4_2_and_4_3_match_the_thesis_text() -> None:
    rows = _thesis_rows("Table 4.2", 8)
    assert len(rows) == 35 == len(TABLE_4_2)
    for parts, row in zip(rows, TABLE_4_2, strict=True):
        expected = [float(p) for p in parts]
        got = [
            row.exponent,
            row.height,
            row.test_accuracy_pct,
            row.cv_accuracy_pct,
            row.log2_c,
            row.log2_gamma,
            row.subset_size,
            row.fgm_c,
        ]
        assert got == pytest.approx(expected), parts
    table = _thesis_rows("Table 4.3", 6)
    cells = {
        (n, int(parts[0])): tuple(int(x) for x in cell.split("/"))
        for parts in table
        for n, cell in zip((5, 6, 7, 8, 9), parts[1:], strict=True)
    }
    assert {(n, h): (s, t) for n, h, s, t in TABLE_4_3} == cells


def test_table_4_3_totals_are_table_4_1_feature_dimensions() -> None:
    dims = {(n, h): dim for n, h, _f, _n, _w, dim, _b in TABLE_4_1}
    assert all(dims[(n, h)] == total for n, h, _s, total in TABLE_4_3)
    assert thesis_best_cell(8, 5).test_accuracy_pct == 84.31
    assert max(r.test_accuracy_pct for r in TABLE_4_2) == 84.31


def test_b_grids_are_multiples_of_the_coefficients_per_leaf() -> None:
    assert thesis_b_multiples(8, 5) == (1, 2, 3, 4, 5, 6, 7, 8)
    assert full_grid().b_values(8, 5, 16, 512) == tuple(16 * m for m in range(1, 9))
    assert coarse_grid().b_values(8, 5, 16, 512) == (16, 64)
    assert coarse_grid().b_values(8, 4, 24, 384) == (24,)  # Table 4.1's 24:24:48
    assert SweepGrid("x", (1.0,), (1.0,), (1.0,)).b_values(5, 9, 9, 4608) == (9, 36, 144, 576)
    assert len(coarse_grid().svm_c) == 11
    assert len(full_grid().gamma) == 21


def test_selected_leaves_are_the_leaves_holding_a_selected_coefficient() -> None:
    support = np.zeros(8 * 39, dtype=bool)  # N = 8, h = 3: 39 coefficients per leaf
    support[[0, 38, 39 * 5 + 2]] = True
    assert selected_leaves(256, 3, support) == [0, 5]


def test_sweep_runs_both_protocols_writes_cells_and_resumes(tmp_path: Path) -> None:
    data = write_collection(tmp_path / "data")
    settings = WindowSettings(hop_fraction=0.5)
    sweep = load_sweep_data([data], (5,), settings, TINY, BUDGET, test_courses=("c",))
    assert sweep.test_courses == ("c",)
    out = tmp_path / "out"
    first = run_sweep(sweep, out, grid=TINY, budget=BUDGET, settings=settings, heights=(3,),
                      workers=0, progress=False)  # fmt: skip
    assert (first.computed, first.kept, first.interrupted) == (1, 0, False)
    cell = json.loads((out / "contact" / "sweep" / "cells" / "N5_h3.json").read_text())
    assert (cell["N"], cell["h"], cell["coefficients_per_leaf"], cell["features"]) == (5, 3, 11, 88)
    thesis, honest = cell["protocols"]["thesis"], cell["protocols"]["honest"]
    assert "heldout" not in thesis["chosen"]["tests"]
    assert "heldout" in honest["chosen"]["tests"]
    assert honest["test_courses"] == ["c"]
    assert len(thesis["records"]) == len(TINY.fgm_c)  # one B x two C1
    # Algorithm 1 line 13: the last record with the best test accuracy is kept.
    accuracies = [r["tests"]["test"]["accuracy"] for r in thesis["records"]]
    kept = max(i for i, a in enumerate(accuracies) if a == max(accuracies))
    assert thesis["chosen"]["C1"] == thesis["records"][kept]["C1"]
    scores = [r["cv_balanced_accuracy"] for r in honest["records"]]
    assert honest["chosen"]["cv_balanced_accuracy"] == max(scores)
    for protocol in (thesis, honest):
        chosen = protocol["chosen"]
        assert chosen["selected"] == len(protocol["chosen_support"]) > 0
        assert chosen["active_subsets"] >= 1
        assert chosen["C"] in TINY.svm_c
        assert chosen["gamma"] in TINY.gamma
        for metric in ("accuracy", "balanced_accuracy", "f1", "roc_auc", "prior"):
            assert 0.0 <= chosen["tests"]["test"][metric] <= 1.0
    again = run_sweep(sweep, out, grid=TINY, budget=BUDGET, settings=settings, heights=(3,),
                      workers=0, progress=False)  # fmt: skip
    assert (again.computed, again.kept) == (0, 1)
    assert again.cells[0]["protocols"] == cell["protocols"]
    other = SweepBudget(max_train=70, max_test=120, fgm_max_iterations=2)
    changed = load_sweep_data([data], (5,), settings, TINY, other, test_courses=("c",))
    redo = run_sweep(changed, out, grid=TINY, budget=other, settings=settings, heights=(3,),
                     workers=0, progress=False)  # fmt: skip
    assert redo.computed == 1  # another budget: the kept cell's key no longer matches


def test_ctrl_c_keeps_the_finished_cells_and_the_rerun_resumes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import carote.experiments.contact_sweep as module

    data = write_collection(tmp_path / "data", courses=("a", "b"), episodes=3)
    settings = WindowSettings(hop_fraction=0.5)
    sweep = load_sweep_data([data], (5,), settings, TINY, BUDGET, test_courses=("b",))
    original = module.run_cell
    calls: list[int] = []

    def interrupted_on_second(*args: object, **kwargs: object) -> dict[str, object]:
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return original(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(module, "run_cell", interrupted_on_second)
    out = tmp_path / "out"
    stopped = run_sweep(sweep, out, grid=TINY, budget=BUDGET, settings=settings, heights=(3, 4),
                        workers=0, progress=False)  # fmt: skip
    assert stopped.interrupted
    assert [(c["N"], c["h"]) for c in stopped.cells] == [(5, 3)]
    summary = json.loads(stopped.summary_path.read_text())
    assert (summary["interrupted"], summary["cells_done"], summary["cells_total"]) == (True, 1, 2)
    monkeypatch.setattr(module, "run_cell", original)
    resumed = run_sweep(sweep, out, grid=TINY, budget=BUDGET, settings=settings, heights=(3, 4),
                        workers=0, progress=False)  # fmt: skip
    assert (resumed.kept, resumed.computed, resumed.interrupted) == (1, 1, False)


def test_experiment_writes_tables_baselines_figures_and_the_report(tmp_path: Path) -> None:
    from carote.experiments.contact import ContactRun, run_contact_experiment
    from carote.experiments.report_contact import render_contact_report

    data = write_collection(tmp_path / "data", courses=("a", "b"), episodes=3)
    run = ContactRun(
        data=(str(data),),
        budget=BUDGET,
        settings=WindowSettings(hop_fraction=0.5),
        exponents=(5,),
        heights=(3,),
        test_courses=("b",),
        baseline_cell=(5, 3),
        workers=0,
        progress=False,
        grid=TINY,
    )
    out = tmp_path / "out"
    tables = ["4.1", "4.2", "4.3", "baselines"]
    summary = run_contact_experiment(tables, ["4.4", "4.5", "4.6"], out, run)
    folder = out / "contact"
    assert set(summary["tables"]) == set(tables)
    for name in ("table4_2.md", "table4_3.md", "baselines.md", "fig4_4.png", "fig4_6.png"):
        assert (folder / name).stat().st_size > 0, name
    rows = json.loads((folder / "baselines.json").read_text())["rows"]
    assert [r["model"] for r in rows][:2] == ["peak_threshold", "energy_threshold"]
    assert all(0.0 <= r["h_heldout_balanced_accuracy"] <= 100.0 for r in rows)
    table = json.loads((folder / "table4_2.json").read_text())["rows"][0]
    assert (table["thesis_acc"], table["thesis_B"]) == (81.05, 22)  # Table 4.2, N = 5, h = 3
    markdown = (folder / "table4_2.md").read_text()
    header = next(line for line in markdown.splitlines() if line.startswith("| N |"))
    last = markdown.strip().splitlines()[-1]
    assert last.count("|") == header.count("|")
    assert "|  |" not in last  # every column of the table is filled
    assert summary["headline"]["thesis_best"]["N"] == 5
    page = render_contact_report(out).read_text()
    assert "35 of 35 rows match" in page
    assert "84.31 %" in page


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"max_train": -5}, r"max_train \(--max-train\) must be an integer >= 2"),
        ({"max_test": 0}, r"max_test \(--max-test\) must be an integer >= 2"),
        ({"fgm_max_iterations": 0}, r"fgm_max_iterations \(--fgm-iterations\)"),
        ({"fgm_subproblem_tol": 0.0}, r"fgm_subproblem_tol must be in \(0, 1\)"),
        ({"seed": -1}, r"seed \(--seed\) must be an integer >= 0"),
    ],
)
def test_a_budget_no_cell_could_run_with_is_refused(fields: dict[str, Any], message: str) -> None:
    with pytest.raises(ContactInputError, match=message):
        SweepBudget(**fields)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"exponents": (3,)}, r"--exponents: each value must be in 5\.\.9"),
        ({"heights": ()}, r"--heights: each value must be in 3\.\.9"),
        ({"baseline_cell": (4, 3)}, r"--baseline-cell: N must be in 5\.\.9"),
        ({"workers": -2}, r"--workers must be >= 0"),
    ],
)
def test_a_run_outside_table_4_1_is_refused(fields: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigurationError, match=message):
        ContactRun(data=("unused",), **fields)
