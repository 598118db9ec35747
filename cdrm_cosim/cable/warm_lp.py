"""A warm-started least-total-tension LP for the per-step allocation of a controller block
(``docs/cable_layer.md``; the benchmark behind the choice: :mod:`~cdrm_cosim.families.lcdr.bench_tensions`).

At every control step (1 ms) a controller needs

    minimise Σ t_i  subject to  A·t = w,  t_min ≤ t_i ≤ t_max

with A (n_dof × n_cables, generalised force per newton of tension) and w (the generalised
force, N or N·m) changing slowly along a trajectory. :func:`~cdrm_cosim.cable.allocation.allocate_lp`
solves it with scipy's HiGHS, correctly but with about a millisecond of Python overhead per
call. :class:`WarmTensionLP` keeps one persistent `DAQP <https://darnstrom.github.io/daqp/>`_
workspace (a dual active-set solver in C) instead: the LP is posed as DAQP's dense problem
with the tension bounds as simple bounds and A·t = w as equality rows, its data are updated in
place every step, and the solve starts from the previous step's active set, so a step costs
a few dual active-set iterations (on the LCDR, 9 cables: 5-8 µs median including Python overhead,
against ~1.4 ms for ``linprog``). DAQP solves an LP (singular Hessian) by proximal-point
iterations (setting ``eps_prox`` > 0); its final iterate is the solution of the optimal
active set's equality system, i.e. the vertex HiGHS finds, to rounding.
"""

from __future__ import annotations

import daqp
import numpy as np

from cdrm_cosim.cable.bounds import per_cable

#: DAQP exit flag of an optimal solve
_DAQP_OPTIMAL = 1
#: DAQP exit flag of an infeasible problem
_DAQP_INFEASIBLE = -1
#: DAQP constraint-sense bits: active, lower bound active, immutable (5 = an equality row)
_ACTIVE, _LOWER, _IMMUTABLE = 1, 2, 4

#: :meth:`WarmTensionLP.solve_into` results
OPTIMAL, INFEASIBLE, SOLVER_FAILURE = 0, 1, 2


