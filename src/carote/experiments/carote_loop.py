"""``carote experiment carote``: the contact-aware loop against unaware and oracle (issue 15).

Each scenario (a built-in with ``[[unseen_obstacles]]``, a file, or ``--random N`` drawn by
:func:`carote.experiments.carote_battery.random_scenario`) runs three ways
(:mod:`carote.experiments.carote_run`): **unaware** (today's controller, which keeps pushing),
**aware** (:class:`carote.aware.ContactAwareController`) and **oracle** (the unseen obstacles
given to the controller from the start). The detector's thresholds come from contact-free
chapter-3 runs (:mod:`carote.experiments.carote_calibration`).

Per scenario the folder ``carote_<name>/`` gets ``summary.json`` (the issue's per-run fields,
:func:`carote.experiments.carote_metrics.run_metrics`), ``timeseries.npz`` and ``carote.png``
(contact force, residual, clearance and tip error, the three runs overlaid). A battery writes
one ``summary.json`` with every scenario and the targets of section 4.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from carote.experiments._io import save_figure, save_npz, write_json
from carote.experiments.carote_metrics import run_metrics
from carote.experiments.carote_run import MODES, simulate
from carote.experiments.outputs import prepare_output_folder

if TYPE_CHECKING:
    from carote.experiments.carote_run import RunLog
    from carote.experiments.orbit import Scenario

__all__ = ["TARGETS", "UNSEEN_SCENARIOS", "run_carote", "run_carote_battery", "targets_met"]

#: The built-in scenarios with unseen obstacles.
UNSEEN_SCENARIOS = ("unseen-pillar", "unseen-bar", "unseen-box")
#: Section 4 of the issue.
TARGETS = {
    "peak_force_ratio": "unaware peak contact force >= 5x the aware one",
    "time_in_contact_max_s": "<= 0.100 per contact (aware)",
    "finish_rate": "aware finishes (final tip error <= 1 cm) wherever the oracle does, >= 90 %",
    "limit_violations": "0 joint or velocity limit violations (aware)",
    "false_reactions": "0 in the obstacle-free chapter-3 scenarios",
}


def _scenario_result(
    scenario: Scenario, record: Path | None = None
) -> tuple[dict[str, Any], dict[str, RunLog]]:
    """Run the three modes; the per-mode metrics and logs (and ``record/<mode>`` bags)."""
    from carote.experiments.carote_calibration import calibrated_detector

    detector = calibrated_detector()
    logs = {}
    for mode in MODES:
        if record is None:
            logs[mode] = simulate(scenario, mode, detector)
            continue
        from carote.recording import RosbagRecorder
        from carote.robots import youbot

        with RosbagRecorder(record / mode, youbot()) as recorder:
            logs[mode] = simulate(scenario, mode, detector, recorder=recorder)
    metrics = {mode: run_metrics(log) for mode, log in logs.items()}
    unaware, aware = metrics["unaware"], metrics["aware"]
    peak = aware["peak_contact_force_n"]
    result = {
        "scenario": scenario.name,
        "claim": scenario.claim,
        "runs": metrics,
        "peak_force_ratio": (unaware["peak_contact_force_n"] / peak) if peak > 0 else None,
    }
    return result, logs


def _plot(logs: dict[str, RunLog], path: Path, name: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for mode, log in logs.items():
        axes[0].plot(log.physics_t, log.force_n, label=mode, lw=0.8)
        axes[1].plot(log.physics_t, log.residual_nm, label=mode, lw=0.8)
        axes[2].plot(log.t, log.clearance_m, label=mode)
        axes[3].semilogy(log.t, np.maximum(log.tip_m, 1e-6), label=mode)
    axes[0].set_ylabel("contact force [N]")
    axes[1].set_ylabel("|residual| [N m]")
    axes[2].set_ylabel("clearance unseen [m]")
    axes[2].axhline(0.0, color="k", lw=0.5)
    axes[3].set_ylabel("tip error [m]")
    axes[3].set_xlabel("time [s]")
    for axis in axes:
        axis.legend(fontsize=7)
    figure.suptitle(f"CAROTE loop: {name}")
    save_figure(figure, path)
    plt.close(figure)


def _series(logs: dict[str, RunLog]) -> dict[str, Any]:
    arrays: dict[str, Any] = {}
    for mode, log in logs.items():
        arrays[f"{mode}_physics_t"] = np.asarray(log.physics_t)
        arrays[f"{mode}_force_n"] = np.asarray(log.force_n)
        arrays[f"{mode}_residual_nm"] = np.asarray(log.residual_nm)
        arrays[f"{mode}_t"] = np.asarray(log.t)
        arrays[f"{mode}_tip_m"] = np.asarray(log.tip_m)
        arrays[f"{mode}_rcm_m"] = np.asarray(log.rcm_m)
        arrays[f"{mode}_clearance_m"] = np.asarray(log.clearance_m)
        arrays[f"{mode}_phase"] = np.asarray(log.phase, dtype=np.float64)
    return arrays


def run_carote(
    scenario: Scenario, out: str | Path, record: str | Path | None = None
) -> dict[str, Any]:
    """Run ``scenario`` three ways; write ``out/carote_<name>/``; returns the summary.

    Args:
        scenario: The scenario (with its unseen obstacles).
        out: The output folder.
        record: A folder to create with one rosbag2 (MCAP) recording per run,
            ``record/unaware``, ``record/aware`` and ``record/oracle`` (extra ``record``);
            ``None``: none.

    The three recordings are written under ``.<record>.partial/`` beside ``record`` and moved
    into place together at the end, so ``record`` is always complete (an interrupted run leaves
    only the hidden folder, which the next run replaces).

    Raises:
        RecordingError: ``record`` exists already.
    """
    staging = None
    if record is not None:
        from carote.recording import RecordingError  # the extra 'record' (rosbags)

        record = Path(record)
        if record.exists():
            raise RecordingError(
                f"--record: {str(record)!r} exists already; name a new folder (a recording "
                "is never written over another)"
            )
        staging = record.with_name(f".{record.name}.partial")
        shutil.rmtree(staging, ignore_errors=True)
        staging.mkdir(parents=True)
    folder = prepare_output_folder(Path(out) / f"carote_{scenario.name}")
    result, logs = _scenario_result(scenario, staging)
    if record is not None and staging is not None:
        os.replace(staging, record)
    result["targets"] = TARGETS
    result["targets_met"] = targets_met([result])
    save_npz(folder / "timeseries.npz", _series(logs))
    _plot(logs, folder / "carote.png", scenario.name)
    write_json(folder / "summary.json", result)
    return result


def targets_met(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Section 4's targets over ``results`` (scenarios with unseen obstacles).

    Returns:
        Per target the measured value and whether it is met.
    """
    ratios = [r["peak_force_ratio"] for r in results if r["peak_force_ratio"] is not None]
    contact_max = [r["runs"]["aware"]["time_in_contact_max_s"] for r in results]
    oracle_done = [r for r in results if r["runs"]["oracle"]["finished"]]
    aware_done = [r for r in oracle_done if r["runs"]["aware"]["finished"]]
    violations = sum(
        r["runs"]["aware"]["joint_limit_violations"]
        + r["runs"]["aware"]["velocity_limit_violations"]
        for r in results
    )
    rate = len(aware_done) / len(oracle_done) if oracle_done else None
    # Beside the target, not instead of it: the peaks once the reaction can act (the impact's
    # first physics steps, before any command changes, are the same in both runs).
    later = [
        r["runs"]["unaware"]["peak_force_after_reaction_n"]
        / r["runs"]["aware"]["peak_force_after_reaction_n"]
        for r in results
        if r["runs"]["aware"].get("peak_force_after_reaction_n")
    ]
    median_ratio = float(np.median(ratios)) if ratios else None
    return {
        "peak_force_ratio_median": median_ratio,
        "peak_force_ratio_min": float(min(ratios)) if ratios else None,
        "peak_force_ratio_met": bool(ratios) and min(ratios) >= 5.0,
        "peak_force_after_reaction_ratio_median": float(np.median(later)) if later else None,
        "time_in_contact_max_s": float(max(contact_max)) if contact_max else 0.0,
        "time_in_contact_met": bool(contact_max) and max(contact_max) <= 0.1,
        "oracle_finished": len(oracle_done),
        "aware_finished_where_oracle_did": len(aware_done),
        "finish_rate": rate,
        "finish_rate_met": rate is not None and rate >= 0.9,
        "aware_limit_violations": violations,
        "limit_violations_met": violations == 0,
    }


