"""Typed, validated description of a plant for the FMU generator.

A :class:`PlantDefinition` is pure data: variables (parameters, inputs,
outputs, locals), continuous states, and the physics as C snippets.  See the
package docstring (:mod:`plant_models.fmugen`) for the C-side conventions the
snippets are written against.  All quantities are SI; units are given as
strings understood by :mod:`plant_models.fmugen.units`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from typing import Literal, Sequence

from .integrators import ROSENBROCK
from .units import parse_unit

Causality = Literal["parameter", "input", "output", "local"]
Variability = Literal["fixed", "tunable", "continuous", "discrete"]
VariableType = Literal["Real", "Integer", "Boolean", "String"]

#: FMI 2.0 variable types a definition may use (Integer/Boolean values live in the same C
#: ``double`` arrays as Reals; String parameters only, see :class:`Variable`)
VARIABLE_TYPES = ("Real", "Integer", "Boolean", "String")

#: How value references are numbered: ``"global"`` (one sequence over all variables, the
#: default) or ``"per_type"`` (each FMI type counts from 0, as FMI 2.0 allows: an Integer and a
#: Real may then share a value reference, which an importer must keep apart by type)
VALUE_REFERENCE_MODES = ("global", "per_type")

_C_IDENT = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_C_KEYWORDS = {
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double",
    "else", "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long",
    "register", "restrict", "return", "short", "signed", "sizeof", "static", "struct",
    "switch", "typedef", "union", "unsigned", "void", "volatile", "while",
}

#: Name of the FMU parameter holding the maximum integrator substep length (s).
INTERNAL_STEP_NAME = "internal_step"

#: Fixed-step integrators of ``fmi2DoStep`` (see :mod:`plant_models.fmugen.integrators`).
#: The linearly implicit ones (Rosenbrock-W) need ``jacobian_c`` and ``solve_c``.
ROSENBROCK_INTEGRATORS = tuple(ROSENBROCK)
#: Not an integrator: a discrete-time definition, whose ``fmi2DoStep(t, h)`` applies ``update_c``
#: once (x_(k+1) = f(t_k, h, p, u_k, x_k)); its states are discrete and it has no ``internal_step``.
DISCRETE = "discrete"
INTEGRATORS = ("rk4",) + ROSENBROCK_INTEGRATORS + (DISCRETE,)

_ALLOWED = {
    "parameter": {"fixed", "tunable"},
    "input": {"continuous", "discrete"},
    "output": {"continuous", "discrete"},
    "local": {"continuous", "discrete"},
}


class DefinitionError(ValueError):
    """The plant definition is inconsistent (bad name, causality, size, unit...)."""


def element_units(unit: str, size: int, what: str) -> list[str]:
    """The unit of each element: ``unit`` for all, or a comma-separated list of ``size`` units."""
    units = [u.strip() for u in unit.split(",")] if "," in unit else [unit.strip()] * size
    if len(units) != size:
        raise DefinitionError(f"{what}: {len(units)} units for {size} elements in {unit!r}")
    for u in units:
        parse_unit(u)
    return units


def _check_ident(name: str, what: str) -> None:
    if not _C_IDENT.match(name) or name in _C_KEYWORDS:
        raise DefinitionError(
            f"{what} name {name!r} must be a C identifier (letters, digits, '_', "
            f"starting with a letter) and not a C keyword"
        )


def _typed_starts(start, size: int, what: str, vtype: str) -> tuple:
    """Start values checked for the variable's type (Integer: integral, Boolean: 0/1 or bool,
    String: one str); Integer/Boolean starts are stored as floats like Reals."""
    if vtype == "String":
        if not isinstance(start, str):
            raise DefinitionError(f"{what}: a String variable needs a str start value, got {start!r}")
        if len(start.encode("utf-8")) >= STRING_CAPACITY:
            raise DefinitionError(f"{what}: String start value longer than {STRING_CAPACITY - 1} bytes")
        return (start,)
    vals = _starts(start, size, what)
    if vtype == "Integer" and any(v != int(v) or abs(v) > 2**31 - 1 for v in vals):
        raise DefinitionError(f"{what}: Integer start values must be whole numbers in the int32 range, got {vals}")
    if vtype == "Boolean" and any(v not in (0.0, 1.0) for v in vals):
        raise DefinitionError(f"{what}: Boolean start values must be 0/1 or False/True, got {vals}")
    return vals


#: bytes per String variable in the FMU (including the terminating NUL)
STRING_CAPACITY = 256


def _starts(start: float | Sequence[float], size: int, what: str) -> tuple[float, ...]:
    if isinstance(start, (int, float)):
        vals = (float(start),) * size
    else:
        vals = tuple(float(s) for s in start)
        if len(vals) != size:
            raise DefinitionError(f"{what}: start has {len(vals)} values but size is {size}")
    for v in vals:
        if not math.isfinite(v):
            raise DefinitionError(f"{what}: start value {v} is not finite")
    return vals


def element_names(name: str, size: int) -> list[str]:
    """FMU scalar names of a variable of ``size`` elements: ``[name]`` or ``name[1]..name[size]``."""
    if size == 1:
        return [name]
    return [f"{name}[{i}]" for i in range(1, size + 1)]


@dataclass(frozen=True)
class Variable:
    """One FMU variable (scalar, or an array expanded to ``name[1]..name[size]``).

    Attributes:
        name: C identifier; also the FMU variable name (arrays get ``[i]`` suffixes).
        causality: ``"parameter"``, ``"input"``, ``"output"`` or ``"local"``.
        variability: ``"fixed"``/``"tunable"`` for parameters,
            ``"continuous"``/``"discrete"`` otherwise.
        unit: SI unit string (``"N"``, ``"m/s"``, ``"N.m"``, ``"kg.m2"``, ``""``
            for dimensionless); for an array whose elements differ, one unit per element
            separated by commas (``"m,m,rad"``).
        start: start value (parameters and inputs); scalar or one value per
            element.  Ignored for outputs and locals, which are calculated.
        description: free text, copied into modelDescription.xml.
        size: number of elements; ``1`` means a scalar.
        feedthrough: outputs only.  ``False``: the output depends on states
            (and parameters) only; ``True``: it depends directly on all
            inputs; a sequence of input names: it depends on those inputs.
        type: FMI type, ``"Real"`` (default), ``"Integer"`` or ``"Boolean"`` (any
            causality; inputs, outputs and locals are then ``"discrete"``, no unit) or
            ``"String"`` (parameters only, size 1, at most 255 bytes).  Integer and Boolean
            values live in the same C ``double`` arrays as Reals (``U_n`` is a double
            holding a whole number, Booleans 0.0/1.0), set and read through
            fmi2Set/GetInteger and fmi2Set/GetBoolean (Integer outputs are rounded to
            the nearest int, Boolean outputs are true when nonzero); fmi2Set/GetReal on
            them fail.  String parameters are stored by the wrapper (fmi2Set/GetString)
            and not visible to the snippets.
    """

    name: str
    causality: Causality
    variability: Variability | None = None
    unit: str = ""
    start: float | Sequence[float] = 0.0
    description: str = ""
    size: int = 1
    feedthrough: bool | Sequence[str] = False
    type: VariableType = "Real"

    def __post_init__(self) -> None:
        _check_ident(self.name, "Variable")
        if self.causality not in _ALLOWED:
            raise DefinitionError(f"{self.name}: unknown causality {self.causality!r}")
        if self.type not in VARIABLE_TYPES:
            raise DefinitionError(f"{self.name}: type must be one of {VARIABLE_TYPES}, got {self.type!r}")
        if self.variability is None:
            default = "fixed" if self.causality == "parameter" else ("continuous" if self.type == "Real" else "discrete")
            object.__setattr__(self, "variability", default)
        if self.type != "Real":
            if self.variability == "continuous":
                raise DefinitionError(f"{self.name}: a {self.type} variable cannot be continuous (use 'discrete')")
            if self.unit:
                raise DefinitionError(f"{self.name}: only Real variables have units")
        if self.type == "String" and (self.causality != "parameter" or self.size != 1):
            raise DefinitionError(f"{self.name}: String variables must be scalar parameters")
        if self.variability not in _ALLOWED[self.causality]:
            raise DefinitionError(
                f"{self.name}: causality {self.causality!r} needs variability in "
                f"{sorted(_ALLOWED[self.causality])}, got {self.variability!r}"
            )
        if not isinstance(self.size, int) or self.size < 1:
            raise DefinitionError(f"{self.name}: size must be a positive int")
        if self.causality != "output" and self.feedthrough not in (False, (), []):
            raise DefinitionError(f"{self.name}: only outputs can declare feedthrough")
        element_units(self.unit, self.size, self.name)  # raises on unknown units
        object.__setattr__(self, "start", _typed_starts(self.start, self.size, self.name, self.type))
        if not isinstance(self.feedthrough, bool):
            object.__setattr__(self, "feedthrough", tuple(self.feedthrough))

    @property
    def scalar_names(self) -> list[str]:
        """FMU scalar names: ``[name]`` or ``[name[1], ..., name[size]]``."""
        return element_names(self.name, self.size)


@dataclass(frozen=True)
class State:
    """A continuous state vector (size 1 = scalar); of a discrete-time definition, a discrete state.

    States are exposed in the FMU as calculated local variables (read-only).
    ``start`` is loaded into ``x`` before ``initialize_c`` runs, which may
    overwrite it (e.g. computing it from parameters).

    Attributes:
        name: C identifier, also the FMU variable name.
        size: number of elements.
        unit: SI unit string.
        start: initial value(s) before ``initialize_c``.
        description: free text.
    """

    name: str
    size: int = 1
    unit: str = ""
    start: float | Sequence[float] = 0.0
    description: str = ""

    def __post_init__(self) -> None:
        _check_ident(self.name, "State")
        if not isinstance(self.size, int) or self.size < 1:
            raise DefinitionError(f"state {self.name}: size must be a positive int")
        element_units(self.unit, self.size, f"state {self.name}")
        object.__setattr__(self, "start", _starts(self.start, self.size, self.name))

    @property
    def scalar_names(self) -> list[str]:
        return element_names(self.name, self.size)


@dataclass(frozen=True)
class PlantDefinition:
    """Everything needed to generate one FMI 2.0 Co-Simulation FMU.

    Attributes:
        name: model name = FMI modelIdentifier = shared library name (C identifier).
        description: free text for modelDescription.xml.
        variables: parameters, inputs, outputs and locals.
        states: continuous states integrated by the FMU's fixed-step integrator (of a
            ``"discrete"`` definition: its discrete states, possibly none).
        derivatives_c: body of ``int plant_derivatives(...)``; must assign
            every ``DX_*``.  Required, except for ``integrator="discrete"`` (then empty).
        outputs_c: body of ``int plant_outputs(...)``; must assign every
            ``Y_*`` (and ``L_*``).
        initialize_c: body of ``int plant_initialize(...)``; may overwrite
            ``X_*`` from parameters.  Optional.
        helpers_c: C code (functions, constants, ``#include``s) placed before
            the three functions above.  Optional.
        internal_step: default of the ``internal_step`` FMU parameter (s),
            the maximum integrator substep length.
        integrator: ``"rk4"`` (classical explicit Runge-Kutta, default),
            ``"ros34pw2"`` (linearly implicit Rosenbrock-W method of order 3,
            L-stable, for stiff plants) or ``"ros2"`` (Rosenbrock-W, order 2,
            L-stable, half the cost per substep); the Rosenbrock-W methods need
            ``jacobian_c`` and ``solve_c``.  ``"discrete"``: a discrete-time
            definition (a sampled controller, filter or source) stepped by ``update_c``.
        update_c: ``"discrete"`` only: body of ``int plant_update(double t, double h,
            const double *p, const double *u, double *x, char *msg)``, called once per
            ``fmi2DoStep(t, h)`` with the inputs at ``t``: it overwrites the states ``X_*``
            with their values at ``t + h``.  ``outputs_c`` then gives the outputs from the
            states and inputs at a communication point (recomputed after every input change,
            so an output declared ``feedthrough`` reads the inputs set at that point).
        jacobian_c: Rosenbrock-W only: body of ``int plant_jacobian(double t,
            const double *p, const double *u, const double *x, double hg,
            double *dx, double *w, char *msg)``, called once per substep at its
            start.  It must assign every ``DX_*`` exactly as ``derivatives_c``
            would (it is the first stage's evaluation, so work can be shared),
            and prepare the workspace ``w`` so that ``solve_c`` can apply
            ``(I - hg*J)^-1`` for some approximation ``J`` of the state Jacobian
            ``df/dx`` at ``x`` (any ``J`` keeps the method's order; ``J``
            should capture the stiff part, e.g. only a velocity block).
        solve_c: Rosenbrock-W only: body of ``int plant_solve(const double *p,
            const double *w, double *v, char *msg)``: overwrite the state-sized
            vector ``v`` with ``(I - hg*J)^-1 v``.
        workspace_size: number of doubles of the per-instance workspace ``w``
            seen by ``outputs_c``, ``jacobian_c`` and ``solve_c`` (zeroed at
            instantiation).  It is *not* part of the FMU state (not copied by
            fmi2GetFMUstate / serialisation), so it may only hold scratch data or
            caches whose use never changes a result, e.g. state-only terms that
            ``outputs_c`` computed at the end of a step, keyed by ``x`` and ``p``,
            for the next step's ``jacobian_c``.
        terminate_when_c: optional body of ``int plant_terminate(double t, const
            double *p, const double *u, const double *x, const double *y, char *msg)``,
            evaluated after every ``fmi2DoStep`` (outputs at the new time in ``y``):
            nonzero asks the importer to end the simulation.  The step then returns
            ``fmi2Discard`` with ``fmi2GetBooleanStatus(fmi2Terminated)`` true and
            ``fmi2GetRealStatus(fmi2LastSuccessfulTime)`` the step's end; ``msg`` (optional)
            is logged as the reason; further steps fail.
        value_references: ``"global"`` (default: value reference = position in
            ModelVariables - 1) or ``"per_type"`` (each FMI type numbered from 0, so an
            Integer may share its value reference with a Real).
        default_step: default communication step (s) for DefaultExperiment.
        stop_time: DefaultExperiment stopTime (s).
        author: modelDescription author attribute.
    """

    name: str
    description: str = ""
    variables: tuple[Variable, ...] = ()
    states: tuple[State, ...] = ()
    derivatives_c: str = ""
    outputs_c: str = ""
    initialize_c: str = ""
    helpers_c: str = ""
    internal_step: float = 1e-4
    integrator: str = "rk4"
    jacobian_c: str = ""
    solve_c: str = ""
    workspace_size: int = 0
    terminate_when_c: str = ""
    update_c: str = ""
    value_references: str = "global"
    default_step: float = 1e-3
    stop_time: float = 1.0
    author: str = ""

    def __post_init__(self) -> None:
        _check_ident(self.name, "Model")
        object.__setattr__(self, "variables", tuple(self.variables))
        object.__setattr__(self, "states", tuple(self.states))
        if not (self.internal_step > 0 and math.isfinite(self.internal_step)):
            raise DefinitionError("internal_step must be a positive finite number")
        if self.integrator not in INTEGRATORS:
            raise DefinitionError(f"{self.name}: integrator must be one of {INTEGRATORS}, got {self.integrator!r}")
        if self.integrator == DISCRETE:
            if not self.update_c.strip() or self.derivatives_c.strip():
                raise DefinitionError(f"{self.name}: a discrete definition needs update_c and no derivatives_c")
        elif self.update_c.strip():
            raise DefinitionError(f"{self.name}: update_c only applies to integrator={DISCRETE!r}")
        elif not self.states:
            raise DefinitionError(f"{self.name}: at least one state is required")
        if self.integrator in ROSENBROCK_INTEGRATORS:
            if not (self.jacobian_c.strip() and self.solve_c.strip()):
                raise DefinitionError(f"{self.name}: integrator {self.integrator!r} needs jacobian_c and solve_c")
        elif self.jacobian_c.strip() or self.solve_c.strip():
            raise DefinitionError(f"{self.name}: jacobian_c/solve_c only apply to the Rosenbrock-W integrators "
                                  f"{ROSENBROCK_INTEGRATORS}")
        if not isinstance(self.workspace_size, int) or self.workspace_size < 0:
            raise DefinitionError(f"{self.name}: workspace_size must be an int >= 0")
        if self.value_references not in VALUE_REFERENCE_MODES:
            raise DefinitionError(f"{self.name}: value_references must be one of {VALUE_REFERENCE_MODES}")
        if not self.derivatives_c.strip() and self.integrator != DISCRETE:
            raise DefinitionError(f"{self.name}: derivatives_c is required")
        names = [v.name for v in self.variables] + [s.name for s in self.states]
        if self.integrator != DISCRETE:
            names.append(INTERNAL_STEP_NAME)
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise DefinitionError(f"{self.name}: duplicate names {sorted(dup)}")
        inputs = {v.name for v in self.variables if v.causality == "input"}
        for v in self.variables:
            if isinstance(v.feedthrough, tuple):
                bad = set(v.feedthrough) - inputs
                if bad:
                    raise DefinitionError(f"{v.name}: feedthrough names unknown inputs {sorted(bad)}")

    def by_causality(self, causality: Causality) -> list[Variable]:
        """Variables with the given causality, in declaration order."""
        return [v for v in self.variables if v.causality == causality]

    def with_parameter_start(self, name: str, start: float | Sequence[float]) -> "PlantDefinition":
        """Copy of this definition with a parameter's (or input's) default changed."""
        found = False
        new_vars = []
        for v in self.variables:
            if v.name == name:
                found = True
                v = replace(v, start=start)
            new_vars.append(v)
        if not found:
            raise KeyError(name)
        return replace(self, variables=tuple(new_vars))


__all__ = [
    "Causality",
    "Variability",
    "Variable",
    "VariableType",
    "VARIABLE_TYPES",
    "VALUE_REFERENCE_MODES",
    "STRING_CAPACITY",
    "State",
    "PlantDefinition",
    "DefinitionError",
    "INTERNAL_STEP_NAME",
    "INTEGRATORS",
    "DISCRETE",
]
