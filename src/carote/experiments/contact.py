"""Reproduction of the thesis's contact experiment (chapter 4.3): Tables 4.1-4.3, Figures 4.3-4.6.

Table 4.1 ("Data-set organization") lists, for N = 5..9 and h = 3..9, the coefficients per leaf
(#f), the leaves (#n = 2^h), the number of windows, the feature dimension (#f #n) and the B range.
#f, #n and the feature dimension follow from the wavelet-packet tree alone and are recomputed here
(db5, ``mode="symmetric"``); the number of windows depends on the thesis's unpublished data and the
B range is a choice, so both are printed as the thesis gives them. Beside each row we add the depth
that ``pywt.dwt_max_level`` calls useful and the coefficients per leaf of the orthonormal
``"periodization"`` mode, which shows how much of the symmetric expansion is boundary extension.

Tables 4.2, 4.3, the baseline table and Figures 4.3-4.6 need a dataset (``--data``): they come
from Algorithm 1's sweep (:mod:`carote.experiments.contact_sweep`) under the thesis's and the
honest protocol (:mod:`carote.contact.protocols`), written under ``OUT/contact/``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from carote.contact.sweep import SweepBudget, SweepGrid
from carote.contact.thesis_tables import TABLE_4_1
from carote.errors import ConfigurationError
from carote.experiments._io import write_atomic, write_json
from carote.experiments.contact_cli import add_contact_experiment
from carote.experiments.contact_sweep import EXPONENTS, HEIGHTS, WindowSettings

__all__ = [
    "DATA_TABLES",
    "TABLES",
    "THESIS_TABLE_4_1",
    "ContactRun",
    "add_contact_experiment",
    "contact_table_4_1",
    "run_contact_experiment",
    "run_contact_table",
]

TABLES = ("4.1", "4.2", "4.3", "baselines")
#: Tables that need a dataset.
DATA_TABLES = ("4.2", "4.3", "baselines")

#: Table 4.1 of the thesis (transcribed in :mod:`carote.contact.thesis_tables`): (N, h, #f, #n,
#: data-set dim., feature dim., B as MATLAB's start:step:stop).
THESIS_TABLE_4_1 = TABLE_4_1


def contact_table_4_1(wavelet: str = "db5") -> list[dict[str, Any]]:
    """Table 4.1 recomputed beside the thesis's values, one dict per (N, h) row."""
    try:  # the contact extra (PyWavelets) is optional: import it only when the table is asked for
        from carote.contact.wavelet_tree import coefficients_per_leaf, max_useful_height
    except ImportError as exc:  # pragma: no cover - depends on the installed extras
        raise ConfigurationError(
            "the contact experiment needs the 'contact' extra (PyWavelets, scikit-learn): "
            "pip install 'carote[contact]'"
        ) from exc
    rows = []
    for exponent, height, f, n, windows, dimension, b_range in THESIS_TABLE_4_1:
        length = 2**exponent
        ours_f = coefficients_per_leaf(length, height, wavelet, "symmetric")
        ours_n = 2**height
        rows.append(
            {
                "N": exponent,
                "h": height,
                "coefficients_per_leaf": ours_f,
                "coefficients_per_leaf_thesis": f,
                "leaves": ours_n,
                "leaves_thesis": n,
                "feature_dim": ours_f * ours_n,
                "feature_dim_thesis": dimension,
                "windows_thesis": windows,
                "B_thesis": b_range,
                "matches": ours_f == f and ours_n == n and ours_f * ours_n == dimension,
                "useful_depth": max_useful_height(length, wavelet),
                "coefficients_per_leaf_periodization": coefficients_per_leaf(
                    length, height, wavelet, "periodization"
                ),
            }
        )
    return rows


def _markdown(rows: list[dict[str, Any]]) -> str:
    header = (
        "| N | h | #f ours | #f thesis | #n ours | #n thesis | feat. dim ours | feat. dim thesis "
        "| windows (thesis) | B (thesis) | match | useful depth | #f periodization |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = [
        f"| {r['N']} | {r['h']} | {r['coefficients_per_leaf']} | "
        f"{r['coefficients_per_leaf_thesis']} | {r['leaves']} | {r['leaves_thesis']} | "
        f"{r['feature_dim']} | {r['feature_dim_thesis']} | {r['windows_thesis']} | "
        f"{r['B_thesis']} | {'yes' if r['matches'] else 'NO'} | {r['useful_depth']} | "
        f"{r['coefficients_per_leaf_periodization']} |"
        for r in rows
    ]
    matched = sum(r["matches"] for r in rows)
    return (
        "# Table 4.1: data-set organization (db5, mode='symmetric')\n\n"
        f"{matched} of {len(rows)} rows match the thesis (#f, #n and feature dimension). "
        "The window counts depend on the thesis's unpublished data and B is a choice: both are "
        "the thesis's. 'useful depth' is pywt.dwt_max_level(2^N, db5); rows with h above it "
        "decompose mostly boundary extension.\n\n" + header + "\n".join(lines) + "\n"
    )


