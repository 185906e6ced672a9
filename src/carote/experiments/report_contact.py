"""``carote report contact --out DIR``: the thesis's chapter-4 claims beside our numbers (HTML).

Reads ``OUT/contact/summary.json`` (written by ``carote experiment contact``) and renders
``OUT/contact/report_contact.html``: one row per claim, the thesis's number, ours, and whether
the claim holds; a failed claim says so. The tables and figures found are linked and shown.
"""

from __future__ import annotations

import html
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from carote.errors import CaroteError
from carote.experiments._io import read_result, write_atomic

__all__ = ["Claim", "ContactSummaryError", "claims", "render_contact_report"]


class ContactSummaryError(CaroteError):
    """``OUT/contact/summary.json`` is missing, unreadable, or lacks what the report needs."""


@dataclass(frozen=True)
class Claim:
    """One row of the report.

    Attributes:
        text: The claim (the thesis's words where it has them, or the issue's target).
        thesis: The thesis's number, as shown.
        ours: Our number, as shown.
        holds: Whether the claim holds on our number (None: not judged, context only).
    """

    text: str
    thesis: str
    ours: str
    holds: bool | None


def _fmt(value: Any, unit: str = " %") -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{float(value):.2f}{unit}"


def _get(summary: dict[str, Any], *keys: str) -> Any:
    value: Any = summary
    for key in keys:
        if not isinstance(value, dict) or key not in value:
            return None
        value = value[key]
    return value


def _holds(value: Any, test: Callable[[float], bool]) -> bool | None:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    return bool(test(float(value)))


def claims(summary: dict[str, Any]) -> list[Claim]:
    """The report's rows from a contact summary (rows whose data are absent are left out)."""
    rows: list[Claim] = []
    table = _get(summary, "tables", "4.1")
    if table:
        rows.append(
            Claim(
                "Table 4.1: coefficients per leaf, leaves and feature dimension for N = 5..9, "
                "h = 3..9 (db5)",
                "35 rows",
                f"{table['matched']} of {table['rows']} rows match",
                table["matched"] == table["rows"],
            )
        )
    best = _get(summary, "headline", "thesis_best")
    honest = _get(summary, "headline", "honest_best")
    if best:
        rows += [
            Claim(
                "Best test accuracy (thesis protocol, model kept on the test split) >= 84.31 %",
                "84.31 % (N = 8, h = 5)",
                f"{_fmt(best['test_accuracy_pct'])} (N = {best['N']}, h = {best['h']}); "
                f"test prior {_fmt(best['test_prior_pct'])}, majority rate "
                f"{_fmt(best['majority_pct'])}",
                _holds(best["test_accuracy_pct"], lambda v: v >= 84.31),
            ),
            Claim(
                "The best accuracy beats predicting the majority class (the thesis gives no prior)",
                "not stated",
                f"{_fmt(best['test_accuracy_pct'])} vs majority {_fmt(best['majority_pct'])}",
                _holds(best["test_accuracy_pct"] - best["majority_pct"], lambda v: v > 0.0),
            ),
            Claim(
                "Its 5-fold CV accuracy",
                "82.87 %",
                _fmt(best["cv_accuracy_pct"]),
                None,
            ),
            Claim(
                "The best cell is N = 8, h = 5",
                "N = 8, h = 5",
                f"N = {best['N']}, h = {best['h']}",
                (best["N"], best["h"]) == (8, 5),
            ),
            Claim(
                "Selected features of the best cell: 96 of 512 (3 active subsets of B = 32)",
                "96 / 512",
                f"{best['selected']} / {best['features']} ({best['active_subsets']} active "
                f"subsets of B = {best['B']})",
                None,
            ),
            Claim(
                "WPD feature extraction fast enough for real time: 0.1145 s on average",
                "0.1145 s",
                f"{1e6 * best['wpd_s_per_window']:.1f} us per window (batched)",
                _holds(best["wpd_s_per_window"], lambda v: v <= 0.1145),
            ),
        ]
    test_range = _get(summary, "headline", "thesis_protocol_test_range_pct")
    if test_range:
        rows.append(
            Claim(
                "Table 4.2's test accuracies span 77.35-84.31 %",
                "77.35-84.31 %",
                f"{_fmt(test_range[0])}-{_fmt(test_range[1])}",
                None,
            )
        )
    if honest:
        rows += [
            Claim(
                "Honest protocol, held-out courses: balanced accuracy >= 90 % (WPD + FGM + RBF "
                "SVM; issue 12 target)",
                "not measured (no such test in the thesis)",
                f"{_fmt(honest['heldout_balanced_accuracy_pct'])} (N = {honest['N']}, h = "
                f"{honest['h']}, chosen on grouped folds; held-out prior "
                f"{_fmt(honest['heldout_prior_pct'])})",
                _holds(honest["heldout_balanced_accuracy_pct"], lambda v: v >= 90.0),
            ),
            Claim(
                "Honest protocol, held-out episodes of the training courses: balanced accuracy",
                "-",
                _fmt(honest["test_balanced_accuracy_pct"]),
                None,
            ),
        ]
    baselines = _get(summary, "baselines")
    if baselines:
        cell = _get(summary, "run", "baseline_cell") or ["?", "?"]

        def heldout(name: str) -> Any:
            return _get(baselines, name, "honest", "heldout", "balanced_accuracy")

        extras = heldout("fgm_rbf_svm_extras")
        plain = heldout("fgm_rbf_svm")
        rows.append(
            Claim(
                f"With the terrain features (flipper angle and rate, base roll and pitch rates, "
                f"track speed): held-out courses balanced accuracy >= 95 % (N = {cell[0]}, "
                f"h = {cell[1]}; issue 12 target)",
                "suggested as future work (4.3: 'additional features ... should be also taken "
                "into account')",
                f"{_fmt(None if extras is None else 100 * extras)} with, "
                f"{_fmt(None if plain is None else 100 * plain)} without",
                _holds(None if extras is None else 100 * extras, lambda v: v >= 95.0),
            )
        )
        if extras is not None and plain is not None:
            rows.append(
                Claim(
                    "'The analysis of the residual is not enough': the terrain features improve "
                    "the held-out courses balanced accuracy",
                    "claimed, not measured",
                    f"{_fmt(100 * (extras - plain), ' points')}",
                    extras > plain,
                )
            )
        best_name = max(baselines, key=lambda n: -1.0 if heldout(n) is None else float(heldout(n)))
        rows.append(
            Claim(
                "WPD + FGM + RBF SVM is the best model on the held-out courses (among the "
                "baselines, residual and extras)",
                "-",
                f"best: {best_name} ({_fmt(100 * float(heldout(best_name) or 0.0))})",
                best_name in ("fgm_rbf_svm", "fgm_rbf_svm_extras"),
            )
        )
    return rows


