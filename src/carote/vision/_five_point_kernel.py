r"""Compiled five-point essential-matrix solver (Nistér 2004), written as loops for numba.

Five correspondences ``x_i^T E x_j = 0`` leave a four-dimensional null space of the ``5 x 9``
epipolar constraint matrix: ``E = x X + y Y + z Z + W`` (``X, Y, Z, W`` found by Gauss-Jordan
elimination with complete pivoting; the constraint rows are ``vec(x_i x_j^T)`` of thesis eq. 5.4).
The characterization of essential matrices (section 5.2.1: one zero and two equal singular
values) is equivalent to the polynomial constraints

.. math:: \det E = 0, \qquad 2 E E^T E - \operatorname{tr}(E E^T) E = 0

are ten cubic equations in ``(x, y, z)`` over the twenty monomials of degree <= 3. Gauss-Jordan
elimination of the ``10 x 20`` coefficient matrix, with the monomials in Nistér's order, leaves
rows whose combinations ``e - z f``, ``g - z h``, ``i - z j`` are linear in ``x`` and ``y`` with
coefficients polynomial in ``z`` (degrees 3, 3 and 4). The determinant of that ``3 x 3``
polynomial matrix is a degree-10 polynomial in ``z``; its real roots are isolated by a Sturm
sequence and polished by safeguarded Newton steps, and ``(x, y)`` follows from the matrix's null
vector at each root. Up to ten essential matrices result, each scaled to unit Frobenius norm.

Everything here works on checked inputs: homogeneous points ``(N, 3)`` with ``z = 1``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from carote.numba_kernels import jit_in_place
from carote.validation import FloatArray

__all__ = ["FLOAT_WORK", "INDEX_WORK", "MAX_SOLUTIONS", "five_point_kernel"]

#: Most essential matrices five correspondences admit (the real roots of a degree-10 polynomial).
MAX_SOLUTIONS = 10
#: A refined root whose relative residual on the ten cubic constraints stays above this is
#: dropped: it came from digits lost in the elimination, not from the equations.
SPURIOUS_RESIDUAL = 1e-9
#: Scratch space of one solve: float64 and int64 entries (see :func:`_five_point_into`).
FLOAT_WORK = 1024
INDEX_WORK = 160


def _monomial_tables() -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Index tables of the products of monomials, in Nistér's column order.

    Returns ``(linear_product, quadratic_product)``: ``linear_product[a, b]`` is the column of
    the product of the linear monomials ``a, b`` in ``(x, y, z, 1)`` within the ten monomials of
    degree <= 2 (ordered as the last ten of the full order, :data:`_ORDER`), and
    ``quadratic_product[q, a]`` the column in the full twenty-monomial order of the product of
    those degree <= 2 monomial ``q`` and linear monomial ``a``.
    """
    linear = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 0)]
    full = _ORDER
    quadratic = [m for m in full if sum(m) <= 2]
    # The ten monomials of degree <= 2 in a fixed order (their own index space).
    linear_product = np.empty((4, 4), dtype=np.int64)
    for a, ma in enumerate(linear):
        for b, mb in enumerate(linear):
            product = (ma[0] + mb[0], ma[1] + mb[1], ma[2] + mb[2])
            linear_product[a, b] = quadratic.index(product)
    quadratic_product = np.empty((10, 4), dtype=np.int64)
    for q, mq in enumerate(quadratic):
        for a, ma in enumerate(linear):
            product = (mq[0] + ma[0], mq[1] + ma[1], mq[2] + ma[2])
            quadratic_product[q, a] = full.index(product)
    return linear_product, quadratic_product