def run_contact_table(table: str, out: str | Path) -> dict[str, Any]:
    """Write ``tableT.json`` and ``tableT.md`` under OUT/contact/ and return the summary.

    Args:
        table: ``"4.1"``.
        out: Output folder.

    Returns:
        ``{"table", "rows", "matched", "json", "markdown"}``.
    """
    if table != "4.1":
        raise ConfigurationError(
            f"--table {table!r} needs a dataset (--data DIR); without one only 4.1; valid "
            f"tables: {', '.join(TABLES)}"
        )
    rows = contact_table_4_1()
    folder = Path(out) / "contact"
    stem = "table" + table.replace(".", "_")
    json_path = folder / f"{stem}.json"
    markdown_path = folder / f"{stem}.md"
    matched = sum(bool(r["matches"]) for r in rows)
    write_json(json_path, {"table": table, "matched": matched, "rows": rows})
    write_atomic(markdown_path, _markdown(rows).encode())
    return {
        "table": table,
        "rows": len(rows),
        "matched": matched,
        "json": str(json_path),
        "markdown": str(markdown_path),
    }


@dataclass(frozen=True)
class ContactRun:
    """Settings of one ``carote experiment contact`` run beyond the tables and figures asked.

    Attributes:
        data: Dataset folders or collections.
        full: The thesis's full grid instead of the coarse default.
        budget: Subsampling and FGM budget of every cell.
        settings: How windows are cut.
        exponents: N values of the sweep.
        heights: h values of the sweep.
        test_courses: Held-out courses (None: a seeded draw of 30 % of the courses).
        baseline_cell: (N, h) of the baseline table.
        workers: Local Dask workers (0: serial; None: one per core).
        scheduler: Address of an existing Dask scheduler.
        progress: Show progress bars.
        grid: A grid of one's own instead of the coarse or full one (tests, studies).
    """

    data: tuple[str, ...]
    full: bool = False
    budget: SweepBudget = field(default_factory=SweepBudget)
    settings: WindowSettings = field(default_factory=WindowSettings)
    exponents: tuple[int, ...] = EXPONENTS
    heights: tuple[int, ...] = HEIGHTS
    test_courses: tuple[str, ...] | None = None
    baseline_cell: tuple[int, int] = (8, 5)
    workers: int | None = None
    scheduler: str | None = None
    progress: bool = True
    grid: SweepGrid | None = None

    def __post_init__(self) -> None:
        """Refuse cells outside the thesis's Table 4.1 and a bad worker count (before any work).

        Raises:
            ConfigurationError: Naming the option and the valid range.
        """
        for option, values, valid in (
            ("--exponents", self.exponents, EXPONENTS),
            ("--heights", self.heights, HEIGHTS),
        ):
            if not values or any(v not in valid for v in values):
                raise ConfigurationError(
                    f"{option}: each value must be in {valid[0]}..{valid[-1]} (the rows of "
                    f"Table 4.1), got {list(values)}"
                )
        n, h = self.baseline_cell
        if n not in EXPONENTS or h not in HEIGHTS:
            raise ConfigurationError(
                f"--baseline-cell: N must be in {EXPONENTS[0]}..{EXPONENTS[-1]} and h in "
                f"{HEIGHTS[0]}..{HEIGHTS[-1]}, got {n},{h}"
            )
        if self.workers is not None and self.workers < 0:
            raise ConfigurationError(f"--workers must be >= 0, got {self.workers}")


TABLE_4_2_COLUMNS = (
    "N", "h", "windows", "prior",
    "thesis_acc", "ours_t_test_accuracy", "thesis_cv", "ours_t_cv",
    "thesis_log2_C", "ours_t_log2_C", "thesis_log2_gamma", "ours_t_log2_gamma",
    "thesis_B", "ours_t_B", "thesis_C1", "ours_t_C1",
    "ours_t_test_balanced_accuracy", "ours_t_test_f1", "ours_t_test_roc_auc", "ours_t_test_prior",
    "ours_h_cv_balanced", "ours_h_test_accuracy", "ours_h_test_balanced_accuracy",
    "ours_h_heldout_accuracy", "ours_h_heldout_balanced_accuracy", "ours_h_heldout_f1",
    "ours_h_heldout_roc_auc", "ours_h_heldout_prior", "ours_h_B", "ours_h_C1",
    "ours_h_selected", "ours_h_active_subsets", "ours_t_fit_s", "ours_h_fit_s",
)  # fmt: skip

