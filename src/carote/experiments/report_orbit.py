"""HTML page setting each chapter-3 scenario's thesis claim beside our measured numbers.

Each check belongs to one kind of claim, and each kind is judged on one statistic, the same in
every scenario (:data:`STATISTICS`, also written in ``docs/orbit_controller.md``):

- *safety*: limits respected, clearance positive: the worst case over the whole run (the
  largest count of violating steps, the smallest clearance);
- *bound*: the camera stays on target: the largest RCM error over the judged interval (after
  convergence, or during a sweep);
- *stability*: the loop stays stable under measurement noise: the RMS of the RCM error after
  convergence (single spikes from outliers are expected);
- *accuracy*: the tip reaches the command: its error at the end of the run;
- *convergence*: RCM and tip error both within 5 mm for at least 1 s: the start of the first such interval;
- *trend*: a quantity kept or changed: its values at the start and end of the interval.
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from carote.errors import CaroteError, ResultFileError
from carote.experiments._io import read_result, write_atomic
from carote.experiments.orbit_scenarios import natural_key

__all__ = [
    "STATISTICS",
    "Verdict",
    "battery_section",
    "orbit_checks",
    "orbit_verdicts",
    "read_orbit_summary",
    "render_orbit_report",
]

#: Camera-on-target tolerance [m] after convergence (the convergence test uses the same 5 mm).
RCM_TOLERANCE_M = 5e-3
#: Final tip-position tolerance [m].
TIP_TOLERANCE_M = 5e-3
#: RMS RCM error [m] accepted under localization noise.
NOISY_RCM_RMS_M = 1e-2
#: Manipulability at the end relative to the start regarded as "kept high".
MANIPULABILITY_KEPT = 0.9
#: Largest RCM error [m] accepted while a parameter is swept.
SWEEP_RCM_MAX_M = 0.015

#: Kind of claim -> the statistic it is judged on, in every scenario.
STATISTICS: dict[str, str] = {
    "safety": "worst case over the whole run (largest violation count, smallest clearance)",
    "bound": "maximum over the judged interval (after convergence, or during the sweep)",
    "stability": "RMS after convergence",
    "accuracy": "value at the end of the run",
    "convergence": "start of the first interval of at least 1 s with RCM and tip error within 5 mm",
    "trend": "values at the start and at the end of the interval",
}


@dataclass(frozen=True)
class Verdict:
    """One check of a scenario.

    Attributes:
        check: What is checked, with its threshold.
        kind: The kind of claim, a key of :data:`STATISTICS` (which statistic judges it).
        ours: Our number(s), as shown.
        holds: Whether the check holds (a missing number never holds).
    """

    check: str
    kind: str
    ours: str
    holds: bool


_KEYS = (
    ("convergence_time_s", "convergence time [s]"),
    ("rcm_error_max_m", "RCM error max after convergence [m]"),
    ("rcm_error_rms_m", "RCM error RMS [m]"),
    ("tip_error_final_m", "final tip error [m]"),
    ("manipulability_start", "manipulability at start"),
    ("manipulability_end", "manipulability at end"),
    ("min_clearance_m", "min clearance [m]"),
    ("joint_limit_violations", "joint-limit violations (steps)"),
    ("velocity_limit_violations", "velocity-limit violations (steps)"),
    ("robot_side_clips", "commands clipped robot-side (steps)"),
    ("sim_time_s", "simulated [s]"),
    ("wall_time_s", "wall clock [s]"),
)


def orbit_verdicts(summary: dict[str, Any]) -> list[tuple[str, str, bool]]:
    """``(check, our number, holds)`` rows for one scenario summary (see :func:`orbit_checks`)."""
    return [(v.check, v.ours, v.holds) for v in orbit_checks(summary)]


def orbit_checks(summary: dict[str, Any]) -> list[Verdict]:
    """The checks of one scenario summary, each judged on its kind's statistic.

    Every scenario is checked for convergence, limits, the camera on target (a bound; under
    localization noise, the ``noise`` scenario, stability instead), the final tip error and
    manipulability; a reported clearance adds positive clearance, a sweep its trend and bound.
    """
    name = summary.get("scenario", "")

    def number(key: str) -> float | None:
        value = summary.get(key)
        return None if value is None else float(value)

    def show(value: float | None, unit: str = "") -> str:
        return "n/a" if value is None else f"{value:.4g}{unit}"

    converged = number("convergence_time_s")
    joint_steps = int(summary.get("joint_limit_violations", 0))
    velocity_steps = int(summary.get("velocity_limit_violations", 0))
    rcm_max, rcm_rms = number("rcm_error_max_m"), number("rcm_error_rms_m")
    tip = number("tip_error_final_m")
    w_start, w_end = number("manipulability_start"), number("manipulability_end")
    rows = [
        Verdict(
            "converges (RCM and tip within 5 mm)",
            "convergence",
            "never" if converged is None else f"at {converged:.3g} s",
            converged is not None,
        ),
        Verdict(
            "joint and velocity limits respected",
            "safety",
            f"{joint_steps} joint-limit, {velocity_steps} velocity-limit steps over",
            joint_steps == 0 and velocity_steps == 0,
        ),
    ]
    if name == "noise":
        rows.append(
            Verdict(
                f"stable under noise: RCM RMS <= {NOISY_RCM_RMS_M * 1e3:.0f} mm",
                "stability",
                show(rcm_rms, " m"),
                rcm_rms is not None and rcm_rms <= NOISY_RCM_RMS_M,
            )
        )
    else:
        rows.append(
            Verdict(
                f"camera on target: RCM error <= {RCM_TOLERANCE_M * 1e3:.0f} mm after convergence",
                "bound",
                show(rcm_max, " m"),
                rcm_max is not None and rcm_max <= RCM_TOLERANCE_M,
            )
        )
    unreachable = " (not reachable: the command ends inside the obstacle)"
    rows.append(
        Verdict(
            f"final tip error <= {TIP_TOLERANCE_M * 1e3:.0f} mm"
            + (unreachable if name == "obstacle" else ""),
            "accuracy",
            show(tip, " m"),
            tip is not None and tip <= TIP_TOLERANCE_M,
        )
    )
    rows.append(
        Verdict(
            f"manipulability kept high (end >= {MANIPULABILITY_KEPT:.0%} of start)",
            "trend",
            f"{show(w_start)} -> {show(w_end)}",
            w_start is not None and w_end is not None and w_end >= MANIPULABILITY_KEPT * w_start,
        )
    )
    if name == "obstacle" or summary.get("min_clearance_m") is not None:
        clearance = number("min_clearance_m")
        rows.append(
            Verdict(
                "collision avoidance: positive clearance throughout",
                "safety",
                show(clearance, " m"),
                clearance is not None and clearance > 0.0,
            )
        )
    if "manipulability_sweep_start" in summary:
        w0, w1 = number("manipulability_sweep_start"), number("manipulability_sweep_end")
        rows.append(
            Verdict(
                f"manipulability decreases while {summary.get('swept_parameter')} is swept up",
                "trend",
                f"{show(w0)} -> {show(w1)}",
                w0 is not None and w1 is not None and w1 < w0,
            )
        )
        during = number("rcm_error_max_during_sweep_m")
        rows.append(
            Verdict(
                f"RCM error below {SWEEP_RCM_MAX_M * 1e2:.1f} cm during the sweep",
                "bound",
                show(during, " m"),
                during is not None and during < SWEEP_RCM_MAX_M,
            )
        )
    if "self_distance_sweep_start_m" in summary:
        d0, d1 = number("self_distance_sweep_start_m"), number("self_distance_sweep_end_m")
        rows.append(
            Verdict(
                "tip-shoulder distance grows with the threshold",
                "trend",
                f"{show(d0, ' m')} -> {show(d1, ' m')}",
                d0 is not None and d1 is not None and d1 > d0,
            )
        )
    return rows


#: Summary keys the report reads besides the table's (each a number or null).
_NUMBERS = (
    "manipulability_sweep_start",
    "manipulability_sweep_end",
    "rcm_error_max_during_sweep_m",
    "self_distance_sweep_start_m",
    "self_distance_sweep_end_m",
)


def read_orbit_summary(path: Path) -> dict[str, Any]:
    """The ``summary.json`` of one orbit run, checked before the report reads it.

    Raises:
        ResultFileError: The file cannot be read, is not a JSON object, lacks ``scenario``, or
            holds a value of the wrong type; the message names the file and the key.
    """
    summary = read_result(path, ("scenario",))
    for key in ("scenario", "thesis_claim", "swept_parameter"):
        if key in summary and not isinstance(summary[key], str):
            raise ResultFileError(f"{path}: {key} must be a string, got {summary[key]!r}")
    for key in (*(k for k, _ in _KEYS), *_NUMBERS):
        value = summary.get(key)
        if value is None:
            continue
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise ResultFileError(f"{path}: {key} must be a finite number or null, got {value!r}")
    return summary


def render_orbit_report(out: str | Path) -> Path:
    """Write ``out/report_orbit.html`` from the ``orbit_*`` folders under ``out``.

    A battery's folder (``carote experiment orbit --random N --out out``) gets the battery's
    table first (:func:`battery_section`).
    """
    folder = Path(out)
    sections = []
    paths = sorted(folder.glob("orbit_*/summary.json"), key=lambda p: natural_key(p.parent.name))
    for summary_path in paths:
        summary = read_orbit_summary(summary_path)
        rows = "".join(
            f"<tr><td>{label}</td><td>{html.escape(_format(summary.get(key)))}</td></tr>"
            for key, label in _KEYS
        )
        verdicts = "".join(
            f"<tr><td>{html.escape(v.check)}</td><td>{html.escape(STATISTICS[v.kind])}</td>"
            f"<td>{html.escape(v.ours)}</td>"
            f"<td>{'holds' if v.holds else '<b>does not hold</b>'}</td></tr>"
            for v in orbit_checks(summary)
        )
        name = summary_path.parent.name
        sections.append(
            f"<h2>{html.escape(summary['scenario'])}</h2><p><b>Thesis:</b> "
            f"{html.escape(summary.get('thesis_claim', ''))}</p>"
            + (
                "<p><b>Interrupted</b>: partial run, "
                f"{_format(summary.get('sim_time_s'))} s simulated.</p>"
                if summary.get("interrupted")
                else ""
            )
            + f"<table><tr><th>check</th><th>judged on</th><th>ours</th><th>verdict</th></tr>"
            f"{verdicts}</table>"
            f"<img src='{name}/orbit.png' style='max-width:100%'>"
            + (
                f"<img src='{name}/frames.png' style='max-width:100%'>"
                if (summary_path.parent / "frames.png").exists()
                else ""
            )
            + f"<table>{rows}</table>"
        )
    if (folder / "aggregate.json").exists():  # a battery folder (carote experiment orbit --random)
        sections.insert(0, battery_section(folder / "aggregate.json"))
    if not sections:
        raise CaroteError(
            f"no orbit summaries under {str(folder)!r} and no battery (aggregate.json); run "
            "'carote experiment orbit' first"
        )
    page = (
        "<!doctype html><html><head><meta charset='utf-8'><title>CAROTE: chapter 3</title><style>"
        "body{font-family:sans-serif;max-width:1100px;margin:auto}td{border:1px solid #999;"
        "padding:3px 8px}</style></head><body><h1>Orbit-mode teleoperation: thesis vs CAROTE</h1>"
        + "".join(sections)
        + "</body></html>"
    )
    path = folder / "report_orbit.html"
    write_atomic(path, page.encode())
    return path


def battery_section(path: Path) -> str:
    """The HTML table of a battery's ``aggregate.json``: counts, the bar, medians, worst runs.

    Raises:
        ResultFileError: The file cannot be read, or lacks ``finished``, ``failures``,
            ``medians`` or ``worst``, or holds them with the wrong type.
    """
    aggregate = read_result(path, ("finished", "failures", "medians", "worst"))
    for key in ("failures", "medians", "worst"):
        if not isinstance(aggregate[key], dict):
            raise ResultFileError(f"{path}: {key} must be an object, got {aggregate[key]!r}")
    finished = aggregate["finished"]
    counts = "".join(
        f"<tr><td>{html.escape(label)}</td><td>{html.escape(_format(aggregate.get(key)))}</td></tr>"
        for key, label in (
            ("seed", "seed"),
            ("planned", "planned runs"),
            ("finished", "finished runs"),
            ("reachable", "reachable courses (nominal probe)"),
            ("converged", "converged runs"),
            ("passed", "runs within the whole bar"),
        )
    )
    bar = aggregate.get("bar", {})
    failures = "".join(
        f"<tr><td>{html.escape(str(key))}</td><td>{html.escape(_format(bar.get(key)))}</td>"
        f"<td>{html.escape(_format(count))} of {html.escape(_format(finished))}</td></tr>"
        for key, count in aggregate["failures"].items()
    )
    medians = "".join(
        f"<tr><td>{html.escape(str(key))}</td><td>{html.escape(_format(value))}</td></tr>"
        for key, value in aggregate["medians"].items()
    )
    worst = "".join(
        f"<tr><td>{html.escape(str(key))}</td>"
        f"<td>{html.escape(_format(entry.get('value')))}</td>"
        f"<td>{html.escape(str(entry.get('run', '')))}</td>"
        f"<td>{html.escape(str(entry.get('file', '')))}</td></tr>"
        for key, entry in aggregate["worst"].items()
        if isinstance(entry, dict)
    )
    interrupted = (
        "<p><b>Interrupted</b>: run again to resume.</p>" if aggregate.get("interrupted") else ""
    )
    return (
        "<h2>Random scenario battery (issue 13)</h2>" + interrupted + f"<table>{counts}</table>"
        "<h3>Bar: runs that miss each measure</h3><table><tr><th>measure</th><th>bar</th>"
        f"<th>runs missing it</th></tr>{failures}</table>"
        f"<h3>Medians</h3><table>{medians}</table>"
        "<h3>Worst run of each measure</h3><table><tr><th>measure</th><th>value</th>"
        f"<th>run</th><th>scenario file</th></tr>{worst}</table>"
    )


def _format(value: object) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)
