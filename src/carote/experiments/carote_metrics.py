"""What one run of the contact-aware loop is measured by (issue 15, section 3).

Contacts are taken from the truth (MuJoCo's contact forces on the arm): a contact is a stretch
of physics steps whose force exceeds :data:`CONTACT_FLOOR_N`, gaps shorter than
:data:`CONTACT_GAP_S` closed. Detections are the aware run's (the detector firing).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from carote.experiments.carote_run import RunLog

__all__ = ["CONTACT_FLOOR_N", "CONTACT_GAP_S", "FINISHED_TIP_M", "contact_episodes", "run_metrics"]

#: Force [N] below which a contact is not counted (MuJoCo's soft contacts chatter).
CONTACT_FLOOR_N = 0.5
#: Gaps [s] shorter than this within a contact are closed (one contact, not several).
CONTACT_GAP_S = 0.02
#: The orbit task has finished when the final tip error is at most this [m].
FINISHED_TIP_M = 0.01
#: The orbit task is back when the tip and RCM errors are below this [m].
RESUMED_M = 5e-3
#: A detection starting this long [s] after any true contact's end is a false reaction.
FALSE_AFTER_S = 0.3
#: The reaction's own latency [s]: detection (1 ms) plus the next command (one 10 ms period)
#: plus the servo; ``peak_force_after_reaction_n`` leaves this much of each contact out.
REACTION_LATENCY_S = 0.02


def _episodes(flags: np.ndarray[Any, Any], gap: int) -> list[tuple[int, int]]:
    """``(first, last)`` indices of the runs of ``flags``, gaps of at most ``gap`` closed."""
    on = np.flatnonzero(flags)
    if on.size == 0:
        return []
    result = []
    start = prev = int(on[0])
    for k in on[1:].tolist():
        if k - prev > gap + 1:
            result.append((start, prev))
            start = k
        prev = k
    result.append((start, prev))
    return result


def contact_episodes(log: RunLog) -> list[tuple[int, int]]:
    """The true contacts of ``log`` as physics-step index ranges (inclusive)."""
    t = np.asarray(log.physics_t)
    dt = float(t[1] - t[0]) if t.size > 1 else 1e-3
    return _episodes(np.asarray(log.force_n) > CONTACT_FLOOR_N, round(CONTACT_GAP_S / dt))


def run_metrics(log: RunLog) -> dict[str, Any]:
    """The issue's per-run fields of one run.

    Returns:
        ``contacts``, ``peak_contact_force_n``, ``contact_impulse_ns``, ``time_in_contact_s``
        (total), ``time_in_contact_max_s`` (the longest contact), ``detection_delay_s`` and
        ``isolation_correct`` (per contact, aware runs; ``None`` where none was detected),
        ``false_reactions``, ``resume_time_s`` (from the first contact to the orbit task back
        within 5 mm after the last one), ``rcm_error_rms_m``, ``tip_error_final_m``,
        ``finished``, ``min_clearance_unseen_m``, ``joint_limit_violations``,
        ``velocity_limit_violations`` (physics steps, on the plant's state), ``mapped``, and
        ``peak_force_after_reaction_n``: the peak force over the contacts less their first
        :data:`REACTION_LATENCY_S` (the impact that no reaction can reach; an addition to
        ``peak_contact_force_n``, which stays the measure of the target).
    """
    t_phys = np.asarray(log.physics_t)
    force = np.asarray(log.force_n)
    dt = float(t_phys[1] - t_phys[0]) if t_phys.size > 1 else 1e-3
    episodes = contact_episodes(log)
    detected = np.asarray(log.detected, dtype=bool)
    detections = _episodes(detected, 0) if detected.size else []
    delays: list[float | None] = []
    isolation: list[bool | None] = []
    for first, last in episodes:
        onset, end = float(t_phys[first]) - dt, float(t_phys[last])
        hits = np.flatnonzero(detected[first : last + round(0.05 / dt)])
        delays.append(float(t_phys[first + hits[0]] - onset) if hits.size else None)
        truth = log.body[first + int(np.argmax(force[first : last + 1]))]
        inside = [e for e in log.events if onset <= e["time_s"] <= end + 0.05]
        isolation.append(inside[-1]["link"] == truth if inside else None)
    ends = [float(t_phys[last]) for _, last in episodes]
    false = 0
    for first, _ in detections:
        start = float(t_phys[first])
        near = any(
            float(t_phys[a]) - 0.01 <= start <= float(t_phys[b]) + FALSE_AFTER_S
            for a, b in episodes
        )
        false += int(not near)
    t = np.asarray(log.t)
    tip, rcm = np.asarray(log.tip_m), np.asarray(log.rcm_m)
    resume = None
    if episodes:
        back = np.flatnonzero((t > ends[-1]) & (tip < RESUMED_M) & (rcm < RESUMED_M))
        if back.size:
            resume = float(t[back[0]] - (float(t_phys[episodes[0][0]]) - dt))
    reached = np.flatnonzero((rcm < RESUMED_M) & (tip < RESUMED_M))
    after = rcm[int(reached[0]) :] if reached.size else rcm[-1:]
    durations = [(b - a + 1) * dt for a, b in episodes]
    latency = round(REACTION_LATENCY_S / dt)
    later = [float(force[a + latency : b + 1].max()) for a, b in episodes if b >= a + latency]
    clearance = np.asarray(log.clearance_m)
    return {
        "mode": log.mode,
        "contacts": len(episodes),
        "peak_contact_force_n": float(force.max()) if force.size else 0.0,
        "peak_force_after_reaction_n": max(later, default=0.0),
        "contact_impulse_ns": float(force[force > CONTACT_FLOOR_N].sum() * dt),
        "time_in_contact_s": float(sum(durations)),
        "time_in_contact_max_s": float(max(durations)) if durations else 0.0,
        "detection_delay_s": delays if log.mode == "aware" else None,
        "isolation_correct": isolation if log.mode == "aware" else None,
        "false_reactions": false,
        "resume_time_s": resume,
        "rcm_error_rms_m": float(np.sqrt(np.mean(after**2))),
        "tip_error_final_m": float(tip[-1]),
        "finished": bool(tip[-1] <= FINISHED_TIP_M),
        "min_clearance_unseen_m": (
            float(np.nanmin(clearance)) if np.isfinite(clearance).any() else None
        ),
        "joint_limit_violations": log.joint_limit_violations,
        "velocity_limit_violations": log.velocity_limit_violations,
        "max_position_excess_rad": log.max_position_excess_rad,
        "max_velocity_excess_radps": log.max_velocity_excess_radps,
        "mapped": log.mapped,
    }