#: Nistér's monomial order ``(x, y, z)`` exponents: ``x^3, y^3, x^2 y, x y^2, x^2 z, x^2, y^2 z,
#: y^2, x y z, x y`` (eliminated) then ``x z^2, x z, x, y z^2, y z, y, z^3, z^2, z, 1``.
_ORDER = [
    (3, 0, 0),
    (0, 3, 0),
    (2, 1, 0),
    (1, 2, 0),
    (2, 0, 1),
    (2, 0, 0),
    (0, 2, 1),
    (0, 2, 0),
    (1, 1, 1),
    (1, 1, 0),
    (1, 0, 2),
    (1, 0, 1),
    (1, 0, 0),
    (0, 1, 2),
    (0, 1, 1),
    (0, 1, 0),
    (0, 0, 3),
    (0, 0, 2),
    (0, 0, 1),
    (0, 0, 0),
]
_LINEAR_PRODUCT, _QUADRATIC_PRODUCT = _monomial_tables()
#: ``_ORDER`` as an array ``(20, 3)`` for the compiled loops.
_EXPONENTS = np.array(_ORDER, dtype=np.int64)


def _null_space(
    x_i: FloatArray,
    x_j: FloatArray,
    picks: npt.NDArray[np.int64],
    A: FloatArray,
    columns: npt.NDArray[np.int64],
    out: FloatArray,
) -> bool:
    """Four null vectors ``out`` ``(4, 9)`` of the epipolar constraints of the five picked points.

    Row ``k`` of the constraint matrix is ``vec(x_i[k] x_j[k]^T)`` (row-major ``E``). Gauss-Jordan
    elimination with complete pivoting gives ``[I | F]`` in permuted columns; the null vectors
    are ``(-F e_m, e_m)``. ``False`` for a rank-deficient sample. ``A`` ``(5, 9)`` and
    ``columns`` ``(9,)`` are scratch space.
    """
    for k in range(5):
        n = picks[k]
        for r in range(3):
            for c in range(3):
                A[k, 3 * r + c] = x_i[n, r] * x_j[n, c]
    for c in range(9):
        columns[c] = c
    for k in range(5):
        best = -1.0
        row = k
        col = k
        for r in range(k, 5):
            for c in range(k, 9):
                value = abs(A[r, columns[c]])
                if value > best:
                    best = value
                    row = r
                    col = c
        if best < 1e-14:
            return False
        if row != k:
            for c in range(9):
                A[k, c], A[row, c] = A[row, c], A[k, c]
        columns[k], columns[col] = columns[col], columns[k]
        pivot = A[k, columns[k]]
        for c in range(9):
            A[k, c] /= pivot
        for r in range(5):
            if r != k:
                factor = A[r, columns[k]]
                if factor != 0.0:
                    for c in range(9):
                        A[r, c] -= factor * A[k, c]
    out[:, :] = 0.0
    for m in range(4):
        free = columns[5 + m]
        out[m, free] = 1.0
        for k in range(5):
            out[m, columns[k]] = -A[k, free]
    return True


def _times_linear(q: FloatArray, a: FloatArray, factor: float, out: FloatArray) -> None:
    """Add ``factor`` times the product of a degree <= 2 ``q`` (10,) and a linear ``a`` (4,)."""
    for i in range(10):
        qi = factor * q[i]
        if qi != 0.0:
            for j in range(4):
                out[_QUADRATIC_PRODUCT[i, j]] += qi * a[j]


def _linear_product(a: FloatArray, b: FloatArray, factor: float, out: FloatArray) -> None:
    """Add ``factor`` times the product of two linear polynomials ``(4,)`` to ``out`` (10,)."""
    for i in range(4):
        ai = factor * a[i]
        for j in range(4):
            out[_LINEAR_PRODUCT[i, j]] += ai * b[j]


