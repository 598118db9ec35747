"""DAQP's C solver called from compiled code: the workspace of one warm-started LP set up
through ctypes, and its per-step update and solve as a numba kernel (:func:`warm_lp_step`),
for :class:`~cdrm_cosim.cable.warm_lp.WarmTensionLP` (``docs/cable_layer.md``).

The ``daqp`` package's extension module exports DAQP's C functions (``setup_daqp_main``,
``daqp_update_ldp``, ``daqp_solve`` …). Called with the same data in the same order as its
Python ``daqp.Model`` calls them (setup with the settings given first, then per step
``update(A=…, bupper=…, blower=…)`` and ``solve()``), they give the same numbers, bit for bit,
without ~12 µs of Python per step. The structures below restate the layout of DAQP's
``DAQPProblem``, ``DAQPSettings``, ``DAQPWorkspace`` and ``DAQPResult`` (DAQP's
``include/types.h`` and ``include/api.h``) for the one version they were read from,
:data:`LAYOUT_VERSION` (the version the project pins); with any other installed version the
workspace refuses to start (:func:`check_version`).
"""

from __future__ import annotations

import ctypes
from importlib import metadata

import numpy as np
from llvmlite import ir
from numba import carray, njit, types
from numba.extending import intrinsic

from cdrm_cosim.blocks.compiled import int64_pointer, python_step_call

#: the daqp release whose C structures are restated here
LAYOUT_VERSION = "0.11.0"

_double_p, _int_p = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)


class Problem(ctypes.Structure):
    """``DAQPProblem``: min ½xᵀHx + fᵀx s.t. blower ≤ [x; A x] ≤ bupper (the first ``ms`` rows
    simple bounds)."""

    _fields_ = [("n", ctypes.c_int), ("m", ctypes.c_int), ("ms", ctypes.c_int),
                ("H", _double_p), ("f", _double_p), ("A", _double_p), ("bupper", _double_p), ("blower", _double_p),
                ("sense", _int_p), ("break_points", _int_p), ("nh", ctypes.c_int), ("problem_type", ctypes.c_int)]


class Settings(ctypes.Structure):
    """``DAQPSettings``."""

    _fields_ = [("primal_tol", ctypes.c_double), ("dual_tol", ctypes.c_double), ("zero_tol", ctypes.c_double),
                ("pivot_tol", ctypes.c_double), ("progress_tol", ctypes.c_double), ("cycle_tol", ctypes.c_int),
                ("iter_limit", ctypes.c_int), ("fval_bound", ctypes.c_double), ("eps_prox", ctypes.c_double),
                ("eta_prox", ctypes.c_double), ("rho_soft", ctypes.c_double), ("rel_subopt", ctypes.c_double),
                ("abs_subopt", ctypes.c_double), ("sing_tol", ctypes.c_double), ("refactor_tol", ctypes.c_double),
                ("time_limit", ctypes.c_double), ("w_soft", ctypes.c_double), ("eq_reduction", ctypes.c_int),
                ("presolve", ctypes.c_int)]


class Workspace(ctypes.Structure):
    """``DAQPWorkspace`` (only ``n``, ``m``, ``ms``, ``sense`` and ``settings`` are read here;
    the rest gives the size and the offsets)."""

    _fields_ = [("qp", ctypes.POINTER(Problem)), ("n", ctypes.c_int), ("m", ctypes.c_int), ("ms", ctypes.c_int),
                ("M", _double_p), ("dupper", _double_p), ("dlower", _double_p), ("Rinv", _double_p), ("v", _double_p),
                ("sense", _int_p), ("scaling", _double_p), ("RinvD", _double_p),
                ("x", _double_p), ("xold", _double_p), ("lam", _double_p), ("lam_star", _double_p), ("u", _double_p),
                ("fval", ctypes.c_double), ("L", _double_p), ("D", _double_p), ("xldl", _double_p),
                ("zldl", _double_p), ("reuse_ind", ctypes.c_int), ("WS", _int_p), ("n_active", ctypes.c_int),
                ("iterations", ctypes.c_int), ("sing_ind", ctypes.c_int), ("prox_mask", _int_p),
                ("n_prox", ctypes.c_int), ("soft_slack", ctypes.c_double), ("settings", ctypes.POINTER(Settings)),
                ("bnb", ctypes.c_void_p), ("outer_iter", ctypes.c_int), ("hierarchy", ctypes.c_void_p),
                ("avi", ctypes.c_void_p), ("eq", ctypes.c_void_p), ("timer", ctypes.c_void_p), ("Mu", _double_p),
                ("rho_ls", _double_p), ("rho_us", _double_p), ("w_ls", _double_p), ("w_us", _double_p),
                ("state", ctypes.c_int)]


