"""The orbit controller's solve: the prioritized SNS with the collision rows as an active set.

The equality levels (the orbit task and the secondary levels) are solved first by
:func:`carote.redundancy.sns_stack` within the command box; then, one round at a time, the
inequality row (a collision lower bound of eq. 3.5) the solution violates most, measured as a
distance rate (its gap divided by the row's norm), joins one level at the top of the stack and
SNS runs again, until no row is violated or after :data:`ACTIVE_SET_ROUNDS` rounds.

One row per round, not every violated row at once: the pairs of one obstacle with neighbouring
links (forearm, wrist, end effector) give nearly parallel rows with different rates, and made
equalities together they ask for a large velocity along their small difference. SNS then
saturated the arm and scaled the collision level below 1 and the orbit levels to 0, the next
period's solution no longer violated them, and the arm alternated between the two solutions at
full rate (issue 13's box beside the path: ``chatter_fraction`` 0.27 on a kinematic plant). The
row the most violated one does not already satisfy joins in a later round.

The active set keeps a memory of one period (:meth:`StackSolver.reset` forgets it): a row that
was active in the last period and that this period's solution meets, but separates its pair by
less than ``collision_release_rate`` faster than the row asks, stays active. Without it a row
near the edge of being met joined in one period and left in the next, and the command jumped
between the two solutions (issue 13's branch switching, docs/orbit_battery.md).

When a level ends scaled below one, the greedy SNS can have bought the last bit of its scale with
a full-speed motion (a level almost singular on the joints left free, e.g. the sagittal orbit
level once a joint brakes at its position limit): :meth:`StackSolver.trade_scale` then gives up
a little of each scaled level's scale for much less motion (:mod:`carote.teleop.least_motion`,
``scale_motion_weight``). Where every level is met the SNS solution is kept as it is (also
with joints held at a bound: trading there too made the unreachable-command runs of
``tests/test_orbit_reachability.py`` switch between two far-apart solutions).

The solve happens in the metric of ``command_weights``: with ``u = S y``, ``S = W^-1/2``, the
weighted least-norm problem becomes the plain one in ``y`` (eq. 2.20).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence

import numpy as np

from carote.errors import NonFiniteError
from carote.redundancy import SNSStackResult, sns_stack
from carote.teleop._least_motion_kernel import trade_kernel
from carote.teleop.least_motion import QP_RANK_RATIO, QP_TOLERANCE, least_motion_reference
from carote.teleop.levels import TaskLevel
from carote.validation import FloatArray

__all__ = ["ACTIVE_SET_ROUNDS", "StackSolver"]

#: Rounds of the collision active set: the most violated row joins, and SNS runs again.
ACTIVE_SET_ROUNDS = 6
#: A level's scale below ``1 - SCALED`` counts as scaled (the trade of scale for motion runs).
SCALED = 1e-9
#: A level's residual above this [m/s, rad/s] makes it a least-squares level in the trade.
RESIDUAL = 1e-9
#: Violation [m/s] of a collision row tolerated by the trade (the active set's own tolerance).
ROW_TOLERANCE = 1e-9
#: Weight [rad/s per m/s] of a least-squares level's residual against the motion in the trade:
#: a conflicting level may give up 1 m/s of its task rate for 1 rad/s less motion.
RESIDUAL_WEIGHT = 1.0


class StackSolver:
    """SNS on a controller's levels, in the metric ``S = W^-1/2`` of the command weights.

    Args:
        metric: ``S`` per column of ``(u, d alpha / dt)``, or ``None`` for unit weights.
        scale_motion_weight: ``c`` [rad/s, m/s in the metric]: the motion a whole unit of a
            scaled level's scale is worth (``scale_motion_weight`` of :class:`OrbitParams`);
            0 keeps the greedy SNS solution.
        collision_release_rate: Separation rate [m/s] beyond a collision row's own that the
            solution must reach before a row active in the last period is released
            (``collision_release_rate`` of :class:`OrbitParams`); 0 keeps no memory.
        scale_continuity_weight: ``lambda``: the weight, in the trade, of the distance to the
            last period's solution against the distance to the null-space reference
            (``scale_continuity_weight`` of :class:`OrbitParams`); 0 ignores the last period.
    """

    def __init__(
        self,
        metric: FloatArray | None,
        scale_motion_weight: float = 0.0,
        collision_release_rate: float = 0.0,
        scale_continuity_weight: float = 0.0,
    ) -> None:
        """Keep the metric, the trade's weights and the release rate."""
        self.metric = metric
        self.scale_motion_weight = scale_motion_weight
        self.collision_release_rate = collision_release_rate
        self.scale_continuity_weight = scale_continuity_weight
        #: The keys of the collision rows active in the last period.
        self._active_keys: frozenset[str] = frozenset()
        #: The last period's solution ``(u, d alpha / dt)``, or ``None``.
        self._previous_dq: FloatArray | None = None

    def reset(self) -> None:
        """Forget the collision rows active in the last period and the last solution."""
        self._active_keys = frozenset()
        self._previous_dq = None

    def forget_solution(self) -> None:
        """Forget the last solution only (a period that sent another command: a stop, a reflex)."""
        self._previous_dq = None

    def inherit(self, previous: StackSolver) -> None:
        """Take over the memory of ``previous``: its last active collision rows and solution.

        For new parameters mid-run (a sweep assigns them every period).
        """
        self._active_keys = previous._active_keys
        self._previous_dq = previous._previous_dq

    def solve(
        self,
        inequalities: Sequence[TaskLevel],
        equalities: Sequence[TaskLevel],
        lower: FloatArray,
        upper: FloatArray,
        dq_null: FloatArray,
    ) -> tuple[SNSStackResult, list[TaskLevel]]:
        """SNS on the equality levels, then with the inequality rows it violates, one a round.

        Args:
            inequalities: Levels of lower bounds ``J (u, d alpha/dt) >= rate``.
            equalities: Levels to meet, highest priority first.
            lower: Lower bounds of the box ``(n_u + 1,)``.
            upper: Upper bounds of the box ``(n_u + 1,)``.
            dq_null: Velocity to follow in the null space of every level ``(n_u + 1,)``.

        Returns:
            The solution and the levels it solved (the active collision rows first).

        Raises:
            NonFiniteError: a non-finite command (never sent to a robot).
        """
        try:
            return self._solve(inequalities, equalities, lower, upper, dq_null)
        except Exception:
            self._previous_dq = None  # no solution this period: none to stay near in the next
            raise

    def _solve(
        self,
        inequalities: Sequence[TaskLevel],
        equalities: Sequence[TaskLevel],
        lower: FloatArray,
        upper: FloatArray,
        dq_null: FloatArray,
    ) -> tuple[SNSStackResult, list[TaskLevel]]:
        """:meth:`solve`'s body."""
        levels = list(equalities)
        solution = self._sns(levels, lower, upper, dq_null)
        active: list[int] = []  # the rows that joined, in the order of the rows
        keys: list[str] = []
        if inequalities:
            if len(inequalities) == 1:  # the usual case: one collision level, no copy
                J_c, rates_c = inequalities[0].jacobian, inequalities[0].rate
            else:
                J_c = np.vstack([level.jacobian for level in inequalities])
                rates_c = np.concatenate([level.rate for level in inequalities])
            norms = np.maximum(np.linalg.norm(J_c, axis=1), 1e-12)
            box = (lower, upper, dq_null)
            solution, levels = self._rounds(equalities, J_c, rates_c, norms, active, solution, box)
            if self.collision_release_rate > 0.0:
                keys = _row_keys(inequalities)
            if self._active_keys and keys:
                # The rows active in the last period that this solution meets by less than
                # the release rate stay active; then the rounds go on from there.
                slack = ((J_c @ solution.dq - rates_c) / norms).tolist()
                held = [
                    index
                    for index, key in enumerate(keys)
                    if key in self._active_keys
                    and index not in active
                    and slack[index] < self.collision_release_rate
                ]
                if held:
                    for index in held:
                        bisect.insort(active, index)
                    levels = [TaskLevel("collision", J_c[active], rates_c[active]), *equalities]
                    solution = self._sns(levels, lower, upper, dq_null)
                    solution, levels = self._rounds(
                        equalities, J_c, rates_c, norms, active, solution, box
                    )
        self._active_keys = frozenset(keys[index] for index in active if keys and keys[index])
        if self.scale_motion_weight > 0.0 and min(solution.scales) < 1.0 - SCALED:
            solution = self.trade_scale(solution, levels, inequalities, lower, upper, dq_null)
        if not np.isfinite(solution.dq).all():  # never send NaN to a robot
            self._previous_dq = None
            raise NonFiniteError(
                "computed command (u, d alpha/dt)",
                np.flatnonzero(~np.isfinite(solution.dq)).tolist(),
            )
        self._previous_dq = solution.dq.copy()
        return solution, levels

    def _trade_weights(
        self,
        dq_null: FloatArray,
        S: FloatArray,
        levels: Sequence[TaskLevel],
        solution: SNSStackResult,
    ) -> tuple[FloatArray, float, float, frozenset[int]]:
        r"""The trade's reference and weights with the last period's solution in the cost.

        .. math:: \tfrac12 \lVert y - y_0 \rVert^2 + \tfrac\lambda2 \lVert y - y_p \rVert^2
           + \tfrac{c^2}2 \sum_k (s_k - s_k^*)^2 + \tfrac{w^2}2 \sum_k \lVert r_k \rVert^2
           = \tfrac{1+\lambda}2 \Bigl( \lVert y - \tfrac{y_0 + \lambda y_p}{1+\lambda}
           \rVert^2 + \tfrac{c^2}{1+\lambda} \sum_k (s_k - s_k^*)^2
           + \tfrac{w^2}{1+\lambda} \sum_k \lVert r_k \rVert^2 \Bigr) + \text{const}

        with ``y_0 = S dq_null`` the null-space reference and ``y_p = dq_prev / S`` the last
        period's solution in the metric: the same QP with the reference
        ``dq_null' = (dq_null + lambda dq_prev / S^2) / (1 + lambda)`` and the weights
        ``c' = c / sqrt(1 + lambda)``, ``w' = w / sqrt(1 + lambda)``.

        With collision rows in the stack the last solution may be the one that drove the pair
        together: the term then applies only where SNS met the collision level whole (scale 1,
        no residual), and that level's scale is kept (no push apart is traded for staying near
        the last command; issue 15's contact reflex on ``unseen-box``: the longest contact
        54 -> 234 ms with the push tradeable). Where SNS scaled the collision level, or met it
        only in the least-squares sense (rows in conflict), the term is off.

        Returns:
            ``(dq_null', c', w', the levels whose scale is kept)``; ``(dq_null, c, w, {})``
            without the term.
        """
        weight = self.scale_continuity_weight
        previous = self._previous_dq
        c, w = self.scale_motion_weight, RESIDUAL_WEIGHT
        collision = [k for k, level in enumerate(levels) if level.name == "collision"]
        if (
            weight <= 0.0
            or previous is None
            or previous.shape != dq_null.shape
            or any(solution.scales[k] < 1.0 - SCALED for k in collision)
            or any(np.abs(solution.residuals[k]).max(initial=0.0) > RESIDUAL for k in collision)
        ):
            return dq_null, c, w, frozenset()
        reference = (dq_null + weight * previous / (S * S)) / (1.0 + weight)
        shrink = math.sqrt(1.0 + weight)
        return reference, c / shrink, w / shrink, frozenset(collision)

    def _rounds(
        self,
        equalities: Sequence[TaskLevel],
        J_c: FloatArray,
        rates_c: FloatArray,
        norms: FloatArray,
        active: list[int],
        solution: SNSStackResult,
        box: tuple[FloatArray, FloatArray, FloatArray],
    ) -> tuple[SNSStackResult, list[TaskLevel]]:
        """The rounds of the active set from the rows ``active`` (extended in place).

        Args:
            equalities: The equality levels.
            J_c: Every collision row ``(m, n_u + 1)``.
            rates_c: Their lower bounds ``(m,)`` [m/s].
            norms: Their norms ``(m,)``.
            active: The rows active so far, in order; ``solution`` is the stack's with them.
            solution: The SNS solution with ``active`` on top.
            box: ``(lower, upper, dq_null)``.

        Returns:
            The solution and the levels it solved (the active rows first).
        """
        lower, upper, dq_null = box
        levels = list(equalities)
        if active:
            levels = [TaskLevel("collision", J_c[active], rates_c[active]), *equalities]
        for _ in range(ACTIVE_SET_ROUNDS):
            # The gaps as NumPy computes them, then the search in Python floats: the
            # first largest gap of a row not yet active (NumPy's argmax), or none
            # where a gap is NaN (argmax would pick the NaN, which is not > 1e-9).
            gaps = ((rates_c - J_c @ solution.dq) / norms).tolist()
            for index in active:
                gaps[index] = -math.inf
            if any(gap != gap for gap in gaps):
                break
            worst = max(range(len(gaps)), key=gaps.__getitem__)
            if not gaps[worst] > 1e-9:
                break
            bisect.insort(active, worst)
            top = TaskLevel("collision", J_c[active], rates_c[active])
            levels = [top, *equalities]
            solution = self._sns(levels, lower, upper, dq_null)
        return solution, levels

    def trade_scale(
        self,
        solution: SNSStackResult,
        levels: Sequence[TaskLevel],
        inequalities: Sequence[TaskLevel],
        lower: FloatArray,
        upper: FloatArray,
        dq_null: FloatArray,
    ) -> SNSStackResult:
        r"""Give up a little of the scaled levels' scales for much less motion.

        Runs where SNS scaled a level below 1 (where the greedy saturation can have bought the
        last bit of a scale with a full-speed motion). With ``y = dq / S``, one variable
        ``sigma_k = c s_k`` per level ``k`` that SNS met at a scale ``s_k^* > 0`` and, for a
        level it met in the least-squares sense (a conflict, DLS), its residual ``r_k``, the QP
        of :func:`carote.teleop.least_motion.least_motion` is

        .. math:: \min \tfrac12 \lVert y - y_{ref} \rVert^2
           + \tfrac12 \sum_k c^2 (s_k - s_k^*)^2 + \tfrac12 \sum_k w^2 \lVert r_k \rVert^2
           \quad \text{s.t.} \quad J_k S y - s_k \dot x_k = r_k, \;
           0 \le s_k \le s_k^*, \; l \le S y \le u,

        with ``r_k = 0`` for a level met exactly and ``w`` = :data:`RESIDUAL_WEIGHT`. No scale
        rises above what SNS gave it (a lower level cannot take a higher one's freedom); a
        level SNS left at scale 0 is not constrained; the QP starts from the SNS solution,
        which is feasible. A collision row SNS met stays met; a row of a scaled collision
        level may give up its push, but its pair may not approach (rate ``min(rate, 0)``):
        the step from the SNS solution is shortened where a row would end below that floor.

        Args:
            solution: The SNS solution of ``levels``.
            levels: The levels solved (the active collision rows first).
            inequalities: Every collision level (its rows that were not active are checked).
            lower: Lower bounds of the box ``(n_u + 1,)``.
            upper: Upper bounds of the box ``(n_u + 1,)``.
            dq_null: The null-space reference ``(n_u + 1,)``.

        Returns:
            The solution with the new command and scales (residuals and paths as SNS gave them).

        Runs as one compiled call (:func:`carote.teleop._least_motion_kernel._trade`: the QP's
        assembly, :func:`carote.teleop.least_motion.least_motion` and the floor of the
        collision rows); :meth:`trade_scale_reference` is the same in NumPy.
        """
        S = np.ones(lower.size) if self.metric is None else self.metric
        dq_null, c, w, keep = self._trade_weights(dq_null, S, levels, solution)
        kept = [k for k, scale in enumerate(solution.scales) if scale > 0.0]
        n = lower.size
        soft = np.array(
            [np.abs(solution.residuals[k]).max(initial=0.0) > RESIDUAL for k in kept], dtype=bool
        )
        if kept:
            J = np.vstack([levels[k].jacobian for k in kept])
            rates = np.concatenate([levels[k].rate for k in kept])
            residual = np.concatenate([solution.residuals[k] for k in kept])
        else:  # every level at scale 0: the reference alone, within the box and the floors
            J, rates, residual = np.zeros((0, n)), np.zeros(0), np.zeros(0)
        sizes = [levels[k].jacobian.shape[0] for k in kept]
        row_level = np.repeat(np.arange(len(kept), dtype=np.int64), sizes)
        sigma = np.array([c * solution.scales[k] for k in kept], dtype=np.float64)
        if not inequalities:
            J_c, rates_c = np.zeros((0, n)), np.zeros(0)
        elif len(inequalities) == 1:
            J_c, rates_c = inequalities[0].jacobian, inequalities[0].rate
        else:
            J_c = np.vstack([level.jacobian for level in inequalities])
            rates_c = np.concatenate([level.rate for level in inequalities])
        traded = np.empty(len(kept))
        fixed = np.array([k in keep for k in kept], dtype=bool)
        dq = trade_kernel()(
            J,
            rates,
            row_level,
            soft,
            fixed,
            sigma,
            residual,
            np.ascontiguousarray(S, dtype=np.float64),
            np.array([lower, upper, dq_null]),
            solution.dq,
            np.array([c, w, QP_TOLERANCE, QP_RANK_RATIO, ROW_TOLERANCE]),
            np.ascontiguousarray(J_c),
            rates_c,
            4 * (n + len(kept) + sum(size for size, met in zip(sizes, soft, strict=True) if met))
            + 8,  # the QP's default cap: 4 per variable and 8
            traded,
        )
        scales = list(solution.scales)
        for column, k in enumerate(kept):
            scales[k] = float(traded[column])
        saturated = (dq >= upper - 1e-12) | (dq <= lower + 1e-12)
        return SNSStackResult(
            dq,
            tuple(scales),
            solution.residuals,
            saturated,
            solution.iterations,
            solution.paths,
        )

    def trade_scale_reference(
        self,
        solution: SNSStackResult,
        levels: Sequence[TaskLevel],
        inequalities: Sequence[TaskLevel],
        lower: FloatArray,
        upper: FloatArray,
        dq_null: FloatArray,
    ) -> SNSStackResult:
        """:meth:`trade_scale` in NumPy, with :func:`least_motion_reference` (for the tests).

        Args:
            solution: The SNS solution of ``levels``.
            levels: The levels solved (the active collision rows first).
            inequalities: Every collision level (its rows that were not active are checked).
            lower: Lower bounds of the box ``(n_u + 1,)``.
            upper: Upper bounds of the box ``(n_u + 1,)``.
            dq_null: The null-space reference ``(n_u + 1,)``.

        Returns:
            The solution with the new command and scales.
        """
        S = np.ones(lower.size) if self.metric is None else self.metric
        dq_null, c, w, keep = self._trade_weights(dq_null, S, levels, solution)
        kept = [k for k, scale in enumerate(solution.scales) if scale > 0.0]
        soft = [k for k in kept if np.abs(solution.residuals[k]).max(initial=0.0) > RESIDUAL]
        n = lower.size
        sizes = [levels[k].jacobian.shape[0] for k in kept]
        m, n_soft = sum(sizes), sum(levels[k].jacobian.shape[0] for k in soft)
        A = np.zeros((m, n + len(kept) + n_soft))
        row, extra = 0, n + len(kept)
        for column, (k, size) in enumerate(zip(kept, sizes, strict=True)):
            A[row : row + size, :n] = levels[k].jacobian * S
            A[row : row + size, n + column] = -levels[k].rate / c
            if k in soft:  # epsilon = w r: the residual, free, at a cost |epsilon|^2 / 2
                A[row : row + size, extra : extra + size] = -np.eye(size) / w
                extra += size
            row += size
        sigma = np.array([c * solution.scales[k] for k in kept])
        residuals = [w * solution.residuals[k] for k in soft]
        start = np.concatenate([solution.dq / S, sigma, *residuals])
        free = np.full(n_soft, np.inf)
        floors = [sigma[i] if k in keep else 0.0 for i, k in enumerate(kept)]
        z = least_motion_reference(
            A,
            start,
            np.concatenate([lower / S, np.array(floors), -free]),
            np.concatenate([upper / S, sigma, free]),
            np.concatenate([S * dq_null, sigma, np.zeros(n_soft)]),
        )
        length = 1.0
        if inequalities:  # no collision row may end worse than its floor on the way
            J_c = np.vstack([level.jacobian for level in inequalities])
            rates_c = np.concatenate([level.rate for level in inequalities])
            dq0 = solution.dq
            achieved = J_c @ dq0
            # A row SNS met stays met; a row it could not meet (a scaled collision level)
            # may give up its push, but its pair may not approach any faster.
            met = achieved >= rates_c - ROW_TOLERANCE
            floor = np.minimum(np.where(met, rates_c, np.minimum(rates_c, 0.0)), achieved)
            before = achieved - floor
            change = J_c @ (z[:n] * S - dq0)
            for gap, slope in zip(before, change, strict=True):
                if gap + slope < -ROW_TOLERANCE:  # this row would end below its floor
                    length = min(length, max(gap + ROW_TOLERANCE, 0.0) / -slope)
        z = start + length * (z - start)
        scales = list(solution.scales)
        for column, k in enumerate(kept):
            scales[k] = float(z[n + column] / c)
        dq = np.minimum(np.maximum(z[:n] * S, lower), upper)
        saturated = (dq >= upper - 1e-12) | (dq <= lower + 1e-12)
        return SNSStackResult(
            dq,
            tuple(scales),
            solution.residuals,
            saturated,
            solution.iterations,
            solution.paths,
        )

    def _sns(
        self, levels: Sequence[TaskLevel], lower: FloatArray, upper: FloatArray, dq_null: FloatArray
    ) -> SNSStackResult:
        """SNS stack in the metric (the plain stack when all weights are 1).

        The levels come from a validated state, so the stack's input checks are skipped; the
        command is checked for NaN afterwards.
        """
        damping = [level.damping for level in levels]
        S = self.metric
        if S is None:
            tasks = [(level.jacobian, level.rate) for level in levels]
            return sns_stack(tasks, lower, upper, dq_null, damping=damping, check_inputs=False)
        scaled_tasks = [(level.jacobian * S, level.rate) for level in levels]
        scaled = sns_stack(
            scaled_tasks, lower / S, upper / S, S * dq_null, damping=damping, check_inputs=False
        )
        return SNSStackResult(
            scaled.dq * S,
            scaled.scales,
            scaled.residuals,
            scaled.saturated,
            scaled.iterations,
            scaled.paths,
        )


def _row_keys(inequalities: Sequence[TaskLevel]) -> list[str]:
    """One key per collision row (the pair it stands for), ``""`` for a row without one."""
    keys: list[str] = []
    for level in inequalities:
        rows = level.jacobian.shape[0]
        keys.extend(level.keys if len(level.keys) == rows else [""] * rows)
    return keys