def _constraint_matrix(
    basis: FloatArray,
    entry: FloatArray,
    eet: FloatArray,
    trace: FloatArray,
    minor: FloatArray,
    C: FloatArray,
) -> None:
    """``C`` ``(10, 20)``: the coefficients of ``det E`` and ``2 E E^T E - tr(E E^T) E``.

    Columns in Nistér's monomial order; ``entry`` ``(3, 3, 4)``, ``eet`` ``(3, 3, 10)``,
    ``trace`` and ``minor`` ``(10,)`` are scratch space.
    """
    # entry[r, c] = (coefficient of x, y, z, 1) of E[r, c].
    for r in range(3):
        for c in range(3):
            for m in range(4):
                entry[r, c, m] = basis[m, 3 * r + c]
    # E E^T, a symmetric matrix of degree-2 polynomials.
    eet[:, :, :] = 0.0
    for r in range(3):
        for c in range(r, 3):
            for k in range(3):
                _linear_product(entry[r, k], entry[c, k], 1.0, eet[r, c])
            if c != r:
                eet[c, r] = eet[r, c]
    for k in range(10):
        trace[k] = eet[0, 0, k] + eet[1, 1, k] + eet[2, 2, k]
    C[:, :] = 0.0
    # det E by the first row: E00 (E11 E22 - E12 E21) - E01 (E10 E22 - E12 E20) + ...
    for c in range(3):
        c1 = (c + 1) % 3
        c2 = (c + 2) % 3
        minor[:] = 0.0
        _linear_product(entry[1, c1], entry[2, c2], 1.0, minor)
        _linear_product(entry[1, c2], entry[2, c1], -1.0, minor)
        _times_linear(minor, entry[0, c], 1.0, C[0])
    # 2 (E E^T) E - tr(E E^T) E, entry by entry.
    for r in range(3):
        for c in range(3):
            row = C[1 + 3 * r + c]
            for k in range(3):
                _times_linear(eet[r, k], entry[k, c], 2.0, row)
            _times_linear(trace, entry[r, c], -1.0, row)


def _reduce(C: FloatArray) -> bool:
    """Gauss-Jordan elimination of the first ten columns of ``C`` in place; ``False`` if singular."""
    for k in range(10):
        pivot = k
        for r in range(k + 1, 10):
            if abs(C[r, k]) > abs(C[pivot, k]):
                pivot = r
        if abs(C[pivot, k]) < 1e-300:
            return False
        if pivot != k:
            for c in range(20):
                C[k, c], C[pivot, c] = C[pivot, c], C[k, c]
        inverse = 1.0 / C[k, k]
        for c in range(k, 20):
            C[k, c] *= inverse
        for r in range(10):
            if r != k:
                factor = C[r, k]
                if factor != 0.0:
                    for c in range(k, 20):
                        C[r, c] -= factor * C[k, c]
    return True


def _hidden_z_rows(C: FloatArray, out: FloatArray) -> None:
    """``out`` ``(3, 3, 5)``: rows ``e - z f``, ``g - z h``, ``i - z j`` as polynomials in ``z``.

    Ascending coefficients; entry ``[row, 0]`` multiplies ``x``, ``[row, 1]`` multiplies ``y``,
    ``[row, 2]`` is the rest.
    """
    out[:, :, :] = 0.0
    for row in range(3):
        e = C[4 + 2 * row]
        f = C[5 + 2 * row]
        # x: columns 10, 11, 12 hold x z^2, x z, x; y: 13, 14, 15; rest: 16..19 (z^3 .. 1).
        for var in range(2):
            base = 10 + 3 * var
            out[row, var, 3] = -f[base]
            out[row, var, 2] = e[base] - f[base + 1]
            out[row, var, 1] = e[base + 1] - f[base + 2]
            out[row, var, 0] = e[base + 2]
        out[row, 2, 4] = -f[16]
        out[row, 2, 3] = e[16] - f[17]
        out[row, 2, 2] = e[17] - f[18]
        out[row, 2, 1] = e[18] - f[19]
        out[row, 2, 0] = e[19]


def _determinant_polynomial(M: FloatArray, minor: FloatArray, out: FloatArray) -> None:
    """``out`` (11,): ``det M(z)`` of the ``3 x 3`` polynomial matrix ``(3, 3, 5)``, ascending.

    Expanded along the first row; the entries of rows 1 and 2 multiply into a minor of degree
    <= 8 and that into the degree-10 result (the first row's entries have degree <= 4);
    ``minor`` (9,) is scratch space.
    """
    out[:] = 0.0
    for c in range(3):
        c1 = (c + 1) % 3
        c2 = (c + 2) % 3
        minor[:] = 0.0
        for i in range(5):
            for j in range(5):
                minor[i + j] += M[1, c1, i] * M[2, c2, j] - M[1, c2, i] * M[2, c1, j]
        for i in range(5):
            for j in range(9):
                if i + j < 11:
                    out[i + j] += M[0, c, i] * minor[j]


