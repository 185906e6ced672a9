"""``carote report carote``: the contact-aware loop's runs side by side (issue 15, section 3).

The page reads what ``carote experiment carote`` wrote under one folder:

- every ``carote_NAME/summary.json`` (one scenario): a table of the issue's per-run fields with
  the **unaware**, **aware** and **oracle** runs in three columns, the scenario's targets, and
  its ``carote.png`` (contact force, residual and clearance over time, the three runs
  overlaid);
- every ``carote_random_SEED_N/summary.json`` (a battery): the section-4 targets over the
  battery, measured value beside the target, and one row per scenario.

Nothing is recomputed: the page shows the numbers of the result files, and a malformed result
file is an error (:class:`carote.errors.ResultFileError`) rather than a row left out.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from carote.errors import CaroteError, ResultFileError
from carote.experiments._io import read_result, write_atomic
from carote.experiments.orbit_scenarios import natural_key

__all__ = ["RUN_FIELDS", "read_carote_summary", "render_carote_report"]

#: The three runs of a scenario, in the page's column order.
_MODES = ("unaware", "aware", "oracle")

#: Per-run fields shown, with their labels (issue 15, section 3).
RUN_FIELDS: tuple[tuple[str, str], ...] = (
    ("contacts", "contacts (true, > 0.5 N)"),
    ("peak_contact_force_n", "peak contact force [N]"),
    ("peak_force_after_reaction_n", "peak force after the first 20 ms of each contact [N]"),
    ("contact_impulse_ns", "contact impulse [N s]"),
    ("time_in_contact_s", "time in contact, total [s]"),
    ("time_in_contact_max_s", "longest contact [s]"),
    ("detection_delay_s", "detection delay per contact [s]"),
    ("isolation_correct", "isolation correct per contact"),
    ("false_reactions", "false reactions"),
    ("resume_time_s", "resume time [s]"),
    ("rcm_error_rms_m", "RCM error RMS [m]"),
    ("tip_error_final_m", "final tip error [m]"),
    ("finished", "finished (final tip error <= 1 cm)"),
    ("min_clearance_unseen_m", "smallest clearance from the unseen obstacles [m]"),
    ("joint_limit_violations", "joint-limit violations (physics steps)"),
    ("velocity_limit_violations", "velocity-limit violations (physics steps)"),
)


def read_carote_summary(path: Path) -> dict[str, Any]:
    """One scenario's ``summary.json``, checked for the fields the page shows.

    Raises:
        ResultFileError: Not a JSON object, no ``runs`` with the three modes, or a mode's
            entry is not an object.
    """
    summary = read_result(path, ("scenario", "runs"))
    runs = summary["runs"]
    if not isinstance(runs, dict) or any(not isinstance(runs.get(m), dict) for m in _MODES):
        raise ResultFileError(f"{path}: runs must hold the objects {', '.join(_MODES)}")
    return summary


def _format(value: object) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list):
        return ", ".join(_format(v) for v in value) if value else "none"
    return str(value)


def _runs_table(runs: dict[str, Any]) -> str:
    head = "".join(f"<th>{m}</th>" for m in _MODES)
    rows = "".join(
        f"<tr><td>{html.escape(label)}</td>"
        + "".join(f"<td>{html.escape(_format(runs[m].get(key)))}</td>" for m in _MODES)
        + "</tr>"
        for key, label in RUN_FIELDS
    )
    return f"<table><tr><th>per run</th>{head}</tr>{rows}</table>"


def _targets_table(met: dict[str, Any]) -> str:
    rows = [
        (
            "peak force unaware / aware >= 5 (smallest ratio; median)",
            f"{_format(met.get('peak_force_ratio_min'))}; "
            f"{_format(met.get('peak_force_ratio_median'))}",
            met.get("peak_force_ratio_met"),
        ),
        (
            "time in contact <= 100 ms per contact (longest)",
            _format(met.get("time_in_contact_max_s")),
            met.get("time_in_contact_met"),
        ),
        (
            "finishes wherever the oracle does, >= 90 %",
            f"{_format(met.get('aware_finished_where_oracle_did'))} of "
            f"{_format(met.get('oracle_finished'))} ({_format(met.get('finish_rate'))})",
            met.get("finish_rate_met"),
        ),
        (
            "0 joint or velocity limit violations (aware)",
            _format(met.get("aware_limit_violations")),
            met.get("limit_violations_met"),
        ),
    ]
    body = "".join(
        f"<tr><td>{html.escape(label)}</td><td>{html.escape(value)}</td>"
        f"<td>{'met' if holds else '<b>missed</b>'}</td></tr>"
        for label, value, holds in rows
    )
    if "peak_force_after_reaction_ratio_median" in met:
        value = _format(met["peak_force_after_reaction_ratio_median"])
        body += (
            "<tr><td>peak force after each contact's first 20 ms, unaware / aware (median)</td>"
            f"<td>{html.escape(value)}</td><td>not a target: beside the first row</td></tr>"
        )
    return f"<table><tr><th>target</th><th>measured</th><th>verdict</th></tr>{body}</table>"


def _scenario_section(path: Path) -> str:
    summary = read_carote_summary(path)
    name = path.parent.name
    met = summary.get("targets_met")
    image = path.parent / "carote.png"
    return (
        f"<h2>{html.escape(str(summary['scenario']))}</h2>"
        f"<p>{html.escape(str(summary.get('claim', '')))}</p>"
        + (_targets_table(met) if isinstance(met, dict) else "")
        + _runs_table(summary["runs"])
        + (f"<img src='{name}/carote.png' style='max-width:100%'>" if image.exists() else "")
    )


def _battery_section(path: Path) -> str:
    summary = read_result(path, ("count", "seed", "scenarios"))
    scenarios = summary["scenarios"]
    if not isinstance(scenarios, list):
        raise ResultFileError(f"{path}: scenarios must be a list")
    met = summary.get("targets_met")
    free = summary.get("false_reactions_free")
    rows = []
    for result in scenarios:
        if not isinstance(result, dict) or not isinstance(result.get("runs"), dict):
            raise ResultFileError(f"{path}: every scenario must be an object with runs")
        runs = result["runs"]
        cells = [
            str(result.get("scenario", "?")),
            *(_format(runs.get(m, {}).get("peak_contact_force_n")) for m in _MODES),
            _format(runs.get("aware", {}).get("time_in_contact_max_s")),
            *(_format(runs.get(m, {}).get("finished")) for m in _MODES),
        ]
        rows.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>")
    head = (
        "<tr><th>scenario</th><th>peak unaware [N]</th><th>peak aware [N]</th>"
        "<th>peak oracle [N]</th><th>longest contact aware [s]</th><th>unaware finished</th>"
        "<th>aware finished</th><th>oracle finished</th></tr>"
    )
    return (
        f"<h2>Battery: {_format(summary.get('done'))} of {_format(summary['count'])} random "
        f"scenarios from seed {_format(summary['seed'])}</h2>"
        + (_targets_table(met) if isinstance(met, dict) else "")
        + (
            "<p>False reactions in the obstacle-free chapter-3 scenarios: "
            + html.escape(", ".join(f"{k}: {v}" for k, v in free.items()))
            + "</p>"
            if isinstance(free, dict)
            else ""
        )
        + f"<table>{head}{''.join(rows)}</table>"
    )


def render_carote_report(out: str | Path) -> Path:
    """Write ``out/report_carote.html`` from the ``carote_*`` folders under ``out``.

    Raises:
        CaroteError: No ``carote_*/summary.json`` under ``out``.
        ResultFileError: A malformed result file.
    """
    folder = Path(out)
    paths = sorted(folder.glob("carote_*/summary.json"), key=lambda p: natural_key(p.parent.name))
    sections = [
        _battery_section(p) if p.parent.name.startswith("carote_random_") else _scenario_section(p)
        for p in paths
    ]
    if not sections:
        raise CaroteError(
            f"no carote_*/summary.json under {str(folder)!r}; run 'carote experiment carote' first"
        )
    page = (
        "<!doctype html><html><head><meta charset='utf-8'><title>CAROTE: contact-aware loop"
        "</title><style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
        "td,th{border:1px solid #999;padding:3px 8px}</style></head><body>"
        "<h1>The contact-aware loop: unaware, aware and oracle runs</h1>"
        "<p>Unaware: today's orbit controller. Aware: the contact-aware controller (detect, "
        "reflex, map, recover). Oracle: the unseen obstacles given to the controller from the "
        "start. Contacts and forces are MuJoCo's (the truth), limits are checked on the plant's "
        "state at every physics step.</p>" + "".join(sections) + "</body></html>"
    )
    path = folder / "report_carote.html"
    write_atomic(path, page.encode())
    return path
