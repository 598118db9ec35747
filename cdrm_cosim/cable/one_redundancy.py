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
def _det3(m):
    return (m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]) - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
            + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]))


@njit(cache=True, fastmath=False, error_model="numpy")
def solve3(m, v, out):
    """out = m⁻¹ v for a 3 × 3 m (adjugate over determinant)."""
    c00 = m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]
    c01 = m[1, 2] * m[2, 0] - m[1, 0] * m[2, 2]
    c02 = m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]
    det = m[0, 0] * c00 + m[0, 1] * c01 + m[0, 2] * c02
    c10 = m[0, 2] * m[2, 1] - m[0, 1] * m[2, 2]
    c11 = m[0, 0] * m[2, 2] - m[0, 2] * m[2, 0]
    c12 = m[0, 1] * m[2, 0] - m[0, 0] * m[2, 1]
    c20 = m[0, 1] * m[1, 2] - m[0, 2] * m[1, 1]
    c21 = m[0, 2] * m[1, 0] - m[0, 0] * m[1, 2]
    c22 = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    out[0] = (c00 * v[0] + c10 * v[1] + c20 * v[2]) / det
    out[1] = (c01 * v[0] + c11 * v[1] + c21 * v[2]) / det
    out[2] = (c02 * v[0] + c12 * v[1] + c22 * v[2]) / det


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
    [``t_min[i]``, ``t_max[i]``] (N); returns 0 when feasible, else 1."""
    n, c = structure.shape
    null = np.empty(c)
    minor = np.empty((n, n))
    for j in range(c):
        k = 0
        for col in range(c):
            if col != j:
                minor[:, k] = structure[:, col]
                k += 1
        det = _det3(minor) if n == 3 else np.linalg.det(minor)
        null[j] = -det if j % 2 else det
    null /= np.sqrt(np.sum(null * null))
    normal = np.empty((n, n))
    for r in range(n):
        for k in range(n):
            value = 0.0
            for i in range(c):
                value += structure[r, i] * structure[k, i]
            normal[r, k] = value
    weights = np.empty(n)
    if n == 3:
        solve3(normal, force, weights)
    else:
        weights[:] = np.linalg.solve(normal, force)
    t0 = np.empty(c)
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
        internal[i] = alpha * null[i]
        tension[i] = t0[i] + internal[i]
    return failed
