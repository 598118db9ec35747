"""Tension allocation results and the monolithic QP baseline (one piqp problem, all cables).

Shared by every cable robot: given the map ``torque_matrix`` from cable tensions (N) to
generalised forces and the required generalised force ``tau``, find tensions minimising
Σ t² with ``torque_matrix @ t = tau`` and ``t_min <= t <= t_max``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import piqp


@dataclass(slots=True)
class AllocationResult:
    """Tensions (N) for one allocation; ``objective`` = Σ t² (N²).

    When ``status == "infeasible"``, ``failed_joint`` names the first joint (1-based, counted
    from the base; recursive method only) whose three cables could not meet the bounds and
    ``needed_range`` the (min, max) tension (N) that joint would have needed; the returned
    tensions still produce the requested torque but violate a bound. ``torque`` is the
    generalised force (N·m or N) the tensions were allocated for.
    """

    tension: np.ndarray
    status: str
    objective: float
    method: str
    failed_joint: int | None = None
    needed_range: tuple[float, float] | None = None
    torque: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def allocate_monolithic(
    torque_matrix: np.ndarray, tau: np.ndarray, t_min: float, t_max: float, tolerance: float = 1e-11
) -> AllocationResult:
    """min Σ t² s.t. torque_matrix·t = tau, t_min ≤ t ≤ t_max, as one dense piqp QP."""
    n_cables = torque_matrix.shape[1]
    solver = piqp.DenseSolver()
    solver.settings.eps_abs = tolerance
    solver.settings.eps_rel = tolerance
    solver.settings.max_iter = 500
    solver.setup(
        2.0 * np.eye(n_cables),
        np.zeros(n_cables),
        np.asfortranarray(torque_matrix),
        np.asarray(tau, dtype=float),
        None,
        None,
        None,
        np.full(n_cables, t_min),
        np.full(n_cables, t_max),
    )
    status = solver.solve()
    tension = np.array(solver.result.x)
    solved = status == piqp.PIQP_SOLVED
    return AllocationResult(
        tension=tension,
        status="ok" if solved else "infeasible",
        objective=float(tension @ tension),
        method="monolithic",
        torque=np.asarray(tau, dtype=float),
    )