class WarmTensionLP:
    """min Σt s.t. A·t = w, t_min ≤ t ≤ t_max, warm-started from the previous call.

    One instance per allocation stream (one controller block): it holds the DAQP workspace,
    whose active set after a solve is the next solve's starting point. The first call sets
    the workspace up; each later call updates A and w in place.

    **Infeasible steps.** When DAQP reports the LP infeasible (or fails otherwise: cycling,
    iteration limit), ``tension_out`` receives the bounded least-squares fit of the force,
    argmin |A·t − w|² over t_min ≤ t ≤ t_max (a second DAQP workspace with
    proximal iterations for the singular AᵀA, built afresh for every such step so that the
    answer depends on this step's data alone; the bounds hold and the force is met as closely
    as the bounds allow). The LP workspace is then rebuilt at the next call, starting from the last optimal
    active set (updating it in place after a failed solve leaves DAQP's proximal iterate stale:
    ~24 iterations instead of 2 on the LCDR), so the next feasible step starts warm again.

    Args:
        n_dof: rows of the structure matrix (generalised-force components).
        n_cables: columns of the structure matrix (cables).
        t_min: lower tension bound (N): one value for every cable, or one per cable.
        t_max: upper tension bound (N): likewise.
        prox: DAQP's proximal weight ``eps_prox`` for the LP (> 0; it only changes the
            number of iterations, not the optimum).
        iteration_limit: DAQP's ``iter_limit`` per solve.
    """

    def __init__(self, n_dof: int, n_cables: int, t_min, t_max, *,
                 prox: float = 1.0, iteration_limit: int = 1000) -> None:
        if n_cables <= n_dof:
            raise ValueError(f"an LP allocation needs more cables than DOF, got {n_cables} for {n_dof}")
        low, high = per_cable(t_min, n_cables), per_cable(t_max, n_cables)
        if not np.all((0.0 <= low) & (low <= high)):
            raise ValueError(f"need 0 <= t_min <= t_max, got t_min = {t_min} N, t_max = {t_max} N")
        if prox <= 0.0:
            raise ValueError("DAQP solves an LP by proximal iterations: prox must be > 0")
        self.n_dof, self.n_cables = n_dof, n_cables
        #: the bounds (n_cables, N)
        self.t_min, self.t_max = low, high
        self._settings = {"eps_prox": float(prox), "iter_limit": int(iteration_limit)}
        m = n_cables + n_dof
        self._structure = np.zeros((n_dof, n_cables))  # C-contiguous: DAQP takes it without a copy
        self._upper = np.empty(m)
        self._lower = np.empty(m)
        self._upper[:n_cables], self._lower[:n_cables] = self.t_max, self.t_min
        #: the active set a new workspace starts from: the equality rows, then the last optimal one
        self._sense_good = np.zeros(m, dtype=np.intc)
        self._sense_good[n_cables:] = _ACTIVE | _IMMUTABLE  # 5: equality rows
        self._multipliers: np.ndarray | None = None  # DAQP's multipliers of the last optimal solve
        self._cost = np.ones(n_cables)
        self._model: daqp.Model | None = None
        #: DAQP's exit flag and iteration count of the last LP solve (diagnostics)
        self.last_exitflag = 0
        self.last_iterations = 0

    def solve_into(self, structure: np.ndarray, force: np.ndarray, tension_out: np.ndarray) -> int:
        """Allocate tensions for one step.

        Args:
            structure: A (n_dof × n_cables), generalised force (N or N·m) per newton of tension.
            force: w (n_dof), the generalised force the tensions must produce (N or N·m).
            tension_out: receives t (n_cables, N).

        Returns:
            ``OPTIMAL`` (0): t is the LP optimum (A·t = w, bounds hold). ``INFEASIBLE`` (1) or
            ``SOLVER_FAILURE`` (2): t is the bounded least-squares fit described in the class
            docstring (bounds hold, A·t ≠ w in general).
        """
        n = self.n_cables
        np.copyto(self._structure, structure)
        self._upper[n:] = force
        self._lower[n:] = force
        model = self._model
        if model is None:  # first call, or the first after a failed solve
            model = daqp.Model()
            model.settings = self._settings  # before setup: the LP's proximal regularisation
            flag, _ = model.setup(np.zeros((n, n)), self._cost, self._structure, self._upper, self._lower,
                                  self._sense_good.copy())
            if flag < 0:
                raise RuntimeError(f"DAQP setup failed (exit flag {flag})")
            self._model = model
        else:
            model.update(A=self._structure, bupper=self._upper, blower=self._lower)
        x, _, flag, info = model.solve()
        self.last_exitflag, self.last_iterations = flag, info["iterations"]
        if flag == _DAQP_OPTIMAL:
            tension_out[:] = x
            self._multipliers = info["lam"]  # a fresh array; its active set is decoded only when needed
            return OPTIMAL
        self._remember_active_set()  # the next call rebuilds the workspace from it
        self._least_squares_into(tension_out)
        return INFEASIBLE if flag == _DAQP_INFEASIBLE else SOLVER_FAILURE

    def _remember_active_set(self) -> None:
        """Decode the last optimal active set into the sense flags of the next setup (a bound is
        active where its multiplier is nonzero, the lower one where it is negative; the equality
        rows stay) and drop the failed workspace."""
        n, multipliers = self.n_cables, self._multipliers
        if multipliers is not None:
            bounds = multipliers[:n]
            self._sense_good[:n] = np.where(bounds < 0.0, _ACTIVE | _LOWER, np.where(bounds > 0.0, _ACTIVE, 0))
            self._multipliers = None  # decoded; a second failure in a row keeps this active set
        self._model = None

    def _least_squares_into(self, tension_out: np.ndarray) -> None:
        """argmin |A t − w|² over the bounds (A, w: the data of the last call) into ``tension_out``."""
        n = self.n_cables
        structure, force = self._structure, self._upper[n:]
        hessian = structure.T @ structure
        gradient = -(structure.T @ force)
        # a fresh workspace every time: AᵀA is singular, so the minimiser need not be unique and
        # a warm start would make the answer depend on earlier steps
        fallback = daqp.Model()
        fallback.settings = {"eps_prox": 1e-3 * max(1.0, float(np.trace(hessian)) / n), "iter_limit": 10000}
        fallback.setup(hessian, gradient, np.zeros((0, n)), self.t_max.copy(), self.t_min.copy())
        x, _, flag, _ = fallback.solve()
        if flag > 0:
            tension_out[:] = x
        else:  # should not happen for a convex box-constrained QP; keep the output in bounds
            np.clip(np.linalg.lstsq(structure, force, rcond=None)[0], self.t_min, self.t_max, out=tension_out)