def _verdict(holds: bool | None) -> str:
    if holds is None:
        return "<td>context</td>"
    return "<td class=ok>holds</td>" if holds else "<td class=no>does not hold</td>"


def render_contact_report(out: str | Path) -> Path:
    """Write ``OUT/contact/report_contact.html``; returns its path.

    Raises:
        ContactSummaryError: No readable ``OUT/contact/summary.json`` (run the experiment first).
    """
    folder = Path(out) / "contact"
    path = folder / "summary.json"
    if not path.exists():
        raise ContactSummaryError(
            f"{str(path)!r}: no contact summary; run 'carote experiment contact --table 4.1 4.2 "
            f"4.3 baselines --figure 4.3 4.4 4.5 4.6 --data DIR --out {out}' first"
        )
    try:
        summary = read_result(path, ("tables",))
    except CaroteError as exc:
        raise ContactSummaryError(str(exc)) from exc
    rows = "".join(
        f"<tr><td>{html.escape(c.text)}</td><td>{html.escape(c.thesis)}</td>"
        f"<td>{html.escape(c.ours)}</td>{_verdict(c.holds)}</tr>"
        for c in claims(summary)
    )
    failed = [c.text for c in claims(summary) if c.holds is False]
    failed_text = (
        "<p class=no><b>Claims that do not hold:</b> " + html.escape("; ".join(failed)) + "</p>"
        if failed
        else "<p class=ok>Every judged claim holds.</p>"
    )
    data = _get(summary, "run", "data")
    sweep = _get(summary, "sweep") or {}
    context = (
        f"<p>Data: {html.escape(', '.join(data))}; {sweep.get('episodes', '?')} episodes, courses "
        f"{html.escape(', '.join(sweep.get('courses', [])))}; held-out courses "
        f"{html.escape(', '.join(sweep.get('test_courses', [])))}; "
        f"{sweep.get('cells_done', '?')} of {sweep.get('cells_total', '?')} cells; grid "
        f"{html.escape(str(_get(sweep, 'grid', 'name')))}; "
        f"{'interrupted' if summary.get('interrupted') else 'complete'}.</p>"
        if data
        else ""
    )
    links = "".join(
        f"<li><a href='{html.escape(Path(info['markdown']).name)}'>Table {html.escape(name)}</a></li>"
        for name, info in summary.get("tables", {}).items()
        if isinstance(info, dict) and "markdown" in info
    )
    images = "".join(
        f"<h3>Figure {html.escape(name)}</h3>"
        + "".join(
            f"<img src='{html.escape(str(Path(p).relative_to(folder)))}' style='max-width:100%'>"
            for p in paths
            if Path(p).is_relative_to(folder)
        )
        for name, paths in summary.get("figures", {}).items()
    )
    page = (
        "<!doctype html><html><head><meta charset='utf-8'><title>CAROTE: chapter 4</title>"
        "<style>body{font-family:sans-serif;max-width:1200px;margin:auto}table{border-collapse:"
        "collapse}td,th{border:1px solid #999;padding:4px 8px}.ok{color:green}.no{color:#b00}"
        "</style></head><body><h1>Flipper contact classification: thesis vs CAROTE</h1>"
        + context
        + "<p><b>Protocols.</b> <i>Thesis</i>: random 70/30 split of the windows, model kept on "
        "the test split (Algorithm 1, line 13). <i>Honest</i>: held-out courses never trained "
        "on, the other courses split by episode, choices on grouped validation folds only.</p>"
        + failed_text
        + "<table><tr><th>claim</th><th>thesis</th><th>ours</th><th>verdict</th></tr>"
        + rows
        + "</table><ul>"
        + links
        + "</ul>"
        + images
        + "</body></html>"
    )
    target = folder / "report_contact.html"
    write_atomic(target, page.encode())
    return target
