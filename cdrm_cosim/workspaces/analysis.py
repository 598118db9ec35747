"""Workspace criteria of any cable robot, over a table of poses (``docs/workspace.md``).

:func:`evaluate` takes a robot (the :class:`~cdrm_cosim.cable.protocol.CableRobot` of a
robot file) and poses (P × n_dof, the robot's units) and returns one array per column of
``workspace.csv``: each criterion's verdict and margin. The structure matrices of all poses
come from :meth:`~cdrm_cosim.cable.protocol.CableRobot.structure_matrices` (vectorised where
the family has it); the criteria are the compiled kernels of :mod:`cdrm_cosim.workspaces.kernels`.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from cdrm_cosim.errors import UsageError, bad_argument
from cdrm_cosim.workspaces import kernels

#: allocation methods that find tensions whenever any exist (the static margin decides as they do)
EXACT_METHODS = ("qp", "lp", "null_space")
CRITERIA = ("wrench-closure", "wrench-feasible", "static", "interference")
#: the columns each criterion adds to the table, with their units (``None``: a verdict;
#: ``force_unit``: the robot's, the Euclidean norm over wrench rows of those units)
COLUMNS = {
    "wrench-closure": {"wrench_closure": None, "closure_margin": "1"},
    "wrench-feasible": {"wrench_feasible": None, "capacity_margin": "force_unit"},
    "static": {"static": None, "static_margin": "force_unit", "allocation_code": "1"},
    "interference": {"interference_free": None, "cable_distance": "m", "platform_margin": "1"},
}


#: the default least cable-cable distance of the interference test (m)
CLEARANCE = 1e-3


@dataclass(frozen=True)
class WrenchSet:
    """The wrench-feasible test's box: the gravity force G(q) (with ``payload`` kg, as the
    robot's inverse dynamics at rest) ± ``force`` on every force row (unit N) and ± ``moment``
    on every moment or torque row (unit N.m)."""

    force: float = 0.0
    moment: float = 0.0
    payload: float = 0.0

    def half_widths(self, robot) -> np.ndarray:
        units = robot.force_unit.split(",")
        units = units * robot.n_wrench if len(units) == 1 else units
        return np.array([self.force if unit == "N" else self.moment for unit in units], dtype=float)


def criteria_of(names: str | list[str] | tuple[str, ...]) -> tuple[str, ...]:
    """The criteria asked for (``all`` is every one); an unknown name is a UsageError."""
    names = [names] if isinstance(names, str) else list(names)
    if "all" in names:
        return CRITERIA
    unknown = [n for n in names if n not in CRITERIA]
    if unknown or not names:
        raise bad_argument("criterion", f"unknown {', '.join(map(repr, unknown)) or 'empty'} "
                           f"(use {' | '.join(CRITERIA)} | all)")
    return tuple(n for n in CRITERIA if n in names)


def subsets(n_wrench: int, n_cables: int) -> np.ndarray:
    """Every (n_wrench − 1)-subset of the cables, as rows of indices (the facet candidates)."""
    return np.array(list(combinations(range(n_cables), n_wrench - 1)), dtype=np.int64).reshape(-1, n_wrench - 1)


def complements(n_wrench: int, n_cables: int) -> np.ndarray:
    """The cables not in each of :func:`subsets`' rows, in the same order."""
    return np.array([[i for i in range(n_cables) if i not in subset] for subset in subsets(n_wrench, n_cables)],
                    dtype=np.int64).reshape(-1, n_cables - n_wrench + 1)


def capacity_margins(robot, A: np.ndarray, centres: np.ndarray, half_widths: np.ndarray,
                     closure: bool = False, kernel=kernels.null_space_margins) -> tuple[np.ndarray, np.ndarray]:
    """(capacity margin, closure margin) of every pose by hyperplane shifting (the closure
    margin only when ``closure``; else zeros): by default each candidate normal from A's null
    space (:func:`~cdrm_cosim.workspaces.kernels.null_space_margins`); ``kernel=kernels.hyperplane_margins``
    computes it from the subset's columns (the measured alternative, ``bench workspace``)."""
    if robot.n_cables < robot.n_wrench:
        raise UsageError(f"robot {robot.name!r}: {robot.n_cables} cables for {robot.n_wrench} wrench rows span no "
                         "open set of wrenches: no capacity margin (wrench-feasible, static)")
    return bounded_margins(A, centres, half_widths, *robot.tension_bounds(), closure, kernel)


def bounded_margins(A: np.ndarray, centres: np.ndarray, half_widths: np.ndarray, t_min: np.ndarray,
                    t_max: np.ndarray, closure: bool = False,
                    kernel=kernels.null_space_margins) -> tuple[np.ndarray, np.ndarray]:
    """:func:`capacity_margins` of structure matrices ``A`` (P × m × n) with the tension bounds
    ``t_min``, ``t_max`` (n each, N)."""
    count, m, n = A.shape
    margin, closed = np.empty(count), np.zeros(count)
    rows = (subsets if kernel is kernels.hyperplane_margins else complements)(m, n)
    kernel(np.ascontiguousarray(A), rows, np.ascontiguousarray(t_min, dtype=float),
           np.ascontiguousarray(t_max, dtype=float), np.ascontiguousarray(centres, dtype=float),
           np.ascontiguousarray(half_widths, dtype=float), margin, closed, closure)
    return margin, closed