def _evaluate(p: FloatArray, degree: int, t: float) -> float:
    """Horner's rule for the ascending coefficients ``p[: degree + 1]``."""
    value: float = p[degree]
    for k in range(degree - 1, -1, -1):
        value = value * t + p[k]
    return value


def _sign_changes(chain: FloatArray, degrees: npt.NDArray[np.int64], length: int, t: float) -> int:
    """Sign changes of the Sturm chain at ``t`` (zeros skipped)."""
    changes = 0
    previous = 0.0
    for k in range(length):
        value = _evaluate(chain[k], degrees[k], t)
        if value != 0.0:
            if previous != 0.0 and (value > 0.0) != (previous > 0.0):
                changes += 1
            previous = value
    return changes


def _polish(p: FloatArray, degree: int, low: float, high: float) -> float:
    """The root of ``p`` in ``[low, high]`` (a sign change): Newton safeguarded by the bracket.

    Every evaluation shrinks the bracket to the side of the sign change. A Newton step is taken
    when it lands inside the bracket and the last step at least halved ``|p|``; otherwise the
    bracket is bisected. Starts at the bracket's secant point; stops when a step is below
    ``1e-14`` of the root or the bracket is that narrow.
    """
    f_low = _evaluate(p, degree, low)
    if f_low == 0.0:
        return low
    f_high = _evaluate(p, degree, high)
    t = low - f_low * (high - low) / (f_high - f_low) if f_high != f_low else 0.5 * (low + high)
    if not low < t < high:
        t = 0.5 * (low + high)
    previous = np.inf
    for _ in range(100):
        value = p[degree]
        slope = 0.0
        for k in range(degree - 1, -1, -1):
            slope = slope * t + value
            value = value * t + p[k]
        if value == 0.0:
            return t
        if (value > 0.0) == (f_low > 0.0):
            low = t
        else:
            high = t
        t_next = 0.5 * (low + high)
        if slope != 0.0 and abs(value) <= 0.5 * previous:
            newton = t - value / slope
            if low < newton < high:
                t_next = newton
        previous = abs(value)
        tolerance = 1e-14 * abs(t_next)
        if abs(t_next - t) <= tolerance or high - low <= tolerance:
            return t_next
        t = t_next
    return t


def _split(low: float, high: float) -> float:
    """Where to split a bracket: at zero, then geometrically, arithmetically once narrow.

    The roots spread over several orders of magnitude, so halving ``[-B, B]`` arithmetically
    takes many steps to separate the small ones; splitting at the geometric mean of the ends
    (a bracket on one side of zero) takes a few.
    """
    if low < 0.0 < high:
        return 0.0
    if low >= 0.0:
        if low == 0.0:
            return high / 16.0 if high > 1e-8 else 0.5 * high
        if high > 4.0 * low:
            return math.sqrt(low * high)
    else:
        if high == 0.0:
            return low / 16.0 if low < -1e-8 else 0.5 * low
        if low < 4.0 * high:
            return -math.sqrt(low * high)
    return 0.5 * (low + high)


