"""HTML page setting each chapter-3 scenario's thesis claim beside our measured numbers."""

from __future__ import annotations

import html
from pathlib import Path

from carote.errors import CaroteError
from carote.experiments._io import read_json, write_atomic

__all__ = ["render_orbit_report"]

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
    ("sim_time_s", "simulated [s]"),
    ("wall_time_s", "wall clock [s]"),
)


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
        name = summary_path.parent.name
        sections.append(
            f"<h2>{html.escape(summary['scenario'])}</h2><p><b>Thesis:</b> "
            f"{html.escape(summary.get('thesis_claim', ''))}</p><img src='{name}/orbit.png' "
            f"style='max-width:100%'><table>{rows}</table>"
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
