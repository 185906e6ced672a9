r"""Compiled period of :class:`carote.teleop.ServoGuard`: its box, coupled servo model and cuts.

The guard's arithmetic for one control period, after Pinocchio has given ``B(q)`` (CRBA) and
``n(q, dq)`` (RNEA): the braking box, the powers ``D^k`` of the coupled servo step
(:mod:`carote.teleop.servo_guard`), the reference of ``(I - D^N) r = y - D^N dq_0``, the
largest fractions of the period's change of velocity that keep the predicted rates within
their limits, and the effort check. On ``(8, 8)`` matrices the forty-odd NumPy calls this takes
cost about ten times their arithmetic in interpreter overhead, so they run as one compiled
function.

It does what the NumPy code did, operation for operation, so a run is the same bit for bit:
every element-wise step in the same order (``np.maximum(a, b)`` is ``a if a > b else b``, as
NumPy's gives ``b`` for equal operands), every product through BLAS (``np.dot``, as NumPy's
``@``), and every inverse as NumPy's: LAPACK's ``gesv`` against the identity
(``np.linalg.solve``). Step 5 (:func:`_checked`: the prediction of the period and its braking
plan, and the cut where it passes a limit) has no NumPy original: it is written in plain loops
for speed, its own small inverse included, and so is the rigid-body model it evaluates along
the predicted path (:func:`_chain_poses`, :func:`_chain_bodies`, :func:`_chain_inertia` and
:func:`_chain_bias`: ``B(q)`` by composite bodies and ``n(q, dq)`` by Newton-Euler, in the world
frame, on the robot's tree of one-coordinate revolute and prismatic joints) and the plant's soft
constraints (:func:`_constraint_forces`). Pinocchio gives the same ``B(q)`` and ``n(q, dq)``
(``tests/test_orbit_servo_guard.py`` checks them to 1e-12), but it cannot be called from
compiled code, and a plan needs ``n`` at every physics step of up to 0.5 s, in up to a dozen
plans a period: hundreds of Python-level calls of a few microseconds each per period, where
the guard's whole period now costs 86-237 us. Compiled with numba on first use and cached on disk
next to this file (numba keys the cache on this file: an edit here recompiles it); works on
checked inputs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray

__all__ = ["guard_kernels"]


def _max(a: float, b: float) -> float:
    """``np.maximum(a, b)`` on finite values (``b`` when they are equal)."""
    return a if a > b else b


def _min(a: float, b: float) -> float:
    """``np.minimum(a, b)`` on finite values (``b`` when they are equal)."""
    return a if a < b else b


#: Rows of the ``table`` argument of the parts of a period ``(rows, n)``: per coordinate (or command).
ROW_SPEED, ROW_LIMIT, ROW_VISCOUS, ROW_EFFORT = 0, 1, 2, 3
#: ... and per arm joint (the first ``n_a`` entries of the row).
ROW_DDQ_MAX, ROW_Q_MIN, ROW_Q_MAX, ROW_FINITE_SPEED = 4, 5, 6, 7
#: ... and per command: the rate at which the check's braking plan ramps it to zero (step 5).
ROW_BRAKING = 8
#: ... and per coordinate: the Coulomb friction ``F_s`` and the armature (step 5's dynamics).
ROW_COULOMB, ROW_ARMATURE = 9, 10
#: ... and each coordinate's inverse inertia ``w0`` at MuJoCo's ``qpos0``: the soft
#: constraints' regularization ``R = (1 - d) / d w0`` (step 5's friction and stops).
ROW_INVERSE_WEIGHT = 11
TABLE_ROWS = 12
#: Entries of the ``scalars`` argument of the parts of a period.
(
    SCALAR_BANDWIDTH,
    SCALAR_PHYSICS_DT,
    SCALAR_CONTROL_DT,
    SCALAR_LAG,
    SCALAR_THRESHOLD,
    SCALAR_TOLERANCE,
    SCALAR_BRAKING_SHARE,
    SCALAR_MIN_BRAKING,
    SCALAR_POSITION_SLACK,
    SCALAR_CHECK_SPEED,
    SCALAR_STOP_IMPEDANCE,
    SCALAR_STOP_DAMPING,
    SCALAR_BISECTIONS,
    SCALAR_POSITION_GRACE,
    SCALAR_VELOCITY_GRACE,
    SCALAR_SIGN_WIDTH,
    SCALAR_REST_RATE,
    SCALAR_SETTLE_PERIODS,
    SCALAR_STOP_IMPEDANCE_MAX,
    SCALAR_STOP_TIME,
    SCALAR_STOP_WIDTH,
    SCALAR_STOP_MIDPOINT,
    SCALAR_STOP_POWER,
) = range(23)
SCALAR_COUNT = 23
#: Rows of the constraint solve's work space: sign, bound, target, weight, force, free.
_ROW_FIELDS = 6
#: Projected Gauss-Seidel sweeps of the friction forces (at most) and their convergence [N m].
FRICTION_SWEEPS, FRICTION_TOLERANCE = 20, 1e-9
#: Entries of the ``flags`` argument of the parts of a period.
FLAG_N_A, FLAG_SUBSTEPS, FLAG_CHECK_EFFORT, FLAG_EFFORT_BOX = range(4)
#: Matrices of the work space ``(WORK_ROWS, n, n)`` the parts of a period share.
WORK_INERTIA, WORK_DAMPED, WORK_GAIN, WORK_LAST = range(4)
WORK_ROWS = 4
#: Rows of the vectors ``(VECTOR_ROWS, n)`` they share (``VECTOR_FRACTIONS``: the two groups'
#: fractions in its first two entries).
VECTOR_BIAS, VECTOR_WANTED, VECTOR_PRESENT, VECTOR_REFERENCE = range(4)
VECTOR_FREE_STEP, VECTOR_FRACTIONS = 4, 5
VECTOR_ROWS = 6


#: Columns of the ``chain_index`` argument ``(joints, 3)``: the parent joint's row (-1: the
#: world), the joint's kind (:data:`CHAIN_REVOLUTE` or :data:`CHAIN_PRISMATIC`) and its
#: coordinate in CAROTE's order.
CHAIN_PARENT, CHAIN_KIND, CHAIN_COORDINATE = range(3)
CHAIN_REVOLUTE, CHAIN_PRISMATIC = 0, 1
#: Columns of the ``chain_values`` argument ``(joints, CHAIN_VALUES)``: the joint's axis in its
#: own frame (3), its placement in the parent's frame (rotation, row-major 9, and origin 3), and
#: its body's mass (1), centre of mass (3) and rotational inertia about it (row-major 9), both
#: in the joint's frame.
CHAIN_AXIS, CHAIN_ROTATION, CHAIN_ORIGIN = 0, 3, 12
CHAIN_MASS, CHAIN_COM, CHAIN_INERTIA = 15, 16, 19
CHAIN_VALUES = 28


def _chain_poses(
    index: Any,
    values: FloatArray,
    q: FloatArray,
    rotations: FloatArray,
    origins: FloatArray,
    motion: FloatArray,
    local: FloatArray,
) -> None:
    """Each joint frame's pose in the world at ``q`` (forward kinematics of the chain).

    ``R_i = R_p R0_i R_j(q_i)``, ``o_i = o_p + R_p (o0_i + R0_i t_j(q_i))``, with the joint's own
    motion a rotation about its axis (Rodrigues) or a translation along it.

    Args:
        index: ``chain_index`` ``(J, 3)``.
        values: ``chain_values`` ``(J, CHAIN_VALUES)``.
        q: Configuration in CAROTE's order ``(n,)``.
        rotations: Output ``(J, 3, 3)``.
        origins: Output ``(J, 3)``.
        motion: Work space ``(3, 3)``.
        local: Work space ``(4, 3)``: the rotation and origin in the parent's frame.
    """
    for i in range(index.shape[0]):
        x, y, z = values[i, CHAIN_AXIS], values[i, CHAIN_AXIS + 1], values[i, CHAIN_AXIS + 2]
        value = q[index[i, CHAIN_COORDINATE]]
        sx, sy, sz = 0.0, 0.0, 0.0
        if index[i, CHAIN_KIND] == CHAIN_REVOLUTE:
            c, s = math.cos(value), math.sin(value)
            t = 1.0 - c
            motion[0, 0], motion[0, 1] = t * x * x + c, t * x * y - s * z
            motion[0, 2], motion[1, 0] = t * x * z + s * y, t * x * y + s * z
            motion[1, 1], motion[1, 2] = t * y * y + c, t * y * z - s * x
            motion[2, 0], motion[2, 1] = t * x * z - s * y, t * y * z + s * x
            motion[2, 2] = t * z * z + c
        else:
            for a in range(3):
                for b in range(3):
                    motion[a, b] = 1.0 if a == b else 0.0
            sx, sy, sz = x * value, y * value, z * value
        base = CHAIN_ROTATION
        for a in range(3):
            r0, r1, r2 = (
                values[i, base + 3 * a],
                values[i, base + 3 * a + 1],
                values[i, base + 3 * a + 2],
            )
            local[3, a] = values[i, CHAIN_ORIGIN + a] + r0 * sx + r1 * sy + r2 * sz
            for b in range(3):
                local[a, b] = r0 * motion[0, b] + r1 * motion[1, b] + r2 * motion[2, b]
        parent = index[i, CHAIN_PARENT]
        if parent < 0:
            for a in range(3):
                origins[i, a] = local[3, a]
                for b in range(3):
                    rotations[i, a, b] = local[a, b]
        else:
            for a in range(3):
                p0, p1, p2 = (
                    rotations[parent, a, 0],
                    rotations[parent, a, 1],
                    rotations[parent, a, 2],
                )
                origins[i, a] = (
                    origins[parent, a] + p0 * local[3, 0] + p1 * local[3, 1] + p2 * local[3, 2]
                )
                for b in range(3):
                    rotations[i, a, b] = p0 * local[0, b] + p1 * local[1, b] + p2 * local[2, b]


def _chain_bodies(
    index: Any,
    values: FloatArray,
    rotations: FloatArray,
    origins: FloatArray,
    subspaces: FloatArray,
    masses: FloatArray,
    moments: FloatArray,
    inertias: FloatArray,
    turned: FloatArray,
) -> None:
    """Each joint's motion subspace and its body's spatial inertia, in the world at its origin.

    The subspace ``S_i = (w, v)``: ``w = R_i a``, ``v = o_i x w`` for a revolute joint,
    ``(0, R_i a)`` for a prismatic one. The body's inertia as mass ``m``, first moment
    ``s = m c`` (``c`` the centre of mass in the world) and rotational inertia about the world
    origin ``J = R I_c R^T + m (|c|^2 1 - c c^T)``.

    Args:
        index: ``chain_index`` ``(J, 3)``.
        values: ``chain_values`` ``(J, CHAIN_VALUES)``.
        rotations: Joint frames' rotations ``(J, 3, 3)``.
        origins: Joint frames' origins ``(J, 3)``.
        subspaces: Output ``(J, 6)``.
        masses: Output ``(J,)``.
        moments: Output ``(J, 3)``.
        inertias: Output ``(J, 3, 3)``.
        turned: Work space ``(4, 3)``: ``I_c R^T`` and the centre of mass.
    """
    for i in range(index.shape[0]):
        for a in range(3):
            w = 0.0
            for b in range(3):
                w += rotations[i, a, b] * values[i, CHAIN_AXIS + b]
            subspaces[i, a] = w
        o = origins[i]
        if index[i, CHAIN_KIND] == CHAIN_REVOLUTE:
            wx, wy, wz = subspaces[i, 0], subspaces[i, 1], subspaces[i, 2]
            subspaces[i, 3] = o[1] * wz - o[2] * wy
            subspaces[i, 4] = o[2] * wx - o[0] * wz
            subspaces[i, 5] = o[0] * wy - o[1] * wx
        else:
            for a in range(3):
                subspaces[i, 3 + a] = subspaces[i, a]
                subspaces[i, a] = 0.0
        mass = values[i, CHAIN_MASS]
        masses[i] = mass
        for a in range(3):
            total = o[a]
            for b in range(3):
                total += rotations[i, a, b] * values[i, CHAIN_COM + b]
            turned[3, a] = total
            moments[i, a] = mass * total
        for a in range(3):
            for b in range(3):
                total = 0.0
                for m in range(3):
                    total += values[i, CHAIN_INERTIA + 3 * a + m] * rotations[i, b, m]
                turned[a, b] = total  # I_c R^T
        squared = turned[3, 0] ** 2 + turned[3, 1] ** 2 + turned[3, 2] ** 2
        for a in range(3):
            for b in range(3):
                total = 0.0
                for m in range(3):
                    total += rotations[i, a, m] * turned[m, b]
                parallel = (squared if a == b else 0.0) - turned[3, a] * turned[3, b]
                inertias[i, a, b] = total + mass * parallel


def _spatial_momentum(
    mass: float, moment: FloatArray, inertia: FloatArray, motion: FloatArray, out: FloatArray
) -> None:
    """``out = I (w, v)``: the momentum ``(J w + s x v, m v + w x s)`` of a spatial inertia."""
    w0, w1, w2, v0, v1, v2 = motion[0], motion[1], motion[2], motion[3], motion[4], motion[5]
    s0, s1, s2 = moment[0], moment[1], moment[2]
    for a in range(3):
        out[a] = inertia[a, 0] * w0 + inertia[a, 1] * w1 + inertia[a, 2] * w2
    out[0] += s1 * v2 - s2 * v1
    out[1] += s2 * v0 - s0 * v2
    out[2] += s0 * v1 - s1 * v0
    out[3] = mass * v0 + w1 * s2 - w2 * s1
    out[4] = mass * v1 + w2 * s0 - w0 * s2
    out[5] = mass * v2 + w0 * s1 - w1 * s0


def _chain_inertia(
    index: Any,
    subspaces: FloatArray,
    masses: FloatArray,
    moments: FloatArray,
    inertias: FloatArray,
    armature: FloatArray,
    momentum: FloatArray,
    out: FloatArray,
) -> None:
    """``B(q)`` in CAROTE's order by composite rigid bodies (eq. 2.37's inertia, CRBA).

    The composite inertia of each joint's subtree, then ``B_kj = S_k . (I_j^c S_j)`` for ``k``
    the joint ``j`` and its ancestors; the armature on the diagonal.

    Args:
        index: ``chain_index`` ``(J, 3)``.
        subspaces: Motion subspaces ``(J, 6)`` (:func:`_chain_bodies`).
        masses: Body masses ``(J,)`` (summed into composites here: pass copies).
        moments: Body first moments ``(J, 3)`` (likewise).
        inertias: Body inertias about the origin ``(J, 3, 3)`` (likewise).
        armature: Each coordinate's armature in CAROTE's order ``(n,)``.
        momentum: Work space ``(6,)``.
        out: Output ``(n, n)``.
    """
    count = index.shape[0]
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            out[i, j] = 0.0
    for i in range(count - 1, -1, -1):
        parent = index[i, CHAIN_PARENT]
        if parent >= 0:
            masses[parent] += masses[i]
            for a in range(3):
                moments[parent, a] += moments[i, a]
                for b in range(3):
                    inertias[parent, a, b] += inertias[i, a, b]
    for j in range(count):
        _spatial_momentum(masses[j], moments[j], inertias[j], subspaces[j], momentum)
        column = index[j, CHAIN_COORDINATE]
        k = j
        while k >= 0:
            total = 0.0
            for a in range(6):
                total += subspaces[k, a] * momentum[a]
            row = index[k, CHAIN_COORDINATE]
            out[row, column] = total
            out[column, row] = total
            k = index[k, CHAIN_PARENT]
    for i in range(out.shape[0]):
        out[i, i] += armature[i]


def _chain_bias(
    index: Any,
    subspaces: FloatArray,
    masses: FloatArray,
    moments: FloatArray,
    inertias: FloatArray,
    gravity: FloatArray,
    rates: FloatArray,
    spatial: FloatArray,
    out: FloatArray,
) -> None:
    """``n(q, dq) = C(q, dq) dq + g(q)`` in CAROTE's order (recursive Newton-Euler, ``ddq = 0``).

    In the world frame at its origin: ``v_i = v_p + S_i dq_i``, ``a_i = a_p + v_i x S_i dq_i``
    from ``a_0 = (0, -gravity)``, ``f_i = I_i a_i + v_i x* I_i v_i``, summed toward the root;
    ``n_i = S_i . f_i``.

    Args:
        index: ``chain_index`` ``(J, 3)``.
        subspaces: Motion subspaces ``(J, 6)``.
        masses: Body masses ``(J,)``.
        moments: Body first moments ``(J, 3)``.
        inertias: Body inertias about the origin ``(J, 3, 3)``.
        gravity: The gravity vector [m/s^2] ``(3,)``.
        rates: Coordinate rates in CAROTE's order ``(n,)``.
        spatial: Work space ``(3 J + 1, 6)``: each body's velocity, acceleration and force.
        out: Output ``(n,)``.
    """
    count = index.shape[0]
    velocity = spatial[:count]
    acceleration = spatial[count : 2 * count]
    force = spatial[2 * count : 3 * count]
    momentum = spatial[3 * count]
    for i in range(count):
        parent = index[i, CHAIN_PARENT]
        rate = rates[index[i, CHAIN_COORDINATE]]
        for a in range(6):
            joint = subspaces[i, a] * rate
            if parent >= 0:
                velocity[i, a] = velocity[parent, a] + joint
                acceleration[i, a] = acceleration[parent, a]
            else:
                velocity[i, a] = joint
                acceleration[i, a] = 0.0 if a < 3 else -gravity[a - 3]
        w0, w1, w2 = velocity[i, 0], velocity[i, 1], velocity[i, 2]
        v0, v1, v2 = velocity[i, 3], velocity[i, 4], velocity[i, 5]
        j0, j1, j2 = subspaces[i, 0] * rate, subspaces[i, 1] * rate, subspaces[i, 2] * rate
        k0, k1, k2 = subspaces[i, 3] * rate, subspaces[i, 4] * rate, subspaces[i, 5] * rate
        acceleration[i, 0] += w1 * j2 - w2 * j1
        acceleration[i, 1] += w2 * j0 - w0 * j2
        acceleration[i, 2] += w0 * j1 - w1 * j0
        acceleration[i, 3] += w1 * k2 - w2 * k1 + v1 * j2 - v2 * j1
        acceleration[i, 4] += w2 * k0 - w0 * k2 + v2 * j0 - v0 * j2
        acceleration[i, 5] += w0 * k1 - w1 * k0 + v0 * j1 - v1 * j0
        _spatial_momentum(masses[i], moments[i], inertias[i], acceleration[i], force[i])
        _spatial_momentum(masses[i], moments[i], inertias[i], velocity[i], momentum)
        n0, n1, n2, f0, f1, f2 = (
            momentum[0],
            momentum[1],
            momentum[2],
            momentum[3],
            momentum[4],
            momentum[5],
        )
        force[i, 0] += w1 * n2 - w2 * n1 + v1 * f2 - v2 * f1
        force[i, 1] += w2 * n0 - w0 * n2 + v2 * f0 - v0 * f2
        force[i, 2] += w0 * n1 - w1 * n0 + v0 * f1 - v1 * f0
        force[i, 3] += w1 * f2 - w2 * f1
        force[i, 4] += w2 * f0 - w0 * f2
        force[i, 5] += w0 * f1 - w1 * f0
    for i in range(count - 1, -1, -1):
        total = 0.0
        for a in range(6):
            total += subspaces[i, a] * force[i, a]
        out[index[i, CHAIN_COORDINATE]] = total
        parent = index[i, CHAIN_PARENT]
        if parent >= 0:
            for a in range(6):
                force[parent, a] += force[i, a]


def _box(
    q: FloatArray,
    rates: FloatArray,
    inertia: FloatArray,
    bias: FloatArray,
    table: FloatArray,
    scalars: FloatArray,
    n_a: int,
    lower: FloatArray,
    upper: FloatArray,
) -> None:
    """The braking box of the guard's step 1 (effort and acceleration limits given).

    The arm's rest ``q + dq / omega``; a joint moving up brakes at
    ``(E + n + F_v dq) / B_ii``, one moving down at ``(E - n - F_v dq) / B_ii``, the braking
    share of it, at least the smallest braking and at most ``ddq_max``.

    Args:
        q: Configuration ``(n,)``.
        rates: Rates ``(n,)``.
        inertia: ``B(q)`` ``(n, n)``.
        bias: ``n(q, dq)`` ``(n,)``.
        table: The guard's rows (``ROW_*``).
        scalars: The guard's scalars (``SCALAR_*``).
        n_a: Number of arm joints.
        lower: Output ``(n_u,)``.
        upper: Output ``(n_u,)``.
    """
    bandwidth, period = scalars[SCALAR_BANDWIDTH], scalars[SCALAR_CONTROL_DT]
    share, least = scalars[SCALAR_BRAKING_SHARE], scalars[SCALAR_MIN_BRAKING]
    for j in range(upper.size):
        upper[j] = table[ROW_LIMIT, j]
        lower[j] = -upper[j]
    for j in range(n_a):
        rest = q[j] + rates[j] / bandwidth
        hold = bias[j] + table[ROW_VISCOUS, j] * rates[j]
        effort, ceiling, diagonal = table[ROW_EFFORT, j], table[ROW_DDQ_MAX, j], inertia[j, j]
        up = _min(_max(share * (effort + hold) / diagonal, least), ceiling)
        down = _min(_max(share * (effort - hold) / diagonal, least), ceiling)
        q_min, q_max, speed = table[ROW_Q_MIN, j], table[ROW_Q_MAX, j], table[ROW_FINITE_SPEED, j]
        inside = _min(_max(rest, q_min), q_max)
        room_up = q_max - inside
        room_down = inside - q_min
        arm_upper = _min(room_up / period, speed)
        arm_lower = _max(-room_down / period, -speed)
        upper[j] = _max(_min(arm_upper, math.sqrt(2.0 * up * room_up)), _max(arm_lower, 0.0))
        lower[j] = _min(_max(arm_lower, -math.sqrt(2.0 * down * room_down)), 0.0)


def _largest_fraction(
    value: FloatArray, slope: FloatArray, limit: FloatArray, threshold: float
) -> float:
    """The largest ``s in [0, 1]`` with ``value + s slope`` within ``+-limit``, rows ``(n_u, N)``.

    A bound that ``value`` already breaks is moved to ``value``: the step may not break it
    more. Slopes within ``+-threshold`` do not move.
    """
    smallest = math.inf
    for j in range(value.shape[0]):
        bound = limit[j]
        for k in range(value.shape[1]):
            v, s = value[j, k], slope[j, k]
            if s > threshold:
                ratio = (_max(bound, v) - v) / s
            elif s < -threshold:
                ratio = (_min(-bound, v) - v) / s
            else:
                continue
            if ratio < smallest:
                smallest = ratio
    clipped = 0.0 if smallest < 0.0 else smallest  # Python's max(smallest, 0.0)
    return 1.0 if clipped > 1.0 else clipped  # min(clipped, 1.0)


def _predicted_rates(
    inverse: FloatArray, steps: FloatArray, base: FloatArray, offset: FloatArray
) -> FloatArray:
    """``G^+ (base - D^k offset)^T`` ``(n_u, N)``, as ``inverse @ (base[None] - steps @ offset).T``."""
    count, n = steps.shape[0], base.size
    rows = np.empty((count, n))
    for k in range(count):
        moved = np.dot(steps[k], offset)
        for i in range(n):
            rows[k, i] = base[i] - moved[i]
    return np.asarray(np.dot(inverse, rows.T))


def _shortfall(
    candidate: FloatArray,
    rates: FloatArray,
    drive_gain: FloatArray,
    gain: FloatArray,
    low: FloatArray,
    high: FloatArray,
    carry: FloatArray,
    push: FloatArray,
    inverse: FloatArray,
    limit: FloatArray,
    substeps: int,
) -> float:
    """The predicted worst velocity excess with the efforts clipped (``_within_effort``)."""
    n = rates.size
    dq = rates
    worst = 0.0
    drive = np.empty(n)
    for _ in range(substeps):
        for i in range(n):
            drive[i] = _min(_max(drive_gain[i] * candidate[i] - gain[i] * dq[i], low[i]), high[i])
        carried = np.dot(carry, dq)
        pushed = np.dot(push, drive)
        dq = np.empty(n)
        for i in range(n):
            dq[i] = carried[i] + pushed[i]
        commands = np.dot(inverse, dq)
        excess = np.abs(commands[0]) - limit[0]
        for j in range(1, commands.size):
            candidate_excess = np.abs(commands[j]) - limit[j]
            if candidate_excess > excess:
                excess = candidate_excess
        if excess > worst:  # Python's max(worst, excess)
            worst = excess
    return worst


def _saturated(
    inertia: FloatArray,
    bias: FloatArray,
    rates: FloatArray,
    reference: FloatArray,
    steps: FloatArray,
    table: FloatArray,
    scalars: FloatArray,
) -> bool:
    """Whether the unsaturated prediction needs more effort than a motor has.

    The net drive efforts ``a_k = F_v r + K (r - dq_k)``, with ``dq_k = r + D^k (dq_0 - r)``
    for ``k = 0 .. N-1``, against ``[-E - n, E - n]`` (``E`` less the Coulomb share).
    """
    n = rates.size
    bandwidth = scalars[SCALAR_BANDWIDTH]
    viscous, effort = table[ROW_VISCOUS], table[ROW_EFFORT]
    first = np.empty(n)
    for i in range(n):
        first[i] = rates[i] - reference[i]
    for k in range(steps.shape[0]):
        offset = first if k == 0 else np.dot(steps[k - 1], first)
        for i in range(n):
            drive = viscous[i] * reference[i] - bandwidth * inertia[i, i] * offset[i]
            if not (drive <= effort[i] - bias[i] and drive >= -effort[i] - bias[i]):
                return True
    return False


def _within_effort(
    inertia: FloatArray,
    bias: FloatArray,
    rates: FloatArray,
    damped: FloatArray,
    inverse: FloatArray,
    table: FloatArray,
    scalars: FloatArray,
    shares: FloatArray,
    substeps: int,
    reference: FloatArray,
    step: FloatArray,
    fraction: float,
) -> tuple[FloatArray, float]:
    """Once a motor saturates: the free joints' share cut back until the motors serve it.

    The period predicted step by step with the efforts clipped,
    ``(B + h F_v) dq_{k+1} = B dq_k + h sat(a_k)``; the largest of ``shares`` of the free
    joints' fraction whose worst velocity excess is (nearly) as small as with the free joints
    held, unless holding them would not help.

    Args:
        inertia: ``B(q)`` ``(n, n)``.
        bias: ``n(q, dq)`` ``(n,)``.
        rates: Measured rates ``dq_0`` ``(n,)``.
        damped: ``(B + h F_v)^-1`` ``(n, n)``.
        inverse: ``G(q)^+`` ``(n_u, n)``.
        table: The guard's rows (``ROW_*``).
        scalars: The guard's scalars (``SCALAR_*``).
        shares: The shares tried, in turn.
        substeps: Physics steps per period ``N``.
        reference: The planned reference ``r`` ``(n,)``.
        step: The free joints' full step ``(n,)``.
        fraction: The fraction of it that ``r`` holds.

    Returns:
        ``(reference, fraction)``.
    """
    n = rates.size
    bandwidth, physics_dt = scalars[SCALAR_BANDWIDTH], scalars[SCALAR_PHYSICS_DT]
    tolerance = scalars[SCALAR_TOLERANCE]
    viscous, effort, limit = table[ROW_VISCOUS], table[ROW_EFFORT], table[ROW_LIMIT]
    gain = np.empty(n)
    drive_gain = np.empty(n)
    high = np.empty(n)
    low = np.empty(n)
    for i in range(n):
        gain[i] = bandwidth * inertia[i, i]
        drive_gain[i] = viscous[i] + gain[i]
        high[i] = effort[i] - bias[i]
        low[i] = -effort[i] - bias[i]
    carry = np.dot(damped, inertia)
    push = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            push[i, j] = physics_dt * damped[i, j]
    arguments = (rates, drive_gain, gain, low, high, carry, push, inverse, limit, substeps)
    planned = _shortfall(reference, *arguments)
    if planned <= 0.0:
        return reference, fraction
    base = np.empty(n)
    for i in range(n):
        base[i] = reference[i] - fraction * step[i]
    least = _shortfall(base, *arguments)
    if least >= planned - tolerance:
        return reference, fraction
    for share in shares:
        scale = share * fraction
        candidate = np.empty(n)
        for i in range(n):
            candidate[i] = base[i] + scale * step[i]
        if share == 0.0:
            return candidate, scale
        if _shortfall(candidate, *arguments) <= (0.0 if least < 0.0 else least) + tolerance:
            return candidate, scale
    return base, 0.0


def _prepare(
    q: FloatArray,
    rates: FloatArray,
    received: FloatArray,
    crba: FloatArray,
    effects: FloatArray,
    columns: Any,
    mapping: FloatArray,
    table: FloatArray,
    matrices: FloatArray,
    scalars: FloatArray,
    flags: Any,
    work: FloatArray,
    vectors: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    boxed: FloatArray,
) -> bool:
    """First part of ``ServoGuard.limit``: ``B(q)``, ``n``, the box, the held command, ``y``.

    Writes ``work`` (``WORK_*``): ``B(q)`` (from the upper triangle of Pinocchio's, as
    ``np.triu(M) + np.triu(M, 1).T``), ``B + h F_v``, ``diag(K)`` (the right-hand side of
    ``D = I - h (B + h F_v)^-1 K``), ``n(q, dq)`` and the decoupled lag's rates after one
    period ``y``; with ``FLAG_EFFORT_BOX`` the braking box into ``lower``, ``upper``; the held
    command into ``boxed``.

    Args:
        q: Measured configuration ``(n,)``.
        rates: Measured rates ``dq_0`` ``(n,)``.
        received: Received command ``(n_u,)``.
        crba: Pinocchio's joint-space inertia (its upper triangle is read) ``(nv, nv)``.
        effects: Pinocchio's ``n(q, dq)`` ``(nv,)``.
        columns: Pinocchio's velocity index of each coordinate ``(n,)``.
        mapping: ``G(q)`` ``(n, n_u)``.
        table: The guard's rows (``ROW_*``) ``(8, n)``.
        matrices: ``h diag(F_v)`` and ``I`` ``(2, n, n)``.
        scalars: The guard's scalars (``SCALAR_*``).
        flags: ``FLAG_*`` entries.
        work: The guard's work space ``(WORK_ROWS, n, n)`` (``WORK_INERTIA``, ``WORK_DAMPED``
            and ``WORK_GAIN`` written).
        vectors: The shared vectors ``(VECTOR_ROWS, n)`` (``VECTOR_BIAS`` and
            ``VECTOR_WANTED`` written).
        lower: The box's lower side ``(n_u,)``: given, or written with ``FLAG_EFFORT_BOX``.
        upper: The box's upper side ``(n_u,)``: given, or written with ``FLAG_EFFORT_BOX``.
        boxed: Output: the command as the box holds it ``(n_u,)``.

    Returns:
        Whether the box changed the command.
    """
    n, n_u = rates.size, received.size
    bandwidth, lag = scalars[SCALAR_BANDWIDTH], scalars[SCALAR_LAG]
    speed, viscous = table[ROW_SPEED], table[ROW_VISCOUS]
    inertia, damped, gain_matrix = work[WORK_INERTIA], work[WORK_DAMPED], work[WORK_GAIN]
    bias, wanted = vectors[VECTOR_BIAS], vectors[VECTOR_WANTED]
    damping_step = matrices[0]
    for a in range(n):
        ca = columns[a]
        bias[a] = effects[ca]
        for b in range(n):
            cb = columns[b]
            inertia[a, b] = crba[ca, cb] + 0.0 if ca <= cb else 0.0 + crba[cb, ca]
    if flags[FLAG_EFFORT_BOX]:
        _box(q, rates, inertia, bias, table, scalars, flags[FLAG_N_A], lower, upper)
    clipped = False
    for j in range(n_u):
        boxed[j] = _min(_max(received[j], _max(lower[j], -speed[j])), _min(upper[j], speed[j]))
        if boxed[j] != received[j]:
            clipped = True
    target = np.dot(mapping, boxed)
    for i in range(n):
        wanted[i] = target[i] + lag * (rates[i] - target[i])
    for i in range(n):
        for j in range(n):
            gain_matrix[i, j] = 0.0
            damped[i, j] = inertia[i, j] + damping_step[i, j]
        gain_matrix[i, i] = bandwidth * inertia[i, i] + viscous[i]
    return clipped


def _servo_steps(
    solved: FloatArray,
    mapping: FloatArray,
    inverse: FloatArray,
    rates: FloatArray,
    table: FloatArray,
    matrices: FloatArray,
    scalars: FloatArray,
    steps: FloatArray,
    work: FloatArray,
    vectors: FloatArray,
) -> None:
    """Second part: ``D^1 .. D^N`` into ``steps``, ``I - D^N`` and the present rates.

    Args:
        solved: ``(B + h F_v)^-1 K`` ``(n, n)`` (NumPy's ``np.linalg.solve``).
        mapping: ``G(q)`` ``(n, n_u)``.
        inverse: ``G(q)^+`` ``(n_u, n)``.
        rates: Measured rates ``dq_0`` ``(n,)``.
        table: The guard's rows (``ROW_*``).
        matrices: ``h diag(F_v)`` and ``I`` ``(2, n, n)``.
        scalars: The guard's scalars (``SCALAR_*``).
        steps: Output ``(N, n, n)``.
        work: The work space: ``I - D^N`` is written (``WORK_LAST``).
        vectors: The shared vectors: the present rates ``y_0`` within the box's speeds are
            written (``VECTOR_PRESENT``).
    """
    n = rates.size
    physics_dt = scalars[SCALAR_PHYSICS_DT]
    speed, identity = table[ROW_SPEED], matrices[1]
    for i in range(n):
        for j in range(n):
            steps[0, i, j] = identity[i, j] - physics_dt * solved[i, j]
    for k in range(1, steps.shape[0]):
        steps[k] = np.dot(steps[k - 1], steps[0])
    measured = np.dot(inverse, rates)
    for j in range(measured.size):
        measured[j] = _min(_max(measured[j], -speed[j]), speed[j])
    present = np.dot(mapping, measured)
    last = work[WORK_LAST]
    count = steps.shape[0]
    for i in range(n):
        vectors[VECTOR_PRESENT, i] = present[i]
        for j in range(n):
            last[i, j] = identity[i, j] - steps[count - 1, i, j]


def _reference(
    solve: FloatArray,
    inverse: FloatArray,
    rates: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    steps: FloatArray,
    table: FloatArray,
    scalars: FloatArray,
    flags: Any,
    work: FloatArray,
    vectors: FloatArray,
    safe: FloatArray,
) -> int:
    """Third part: the reference, its fractions and, unless a motor saturates, ``safe``.

    ``(I - D^N) r = y(s) - D^N dq_0`` with ``y(s) = y_0 + s (y - y_0)``: the braking joints'
    step first, then the free joints', each by the largest fraction that keeps the predicted
    rates within their limits.

    Args:
        solve: ``(I - D^N)^-1`` ``(n, n)`` (NumPy's ``np.linalg.inv``).
        inverse: ``G(q)^+`` ``(n_u, n)``.
        rates: Measured rates ``dq_0`` ``(n,)``.
        lower: The box's lower side ``(n_u,)``.
        upper: The box's upper side ``(n_u,)``.
        steps: ``D^1 .. D^N`` ``(N, n, n)``.
        table: The guard's rows (``ROW_*``).
        scalars: The guard's scalars (``SCALAR_*``).
        flags: ``FLAG_*`` entries.
        work: The work space (``WORK_INERTIA`` read).
        vectors: The shared vectors (``VECTOR_BIAS``, ``VECTOR_WANTED``, ``VECTOR_PRESENT``
            read); the reference (``VECTOR_REFERENCE``), the free joints' step
            (``VECTOR_FREE_STEP``) and the fractions (``VECTOR_FRACTIONS``, first two entries)
            are written.
        safe: Output: the servo reference in command space ``(n_u,)``, written unless a
            motor saturates.

    Returns:
        1 where a motor saturates (:func:`_within_effort` is to finish the period; ``safe``
        is not written), else 0.
    """
    n = rates.size
    threshold = scalars[SCALAR_THRESHOLD]
    speed, limit = table[ROW_SPEED], table[ROW_LIMIT]
    offset = np.empty(n)
    for i in range(n):
        offset[i] = vectors[VECTOR_PRESENT, i] - rates[i]
    moved = np.dot(solve, offset)
    reference = np.empty(n)
    change = np.empty(n)
    braking = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        reference[i] = rates[i] + moved[i]
        change[i] = vectors[VECTOR_WANTED, i] - vectors[VECTOR_PRESENT, i]
    for i in range(flags[FLAG_N_A]):
        braking[i] = upper[i] < speed[i] or lower[i] > -speed[i]
    # The predicted rates dq_k = r + D^k (dq0 - r) are affine in the step's fraction s.
    for group in range(2):
        selected = np.empty(n)
        for i in range(n):
            chosen = braking[i] if group == 0 else not braking[i]
            selected[i] = change[i] if chosen else 0.0
        step = np.dot(solve, selected)
        fraction = 1.0
        if np.any(step != 0.0):
            difference = np.empty(n)
            for i in range(n):
                difference[i] = reference[i] - rates[i]
            rate_base = _predicted_rates(inverse, steps, reference, difference)
            rate_step = _predicted_rates(inverse, steps, step, step)
            fraction = _largest_fraction(rate_base, rate_step, limit, threshold)
        moved_reference = np.empty(n)
        for i in range(n):
            moved_reference[i] = reference[i] + fraction * step[i]
        reference = moved_reference
        vectors[VECTOR_FRACTIONS, group] = fraction
        if group == 1:  # solve @ where(braking, 0, change): the free joints' step
            for i in range(n):
                vectors[VECTOR_FREE_STEP, i] = step[i]
    for i in range(n):
        vectors[VECTOR_REFERENCE, i] = reference[i]
    inertia, bias = work[WORK_INERTIA], vectors[VECTOR_BIAS]
    if flags[FLAG_CHECK_EFFORT] and _saturated(
        inertia, bias, rates, reference, steps, table, scalars
    ):
        return 1
    _finish(inverse, reference, limit, safe)
    return 0


def _finish(
    inverse: FloatArray, reference: FloatArray, limit: FloatArray, safe: FloatArray
) -> None:
    """``safe = clip(G^+ r, -v, v)``."""
    commands = np.dot(inverse, reference)
    for j in range(safe.size):
        safe[j] = _min(_max(commands[j], -limit[j]), limit[j])


def _effort_period(
    damped: FloatArray,
    inverse: FloatArray,
    rates: FloatArray,
    table: FloatArray,
    scalars: FloatArray,
    shares: FloatArray,
    substeps: int,
    work: FloatArray,
    vectors: FloatArray,
    safe: FloatArray,
) -> None:
    """Last part where a motor saturates: :func:`_within_effort`, then ``safe``.

    Args:
        damped: ``(B + h F_v)^-1`` ``(n, n)`` (NumPy's ``np.linalg.inv``).
        inverse: ``G(q)^+`` ``(n_u, n)``.
        rates: Measured rates ``dq_0`` ``(n,)``.
        table: The guard's rows (``ROW_*``).
        scalars: The guard's scalars (``SCALAR_*``).
        shares: The shares tried, in turn.
        substeps: Physics steps per period ``N``.
        work: The work space of :func:`_reference` (``WORK_INERTIA`` read).
        vectors: Its shared vectors; the free joints' fraction is updated.
        safe: Output: the servo reference in command space ``(n_u,)``.
    """
    reference, fraction = _within_effort(
        work[WORK_INERTIA],
        vectors[VECTOR_BIAS],
        rates,
        damped,
        inverse,
        table,
        scalars,
        shares,
        substeps,
        vectors[VECTOR_REFERENCE].copy(),
        vectors[VECTOR_FREE_STEP].copy(),
        vectors[VECTOR_FRACTIONS, 1],
    )
    vectors[VECTOR_FRACTIONS, 1] = fraction
    _finish(inverse, reference, table[ROW_LIMIT], safe)


def _ramped(command: FloatArray, braking: FloatArray, elapsed: float, out: FloatArray) -> None:
    """``out = sgn(u) max(|u| - a t, 0)``: each command ramped toward zero at its braking rate."""
    for j in range(command.size):
        size = abs(command[j]) - braking[j] * elapsed
        size = size if size > 0.0 else 0.0
        out[j] = size if command[j] > 0.0 else -size


def _braking_periods(command: FloatArray, braking: FloatArray, period: float) -> int:
    """Control periods the braking plan takes to ramp every command to zero."""
    periods = 0
    for j in range(command.size):
        if command[j] != 0.0:
            need = math.ceil(abs(command[j]) / (braking[j] * period))
            if need > periods:
                periods = need
    return periods


def _impedance(violation: float, scalars: FloatArray) -> float:
    """MuJoCo's ``solimp`` impedance ``d(r)`` of a constraint violated by ``violation`` >= 0.

    ``d0 + y(x) (d_max - d0)`` with ``x = r / width`` (at most 1) and ``y`` the two power
    halves meeting at the midpoint.
    """
    low = float(scalars[SCALAR_STOP_IMPEDANCE])
    high = float(scalars[SCALAR_STOP_IMPEDANCE_MAX])
    width, middle = float(scalars[SCALAR_STOP_WIDTH]), float(scalars[SCALAR_STOP_MIDPOINT])
    power = float(scalars[SCALAR_STOP_POWER])
    x = violation / width
    if x >= 1.0:
        return high
    if x <= middle:
        y = math.pow(x, power) / math.pow(middle, power - 1.0)
    else:
        y = 1.0 - math.pow(1.0 - x, power) / math.pow(1.0 - middle, power - 1.0)
    return low + y * (high - low)


def _constraint_forces(
    unit: FloatArray,
    smooth: FloatArray,
    position: FloatArray,
    rates: FloatArray,
    table: FloatArray,
    scalars: FloatArray,
    n_a: int,
    friction: FloatArray,
    rows: FloatArray,
    joint: Any,
    out: FloatArray,
) -> None:
    """The arm joints' dry friction and joint-limit stops as the plant's soft constraints.

    MuJoCo's ``frictionloss`` (a row per joint, ``|f| <= F_s``) and joint limit (a row per
    joint past a limit, pushing it back, ``f >= 0``) are soft constraints solved together:
    with ``A = J B^-1 J^T``, the acceleration without them ``a_u = B^-1 (tau - n - F_v dq)``,
    the reference ``a_ref = -b J dq - k r`` (``r`` the signed distance, below 0 past the
    limit; friction rows have no ``k``) and the regularization ``R = (1 - d) / d w0`` (``w0``
    the joint's inverse inertia at MuJoCo's ``qpos0``, ``d`` the impedance at the violation),
    the forces solve ``(A + R) f = a_ref - J a_u`` within their bounds. The friction resists
    the change of rate as much as the rate itself: in a reversal it can push along the motion,
    which a sign of the rate would get wrong by ``2 F_s``. Solved by projected Gauss-Seidel
    (the box QP's optimum), the friction rows started from the last step's forces.

    Args:
        unit: ``B^-1`` ``(n, n)``.
        smooth: ``tau - n - F_v dq`` ``(n,)``.
        position: ``q`` ``(n,)``.
        rates: ``dq`` ``(n,)``.
        table: The guard's rows (``ROW_COULOMB``, ``ROW_INVERSE_WEIGHT``, the limits).
        scalars: The guard's scalars (the stop's constants).
        n_a: Number of arm joints.
        friction: The friction forces ``(n,)``: read as the start, written.
        rows: Work space ``(_ROW_FIELDS, 2 n_a)``.
        joint: Work space ``(2 n_a,)`` (integers): each row's joint.
        out: Output: friction and stop forces together, per coordinate ``(n,)``.
    """
    n = smooth.size
    coulomb, weight0 = table[ROW_COULOMB], table[ROW_INVERSE_WEIGHT]
    q_min, q_max = table[ROW_Q_MIN], table[ROW_Q_MAX]
    damping = scalars[SCALAR_STOP_DAMPING]
    low, high = scalars[SCALAR_STOP_IMPEDANCE], scalars[SCALAR_STOP_IMPEDANCE_MAX]
    time_constant = scalars[SCALAR_STOP_TIME]
    sign = rows[0]  # 0: a friction row; +-1: a stop pushing the joint up (down)
    bound, target, weight = rows[1], rows[2], rows[3]  # target: a_ref - J a_u
    force, free = rows[4], rows[5]
    count = 0
    for i in range(n_a):
        total = 0.0
        for j in range(n):
            total += unit[i, j] * smooth[j]
        free[i] = total
    for i in range(n_a):
        if coulomb[i] > 0.0:
            joint[count], sign[count], bound[count] = i, 0.0, coulomb[i]
            target[count] = -damping * rates[i] - free[i]
            weight[count] = (1.0 - low) / low * weight0[i]
            force[count] = friction[i]
            count += 1
        past, direction = position[i] - q_max[i], -1.0
        if past <= 0.0:
            past, direction = q_min[i] - position[i], 1.0
        if past > 0.0:
            d = _impedance(past, scalars)
            stiffness = d / (high * high * time_constant * time_constant)
            joint[count], sign[count], bound[count] = i, direction, math.inf
            target[count] = direction * (-damping * rates[i] - free[i]) + stiffness * past
            weight[count] = (1.0 - d) / d * weight0[i]
            force[count] = 0.0
            count += 1
    for _ in range(FRICTION_SWEEPS):
        change = 0.0
        for r in range(count):
            i = joint[r]
            direction_r = 1.0 if sign[r] == 0.0 else sign[r]
            residual = weight[r] * force[r] - target[r]
            for c in range(count):
                direction_c = 1.0 if sign[c] == 0.0 else sign[c]
                residual += direction_r * direction_c * unit[i, joint[c]] * force[c]
            value = force[r] - residual / (unit[i, i] + weight[r])
            if sign[r] == 0.0:
                value = _min(_max(value, -bound[r]), bound[r])
            elif value < 0.0:
                value = 0.0
            change = _max(change, abs(value - force[r]))
            force[r] = value
        if change < FRICTION_TOLERANCE:
            break
    for i in range(n):
        out[i] = 0.0
        friction[i] = 0.0
    for r in range(count):
        i = joint[r]
        if sign[r] == 0.0:
            friction[i] = force[r]
            out[i] += force[r]
        else:
            out[i] += sign[r] * force[r]


def _predicted_excess(
    q: FloatArray,
    rates: FloatArray,
    inertia: FloatArray,
    chain_index: Any,
    chain_values: FloatArray,
    gravity: FloatArray,
    mapping: FloatArray,
    inverse: FloatArray,
    command: FloatArray,
    table: FloatArray,
    scalars: FloatArray,
    flags: Any,
    position_excess: FloatArray,
    velocity_excess: FloatArray,
    position_bound: FloatArray,
    velocity_bound: FloatArray,
    early: bool,
) -> None:
    """Step 5's prediction: ``command`` for one period, then the braking plan, step by step.

    The robot's rigid-body dynamics along the predicted path: ``B(q)`` at the start of each
    control period (the servos' gains ``omega B_ii`` are set from it, as the plant's are), the
    bias ``n(q_k, dq_k)`` at every physics step, and the servo law with its Coulomb
    feed-forward, the effort clipped to the motor's limit:
    ``tau_k = sat(n_k + F_v r + F_s tanh(r / w) + omega B_ii (r - dq_k), +-E)``,
    ``(B + h F_v) dq_{k+1} = B dq_k + h (tau_k - n_k + f_k)``, ``q_{k+1} = q_k + h dq_{k+1}``;
    ``f_k`` the joints' dry friction and limit stops as the plant's soft constraints
    (:func:`_constraint_forces`). After the period, every command ramps to zero at its braking
    rate, one control period at a time; the servos then hold a zero reference until every arm
    joint is nearly at rest (at most the settling periods), and the arm ends at the servos'
    coupled rest ``q + (K^-1 (B + h F_v) - h) dq``.

    Args:
        q: Configuration ``(n,)``.
        rates: Rates ``dq_0`` ``(n,)``.
        inertia: ``B(q)`` ``(n, n)``.
        chain_index: The robot's tree (``CHAIN_PARENT`` ...) ``(J, 3)``.
        chain_values: Its joints and bodies (``CHAIN_AXIS`` ...) ``(J, CHAIN_VALUES)``.
        gravity: The gravity vector ``(3,)`` [m/s^2].
        mapping: ``G(q)`` ``(n, n_u)``.
        inverse: ``G(q)^+`` ``(n_u, n)``.
        command: The period's command ``(n_u,)``.
        table: The guard's rows (``ROW_*``).
        scalars: The guard's scalars (``SCALAR_*``).
        flags: ``FLAG_*`` entries.
        position_excess: Output: each arm joint's largest excess over its position limits
            ``(n_a,)`` [rad] (negative: its least room).
        velocity_excess: Output: each command's largest excess over the check's speed
            ``(n_u,)`` (negative: its least room).
        position_bound: With ``early``, the excesses beyond which the prediction stops ``(n_a,)``.
        velocity_bound: Likewise ``(n_u,)``.
        early: Stop as soon as an excess passes its bound (the outputs are then partial).
    """
    n, n_u, n_a = rates.size, command.size, flags[FLAG_N_A]
    substeps = flags[FLAG_SUBSTEPS]
    bandwidth, h = scalars[SCALAR_BANDWIDTH], scalars[SCALAR_PHYSICS_DT]
    period, speed_share = scalars[SCALAR_CONTROL_DT], scalars[SCALAR_CHECK_SPEED]
    width, rest_rate = scalars[SCALAR_SIGN_WIDTH], scalars[SCALAR_REST_RATE]
    viscous, coulomb, limit = table[ROW_VISCOUS], table[ROW_COULOMB], table[ROW_LIMIT]
    braking, q_min, q_max = table[ROW_BRAKING], table[ROW_Q_MIN], table[ROW_Q_MAX]
    armature = table[ROW_ARMATURE]
    joints = chain_index.shape[0]
    rotations = np.empty((joints, 3, 3))
    origins = np.empty((joints, 3))
    subspaces = np.empty((joints, 6))
    masses = np.empty(joints)
    moments = np.empty((joints, 3))
    inertias = np.empty((joints, 3, 3))
    composite_masses = np.empty(joints)
    composite_moments = np.empty((joints, 3))
    composite_inertias = np.empty((joints, 3, 3))
    spatial = np.empty((3 * joints + 1, 6))
    motion = np.empty((3, 3))
    local = np.empty((4, 3))
    rows = np.empty((_ROW_FIELDS, 2 * n_a))
    row_joints = np.empty(2 * n_a, dtype=np.int64)
    moving = np.empty((n, n))
    damped = np.empty((n, n))
    carry = np.empty((n, n))
    push = np.empty((n, n))
    gain = np.empty(n)
    effort = np.empty(n)
    for i in range(n):
        effort[i] = table[ROW_EFFORT, i] + coulomb[i]  # the motor's whole limit
    for i in range(n_a):
        position_excess[i] = -math.inf
    for j in range(n_u):
        velocity_excess[j] = -math.inf
    position = q.copy()
    dq = rates.copy()
    new = np.empty(n)
    drive = np.empty(n)
    smooth = np.empty(n)
    friction = np.zeros(n)
    constraint = np.empty(n)
    unit = np.empty((n, n))
    bias = np.empty(n)
    ramped = np.empty(n_u)
    reference = np.empty(n)
    feed = np.empty(n)
    plan = _braking_periods(command, braking, period) + 1
    settle = plan + int(scalars[SCALAR_SETTLE_PERIODS])
    step = 0
    # Plain loops on preallocated rows: for (8, 8) products they cost a fraction of np.dot's
    # call overhead, and the prediction takes up to a few hundred steps.
    while step < settle:
        if step >= plan:  # the commands are zero: follow the arm until it is nearly at rest
            still = True
            for i in range(n_a):
                still = still and abs(dq[i]) < rest_rate
            if still:
                break
        _ramped(command, braking, step * period, ramped)
        for i in range(n):
            total = 0.0
            for j in range(n_u):
                total += mapping[i, j] * ramped[j]
            reference[i] = total
            feed[i] = viscous[i] * total + coulomb[i] * math.tanh(total / width)
        for k in range(substeps):
            _chain_poses(chain_index, chain_values, position, rotations, origins, motion, local)
            _chain_bodies(
                chain_index,
                chain_values,
                rotations,
                origins,
                subspaces,
                masses,
                moments,
                inertias,
                local,
            )
            if k == 0:  # the period's B(q): the servos' gains and the step's matrices
                if step == 0:
                    for i in range(n):
                        for j in range(n):
                            moving[i, j] = inertia[i, j]
                else:
                    composite_masses[:] = masses
                    composite_moments[:] = moments
                    composite_inertias[:] = inertias
                    _chain_inertia(
                        chain_index,
                        subspaces,
                        composite_masses,
                        composite_moments,
                        composite_inertias,
                        armature,
                        spatial[0],
                        moving,
                    )
                for i in range(n):
                    gain[i] = bandwidth * moving[i, i]
                    for j in range(n):
                        damped[i, j] = moving[i, j]
                    damped[i, i] += h * viscous[i]
                damped_inverse = _inverse(damped)
                unit = _inverse(moving)  # B^-1: the joints' response to a unit force
                for i in range(n):  # (B + h F_v)^-1 B = 1 - (B + h F_v)^-1 h F_v
                    for j in range(n):
                        push[i, j] = h * damped_inverse[i, j]
                        carry[i, j] = (1.0 if i == j else 0.0) - push[i, j] * viscous[j]
            _chain_bias(
                chain_index, subspaces, masses, moments, inertias, gravity, dq, spatial, bias
            )
            for i in range(n):
                torque = bias[i] + feed[i] + gain[i] * (reference[i] - dq[i])
                torque = _min(_max(torque, -effort[i]), effort[i])
                drive[i] = torque - bias[i]
                smooth[i] = drive[i] - viscous[i] * dq[i]
            _constraint_forces(
                unit,
                smooth,
                position,
                dq,
                table,
                scalars,
                n_a,
                friction,
                rows,
                row_joints,
                constraint,
            )
            for i in range(n_a):
                drive[i] += constraint[i]
            for i in range(n):
                total = 0.0
                for j in range(n):
                    total += carry[i, j] * dq[j] + push[i, j] * drive[j]
                new[i] = total
            for i in range(n):
                dq[i] = new[i]
                position[i] += h * dq[i]
            broken = False
            for i in range(n_a):
                excess = _max(position[i] - q_max[i], q_min[i] - position[i])
                if excess > position_excess[i]:
                    position_excess[i] = excess
                broken = broken or excess > position_bound[i]
            for j in range(n_u):
                total = 0.0
                for i in range(n):
                    total += inverse[j, i] * dq[i]
                excess = abs(total) - speed_share * limit[j]
                if excess > velocity_excess[j]:
                    velocity_excess[j] = excess
                broken = broken or excess > velocity_bound[j]
            if early and broken:
                return
        step += 1
    # The servos' coupled decay from here (no motor saturated): dq_{k+1} = D dq_k travels
    # h sum_k D^k dq = (K^-1 (B + h F_v) - h) dq, K = diag(omega B_ii + F_v).
    for i in range(n_a):
        travel = -h * dq[i]
        for j in range(n):
            travel += damped[i, j] * dq[j] / (gain[i] + viscous[i])
        rest = position[i] + travel
        excess = _max(rest - q_max[i], q_min[i] - rest)
        if excess > position_excess[i]:
            position_excess[i] = excess


def _within(
    position_excess: FloatArray,
    velocity_excess: FloatArray,
    position_bound: FloatArray,
    velocity_bound: FloatArray,
) -> bool:
    """Whether every predicted excess is within its bound."""
    for i in range(position_excess.size):
        if position_excess[i] > position_bound[i]:
            return False
    within = True
    for j in range(velocity_excess.size):
        within = within and velocity_excess[j] <= velocity_bound[j]
    return within


def _blend(
    fallback: FloatArray,
    wanted: FloatArray,
    cut: Any,
    stage: int,
    fraction: float,
    out: FloatArray,
) -> None:
    """A candidate between the fallback and the wanted commands.

    Stage 1: the ``cut`` commands moved ``fraction`` of the way from the fallback, the others as
    wanted; stage 2: the ``cut`` commands at the fallback, the others ``fraction`` of the way.
    """
    for j in range(out.size):
        moved = fallback[j] + fraction * (wanted[j] - fallback[j])
        if cut[j]:
            out[j] = moved if stage == 1 else fallback[j]
        else:
            out[j] = wanted[j] if stage == 1 else moved


def _inverse(matrix: FloatArray) -> FloatArray:
    """``matrix^-1`` by Gauss-Jordan elimination with partial pivoting (a small, regular one)."""
    n = matrix.shape[0]
    work = matrix.copy()
    out = np.eye(n)
    for column in range(n):
        pivot = column
        for row in range(column + 1, n):
            if abs(work[row, column]) > abs(work[pivot, column]):
                pivot = row
        if pivot != column:
            for k in range(n):
                work[column, k], work[pivot, k] = work[pivot, k], work[column, k]
                out[column, k], out[pivot, k] = out[pivot, k], out[column, k]
        scale = 1.0 / work[column, column]
        for k in range(n):
            work[column, k] *= scale
            out[column, k] *= scale
        for row in range(n):
            if row != column:
                factor = work[row, column]
                if factor != 0.0:
                    for k in range(n):
                        work[row, k] -= factor * work[column, k]
                        out[row, k] -= factor * out[column, k]
    return out


def _checked(
    q: FloatArray,
    rates: FloatArray,
    chain_index: Any,
    chain_values: FloatArray,
    gravity: FloatArray,
    mapping: FloatArray,
    inverse: FloatArray,
    applied: FloatArray,
    table: FloatArray,
    scalars: FloatArray,
    flags: Any,
    work: FloatArray,
    vectors: FloatArray,
    safe: FloatArray,
) -> int:
    """Step 5: the planned reference checked by prediction, and cut back where it fails.

    The plan passes when :func:`_predicted_excess` keeps every joint within its position
    limits (up to the position slack) and every command within the check's speed. Else the
    fallback, the last applied command ramped one period toward zero (the first period of the
    braking plan the last check passed), is predicted too, and each excess may be as large as
    the fallback's (or the slack). The commands that break their bound are moved toward the
    fallback by the largest fraction that passes (bisection); where no fraction of them does
    (a joint dragged by the others), they are held at the fallback and all the others are
    scaled toward it instead.

    Args:
        q: Configuration ``(n,)``.
        rates: Rates ``dq_0`` ``(n,)``.
        chain_index: The robot's tree (``CHAIN_*``) ``(J, 3)``.
        chain_values: Its joints and bodies ``(J, CHAIN_VALUES)``.
        gravity: The gravity vector ``(3,)`` [m/s^2].
        mapping: ``G(q)`` ``(n, n_u)``.
        inverse: ``G(q)^+`` ``(n_u, n)``.
        applied: The command the guard gave the period before ``(n_u,)``.
        table: The guard's rows (``ROW_*``).
        scalars: The guard's scalars (``SCALAR_*``).
        flags: ``FLAG_*`` entries.
        work: The work space (``WORK_INERTIA`` and ``WORK_DAMPED`` read).
        vectors: The shared vectors (unused; kept for the parts' common signature).
        safe: The planned reference in command space ``(n_u,)``; overwritten where cut.

    Returns:
        0 where the plan passed, 1 where the breaking commands alone were cut, 2 where all were.
    """
    n_u, n_a = safe.size, flags[FLAG_N_A]
    inertia = work[WORK_INERTIA]
    position_excess = np.empty(n_a)
    velocity_excess = np.empty(n_u)
    arguments = (q, rates, inertia, chain_index, chain_values, gravity, mapping, inverse)
    slack = scalars[SCALAR_POSITION_SLACK]
    position_bound = np.full(n_a, slack)
    velocity_bound = np.zeros(n_u)
    _predicted_excess(
        *arguments,
        safe,
        table,
        scalars,
        flags,
        position_excess,
        velocity_excess,
        position_bound,
        velocity_bound,
        False,
    )
    if _within(position_excess, velocity_excess, position_bound, velocity_bound):
        return 0
    fallback = np.empty(n_u)
    _ramped(applied, table[ROW_BRAKING], scalars[SCALAR_CONTROL_DT], fallback)
    fallback_position = np.empty(n_a)
    fallback_velocity = np.empty(n_u)
    _predicted_excess(
        *arguments,
        fallback,
        table,
        scalars,
        flags,
        fallback_position,
        fallback_velocity,
        position_bound,
        velocity_bound,
        False,
    )
    position_grace, velocity_grace = scalars[SCALAR_POSITION_GRACE], scalars[SCALAR_VELOCITY_GRACE]
    for i in range(n_a):
        position_bound[i] = _max(fallback_position[i] + position_grace, slack)
    for j in range(n_u):
        velocity_bound[j] = _max(fallback_velocity[j] + velocity_grace, 0.0)
    if _within(position_excess, velocity_excess, position_bound, velocity_bound):
        return 0
    cut = np.zeros(n_u, dtype=np.bool_)
    for j in range(n_u):
        cut[j] = velocity_excess[j] > velocity_bound[j] or (
            j < n_a and position_excess[j] > position_bound[j]
        )
    wanted = safe.copy()
    candidate = np.empty(n_u)
    bisections = int(scalars[SCALAR_BISECTIONS])
    for stage in (1, 2):
        _blend(fallback, wanted, cut, stage, 0.0, candidate)
        _predicted_excess(
            *arguments,
            candidate,
            table,
            scalars,
            flags,
            position_excess,
            velocity_excess,
            position_bound,
            velocity_bound,
            True,
        )
        if stage == 1 and not _within(
            position_excess, velocity_excess, position_bound, velocity_bound
        ):
            continue
        passed = 0.0
        failed = 1.0
        if stage == 2 and not _within(
            position_excess, velocity_excess, position_bound, velocity_bound
        ):
            failed = 0.0  # nothing passes: the fallback itself
        for _ in range(bisections if failed > 0.0 else 0):
            middle = 0.5 * (passed + failed)
            _blend(fallback, wanted, cut, stage, middle, candidate)
            _predicted_excess(
                *arguments,
                candidate,
                table,
                scalars,
                flags,
                position_excess,
                velocity_excess,
                position_bound,
                velocity_bound,
                True,
            )
            if _within(position_excess, velocity_excess, position_bound, velocity_bound):
                passed = middle
            else:
                failed = middle
        _blend(fallback, wanted, cut, stage, passed, safe)
        return stage
    return 2  # not reached: stage 2 always returns


_COMPILED: dict[str, Callable[..., Any]] = {}


def _compile() -> dict[str, Callable[..., Any]]:
    """Compile the loops (or load them from numba's cache) once per process."""
    return jit_in_place(
        globals(),
        (
            "_max",
            "_min",
            "_chain_poses",
            "_chain_bodies",
            "_spatial_momentum",
            "_chain_inertia",
            "_chain_bias",
            "_box",
            "_largest_fraction",
            "_predicted_rates",
            "_shortfall",
            "_saturated",
            "_within_effort",
            "_prepare",
            "_servo_steps",
            "_finish",
            "_reference",
            "_effort_period",
            "_ramped",
            "_braking_periods",
            "_impedance",
            "_constraint_forces",
            "_predicted_excess",
            "_within",
            "_blend",
            "_inverse",
            "_checked",
        ),
        _COMPILED,
    )


def guard_kernels() -> dict[str, Callable[..., Any]]:
    """The compiled parts of a period by name (compiled, or loaded, on first call).

    ``_prepare``, ``_servo_steps``, ``_reference``, ``_effort_period`` and ``_checked``,
    called in turn by :meth:`carote.teleop.ServoGuard.limit` with NumPy's inverses in between.
    """
    return _compile()
