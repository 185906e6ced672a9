"""The robot-side guard's period in NumPy, as it was before its compiled kernel (the bench peer).

:class:`NumPyServoGuard` is :class:`carote.teleop.ServoGuard` with the NumPy ``limit`` of commit
74213f6 (before :mod:`carote.teleop._servo_guard_kernel`): the same parameters, the same answer
bit for bit (``bench_teleop.py`` checks it on its inputs), about forty NumPy calls per period.
It is kept here, not in the library, as the reference the guard's speed is measured against.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from carote import validation as check
from carote.robots.mobile_manipulator import MobileManipulator
from carote.teleop import ServoGuard
from carote.teleop.servo_guard import BRAKING_SHARE
from carote.validation import FloatArray

_MIN_BRAKING = 0.5
_SHORTFALL_TOLERANCE = 1e-4
_SHARES = (0.75, 0.5, 0.25, 0.0)


class NumPyServoGuard(ServoGuard):
    """:class:`carote.teleop.ServoGuard` with its period in NumPy (commit 74213f6)."""

    def __init__(self, robot: MobileManipulator, *args: object, **kwargs: object) -> None:
        """The guard's parameters, and the NumPy period's constants."""
        super().__init__(robot, *args, **kwargs)  # type: ignore[arg-type]
        self._identity = np.eye(robot.n)
        self._columns_grid = np.ix_(self._columns, self._columns)
        self._diagonal = np.diag_indices(robot.n)
        self._damping_step = self.physics_dt * np.diag(self._viscous)
        self._no_braking = np.zeros(robot.n, dtype=bool)
        self._upper_rate = self._limit[:, None]
        self._lower_rate = -self._upper_rate

    def limit(
        self, q: npt.ArrayLike, dq: npt.ArrayLike, u: npt.ArrayLike
    ) -> tuple[FloatArray, bool]:
        """The servo reference to apply for the next period, and whether it differs from ``u``.

        One inertia ``B(q)`` (CRBA) and one ``n(q, dq)`` (RNEA) per call; everything else is
        a handful of ``(n, n)`` products and one ``(n, n)`` solve and inverse.

        Args:
            q: Measured configuration ``(n,)`` [rad, m].
            dq: Measured coordinate rates ``(n,)`` [rad/s, m/s].
            u: Received command ``(n_u,)``.

        Returns:
            ``(u_safe, clipped)``: the reference in command space (within the velocity limits).
        """
        robot = self.robot
        n_a = robot.n_a
        q = robot.check_configuration(q)
        rates = check.vector("dq", dq, robot.n)
        received = robot.check_command(u)
        inertia, bias = self._dynamics(q, rates)
        lower, upper = self._box(q, rates, inertia, bias)
        speed = self._speed
        boxed = np.minimum(
            np.maximum(received, np.maximum(lower, -speed)), np.minimum(upper, speed)
        )
        mapping = robot.command_map(q)  # dq = G(q) u
        target = mapping @ boxed
        wanted = target + self._lag * (rates - target)  # the decoupled lag after one period
        steps = self._steps(inertia)  # D^1 .. D^N
        # (I - D^N) r = y(s) - D^N dq0 with y(s) = y_0 + s (y - y_0), y_0 the present rates
        # within the speed limits; the joints that brake for a position limit (their box
        # tighter than the speed) come first.
        inverse = self._command_inverse(mapping)  # G^+
        present = mapping @ np.minimum(np.maximum(inverse @ rates, -speed), speed)
        solve = np.linalg.inv(self._identity - steps[-1])  # (I - D^N)^-1
        reference = rates + solve @ (present - rates)
        change = wanted - present
        braking = self._no_braking.copy()
        braking[:n_a] = (upper[:n_a] < speed[:n_a]) | (lower[:n_a] > -speed[:n_a])
        # The predicted rates dq_k = r + D^k (dq0 - r) are affine in the step's fraction s.
        fractions = []
        for group in (braking, ~braking):
            step = solve @ np.where(group, change, 0.0)
            fraction = 1.0
            if step.any():
                rate_base = inverse @ (reference[None] - steps @ (reference - rates)).T  # (n_u, N)
                rate_step = inverse @ (step[None] - steps @ step).T
                fraction = _largest_fraction(
                    rate_base, rate_step, self._lower_rate, self._upper_rate
                )
            reference = reference + fraction * step
            fractions.append(fraction)
        if bias is not None:  # where a motor saturates, the free joints give way
            free_step = solve @ np.where(braking, 0.0, change)
            reference, fractions[1] = self._within_effort(
                rates, inertia, bias, steps, inverse, (reference, free_step, fractions[1])
            )
        safe = np.minimum(np.maximum(inverse @ reference, -self._limit), self._limit)
        self.last_fraction = min(fractions)
        self.last_command = boxed
        return safe, bool(np.any(boxed != received))

    def _within_effort(
        self,
        rates: FloatArray,
        inertia: FloatArray,
        bias: FloatArray,
        steps: FloatArray,
        inverse: FloatArray,
        planned: tuple[FloatArray, FloatArray, float],
    ) -> tuple[FloatArray, float]:
        """The reference with the free joints' share cut back until the motors can serve it.

        The unsaturated prediction's net drive efforts ``a_k = F_v r + K (r - dq_k)`` are
        checked against what each motor has beyond ``n(q, dq)``, ``[-E - n, E - n]`` (``E``
        less the Coulomb share). Where one saturates, the period is predicted step by step
        with the efforts clipped, ``(B + h F_v) dq_{k+1} = B dq_k + h sat(a_k)`` (``B`` and
        ``n`` frozen over the period), and the free joints' fraction ``s`` of their change is
        cut back where that helps: the predicted worst velocity excess is compared with the
        free joints held at their present rates, and the largest of :data:`_SHARES` that does
        (nearly) as well is taken, so that a joint whose motor saturates is not dragged past
        its velocity limit by the others' coupling. Where holding them would not help (a
        motor saturated by its own load), the plan stands. Braking for a position limit is
        not checked here (cutting the free joints for it cost the ``delay`` scenario its
        convergence).

        Args:
            rates: Measured rates ``dq_0`` ``(n,)``.
            inertia: ``B(q)`` ``(n, n)``.
            bias: ``n(q, dq)`` ``(n,)``.
            steps: ``D^1 .. D^N`` ``(N, n, n)``.
            inverse: ``G(q)^+`` ``(n_u, n)``.
            planned: The reference ``r`` ``(n,)``, the free joints' full step ``(n,)`` and the
                fraction ``s`` of it that ``r`` holds.

        Returns:
            ``(reference, s)``.
        """
        reference, step, fraction = planned
        effort = self._effort
        assert effort is not None  # the caller has effort limits (bias is computed then)
        gain = self.bandwidth * inertia[self._diagonal]  # K less F_v
        drive_gain = self._viscous + gain
        high, low = effort - bias, -effort - bias
        # The unsaturated prediction: dq_k = r + D^k (dq_0 - r), k = 0 .. N-1.
        offsets = np.empty((self.substeps, rates.size))
        offsets[0] = rates - reference
        offsets[1:] = steps[:-1] @ offsets[0]
        efforts = self._viscous * reference - gain * offsets
        if np.all(efforts <= high) and np.all(efforts >= low):
            return reference, fraction
        damped = np.linalg.inv(inertia + self._damping_step)
        carry = damped @ inertia  # (B + h F_v)^-1 B
        push = self.physics_dt * damped  # h (B + h F_v)^-1
        limit = self._limit

        def shortfall(candidate: FloatArray) -> float:
            """The predicted worst velocity excess [rad/s, m/s]."""
            dq = rates
            worst = 0.0
            for _ in range(self.substeps):
                drive = drive_gain * candidate - gain * dq
                dq = carry @ dq + push @ np.minimum(np.maximum(drive, low), high)
                worst = max(worst, float(np.max(np.abs(inverse @ dq) - limit)))
            return worst

        planned_shortfall = shortfall(reference)
        if planned_shortfall <= 0.0:
            return reference, fraction
        base = reference - fraction * step
        least = shortfall(base)  # the free joints held at their present rates
        if least >= planned_shortfall - _SHORTFALL_TOLERANCE:
            return reference, fraction  # what the plan misses is not the free joints' doing
        for share in _SHARES:
            candidate = base + share * fraction * step
            if share == 0.0 or shortfall(candidate) <= max(least, 0.0) + _SHORTFALL_TOLERANCE:
                return candidate, share * fraction
        return base, 0.0

    def _dynamics(self, q: FloatArray, dq: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        """``B(q)`` ``(n, n)`` and, with effort limits, ``n(q, dq)`` ``(n,)`` (eq. 2.37)."""
        robot = self.robot
        q_pin = robot.to_pinocchio(q)
        upper = np.triu(pin.crba(robot.pinocchio_model, robot.pinocchio_data, q_pin))
        full = upper + np.triu(upper, 1).T
        inertia: FloatArray = full[self._columns_grid]
        if self._effort is None:
            return inertia, None
        v = np.empty(robot.n)
        v[self._columns] = dq
        effects = pin.nonLinearEffects(robot.pinocchio_model, robot.pinocchio_data, q_pin, v)
        return inertia, np.asarray(effects)[self._columns]

    def _command_inverse(self, mapping: FloatArray) -> FloatArray:
        """``G(q)^+`` ``(n_u, n)``: the inverse when ``G`` is square."""
        if mapping.shape[0] == mapping.shape[1]:
            return np.asarray(np.linalg.inv(mapping))
        return np.asarray(np.linalg.pinv(mapping))

    def _steps(self, inertia: FloatArray) -> FloatArray:
        """``D^k`` for ``k = 1..N`` ``(N, n, n)`` for the inertia ``B(q)``."""
        h = self.physics_dt
        gain = self.bandwidth * inertia[self._diagonal] + self._viscous  # K
        damped = inertia + self._damping_step  # B + h F_v
        one = self._identity - h * np.linalg.solve(damped, np.diag(gain))
        powers = np.empty((self.substeps, *one.shape))
        powers[0] = one
        for k in range(1, self.substeps):
            powers[k] = powers[k - 1] @ one
        return powers

    def _box(
        self, q: FloatArray, dq: FloatArray, inertia: FloatArray, bias: FloatArray | None
    ) -> tuple[FloatArray, FloatArray]:
        """The command box at the decoupled lag's rest, braking as hard as the motors can.

        The rest configuration is ``q + dq / omega`` on the arm. Without effort limits the box
        brakes at ``ddq_max``. With them, a joint moving up brakes with the effort left below
        the one that holds its present rate, ``(E + n + F_v dq) / B_ii``, and one moving down
        with ``(E - n - F_v dq) / B_ii``; :data:`BRAKING_SHARE` of it, at least
        :data:`_MIN_BRAKING` and at most ``ddq_max``.
        """
        robot, period = self.robot, self.control_dt
        n_a = robot.n_a
        rest = q.copy()
        rest[:n_a] += dq[:n_a] / self.bandwidth  # the decoupled lag's rest
        if bias is None or self.ddq_max is None or self._effort is None:
            return self._limits.box(rest, period, self.ddq_max, None)
        hold = (bias + self._viscous * dq)[:n_a]
        effort = self._effort[:n_a]
        inertia_diagonal = inertia[self._diagonal][:n_a]
        ceiling = self.ddq_max
        up = np.minimum(
            np.maximum(BRAKING_SHARE * (effort + hold) / inertia_diagonal, _MIN_BRAKING), ceiling
        )
        down = np.minimum(
            np.maximum(BRAKING_SHARE * (effort - hold) / inertia_diagonal, _MIN_BRAKING), ceiling
        )
        # command_box's velocity_box, its upper side braking at ``up``, its lower at ``down``
        limits = self._limits
        inside = np.minimum(np.maximum(rest[:n_a], limits.q_min), limits.q_max)
        room_up, room_down = limits.q_max - inside, inside - limits.q_min
        arm_upper = np.minimum(room_up / period, limits.finite_speed)
        arm_lower = np.maximum(-room_down / period, -limits.finite_speed)
        upper = self._limit.copy()
        lower = -upper
        upper[:n_a] = np.maximum(
            np.minimum(arm_upper, np.sqrt(2.0 * up * room_up)), np.maximum(arm_lower, 0.0)
        )
        lower[:n_a] = np.minimum(np.maximum(arm_lower, -np.sqrt(2.0 * down * room_down)), 0.0)
        return lower, upper


def _largest_fraction(
    value: FloatArray, slope: FloatArray, lower: FloatArray, upper: FloatArray
) -> float:
    """The largest ``s in [0, 1]`` with ``value + s slope`` within bounds, or no worse than at 0.

    A bound that ``value`` already breaks is moved to ``value``: the step may not break it more.
    """
    rising, falling = slope > 1e-12, slope < -1e-12
    ratios = np.full(slope.shape, np.inf)
    np.divide(np.maximum(upper, value) - value, slope, out=ratios, where=rising)
    np.divide(np.minimum(lower, value) - value, slope, out=ratios, where=falling)
    return min(max(float(ratios.min()), 0.0), 1.0)
