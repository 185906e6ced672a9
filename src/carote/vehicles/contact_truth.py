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

:func:`write_flipper_contact` is the numpy reference; an episode reads its step through
:class:`FlipperContactWriter`, the same numbers from a compiled loop.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from carote.errors import ShapeError
from carote.vehicles._contact_kernel import (
    FALLBACK,
    MAX_FLIPPER_CONTACTS,
    flipper_contact_kernel,
)

__all__ = [
    "MAX_FLIPPER_CONTACTS",
    "NORMAL_FORCE_FLOOR_N",
    "ContactDebouncer",
    "FlipperContactSample",
    "FlipperContactWriter",
    "compile_contact_kernel",
    "contact_kernel_is_exact",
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
        _add_flipper_sums(
            local, contacts.frame[mine], owner1[mine] >= 0, owner[mine], dist[mine], floor_n,
            force_world_n, normal_force_n, touching,
        )  # fmt: skip
    _write_external_torque(model, data, list(flipper_dofs), external_torque_nm)
    return -min(0.0, float(dist.min()))


def _add_flipper_sums(
    local: FloatArray,
    frames: FloatArray,
    rim_is_first: BoolArray,
    flippers: npt.NDArray[np.intp],
    dist: FloatArray,
    floor_n: float,
    force_world_n: FloatArray,
    normal_force_n: FloatArray,
    touching: BoolArray,
) -> None:
    """Add the flipper contacts' forces to the per-flipper sums and set the raw labels.

    Args:
        local: Force of each flipper contact in its frame, (m, 3) or more columns.
        frames: Contact frames, (m, 9), rows normal, tangent 1, tangent 2.
        rim_is_first: Whether the rim is the contact's ``geom1``, (m,).
        flippers: Flipper index of each contact, (m,).
        dist: Contact distances [m], (m,).
        floor_n: Normal-force floor [N] of the raw label.
        force_world_n: (4, 3), added to.
        normal_force_n: (4,), added to.
        touching: (4,), set where a flipper touches.
    """
    # the contact frame's rows are normal, tangent 1, tangent 2: world force = frame^T f;
    # the force acts from geom1 on geom2, so flip it where the rim is geom1
    world = (frames.reshape(-1, 3, 3) * local[:, :3, None]).sum(axis=1)
    world *= np.where(rim_is_first, -1.0, 1.0)[:, None]
    # sums per flipper (few contacts: a 4 x m selection matrix beats np.add.at)
    select = (flippers == _FLIPPER_INDEX).astype(np.float64)
    force_world_n += select @ world
    normal_force_n += select @ local[:, 0]
    touching[flippers[(dist <= 0.0) & (local[:, 0] > floor_n)]] = True


def _write_external_torque(
    model: Any, data: Any, flipper_dofs: list[int] | npt.NDArray[np.intp], out: FloatArray
) -> None:
    """The contact rows' joint torque ``J_c^T f_c`` at the flipper rows, written into ``out``."""
    # MuJoCo orders the constraint rows equality, friction loss, joint limits, then contacts, and
    # qfrc_constraint = J^T f over all of them: without rows before the contacts it is the contact
    # torque; otherwise zero those rows (a joint limit's reaction is not a terrain torque)
    before_contacts = int(data.ne) + int(data.nf) + int(data.nl)
    if before_contacts == 0:
        out[:] = data.qfrc_constraint[flipper_dofs]
    else:
        import mujoco

        forces = data.efc_force[: int(data.nefc)].copy()
        forces[:before_contacts] = 0.0
        full = np.zeros(model.nv)
        mujoco.mj_mulJacTVec(model, data, full, forces)
        out[:] = full[flipper_dofs]


class FlipperContactWriter:
    """:func:`write_flipper_contact` for one model, its loop compiled (the same numbers, bit for bit).

    The per-model constants (the cone, the flipper rows) are read once; each :meth:`write` runs
    the compiled loop of :mod:`carote.vehicles._contact_kernel` over MuJoCo's contacts, and takes
    :func:`write_flipper_contact` itself where that loop does not apply: no contacts, pyramidal
    cones, a flipper contact whose force is not three constraint rows, more than
    ``MAX_FLIPPER_CONTACTS`` (15) flipper contacts, or a machine whose BLAS sums in another order
    than the loop (:func:`contact_kernel_is_exact`).

    Args:
        model: The ``mujoco.MjModel``.
        flipper_of_geom: For each geom id, the flipper index 0-3 of the rim, or -1.
        flipper_dofs: qvel addresses of the four flippers.
        floor_n: Normal-force floor [N] of the raw label.
    """

    def __init__(
        self,
        model: Any,
        flipper_of_geom: npt.NDArray[np.intp],
        flipper_dofs: tuple[int, ...] | list[int],
        floor_n: float = NORMAL_FORCE_FLOOR_N,
    ) -> None:
        """Read the model's constants and fetch the compiled loop."""
        import mujoco

        self._model = model
        self._flipper_of_geom = np.ascontiguousarray(flipper_of_geom, dtype=np.intp)
        if self._flipper_of_geom.shape != (model.ngeom,):  # the loop reads it unchecked
            raise ShapeError("flipper_of_geom", f"({model.ngeom},)", self._flipper_of_geom.shape)
        self._dof_list = [int(d) for d in flipper_dofs]
        self._dofs = np.asarray(self._dof_list, dtype=np.intp)
        self._floor_n = float(floor_n)
        self._compiled = (
            model.opt.cone == int(mujoco.mjtCone.mjCONE_ELLIPTIC) and contact_kernel_is_exact()
        )
        self._kernel = flipper_contact_kernel()

    def write(
        self,
        data: Any,
        force_world_n: FloatArray,
        normal_force_n: FloatArray,
        external_torque_nm: FloatArray,
        touching: BoolArray,
    ) -> float:
        """Write the last step's ground truth into the given rows (see :func:`write_flipper_contact`).

        Args:
            data: The ``mujoco.MjData`` just stepped.
            force_world_n: Output (4, 3), C-contiguous, overwritten.
            normal_force_n: Output (4,), overwritten.
            external_torque_nm: Output (4,), overwritten.
            touching: Output (4,), overwritten.

        Returns:
            The deepest penetration [m] of any vehicle-terrain contact (0 if none).
        """
        count = data.ncon
        if count and self._compiled:
            contacts = data.contact
            depth = self._kernel(
                count, contacts.dist, contacts.geom1, contacts.geom2, contacts.efc_address,
                contacts.dim, contacts.frame, data.efc_force, self._flipper_of_geom,
                self._floor_n, force_world_n, normal_force_n, touching,
            )  # fmt: skip
            if depth != FALLBACK:
                _write_external_torque(self._model, data, self._dofs, external_torque_nm)
                return float(depth)
        return write_flipper_contact(
            self._model, data, self._flipper_of_geom, self._dof_list, self._floor_n,
            force_world_n, normal_force_n, external_torque_nm, touching,
        )  # fmt: skip


@functools.cache
def contact_kernel_is_exact() -> bool:
    """Whether the compiled loop gives numpy's sums bit for bit here (checked once per process).

    The loop reproduces the summation order of the BLAS behind numpy's matrix-vector product
    (see :mod:`carote.vehicles._contact_kernel`); another BLAS may sum in another order. This
    runs both on random flipper contacts, 1 to ``MAX_FLIPPER_CONTACTS`` of them, twelve draws
    each, laid out as MuJoCo lays them out (strided rows of a contact record); where any sum
    differs, :class:`FlipperContactWriter` takes the numpy path.
    """
    kernel = flipper_contact_kernel()
    rng = np.random.default_rng(20261215)
    force, normal, touching = np.zeros((4, 3)), np.zeros(4), np.zeros(4, dtype=bool)
    expected_force, expected_normal = np.zeros((4, 3)), np.zeros(4)
    expected_touching = np.zeros(4, dtype=bool)
    # geom 0 is terrain, geoms 1-4 the rims of flippers 0-3
    flipper_of_geom = np.array([-1, 0, 1, 2, 3], dtype=np.intp)
    for m in range(1, MAX_FLIPPER_CONTACTS + 1):
        for _ in range(12):
            # one contact record per row, as MuJoCo's views stride through its contact structs
            record = np.zeros((m, 16))
            dist, frame = record[:, 0], record[:, 1:10]
            dist[:] = rng.uniform(-0.01, 0.005, m)
            frame[:] = rng.standard_normal((m, 9))
            ids = np.zeros((m, 4), dtype=np.int32)
            geom1, geom2, address, dim = ids[:, 0], ids[:, 1], ids[:, 2], ids[:, 3]
            rims = rng.integers(1, 5, m)
            first = rng.random(m) < 0.5
            geom1[:] = np.where(first, rims, 0)
            geom2[:] = np.where(first, 0, rims)
            address[:] = 3 * np.arange(m)
            dim[:] = 3
            efc_force = rng.uniform(0.0, 200.0, 3 * m) * np.tile([1.0, 0.3, 0.3], m)
            depth = kernel(
                m, dist, geom1, geom2, address, dim, frame, efc_force, flipper_of_geom,
                NORMAL_FORCE_FLOOR_N, force, normal, touching,
            )  # fmt: skip
            expected_force[:], expected_normal[:], expected_touching[:] = 0.0, 0.0, False
            _add_flipper_sums(
                efc_force.reshape(m, 3), frame, first, rims - 1, dist, NORMAL_FORCE_FLOOR_N,
                expected_force, expected_normal, expected_touching,
            )  # fmt: skip
            if not (
                depth == -min(0.0, float(dist.min()))
                and np.array_equal(force, expected_force)
                and np.array_equal(normal, expected_normal)
                and np.array_equal(touching, expected_touching)
            ):
                return False
    return True


def compile_contact_kernel() -> bool:
    """Compile the loop of :class:`FlipperContactWriter` (or load it from numba's disk cache).

    Runs :func:`contact_kernel_is_exact`, whose draws take both array layouts of MuJoCo's
    contact views (one contact: contiguous; several: strided), so that an episode's first step
    compiles nothing.

    Returns:
        Whether the loop reproduces numpy's sums here (False: episodes take the numpy path).
    """
    return contact_kernel_is_exact()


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