def _real_roots(
    p: FloatArray,
    roots: FloatArray,
    chain: FloatArray,
    degrees: npt.NDArray[np.int64],
    scratch: FloatArray,
    stack: FloatArray,
    stack_counts: npt.NDArray[np.int64],
) -> int:
    """Distinct real roots of the ascending coefficients ``p`` (11,) into ``roots``; the count.

    Scratch space: ``chain`` ``(11, 11)`` (the Sturm sequence), ``degrees`` (11,), ``scratch``
    (11,), ``stack`` and ``stack_counts`` ``(2, 64)`` (the brackets still to search).
    """
    degree = p.shape[0] - 1
    scale = 0.0
    for k in range(degree + 1):
        scale = max(scale, abs(p[k]))
    if scale == 0.0:
        return 0
    while degree > 0 and abs(p[degree]) <= 1e-14 * scale:
        degree -= 1
    if degree == 0:
        return 0
    chain[:, :] = 0.0
    for k in range(degree + 1):
        chain[0, k] = p[k] / p[degree]
    degrees[0] = degree
    for k in range(degree):
        chain[1, k] = (k + 1) * chain[0, k + 1] / degree
    degrees[1] = degree - 1
    length = 2
    reference = 1.0
    for k in range(degree):
        reference = max(reference, abs(chain[0, k]))
    while degrees[length - 1] > 0:
        a = scratch
        a[:] = chain[length - 2]
        da = degrees[length - 2]
        b = chain[length - 1]
        db = degrees[length - 1]
        for k in range(da, db - 1, -1):
            q = a[k] / b[db]
            for j in range(db + 1):
                a[k - db + j] -= q * b[j]
        size = 0.0
        for k in range(db):
            size = max(size, abs(a[k]))
        if size <= 1e-14 * reference:
            break  # the chain ends at the greatest common divisor
        rd = db - 1
        while rd > 0 and abs(a[rd]) <= 1e-14 * size:
            rd -= 1
        for k in range(rd + 1):
            chain[length, k] = -a[k] / size
        degrees[length] = rd
        length += 1
    bound = 1.0
    for k in range(degree):
        bound = max(bound, 1.0 + abs(chain[0, k]))
    # Isolate by bisection on Sturm counts, then polish each bracket.
    stack_low = stack[0]
    stack_high = stack[1]
    stack_count_low = stack_counts[0]
    stack_count_high = stack_counts[1]
    top = 0
    stack_low[0] = -bound
    stack_high[0] = bound
    stack_count_low[0] = _sign_changes(chain, degrees, length, -bound)
    stack_count_high[0] = _sign_changes(chain, degrees, length, bound)
    top = 1
    found = 0
    while top > 0 and found < roots.shape[0]:
        top -= 1
        low = stack_low[top]
        high = stack_high[top]
        c_low = stack_count_low[top]
        c_high = stack_count_high[top]
        inside = c_low - c_high
        if inside <= 0:
            continue
        f_low = _evaluate(chain[0], degree, low)
        f_high = _evaluate(chain[0], degree, high)
        if inside == 1 and (f_low > 0.0) != (f_high > 0.0):
            roots[found] = _polish(chain[0], degree, low, high)
            found += 1
            continue
        if high - low <= 1e-12 * max(1.0, abs(low)) or top + 2 > 64:
            roots[found] = 0.5 * (low + high)
            found += 1
            continue
        mid = _split(low, high)
        c_mid = _sign_changes(chain, degrees, length, mid)
        stack_low[top] = low
        stack_high[top] = mid
        stack_count_low[top] = c_low
        stack_count_high[top] = c_mid
        stack_low[top + 1] = mid
        stack_high[top + 1] = high
        stack_count_low[top + 1] = c_mid
        stack_count_high[top + 1] = c_high
        top += 2
    return found


