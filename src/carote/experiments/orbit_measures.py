"""Honest measures of an orbit run: limits on the plant's own state, convergence, chatter.

A measure must be able to fail. The limits are therefore checked on the joint state that the
simulation itself reached at *every physics step* (:attr:`carote.sim.YoubotPlant.last_period`),
not on the command after the robot-side guard clipped it, and with a tolerance of
:data:`LIMIT_TOLERANCE` (1e-3 rad, rad/s, m/s) rather than 10 mrad; the largest excess is
reported beside the count, so a near miss and a gross violation read differently.

- *Position limits*: the excess of a joint ``i`` is ``max(lo_i - q_i, q_i - hi_i, 0)`` [rad].
- *Velocity limits*: the plant's rates ``dq`` are mapped back to commands,
  ``u = G(q)^+ dq`` (``G = diag(I, G_b(q_b))``, eq. 2.2: arm joint rates and the base twist in
  the base frame), and the excess of command ``j`` is ``max(|u_j| - v_j, 0)``.
- *Convergence*: being on the orbit manifold means RCM error and tip error both within
  :data:`MANIFOLD_TOLERANCE_M` (5 mm); a run converges at the start of the first interval on
  which it *stays* there for at least :data:`CONVERGENCE_HOLD_S` (1 s). A transient dip below
  5 mm does not count. The RCM error's RMS and maximum are taken over the run from that
  instant on, or over the whole run when it never converges.
- *Chatter*: the fraction of control periods in which some command's second difference
  ``|u[k+1] - 2 u[k] + u[k-1]|`` exceeds :data:`CHATTER_THRESHOLD` times that command's limit
  (a bang-bang switch between ``+- v`` gives ``4 v``), and the number of sign changes of each
  command per second of simulated time, rates within :data:`SIGN_DEADBAND` of their limit
  being counted as zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from carote.experiments._measures_kernel import measures_kernels

if TYPE_CHECKING:
    from carote.robots import MobileManipulator
    from carote.sim import PhysicsTrace
    from carote.validation import FloatArray

__all__ = [
    "CHATTER_THRESHOLD",
    "CONVERGENCE_HOLD_S",
    "LIMIT_TOLERANCE",
    "MANIFOLD_TOLERANCE_M",
    "SIGN_DEADBAND",
    "ChatterMeasure",
    "ConvergenceMeasure",
    "LimitMonitor",
    "chatter_measure",
    "convergence_measure",
]

#: Excess over a position [rad, m] or velocity [rad/s, m/s] limit that counts as a violation.
LIMIT_TOLERANCE = 1e-3
#: RCM and tip error below which the camera is on the orbit manifold [m].
MANIFOLD_TOLERANCE_M = 5e-3
#: How long a run must stay on the manifold to have converged [s].
CONVERGENCE_HOLD_S = 1.0
#: Second difference of a command, relative to its limit, that counts as chatter.
CHATTER_THRESHOLD = 0.1
#: Rates below this fraction of their limit count as zero for the sign changes.
SIGN_DEADBAND = 0.01


@dataclass
class LimitMonitor:
    """Position and velocity limits checked on the plant's state at every physics step.

    Attributes:
        robot: The robot whose limits are checked.
        tolerance: Excess that counts as a violation [rad, rad/s, m/s].
        position_violation_steps: Physics steps at which some joint exceeded a position limit
            by more than ``tolerance``.
        velocity_violation_steps: Physics steps at which some command (arm joint rate or base
            twist component) exceeded its limit by more than ``tolerance``.
        max_position_excess_rad: Largest position excess seen [rad] (0 if none).
        max_velocity_excess_radps: Largest velocity excess seen [rad/s, m/s] (0 if none).
        worst_position_joint: Name of the joint of the largest position excess ("" if none).
        worst_velocity_command: Name of the command of the largest velocity excess ("" if none).
        physics_steps: Physics steps checked.
    """

    robot: MobileManipulator
    tolerance: float = LIMIT_TOLERANCE
    position_violation_steps: int = 0
    velocity_violation_steps: int = 0
    max_position_excess_rad: float = 0.0
    max_velocity_excess_radps: float = 0.0
    worst_position_joint: str = ""
    worst_velocity_command: str = ""
    physics_steps: int = 0
    _lower: FloatArray = field(init=False, repr=False)
    _upper: FloatArray = field(init=False, repr=False)
    _velocity_limit: FloatArray = field(init=False, repr=False)
    _base_bound: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Keep the robot's position limits at hand."""
        self._lower = np.asarray(self.robot.position_lower, dtype=np.float64)
        self._upper = np.asarray(self.robot.position_upper, dtype=np.float64)
        self._velocity_limit = np.asarray(self.robot.velocity_limit, dtype=np.float64)
        # Base rates whose norm stays below this cannot exceed a base limit (orthonormal map).
        base_limits = self._velocity_limit[self.robot.n_a :]
        self._base_bound = math.inf  # every finite step is solved
        if self.robot.base.orthonormal_map and base_limits.size:
            self._base_bound = float(base_limits.min()) * (1.0 - 1e-9)

    def check_period(self, trace: PhysicsTrace) -> None:
        """Check every physics step of one control period.

        Args:
            trace: The period's physics steps (configurations ``(K, n)``, rates ``(K, n)``).
        """
        q, dq = trace.q, trace.dq  # (K, n)
        robot = self.robot
        n_a = robot.n_a
        kernels = measures_kernels()
        position_excess = np.empty(q.shape)  # (K, n)
        velocity_excess = np.empty((len(q), robot.n_u))  # (K, n_u)
        solve = np.empty(len(q), dtype=bool)
        kernels["_excesses"](
            q,
            dq,
            self._lower,
            self._upper,
            self._velocity_limit,
            n_a,
            self._base_bound,
            position_excess,
            velocity_excess,
            solve,
        )
        # The base's commands u_b = G_b(q)^+ dq_b where the bound does not rule an excess out.
        for k in np.flatnonzero(solve):
            base_map = robot.command_map(q[k])[n_a:, n_a:]  # (n_b, n_ub)
            base = np.linalg.lstsq(base_map, dq[k, n_a:], rcond=None)[0]
            velocity_excess[k, n_a:] = np.maximum(np.abs(base) - self._velocity_limit[n_a:], 0.0)
        self.physics_steps += len(q)
        count, largest, joint = kernels["_tally"](position_excess, self.tolerance)
        self.position_violation_steps += count
        if joint >= 0 and largest > self.max_position_excess_rad:
            self.max_position_excess_rad = float(largest)
            self.worst_position_joint = robot.joint_names[joint]
        count, largest, command = kernels["_tally"](velocity_excess, self.tolerance)
        self.velocity_violation_steps += count
        if command >= 0 and largest > self.max_velocity_excess_radps:
            self.max_velocity_excess_radps = float(largest)
            self.worst_velocity_command = robot.command_names[command]

    def summary(self) -> dict[str, Any]:
        """The counts and largest excesses, as the run's summary reports them."""
        return {
            "joint_limit_violations": self.position_violation_steps,
            "velocity_limit_violations": self.velocity_violation_steps,
            "max_position_excess_rad": self.max_position_excess_rad,
            "max_velocity_excess_radps": self.max_velocity_excess_radps,
            "worst_position_joint": self.worst_position_joint,
            "worst_velocity_command": self.worst_velocity_command,
            "limit_tolerance": self.tolerance,
            "physics_steps_checked": self.physics_steps,
        }


