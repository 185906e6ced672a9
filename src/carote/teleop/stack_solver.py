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
from carote.teleop.levels import TaskLevel
from carote.validation import FloatArray

__all__ = ["ACTIVE_SET_ROUNDS", "StackSolver"]

#: Rounds of the collision active set: the most violated row joins, and SNS runs again.
ACTIVE_SET_ROUNDS = 6


class StackSolver:
    """SNS on a controller's levels, in the metric ``S = W^-1/2`` of the command weights.

    Args:
        metric: ``S`` per column of ``(u, d alpha / dt)``, or ``None`` for unit weights.
    """

    def __init__(self, metric: FloatArray | None) -> None:
        """Keep the metric."""
        self.metric = metric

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
        levels = list(equalities)
        solution = self._sns(levels, lower, upper, dq_null)
        if inequalities:
            if len(inequalities) == 1:  # the usual case: one collision level, no copy
                J_c, rates_c = inequalities[0].jacobian, inequalities[0].rate
            else:
                J_c = np.vstack([level.jacobian for level in inequalities])
                rates_c = np.concatenate([level.rate for level in inequalities])
            norms = np.maximum(np.linalg.norm(J_c, axis=1), 1e-12)
            active: list[int] = []  # the rows that joined, in the order of the rows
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
        if not np.isfinite(solution.dq).all():  # never send NaN to a robot
            raise NonFiniteError(
                "computed command (u, d alpha/dt)",
                np.flatnonzero(~np.isfinite(solution.dq)).tolist(),
            )
        return solution, levels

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