def _refine_solution(
    C0: FloatArray, x: float, y: float, z: float, powers: FloatArray, F: FloatArray, J: FloatArray
) -> tuple[float, float, float, float]:
    """Gauss-Newton on the ten cubic constraints ``C0 m(x, y, z) = 0`` from a root ``(x, y, z)``.

    The elimination and the degree-10 polynomial lose digits when roots cluster; a few steps on
    the original (unreduced) equations restore them. Nothing is done when the relative
    residual ``|C0 m| / (|C0| |m|)`` is already below ``1e-13`` (the common case); otherwise up
    to four steps, stopping once the residual no longer falls. Returns the refined root and its
    relative residual before the last step. ``powers`` ``(3, 4)``, ``F`` (10,) and ``J``
    ``(10, 3)`` are scratch space.
    """
    best = np.inf
    relative = np.inf
    for step_count in range(5):
        for k in range(4):
            powers[0, k] = x**k
            powers[1, k] = y**k
            powers[2, k] = z**k
        F[:] = 0.0
        J[:, :] = 0.0
        magnitude = 0.0
        for col in range(20):
            ex = _EXPONENTS[col, 0]
            ey = _EXPONENTS[col, 1]
            ez = _EXPONENTS[col, 2]
            m = powers[0, ex] * powers[1, ey] * powers[2, ez]
            dx = ex * powers[0, ex - 1] * powers[1, ey] * powers[2, ez] if ex > 0 else 0.0
            dy = ey * powers[0, ex] * powers[1, ey - 1] * powers[2, ez] if ey > 0 else 0.0
            dz = ez * powers[0, ex] * powers[1, ey] * powers[2, ez - 1] if ez > 0 else 0.0
            for r in range(10):
                c = C0[r, col]
                F[r] += c * m
                magnitude += abs(c * m)
                J[r, 0] += c * dx
                J[r, 1] += c * dy
                J[r, 2] += c * dz
        size = 0.0
        for r in range(10):
            size += F[r] * F[r]
        relative = math.sqrt(size) / magnitude if magnitude > 0.0 else np.inf
        if step_count == 0 and relative <= 1e-13:
            break
        if size >= best or size == 0.0:
            break
        best = size
        # Normal equations (3 x 3) by Cramer's rule.
        a00 = a01 = a02 = a11 = a12 = a22 = 0.0
        g0 = g1 = g2 = 0.0
        for r in range(10):
            j0, j1, j2, f = J[r, 0], J[r, 1], J[r, 2], F[r]
            a00 += j0 * j0
            a01 += j0 * j1
            a02 += j0 * j2
            a11 += j1 * j1
            a12 += j1 * j2
            a22 += j2 * j2
            g0 += j0 * f
            g1 += j1 * f
            g2 += j2 * f
        c00 = a11 * a22 - a12 * a12
        c01 = a02 * a12 - a01 * a22
        c02 = a01 * a12 - a02 * a11
        det = a00 * c00 + a01 * c01 + a02 * c02
        if det == 0.0 or not math.isfinite(det):
            break
        c11 = a00 * a22 - a02 * a02
        c12 = a01 * a02 - a00 * a12
        c22 = a00 * a11 - a01 * a01
        x -= (c00 * g0 + c01 * g1 + c02 * g2) / det
        y -= (c01 * g0 + c11 * g1 + c12 * g2) / det
        z -= (c02 * g0 + c12 * g1 + c22 * g2) / det
    return x, y, z, relative


def _five_point(
    x_i: FloatArray, x_j: FloatArray, picks: npt.NDArray[np.int64], out: FloatArray
) -> int:
    """Essential matrices ``(MAX_SOLUTIONS, 3, 3)`` of five picked correspondences; the count.

    Each solution satisfies ``x_i^T E x_j = 0`` on the five points and has unit Frobenius norm.
    Allocates its scratch space; :func:`_five_point_into` reuses the caller's.
    """
    work = np.empty(FLOAT_WORK)
    index_work = np.empty(INDEX_WORK, dtype=np.int64)
    return _five_point_into(x_i, x_j, picks, out, work, index_work, True)


