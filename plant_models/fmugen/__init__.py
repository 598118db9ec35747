"""fmugen: generate native FMI 2.0 (default) or FMI 3.0 Co-Simulation FMUs from a Python plant
definition (``build_fmu(defn, dir, fmi_version=3)``, ``cached_fmu(..., fmi_version=3)``: the
FMI 3.0 form wraps the same C code, see :mod:`plant_models.fmugen.fmi3`).

Usage::

    from plant_models.fmugen import build_fmu
    from plant_models.fmugen.examples import mass_spring_damper
    fmu = build_fmu(mass_spring_damper(), "fmus/")   # -> fmus/MassSpringDamper.fmu

The FMU contains ``modelDescription.xml``, ``binaries/linux64/<Name>.so``,
``sources/`` (a single compilation unit ``fmugen_fmi2.c`` plus the generated
``fmugen_plant.h`` and the FMI 2.0 headers, so ``python -m fmpy compile``
rebuilds it anywhere) and ``resources/content_hash.txt``.  No Python inside.
``build_fmu`` writes ``<dir>/<Name>.fmu``; ``cached_fmu(defn, "fmus/")`` keeps a content-keyed
cache ``fmus/<Name>-<key16>/<Name>.fmu`` (key: generated text, generator sources, platform)
shared safely by different robot files; both record ``<file>.sha256`` beside the FMU and reuse
it only when the whole archive matches (``write=False``: never write into the cache).

C-side conventions for the snippets
-----------------------------------
Values live in plain ``double`` arrays:

====  ==========================================  ======================
array contents                                    macro for name ``a``
====  ==========================================  ======================
p     parameters (declaration order), then         ``P_a`` / ``P_a(i)``
      ``internal_step``
u     inputs                                       ``U_a`` / ``U_a(i)``
x     states                                       ``X_a`` / ``X_a(i)``
dx    state derivatives (same layout as x)         ``DX_a`` / ``DX_a(i)``
y     outputs                                      ``Y_a`` / ``Y_a(i)``
l     locals                                       ``L_a`` / ``L_a(i)``
====  ==========================================  ======================

Array accessors take a **0-based** index ``i`` (the FMU names are 1-based:
``X_q(0)`` is FMU variable ``q[1]``); ``X_q_N`` is the size and
``X_q_PTR`` a pointer to the first element (likewise for all prefixes).
Each snippet is the body of a function (wrapped in its own ``{ }`` block, so
local declarations are fine) with these parameters in scope::

    initialize_c : int plant_initialize (double t, const double *p, const double *u,
                                         double *x, char *msg)
    derivatives_c: int plant_derivatives(double t, const double *p, const double *u,
                                         const double *x, double *dx, char *msg)
    outputs_c    : int plant_outputs    (double t, const double *p, const double *u,
                                         const double *x, double *y, double *l, double *w,
                                         char *msg)

and, for the Rosenbrock-W integrators (``"ros34pw2"``, ``"ros2"``) only::

    jacobian_c   : int plant_jacobian   (double t, const double *p, const double *u,
                                         const double *x, double hg, double *dx, double *w,
                                         char *msg)
    solve_c      : int plant_solve      (const double *p, const double *w, double *v, char *msg)

``w`` is the plant's per-instance workspace (``workspace_size`` doubles, zeroed at
instantiation, *not* part of the FMU state: only scratch data and caches that never change
a result may live there).

``x`` is pre-loaded with the states' ``start`` values before
``initialize_c`` (called at fmi2ExitInitializationMode, and when outputs are
read during initialisation mode).  ``derivatives_c`` must assign every
``DX_*``; ``outputs_c`` every ``Y_*``/``L_*``.  To fail, call
``PLANT_ERROR("printf format", ...)`` which writes the message and returns
1: the FMI call then returns fmi2Error, logs ``message (t=...)`` through the
logger callback and the instance enters the error state (recoverable only by
fmi2SetFMUstate or fmi2Reset).  ``helpers_c`` is pasted before these
functions (``math.h``, ``stdio.h``, ``string.h``, ``stdlib.h`` are already
included); make helpers ``static``.  Helper functions do not see the arrays
unless passed (name their parameters ``p``, ``u``, ``x`` ... to reuse the
macros).

Semantics: inputs are held constant over a communication step; each
``fmi2DoStep(t, H)`` does ``n = ceil(H/internal_step)`` substeps of ``h = H/n``
with the definition's integrator, checks all states for NaN/Inf after every
substep and then evaluates ``outputs_c``.  Integrators
(:mod:`plant_models.fmugen.integrators`): ``"rk4"`` (classical RK4, default),
``"ros34pw2"`` (Rosenbrock-W, order 3 for any Jacobian approximation, L-stable) and
``"ros2"`` (Rosenbrock-W, order 2 for any J, L-stable, two stages: one derivative
evaluation and two solves fewer than ROS34PW2):
per substep ``plant_jacobian`` at the substep start (it returns the first stage's
derivative ``dx`` and prepares ``w`` so that ``plant_solve`` overwrites a state-sized
``v`` with ``(I - hg J)^-1 v``, ``hg = h * gamma``, J any approximation of df/dx
that captures the stiff part), then ``plant_derivatives`` for each further stage and
one solve per stage (ROS34PW2: 3 and 4, ROS2: 1 and 2).
An ``H`` that is a whole number of nanoseconds up to the rounding of two double
time points (libcosim passes ``t_{k+1} - t_k``) is replaced by that number of ns,
so all importers integrate identically.  Outputs are also recomputed on fmi2GetReal after
any input/parameter change.  Fixed parameters are settable until
fmi2ExitInitializationMode, tunable parameters and inputs any time.
FMU state get/set/free and (de)serialisation copy time, parameters, inputs,
states, outputs and the instance mode.

Discrete-time definitions (``integrator="discrete"``: sampled controllers, filters, sources,
FMI 2.0 only) have no ``derivatives_c`` and no ``internal_step``; ``update_c`` (body of ``int
plant_update(double t, double h, const double *p, const double *u, double *x, char *msg)``)
overwrites the states with their values at t + h, once per ``fmi2DoStep(t, h)``, with the
inputs at t; ``outputs_c`` gives the outputs at each communication point from the states and the
inputs set there (a ``feedthrough`` output reads them before fmi2DoStep).

Typed variables (test material for importers): ``Variable(type="Integer")`` /
``"Boolean"`` live in the same double arrays (``U_n`` holds a whole number, Booleans
0.0/1.0) and are reached only through fmi2Set/GetInteger and fmi2Set/GetBoolean (Integer
outputs rounded to the nearest int, Booleans true when nonzero); ``type="String"``
parameters (at most 255 bytes) are stored by the wrapper (fmi2Set/GetString) and not seen by
the snippets.  ``PlantDefinition(value_references="per_type")`` numbers each type's value
references from 0 (so an Integer and a Real can share one).  ``terminate_when_c`` (body of
``int plant_terminate(double t, const double *p, const double *u, const double *x,
const double *y, char *msg)``) is evaluated after each doStep: nonzero makes the step
return fmi2Discard with fmi2GetBooleanStatus(fmi2Terminated) true, ``msg`` logged as the
reason, and further steps fail.
"""

from .build import (
    GENERATOR_VERSION,
    CompilerNotFoundError,
    FMUBuildError,
    GeneratedFMU,
    archive_sha256,
    build_fmu,
    cache_key,
    cache_path,
    cached_fmu,
    read_only_cache,
    checksum_path,
    fmu_content_hash,
    generate,
    prune_cache,
    verify_fmu,
)
from .definition import INTEGRATORS, INTERNAL_STEP_NAME, DefinitionError, PlantDefinition, State, Variable

__all__ = [
    "PlantDefinition",
    "Variable",
    "State",
    "DefinitionError",
    "INTERNAL_STEP_NAME",
    "INTEGRATORS",
    "build_fmu",
    "cached_fmu",
    "read_only_cache",
    "cache_key",
    "cache_path",
    "checksum_path",
    "verify_fmu",
    "prune_cache",
    "archive_sha256",
    "generate",
    "fmu_content_hash",
    "GeneratedFMU",
    "CompilerNotFoundError",
    "FMUBuildError",
    "GENERATOR_VERSION",
]
