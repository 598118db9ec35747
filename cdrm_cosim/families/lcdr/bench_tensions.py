"""Per-step solvers for the LCDR's least-total-tension LP (Eq. 13) along its circle, timed.

    minimise Σ t_i  subject to  A·t = w,  t_min ≤ t_i ≤ t_max

A (6 × 9) is the LCDR model's structure matrix at platform position X (Eq. 3) and w its
inverse dynamics M Ẍ + G minus a sinusoidal disturbance force D of amplitude ``disturbance``
N per axis. X follows the circle X = (−0.1 cos β, −0.1 sin β, −0.4) m,
β(t) = 2π(10τ³ − 15τ⁴ + 6τ⁵), τ = t/5, t ∈ [0, 5] s, sampled at 1 kHz.

Candidates (each a small class with ``solve(A, w, out) -> int``, 0 = optimal):

- ``scipy linprog``: ``scipy.optimize.linprog(method="highs")``, a fresh solve per step;
- ``highspy``: one persistent ``Highs`` object, A's coefficients and the row bounds changed in
  place (``changeCoeff``, ``changeRowsBounds``); HiGHS keeps its basis, so ``run`` hot-starts;
- ``daqp``: :class:`~cdrm_cosim.cable.warm_lp.WarmTensionLP` (one ``daqp.Model``, data updated
  in place, the previous active set as the start, proximal iterations for the LP);
- ``piqp``: a ``piqp.DenseSolver`` set up once and ``update``d (interior point: no warm start);
- the same three on the **reduced** problem over the null space: t = t_p + N q, A N = 0, so
  min (Nᵀ1)·q s.t. t_min − t_p ≤ N q ≤ t_max − t_p (3 variables, 9 two-sided rows); N and t_p
  come from a numba Gauss-Jordan elimination with complete pivoting (:func:`null_space_into`),
  whose cost is included (and measured alone as ``null space only``).

Timing: every step's call is timed with ``time.perf_counter_ns`` (the inputs A and w are
precomputed, so only the solver's work and its Python overhead count), garbage collection
off, after one untimed warm-up call on the first step. Each candidate runs ``passes`` times
with a fresh solver; the statistics pool all steps of all passes. Accuracy is against
``linprog`` on every ``reference_stride``-th step.

Nothing runs at import; the optional solvers (highspy, piqp, daqp) are imported lazily.
"""

from __future__ import annotations

import argparse
import gc
import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from cdrm_cosim.cable.elimination import eliminate

from cdrm_cosim.family import load_model

DURATION = 5.0  #: s
STEP = 1e-3  #: s

#: benchmark cases: disturbance amplitude (N per axis); ``infeasible`` has steps no tension set meets
CASES = {"nominal": 10.0, "hard": 80.0, "infeasible": 150.0}