def _five_point_into(
    x_i: FloatArray,
    x_j: FloatArray,
    picks: npt.NDArray[np.int64],
    out: FloatArray,
    work: FloatArray,
    index_work: npt.NDArray[np.int64],
    refine: bool,
) -> int:
    """:func:`_five_point` with scratch space ``work`` (:data:`FLOAT_WORK`,) and ``index_work``.

    ``refine`` applies :func:`_refine_solution` to every root; a sampler whose hypotheses are
    locally optimized afterwards may skip it (it costs about a third of a solve).
    """
    A = work[0:45].reshape((5, 9))
    basis = work[45:81].reshape((4, 9))
    entry = work[81:117].reshape((3, 3, 4))
    eet = work[117:207].reshape((3, 3, 10))
    trace = work[207:217]
    minor = work[217:227]
    C = work[227:427].reshape((10, 20))
    M = work[427:472].reshape((3, 3, 5))
    minor9 = work[472:481]
    polynomial = work[481:492]
    roots = work[492:502]
    row = work[502:511].reshape((3, 3))
    chain = work[511:632].reshape((11, 11))
    scratch = work[632:643]
    stack = work[643:771].reshape((2, 64))
    C0 = work[771:971].reshape((10, 20))
    powers = work[971:983].reshape((3, 4))
    F = work[983:993]
    J = work[993:1023].reshape((10, 3))
    columns = index_work[0:9]
    degrees = index_work[9:20]
    stack_counts = index_work[20:148].reshape((2, 64))
    if not _null_space(x_i, x_j, picks, A, columns, basis):
        return 0
    _constraint_matrix(basis, entry, eet, trace, minor, C)
    C0[:, :] = C
    if not _reduce(C):
        return 0
    _hidden_z_rows(C, M)
    _determinant_polynomial(M, minor9, polynomial)
    count = _real_roots(polynomial, roots, chain, degrees, scratch, stack, stack_counts)
    solutions = 0
    for k in range(count):
        z = roots[k]
        for r in range(3):
            for c in range(3):
                row[r, c] = _evaluate(M[r, c], 4, z)
        # (x, y, 1) is orthogonal to the rows: the largest cross product of two of them.
        best = -1.0
        vx = 0.0
        vy = 0.0
        vw = 0.0
        for a in range(3):
            b = (a + 1) % 3
            cx = row[a, 1] * row[b, 2] - row[a, 2] * row[b, 1]
            cy = row[a, 2] * row[b, 0] - row[a, 0] * row[b, 2]
            cw = row[a, 0] * row[b, 1] - row[a, 1] * row[b, 0]
            size = cx * cx + cy * cy + cw * cw
            if size > best:
                best = size
                vx, vy, vw = cx, cy, cw
        if vw == 0.0 or not math.isfinite(vw):
            continue
        x = vx / vw
        y = vy / vw
        if refine:
            x, y, z, relative = _refine_solution(C0, x, y, z, powers, F, J)
            if relative > SPURIOUS_RESIDUAL:
                continue  # not a root of the original equations (lost in the elimination)
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            continue
        norm = 0.0
        for r in range(3):
            for c in range(3):
                value = (
                    x * basis[0, 3 * r + c]
                    + y * basis[1, 3 * r + c]
                    + z * basis[2, 3 * r + c]
                    + basis[3, 3 * r + c]
                )
                out[solutions, r, c] = value
                norm += value * value
        if not (norm > 0.0 and math.isfinite(norm)):
            continue
        inverse = 1.0 / math.sqrt(norm)
        for r in range(3):
            for c in range(3):
                out[solutions, r, c] *= inverse
        solutions += 1
    return solutions


_COMPILED: dict[str, Callable[..., Any]] = {}

#: The functions compiled, callees first.
KERNEL_FUNCTIONS = (
    "_null_space",
    "_times_linear",
    "_linear_product",
    "_constraint_matrix",
    "_reduce",
    "_hidden_z_rows",
    "_determinant_polynomial",
    "_evaluate",
    "_sign_changes",
    "_polish",
    "_split",
    "_real_roots",
    "_refine_solution",
    "_five_point_into",
    "_five_point",
)


def compile_five_point() -> dict[str, Callable[..., Any]]:
    """Compile the solver's loops (or load them from numba's cache) once per process."""
    return jit_in_place(globals(), KERNEL_FUNCTIONS, _COMPILED)


def five_point_kernel() -> Callable[..., int]:
    """The compiled :func:`_five_point` (compiled, or loaded from numba's cache, on first call).

    Call it as ``kernel(x_i, x_j, picks, out)`` with C-contiguous float64 homogeneous points
    ``(N, 3)``, five distinct indices ``picks`` (int64) and ``out`` of shape
    ``(MAX_SOLUTIONS, 3, 3)``; it returns how many essential matrices it wrote to ``out``.
    """
    return compile_five_point()["_five_point"]
