"""The orbit task (eqs. 3.2-3.4): the camera on the commanded orbit point, its axis on the target.

Rows over the columns ``(u, d alpha / dt)``: the end effector's position (3 rows), then the RCM
point ``p + alpha L z`` on its sagittal (z) axis, which must coincide with the target (3 rows,
eq. 3.2 through :func:`carote.kinematics.sagittal_rcm`). The desired rate is the feed-forward of
the commanded motion plus a proportional term on each error (eq. 3.4), with the variable gain
``K(e)`` of section 3.3 when ``gain_threshold_m > 0``; with ``convergence_law = "sliding-mode"``
a term of constant magnitude along each error (smoothed inside a boundary layer) makes the
error reach that layer in finite time.

With ``split_task`` (section 3.2.4) the six rows are split into two levels solved one after the
other: their components in the end effector's sagittal plane (the vertical plane through its z
axis) and along that plane's normal. Near a singularity of a level it is damped (eq. 2.21).

With ``rcm_first`` the three RCM rows are solved before the three tip-position rows, as the levels
``orbit-rcm`` and ``orbit-tip`` (with ``split_task`` too, which then only sets the sagittal-plane
manipulability of the self-motion). Where every row can be met and no level is damped the
solution is the same (SNS meets a stack of exact levels as it meets their union; each level's
damping comes from its own rows' smallest singular value); where the arm runs out of freedom
(joints at their limits, the edge of the reach) SNS scales the tip rows first and keeps the
camera's axis on the target, instead of scaling both together (issue 13: on ``combined``,
``arm_joint_2`` and ``arm_joint_4`` at their limits for 4 s left the RCM error at 15 mm with
the rows together). Splitting the RCM and tip rows each into their sagittal and transverse
parts as well (four levels) chattered more on the battery.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from carote.kinematics import sagittal_rcm
from carote.redundancy import jacobian_damping
from carote.teleop.commands import orbit_offset
from carote.teleop.levels import ControlTask, OrbitPeriod, TaskLevel
from carote.teleop.params import OrbitParams
from carote.teleop.sagittal_plane import norm3
from carote.validation import FloatArray

__all__ = ["OrbitTask", "OrbitTaskResult"]


class OrbitTaskResult(NamedTuple):
    """The orbit task's levels and errors in one period.

    Attributes:
        levels: One level (``"orbit"``) or two (``"orbit-sagittal"``, ``"orbit-transverse"``);
            with ``rcm_first`` ``"orbit-rcm"`` then ``"orbit-tip"`` (see the module docstring).
        rcm_error_m: Distance [m] of the target from the end effector's sagittal line.
        tip_error_m: Distance [m] of the end effector from the commanded orbit point.
        radius_m: Distance [m] from the end effector to the target.
    """

    levels: tuple[TaskLevel, ...]
    rcm_error_m: float
    tip_error_m: float
    radius_m: float


class OrbitTask(ControlTask):
    """Tip position and RCM rows of eq. 3.3 with the desired rate of eq. 3.4.

    Args:
        params: The controller parameters.
        moving: Columns of ``(u, d alpha / dt)`` that can move (the locked joints left out),
            for the singular values that decide the damping.
        metric: ``W^-1/2`` per column for weighted commands, or ``None``.
    """

    def __init__(self, params: OrbitParams, moving: FloatArray, metric: FloatArray | None) -> None:
        """Keep the parameters and the damping metric."""
        self.params = params
        self._moving = moving
        self._metric = metric
        self._previous_relative: tuple[float, float, float] | None = None
        #: Hold the tip where it is (no feedback, no feed-forward on the position rows): set by
        #: the controller while the command is unreachable.
        self.hold_tip = False

    def reset(self) -> None:
        """Forget the previous orbit point (the feed-forward restarts from zero)."""
        self._previous_relative = None

    def inherit(self, other: OrbitTask) -> None:
        """Continue from ``other``'s memory (the previous orbit point) after new parameters."""
        self._previous_relative = other._previous_relative
        self.hold_tip = other.hold_tip

    def levels(self, period: OrbitPeriod) -> tuple[TaskLevel, ...]:
        """The orbit levels of this period (see :meth:`evaluate`)."""
        return self.evaluate(period).levels

    def evaluate(self, period: OrbitPeriod) -> OrbitTaskResult:
        """Rows, desired rates and errors of the orbit task at this period.

        The task is split when the period carries a sagittal plane (``split_task`` and an end
        effector whose z axis is not vertical).

        Args:
            period: The period's shared quantities.
        """
        params = self.params
        L = params.axis_length_m
        goal, alpha = period.goal, period.alpha
        pose, J = period.ee_pose, period.ee_jacobian  # (4, 4), (6, n_u)
        p, z = pose[:3, 3], pose[:3, 2]
        n_u = J.shape[1]
        p_rcm, J_rcm = sagittal_rcm(p, z, J, L, alpha)  # eq. 3.2
        J_orbit = np.zeros((6, n_u + 1))  # eq. 3.3: the tip position, then the RCM point
        J_orbit[:3, :n_u] = J[:3]
        J_orbit[3:] = J_rcm
        # The 3-vector arithmetic in Python floats: the same IEEE operations as NumPy's on the
        # arrays, without an array call each.
        gx, gy, gz = goal.tolist()
        px, py, pz = p.tolist()
        rx, ry, rz = p_rcm.tolist()
        ox, oy, oz = orbit_offset(period.command)
        desired = (gx + ox, gy + oy, gz + oz)
        rcm_error = (gx - rx, gy - ry, gz - rz)
        # Feed-forward of the commanded motion: the rate of the orbit point *relative to the
        # target*, so that localization noise on the target is not differentiated.
        relative = (desired[0] - gx, desired[1] - gy, desired[2] - gz)
        previous = self._previous_relative
        if previous is None:
            fx = fy = fz = 0.0
        else:
            dt = period.dt
            fx = (relative[0] - previous[0]) / dt
            fy = (relative[1] - previous[1]) / dt
            fz = (relative[2] - previous[2]) / dt
        self._previous_relative = relative
        tx, ty, tz = desired[0] - px, desired[1] - py, desired[2] - pz  # the tip error
        offset = goal - p
        line_distance = norm3(offset - z * float(z @ offset))
        tip_distance = math.sqrt(tx * tx + ty * ty + tz * tz)
        ex, ey, ez = rcm_error
        rcm_distance = math.sqrt(ex * ex + ey * ey + ez * ez)
        k_tip = self._gain(params.position_gain, tip_distance)
        k_rcm = self._gain(params.rcm_gain, rcm_distance)
        if self.hold_tip:
            k_tip = fx = fy = fz = 0.0
        dx_orbit = np.array(  # eq. 3.4
            [
                k_tip * tx + fx,
                k_tip * ty + fy,
                k_tip * tz + fz,
                k_rcm * ex,
                k_rcm * ey,
                k_rcm * ez,
            ]
        )
        plane = period.sagittal_plane
        if params.rcm_first:  # the RCM rows, then the tip rows (with or without the split)
            levels: tuple[TaskLevel, ...] = (
                self._level("orbit-rcm", J_orbit[3:], dx_orbit[3:]),
                self._level("orbit-tip", J_orbit[:3], dx_orbit[:3]),
            )
        elif plane is None:
            levels = (self._level("orbit", J_orbit, dx_orbit),)
        else:
            sagittal = plane.sagittal @ J_orbit  # (4, n_u + 1)
            transverse = plane.transverse @ J_orbit  # (2, n_u + 1)
            levels = (
                self._level("orbit-sagittal", sagittal, plane.sagittal @ dx_orbit),
                self._level("orbit-transverse", transverse, plane.transverse @ dx_orbit),
            )
        ox, oy, oz = offset.tolist()
        return OrbitTaskResult(
            levels, line_distance, tip_distance, math.sqrt(ox * ox + oy * oy + oz * oz)
        )

    def _gain(self, gain: float, error: float) -> float:
        """The gain on an error of norm ``error``: ``K(e)``, plus the sliding-mode term's share.

        ``K(e)`` decays linearly to ``gain_floor`` below ``gain_threshold_m``. With the
        sliding-mode law the term ``V sat(|e| / phi) e / |e|`` is added as the gain
        ``V / max(|e|, phi)`` on ``e``.
        """
        params = self.params
        threshold = params.gain_threshold_m
        if threshold > 0.0 and error < threshold:
            floor = params.gain_floor
            gain = gain * (floor + (1.0 - floor) * error / threshold)
        if params.convergence_law == "sliding-mode":
            gain += params.sliding_speed_mps / max(error, params.boundary_layer_m)
        return gain

    def _level(self, name: str, J: FloatArray, rate: FloatArray) -> TaskLevel:
        """One orbit level, damped near its own singularity."""
        return TaskLevel(name, J, rate, self._damping(J))

    def _damping(self, J: FloatArray) -> float:
        """Adaptive DLS damping of one orbit level from its smallest singular value."""
        threshold = self.params.singularity_threshold
        if threshold <= 0.0:
            return 0.0
        metric = self._metric
        moving = J[:, self._moving] if metric is None else (J * metric)[:, self._moving]
        if moving.shape[0] > moving.shape[1]:
            return self.params.max_damping  # more rows than commands: singular by construction
        # The rows and columns come from a validated state: float64, finite.
        return jacobian_damping(moving, threshold, self.params.max_damping, check_inputs=False)
