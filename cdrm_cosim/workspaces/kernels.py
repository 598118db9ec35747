"""Compiled (numba) workspace kernels, vectorised over poses (``docs/workspace.md``).

The structure matrices of P poses come as one array ``A`` (P × m × n: m wrench rows, n
cables). Every kernel loops over the poses in compiled code; nothing calls a solver per pose.

- :func:`null_vector_closure`: n = m + 1. The one null vector of A in closed form, by
  cofactors: N_j = (−1)^j det(A without column j); wrench closure iff its entries are all
  nonzero and of one sign.
- :func:`hyperplane_margins`: any n ≥ m. Hyperplane shifting (Gouttefarde & Bruckmann 2010,
  Guay et al. 2014): the available wrench set {A t : t_min,i ≤ t_i ≤ t_max,i} = Σ_i a_i
  [t_min,i, t_max,i] is a zonotope whose facets are normal to c = the generalised cross
  product of m − 1 of A's columns (every (m − 1)-subset, given in ``subsets``); its support in
  direction ±c is ±c·A t̄ + Σ_i |c·a_i| Δ_i/2 (t̄_i = (t_min,i + t_max,i)/2 the mid tensions,
  Δ_i = t_max,i − t_min,i; the bounds come per cable, arrays of n). The capacity margin of a
  box of wrenches (centre w_c, half-widths r) is min over ±c of
  support(±c) − (±c·w_c + Σ_k |c_k| r_k): positive inside (the distance to the boundary),
  negative outside. Wrench closure with n > m + 1: every such c has columns strictly on both
  of its sides; the closure margin is min over c of min(max_i ĉ·â_i, −min_i ĉ·â_i) (unit c,
  unit columns).
- :func:`null_space_margins`: the same quantities (the default), each normal from A's null
  space instead of the subset's columns: fewer operations per subset when n − m is small.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_JIT = dict(cache=True, fastmath=False, error_model="numpy")

#: a generalised cross product shorter than this fraction of its columns' norms' product is
#: taken as a degenerate subset (its columns are dependent: no facet)
DEGENERATE_RTOL = 1e-10


@njit(**_JIT)
def _det(M, size):
    """det of ``M[:size, :size]`` by Gaussian elimination with partial pivoting (M is overwritten)."""
    det = 1.0
    for k in range(size):
        pivot, best = k, abs(M[k, k])
        for r in range(k + 1, size):
            if abs(M[r, k]) > best:
                pivot, best = r, abs(M[r, k])
        if best == 0.0:
            return 0.0
        if pivot != k:
            for c in range(size):
                M[k, c], M[pivot, c] = M[pivot, c], M[k, c]
            det = -det
        det *= M[k, k]
        for r in range(k + 1, size):
            factor = M[r, k] / M[k, k]
            for c in range(k + 1, size):
                M[r, c] -= factor * M[k, c]
    return det


@njit(**_JIT)
def _cross(A, p, columns, normal, work, order):
    """The unit normal of A[p]'s ``columns`` (m − 1 of them) into ``normal`` (m), by Gaussian
    elimination of the columns as rows, pivoting on the largest entry of each row; returns the norm of their
    generalised cross product (the product of the pivots times the null vector's norm, with
    its free entry 1: the (m − 1)-volume the columns span)."""
    m = A.shape[1]
    size = m - 1
    for c in range(size):
        for r in range(m):
            work[c, r] = A[p, r, columns[c]]
    for r in range(m):
        order[r] = r
    volume = 1.0
    for k in range(size):
        pc, best = k, -1.0
        for c in range(k, m):
            if abs(work[k, order[c]]) > best:
                pc, best = c, abs(work[k, order[c]])
        if best == 0.0:
            return 0.0
        order[k], order[pc] = order[pc], order[k]
        pivot = work[k, order[k]]
        volume *= pivot
        for r in range(k + 1, size):
            factor = work[r, order[k]] / pivot
            for c in range(k + 1, m):
                work[r, order[c]] -= factor * work[k, order[c]]
    free = order[size]
    normal[free] = 1.0
    norm = 1.0
    for k in range(size - 1, -1, -1):
        s = work[k, free]
        for c in range(k + 1, size):
            s += work[k, order[c]] * normal[order[c]]
        normal[order[k]] = -s / work[k, order[k]]
        norm += normal[order[k]] * normal[order[k]]
    norm = math.sqrt(norm)
    for r in range(m):
        normal[r] /= norm
    return abs(volume) * norm


@njit(**_JIT)
def _column_norms_into(A, p, out):
    """|a_i| of every column of pose p's structure matrix A[p] into ``out``."""
    m, n = A.shape[1], A.shape[2]
    for i in range(n):
        s = 0.0
        for r in range(m):
            s += A[p, r, i] * A[p, r, i]
        out[i] = math.sqrt(s)