def wrench_closure(robot, A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(verdict, closure margin) of every pose: the closed-form null vector for n = m + 1,
    hyperplane shifting otherwise."""
    if robot.n_cables == robot.n_wrench + 1:
        verdict, margin = np.empty(A.shape[0], dtype=np.bool_), np.empty(A.shape[0])
        kernels.null_vector_closure(np.ascontiguousarray(A), verdict, margin)
        return verdict, margin
    if robot.n_cables <= robot.n_wrench:
        return np.zeros(A.shape[0], dtype=bool), np.full(A.shape[0], -np.inf)
    _margin, closed = capacity_margins(robot, A, np.zeros((A.shape[0], robot.n_wrench)), np.zeros(robot.n_wrench),
                                       closure=True)
    return closed > 0.0, closed


def allocations(robot, poses: np.ndarray, G: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The robot's default allocation of its gravity force at every pose, for a family
    method that is not one of :data:`EXACT_METHODS`: (its code, 0 when it holds it within the
    bounds, else the allocation step's failure code — the CDRM's recursive allocation: the
    first universal joint, tip to base, that it cannot hold; the tensions it chose, P × n)."""
    step = robot.allocation_step(robot.allocation_methods[0])
    tensions, zeros = np.empty((len(poses), robot.n_cables)), np.zeros(robot.n_dof)
    codes = np.array([step(np.ascontiguousarray(q), zeros, np.ascontiguousarray(g), False, tension)
                      for q, g, tension in zip(poses, G, tensions)], dtype=np.int64)
    return codes, tensions


def part_margins(robot, A: np.ndarray, G: np.ndarray, tensions: np.ndarray) -> dict[str, np.ndarray]:
    """The static margin of each part of an allocation that solves parts in turn
    (:meth:`~cdrm_cosim.cable.protocol.CableRobot.allocation_parts`): part k's rows of G(q), less
    what the cables of the parts solved before it give with the tensions the allocation chose,
    against what part k's own cables can give within their bounds. ``{"part_margin[k]": …}``
    by label k; none for an allocation of the whole force at once."""
    parts = robot.allocation_parts(robot.allocation_methods[0])
    if not parts:
        return {}
    t_min, t_max = robot.tension_bounds()
    out, solved = {}, []
    for label, rows, cables in parts:
        residual = G[:, rows] - np.einsum("prc,pc->pr", A[:, rows][:, :, solved], tensions[:, solved])
        out[label] = bounded_margins(A[:, rows][:, :, cables], residual, np.zeros(len(rows)), t_min[cables],
                                     t_max[cables])[0]
        solved = solved + list(cables)
    return {f"part_margin[{label}]": out[label] for label in sorted(out)}


def segment_distances(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """The smallest distance between any two of each pose's cable segments (``starts`` and
    ``ends``: P × n × 3, m)."""
    count, n, _ = starts.shape
    best = np.full(count, np.inf)
    for i, j in combinations(range(n), 2):
        d = _segment_distance(starts[:, i], ends[:, i], starts[:, j], ends[:, j])
        best = np.minimum(best, d)
    return best


#: points closer than this (relative to the platform's size) to a facet's plane lie on it
_ON_FACET = 1e-9


def platform_facets(starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool] | None:
    """The platform as the convex hull of the cables' attachments at one pose (``ends``,
    n × 3; ``starts`` the exits): (its facets as vertex indices, F × 3 — a triangle, or a
    polygon's edge a b with c a third point of its plane; a flat plate's two faces as −1 —,
    which facets hold each cable's attachment, n × F bool, whether it is a solid). None for a
    platform with no extent (one point or a line: a point-mass platform). A platform whose
    attachments lie in one plane is a polygon: in the plane of the whole robot (a planar
    robot) its edges, else (a flat plate in space) its edges and its two faces."""
    from scipy.spatial import ConvexHull

    centre = ends.mean(axis=0)
    size = float(np.abs(ends - centre).max())
    if not size > 0.0:
        return None
    _u, values, basis = np.linalg.svd(ends - centre)
    rank = int((values > _ON_FACET * size * len(ends)).sum())
    if rank < 2:
        return None
    if rank == 3:
        facets = ConvexHull(ends).simplices
    else:
        edges = ConvexHull((ends - centre) @ basis[:2].T).simplices
        first = ends[edges[0, 0]]
        third = int(np.argmax(np.linalg.norm(np.cross(ends[edges[0, 1]] - first, ends - first), axis=1)))
        facets = np.array([[a, b, third] for a, b in edges])
    normals = _facet_normals(ends[None], facets, rank == 3)[0]
    holds = np.abs(np.einsum("fk,nfk->nf", normals, ends[:, None, :] - ends[facets[:, 0]][None])) < _ON_FACET * size
    # (a pulley with no tangent leaves a NaN start: the other exits decide)
    in_the_robot_s_plane = float(np.nanmax(np.abs((starts - centre) @ basis[2]))) <= _ON_FACET * size * len(ends)
    if rank == 2 and not in_the_robot_s_plane:  # a flat plate in space: its two faces hold every attachment
        holds = np.concatenate([holds, np.ones((len(ends), 2), dtype=bool)], axis=1)
        facets = np.concatenate([facets, np.full((2, 3), -1)])
    return facets, holds, rank == 3


def _facet_normals(ends: np.ndarray, facets: np.ndarray, solid: bool) -> np.ndarray:
    """Unit outward normals of the facets at every pose (P × F × 3) from the attachments
    ``ends`` (P × n × 3): a triangle's (``solid``), or a polygon edge's in its plane; ±the
    plane's normal for a flat plate's two faces (the facets −1)."""
    edges = facets[facets[:, 0] >= 0]
    a, b, c = ends[:, edges[:, 0]], ends[:, edges[:, 1]], ends[:, edges[:, 2]]
    plane = np.cross(b - a, c - a)
    normal = plane if solid else np.cross(b - a, plane[:, :1])  # (a polygon: its plane from the first edge)
    outward = np.sign(np.einsum("pfk,pfk->pf", normal, a - ends.mean(axis=1)[:, None, :]))
    normal = normal * (outward / np.linalg.norm(normal, axis=2))[..., None]
    if len(facets) > len(edges):
        face = plane[:, 0] / np.linalg.norm(plane[:, 0], axis=1, keepdims=True)
        normal = np.concatenate([normal, face[:, None, :], -face[:, None, :]], axis=1)
    return normal


def platform_margins(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Per pose, how clear of the platform every cable leaves it: for cable i the largest
    n_f·d_i over the facets f holding its attachment (n_f their outward normals, d_i the unit
    direction from the attachment to its exit), the least over the cables (dimensionless, a
    cosine). ≥ 0: no cable runs into the platform (the convex hull of its attachments; a
    convex body's span from a boundary point enters it iff it starts inside the hull's
    tangent cone there); < 0: one does; −1 for a cable attached inside the hull; +inf for a
    platform with no extent (the facets from the first pose: a rigid motion keeps them)."""
    found = platform_facets(starts[0], ends[0])
    if found is None:
        return np.full(len(ends), np.inf)
    facets, holds, solid = found
    normals = _facet_normals(ends, facets, solid)
    direction = starts - ends
    direction /= np.linalg.norm(direction, axis=2, keepdims=True)
    along = np.where(holds[None], np.einsum("pfk,pnk->pnf", normals, direction), -np.inf)
    return np.maximum(along.max(axis=2), -1.0).min(axis=1)


def _segment_distance(p1, q1, p2, q2) -> np.ndarray:
    """Closest distance of segments p1q1 and p2q2, one per row (Ericson, Real-Time Collision
    Detection, 5.1.9), vectorised."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e = np.einsum("ij,ij->i", d1, d1), np.einsum("ij,ij->i", d2, d2)
    b, c, f = np.einsum("ij,ij->i", d1, d2), np.einsum("ij,ij->i", d1, r), np.einsum("ij,ij->i", d2, r)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-15 * a * e, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = (b * s + f) / e
        s = np.where(t < 0.0, np.clip(-c / a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a, 0.0, 1.0), s))
        t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm((p1 + d1 * s[:, None]) - (p2 + d2 * t[:, None]), axis=1)


def evaluate(robot, poses: np.ndarray, criteria: tuple[str, ...] = CRITERIA, wrench_set: WrenchSet = WrenchSet(),
             clearance: float = CLEARANCE) -> dict[str, np.ndarray]:
    """Every asked criterion's columns (see :data:`COLUMNS`) at ``poses`` (P × n_dof)."""
    poses = np.ascontiguousarray(poses, dtype=float).reshape(-1, robot.n_dof)
    A = robot.structure_matrices(poses)
    out: dict[str, np.ndarray] = {}
    if "wrench-closure" in criteria:
        out["wrench_closure"], out["closure_margin"] = wrench_closure(robot, A)
    if "wrench-feasible" in criteria or "static" in criteria:
        G = robot.gravity_forces(poses, wrench_set.payload)
        if "wrench-feasible" in criteria:
            margin, _ = capacity_margins(robot, A, G, wrench_set.half_widths(robot))
            out["wrench_feasible"], out["capacity_margin"] = margin >= 0.0, margin
        if "static" in criteria:
            margin, _ = capacity_margins(robot, A, G, np.zeros(robot.n_wrench))
            out["static"], out["static_margin"] = margin >= 0.0, margin
            if robot.allocation_methods[0] not in EXACT_METHODS:
                out["allocation_code"], tensions = allocations(robot, poses, G)
                out.update(part_margins(robot, A, G, tensions))
    if "interference" in criteria:
        starts, ends = robot.cable_segments(poses)
        distance, platform = segment_distances(starts, ends), platform_margins(starts, ends)
        out["interference_free"] = (distance > clearance) & (platform >= 0.0)
        out["cable_distance"], out["platform_margin"] = distance, platform
    return out
