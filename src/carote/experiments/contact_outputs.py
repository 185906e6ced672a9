"""The data-driven outputs of ``carote experiment contact``: sweep, tables, baselines, figures.

:func:`write_data_outputs` loads the dataset's windows once, runs (or resumes) the sweep, then
writes what was asked under ``OUT/contact/``: ``table4_2.{json,md}``, ``table4_3.{json,md}``,
``baselines.{json,md}``, ``fig4_3/``, ``fig4_4.png``, ``fig4_5.png``, ``fig4_6.png``, and returns
the numbers the report compares with the thesis (best cells, targets).
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from carote.contact.baselines import BASELINES, run_baselines
from carote.contact.sweep import coarse_grid, full_grid
from carote.errors import ConfigurationError
from carote.experiments._io import read_json, write_json
from carote.experiments.contact_figures import (
    best_cell,
    cell_value,
    figure_4_3,
    figure_4_6,
    figure_accuracy,
)
from carote.experiments.contact_sweep import load_sweep_data, run_sweep, sweep_key
from carote.experiments.contact_tables import (
    baseline_rows,
    table_4_2_rows,
    table_4_3_rows,
    write_table,
)

if TYPE_CHECKING:
    from carote.experiments.contact import ContactRun

__all__ = ["TARGETS", "write_data_outputs"]

#: Issue 12's targets [%].
TARGETS = {
    "thesis_best_test_accuracy": 84.31,
    "honest_heldout_balanced_accuracy": 90.0,
    "honest_heldout_balanced_accuracy_extras": 95.0,
}


def _baselines(
    sweep: Any, run: ContactRun, grid: Any, key: str, folder: Path, compute: bool = True
) -> dict[str, dict[str, Any]] | None:
    n, h = run.baseline_cell
    if n not in sweep.windows:
        raise ConfigurationError(
            f"--baseline-cell N = {n} is not among the sweep's N ({sorted(sweep.windows)})"
        )
    path = folder / "baselines" / f"N{n}_h{h}.json"
    cell_key = hashlib.sha256(f"{key}/{n}/{h}/{','.join(BASELINES)}/1".encode()).hexdigest()[:16]
    kept = read_json(path)
    if isinstance(kept, dict) and kept.get("key") == cell_key:
        results: dict[str, dict[str, Any]] = kept["results"]
        return results
    if not compute:
        return None
    start = time.perf_counter()
    from threadpoolctl import threadpool_limits  # type: ignore[import-untyped]

    with threadpool_limits(1):  # as in the sweep's tasks: one BLAS / OpenMP thread
        results = run_baselines(sweep.windows[n], h, grid, run.budget, sweep.splits[n])
    write_json(
        path,
        {
            "key": cell_key,
            "N": n,
            "h": h,
            "results": results,
            "elapsed_s": time.perf_counter() - start,
        },
    )
    return results


def _headline(cells: Sequence[dict[str, Any]]) -> dict[str, Any]:
    thesis = best_cell(cells, "thesis")
    honest = best_cell(cells, "honest")
    t_chosen = thesis["protocols"]["thesis"]["chosen"]
    h_chosen = honest["protocols"]["honest"]["chosen"]
    return {
        "thesis_best": {
            "N": thesis["N"],
            "h": thesis["h"],
            "test_accuracy_pct": cell_value(thesis, "thesis", "test"),
            "cv_accuracy_pct": cell_value(thesis, "thesis", "cv"),
            "test_balanced_accuracy_pct": cell_value(thesis, "thesis", "test_balanced"),
            "test_prior_pct": 100.0 * t_chosen["tests"]["test"]["prior"],
            "majority_pct": 100.0 * t_chosen["tests"]["test"]["majority"],
            "selected": t_chosen["selected"],
            "features": thesis["features"],
            "active_subsets": t_chosen["active_subsets"],
            "B": t_chosen["B"],
            "C1": t_chosen["C1"],
            "C": t_chosen["C"],
            "gamma": t_chosen["gamma"],
            "leaves": thesis["selected_leaves"]["thesis"],
            "wpd_s_per_window": thesis["wpd_s_per_window"],
        },
        "honest_best": {
            "N": honest["N"],
            "h": honest["h"],
            "cv_balanced_accuracy_pct": cell_value(honest, "honest", "cv_balanced"),
            "test_balanced_accuracy_pct": cell_value(honest, "honest", "test_balanced"),
            "heldout_balanced_accuracy_pct": cell_value(honest, "honest", "heldout_balanced"),
            "heldout_accuracy_pct": cell_value(honest, "honest", "heldout"),
            "heldout_prior_pct": 100.0 * h_chosen["tests"]["heldout"]["prior"],
            "selected": h_chosen["selected"],
            "features": honest["features"],
            "active_subsets": h_chosen["active_subsets"],
        },
        "thesis_protocol_test_range_pct": [
            min(cell_value(c, "thesis", "test") for c in cells),
            max(cell_value(c, "thesis", "test") for c in cells),
        ],
        "thesis_8_5_present": any((c["N"], c["h"]) == (8, 5) for c in cells),
    }


def write_data_outputs(
    tables: Sequence[str], figures: Sequence[str], folder: Path, run: ContactRun
) -> dict[str, Any]:
    """Sweep, then the tables and figures asked (module docstring); the summary's data part."""
    grid = run.grid or (full_grid() if run.full else coarse_grid())
    start = time.perf_counter()
    sweep = load_sweep_data(
        run.data, run.exponents, run.settings, grid, run.budget, run.test_courses
    )
    outcome = run_sweep(
        sweep,
        folder.parent,
        grid=grid,
        budget=run.budget,
        settings=run.settings,
        heights=run.heights,
        workers=run.workers,
        scheduler=run.scheduler,
        progress=run.progress,
    )
    sweep_summary = json.loads(outcome.summary_path.read_text())
    from carote.experiments.contact import (
        BASELINE_COLUMNS,
        PROTOCOL_NOTE,
        TABLE_4_2_COLUMNS,
        TABLE_4_3_COLUMNS,
        _budget_note,
    )

    note = PROTOCOL_NOTE + "\n\n" + _budget_note(run, grid, sweep_summary)
    if outcome.interrupted:
        note += (
            f"\n\n**Interrupted**: {len(outcome.cells)} of {sweep_summary['cells_total']} cells."
        )
    written: dict[str, Any] = {}
    cells = list(outcome.cells)
    if "4.2" in tables and cells:
        written["4.2"] = write_table(
            folder,
            "table4_2",
            "Table 4.2: best parameters per (N, h), thesis beside ours",
            note,
            table_4_2_rows(cells),
            TABLE_4_2_COLUMNS,
        )
    if "4.3" in tables and cells:
        written["4.3"] = write_table(
            folder,
            "table4_3",
            "Table 4.3: features selected out of the total, thesis beside ours",
            note,
            table_4_3_rows(cells),
            TABLE_4_3_COLUMNS,
        )
    baselines: dict[str, Any] | None = None
    if "baselines" in tables:  # after an interrupt, only a baseline table already computed
        baselines = _baselines(
            sweep,
            run,
            grid,
            sweep_key(sweep, run.settings, grid, run.budget),
            folder,
            compute=not outcome.interrupted,
        )
    if baselines is not None:
        n, h = run.baseline_cell
        written["baselines"] = write_table(
            folder,
            "baselines",
            f"Baselines at N = {n}, h = {h}: same windows, same splits",
            note,
            baseline_rows(baselines),
            BASELINE_COLUMNS,
        )
    drawn: dict[str, list[str]] = {}
    if cells:
        if "4.4" in figures or "4.5" in figures:
            for figure in ("4.4", "4.5"):
                if figure in figures:
                    path = folder / f"fig{figure.replace('.', '_')}.png"
                    figure_accuracy(cells, figure, path)
                    drawn[figure] = [str(path)]
        if "4.6" in figures:
            best = best_cell(cells, "thesis")
            path = folder / "fig4_6.png"
            figure_4_6(
                int(best["N"]),
                int(best["h"]),
                best["selected_leaves"]["thesis"],
                path,
                "Figure 4.6: WPD tree of the best test accuracy (thesis protocol)",
            )
            drawn["4.6"] = [str(path)]
    if "4.3" in figures:
        drawn["4.3"] = [str(p) for p in figure_4_3(sweep.episodes[0].path, folder / "fig4_3")]
    result: dict[str, Any] = {
        "sweep": {k: v for k, v in sweep_summary.items() if k != "key"},
        "tables": written,
        "figures": drawn,
        "targets": TARGETS,
        "run": {
            "data": list(run.data),
            "full": run.full,
            "budget": asdict(run.budget),
            "settings": asdict(run.settings),
            "baseline_cell": list(run.baseline_cell),
        },
        "elapsed_s": time.perf_counter() - start,
        "interrupted": outcome.interrupted,
    }
    if cells:
        result["headline"] = _headline(cells)
    if baselines is not None:
        result["baselines"] = {
            name: {
                protocol: {
                    "test": per[protocol]["chosen"]["tests"]["test"],
                    "heldout": per[protocol]["chosen"]["tests"].get("heldout"),
                }
                for protocol in per
            }
            for name, per in baselines.items()
        }
    return result
