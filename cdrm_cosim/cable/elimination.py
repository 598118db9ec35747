"""Gauss–Jordan elimination of A·t = f with complete pivoting for the closed-form tension
allocations (``docs/cable_layer.md``): the n basic tensions as affine functions of the
r = c − n free ones, t_B = f' − B λ. With no redundant cable (r = 0, a square A: NIST
RoboCrane's 6 cables for 6 DOF) that is the only solution, the ``direct`` method
(:func:`allocate_determined_into`); with two, the polygon of
:mod:`~cdrm_cosim.cable.two_redundancy`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_JIT = dict(cache=True, fastmath=False, error_model="numpy")

#: a pivot below this share of A's largest entry makes A rank-deficient
RANK = 1e-12


@njit(**_JIT)
def eliminate(structure, force, reduced, basis, order):
    """Gauss–Jordan elimination with complete pivoting of [A | f] (n × c, n) into ``reduced``
    (n × c+1): afterwards column ``order[i]`` (i < n) is the unit vector e_i and ``order[n:]``
    are the r = c − n free cables; ``basis`` (n × r+1) receives, per basic cable ``order[i]``,
    the coefficients of t_order[i] = basis[i, r] + Σ_k basis[i, k] λ_k (λ_k = t_order[n+k]).
    Returns False for a rank-deficient A (a pivot below :data:`RANK` of its largest entry)."""
    n, c = structure.shape
    largest = 0.0
    for r in range(n):
        for k in range(c):
            reduced[r, k] = structure[r, k]
            largest = max(largest, abs(structure[r, k]))
        reduced[r, c] = force[r]
    for k in range(c):
        order[k] = k
    for r in range(n):
        pivot_row, pivot_column, pivot = r, r, -1.0
        for i in range(r, n):
            for k in range(r, c):
                value = abs(reduced[i, order[k]])
                if value > pivot:
                    pivot_row, pivot_column, pivot = i, k, value
        if not pivot > RANK * largest:
            return False
        if pivot_row != r:
            for k in range(c + 1):
                reduced[r, k], reduced[pivot_row, k] = reduced[pivot_row, k], reduced[r, k]
        order[r], order[pivot_column] = order[pivot_column], order[r]
        column = order[r]
        scale = reduced[r, column]
        for k in range(c + 1):
            reduced[r, k] /= scale
        for i in range(n):
            if i != r:
                factor = reduced[i, column]
                if factor != 0.0:
                    for k in range(c + 1):
                        reduced[i, k] -= factor * reduced[r, k]
    free = c - n
    for r in range(n):
        for k in range(free):
            basis[r, k] = -reduced[r, order[n + k]]
        basis[r, free] = reduced[r, c]
    return True


@njit(**_JIT)
def allocate_determined_into(structure, force, t_min, t_max, tension):
    """t = A⁻¹ f (N) into ``tension`` for a square A of full rank, the only tensions that
    produce f; returns 0 when each is within [``t_min[i]``, ``t_max[i]``], else 1 (the
    tensions are still A⁻¹ f; a rank-deficient A: 1, the tensions at t_min)."""
    n, c = structure.shape
    reduced = np.empty((n, c + 1))
    basis = np.empty((n, 1))
    order = np.empty(c, dtype=np.int64)
    if not eliminate(structure, force, reduced, basis, order):
        for i in range(c):
            tension[i] = t_min[i]
        return 1
    failed = 0
    for r in range(n):
        i = order[r]
        tension[i] = basis[r, 0]
        if not t_min[i] <= tension[i] <= t_max[i]:
            failed = 1
    return failed
