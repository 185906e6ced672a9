r"""Compiled periods of the robust additions: the delay predictor's integration and the fix fusion.

:class:`carote.teleop.delay_predictor.DelayPredictor` carried the received configuration
through the commands sent since with one ``MobileBase.integrate`` per command (about 2.5 us of
interpreter overhead each, twenty of them at 100 ms each way), and
:class:`carote.teleop.target_estimator.TargetEstimator` fused a fix with a dozen 3x3 NumPy calls
(about 1 us of overhead each for a few dozen flops). Here both run as compiled loops, and the
predictor no longer repeats work: a command's base step in the base frame (its arc
coefficients and displacement) depends on the command only, so it is computed once, when the
command is recorded, not in each of the twenty periods in which it is pending.

They do what the NumPy code did, operation for operation, so a run is the same bit for bit:

- the arm part of the prediction sums the pending commands one after the other from ``+0.0``,
  as ``np.sum(pending, axis=0)`` does along its first axis, and adds ``T`` times that sum;
- the base steps are :meth:`carote.robots.bases.HolonomicBase.integrate` and
  :meth:`carote.robots.bases.UnicycleBase.integrate` written out, every expression in the same
  order (``math.sin``/``math.cos`` are the C library's, as NumPy's float64 ``np.sin``/``np.cos``
  are on this build: the tests compare the two);
- every product of the fusion goes through BLAS (``np.dot``, the kernels of NumPy's ``@``) on
  C-ordered arrays (NumPy's ``@`` picks other kernels for other layouts);
- the inverse of the innovation covariance is LAPACK's ``gesv`` against the identity, as in
  ``np.linalg.inv``. numba's LAPACK is SciPy's build, not NumPy's: on 8x8 matrices their
  ``gesv`` differ in the last bit, on 3x3 ones they agreed on all 200 000 tried (symmetric
  positive definite and general). :func:`lapack_agrees` checks it once per process; where it
  fails, the estimator calls ``np.linalg.inv`` between two compiled parts. A closed-form 3x3
  inverse is no substitute: it differs from ``np.linalg.inv`` on almost every matrix.

``tests/test_robust_additions_arithmetic.py`` compares the predictor, the estimator and the
shaping with the NumPy code, byte for byte, on random histories and fixes. Compiled with numba
on first use and cached on disk next to this file (numba keys the cache on this file: an edit
here recompiles it); works on checked inputs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray

__all__ = [
    "BASE_FIXED",
    "BASE_HOLONOMIC",
    "BASE_OTHER",
    "BASE_UNICYCLE",
    "MATRIX_NOISE",
    "MATRIX_ROWS",
    "STEP_COLUMNS",
    "UPDATE_FUSED",
    "UPDATE_NOT_FINITE",
    "VECTOR_FIX",
    "VECTOR_ROWS",
    "lapack_agrees",
    "robust_kernels",
]

#: Base kinds the prediction integrates itself; ``BASE_OTHER``: the caller integrates the base.
BASE_OTHER, BASE_FIXED, BASE_HOLONOMIC, BASE_UNICYCLE = -1, 0, 1, 2


def _arc(angle: float) -> tuple[float, float]:
    """``sin(a)/a`` and ``(1 - cos(a))/a``, as :func:`carote.robots.bases._arc_coefficients`."""
    if abs(angle) < 1e-4:
        a2 = angle * angle
        return 1.0 - a2 / 6.0, angle / 2.0 - angle * a2 / 24.0
    return math.sin(angle) / angle, (1.0 - math.cos(angle)) / angle


#: Columns of the predictor's per-command base steps ``(capacity, STEP_COLUMNS)``: the heading
#: change ``omega T`` [rad] and the displacement in the base frame at the step's start [m].
STEP_ANGLE, STEP_DX, STEP_DY = 0, 1, 2
STEP_COLUMNS = 3


def _base_step(command: FloatArray, n_a: int, dt: float, base_kind: int, step: FloatArray) -> None:
    """The base's step over one held command, in the base frame at its start.

    :meth:`carote.robots.bases.HolonomicBase.integrate` (``u_b = (v_x, v_y, omega)``) and
    :meth:`carote.robots.bases.UnicycleBase.integrate` (``u_b = (v, omega)``) up to the
    rotation into the world, each expression in the same order. It depends on the command only,
    so the predictor computes it once, when the command is recorded, and not again in every
    period in which the command is pending.
    """
    if base_kind == BASE_HOLONOMIC:
        vx, vy = command[n_a], command[n_a + 1]
        angle = command[n_a + 2] * dt
        sinc, cosc = _arc(angle)
        step[STEP_DX] = dt * (sinc * vx - cosc * vy)
        step[STEP_DY] = dt * (cosc * vx + sinc * vy)
        step[STEP_ANGLE] = angle
    elif base_kind == BASE_UNICYCLE:
        v = command[n_a]
        angle = command[n_a + 1] * dt
        sinc, cosc = _arc(angle)
        step[STEP_DX] = dt * sinc * v
        step[STEP_DY] = dt * cosc * v
        step[STEP_ANGLE] = angle


def _record(
    times: FloatArray,
    commands: FloatArray,
    steps: FloatArray,
    front: int,
    end: int,
    time_s: float,
    oldest_s: float,
    command: FloatArray,
    dt: float,
    n_a: int,
    base_kind: int,
) -> int:
    """Append ``command`` sent at ``time_s`` at ``end``; forget the commands sent before ``oldest_s``.

    Args:
        times: Send times of the history ``(capacity,)`` [s].
        commands: Its commands ``(capacity, n_u)``.
        steps: Its base steps ``(capacity, STEP_COLUMNS)`` (see :func:`_base_step`).
        front: First live entry of the history.
        end: One past its last live entry (``end < capacity``).
        time_s: Send time of ``command`` [s].
        oldest_s: Earliest send time kept [s].
        command: The command ``(n_u,)``.
        dt: Control period [s].
        n_a: Number of arm coordinates (the first ones of a command).
        base_kind: ``BASE_*``: the base whose step is kept with the command.

    Returns:
        The new first live entry, or -1 when ``command`` is not finite (nothing is recorded).
    """
    if not np.isfinite(command).all():
        return -1
    times[end] = time_s
    commands[end] = command
    _base_step(command, n_a, dt, base_kind, steps[end])
    end += 1
    while front < end and times[front] < oldest_s:
        front += 1
    return front


def _predict(
    q: FloatArray,
    times: FloatArray,
    commands: FloatArray,
    steps: FloatArray,
    front: int,
    end: int,
    start: float,
    dt: float,
    n_a: int,
    base_kind: int,
    predicted: FloatArray,
    arm_lower: FloatArray,
    arm_upper: FloatArray,
    clamp: bool,
) -> int:
    """``q`` carried through the commands ``front <= k < end`` sent at ``times[k] >= start``.

    The arm coordinates add ``T`` times the commands' sum, summed one after the other from
    ``+0.0``; with ``clamp``, they are instead stepped command by command and held within
    ``[arm_lower, arm_upper]`` after each step (a robot-side guard stops a joint at its
    position limit, whatever it was sent). The base, for ``BASE_HOLONOMIC`` and
    ``BASE_UNICYCLE``, composes the recorded steps one after the other, each rotated by the
    heading it starts from (``BASE_FIXED`` has no base coordinates; ``BASE_OTHER``'s are left
    as received).

    Args:
        q: Received configuration ``(n,)``.
        times: Send times of the history ``(capacity,)`` [s].
        commands: Its commands ``(capacity, n_u)``, held ``dt`` each.
        steps: Its base steps ``(capacity, STEP_COLUMNS)``.
        front: First live entry of the history.
        end: One past its last live entry.
        start: Earliest send time of a pending command [s].
        dt: Control period [s].
        n_a: Number of arm coordinates (the first ones of ``q`` and of a command).
        base_kind: ``BASE_*``.
        predicted: The predicted configuration ``(n,)``, written here.
        arm_lower: Lower position limits of the arm coordinates ``(n_a,)``.
        arm_upper: Their upper limits ``(n_a,)``.
        clamp: Whether the arm is held within those limits step by step.

    Returns:
        The number of commands integrated, or -1 when ``q`` is not finite (then nothing is
        written).
    """
    if not np.isfinite(q).all():
        return -1
    predicted[:] = q
    total = np.zeros(n_a)
    used = 0
    for k in range(front, end):
        if times[k] >= start:
            if not clamp:
                for j in range(n_a):
                    total[j] = total[j] + commands[k, j]
            used += 1
    if used == 0:
        return 0
    if clamp:
        for k in range(front, end):
            if times[k] >= start:
                for j in range(n_a):
                    stepped = predicted[j] + dt * commands[k, j]
                    if stepped > arm_upper[j]:
                        stepped = arm_upper[j]
                    elif stepped < arm_lower[j]:
                        stepped = arm_lower[j]
                    predicted[j] = stepped
    else:
        for j in range(n_a):
            predicted[j] = q[j] + dt * total[j]
    if base_kind in (BASE_HOLONOMIC, BASE_UNICYCLE):
        x, y, theta = q[n_a], q[n_a + 1], q[n_a + 2]
        for k in range(front, end):
            if times[k] >= start:
                dx_body, dy_body = steps[k, STEP_DX], steps[k, STEP_DY]
                c, s = math.cos(theta), math.sin(theta)
                x, y, theta = (
                    x + c * dx_body - s * dy_body,
                    y + s * dx_body + c * dy_body,
                    theta + steps[k, STEP_ANGLE],
                )
        predicted[n_a] = x
        predicted[n_a + 1] = y
        predicted[n_a + 2] = theta
    return used


#: Rows of the estimator's work vectors ``(VECTOR_ROWS, 3)``: the fix in the world, the innovation.
VECTOR_FIX, VECTOR_INNOVATION = 0, 1
VECTOR_ROWS = 2
#: Matrices of its work space ``(MATRIX_ROWS, 3, 3)``: ``R_w``, ``P^-`` and ``S = P^- + R_w``.
MATRIX_NOISE, MATRIX_PRIOR, MATRIX_INNOVATION = 0, 1, 2
MATRIX_ROWS = 3


def _fix_in_world(
    pose: FloatArray, fix: FloatArray, sigma_sq: float, vectors: FloatArray, matrices: FloatArray
) -> bool:
    """The fix ``p_w = R p_c + t`` and its covariance ``R_w = R (sigma^2 I) R^T`` in the world.

    NumPy's bits for a C-ordered ``pose`` and ``fix`` (for other layouts NumPy's ``@`` runs
    other BLAS kernels, or none; the estimator does those in NumPy).

    Args:
        pose: Camera pose in the world ``(4, 4)``.
        fix: The fix in the camera frame ``(3,)`` [m].
        sigma_sq: Variance of each fix coordinate in the camera frame [m^2].
        vectors: Work vectors: ``p_w`` is written to row ``VECTOR_FIX``.
        matrices: Work matrices: ``R_w`` is written to ``MATRIX_NOISE``.

    Returns:
        Whether ``pose`` and ``fix`` are finite (nothing is written when they are not).
    """
    if not (np.isfinite(pose).all() and np.isfinite(fix).all()):
        return False
    rotation = np.ascontiguousarray(pose[:3, :3])
    vectors[VECTOR_FIX] = np.dot(rotation, fix) + pose[:3, 3]
    matrices[MATRIX_NOISE] = np.dot(np.dot(rotation, sigma_sq * np.eye(3)), rotation.T)
    return True


def _prior(
    estimate: FloatArray,
    covariance: FloatArray,
    random_walk: float,
    vectors: FloatArray,
    matrices: FloatArray,
) -> None:
    """The prior ``P^- = P + Q dt``, the innovation ``p_w - x`` and its covariance ``S``.

    Args:
        estimate: The estimate ``x`` ``(3,)`` [m].
        covariance: Its covariance ``P`` ``(3, 3)`` [m^2].
        random_walk: ``Q dt`` [m^2].
        vectors: Work vectors holding ``p_w``: ``p_w - x`` is written to them.
        matrices: Work matrices holding ``R_w``: ``P^-`` and ``S = P^- + R_w`` are written.
    """
    matrices[MATRIX_PRIOR] = covariance + random_walk * np.eye(3)
    vectors[VECTOR_INNOVATION] = vectors[VECTOR_FIX] - estimate
    matrices[MATRIX_INNOVATION] = matrices[MATRIX_PRIOR] + matrices[MATRIX_NOISE]


def _innovation(
    pose: FloatArray,
    fix: FloatArray,
    sigma_sq: float,
    estimate: FloatArray,
    covariance: FloatArray,
    random_walk: float,
    vectors: FloatArray,
    matrices: FloatArray,
) -> bool:
    """:func:`_fix_in_world`, then :func:`_prior`: everything a fix needs before ``S^-1``.

    Returns:
        Whether ``pose`` and ``fix`` are finite (nothing is written when they are not).
    """
    if not _fix_in_world(pose, fix, sigma_sq, vectors, matrices):
        return False
    _prior(estimate, covariance, random_walk, vectors, matrices)
    return True


def _fuse(
    estimate: FloatArray,
    covariance: FloatArray,
    inverse: FloatArray,
    vectors: FloatArray,
    matrices: FloatArray,
    gate: float,
) -> tuple[float, bool]:
    """Gate the fix by its squared Mahalanobis distance ``d^2``; fuse it if it passes.

    A fix with ``d^2 > gate`` leaves ``x`` and sets ``P = P^-``; one that passes sets
    ``x = x + K (p_w - x)`` and ``P`` to the symmetrized ``(I - K) P^-``, ``K = P^- S^-1``.

    Args:
        estimate: The estimate ``x`` ``(3,)`` [m], updated in place.
        covariance: Its covariance ``P`` ``(3, 3)`` [m^2], updated in place.
        inverse: ``S^-1`` ``(3, 3)`` [1/m^2].
        vectors: The work vectors of :func:`_innovation`.
        matrices: Its work matrices.
        gate: Largest ``d^2`` of a fix that is fused.

    Returns:
        ``d^2`` and whether the fix was fused.
    """
    innovation = vectors[VECTOR_INNOVATION]
    prior = matrices[MATRIX_PRIOR]
    distance_sq = np.dot(np.dot(innovation, inverse), innovation)
    if distance_sq > gate:
        covariance[:] = prior
        return distance_sq, False
    gain = np.dot(prior, inverse)
    estimate[:] = estimate + np.dot(gain, innovation)
    fused = np.dot(np.eye(3) - gain, prior)
    covariance[:] = 0.5 * (fused + fused.T)
    return distance_sq, True


#: What :func:`_update` reports: a non-finite input (nothing done), a gated fix, a fused one.
UPDATE_NOT_FINITE, UPDATE_REJECTED, UPDATE_FUSED = -1, 0, 1


def _inverse(matrix: FloatArray) -> FloatArray:
    """``matrix^-1`` by LAPACK's ``gesv`` against the identity, as ``np.linalg.inv`` computes it.

    numba's LAPACK is SciPy's build, not NumPy's: :func:`lapack_agrees` checks that the two
    give the same bits before the estimator relies on it.
    """
    # LAPACK's answer is column-major; NumPy's inverse is C-ordered, and the products after it
    # take their BLAS kernel from the layout.
    return np.ascontiguousarray(np.linalg.solve(matrix, np.eye(matrix.shape[0])))


def _update(
    pose: FloatArray,
    fix: FloatArray,
    sigma_sq: float,
    estimate: FloatArray,
    covariance: FloatArray,
    random_walk: float,
    gate: float,
    vectors: FloatArray,
    matrices: FloatArray,
) -> tuple[int, float]:
    """One fix after the first: :func:`_innovation`, ``S^-1`` (:func:`_inverse`), :func:`_fuse`.

    Returns:
        ``UPDATE_NOT_FINITE`` (nothing written), ``UPDATE_REJECTED`` or ``UPDATE_FUSED``, and
        the fix's ``d^2`` (0 when not finite).
    """
    if not _innovation(pose, fix, sigma_sq, estimate, covariance, random_walk, vectors, matrices):
        return UPDATE_NOT_FINITE, 0.0
    inverse = _inverse(matrices[MATRIX_INNOVATION])
    distance_sq, fused = _fuse(estimate, covariance, inverse, vectors, matrices, gate)
    return (UPDATE_FUSED if fused else UPDATE_REJECTED), distance_sq


#: Whether the compiled ``gesv`` agreed with ``np.linalg.inv`` (empty: not checked yet).
_AGREES: list[bool] = []


def lapack_agrees() -> bool:
    """Whether :func:`_inverse` gives ``np.linalg.inv``'s bits, checked once per process.

    On 64 random symmetric positive definite matrices of the estimator's scales (innovation
    covariances of 1e-8 to 1e-3 m^2) and 16 general ones. With this environment's builds (NumPy's
    OpenBLAS 0.3.31, SciPy's 0.3.30) they agree on every 3x3 matrix tried (200 000), unlike on
    8x8 ones; where they do not, the estimator inverts with NumPy between two compiled parts.
    """
    if not _AGREES:
        inverse = robust_kernels()["_inverse"]
        rng = np.random.default_rng(20261215)
        probes = []
        for k in range(80):
            a = rng.standard_normal((3, 3))
            if k < 64:
                a = a @ a.T * 10.0 ** rng.uniform(-8.0, -3.0) + 10.0 ** rng.uniform(
                    -8, -5
                ) * np.eye(3)
            probes.append(a)
        _AGREES.append(all(inverse(a).tobytes() == np.linalg.inv(a).tobytes() for a in probes))
    return _AGREES[0]


_COMPILED: dict[str, Callable[..., Any]] = {}


def robust_kernels() -> dict[str, Callable[..., Any]]:
    """The compiled functions by name (compiled, or loaded, on first call).

    ``_record`` and ``_predict`` for the delay predictor; ``_fix_in_world``, ``_prior``,
    ``_innovation`` (the two in one call) and ``_fuse`` for the target estimator, which inverts
    the innovation covariance between the last two, or ``_update`` (all three and ``_inverse``,
    where :func:`lapack_agrees`).
    """
    return jit_in_place(
        globals(),
        (
            "_arc",
            "_base_step",
            "_record",
            "_predict",
            "_fix_in_world",
            "_prior",
            "_innovation",
            "_fuse",
            "_inverse",
            "_update",
        ),
        _COMPILED,
    )
