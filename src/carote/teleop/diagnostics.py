"""What one step of the orbit controller returns: the command and its diagnostics."""

from __future__ import annotations

from dataclasses import dataclass

from carote.validation import FloatArray

__all__ = ["TARGET_LOST", "ControlOutput", "OrbitDiagnostics"]


@dataclass(frozen=True)
class OrbitDiagnostics:
    """What one control step saw and did.

    Attributes:
        rcm_error_m: Distance [m] of the target from the end effector's sagittal line.
        tip_error_m: Distance [m] of the end effector from the commanded orbit position.
        radius_m: Current distance [m] from the end effector to the target.
        manipulability: ``w`` of the position rows (of the sagittal-plane position rows when
            ``split_task`` is on: the measure the self-motion maximizes).
        task_scales: SNS scale of each level in :attr:`levels`.
        saturated: Names of the commands held at a bound.
        min_clearance_m: Smallest link-obstacle distance [m], or ``None`` without obstacles.
        alpha: Line parameter of the RCM point.
        stopped: Whether the step was a stop (stale command or lost target).
        command_clamped: Whether the operator command was clamped into the limits.
        target_lost: Whether the step held still because the target was not localized.
        orbit_scale: SNS scale of the orbit task (NaN when no task was solved).
        base_alignment_rad: Heading error [rad] of the base toward the end effector (NaN
            when the alignment task is disabled).
        level_error: Vertical component of the end effector's ``level_axis`` (0: the camera
            is level; NaN when the level task is disabled).
        self_distance_m: End-effector to shoulder distance [m] (NaN when the self-collision
            term is disabled).
        damping: DLS damping applied to each orbit-task level (0 away from singularities).
        levels: Names of the SNS levels solved, highest priority first (``"collision"`` first
            when a collision row was active); empty on a stop.
        sns_paths: How SNS solved each of those levels (:class:`carote.redundancy.SNSPath`
            values: ``"compiled"``, ``"svd"``, ``"compiled-without-reference"``).
        unreachable: Whether the commanded orbit point was found unreachable, so the tip is
            held at the nearest point reached (:mod:`carote.teleop.reachability`).
        unreachable_reason: Why: ``"reach"``, ``"obstacle"``, ``"joint-limit"`` or
            ``"singularity"`` (``""`` while reachable), for a console to show.
    """

    rcm_error_m: float
    tip_error_m: float
    radius_m: float
    manipulability: float
    task_scales: tuple[float, ...]
    saturated: tuple[str, ...]
    min_clearance_m: float | None
    alpha: float
    stopped: bool
    command_clamped: bool
    target_lost: bool = False
    orbit_scale: float = float("nan")
    base_alignment_rad: float = float("nan")
    self_distance_m: float = float("nan")
    damping: tuple[float, ...] = ()
    level_error: float = float("nan")
    levels: tuple[str, ...] = ()
    sns_paths: tuple[str, ...] = ()
    unreachable: bool = False
    unreachable_reason: str = ""


@dataclass(frozen=True)
class ControlOutput:
    """The command ``u`` (``(n_u,)``, CAROTE's command order) and the step's diagnostics."""

    u: FloatArray
    diagnostics: OrbitDiagnostics


#: The diagnostics of a step that held still because the target was not localized.
TARGET_LOST = OrbitDiagnostics(
    rcm_error_m=float("nan"),
    tip_error_m=float("nan"),
    radius_m=float("nan"),
    manipulability=float("nan"),
    task_scales=(),
    saturated=(),
    min_clearance_m=None,
    alpha=float("nan"),
    stopped=True,
    command_clamped=False,
    target_lost=True,
)
