"""Compiled contact ground truth of the four flippers (the loop of :mod:`.contact_truth`).

The same arithmetic as :func:`carote.vehicles.contact_truth.write_flipper_contact` on elliptic
cones, written as one loop over MuJoCo's contacts and compiled with numba on first use (cached on
disk next to this file when the folder is writable): the episode reads it every physics step on
a handful of contacts, where numpy's per-call overhead cost more than the arithmetic. The order
of every sum is the reference's, so the results are bit for bit its results:

- world force of a contact: ``f_w[c] = (F[0, c] f_0 + F[1, c] f_1) + F[2, c] f_2`` with the
  contact frame ``F`` (rows normal, tangent 1, tangent 2), negated where the rim is ``geom1``;
- per flipper, the world force: ``0 + f_w`` summed over its contacts in MuJoCo's contact order
  (the reference's selection-matrix product, ``dgemm``, adds exact zeros for the other
  flippers' contacts, which change nothing);
- per flipper, the normal force: the order of OpenBLAS's ``dgemv`` kernel, which the reference's
  selection-matrix-vector product calls: of the ``m`` flipper contacts, the first ``4 (m // 4)``
  go into four lanes by position modulo 4, reduced as ``(l_0 + l_2) + (l_1 + l_3)``, and the
  rest are summed apart and added last. :func:`carote.vehicles.contact_truth.contact_kernel_is_exact`
  checks this order against numpy at run time (another BLAS may sum otherwise);
- raw label: some contact of the flipper with ``dist <= 0`` and normal force above the floor.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from carote.numba_kernels import jit_in_place

__all__ = ["FALLBACK", "MAX_FLIPPER_CONTACTS", "flipper_contact_kernel"]

#: What the kernel returns instead of a depth when a flipper contact's force is not three rows
#: of ``efc_force`` (a condim other than 3, or a contact outside the constraint rows): the
#: caller then takes the reference path, which asks MuJoCo for the force.
FALLBACK = -1.0
#: Most flipper contacts in one step that the kernel sums (more: :data:`FALLBACK`). Up to this
#: many numpy's selection-matrix product (OpenBLAS ``dgemm``) adds the contacts in order; from
#: 16 on it sums otherwise. The run-time check of the summation order covers 1 to this many; the
#: episodes of the shipped courses meet at most a handful per step.
MAX_FLIPPER_CONTACTS = 15


def _flipper_contact(
    count: int,
    dist: npt.NDArray[np.float64],
    geom1: npt.NDArray[np.int32],
    geom2: npt.NDArray[np.int32],
    efc_address: npt.NDArray[np.int32],
    dim: npt.NDArray[np.int32],
    frame: npt.NDArray[np.float64],
    efc_force: npt.NDArray[np.float64],
    flipper_of_geom: npt.NDArray[np.intp],
    floor_n: float,
    force_world_n: npt.NDArray[np.float64],
    normal_force_n: npt.NDArray[np.float64],
    touching: npt.NDArray[np.bool_],
) -> float:
    """Fill the force, normal-force and label rows; the deepest penetration [m] or FALLBACK.

    Args:
        count: ``data.ncon`` (> 0).
        dist: ``data.contact.dist`` (count,).
        geom1: ``data.contact.geom1`` (count,).
        geom2: ``data.contact.geom2`` (count,).
        efc_address: ``data.contact.efc_address`` (count,).
        dim: ``data.contact.dim`` (count,).
        frame: ``data.contact.frame`` (count, 9).
        efc_force: ``data.efc_force`` (nefc,).
        flipper_of_geom: Flipper index 0-3 of each geom id, or -1.
        floor_n: Normal-force floor [N] of the raw label.
        force_world_n: Output (4, 3), overwritten.
        normal_force_n: Output (4,), overwritten.
        touching: Output (4,), overwritten.

    Returns:
        ``-min(0, min dist)`` [m], or :data:`FALLBACK` (outputs then unspecified).
    """
    mine = 0
    for i in range(count):
        owner = max(flipper_of_geom[geom1[i]], flipper_of_geom[geom2[i]])
        if owner >= 0:
            if dim[i] != 3 or efc_address[i] < 0:
                return FALLBACK
            mine += 1
    if mine > MAX_FLIPPER_CONTACTS:
        return FALLBACK
    lanes = np.zeros((4, 4))  # normal-force lanes of dgemv, per flipper
    rest = np.zeros(4)  # normal force of the last mine % 4 contacts, per flipper
    in_lanes = mine - mine % 4
    for f in range(4):
        force_world_n[f, 0] = 0.0
        force_world_n[f, 1] = 0.0
        force_world_n[f, 2] = 0.0
        touching[f] = False
    position = 0
    for i in range(count):
        first = flipper_of_geom[geom1[i]]
        owner = max(first, flipper_of_geom[geom2[i]])
        if owner < 0:
            continue
        address = efc_address[i]
        normal = efc_force[address]
        tangent1 = efc_force[address + 1]
        tangent2 = efc_force[address + 2]
        sign = -1.0 if first >= 0 else 1.0
        for c in range(3):
            world = frame[i, c] * normal + frame[i, 3 + c] * tangent1
            world = world + frame[i, 6 + c] * tangent2
            force_world_n[owner, c] += world * sign
        if position < in_lanes:
            lanes[owner, position % 4] += normal
        else:
            rest[owner] += normal
        position += 1
        if dist[i] <= 0.0 and normal > floor_n:
            touching[owner] = True
    for f in range(4):
        total = (lanes[f, 0] + lanes[f, 2]) + (lanes[f, 1] + lanes[f, 3])
        normal_force_n[f] = 0.0 + (total + rest[f])
    # np.min's value: NaN wins, otherwise the smallest
    smallest = dist[0]
    for i in range(1, count):
        value = dist[i]
        if math.isnan(value) or math.isnan(smallest):
            smallest = math.nan
            break
        if value < smallest:
            smallest = value
    # -min(0.0, smallest) as Python computes it (0.0 unless smallest < 0; NaN gives -0.0)
    return -smallest if smallest < 0.0 else -0.0


_COMPILED: dict[str, Callable[..., Any]] = {}


def flipper_contact_kernel() -> Callable[..., float]:
    """The compiled :func:`_flipper_contact` (compiled, or loaded from numba's cache, once).

    Call it as ``kernel(count, dist, geom1, geom2, efc_address, dim, frame, efc_force,
    flipper_of_geom, floor_n, force_world_n, normal_force_n, touching)``.
    """
    return jit_in_place(globals(), ("_flipper_contact",), _COMPILED)["_flipper_contact"]
