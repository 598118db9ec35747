"""Value-reference layout and FMI 2.0 ``modelDescription.xml`` generation.

Layout (shared with the C generator so both agree on value references):
ModelVariables are, in order, the definition's variables (arrays expanded to
``name[1]..name[n]``), then the ``internal_step`` parameter (not of a discrete definition), then the states
(exposed as calculated locals).  The value reference of a scalar is its
0-based position in that list; its ModelVariables index is that plus one.

Each scalar lives in one C array: ``p`` (parameters, ``internal_step`` last),
``u`` (inputs), ``y`` (outputs), ``l`` (locals) or ``x`` (states); Integer and Boolean
variables too (as doubles), String parameters in the wrapper's string table ``s``.
With ``value_references="per_type"`` each FMI type numbers its value references from 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from .definition import DISCRETE, INTERNAL_STEP_NAME, PlantDefinition, State, Variable, element_units
from .units import BASE_KEYS, parse_unit

GUID_PLACEHOLDER = "@@FMUGEN_GUID@@"
SOURCE_FILES = ("fmugen_fmi2.c",)

_KIND = {"parameter": "p", "input": "u", "output": "y", "local": "l"}


@dataclass(frozen=True)
class Scalar:
    """One FMU scalar variable and where it lives on the C side."""

    name: str  # FMU name, e.g. "q[2]"
    vr: int  # value reference (0-based ModelVariables position)
    kind: str  # "p", "u", "y", "l" or "x"
    offset: int  # index into the C array of that kind
    causality: str
    variability: str
    unit: str
    start: float | None
    description: str
    tunable: bool  # settable after initialization (tunable params and inputs)
    type: str = "Real"  # FMI type: Real, Integer, Boolean or String
    index: int = 0  # 1-based ModelVariables index


@dataclass(frozen=True)
class Block:
    """A named (possibly array) quantity in one C array: for accessor macros."""

    name: str
    kind: str
    offset: int
    size: int


class Layout:
    """Value references and C-array offsets for a :class:`PlantDefinition`."""

    def __init__(self, defn: PlantDefinition):
        self.defn = defn
        self.scalars: list[Scalar] = []
        self.blocks: list[Block] = []
        self.counts = {"p": 0, "u": 0, "y": 0, "l": 0, "x": 0, "s": 0}
        self._per_type = defn.value_references == "per_type"
        self._next_vr: dict[str, int] = {}
        for v in defn.variables:
            kind = "s" if v.type == "String" else _KIND[v.causality]
            self._add(v, kind, v.causality, v.variability, v.start)
        #: offset of ``internal_step`` in ``p`` (-1: a discrete definition has none)
        self.internal_step_offset = -1
        if defn.integrator != DISCRETE:
            step = Variable(
                INTERNAL_STEP_NAME,
                "parameter",
                "tunable",
                unit="s",
                start=defn.internal_step,
                description=(f"Maximum {defn.integrator.upper()} substep length; each doStep uses "
                             "ceil(H/internal_step) equal substeps"),
            )
            self._add(step, "p", "parameter", "tunable", step.start)
            self.internal_step_offset = self.counts["p"] - 1
        for s in defn.states:
            self._add(s, "x", "local", "discrete" if defn.integrator == DISCRETE else "continuous", s.start)

    def _add(self, v: Variable | State, kind: str, causality: str, variability: str, starts) -> None:
        off0 = self.counts[kind]
        self.blocks.append(Block(v.name, kind, off0, v.size))
        has_start = kind in ("p", "u", "s")
        tunable = kind == "u" or (kind == "p" and variability == "tunable")
        units = element_units(v.unit, v.size, v.name)
        vtype = getattr(v, "type", "Real")
        for i, nm in enumerate(v.scalar_names):
            key = vtype if self._per_type else ""
            vr = self._next_vr.get(key, 0)
            self._next_vr[key] = vr + 1
            self.scalars.append(
                Scalar(
                    name=nm,
                    vr=vr,
                    kind=kind,
                    offset=off0 + i,
                    causality=causality,
                    variability=variability,
                    unit=units[i],
                    start=starts[i] if has_start else None,
                    description=v.description,
                    tunable=tunable,
                    type=vtype,
                    index=len(self.scalars) + 1,
                )
            )
        self.counts[kind] += v.size

    def starts(self, kind: str) -> list[float]:
        """Start values of the C array ``kind`` ("p", "u" or "x")."""
        if kind == "x":
            out: list[float] = []
            for s in self.defn.states:
                out.extend(s.start)
            return out
        return [s.start for s in self.scalars if s.kind == kind]  # type: ignore[misc]

    def output_dependencies(self, v: Variable) -> list[int]:
        """ModelVariables indices (1-based) of the inputs output ``v`` depends on."""
        if v.feedthrough is False:
            return []
        names = None if v.feedthrough is True else set(v.feedthrough)
        inputs = [b.name for b in self.blocks if b.kind == "u"]
        wanted = inputs if names is None else [n for n in inputs if n in names]
        return [s.index for s in self.scalars if s.kind == "u" and s.name.split("[")[0] in wanted]


def _fmt(x: float) -> str:
    return repr(float(x))


def _start_attr(s: Scalar) -> str:
    if s.start is None:
        return ""
    if s.type == "String":
        return f" start={quoteattr(s.start)}"
    if s.type == "Integer":
        return f' start="{int(s.start)}"'
    if s.type == "Boolean":
        return f' start="{"true" if s.start else "false"}"'
    return f' start="{_fmt(s.start)}"'


def _common_sections(defn: PlantDefinition, lay: Layout) -> list[str]:
    """UnitDefinitions (the units of all scalars), LogCategories and DefaultExperiment: the
    same text in FMI 2.0 and 3.0."""
    units: dict[str, dict] = {}
    for s in lay.scalars:
        pu = parse_unit(s.unit)
        if pu is not None:
            units[pu.name] = {"factor": pu.factor, "exps": pu.exponents}
    o: list[str] = []
    if units:
        o.append("  <UnitDefinitions>")
        for name in sorted(units):
            u = units[name]
            attrs = "".join(f' {k}="{u["exps"][k]}"' for k in BASE_KEYS if k in u["exps"])
            if u["factor"] != 1.0:
                attrs += f' factor="{_fmt(u["factor"])}"'
            o.append(f"    <Unit name={quoteattr(name)}><BaseUnit{attrs}/></Unit>")
        o.append("  </UnitDefinitions>")
    o.append("  <LogCategories>")
    if defn.terminate_when_c.strip():
        o.append('    <Category name="logStatusDiscard" description="Termination requests (always logged)"/>')
    o.append('    <Category name="logStatusError" description="Errors (always logged)"/>')
    o.append('    <Category name="logInfo" description="Informational messages (only with loggingOn)"/>')
    o.append("  </LogCategories>")
    o.append(
        f'  <DefaultExperiment startTime="0.0" stopTime="{_fmt(defn.stop_time)}"'
        f' stepSize="{_fmt(defn.default_step)}"/>'
    )
    return o


def model_description_xml(defn: PlantDefinition, layout: Layout | None = None, guid: str = GUID_PLACEHOLDER,
                          generator_version: str = "") -> str:
    """Return modelDescription.xml text (with ``guid`` substituted)."""
    lay = layout or Layout(defn)
    o: list[str] = ['<?xml version="1.0" encoding="UTF-8"?>']
    o.append(
        "<fmiModelDescription"
        ' fmiVersion="2.0"'
        f" modelName={quoteattr(defn.name)}"
        f' guid="{guid}"'
        f" description={quoteattr(defn.description)}"
        + (f" author={quoteattr(defn.author)}" if defn.author else "")
        + f" generationTool={quoteattr('cdrm-cosim fmugen ' + generator_version)}"
        ' variableNamingConvention="structured"'
        ' numberOfEventIndicators="0">'
    )
    o.append(
        f'  <CoSimulation modelIdentifier="{defn.name}"'
        ' needsExecutionTool="false"'
        f' canHandleVariableCommunicationStepSize="{str(defn.integrator != DISCRETE).lower()}"'
        ' canInterpolateInputs="false"'
        ' maxOutputDerivativeOrder="0"'
        ' canRunAsynchronuously="false"'
        ' canBeInstantiatedOnlyOncePerProcess="false"'
        ' canNotUseMemoryManagementFunctions="true"'
        ' canGetAndSetFMUstate="true"'
        ' canSerializeFMUstate="true"'
        ' providesDirectionalDerivative="false">'
    )
    o.append("    <SourceFiles>")
    for f in SOURCE_FILES:
        o.append(f'      <File name="{f}"/>')
    o.append("    </SourceFiles>")
    o.append("  </CoSimulation>")
    o.extend(_common_sections(defn, lay))
    o.append("  <ModelVariables>")
    for s in lay.scalars:
        attrs = (
            f"name={quoteattr(s.name)} valueReference=\"{s.vr}\""
            f' causality="{s.causality}" variability="{s.variability}"'
        )
        # FMI 2.0 table of initial: parameters "exact"; inputs take no initial
        # attribute (only a start); outputs/locals here are "calculated".
        if s.kind in ("p", "s"):
            attrs += ' initial="exact"'
        elif s.kind != "u":
            attrs += ' initial="calculated"'
        if s.description:
            attrs += f" description={quoteattr(s.description)}"
        real = f"<{s.type}" + _start_attr(s)
        if s.type == "Real" and parse_unit(s.unit) is not None:
            real += f" unit={quoteattr(s.unit)}"
        real += "/>"
        o.append(f"    <!-- {s.index} -->")
        o.append(f"    <ScalarVariable {attrs}>{real}</ScalarVariable>")
    o.append("  </ModelVariables>")
    o.append("  <ModelStructure>")
    outs: list[tuple[int, list[int]]] = []
    for v in defn.by_causality("output"):
        deps = lay.output_dependencies(v)
        for s in lay.scalars:
            if s.kind == "y" and s.name.split("[")[0] == v.name:
                outs.append((s.index, deps))
    outs.sort()
    if outs:
        o.append("    <Outputs>")
        for idx, deps in outs:
            d = " ".join(str(i) for i in deps)
            k = " ".join("dependent" for _ in deps)
            o.append(f'      <Unknown index="{idx}" dependencies="{d}" dependenciesKind="{k}"/>')
        o.append("    </Outputs>")
        # Outputs are initial="calculated": all are initial unknowns.  The
        # dependencies attribute is omitted (= may depend on all knowns).
        o.append("    <InitialUnknowns>")
        for idx, _ in outs:
            o.append(f'      <Unknown index="{idx}"/>')
        o.append("    </InitialUnknowns>")
    o.append("  </ModelStructure>")
    o.append("</fmiModelDescription>")
    return "\n".join(o) + "\n"


__all__ = ["Layout", "Scalar", "Block", "model_description_xml", "GUID_PLACEHOLDER", "SOURCE_FILES"]
