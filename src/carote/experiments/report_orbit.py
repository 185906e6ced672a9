"""HTML page setting each chapter-3 scenario's thesis claim beside our measured numbers."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from carote.errors import CaroteError
from carote.experiments._io import read_json, write_atomic

__all__ = ["orbit_verdicts", "render_orbit_report"]

#: Camera-on-target tolerance [m] after convergence (the convergence test uses the same 5 mm).
RCM_TOLERANCE_M = 5e-3
#: Final tip-position tolerance [m].
TIP_TOLERANCE_M = 5e-3
#: RMS RCM error [m] accepted under localization noise.
NOISY_RCM_RMS_M = 1e-2
#: Manipulability at the end relative to the start regarded as "kept high".
MANIPULABILITY_KEPT = 0.9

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
    """``(check, our number, holds)`` rows for one scenario summary.

    Every scenario is checked for convergence, limits, camera-on-target, final tip error and
    manipulability; ``obstacle`` adds positive clearance, ``noise`` replaces the worst-case RCM
    bound by an RMS bound. A check whose number is missing counts as not holding.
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
        (
            "converges (RCM and tip within 5 mm)",
            "never" if converged is None else f"at {converged:.3g} s",
            converged is not None,
        ),
        (
            "joint and velocity limits respected",
            f"{joint_steps} joint-limit, {velocity_steps} velocity-limit steps over",
            joint_steps == 0 and velocity_steps == 0,
        ),
    ]
    if name == "noise":
        rows.append(
            (
                f"camera on target: RCM RMS <= {NOISY_RCM_RMS_M * 1e3:.0f} mm under noise",
                show(rcm_rms, " m"),
                rcm_rms is not None and rcm_rms <= NOISY_RCM_RMS_M,
            )
        )
    else:
        rows.append(
            (
                f"camera on target: RCM error <= {RCM_TOLERANCE_M * 1e3:.0f} mm after convergence",
                show(rcm_max, " m"),
                rcm_max is not None and rcm_max <= RCM_TOLERANCE_M,
            )
        )
    rows.append(
        (
            f"final tip error <= {TIP_TOLERANCE_M * 1e3:.0f} mm"
            + (
                " (not reachable: the command ends inside the obstacle)"
                if name == "obstacle"
                else ""
            ),
            show(tip, " m"),
            tip is not None and tip <= TIP_TOLERANCE_M,
        )
    )
    rows.append(
        (
            f"manipulability kept high (end >= {MANIPULABILITY_KEPT:.0%} of start)",
            f"{show(w_start)} -> {show(w_end)}",
            w_start is not None and w_end is not None and w_end >= MANIPULABILITY_KEPT * w_start,
        )
    )
    if name == "obstacle" or summary.get("min_clearance_m") is not None:
        clearance = number("min_clearance_m")
        rows.append(
            (
                "collision avoidance: positive clearance throughout",
                show(clearance, " m"),
                clearance is not None and clearance > 0.0,
            )
        )
    if "manipulability_sweep_start" in summary:
        w0, w1 = number("manipulability_sweep_start"), number("manipulability_sweep_end")
        rows.append(
            (
                f"manipulability decreases while {summary.get('swept_parameter')} is swept up",
                f"{show(w0)} -> {show(w1)}",
                w0 is not None and w1 is not None and w1 < w0,
            )
        )
        during = number("rcm_error_max_during_sweep_m")
        rows.append(
            (
                "RCM error below 1.5 cm during the sweep",
                show(during, " m"),
                during is not None and during < 0.015,
            )
        )
    if "self_distance_sweep_start_m" in summary:
        d0, d1 = number("self_distance_sweep_start_m"), number("self_distance_sweep_end_m")
        rows.append(
            (
                "tip-shoulder distance grows with the threshold",
                f"{show(d0, ' m')} -> {show(d1, ' m')}",
                d0 is not None and d1 is not None and d1 > d0,
            )
        )
    return rows


def render_orbit_report(out: str | Path) -> Path:
    """Write ``out/report_orbit.html`` from the ``orbit_*`` folders under ``out``."""
    folder = Path(out)
    sections = []
    for summary_path in sorted(folder.glob("orbit_*/summary.json")):
        summary = read_json(summary_path)
        if summary is None:
            continue
        rows = "".join(
            f"<tr><td>{label}</td><td>{html.escape(_format(summary.get(key)))}</td></tr>"
            for key, label in _KEYS
        )
        verdicts = "".join(
            f"<tr><td>{html.escape(check)}</td><td>{html.escape(ours)}</td>"
            f"<td>{'holds' if holds else '<b>does not hold</b>'}</td></tr>"
            for check, ours, holds in orbit_verdicts(summary)
        )
        name = summary_path.parent.name
        sections.append(
            f"<h2>{html.escape(summary['scenario'])}</h2><p><b>Thesis:</b> "
            f"{html.escape(summary.get('thesis_claim', ''))}</p>"
            f"<table><tr><th>check</th><th>ours</th><th>verdict</th></tr>{verdicts}</table>"
            f"<img src='{name}/orbit.png' style='max-width:100%'>"
            + (
                f"<img src='{name}/frames.png' style='max-width:100%'>"
                if (summary_path.parent / "frames.png").exists()
                else ""
            )
            + f"<table>{rows}</table>"
        )
    if not sections:
        raise CaroteError(
            f"no orbit summaries under {str(folder)!r}; run 'carote experiment orbit' first"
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


def _format(value: object) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)
