"""Ground truth of flipper-terrain contact in a MuJoCo step: forces, joint torques, labels.

Read right after ``mj_step``: MuJoCo then still holds the contacts and constraint forces computed
at the state the step started from, i.e. the forces that acted during the step.

- Contact force of a flipper: the sum over the contacts between its rims and the terrain of
  ``mj_contactForce`` rotated to world axes (the contact frame's rows are normal, tangent 1,
  tangent 2).
- True external joint torque: ``tau_ext = J_c^T f_c`` over the contact rows of the constraint
  solver (joint limits excluded), read at the flipper rows; a flipper row collects only the
  contacts on that flipper's rims, since no other contact point moves with that joint.
- Raw label: some rim-terrain contact with ``dist <= 0`` and normal force above a floor;
  :class:`ContactDebouncer` then holds a new state only after it has lasted a minimum time (the
  facts saw 132 onsets in 6 s of rough ground without it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = [
    "NORMAL_FORCE_FLOOR_N",
    "ContactDebouncer",
    "FlipperContactSample",
    "debounce_labels",
    "flipper_contact_sample",
    "write_flipper_contact",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Normal force [N] below which a touching rim does not count as contact (about 1 % of the
#: vehicle's weight; the contact solver leaves forces of a few tenths of a newton on grazing rims).
NORMAL_FORCE_FLOOR_N = 3.0
#: Offsets of a contact's normal and two tangent rows from its first constraint row.
_FRAME_ROWS = np.arange(3)
#: Flipper indices as a column, for the per-flipper sums.
_FLIPPER_INDEX = np.arange(4)[:, None]


@dataclass(frozen=True)
class FlipperContactSample:
    """Contact ground truth of the four flippers in one step.

    Attributes:
        force_world_n: Summed contact force on each flipper's rims [N], world axes, shape (4, 3).
        normal_force_n: Summed normal force on each flipper's rims [N], shape (4,).
        external_torque_nm: True external torque at each flipper joint [N m], shape (4,).
        touching: Raw label per flipper (dist <= 0 and normal force above the floor), shape (4,).
        deepest_m: Deepest penetration [m] of any vehicle-terrain contact (0 if none).
    """

    force_world_n: FloatArray
    normal_force_n: FloatArray
    external_torque_nm: FloatArray
    touching: BoolArray
    deepest_m: float


def flipper_contact_sample(
    model: Any,
    data: Any,
    flipper_of_geom: npt.NDArray[np.intp],
    flipper_dofs: tuple[int, ...],
    floor_n: float = NORMAL_FORCE_FLOOR_N,
) -> FlipperContactSample:
    """The contact ground truth of the last step (call right after ``mj_step``).

    Args:
        model: The ``mujoco.MjModel``.
        data: The ``mujoco.MjData`` just stepped.
        flipper_of_geom: For each geom id, the flipper index 0-3 of the rim, or -1.
        flipper_dofs: qvel addresses of the four flippers.
        floor_n: Normal-force floor [N] of the raw label.
    """
    force_world = np.zeros((4, 3))
    normal = np.zeros(4)
    torque = np.zeros(4)
    touching = np.zeros(4, dtype=bool)
    deepest = write_flipper_contact(
        model, data, flipper_of_geom, flipper_dofs, floor_n, force_world, normal, torque, touching
    )
    return FlipperContactSample(force_world, normal, torque, touching, deepest)


def write_flipper_contact(
    model: Any,
    data: Any,
    flipper_of_geom: npt.NDArray[np.intp],
    flipper_dofs: tuple[int, ...] | list[int],
    floor_n: float,
    force_world_n: FloatArray,
    normal_force_n: FloatArray,
    external_torque_nm: FloatArray,
    touching: BoolArray,
) -> float:
    """:func:`flipper_contact_sample` written into given arrays (an episode's rows, no allocation).

    Args:
        model: The ``mujoco.MjModel``.
        data: The ``mujoco.MjData`` just stepped.
        flipper_of_geom: For each geom id, the flipper index 0-3 of the rim, or -1.
        flipper_dofs: qvel addresses of the four flippers.
        floor_n: Normal-force floor [N] of the raw label.
        force_world_n: Output (4, 3), overwritten.
        normal_force_n: Output (4,), overwritten.
        external_torque_nm: Output (4,), overwritten.
        touching: Output (4,), overwritten.

    Returns:
        The deepest penetration [m] of any vehicle-terrain contact (0 if none).
    """
    import mujoco

    force_world_n[:] = 0.0
    normal_force_n[:] = 0.0
    touching[:] = False
    count = int(data.ncon)
    if count == 0:
        external_torque_nm[:] = 0.0
        return 0.0
    contacts = data.contact
    dist = contacts.dist[:count]
    owner1 = flipper_of_geom[contacts.geom1[:count]]
    owner = np.maximum(owner1, flipper_of_geom[contacts.geom2[:count]])
    mine = np.flatnonzero(owner >= 0)
    if mine.size:
        address = contacts.efc_address[mine]
        if model.opt.cone == int(mujoco.mjtCone.mjCONE_ELLIPTIC) and np.all(
            (contacts.dim[mine] == 3) & (address >= 0)
        ):
            # elliptic cones keep a condim-3 contact's force in its frame as three rows
            local = data.efc_force[address[:, None] + _FRAME_ROWS]
        else:
            local = np.zeros((mine.size, 6))
            for row, i in enumerate(mine.tolist()):
                mujoco.mj_contactForce(model, data, i, local[row])
        # the contact frame's rows are normal, tangent 1, tangent 2: world force = frame^T f;
        # the force acts from geom1 on geom2, so flip it where the rim is geom1
        frames = contacts.frame[mine].reshape(-1, 3, 3)
        world = (frames * local[:, :3, None]).sum(axis=1)
        world *= np.where(owner1[mine] >= 0, -1.0, 1.0)[:, None]
        flippers = owner[mine]
        # sums per flipper (few contacts: a 4 x m selection matrix beats np.add.at)
        select = (flippers == _FLIPPER_INDEX).astype(np.float64)
        force_world_n += select @ world
        normal_force_n += select @ local[:, 0]
        touching[flippers[(dist[mine] <= 0.0) & (local[:, 0] > floor_n)]] = True
    # MuJoCo orders the constraint rows equality, friction loss, joint limits, then contacts, and
    # qfrc_constraint = J^T f over all of them: without rows before the contacts it is the contact
    # torque; otherwise zero those rows (a joint limit's reaction is not a terrain torque)
    before_contacts = int(data.ne) + int(data.nf) + int(data.nl)
    if before_contacts == 0:
        external_torque_nm[:] = data.qfrc_constraint[list(flipper_dofs)]
    else:
        forces = data.efc_force[: int(data.nefc)].copy()
        forces[:before_contacts] = 0.0
        full = np.zeros(model.nv)
        mujoco.mj_mulJacTVec(model, data, full, forces)
        external_torque_nm[:] = full[list(flipper_dofs)]
    return -min(0.0, float(dist.min()))


def debounce_labels(raw: npt.ArrayLike, hold_s: float, dt_s: float) -> BoolArray:
    """:class:`ContactDebouncer` applied to a whole label sequence at once (same output).

    A label takes the raw value once that value has lasted ``m = ceil(hold / h)`` samples and
    keeps it until another value has; the initial state is False.

    Args:
        raw: Raw labels, shape (n, k).
        hold_s: Hold time [s].
        dt_s: Sample time [s].

    Returns:
        The debounced labels, shape (n, k).
    """
    labels = np.asarray(raw, dtype=bool)
    needed = max(1, int(np.ceil(hold_s / dt_s - 1e-9)))
    n = labels.shape[0]
    if n == 0:
        return labels.copy()
    index = np.arange(n)[:, None]
    starts = np.ones(labels.shape, dtype=bool)
    starts[1:] = labels[1:] != labels[:-1]
    run_start = np.maximum.accumulate(np.where(starts, index, 0), axis=0)
    held = index - run_start + 1 >= needed
    last_held = np.maximum.accumulate(np.where(held, index, -1), axis=0)
    taken = np.take_along_axis(labels, np.maximum(last_held, 0), axis=0)
    return np.where(last_held >= 0, taken, False)


class ContactDebouncer:
    r"""Per-flipper label that changes only after the raw label has held for ``hold_s``.

    .. math:: y_k = \begin{cases} c_k & \text{if } c_{k-m+1} = \dots = c_k \\
              y_{k-1} & \text{otherwise} \end{cases}, \qquad m = \lceil hold / h \rceil

    Attributes:
        state: The debounced labels, shape (4,).
    """

    def __init__(self, hold_s: float, dt_s: float) -> None:
        """Debounce with a hold time ``hold_s`` [s] at sample time ``dt_s`` [s]."""
        self._needed = max(1, int(np.ceil(hold_s / dt_s - 1e-9)))
        self._run = np.zeros(4, dtype=np.int64)
        self._last = np.zeros(4, dtype=bool)
        self.state: BoolArray = np.zeros(4, dtype=bool)

    def update(self, raw: BoolArray) -> BoolArray:
        """Feed one raw sample (4,); returns the debounced labels (a copy)."""
        same = raw == self._last
        self._run = np.where(same, self._run + 1, 1)
        self._last = raw.copy()
        self.state = np.where(self._run >= self._needed, raw, self.state)
        return self.state.copy()
