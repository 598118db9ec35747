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
active set's equality system, i.e. the vertex HiGHS finds, to rounding. The per-step update
and solve are a numba kernel calling DAQP's C functions (:mod:`~cdrm_cosim.cable.daqp_native`,
:meth:`WarmTensionLP.kernel_arguments`), so a compiled tick loop runs them without Python.
"""

from __future__ import annotations

import ctypes

import daqp
import numpy as np

from cdrm_cosim.cable.bounds import per_cable
from cdrm_cosim.cable.daqp_native import FAILED, SET_UP, NativeWorkspace, warm_lp_step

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
    the workspace up; each later call updates A and w in place. Both :meth:`solve_into` (from
    Python) and a compiled loop (:meth:`kernel_arguments`) run the step as
    :func:`~cdrm_cosim.cable.daqp_native.warm_lp_step`.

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
        m = n_cables + n_dof
        self._structure = np.zeros((n_dof, n_cables))  # C-contiguous: DAQP reads it in place
        self._upper = np.empty(m)
        self._lower = np.empty(m)
        self._upper[:n_cables], self._lower[:n_cables] = self.t_max, self.t_min
        #: the active set a new workspace starts from: the equality rows, then the last optimal one
        self._sense_good = np.zeros(m, dtype=np.intc)
        self._sense_good[n_cables:] = _ACTIVE | _IMMUTABLE  # 5: equality rows
        self._native = NativeWorkspace(self._structure, np.ones(n_cables), self._upper, self._lower,
                                       prox, iteration_limit)
        self._callback = _CALLBACK(self._on_request)  # kept alive with this object
        self._error: BaseException | None = None
        self._status = np.zeros(1, dtype=np.int64)
        self._outputs = (np.empty(n_cables), self._status)  # where a failed step writes: set per use

    @property
    def last_exitflag(self) -> int:
        """DAQP's exit flag of the last LP solve (diagnostics)."""
        return self._native.exitflag

    @property
    def last_iterations(self) -> int:
        """DAQP's iteration count of the last LP solve (diagnostics)."""
        return self._native.iterations

    def kernel_arguments(self, structure: np.ndarray, force: np.ndarray, tension_out: np.ndarray,
                         status: np.ndarray) -> tuple:
        """The arguments of :func:`~cdrm_cosim.cable.daqp_native.warm_lp_step` for a compiled
        step reading A from ``structure`` and w from ``force`` and writing the tensions into
        ``tension_out`` and the outcome (see :meth:`solve_into`) into ``status[0]``; the
        kernel's nonzero return: :meth:`raise_error`."""
        self._outputs = (tension_out, status)
        native = self._native
        return (structure, force, self._structure, self._upper, self._lower, native.addresses, native.needs_setup,
                native.solution, native.multipliers, native.last_optimal_multipliers,
                ctypes.cast(self._callback, ctypes.c_void_p).value, tension_out, status)

    def raise_error(self, *_ignored) -> None:
        """Raise what the kernel's call back raised (a failed DAQP setup)."""
        error, self._error = self._error, None
        raise error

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
        arguments = self.kernel_arguments(np.ascontiguousarray(structure, dtype=float),
                                          np.ascontiguousarray(force, dtype=float), tension_out, self._status)
        if warm_lp_step(*arguments):
            self.raise_error()
        return int(self._status[0])

    def _on_request(self, request: float, _unused: float) -> int:
        """The kernel's call back: set the workspace up (``SET_UP``), or after a failed solve
        (``FAILED``) write the fallback and its status; 0, or 1 after it raised."""
        try:
            if request == SET_UP:
                self._native.set_up(self._sense_good)
            else:
                assert request == FAILED
                tension_out, status = self._outputs
                flag = self._native.exitflag
                self._remember_active_set()  # the next call rebuilds the workspace from it
                self._least_squares_into(tension_out)
                status[0] = INFEASIBLE if flag == _DAQP_INFEASIBLE else SOLVER_FAILURE
        except BaseException as error:  # noqa: BLE001 (raised again by raise_error)
            self._error = error
            return 1
        return 0

    def _remember_active_set(self) -> None:
        """Decode the last optimal active set into the sense flags of the next setup (a bound is
        active where its multiplier is nonzero, the lower one where it is negative; the equality
        rows stay; before any optimal solve the multipliers are zero: no bound active) and drop
        the failed workspace."""
        bounds = self._native.last_optimal_multipliers[:self.n_cables]
        self._sense_good[:self.n_cables] = np.where(bounds < 0.0, _ACTIVE | _LOWER, np.where(bounds > 0.0, _ACTIVE, 0))
        self._native.release()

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


#: the C prototype of the kernel's call back: int(double request, double unused)
_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double, ctypes.c_double)
