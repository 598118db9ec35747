"""Tension allocation shared by every cable robot (``docs/cable_layer.md``).

Given the structure matrix A (generalised force per unit tension, n_dof × n_cables) and the
required generalised force w, find tensions t with A·t = w and t_min ≤ t ≤ t_max (each bound
one value for every cable or one per cable, :func:`~cdrm_cosim.cable.bounds.per_cable`):

- ``"qp"``: min Σ t² (the minimum-norm distribution), one dense piqp QP;
- ``"lp"``: min Σ t (the least total tension), DAQP (:mod:`~cdrm_cosim.cable.warm_lp`; a block's
  per-step allocation keeps one warm-started workspace; chosen against HiGHS, piqp and highspy
  by :mod:`~cdrm_cosim.families.lcdr.bench_tensions`).

A family may add methods of its own (the CDRM's recursive per-joint allocation). An
infeasible problem is never silent: the result's ``status`` is ``"infeasible"`` and the
tensions are the solver's best attempt.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import piqp

from cdrm_cosim.cable.bounds import per_cable
from cdrm_cosim.cable.one_redundancy import allocate_one_redundancy_into
from cdrm_cosim.cable.warm_lp import OPTIMAL, WarmTensionLP


@dataclass(slots=True)
class AllocationResult:
    """Tensions (N) for one allocation; ``objective`` is the method's (Σ t² in N² for the QPs,
    Σ t in N for the LP).

    When ``status == "infeasible"``, the tensions still aim at the requested force but may
    violate a bound; per-joint methods also name the first ``failed_joint`` (1-based, from
    the base) and the (min, max) tension it would have needed (``needed_range``). ``torque``
    is the generalised force (N·m or N) the tensions were allocated for.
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


def allocate_qp(structure: np.ndarray, force: np.ndarray, t_min, t_max,
                tolerance: float = 1e-11) -> AllocationResult:
    """min Σ t² s.t. structure·t = force, t_min ≤ t ≤ t_max (scalars or per cable), as one dense piqp QP."""
    n_cables = structure.shape[1]
    solver = piqp.DenseSolver()
    solver.settings.eps_abs = tolerance
    solver.settings.eps_rel = tolerance
    solver.settings.max_iter = 500
    solver.setup(
        2.0 * np.eye(n_cables),
        np.zeros(n_cables),
        np.asfortranarray(structure),
        np.asarray(force, dtype=float),
        None,
        None,
        None,
        per_cable(t_min, n_cables),
        per_cable(t_max, n_cables),
    )
    status = solver.solve()
    tension = np.array(solver.result.x)
    return AllocationResult(
        tension=tension,
        status="ok" if status == piqp.PIQP_SOLVED else "infeasible",
        objective=float(tension @ tension),
        method="qp",
        torque=np.asarray(force, dtype=float),
    )


def allocate_lp(structure: np.ndarray, force: np.ndarray, t_min, t_max) -> AllocationResult:
    """min Σ t s.t. structure·t = force, t_min ≤ t ≤ t_max (scalars or per cable) with DAQP (a fresh
    :class:`~cdrm_cosim.cable.warm_lp.WarmTensionLP`, the solver a block warm-starts per step).
    Infeasible: the tensions within the bounds that fit the force best (bounded least squares)."""
    n_dof, n_cables = structure.shape
    force = np.asarray(force, dtype=float)
    tension = np.empty(n_cables)
    status = WarmTensionLP(n_dof, n_cables, t_min, t_max).solve_into(structure, force, tension)
    return AllocationResult(tension, "ok" if status == OPTIMAL else "infeasible", float(tension.sum()), "lp",
                            torque=force)


def allocate_one_redundancy(structure: np.ndarray, force: np.ndarray, t_min, t_max) -> AllocationResult:
    """min Σ t² s.t. structure·t = force, t_min ≤ t ≤ t_max (scalars or per cable) in closed form, for one more cable
    than degrees of freedom (:mod:`~cdrm_cosim.cable.one_redundancy`)."""
    n_dof, n_cables = structure.shape
    if n_cables != n_dof + 1:
        raise ValueError(f"one redundancy needs n_dof + 1 cables, got {n_cables} for {n_dof} DOF")
    tension, internal = np.empty(n_cables), np.empty(n_cables)
    failed = allocate_one_redundancy_into(np.ascontiguousarray(structure, dtype=float),
                                          np.ascontiguousarray(force, dtype=float), per_cable(t_min, n_cables),
                                          per_cable(t_max, n_cables), tension, internal)
    return AllocationResult(tension, "infeasible" if failed else "ok", float(tension @ tension), "null_space",
                            torque=np.asarray(force, dtype=float))


#: the shared allocation methods by name
SHARED_METHODS = {"qp": allocate_qp, "lp": allocate_lp}
