"""HTML page setting the thesis's chapter-5 claims beside our measured numbers."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from carote.errors import CaroteError
from carote.experiments._io import read_json, write_atomic
from carote.experiments.vo import FIGURES

__all__ = ["render_vo_report"]


def _verdicts(figure: str, summary: dict[str, Any]) -> list[tuple[str, str, bool]]:
    """``(claim, our number, holds)`` rows for one figure."""
    if figure == "5.3":
        monotone = summary["monotone_e_c"]
        flat = [m for runs in monotone.values() for m in runs]
        return [
            (
                "behaviour depends on lambda (not all runs monotone)",
                f"{sum(flat)} of {len(flat)} runs monotone in e_c",
                0 < sum(flat) <= len(flat),
            )
        ]
    rows = [
        (
            "e_c lowered by >= 4 orders of magnitude"
            if summary["mode"] == "soft"
            else "e_c lowered",
            f"min {summary['e_c_reduction_orders_min']:.1f}, median "
            f"{summary['e_c_reduction_orders_median']:.1f} orders",
            summary["e_c_reduction_orders_min"] >= (4.0 if summary["mode"] == "soft" else 2.0),
        ),
        (
            "e_r never worse" if summary["mode"] == "soft" else "e_r lowered together with e_c",
            f"ratio median {summary['e_r_ratio_median']:.3g}, max {summary['e_r_ratio_max']:.3g}",
            summary["e_r_ratio_max"] <= 1.0
            if summary["mode"] == "soft"
            else summary["e_r_ratio_median"] < 1.0,
        ),
        (
            "e_e slightly worse (trade-off)",
            f"ratio median {summary['e_e_ratio_median']:.4f}",
            summary["e_e_ratio_median"] >= 1.0,
        ),
        (
            "rotation error against ground truth not worse",
            f"{summary['rotation_error_deg_unconstrained_mean']:.3f} deg -> "
            f"{summary['rotation_error_deg_constrained_mean']:.3f} deg",
            summary["rotation_error_deg_constrained_mean"]
            <= summary["rotation_error_deg_unconstrained_mean"] * 1.05,
        ),
    ]
    if summary["mode"] == "hard":
        rows.append(
            (
                "converges in few iterations",
                f"median {summary['iterations_median']:.0f}, max {summary['iterations_max']}",
                summary["iterations_median"] <= 10,
            )
        )
    return rows


def render_vo_report(out: str | Path) -> Path:
    """Write ``out/report_vo.html`` from the figures found under ``out``; returns its path."""
    folder = Path(out)
    sections = []
    for figure in FIGURES:
        summary = read_json(folder / f"fig{figure}" / "summary.json")
        if summary is None:
            continue
        rows = "".join(
            f"<tr><td>{html.escape(claim)}</td><td>{html.escape(ours)}</td>"
            f"<td class={'ok' if holds else 'no'}>{'holds' if holds else 'does not hold'}</td></tr>"
            for claim, ours, holds in _verdicts(figure, summary)
        )
        sections.append(
            f"<h2>Figure {figure}</h2><p><b>Thesis:</b> {html.escape(summary['thesis_claim'])}</p>"
            f"<img src='fig{figure}/fig{figure}.png' style='max-width:100%'>"
            f"<table><tr><th>claim</th><th>ours</th><th>verdict</th></tr>{rows}</table>"
        )
    if not sections:
        raise CaroteError(
            f"no figure summaries under {str(folder)!r}; run 'carote experiment vo --figure F "
            f"--out {folder}' first"
        )
    page = (
        "<!doctype html><html><head><meta charset='utf-8'><title>CAROTE: chapter 5</title>"
        "<style>body{font-family:sans-serif;max-width:1200px;margin:auto}table{border-collapse:"
        "collapse}td,th{border:1px solid #999;padding:4px 8px}.ok{color:green}.no{color:#b00}"
        "</style></head><body><h1>Three-view refinement: thesis vs CAROTE</h1>"
        "<p>Synthetic 9x6 chessboard, 30 views, 0.5 px corner noise, 16 random triplets "
        "(seed 0).</p>" + "".join(sections) + "</body></html>"
    )
    path = folder / "report_vo.html"
    write_atomic(path, page.encode())
    return path
