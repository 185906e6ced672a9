r"""Compiled inner loop of :meth:`carote.sim.YoubotPlant.step`: the servo torques and the trace.

At every physics step the plant sets each joint's drive torque,
``tau = clip(qfrc_bias + tau_f + omega B_ii (dq_ref - dq), -E, E)``, and after the step copies
the state into the period's :class:`carote.sim.PhysicsTrace`. For eight joints the dozen NumPy
calls (gathers, scatters, a clip) cost several times MuJoCo's own step, so they run as two
compiled functions on the ``MjData`` arrays. Element-wise only, in NumPy's order
(``np.clip(x, lo, hi)`` is ``min(max(x, lo), hi)``, NaN kept): the same bits. Compiled with numba
on first use and cached on disk next to this file (numba keys the cache on this file: an edit
here recompiles it); works on checked inputs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray

__all__ = ["plant_kernels"]


def _drive(
    qfrc_bias: FloatArray,
    qvel: FloatArray,
    dof: Any,
    friction: FloatArray,
    gains: FloatArray,
    reference: FloatArray,
    effort: FloatArray,
    actuators: Any,
    ctrl: FloatArray,
) -> None:
    """Write the servo torques of one physics step into ``ctrl``.

    Args:
        qfrc_bias: MuJoCo's bias forces ``(nv,)``.
        qvel: MuJoCo's rates ``(nv,)``.
        dof: MuJoCo's velocity index of each coordinate ``(n,)``.
        friction: The friction feed-forward ``F_v r + F_s tanh(r / w)`` ``(n,)``.
        gains: ``omega B_ii`` ``(n,)``.
        reference: The servo reference ``r`` ``(n,)``.
        effort: Effort limits ``(n,)``.
        actuators: The actuator of each coordinate ``(n,)``.
        ctrl: MuJoCo's controls ``(nu,)`` (written).
    """
    for i in range(dof.size):
        j = dof[i]
        torque = qfrc_bias[j] + friction[i] + gains[i] * (reference[i] - qvel[j])
        if torque == torque:  # np.clip keeps NaN
            low, high = -effort[i], effort[i]
            torque = torque if torque > low else low
            torque = torque if torque < high else high
        ctrl[actuators[i]] = torque


def _record(
    time: float,
    qpos: FloatArray,
    qvel: FloatArray,
    qfrc_actuator: FloatArray,
    positions: Any,
    dof: Any,
    k: int,
    trace_time: FloatArray,
    trace_q: FloatArray,
    trace_dq: FloatArray,
    trace_tau: FloatArray,
) -> None:
    """Copy the state after physics step ``k`` into row ``k`` of the trace.

    Args:
        time: MuJoCo's time [s].
        qpos: MuJoCo's configuration ``(nq,)``.
        qvel: MuJoCo's rates ``(nv,)``.
        qfrc_actuator: MuJoCo's actuator forces ``(nv,)``.
        positions: MuJoCo's position index of each coordinate ``(n,)``.
        dof: MuJoCo's velocity index of each coordinate ``(n,)``.
        k: The step's row.
        trace_time: ``(K,)`` (row ``k`` written).
        trace_q: ``(K, n)`` (row ``k`` written).
        trace_dq: ``(K, n)`` (row ``k`` written).
        trace_tau: ``(K, n)`` (row ``k`` written).
    """
    trace_time[k] = time
    for i in range(dof.size):
        trace_q[k, i] = qpos[positions[i]]
        trace_dq[k, i] = qvel[dof[i]]
        trace_tau[k, i] = qfrc_actuator[dof[i]]


_COMPILED: dict[str, Callable[..., Any]] = {}


def plant_kernels() -> dict[str, Callable[..., Any]]:
    """The compiled ``_drive`` and ``_record`` (compiled, or loaded, on first call)."""
    return jit_in_place(globals(), ("_drive", "_record"), _COMPILED)