def false_reactions(names: tuple[str, ...]) -> dict[str, int]:
    """Detections of the aware run in obstacle-free scenarios (each should be 0)."""
    from carote.experiments.carote_calibration import calibrated_detector
    from carote.experiments.orbit import load_scenario

    detector = calibrated_detector()
    counts = {}
    for name in names:
        log = simulate(load_scenario(name), "aware", detector)
        counts[name] = run_metrics(log)["false_reactions"]
    return counts


def run_carote_battery(
    count: int, seed: int, out: str | Path, progress: bool = True, free: tuple[str, ...] = ()
) -> dict[str, Any]:
    """Run ``count`` random scenarios (seeds ``seed .. seed + count - 1``) three ways.

    Args:
        count: Number of scenarios.
        seed: First seed.
        out: Folder under which ``carote_random_<seed>_<count>/summary.json`` is written.
        progress: Show a progress bar.
        free: Obstacle-free scenarios checked for false reactions.

    Returns:
        The summary: every scenario's result, the targets and whether they are met.
    """
    from carote.experiments.carote_battery import random_scenario

    folder = prepare_output_folder(Path(out) / f"carote_random_{seed}_{count}")
    iterator: Any = range(seed, seed + count)
    if progress:
        from rich.progress import track

        iterator = track(iterator, description="carote battery")
    results: list[dict[str, Any]] = []
    summary: dict[str, Any] = {"count": count, "seed": seed, "targets": TARGETS}
    if free:
        summary["false_reactions_free"] = false_reactions(free)
    for s in iterator:
        result, _ = _scenario_result(random_scenario(s))
        results.append(result)
        # Written after every scenario: a battery stopped early keeps what it measured.
        summary.update(done=len(results), targets_met=targets_met(results), scenarios=results)
        write_json(folder / "summary.json", summary)
    return summary