class Result(ctypes.Structure):
    """``DAQPResult``: where the solve writes x and the multipliers, and what it reports."""

    _fields_ = [("x", _double_p), ("lam", _double_p), ("fval", ctypes.c_double), ("soft_slack", ctypes.c_double),
                ("exitflag", ctypes.c_int), ("iter", ctypes.c_int), ("nodes", ctypes.c_int),
                ("solve_time", ctypes.c_double), ("setup_time", ctypes.c_double)]


#: DAQP's exit flag of an optimal solve
OPTIMAL_EXITFLAG = 1
#: DAQP's update flags (``include/constants.h``): the constraint matrix, the bounds, the sense
_UPDATE_M, _UPDATE_D, _UPDATE_SENSE = 2, 8, 16
#: the structures as 8-byte words, as the kernel reads and writes them through raw addresses
_PROBLEM_WORDS, _WORKSPACE_WORDS, _RESULT_WORDS = (ctypes.sizeof(s) // 8 for s in (Problem, Workspace, Result))
_SENSE_WORD_IN_PROBLEM, _SENSE_WORD_IN_WORKSPACE = Problem.sense.offset // 8, Workspace.sense.offset // 8
_EXITFLAG_WORD = Result.exitflag.offset // 8  # the low half; the iteration count is the high half
assert Problem.sense.offset % 8 == 0 and Workspace.sense.offset % 8 == 0 and Result.exitflag.offset % 8 == 0

#: :func:`warm_lp_step`'s requests to its Python callback (the ``t`` argument of the call)
SET_UP, FAILED = 0.0, 1.0


def _library():
    import daqp

    library = ctypes.CDLL(daqp.__file__)
    library.allocate_daqp_settings.argtypes = [ctypes.POINTER(Workspace)]
    library.allocate_daqp_settings.restype = None
    library.setup_daqp_main.argtypes = [ctypes.POINTER(Problem), ctypes.POINTER(Workspace), _double_p, ctypes.c_int]
    library.setup_daqp_main.restype = ctypes.c_int
    for name in ("free_daqp_workspace", "free_daqp_ldp"):
        getattr(library, name).argtypes = [ctypes.POINTER(Workspace)]
        getattr(library, name).restype = None
    return library


def check_version() -> None:
    """RuntimeError unless the installed daqp is the release whose layout is restated here."""
    try:
        installed = metadata.version("daqp")
    except metadata.PackageNotFoundError:
        installed = "none"
    if installed != LAYOUT_VERSION:
        raise RuntimeError(f"daqp {installed} is installed, but the warm LP calls DAQP's C functions with the "
                           f"structures of daqp {LAYOUT_VERSION}: pip install daqp=={LAYOUT_VERSION}")


def _address(function) -> int:
    return ctypes.cast(function, ctypes.c_void_p).value


class NativeWorkspace:
    """One DAQP workspace for min fᵀx s.t. A x = b (the equality rows), lower ≤ x ≤ upper, set
    up and rebuilt here through ctypes, updated and solved by :func:`warm_lp_step`.

    The arrays the problem points to are this object's: ``structure`` (A, C order), ``upper``
    and ``lower`` (the bounds, then b twice), ``solution`` and ``multipliers`` (where a solve
    writes x and λ), ``last_optimal_multipliers`` (λ of the last optimal solve).
    """

    def __init__(self, structure: np.ndarray, cost: np.ndarray, upper: np.ndarray, lower: np.ndarray,
                 prox: float, iteration_limit: int):
        check_version()
        self._library = _library()
        rows, n = structure.shape
        m = n + rows
        self.structure, self.cost, self.upper, self.lower = structure, cost, upper, lower
        self.hessian = np.zeros((n, n))  # the LP's zero Hessian, as daqp.Model is given it
        self.sense = np.zeros(m, dtype=np.intc)  # the starting active set of a setup (a copy; DAQP changes it)
        self.solution, self.multipliers = np.zeros(n), np.zeros(m)
        self.last_optimal_multipliers = np.zeros(m)
        self._prox, self._iteration_limit = float(prox), int(iteration_limit)
        self._workspace = Workspace()
        self._problem = Problem()
        self._result = Result()
        self._set_up = False
        library = self._library
        #: the kernel's raw addresses: workspace, problem, result, and DAQP's update and solve
        self.addresses = np.array([ctypes.addressof(self._workspace), ctypes.addressof(self._problem),
                                   ctypes.addressof(self._result), _address(library.daqp_update_ldp),
                                   _address(library.daqp_solve)], dtype=np.int64)
        #: 1 while the workspace needs a setup (first step, or the step after a failed solve)
        self.needs_setup = np.ones(1, dtype=np.int64)

    def set_up(self, sense: np.ndarray) -> None:
        """A fresh workspace starting from the active set ``sense`` (as a new ``daqp.Model``
        with the settings given before ``setup``); RuntimeError when DAQP refuses it."""
        self.release()
        library, work = self._library, self._workspace
        ctypes.memset(ctypes.addressof(work), 0, ctypes.sizeof(work))
        library.allocate_daqp_settings(work)
        work.settings.contents.eps_prox = self._prox
        work.settings.contents.iter_limit = self._iteration_limit
        given = Settings.from_buffer_copy(work.settings.contents)
        n, m = self.structure.shape[1], self.upper.shape[0]
        self.sense[:] = sense
        self.solution[:] = 0.0
        self.multipliers[:] = 0.0
        pointer = lambda array, kind: array.ctypes.data_as(kind)  # noqa: E731
        problem = self._problem
        problem.n, problem.m, problem.ms = n, m, n
        problem.H, problem.f, problem.A = (pointer(self.hessian, _double_p), pointer(self.cost, _double_p),
                                           pointer(self.structure, _double_p))
        problem.bupper, problem.blower = pointer(self.upper, _double_p), pointer(self.lower, _double_p)
        problem.sense, problem.break_points, problem.nh, problem.problem_type = pointer(self.sense, _int_p), None, 0, 0
        result = self._result
        result.x, result.lam = pointer(self.solution, _double_p), pointer(self.multipliers, _double_p)
        setup_time = ctypes.c_double(0.0)
        flag = library.setup_daqp_main(problem, work, ctypes.byref(setup_time), 0)
        if flag < 0:
            raise RuntimeError(f"DAQP setup failed (exit flag {flag})")
        work.settings[0] = given  # copied back after the setup, as daqp.Model does
        if (work.n, work.m, work.ms) != (n, m, n):
            raise RuntimeError(f"DAQP {LAYOUT_VERSION} workspace layout does not match the installed daqp")
        self._set_up = True
        self.needs_setup[0] = 0

    @property
    def exitflag(self) -> int:
        """DAQP's exit flag of the last solve (1 optimal, -1 infeasible, …)."""
        return int(self._result.exitflag)

    @property
    def iterations(self) -> int:
        """DAQP's iteration count of the last solve."""
        return int(self._result.iter)

    def release(self) -> None:
        """Free DAQP's memory of the workspace (before a rebuild, or at the end)."""
        if self._set_up:
            self._library.free_daqp_workspace(self._workspace)
            self._library.free_daqp_ldp(self._workspace)
            self._set_up = False
        self.needs_setup[0] = 1

    def __del__(self):
        try:
            self.release()
        except Exception:  # interpreter shutdown: the library may be gone
            pass


@intrinsic
def _update_call(typingctx, function, mask, work, problem):
    """``daqp_update_ldp(mask, work, problem)`` -> int32 through its address."""
    signature = types.int32(types.intp, types.int64, types.intp, types.intp)

    def codegen(context, builder, sig, args):
        prototype = ir.FunctionType(ir.IntType(32), [ir.IntType(32), ir.IntType(64), ir.IntType(64)])
        mask32 = builder.trunc(args[1], ir.IntType(32))
        return builder.call(builder.inttoptr(args[0], prototype.as_pointer()), [mask32, args[2], args[3]])

    return signature, codegen


@intrinsic
def _solve_call(typingctx, function, result, work):
    """``daqp_solve(result, work)`` through its address."""
    signature = types.void(types.intp, types.intp, types.intp)

    def codegen(context, builder, sig, args):
        prototype = ir.FunctionType(ir.VoidType(), [ir.IntType(64), ir.IntType(64)])
        builder.call(builder.inttoptr(args[0], prototype.as_pointer()), args[1:])
        return context.get_dummy_value()

    return signature, codegen


@njit(cache=True)
def warm_lp_step(structure_in, force, structure, upper, lower, addresses, needs_setup, solution, multipliers,
                 last_optimal, callback, tension_out, status):
    """One warm LP step: A (``structure_in``) and b (``force``) into the workspace's arrays
    (``upper``/``lower``: the cable bounds, then b), then DAQP's ``daqp_update_ldp`` with the
    constraint matrix, the bounds and the previous solve's active set (``needs_setup[0]``: a
    setup through ``callback(SET_UP)`` instead), and ``daqp_solve``. Optimal (exit flag 1): x
    into ``tension_out``, λ kept in ``last_optimal``, ``status[0]`` = 0; else
    ``callback(FAILED)`` writes the fallback into ``tension_out`` and ``status[0]``. Returns 0,
    or 1 when the callback raised (its owner raises it again)."""
    structure[:, :] = structure_in
    n_cables = structure.shape[1]
    for i in range(force.shape[0]):
        upper[n_cables + i] = force[i]
        lower[n_cables + i] = force[i]
    work, problem, result = addresses[0], addresses[1], addresses[2]
    if needs_setup[0]:
        if python_step_call(callback, SET_UP, 0.0) != 0:
            return 1
    else:  # as daqp.Model.update(A=…, bupper=…, blower=…) after a solve: the solve's active set
        carray(int64_pointer(problem), _PROBLEM_WORDS)[_SENSE_WORD_IN_PROBLEM] = \
            carray(int64_pointer(work), _WORKSPACE_WORDS)[_SENSE_WORD_IN_WORKSPACE]
        _update_call(addresses[3], _UPDATE_M | _UPDATE_D | _UPDATE_SENSE, work, problem)
    report = carray(int64_pointer(result), _RESULT_WORDS)
    for k in range(2, _RESULT_WORDS):  # a fresh result but where x and λ go, as daqp.Model.solve makes it
        report[k] = 0
    _solve_call(addresses[4], result, work)
    if report[_EXITFLAG_WORD] & 0xFFFFFFFF == OPTIMAL_EXITFLAG:
        for i in range(n_cables):
            tension_out[i] = solution[i]
        last_optimal[:] = multipliers
        status[0] = 0
        return 0
    return 1 if python_step_call(callback, FAILED, 0.0) != 0 else 0