TABLE_4_3_COLUMNS = (
    "N", "h", "thesis_selected", "thesis_total", "total",
    "ours_t_selected", "ours_t_B", "ours_t_active_subsets", "ours_t_leaves",
    "ours_h_selected", "ours_h_B", "ours_h_active_subsets", "ours_h_leaves",
)  # fmt: skip

BASELINE_COLUMNS = (
    "model",
    "t_test_accuracy", "t_test_balanced_accuracy", "t_test_f1", "t_test_roc_auc", "t_test_prior",
    "h_cv_balanced_accuracy", "h_test_accuracy", "h_test_balanced_accuracy",
    "h_heldout_accuracy", "h_heldout_balanced_accuracy", "h_heldout_f1", "h_heldout_roc_auc",
    "h_heldout_prior", "h_selected", "h_fit_s",
)  # fmt: skip

PROTOCOL_NOTE = (
    "Columns `ours_t_*` / `t_*`: the thesis protocol (random 70/30 window split, k-fold CV for "
    "(C, gamma) on the training windows, (B, C1) kept on the *test* accuracy, Algorithm 1 line "
    "13). Columns `ours_h_*` / `h_*`: the honest protocol (held-out courses never trained on; the "
    "other courses split 70/30 by episode; folds grouped by episode; every choice on the "
    "validation folds' balanced accuracy; `test` = held-out episodes, `heldout` = held-out "
    "courses). Accuracies, F1, ROC-AUC and priors (contact share of the test windows) in %."
)


def _budget_note(run: ContactRun, grid: SweepGrid, summary: dict[str, Any]) -> str:
    budget = run.budget
    return (
        f"Data: {', '.join(run.data)} ({summary['episodes']} episodes; courses "
        f"{', '.join(summary['courses'])}; held out: {', '.join(summary['test_courses'])}). "
        f"Grid {grid.name}: C1 = 2^({_exponents(grid.fgm_c)}), C = 2^({_exponents(grid.svm_c)}), "
        f"gamma = 2^({_exponents(grid.gamma)}), B = {grid.b_rule} multiples of #f. Budget per "
        f"cell: at most {budget.max_train} training and {budget.max_test} test windows drawn per "
        f"split, FGM <= {budget.fgm_max_iterations} subsets, subproblem tol "
        f"{budget.fgm_subproblem_tol:g}. Windows: hop {run.settings.hop_fraction:g} L, decimation "
        f"{run.settings.decimation}, label threshold {run.settings.threshold:g}."
    )


def _exponents(values: tuple[float, ...]) -> str:
    import math

    exps = [round(math.log2(v)) for v in values]
    step = exps[1] - exps[0] if len(exps) > 1 else 1
    return f"{exps[0]}..{exps[-1]} step {step}"


def run_contact_experiment(
    tables: Sequence[str], figures: Sequence[str], out: str | Path, run: ContactRun | None
) -> dict[str, Any]:
    """Write the tables and figures asked under ``OUT/contact/``; return the summary.

    Table 4.1 needs no data; every other table and figure runs (or resumes) the sweep on
    ``run.data``. The summary (``OUT/contact/summary.json``) holds the best cells, the numbers
    the report compares with the thesis's claims and the paths written.

    Raises:
        ConfigurationError: An unknown table or figure, or a data table without ``--data``.
    """
    from carote.experiments.contact_figures import FIGURES

    unknown = [t for t in tables if t not in TABLES] + [f for f in figures if f not in FIGURES]
    if unknown:
        raise ConfigurationError(
            f"unknown table or figure {unknown[0]!r}; tables: {', '.join(TABLES)}; figures: "
            f"{', '.join(FIGURES)}"
        )
    folder = Path(out) / "contact"
    summary: dict[str, Any] = {"tables": {}, "figures": {}}
    if "4.1" in tables:
        summary["tables"]["4.1"] = run_contact_table("4.1", out)
    needs_data = [t for t in tables if t in DATA_TABLES] + list(figures)
    if not needs_data:
        return summary
    if run is None or not run.data:
        raise ConfigurationError(
            f"--table/--figure {needs_data[0]} needs a dataset: --data DIR (valid without data: "
            "--table 4.1)"
        )
    from carote.experiments.contact_outputs import write_data_outputs

    outputs = write_data_outputs(tables, figures, folder, run)
    summary["tables"].update(outputs.pop("tables"))
    summary["figures"].update(outputs.pop("figures"))
    summary.update(outputs)
    write_json(folder / "summary.json", summary)
    return summary