def trajectory(disturbance: float = 10.0, n_steps: int | None = None,
               robot: str = "lcdr") -> tuple[np.ndarray, np.ndarray, float, float]:
    """The circle trajectory's LPs of the nominal ``robot``: (A (n × 6 × 9), w (n × 6, N and
    N·m), t_min, t_max), A and w from the model (``structure_matrix``, ``inverse_dynamics``
    minus the disturbance force).

    ``n_steps`` (default: all 5001 samples of 0-5 s) takes the first steps at 1 kHz.
    """
    model = load_model(robot)
    total = int(round(DURATION / STEP)) + 1
    n = total if n_steps is None else min(n_steps, total)
    times = np.arange(n) * STEP
    structures, forces = np.empty((n, model.n_wrench, model.n_cables)), np.empty((n, model.n_wrench))
    for k, t in enumerate(times):
        tau = t / DURATION
        beta = 2 * math.pi * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
        beta_d = 2 * math.pi * (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / DURATION
        beta_dd = 2 * math.pi * (60 * tau - 180 * tau**2 + 120 * tau**3) / DURATION**2
        c, s = math.cos(beta), math.sin(beta)
        position = np.array([-0.1 * c, -0.1 * s, -0.4])
        acceleration = np.array([0.1 * (c * beta_d**2 + s * beta_dd), 0.1 * (s * beta_d**2 - c * beta_dd), 0.0])
        push = disturbance * np.array([math.sin(2 * math.pi * 0.7 * t), math.sin(2 * math.pi * 1.1 * t + 1.0),
                                       math.sin(2 * math.pi * 0.3 * t + 2.0)])
        structures[k] = model.structure_matrix(position)
        forces[k] = model.inverse_dynamics(position, np.zeros(3), acceleration)
        forces[k, :3] -= push
    return structures, forces, model.t_min, model.t_max


@njit(cache=True, fastmath=False, error_model="numpy")
def null_space_into(structure, force, null, particular):
    """A basis N of A's null space (n_cables × (n_cables − n_dof)) and a particular solution
    t_p of A t_p = w, by the Gauss-Jordan elimination with complete pivoting of
    :func:`~cdrm_cosim.cable.elimination.eliminate`: the pivot columns are basic, each free
    cable gives one column of N (1 at that cable). Returns 1 when A is rank-deficient, else 0."""
    n, c = structure.shape
    free = c - n
    reduced, basis, order = np.empty((n, c + 1)), np.empty((n, free + 1)), np.empty(c, dtype=np.int64)
    if not eliminate(structure, force, reduced, basis, order):
        return 1
    null[:, :] = 0.0
    for k in range(free):
        null[order[n + k], k] = 1.0
        particular[order[n + k]] = 0.0
        for i in range(n):
            null[order[i], k] = basis[i, k]
    for i in range(n):
        particular[order[i]] = basis[i, free]
    return 0


# --------------------------------------------------------------------------------------------
# candidates: solve(structure, force, out) -> 0 when optimal


class ScipyHighs:
    """``linprog(method="highs")``, cold, per step."""

    name = "scipy linprog (HiGHS)"

    def __init__(self, n_dof: int, n_cables: int, t_min: float, t_max: float) -> None:
        self.cost, self.bounds = np.ones(n_cables), (t_min, t_max)

    def solve(self, structure, force, out) -> int:
        from scipy.optimize import linprog

        result = linprog(self.cost, A_eq=structure, b_eq=force, bounds=self.bounds, method="highs")
        if result.status == 0:
            out[:] = result.x
        return int(result.status)


class _PersistentHighs:
    """One ``highspy.Highs``, modified in place (changeCoeff per matrix entry), basis kept."""

    def _build(self, cost, col_lower, col_upper, matrix, row_lower, row_upper) -> None:
        import highspy

        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("presolve", "off")
        h.setOptionValue("solver", "simplex")
        lp = highspy.HighsLp()
        n_rows, n_cols = matrix.shape
        lp.num_col_, lp.num_row_ = n_cols, n_rows
        lp.col_cost_, lp.col_lower_, lp.col_upper_ = cost, col_lower, col_upper
        lp.row_lower_, lp.row_upper_ = row_lower, row_upper
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = np.arange(0, n_rows * n_cols + 1, n_rows, dtype=np.int32)
        lp.a_matrix_.index_ = np.tile(np.arange(n_rows, dtype=np.int32), n_cols)
        lp.a_matrix_.value_ = np.asarray(matrix, dtype=float).T.ravel()
        h.passModel(lp)
        self.h, self.optimal = h, highspy.HighsModelStatus.kOptimal
        self.rows = np.arange(n_rows, dtype=np.int32)
        self.cols = np.arange(n_cols, dtype=np.int32)

    def _set_matrix(self, matrix) -> None:
        change = self.h.changeCoeff
        for i, row in enumerate(matrix.tolist()):
            for j, value in enumerate(row):
                change(i, j, value)

    def _run(self) -> np.ndarray | None:
        self.h.run()
        if self.h.getModelStatus() != self.optimal:
            return None
        return np.asarray(self.h.getSolution().col_value)


class HighspyFull(_PersistentHighs):
    name = "highspy persistent (full)"

    def __init__(self, n_dof: int, n_cables: int, t_min: float, t_max: float) -> None:
        self.n_dof, self.n_cables, self.t_min, self.t_max = n_dof, n_cables, t_min, t_max
        self.h = None

    def solve(self, structure, force, out) -> int:
        if self.h is None:
            self._build(np.ones(self.n_cables), np.full(self.n_cables, self.t_min),
                        np.full(self.n_cables, self.t_max), structure, force, force)
        else:
            self._set_matrix(structure)
            self.h.changeRowsBounds(self.n_dof, self.rows, force, force)
        x = self._run()
        if x is None:
            return 1
        out[:] = x
        return 0


class HighspyReduced(_PersistentHighs):
    name = "highspy persistent (null space)"

    def __init__(self, n_dof: int, n_cables: int, t_min: float, t_max: float) -> None:
        self.n_free, self.n_cables, self.t_min, self.t_max = n_cables - n_dof, n_cables, t_min, t_max
        self.null, self.particular = np.empty((n_cables, self.n_free)), np.empty(n_cables)
        self.h = None

    def solve(self, structure, force, out) -> int:
        null, particular = self.null, self.particular
        if null_space_into(structure, force, null, particular):
            return 2
        lower, upper = self.t_min - particular, self.t_max - particular
        free = np.full(self.n_free, np.inf)
        if self.h is None:
            self._build(null.sum(axis=0), -free, free, null, lower, upper)
        else:
            self._set_matrix(null)
            self.h.changeColsCost(self.n_free, self.cols, null.sum(axis=0))
            self.h.changeRowsBounds(self.n_cables, self.rows, lower, upper)
        q = self._run()
        if q is None:
            return 1
        out[:] = particular + null @ q
        return 0


class DaqpFull:
    """:class:`~cdrm_cosim.cable.warm_lp.WarmTensionLP` (the chosen route)."""

    name = "daqp warm (full) = WarmTensionLP"

    def __init__(self, n_dof: int, n_cables: int, t_min: float, t_max: float) -> None:
        from cdrm_cosim.cable.warm_lp import WarmTensionLP

        self.solver = WarmTensionLP(n_dof, n_cables, t_min, t_max)

    def solve(self, structure, force, out) -> int:
        return self.solver.solve_into(structure, force, out)


class DaqpReduced:
    """One ``daqp.Model`` on the null-space LP, updated in place and warm-started."""

    name = "daqp warm (null space)"

    def __init__(self, n_dof: int, n_cables: int, t_min: float, t_max: float, prox: float = 1.0) -> None:
        self.n_free, self.t_min, self.t_max, self.prox = n_cables - n_dof, t_min, t_max, prox
        self.null, self.particular = np.empty((n_cables, self.n_free)), np.empty(n_cables)
        self.model = None

    def solve(self, structure, force, out) -> int:
        import daqp

        null, particular = self.null, self.particular
        if null_space_into(structure, force, null, particular):
            return 2
        cost, upper, lower = null.sum(axis=0), self.t_max - particular, self.t_min - particular
        if self.model is None:
            self.model = daqp.Model()
            self.model.settings = {"eps_prox": self.prox}
            self.model.setup(np.zeros((self.n_free, self.n_free)), cost, null, upper, lower)
        else:
            self.model.update(f=cost, A=null, bupper=upper, blower=lower)
        q, _, flag, _ = self.model.solve()
        if flag != 1:
            return 1
        out[:] = particular + null @ q
        return 0


class PiqpFull:
    """A ``piqp.DenseSolver`` (P = 0) set up once, then ``update(A=, b=)`` per step."""

    name = "piqp update (full)"

    def __init__(self, n_dof: int, n_cables: int, t_min: float, t_max: float, tolerance: float = 1e-11) -> None:
        self.n_cables, self.t_min, self.t_max, self.tolerance = n_cables, t_min, t_max, tolerance
        self.solver = None

    def solve(self, structure, force, out) -> int:
        import piqp

        a = np.asfortranarray(structure)
        if self.solver is None:
            n = self.n_cables
            self.solver = piqp.DenseSolver()
            self.solver.settings.eps_abs = self.solver.settings.eps_rel = self.tolerance
            self.solver.setup(np.zeros((n, n), order="F"), np.ones(n), a, np.asarray(force, dtype=float),
                              None, None, None, np.full(n, self.t_min), np.full(n, self.t_max))
            self.solved = piqp.PIQP_SOLVED
        else:
            self.solver.update(A=a, b=np.asarray(force, dtype=float))
        if self.solver.solve() != self.solved:
            return 1
        out[:] = self.solver.result.x
        return 0


class PiqpReduced:
    """A ``piqp.DenseSolver`` on the null-space LP (G = N, two-sided rows), ``update``d."""

    name = "piqp update (null space)"

    def __init__(self, n_dof: int, n_cables: int, t_min: float, t_max: float, tolerance: float = 1e-11) -> None:
        self.n_free, self.t_min, self.t_max, self.tolerance = n_cables - n_dof, t_min, t_max, tolerance
        self.null, self.particular = np.empty((n_cables, self.n_free)), np.empty(n_cables)
        self.solver = None

    def solve(self, structure, force, out) -> int:
        import piqp

        null, particular = self.null, self.particular
        if null_space_into(structure, force, null, particular):
            return 2
        g, cost = np.asfortranarray(null), null.sum(axis=0)
        lower, upper = self.t_min - particular, self.t_max - particular
        if self.solver is None:
            k = self.n_free
            self.solver = piqp.DenseSolver()
            self.solver.settings.eps_abs = self.solver.settings.eps_rel = self.tolerance
            self.solver.setup(np.zeros((k, k), order="F"), cost, None, None, g, lower, upper, None, None)
            self.solved = piqp.PIQP_SOLVED
        else:
            self.solver.update(c=cost, G=g, h_l=lower, h_u=upper)
        if self.solver.solve() != self.solved:
            return 1
        out[:] = particular + null @ self.solver.result.x
        return 0


class NullSpaceOnly:
    """Only the numba null space and particular solution (the reduced routes' extra cost)."""

    name = "null space only (numba)"
    reference_free = True

    def __init__(self, n_dof: int, n_cables: int, t_min: float, t_max: float) -> None:
        self.null, self.particular = np.empty((n_cables, n_cables - n_dof)), np.empty(n_cables)

    def solve(self, structure, force, out) -> int:
        return null_space_into(structure, force, self.null, self.particular)


#: every candidate, in table order
CANDIDATES = (ScipyHighs, HighspyFull, DaqpFull, PiqpFull, HighspyReduced, DaqpReduced, PiqpReduced, NullSpaceOnly)


@dataclass
class BenchRow:
    """One line of the table: per-step time (µs) and accuracy against ``linprog``."""

    case: str
    candidate: str
    median_us: float
    p95_us: float
    max_us: float
    objective_rel_error: float  #: max |Σt − Σt_HiGHS| / Σt_HiGHS over steps both call optimal
    equality_error: float  #: max |A t − w| (N, N·m) over those steps
    bound_violation: float  #: max violation of t_min ≤ t ≤ t_max (N), same steps
    status_mismatches: int  #: steps where the candidate and HiGHS disagree on feasibility
    infeasible_steps: int  #: steps HiGHS finds infeasible (among the checked ones)
    infeasible_median_us: float = math.nan  #: median time of the steps HiGHS finds infeasible


def _time_pass(candidate, structures, forces, out_all) -> np.ndarray:
    n = structures.shape[0]
    times = np.empty(n)
    statuses = np.empty(n, dtype=int)
    out = np.empty(structures.shape[2])
    clock = time.perf_counter_ns
    candidate.solve(structures[0], forces[0], out)  # untimed: first-call setup, JIT, imports
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        for k in range(n):
            a, w = structures[k], forces[k]
            start = clock()
            statuses[k] = candidate.solve(a, w, out)
            times[k] = clock() - start
            out_all[k] = out
    finally:
        if was_enabled:
            gc.enable()
    return times * 1e-3, statuses


def run_benchmark(cases: dict[str, float] | None = None, candidates=CANDIDATES, n_steps: int | None = None,
                  passes: int = 3, reference_stride: int = 1, print_table: bool = True) -> list[BenchRow]:
    """Time every candidate along the trajectory for every case; return (and print) the table.

    ``cases`` maps a name to a disturbance amplitude (N per axis; default :data:`CASES`);
    ``n_steps`` shortens the trajectory (default: 5001 steps, 5 s at 1 kHz). A candidate whose
    package is missing is reported with NaN times.
    """
    from scipy.optimize import linprog

    cases = CASES if cases is None else cases
    rows: list[BenchRow] = []
    for case, disturbance in cases.items():
        structures, forces, t_min, t_max = trajectory(disturbance, n_steps)
        n, n_dof, n_cables = structures.shape
        checked = range(0, n, reference_stride)
        reference = {}
        for k in checked:
            result = linprog(np.ones(n_cables), A_eq=structures[k], b_eq=forces[k], bounds=(t_min, t_max),
                             method="highs")
            reference[k] = result.fun if result.status == 0 else None
        n_infeasible = sum(value is None for value in reference.values())
        for factory in candidates:
            times, out_all, statuses = [], np.empty((n, n_cables)), None
            try:
                for _ in range(passes):
                    t, statuses = _time_pass(factory(n_dof, n_cables, t_min, t_max), structures, forces, out_all)
                    times.append(t)
            except ImportError:
                rows.append(BenchRow(case, factory.name, *(math.nan,) * 6, 0, n_infeasible))
                if print_table:
                    print(f"{factory.name}: not installed, skipped")
                continue
            pooled = np.concatenate(times)
            bad = np.array([reference[k] is None for k in checked])
            bad_times = np.concatenate([t[list(checked)][bad] for t in times]) if bad.any() else np.array([math.nan])
            obj = eq = bound = 0.0
            mismatches = 0
            if not getattr(factory, "reference_free", False):
                for k in checked:
                    optimal, ref = statuses[k] == 0, reference[k]
                    if optimal != (ref is not None):
                        mismatches += 1
                    elif optimal:
                        t = out_all[k]
                        obj = max(obj, abs(t.sum() - ref) / ref)
                        eq = max(eq, float(np.abs(structures[k] @ t - forces[k]).max()))
                        bound = max(bound, t_min - float(t.min()), float(t.max()) - t_max)
            else:
                obj = eq = bound = math.nan
            rows.append(BenchRow(case, factory.name, float(np.median(pooled)), float(np.percentile(pooled, 95)),
                                 float(pooled.max()), obj, eq, bound, mismatches, n_infeasible,
                                 float(np.median(bad_times))))
    if print_table:
        print(format_table(rows))
    return rows


def format_table(rows: list[BenchRow]) -> str:
    """The rows as a Markdown table."""
    lines = ["| case | candidate | median µs | p95 µs | max µs | obj rel err | max abs(At−w) | bound viol | "
             "status mismatch / HiGHS-infeasible | median µs, infeasible steps |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r.case} | {r.candidate} | {r.median_us:.1f} | {r.p95_us:.1f} | {r.max_us:.0f} | "
                     f"{r.objective_rel_error:.1e} | {r.equality_error:.1e} | {r.bound_violation:.1e} | "
                     f"{r.status_mismatches} / {r.infeasible_steps} | {r.infeasible_median_us:.1f} |")
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--steps", type=int, default=None, help="steps of the 5-s trajectory at 1 kHz (default all 5001)")
    parser.add_argument("--passes", type=int, default=3, help="passes per candidate, pooled (default 3)")


def run(args: argparse.Namespace) -> list[dict]:
    """``cdrm-cosim bench tensions``: the table of every candidate and case."""
    return [row.__dict__ for row in run_benchmark(n_steps=args.steps, passes=args.passes)]
