"""Tables 4.2 and 4.3 and the baseline table, ours beside the thesis's, as JSON and Markdown.

Every table puts both protocols side by side: **thesis** (random window split, model kept on
the test split, Algorithm 1 line 13) and **honest** (split by episode, choice on the validation
folds' balanced accuracy, a second test on held-out courses). Accuracies are in %.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from carote.contact.thesis_tables import thesis_best_cell, thesis_selected_features
from carote.experiments._io import write_atomic, write_json

__all__ = ["baseline_rows", "table_4_2_rows", "table_4_3_rows", "write_table"]


def _pct(value: Any) -> float:
    return float("nan") if value is None else round(100.0 * float(value), 2)


def _log2(value: float) -> float:
    return round(math.log2(value), 2) if value > 0 else float("nan")


def _metrics(prefix: str, metrics: dict[str, Any]) -> dict[str, float]:
    return {
        f"{prefix}_accuracy": _pct(metrics.get("accuracy")),
        f"{prefix}_balanced_accuracy": _pct(metrics.get("balanced_accuracy")),
        f"{prefix}_f1": _pct(metrics.get("f1")),
        f"{prefix}_roc_auc": _pct(metrics.get("roc_auc")),
        f"{prefix}_prior": _pct(metrics.get("prior")),
    }


def table_4_2_rows(cells: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (N, h): Table 4.2's best parameters, ours under both protocols, the thesis's."""
    rows = []
    for cell in cells:
        thesis_row = thesis_best_cell(int(cell["N"]), int(cell["h"]))
        row: dict[str, Any] = {
            "N": cell["N"],
            "h": cell["h"],
            "thesis_acc": thesis_row.test_accuracy_pct,
            "thesis_cv": thesis_row.cv_accuracy_pct,
            "thesis_log2_C": thesis_row.log2_c,
            "thesis_log2_gamma": thesis_row.log2_gamma,
            "thesis_B": thesis_row.subset_size,
            "thesis_C1": thesis_row.fgm_c,
            "windows": cell.get("windows_total", cell["windows"]),
            "prior": _pct(cell.get("prior_total", cell["prior"])),
        }
        for protocol in ("thesis", "honest"):
            result = cell["protocols"][protocol]
            chosen = result["chosen"]
            short = "ours_t" if protocol == "thesis" else "ours_h"
            row.update(
                {
                    f"{short}_cv": _pct(chosen["cv_accuracy"]),
                    f"{short}_cv_balanced": _pct(chosen["cv_balanced_accuracy"]),
                    f"{short}_log2_C": _log2(chosen["C"]),
                    f"{short}_log2_gamma": _log2(chosen["gamma"]),
                    f"{short}_B": chosen["B"],
                    f"{short}_C1": chosen["C1"],
                    f"{short}_selected": chosen["selected"],
                    f"{short}_active_subsets": chosen["active_subsets"],
                    f"{short}_fit_s": round(float(result["fit_s"]), 2),
                    f"{short}_train_windows": result["train_windows"],
                    **_metrics(f"{short}_test", chosen["tests"]["test"]),
                }
            )
            if "heldout" in chosen["tests"]:
                row.update(_metrics(f"{short}_heldout", chosen["tests"]["heldout"]))
        rows.append(row)
    return rows


def table_4_3_rows(cells: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Selected / total features per (N, h): the thesis's Table 4.3 and ours (both protocols)."""
    rows = []
    for cell in cells:
        selected, total = thesis_selected_features(int(cell["N"]), int(cell["h"]))
        row: dict[str, Any] = {
            "N": cell["N"],
            "h": cell["h"],
            "thesis_selected": selected,
            "thesis_total": total,
            "total": cell["features"],
        }
        for protocol, short in (("thesis", "ours_t"), ("honest", "ours_h")):
            chosen = cell["protocols"][protocol]["chosen"]
            leaves = cell["selected_leaves"][protocol]
            row.update(
                {
                    f"{short}_selected": chosen["selected"],
                    f"{short}_B": chosen["B"],
                    f"{short}_active_subsets": chosen["active_subsets"],
                    f"{short}_leaves": len(leaves),
                }
            )
        rows.append(row)
    return rows


def baseline_rows(results: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per baseline model: both protocols' test metrics and the held-out courses'."""
    rows = []
    for name, per_protocol in results.items():
        row: dict[str, Any] = {"model": name}
        for protocol, short in (("thesis", "t"), ("honest", "h")):
            result = per_protocol[protocol]
            chosen = result["chosen"]
            row[f"{short}_cv_accuracy"] = _pct(chosen.get("cv_accuracy"))
            row[f"{short}_cv_balanced_accuracy"] = _pct(chosen.get("cv_balanced_accuracy"))
            row[f"{short}_selected"] = chosen.get("selected")
            row[f"{short}_fit_s"] = round(float(result["fit_s"]), 2)
            row.update(_metrics(f"{short}_test", chosen["tests"]["test"]))
            if "heldout" in chosen["tests"]:
                row.update(_metrics(f"{short}_heldout", chosen["tests"]["heldout"]))
        rows.append(row)
    return rows


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return "-" if math.isnan(value) else f"{value:g}"
    return str(value)


def write_table(
    folder: Path,
    stem: str,
    title: str,
    notes: str,
    rows: list[dict[str, Any]],
    columns: Sequence[str],
) -> dict[str, str]:
    """``folder/stem.json`` (every field) and ``folder/stem.md`` (``columns``); their paths."""
    json_path = folder / f"{stem}.json"
    markdown_path = folder / f"{stem}.md"
    write_json(json_path, {"title": title, "rows": rows})
    header = "| " + " | ".join(columns) + " |\n|" + "---|" * len(columns) + "\n"
    body = "\n".join("| " + " | ".join(_cell(r.get(c, "")) for c in columns) + " |" for r in rows)
    write_atomic(markdown_path, f"# {title}\n\n{notes}\n\n{header}{body}\n".encode())
    return {"json": str(json_path), "markdown": str(markdown_path)}