@njit(**_JIT)
def null_vector_closure(A, verdict, margin):
    """n = m + 1: ``verdict[p]`` wrench closure at pose p, ``margin[p]`` the smallest entry of
    the unit null vector signed so its sum is positive (> 0 iff closure)."""
    count, m, n = A.shape
    work = np.empty((m, m))
    vector = np.empty(n)
    for p in range(count):
        norm, total = 0.0, 0.0
        for j in range(n):
            col = 0
            for c in range(n):
                if c != j:
                    for r in range(m):
                        work[r, col] = A[p, r, c]
                    col += 1
            value = _det(work, m)
            vector[j] = -value if j % 2 else value
            norm += vector[j] * vector[j]
            total += vector[j]
        sign = 1.0 if total >= 0.0 else -1.0
        smallest = np.inf
        for j in range(n):
            smallest = min(smallest, sign * vector[j])
        margin[p] = smallest / math.sqrt(norm) if norm > 0.0 else -1.0
        verdict[p] = margin[p] > 0.0


@njit(**_JIT)
def hyperplane_margins(A, subsets, t_min, t_max, centres, half_widths, margin, closure, want_closure):
    """For each pose p: ``margin[p]`` the capacity margin of the wrench box (``centres[p]``,
    ``half_widths``) in the available wrench set of tensions [t_min[i], t_max[i]]; with
    ``want_closure`` also ``closure[p]`` the closure margin (see the module docstring). A pose
    with no non-degenerate subset (rank < m − 1) gets −inf for both."""
    count, m, n = A.shape
    t_mid, spread = 0.5 * (t_min + t_max), 0.5 * (t_max - t_min)  # per cable
    work = np.empty((m, m))
    order = np.empty(m, dtype=np.int64)
    normal = np.empty(m)
    column_norm = np.empty(n)
    for p in range(count):
        _column_norms_into(A, p, column_norm)
        best, closed = np.inf, np.inf
        for s_index in range(subsets.shape[0]):
            columns = subsets[s_index]
            scale = 1.0
            for c in range(m - 1):
                scale *= column_norm[columns[c]]
            norm = _cross(A, p, columns, normal, work, order)
            if norm <= DEGENERATE_RTOL * scale or norm == 0.0:
                continue
            centre_dot, box = 0.0, 0.0
            for r in range(m):
                centre_dot += normal[r] * centres[p, r]
                box += abs(normal[r]) * half_widths[r]
            mid, spread_sum, top, bottom = 0.0, 0.0, -np.inf, np.inf
            for i in range(n):
                s = 0.0
                for r in range(m):
                    s += normal[r] * A[p, r, i]
                mid += s * t_mid[i]
                spread_sum += abs(s) * spread[i]
                if column_norm[i] > 0.0:
                    top = max(top, s / column_norm[i])
                    bottom = min(bottom, s / column_norm[i])
            best = min(best, mid + spread_sum - centre_dot - box, -mid + spread_sum + centre_dot - box)
            if want_closure:
                closed = min(closed, top, -bottom)
        margin[p] = -np.inf if best == np.inf else best
        closure[p] = -np.inf if closed == np.inf else closed


@njit(**_JIT)
def _null_basis(A, p, N, P, work, order):
    """The null space of A[p] (N: n × (n − m), its columns free) and P = (A Aᵀ)⁻¹ A (m × n),
    by elimination of A[p] to [I | B] with column pivoting (N = [−B; I] in that column order).
    Returns False when A[p] has rank < m."""
    m, n = A.shape[1], A.shape[2]
    for r in range(m):
        for c in range(n):
            work[r, c] = A[p, r, c]
    for c in range(n):
        order[c] = c
    scale = 0.0
    for r in range(m):
        for c in range(n):
            scale = max(scale, abs(work[r, c]))
    for k in range(m):
        pc, best = k, -1.0
        for c in range(k, n):
            if abs(work[k, order[c]]) > best:
                pc, best = c, abs(work[k, order[c]])
        if best <= 1e-12 * scale:
            return False
        order[k], order[pc] = order[pc], order[k]
        pivot = work[k, order[k]]
        for c in range(n):
            work[k, c] /= pivot
        for r in range(m):
            if r != k:
                factor = work[r, order[k]]
                if factor != 0.0:
                    for c in range(n):
                        work[r, c] -= factor * work[k, c]
    for j in range(n - m):
        free = order[m + j]
        for c in range(n):
            N[c, j] = 0.0
        N[free, j] = 1.0
        for k in range(m):
            N[order[k], j] = -work[k, free]
    # P = (A Aᵀ)⁻¹ A by Gauss-Jordan on [A Aᵀ | A]
    gram = np.empty((m, m + n))
    for r in range(m):
        for s in range(m):
            v = 0.0
            for c in range(n):
                v += A[p, r, c] * A[p, s, c]
            gram[r, s] = v
        for c in range(n):
            gram[r, m + c] = A[p, r, c]
    for k in range(m):
        pivot_row, best = k, abs(gram[k, k])
        for r in range(k + 1, m):
            if abs(gram[r, k]) > best:
                pivot_row, best = r, abs(gram[r, k])
        if pivot_row != k:
            for c in range(m + n):
                gram[k, c], gram[pivot_row, c] = gram[pivot_row, c], gram[k, c]
        pivot = gram[k, k]
        for c in range(m + n):
            gram[k, c] /= pivot
        for r in range(m):
            if r != k:
                factor = gram[r, k]
                if factor != 0.0:
                    for c in range(m + n):
                        gram[r, c] -= factor * gram[k, c]
    for r in range(m):
        for c in range(n):
            P[r, c] = gram[r, m + c]
    return True


