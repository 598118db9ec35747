"""Capacity margins computed independently of the workspace kernels, for the tests: the
signed distance of a wrench box (centre ± half) to the boundary of the available wrench set
{A t : low_i ≤ t_i ≤ high_i} (bounds one number or one per cable; negative outside)."""

from __future__ import annotations

from itertools import combinations, product

import numpy as np
from scipy.linalg import null_space
from scipy.optimize import linprog
from scipy.spatial import ConvexHull


def _per_cable(A: np.ndarray, low, high) -> tuple[np.ndarray, np.ndarray]:
    n = A.shape[1]
    return np.broadcast_to(np.asarray(low, float), n), np.broadcast_to(np.asarray(high, float), n)


def lp_margin(A: np.ndarray, centre: np.ndarray, half: np.ndarray, low, high) -> float:
    """min over ±c of support_W(c) − support_box(c), c the unit normal of every m − 1 columns
    (by the SVD), support_W by linprog (HiGHS)."""
    low, high = _per_cable(A, low, high)
    m, n = A.shape
    best = np.inf
    for subset in combinations(range(n), m - 1):
        basis = null_space(A[:, subset].T)
        if basis.shape[1] != 1:
            continue
        for c in (basis[:, 0], -basis[:, 0]):
            res = linprog(-(c @ A), bounds=list(zip(low, high)), method="highs")
            best = min(best, -res.fun - (c @ centre + np.abs(c) @ half))
    return best


def hull_margin(A: np.ndarray, centre: np.ndarray, half: np.ndarray, low, high) -> float:
    """The same from scipy's convex hull of the set's corners (A t at every corner of the
    tension box): min over the hull's facets of offset − the box's support."""
    low, high = _per_cable(A, low, high)
    corners = np.array(list(product(*zip(low, high)))) @ A.T
    hull = ConvexHull(corners)
    normals, offsets = hull.equations[:, :-1], -hull.equations[:, -1]
    return float(np.min(offsets - normals @ centre - np.abs(normals) @ half))