@dataclass(frozen=True)
class ConvergenceMeasure:
    """Convergence onto the orbit manifold and the RCM error judged from then on.

    Attributes:
        converged: Whether the run stayed on the manifold for at least the hold time.
        first_index: Index of the first sample of the first such interval (``None`` if never).
        convergence_time_s: Time of that sample [s] (``None`` if never).
        rcm_error_max_m: Largest RCM error from ``first_index`` on (whole run if never) [m].
        rcm_error_rms_m: RMS of the RCM error over the same samples [m].
    """

    converged: bool
    first_index: int | None
    convergence_time_s: float | None
    rcm_error_max_m: float
    rcm_error_rms_m: float


def convergence_measure(
    t: FloatArray,
    rcm: FloatArray,
    tip: FloatArray,
    tolerance_m: float = MANIFOLD_TOLERANCE_M,
    hold_s: float = CONVERGENCE_HOLD_S,
) -> ConvergenceMeasure:
    """When the run first *stays* on the manifold for ``hold_s``, and the RCM error from then on.

    Args:
        t: Sample times ``(K,)`` [s], increasing.
        rcm: RCM error at each sample ``(K,)`` [m].
        tip: Tip error at each sample ``(K,)`` [m].
        tolerance_m: Manifold tolerance on both errors [m].
        hold_s: Time the run must stay within tolerance [s]; an interval that lasts from sample
            ``i`` to sample ``j`` lasts ``t[j] - t[i]`` plus one sample period.

    Returns:
        The measure; a NaN error counts as off the manifold (and makes the RMS NaN).
    """
    on = (rcm < tolerance_m) & (tip < tolerance_m)
    period = float(t[1] - t[0]) if len(t) > 1 else 0.0
    first: int | None = None
    start: int | None = None
    for k in range(len(t)):
        if not on[k]:
            start = None
            continue
        start = k if start is None else start
        if t[k] - t[start] + period >= hold_s - 1e-9:
            first = start
            break
    judged = rcm if first is None else rcm[first:]
    return ConvergenceMeasure(
        converged=first is not None,
        first_index=first,
        convergence_time_s=None if first is None else float(t[first]),
        rcm_error_max_m=float(np.max(judged)) if judged.size else float("nan"),
        rcm_error_rms_m=float(np.sqrt(np.mean(judged**2))) if judged.size else float("nan"),
    )


