"""Closed-form tension allocation for a robot with one more cable than degrees of freedom
(the KNTU planar robot: 4 cables, 3 DOF; ``docs/cable_layer.md``).

A·t = f with A (n × n+1) of full rank has the solutions t = t̄ + α n: t̄ = Aᵀ(AAᵀ)⁻¹f the
minimum-norm one, n the unit null vector (its entries the signed n × n minors of A). Since
t̄ ⊥ n, Σt² = |t̄|² + α², so the optimum within t_min,i ≤ t_i ≤ t_max,i is the α of the feasible
interval nearest 0, and the internal force is Q = α n (A·Q = 0). When no α is feasible, α
minimises the worst bound violation (the force is still produced exactly) and the step is
reported infeasible. The kernel takes the bounds per cable (arrays of n + 1; a robot with one
pair for all passes them through :func:`~cdrm_cosim.cable.bounds.per_cable`).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, fastmath=False, error_model="numpy")
def _det3_columns(m, a, b, c):
    """The determinant of the 3 × 3 matrix of ``m``'s columns ``a``, ``b``, ``c`` (in that
    order), by cofactors along its first row."""
    return (m[0, a] * (m[1, b] * m[2, c] - m[1, c] * m[2, b]) - m[0, b] * (m[1, a] * m[2, c] - m[1, c] * m[2, a])
            + m[0, c] * (m[1, a] * m[2, b] - m[1, b] * m[2, a]))


@njit(cache=True, fastmath=False, error_model="numpy")
def solve3_scalars(m00, m01, m02, m10, m11, m12, m20, m21, m22, v0, v1, v2):
    """m⁻¹ v for the 3 × 3 m given by its entries (adjugate over determinant), as a tuple: the
    per-tick kernels solve their 3 × 3 systems without allocating arrays."""
    c00 = m11 * m22 - m12 * m21
    c01 = m12 * m20 - m10 * m22
    c02 = m10 * m21 - m11 * m20
    det = m00 * c00 + m01 * c01 + m02 * c02
    c10 = m02 * m21 - m01 * m22
    c11 = m00 * m22 - m02 * m20
    c12 = m01 * m20 - m00 * m21
    c20 = m01 * m12 - m02 * m11
    c21 = m02 * m10 - m00 * m12
    c22 = m00 * m11 - m01 * m10
    return ((c00 * v0 + c10 * v1 + c20 * v2) / det, (c01 * v0 + c11 * v1 + c21 * v2) / det,
            (c02 * v0 + c12 * v1 + c22 * v2) / det)


@njit(cache=True, fastmath=False, error_model="numpy")
def gram_entry(m, r, k):
    """(m mᵀ)[r, k], summed over m's columns in order."""
    value = 0.0
    for i in range(m.shape[1]):
        value += m[r, i] * m[k, i]
    return value


@njit(cache=True, fastmath=False, error_model="numpy")
def _worst_violation(t0, null, alpha, t_min, t_max):
    worst = -np.inf
    for i in range(t0.shape[0]):
        value = t0[i] + alpha * null[i]
        worst = max(worst, t_min[i] - value, value - t_max[i])
    return worst


@njit(cache=True, fastmath=False, error_model="numpy")
def allocate_one_redundancy_into(structure, force, t_min, t_max, tension, internal):
    """t and Q = α n into ``tension`` and ``internal`` (N), each cable within its own
    [``t_min[i]``, ``t_max[i]``] (N); returns 0 when feasible, else 1. The two output arrays
    hold the work on the way (``internal`` the unit null vector n, ``tension`` t̄); for 3 rows
    (the per-tick planar case) nothing is allocated, the n × n minors and solve of other sizes
    allocate theirs."""
    n, c = structure.shape
    null, t0 = internal, tension
    if n == 3:
        for j in range(c):
            a, b, d = (1, 2, 3) if j == 0 else (0, 2, 3) if j == 1 else (0, 1, 3) if j == 2 else (0, 1, 2)
            det = _det3_columns(structure, a, b, d)
            null[j] = -det if j % 2 else det
    else:
        minor = np.empty((n, n))
        for j in range(c):
            k = 0
            for col in range(c):
                if col != j:
                    minor[:, k] = structure[:, col]
                    k += 1
            det = np.linalg.det(minor)
            null[j] = -det if j % 2 else det
    norm = 0.0
    for j in range(c):
        norm += null[j] * null[j]
    norm = np.sqrt(norm)
    for j in range(c):
        null[j] /= norm
    if n == 3:
        w0, w1, w2 = solve3_scalars(gram_entry(structure, 0, 0), gram_entry(structure, 0, 1), gram_entry(structure, 0, 2),
                                    gram_entry(structure, 1, 0), gram_entry(structure, 1, 1), gram_entry(structure, 1, 2),
                                    gram_entry(structure, 2, 0), gram_entry(structure, 2, 1), gram_entry(structure, 2, 2),
                                    force[0], force[1], force[2])
        for i in range(c):
            t0[i] = 0.0 + structure[0, i] * w0 + structure[1, i] * w1 + structure[2, i] * w2
    else:
        normal = np.empty((n, n))
        for r in range(n):
            for k in range(n):
                normal[r, k] = gram_entry(structure, r, k)
        weights = np.linalg.solve(normal, force)
        for i in range(c):
            value = 0.0
            for r in range(n):
                value += structure[r, i] * weights[r]
            t0[i] = value
    low, high = -np.inf, np.inf
    for i in range(c):
        if null[i] > 0.0:
            low = max(low, (t_min[i] - t0[i]) / null[i])
            high = min(high, (t_max[i] - t0[i]) / null[i])
        elif null[i] < 0.0:
            low = max(low, (t_max[i] - t0[i]) / null[i])
            high = min(high, (t_min[i] - t0[i]) / null[i])
        elif t0[i] < t_min[i] or t0[i] > t_max[i]:
            low, high = np.inf, -np.inf
    failed = 0
    if low <= high:
        alpha = min(max(0.0, low), high)
    else:  # the α where two bound lines of opposite slope cross with the least worst violation
        failed = 1
        alpha, best = 0.0, np.inf
        for i in range(c):
            for j in range(c):
                for bound_i in (t_min[i], t_max[i]):
                    for bound_j in (t_min[j], t_max[j]):
                        slope = null[i] + null[j]
                        if null[i] == 0.0 or null[j] == 0.0 or slope == 0.0:
                            continue
                        # t_i(α) − bound_i = −(t_j(α) − bound_j): violations of equal size
                        candidate = (bound_i + bound_j - t0[i] - t0[j]) / slope
                        worst = _worst_violation(t0, null, candidate, t_min, t_max)
                        if worst < best:
                            alpha, best = candidate, worst
    for i in range(c):
        internal[i] = alpha * null[i]  # (in place: null is internal, t̄ is tension)
        tension[i] = t0[i] + internal[i]
    return failed
