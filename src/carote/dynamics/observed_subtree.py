r"""The part of a Pinocchio tree that the rows of some joints depend on, as a model of its own.

Row ``i`` of the inverse dynamics (RNEA, thesis eq. 2.37), ``\tau_i = S_i^T f_i``, is the force
transmitted by joint ``i``: the sum over the bodies of its subtree of their inertial, velocity-
product and gravity forces. Those bodies move with the joints of the subtree and with the joints
above it (the base), and with nothing else. A joint that is neither above nor below an observed
joint (a track wheel on the chassis, for a flipper) can then be left out of the tree without
changing the observed rows: :class:`ObservedSubtree` builds that smaller model (the kept joints,
placements, inertias and armature unchanged) and maps the full model's ``(q, v, a)`` onto it.

Pinocchio's RNEA computes each kept body's motion and each subtree's force from the same operands
in the same order in both trees, so the observed rows agree bit for bit with the full model's
(``tests/test_dynamics_observed_subtree.py`` checks it on the vehicle).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from carote.errors import ConfigurationError
from carote.validation import FloatArray

__all__ = ["ObservedSubtree"]


def _joint_of_column(model: pin.Model, column: int) -> int:
    for jid in range(1, model.njoints):
        start = model.joints[jid].idx_v
        if start <= column < start + model.joints[jid].nv:
            return jid
    raise ConfigurationError(f"velocity column {column} is not in 0..{model.nv - 1}")


class ObservedSubtree:
    """The joints above and below the observed velocity columns of ``model``, as a Pinocchio model.

    Args:
        model: The full model.
        rows: Velocity columns of the observed coordinates in ``model`` (one-dof joints or
            single columns of wider ones).

    Attributes:
        model: The smaller model (its joints in the full model's order).
        q_index: Columns of the full ``q`` that make the smaller model's ``q``.
        v_index: Columns of the full ``v`` that make the smaller model's ``v``.
        rows: The observed rows in the smaller model's ``v``, in the order given.
        dropped: Number of joints left out.

    Raises:
        ConfigurationError: ``rows`` is empty or names a column outside ``0..nv-1``.
    """

    def __init__(self, model: pin.Model, rows: Sequence[int]) -> None:
        """Select the joints and build the smaller model."""
        if len(rows) == 0:
            raise ConfigurationError("rows is empty; observe at least one coordinate")
        observed = {_joint_of_column(model, int(row)) for row in rows}
        keep: set[int] = set()
        for jid in range(1, model.njoints):
            ancestor, chain = jid, []
            while ancestor:
                chain.append(ancestor)
                ancestor = model.parents[ancestor]
            if jid in observed:
                keep.update(chain)  # an observed joint and everything above it
            elif observed.intersection(chain):
                keep.add(jid)  # below an observed joint
        reduced = pin.Model()
        reduced.name = model.name
        reduced.gravity = model.gravity
        new_id = {0: 0}
        q_index: list[int] = []
        v_index: list[int] = []
        for jid in sorted(keep):  # parents come before their children in a Pinocchio model
            joint = model.joints[jid]
            new_id[jid] = reduced.addJoint(
                new_id[model.parents[jid]], joint, model.jointPlacements[jid], model.names[jid]
            )
            reduced.appendBodyToJoint(new_id[jid], model.inertias[jid], pin.SE3.Identity())
            q_index.extend(range(joint.idx_q, joint.idx_q + joint.nq))
            v_index.extend(range(joint.idx_v, joint.idx_v + joint.nv))
        self.v_index: npt.NDArray[np.intp] = np.array(v_index, dtype=np.intp)
        self.q_index: npt.NDArray[np.intp] = np.array(q_index, dtype=np.intp)
        armature = np.array(model.armature, dtype=np.float64)
        reduced.armature = armature.take(self.v_index)
        self.model = reduced
        position = {int(column): i for i, column in enumerate(v_index)}
        self.rows: npt.NDArray[np.intp] = np.array(
            [position[int(row)] for row in rows], dtype=np.intp
        )
        self.dropped = model.njoints - 1 - len(keep)

    def reduce_state(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The smaller model's ``(q, v)`` from the full model's."""
        return q.take(self.q_index), v.take(self.v_index)