@dataclass(frozen=True)
class ChatterMeasure:
    """How much the commands switch back and forth.

    Attributes:
        chatter_fraction: Fraction of control periods (with both neighbours) in which some
            command's second difference exceeds the threshold times its limit.
        rate_sign_changes_per_s: Sign changes per simulated second, by command name.
    """

    chatter_fraction: float
    rate_sign_changes_per_s: dict[str, float]


def chatter_measure(
    u: FloatArray,
    limits: FloatArray,
    names: tuple[str, ...],
    duration_s: float,
    threshold: float = CHATTER_THRESHOLD,
    deadband: float = SIGN_DEADBAND,
) -> ChatterMeasure:
    r"""The chatter fraction and sign-change rates of the commands ``u``.

    .. math:: \text{chatter} = \frac{1}{K-2}\,\#\{k : \exists j,\;
        |u_j[k+1] - 2u_j[k] + u_j[k-1]| > c\, v_j\}

    Args:
        u: Applied commands, one row per control period ``(K, n_u)`` [rad/s, m/s].
        limits: Velocity limit ``v_j`` of each command ``(n_u,)``.
        names: Name of each command.
        duration_s: Simulated time the commands span [s].
        threshold: ``c``, the second difference relative to the limit that counts as chatter.
        deadband: Rates below ``deadband v_j`` count as zero (no sign).

    Returns:
        The measure (a fraction of 0 and no sign changes for fewer than 3 periods).
    """
    limits = np.asarray(limits, dtype=np.float64)
    if len(u) < 3:
        fraction = 0.0
    else:
        second = np.abs(u[2:] - 2.0 * u[1:-1] + u[:-2])  # (K-2, n_u)
        fraction = float(np.mean((second > threshold * limits).any(axis=1)))
    signs = np.where(np.abs(u) > deadband * limits, np.sign(u), 0.0)  # (K, n_u)
    changes: dict[str, float] = {}
    for j, name in enumerate(names):
        nonzero = signs[:, j][signs[:, j] != 0.0]
        flips = int(np.count_nonzero(nonzero[1:] != nonzero[:-1]))
        changes[name] = flips / duration_s if duration_s > 0.0 else 0.0
    return ChatterMeasure(fraction, changes)