@njit(**_JIT)
def _minor_det(N, picked, k, minor):
    """det of N's rows ``picked`` (k × k): written out for k ≤ 3, else by elimination."""
    if k == 0:
        return 1.0
    if k == 1:
        return N[picked[0], 0]
    a, b = N[picked[0]], N[picked[1]]
    if k == 2:
        return a[0] * b[1] - a[1] * b[0]
    if k == 3:
        c = N[picked[2]]
        return (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
    for r in range(k):
        for j in range(k):
            minor[r, j] = N[picked[r], j]
    return _det(minor, k)


@njit(**_JIT)
def null_space_margins(A, complements, t_min, t_max, centres, half_widths, margin, closure, want_closure):
    """As :func:`hyperplane_margins`, each subset given by its complement C (the n − m + 1
    cables not in it, ``complements``' rows): y = Aᵀc vanishes on the subset and lies in A's
    row space, so y_C is the cofactor vector of N_C (N the null space, n − m columns) and
    c = P y with P = (A Aᵀ)⁻¹ A; the projections c·a_i are y_i, zero off C."""
    count, m, n = A.shape
    k = n - m
    t_mid, spread = 0.5 * (t_min + t_max), 0.5 * (t_max - t_min)  # per cable
    work = np.empty((m, n))
    order = np.empty(n, dtype=np.int64)
    N = np.empty((n, k))
    P = np.empty((m, n))
    minor = np.empty((max(k, 1), max(k, 1)))
    y = np.empty(k + 1)
    picked = np.empty(max(k, 1), dtype=np.int64)
    c = np.empty(m)
    column_norm = np.empty(n)
    for p in range(count):
        if not _null_basis(A, p, N, P, work, order):
            margin[p] = -np.inf
            closure[p] = -np.inf
            continue
        _column_norms_into(A, p, column_norm)
        best, closed = np.inf, np.inf
        for s_index in range(complements.shape[0]):
            rows = complements[s_index]
            scale, y_norm = 1.0, 0.0
            for j in range(k):
                s = 0.0
                for q in range(k + 1):
                    s += N[rows[q], j] * N[rows[q], j]
                scale *= math.sqrt(s)
            for q in range(k + 1):
                row = 0
                for q2 in range(k + 1):
                    if q2 != q:
                        picked[row] = rows[q2]
                        row += 1
                value = _minor_det(N, picked, k, minor)
                y[q] = -value if q % 2 else value
                y_norm += y[q] * y[q]
            if math.sqrt(y_norm) <= DEGENERATE_RTOL * scale:
                continue
            c_norm, centre_dot, box = 0.0, 0.0, 0.0
            for r in range(m):
                v = 0.0
                for q in range(k + 1):
                    v += P[r, rows[q]] * y[q]
                c[r] = v
                c_norm += v * v
            c_norm = math.sqrt(c_norm)
            if c_norm == 0.0:
                continue
            for r in range(m):
                centre_dot += c[r] * centres[p, r]
                box += abs(c[r]) * half_widths[r]
            mid, spread_sum, top, bottom = 0.0, 0.0, 0.0, 0.0
            for q in range(k + 1):
                s = y[q] / c_norm
                mid += s * t_mid[rows[q]]
                spread_sum += abs(s) * spread[rows[q]]
                if column_norm[rows[q]] > 0.0:
                    top = max(top, s / column_norm[rows[q]])
                    bottom = min(bottom, s / column_norm[rows[q]])
            centre_dot /= c_norm
            box /= c_norm
            best = min(best, mid + spread_sum - centre_dot - box, -mid + spread_sum + centre_dot - box)
            if want_closure:
                closed = min(closed, top, -bottom)
        margin[p] = -np.inf if best == np.inf else best
        closure[p] = -np.inf if closed == np.inf else closed
