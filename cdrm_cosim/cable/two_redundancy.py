"""Closed-form least-total-tension allocation for a robot with two more cables than
degrees of freedom (the 8-cable spatial robots: CoGiRo, IPAnema 1, CAROCA;
``docs/cable_layer.md``, "Two redundant cables").

A·t = f with A (n × n+2) of full rank has a two-parameter family of solutions. Gauss–Jordan
elimination with complete pivoting writes it as t_B = f' − B λ for n basic cables and λ = the
tensions of the two free cables, so every bound t_min,i ≤ t_i ≤ t_max,i is a half-plane in
the plane of λ and the feasible tensions form a convex polygon there (Mikelsons, Bruckmann,
Hiller and Schramm, "A real-time capable force calculation algorithm for redundant
tendon-based parallel manipulators", ICRA 2008, compute the same polygon). The linear cost
Σt = Σf' + gᵀλ, g_k = 1 − Σ_i B_ik, is least at one of the polygon's vertices: each vertex
is where two bound lines of different cables cross, so the kernel solves every such 2 × 2
system (at most 2c(2c − 2)/2 of them, 112 for 8 cables), keeps the crossings that satisfy all
bounds (to 1e-10 of the largest bound or right-hand side) and returns the cheapest, with the
two cables that define it set exactly to their bounds. This is the optimum of the linear
programme the ``"lp"`` method solves with DAQP, reached without iterations in about a
microsecond (the benchmark in ``docs/cable_layer.md``).

When no crossing is feasible the step is infeasible: the kernel returns the crossing whose
worst bound violation is least (the force is still produced exactly) and 1. A rank-deficient
A (a pivot below 1e-12 of its largest entry) is infeasible too, with the tensions at t_min.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from cdrm_cosim.cable.elimination import eliminate

_JIT = dict(cache=True, fastmath=False, error_model="numpy")

#: a crossing is feasible when no bound is violated by more than this share of the problem's scale
FEASIBILITY = 1e-10

@njit(**_JIT)
def _crossing(lines, p, q):
    """λ where bound lines p and q cross (NaN when they are parallel or one is at infinity)."""
    det = lines[p, 0] * lines[q, 1] - lines[p, 1] * lines[q, 0]
    if det == 0.0 or not (np.isfinite(lines[p, 2]) and np.isfinite(lines[q, 2])):
        return np.nan, np.nan
    return ((lines[p, 2] * lines[q, 1] - lines[p, 1] * lines[q, 2]) / det,
            (lines[p, 0] * lines[q, 2] - lines[p, 2] * lines[q, 0]) / det)


@njit(**_JIT)
def _violates(lines, l0, l1, tolerance):
    """Whether λ breaks a bound by more than ``tolerance`` (stopping at the first one)."""
    for k in range(lines.shape[0]):
        if lines[k, 0] * l0 + lines[k, 1] * l1 - lines[k, 2] > tolerance:
            return True
    return False


@njit(**_JIT)
def _best_crossing(lines, cable, cost0, cost1, tolerance, feasible):
    """Over the crossings of two cables' bound lines: with ``feasible`` the one within every
    bound (to ``tolerance``) of least cost g·λ (a crossing no cheaper than the best so far is
    not checked), else the one whose worst bound violation is least (an infeasible step's
    answer). (λ_0, λ_1, p, q), p = −1 when there is none."""
    m = lines.shape[0]
    best, best0, best1, best_p, best_q = np.inf, 0.0, 0.0, -1, -1
    for p in range(m):
        for q in range(p + 1, m):
            if cable[q] == cable[p]:
                continue
            l0, l1 = _crossing(lines, p, q)
            if feasible:
                score = cost0 * l0 + cost1 * l1
                if not score < best or _violates(lines, l0, l1, tolerance):  # not cheaper (or NaN), or outside
                    continue
            else:
                if np.isnan(l0):
                    continue
                score = -np.inf
                for k in range(m):
                    score = max(score, lines[k, 0] * l0 + lines[k, 1] * l1 - lines[k, 2])
                if not score < best:
                    continue
            best, best0, best1, best_p, best_q = score, l0, l1, p, q
    return best0, best1, best_p, best_q


@njit(**_JIT)
def allocate_two_redundancy_into(structure, force, t_min, t_max, tension):
    """min Σt s.t. A·t = f, ``t_min[i]`` ≤ t_i ≤ ``t_max[i]`` (N) into ``tension`` for A
    (n × n+2); returns 0 when feasible, else 1 (see the module docstring)."""
    n, c = structure.shape
    reduced = np.empty((n, c + 1))
    basis = np.empty((n, 3))  # t_order[r] = basis[r, 2] + basis[r, 0] λ_0 + basis[r, 1] λ_1
    order = np.empty(c, dtype=np.int64)
    if not eliminate(structure, force, reduced, basis, order):
        for i in range(c):
            tension[i] = t_min[i]
        return 1
    # every bound as a half-plane a·λ ≤ b: rows (a_0, a_1, b), cable, which bound (0 min, 1 max)
    m = 2 * c
    lines = np.empty((m, 3))
    cable = np.empty(m, dtype=np.int64)
    scale = 0.0
    for r in range(c):
        if r < n:
            p0, p1, p = basis[r, 0], basis[r, 1], basis[r, 2]  # t = p + p0 λ_0 + p1 λ_1
        else:
            p0, p1, p = (1.0, 0.0, 0.0) if r == n else (0.0, 1.0, 0.0)
        i = order[r]
        lines[2 * r, 0], lines[2 * r, 1], lines[2 * r, 2] = -p0, -p1, p - t_min[i]  # t ≥ t_min
        lines[2 * r + 1, 0], lines[2 * r + 1, 1], lines[2 * r + 1, 2] = p0, p1, t_max[i] - p  # t ≤ t_max
        cable[2 * r] = cable[2 * r + 1] = r
        scale = max(scale, abs(p), abs(t_min[i]), abs(t_max[i]) if np.isfinite(t_max[i]) else 0.0)
    tolerance = FEASIBILITY * max(scale, 1.0)
    cost0, cost1 = 1.0, 1.0  # g = 1 − Σ B_i = 1 + Σ basis[:, k]
    for r in range(n):
        cost0 += basis[r, 0]
        cost1 += basis[r, 1]
    best0, best1, best_p, best_q = _best_crossing(lines, cable, cost0, cost1, tolerance, True)
    feasible = best_p >= 0
    if not feasible:
        best0, best1, best_p, best_q = _best_crossing(lines, cable, cost0, cost1, tolerance, False)
    for r in range(c):
        if r < n:
            tension[order[r]] = basis[r, 2] + basis[r, 0] * best0 + basis[r, 1] * best1
        else:
            tension[order[r]] = best0 if r == n else best1
    if best_p < 0:
        return 1
    for line in (best_p, best_q):  # the vertex's two cables exactly on their bounds
        i = order[cable[line]]
        tension[i] = t_min[i] if line % 2 == 0 else t_max[i]
    return 0 if feasible else 1
