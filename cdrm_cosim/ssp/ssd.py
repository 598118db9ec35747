"""The XML of an SSP 1.0 package: the system structure (``SystemStructure.ssd``), parameter sets
(``.ssv``) and parameter mappings (``.ssm``), written and read with :mod:`xml.etree.ElementTree`.

:class:`SystemStructure` is what both directions share: one system of FMU components, their
connectors, the connections, the parameter values bound to each component, the default
experiment and the step sizes. Reading (:func:`read_ssd`) resolves every parameter binding
(SSV file or inline, with an SSM mapping file or inline) into start values per component and
refuses what it does not support with a one-line :class:`ConfigError` naming the file, the
element and the reason. A package's sub-systems (``ssd:System`` inside the system) are read
flat: each FMU component inside the sub-system ``S`` is the component ``S_comp``, a connection
through a sub-system's connectors (at any depth, fanning out) is the connection from the
component that drives it to each component it reaches, an ``ssc:LinearTransformation`` on the
way gives the connection its factor and offset, and a sub-system's bindings reach its
components and connectors (an outer system's over an inner one's). Step sizes travel in the
Open Simulation Platform's annotations (``com.opensimulationplatform``: ``osp:StepSizeHint`` per
component, ``osp:FixedStepAlgorithm baseStepSize`` in the default experiment), which libcosim
reads; SSP 1.0 itself has no place for them. OMSimulator's ``oms:FixedStepMaster stepSize`` is
read as the base step too.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path, PurePosixPath
from typing import Union

from plant_models.datafiles import ConfigError

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
    "cdrm": "urn:cdrm-cosim:ssp",
}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)  # libcosim matches the prefixes literally (ssd:, ssc:, ssv:, osp:)

#: the ssd file of a package, and the component type of an FMU
SSD_NAME = "SystemStructure.ssd"
FMU_TYPE = "application/x-fmu-sharedlibrary"
OSP_ANNOTATION = "com.opensimulationplatform"
#: our own annotation: ``cdrm:FeedThrough`` marks a component whose outputs at a communication
#: point come from its inputs at that point (a controller), run so by our import
CDRM_ANNOTATION = "cdrm-cosim"
#: the parameter value types read and written (an ssv:Enumeration or ssv:Binary value is refused)
TYPES = ("Real", "Integer", "Boolean", "String")

Value = Union[float, int, bool, str]


def _q(name: str) -> str:
    """``"ssd:System"`` as ElementTree's ``{namespace}System``."""
    prefix, local = name.split(":")
    return f"{{{NS[prefix]}}}{local}"


def _shown(tag: str) -> str:
    """``{namespace}System`` as ``ssd:System`` (the element's name in messages)."""
    uri, _, local = tag[1:].partition("}") if tag.startswith("{") else ("", "", tag)
    prefix = next((p for p, u in NS.items() if u == uri), None)
    return f"{prefix}:{local}" if prefix else local


@dataclass(frozen=True)
class Connector:
    """A component's (or the system's) connector: ``kind`` input/output/parameter/…, ``type`` its
    SSP type (``Real``, ``Integer``, ``Boolean``, ``String`` written; any read, "" for none),
    ``unit`` its unit or None. The FMU's variables, not these, decide what an import connects."""

    name: str
    kind: str
    type: str
    unit: str | None = None


@dataclass(frozen=True)
class Component:
    """An FMU component: ``source`` its path inside the package, ``step_s`` its communication step
    (s, from the step-size annotation) or None, ``parameters`` its start values by variable name."""

    name: str
    source: str
    connectors: tuple[Connector, ...] = ()
    step_s: float | None = None
    parameters: dict[str, Value] = field(default_factory=dict)
    feedthrough: bool = False  #: its outputs at t from its inputs at t (``cdrm:FeedThrough``)
    #: its path in the ssd, ``S.comp`` inside the sub-system ``S`` ("" for one written here);
    #: ``name`` is then the block name ``S_comp``
    path: str = ""


@dataclass(frozen=True)
class Connection:
    """``start_element.start_connector -> end_element.end_connector``; an element of None is the
    system itself (an open connector of the system). The end receives ``factor`` · start +
    ``offset`` (an ``ssc:LinearTransformation``; 1 and 0 for a plain connection)."""

    start_element: str | None
    start_connector: str
    end_element: str | None
    end_connector: str
    factor: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class SystemStructure:
    """One system of FMU components (see the module docstring). ``connector_values``: the values
    parameter sets give the system's own connectors (a system input's value)."""

    name: str
    system: str
    components: tuple[Component, ...]
    connections: tuple[Connection, ...] = ()
    connectors: tuple[Connector, ...] = ()
    start_time: float = 0.0
    stop_time: float | None = None
    base_step_s: float | None = None
    connector_values: dict[str, Value] = field(default_factory=dict)


#: a connector while reading: (the path of its element from the top system, () for the top
#: system itself; the connector's name)
_Endpoint = tuple[tuple[str, ...], str]


@dataclass
class _Scope:
    """One system of the hierarchy while reading: its path, its connectors, its FMU components
    (name → block name) and its sub-systems (name → scope)."""

    path: tuple[str, ...]
    connectors: tuple[Connector, ...]
    components: dict[str, str] = field(default_factory=dict)
    systems: dict[str, "_Scope"] = field(default_factory=dict)


@dataclass(frozen=True)
class _Link:
    """An ``ssd:Connection`` into a connector: where it starts, its transformation and where
    it is (for messages)."""

    start: _Endpoint
    factor: float
    offset: float
    at: str


def _block_name(path: tuple[str, ...]) -> str | None:
    """The block of the component at ``path`` (``S_T_comp``); None for the top system."""
    return "_".join(path) or None


# --------------------------------------------------------------------------- units

#: the SI units as exponents of SSP's base units (kg, m, s, A, K, mol, cd, rad)
_UNITS = {"kg": {"kg": 1}, "m": {"m": 1}, "s": {"s": 1}, "A": {"A": 1}, "K": {"K": 1}, "mol": {"mol": 1},
          "cd": {"cd": 1}, "rad": {"rad": 1}, "N": {"kg": 1, "m": 1, "s": -2}, "W": {"kg": 1, "m": 2, "s": -3},
          "J": {"kg": 1, "m": 2, "s": -2}, "V": {"kg": 1, "m": 2, "s": -3, "A": -1}, "Hz": {"s": -1},
          "Pa": {"kg": 1, "m": -1, "s": -2}, "1": {}}
_FACTOR = re.compile(r"^([A-Za-z]+|1)(-?\d+)?$")


def unit_exponents(unit: str) -> dict[str, int] | None:
    """The base-unit exponents of an SI unit written as FMUs write them (``N.s/m``, ``m/s2``,
    ``kg.m2``), or None for a unit it cannot read."""
    numerator, *denominators = unit.split("/")
    if len(denominators) > 1 or not unit:
        return None
    total: dict[str, int] = {}
    for text, sign in [(numerator, 1)] + [(d, -1) for d in denominators]:
        for factor in text.split("."):
            match = _FACTOR.match(factor)
            if not match or match.group(1) not in _UNITS:
                return None
            power = sign * int(match.group(2) or 1)
            for base, exponent in _UNITS[match.group(1)].items():
                total[base] = total.get(base, 0) + power * exponent
    return {base: exponent for base, exponent in total.items() if exponent}


# --------------------------------------------------------------------------- writing

def _number(value: float) -> str:
    """A float as XML's xs:double, exactly (the shortest repr that reads back to it)."""
    return repr(float(value))


def _typed(parent: ET.Element, namespace: str, type_: str, **attributes: str) -> ET.Element:
    return ET.SubElement(parent, _q(f"{namespace}:{type_}"), {k: v for k, v in attributes.items() if v is not None})


def _annotations(parent: ET.Element, entries: list[tuple[str, str, dict[str, str]]]) -> None:
    """An ``ssd:Annotations`` (when there are ``entries``) with one ``ssc:Annotation`` per
    (annotation type, element tag ``prefix:Name``, its attributes)."""
    if entries:
        annotations = ET.SubElement(parent, _q("ssd:Annotations"))
        for type_, tag, attributes in entries:
            ET.SubElement(ET.SubElement(annotations, _q("ssc:Annotation"), type=type_), _q(tag), attributes)


def _connectors(parent: ET.Element, connectors: tuple[Connector, ...]) -> None:
    if not connectors:
        return
    element = ET.SubElement(parent, _q("ssd:Connectors"))
    for connector in connectors:
        item = ET.SubElement(element, _q("ssd:Connector"), name=connector.name, kind=connector.kind)
        _typed(item, "ssc", connector.type, unit=connector.unit if connector.type == "Real" else None)


def _bindings(parent: ET.Element, source: str | None) -> None:
    if source is not None:
        ET.SubElement(ET.SubElement(parent, _q("ssd:ParameterBindings")), _q("ssd:ParameterBinding"),
                      type="application/x-ssp-parameter-set", source=source)


def ssd_xml(structure: SystemStructure, bindings: dict[str, str]) -> bytes:
    """``SystemStructure.ssd`` of ``structure``; ``bindings``: the parameter-set file (a path in
    the package) bound to each component that has one."""
    root = ET.Element(_q("ssd:SystemStructureDescription"), version="1.0", name=structure.name,
                      generationTool="cdrm-cosim")
    system = ET.SubElement(root, _q("ssd:System"), name=structure.system)
    _connectors(system, structure.connectors)
    elements = ET.SubElement(system, _q("ssd:Elements"))
    for component in structure.components:
        item = ET.SubElement(elements, _q("ssd:Component"), name=component.name, type=FMU_TYPE,
                             source=component.source, implementation="CoSimulation")
        _connectors(item, component.connectors)
        _bindings(item, bindings.get(component.name))
        _annotations(item, ([(OSP_ANNOTATION, "osp:StepSizeHint", {"value": _number(component.step_s)})]
                            if component.step_s is not None else [])
                     + ([(CDRM_ANNOTATION, "cdrm:FeedThrough", {})] if component.feedthrough else []))
    if structure.connections:
        connections = ET.SubElement(system, _q("ssd:Connections"))
        for c in structure.connections:
            ET.SubElement(connections, _q("ssd:Connection"),
                          {k: v for k, v in (("startElement", c.start_element), ("startConnector", c.start_connector),
                                             ("endElement", c.end_element), ("endConnector", c.end_connector))
                           if v is not None})
    every = structure.connectors + tuple(c for component in structure.components for c in component.connectors)
    units = {unit: unit_exponents(unit) for unit in sorted({c.unit for c in every if c.unit})}
    if any(exponents is not None for exponents in units.values()):
        element = ET.SubElement(root, _q("ssd:Units"))  # (a unit it cannot decompose stays undeclared)
        for unit, exponents in units.items():
            if exponents is not None:
                ET.SubElement(ET.SubElement(element, _q("ssc:Unit"), name=unit), _q("ssc:BaseUnit"),
                              {base: str(exponent) for base, exponent in exponents.items()})
    experiment = ET.SubElement(root, _q("ssd:DefaultExperiment"), startTime=_number(structure.start_time),
                               **({"stopTime": _number(structure.stop_time)} if structure.stop_time is not None else {}))
    if structure.base_step_s is not None:
        annotation = ET.SubElement(ET.SubElement(experiment, _q("ssd:Annotations")), _q("ssc:Annotation"),
                                   type=OSP_ANNOTATION)
        ET.SubElement(ET.SubElement(annotation, _q("osp:Algorithm")), _q("osp:FixedStepAlgorithm"),
                      baseStepSize=_number(structure.base_step_s))
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


def _value_text(type_: str, value: Value) -> str:
    if type_ == "Real":
        return _number(value)
    if type_ == "Boolean":
        return "true" if value else "false"
    return str(int(value)) if type_ == "Integer" else str(value)


def ssv_xml(name: str, parameters: dict[str, tuple[str, Value]]) -> bytes:
    """A parameter set file: ``parameters`` maps each name to (type, value)."""
    root = ET.Element(_q("ssv:ParameterSet"), version="1.0", name=name)
    values = ET.SubElement(root, _q("ssv:Parameters"))
    for parameter, (type_, value) in parameters.items():
        _typed(ET.SubElement(values, _q("ssv:Parameter"), name=parameter), "ssv", type_, value=_value_text(type_, value))
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


# --------------------------------------------------------------------------- reading

class _Reader:
    """Reads one package's ssd and the parameter files it binds; errors name ``file`` (the
    package) and the element (``SystemStructure.ssd: ssd:Component 'plant'``)."""

    def __init__(self, archive: zipfile.ZipFile, file: Path):
        self.archive, self.file = archive, file
        #: what the systems read give, all levels together: the components (as blocks), their
        #: connectors by path, their start values by block, the connectors' values (from
        #: bindings) and the connection into each connector
        self.components: list[Component] = []
        self.component_connectors: dict[tuple[str, ...], tuple[Connector, ...]] = {}
        self.parameters: dict[str, dict[str, Value]] = {}
        self.values: dict[_Endpoint, Value] = {}
        self.drivers: dict[_Endpoint, _Link] = {}

    def fail(self, where: str, reason: str) -> ConfigError:
        return ConfigError(self.file, where, reason)

    def xml(self, member: str, where: str) -> ET.Element:
        """A member of the package parsed as XML."""
        try:
            data = self.archive.read(member)
        except KeyError:
            raise self.fail(where, f"{member!r} is not in the package") from None
        try:
            return ET.fromstring(data)
        except ET.ParseError as err:
            raise self.fail(member, f"not well-formed XML: {err}") from None

    def member(self, source: str, where: str) -> str:
        """A ``source`` attribute as a member name: a relative path inside the package."""
        path = PurePosixPath(source)
        if not source or "://" in source or source.startswith(("/", "file:")) or ".." in path.parts or "\\" in source:
            raise self.fail(where, f"source {source!r} is not a relative path inside the package (not supported)")
        return str(path)

    # -- the ssd ------------------------------------------------------------------------
    def structure(self) -> SystemStructure:
        root = self.xml(SSD_NAME, SSD_NAME)
        if root.tag != _q("ssd:SystemStructureDescription"):
            raise self.fail(SSD_NAME, f"the root element is {_shown(root.tag)}, not ssd:SystemStructureDescription "
                                      f"(SSP 1.0, namespace {NS['ssd']})")
        version = root.get("version", "")
        if not re.fullmatch(r"[12]\.\d+(-.*)?", version):
            raise self.fail(SSD_NAME, f"version {version!r} is not supported (SSP 1.x, or 2.x read by the 1.0 "
                                      "rules)")
        systems = root.findall(_q("ssd:System"))
        if len(systems) != 1:
            raise self.fail(SSD_NAME, f"needs one ssd:System, has {len(systems)}")
        system = systems[0]
        top = self.system(system, ())
        connections = self.resolved()
        start, stop, base_step = self.default_experiment(root, system)
        return SystemStructure(
            name=root.get("name", ""), system=system.get("name", ""),
            components=tuple(replace(c, parameters=self.parameters[c.name]) for c in self.components),
            connections=connections, connectors=top.connectors, start_time=start, stop_time=stop,
            base_step_s=base_step,
            connector_values={name: value for (path, name), value in self.values.items() if not path})

    @staticmethod
    def at(path: tuple[str, ...]) -> str:
        """Where the elements of the system at ``path`` are named: the top system's without it
        (messages stay short), a sub-system's as ``ssd:System 'S.T'``."""
        return f"{SSD_NAME}: ssd:System {'.'.join(path)!r}" if path else SSD_NAME

    def system(self, system: ET.Element, path: tuple[str, ...]) -> _Scope:
        """Read a system and, depth first, its sub-systems: their FMU components (as blocks
        named by their path), connections (:attr:`drivers`) and parameter bindings (an outer
        system's over an inner one's, a system's over its components' own)."""
        where = self.at(path)
        if system.find(_q("ssd:SignalDictionaries")) is not None:
            raise self.fail(f"{SSD_NAME}: ssd:System {'.'.join(path) or system.get('name')!r}",
                            "signal dictionaries (ssd:SignalDictionaries) are not supported")
        scope = _Scope(path, self.connectors(system, where))
        elements = system.find(_q("ssd:Elements"))
        for element in (elements if elements is not None else ()):
            name = element.get("name", "")
            if name in scope.components or name in scope.systems:
                raise self.fail(where, "two elements share a name")
            if element.tag == _q("ssd:System"):
                scope.systems[name] = self.system(element, path + (name,))
            else:
                scope.components[name] = self.component(element, path + (name,))
        self.connections(system, scope)
        for name, value in self.bindings(system, where).items():
            self.assign(scope, name, value)
        return scope

    def component(self, element: ET.Element, path: tuple[str, ...]) -> str:
        """Read an FMU component at ``path``; its block name (the path joined by ``_``)."""
        at = f"{SSD_NAME}: {_shown(element.tag)} {'.'.join(path)!r}"
        if element.tag != _q("ssd:Component"):
            raise self.fail(at, "not supported (an ssd:Elements entry must be an FMU ssd:Component or an ssd:System)")
        if element.get("type", FMU_TYPE) != FMU_TYPE:
            raise self.fail(at, f"component type {element.get('type')!r} is not supported (FMUs only: {FMU_TYPE})")
        if element.get("implementation", "any") == "ModelExchange":
            raise self.fail(at, "implementation 'ModelExchange' is not supported (co-simulation FMUs)")
        block = _block_name(path)
        clash = next((c.path for c in self.components if c.name == block), None)
        if clash is not None:
            raise self.fail(at, f"its block name {block!r} (a sub-system's component is named SYSTEM_COMPONENT) is "
                                f"that of ssd:Component {clash!r} too")
        connectors = self.connectors(element, at)
        self.components.append(Component(block, self.member(element.get("source", ""), at), connectors,
                                         self.step_hint(element, at), feedthrough=self.feedthrough(element),
                                         path=".".join(path)))
        self.component_connectors[path] = connectors
        self.parameters[block] = self.bindings(element, at)
        return block

    def assign(self, scope: _Scope, name: str, value: Value) -> None:
        """A value a system's binding gives: ``element.variable`` to a component's start values,
        ``system.name`` on to that sub-system, a connector's name to the connector."""
        element, dot, rest = name.partition(".")
        if dot and element in scope.components:
            self.parameters[scope.components[element]][rest] = value
        elif dot and element in scope.systems:
            self.assign(scope.systems[element], rest, value)
        elif any(c.name == name for c in scope.connectors):
            self.values[(scope.path, name)] = value
        # a parameter naming nothing of the system is ignored, as SSP lets tools do (libcosim too)

    def connectors(self, element: ET.Element, where: str) -> tuple[Connector, ...]:
        found = []
        for item in element.findall(f"{_q('ssd:Connectors')}/{_q('ssd:Connector')}"):
            name, kind = item.get("name", ""), item.get("kind", "")
            at = f"{where}: ssd:Connector {name!r}"
            if kind not in ("input", "output", "parameter", "calculatedParameter", "inout"):
                raise self.fail(at, f"kind {kind!r} is not one of input, output, parameter, calculatedParameter, inout")
            typed = [child for child in item if child.tag.startswith(f"{{{NS['ssc']}}}")]
            type_name = _shown(typed[0].tag).split(":")[1] if typed else ""
            found.append(Connector(name, kind, type_name, typed[0].get("unit") if typed else None))
        return tuple(found)

    def step_hint(self, element: ET.Element, where: str) -> float | None:
        hint = element.find(f"{_q('ssd:Annotations')}/{_q('ssc:Annotation')}[@type='{OSP_ANNOTATION}']/"
                            f"{_q('osp:StepSizeHint')}")
        return None if hint is None else self.seconds(hint.get("value"), f"{where}: osp:StepSizeHint")

    @staticmethod
    def feedthrough(element: ET.Element) -> bool:
        """Whether the component carries our ``cdrm:FeedThrough`` annotation."""
        return element.find(f"{_q('ssd:Annotations')}/{_q('ssc:Annotation')}[@type='{CDRM_ANNOTATION}']/"
                            f"{_q('cdrm:FeedThrough')}") is not None

    def seconds(self, text: str | None, where: str) -> float:
        try:
            value = float(text)
        except (TypeError, ValueError):
            raise self.fail(where, f"expected a time in s, got {text!r}") from None
        if not (math.isfinite(value) and value >= 0):
            raise self.fail(where, f"expected a finite time >= 0 s, got {text!r}")
        return value

    def connections(self, system: ET.Element, scope: _Scope) -> None:
        """A system's connections as links into :attr:`drivers` (one driver per connector)."""
        where = self.at(scope.path)
        for item in system.findall(f"{_q('ssd:Connections')}/{_q('ssd:Connection')}"):
            ends = [(item.get(f"{side}Element") or None, item.get(f"{side}Connector", "")) for side in ("start", "end")]
            at = f"{where}: ssd:Connection {'.'.join(filter(None, ends[0]))} -> {'.'.join(filter(None, ends[1]))}"
            (start, start_type), (end, end_type) = (self.endpoint(scope, element, connector, at)
                                                    for element, connector in ends)
            factor, offset = self.transformation(item, at, end_type or start_type)
            if end in self.drivers:
                raise self.fail(at, f"{self.label(end)} is driven by two connections "
                                    f"(the other: {self.drivers[end].at.rpartition(': ')[2]})")
            self.drivers[end] = _Link(start, factor, offset, at)

    def endpoint(self, scope: _Scope, element: str | None, connector: str, at: str) -> tuple[_Endpoint, str]:
        """A connection end in ``scope`` as an endpoint, with its connector's SSP type."""
        if element is None:
            known, path = scope.connectors, scope.path
        elif element in scope.components:
            path = scope.path + (element,)
            known = self.component_connectors[path]
        elif element in scope.systems:
            known, path = scope.systems[element].connectors, scope.path + (element,)
        else:
            raise self.fail(at, f"no element {element!r} in the system")
        found = next((c for c in known if c.name == connector), None)
        if found is None:
            owner = "the system" if element is None else f"element {element!r}"
            raise self.fail(at, f"{owner} has no connector {connector!r}")
        return (path, connector), found.type

    def transformation(self, connection: ET.Element, at: str, type_: str) -> tuple[float, float]:
        """(factor, offset) of a connection's ``ssc:LinearTransformation`` ((1, 0) without one);
        a mapping transformation, or a linear one on a connector not Real, is refused."""
        factor, offset = 1.0, 0.0
        for child in connection:
            if child.tag in (_q("ssd:ConnectionGeometry"), _q("ssd:Annotations")):
                continue
            if child.tag != _q("ssc:LinearTransformation"):
                raise self.fail(at, f"{_shown(child.tag)} is not supported (a connection copies values unchanged or "
                                    "through an ssc:LinearTransformation)")
            if type_ not in ("Real", ""):
                raise self.fail(at, f"ssc:LinearTransformation on a {type_} connector is not supported (Real only)")
            factor = self.value("Real", child.get("factor", "1"), at)
            offset = self.value("Real", child.get("offset", "0"), at)
        return factor, offset

    @staticmethod
    def label(endpoint: _Endpoint) -> str:
        """An endpoint as the ssd names it: ``S.comp.u``, ``S.u``, or the top system's ``u``."""
        return ".".join(endpoint[0] + (endpoint[1],))

    def resolved(self) -> tuple[Connection, ...]:
        """The connections into component connectors and the top system's connectors, each
        traced back through the sub-systems' connectors to a component or top-system connector
        (the transformations on the way composed). A connector with a value (a sub-system's
        without a driver, or the top system's) gives it, transformed, as the start value of the
        component inputs it reaches."""
        found = []
        for end, link in self.drivers.items():
            if end[0] and end[0] not in self.component_connectors:
                continue  # a sub-system's connector: passed through
            source, factor, offset = self.traced(end, link)
            value = self.values.get(source)
            if end[0] and value is not None:  # a connector's value wins over the bindings of what it drives
                transformed = value if (factor, offset) == (1.0, 0.0) else factor * value + offset
                self.parameters[_block_name(end[0])][end[1]] = transformed
            if source[0] in self.component_connectors or not source[0]:
                found.append(Connection(_block_name(source[0]), source[1], _block_name(end[0]), end[1], factor, offset))
        return tuple(found)

    def traced(self, end: _Endpoint, link: _Link) -> tuple[_Endpoint, float, float]:
        """What drives ``end`` (through ``link``) past the sub-systems' connectors: a component's
        or the top system's connector, or a sub-system connector with a value and no driver;
        with the transformations on the way composed into one (factor, offset)."""
        factor, offset, source, seen = link.factor, link.offset, link.start, [end]
        while source[0] and source[0] not in self.component_connectors:
            if source in seen:
                raise self.fail(link.at, "a cycle of pass-through connectors: "
                                         + " -> ".join(self.label(e) for e in seen[seen.index(source):] + [source]))
            seen.append(source)
            upstream = self.drivers.get(source)
            if upstream is None:
                if source not in self.values:
                    raise self.fail(f"{self.at(source[0])}: ssd:Connector {source[1]!r}",
                                    f"drives {self.label(end)} but is driven by nothing and has no value")
                return source, factor, offset
            factor, offset, source = factor * upstream.factor, factor * upstream.offset + offset, upstream.start
        return source, factor, offset

    def default_experiment(self, root: ET.Element, system: ET.Element) -> tuple[float, float | None, float | None]:
        """Start and stop time (s) and the base step (s) or None."""
        experiment = root.find(_q("ssd:DefaultExperiment"))
        where = f"{SSD_NAME}: ssd:DefaultExperiment"
        start, stop, step = 0.0, None, None
        if experiment is not None:
            if experiment.get("startTime") is not None:
                start = self.seconds(experiment.get("startTime"), where)
            if experiment.get("stopTime") is not None:
                stop = self.seconds(experiment.get("stopTime"), where)
            algorithm = experiment.find(f"{_q('ssd:Annotations')}/{_q('ssc:Annotation')}[@type='{OSP_ANNOTATION}']/"
                                        f"{_q('osp:Algorithm')}/{_q('osp:FixedStepAlgorithm')}")
            if algorithm is not None:
                step = self.seconds(algorithm.get("baseStepSize"), f"{where}: osp:FixedStepAlgorithm")
        master = system.find(f".//{_q('oms:FixedStepMaster')}")
        if step is None and master is not None:
            step = self.seconds(master.get("stepSize"), f"{SSD_NAME}: oms:FixedStepMaster")
        return start, stop, step

    # -- parameters ---------------------------------------------------------------------
    def bindings(self, element: ET.Element, where: str) -> dict[str, Value]:
        """The values an element's parameter bindings give, by name (later bindings win)."""
        values: dict[str, Value] = {}
        for binding in element.findall(f"{_q('ssd:ParameterBindings')}/{_q('ssd:ParameterBinding')}"):
            at = f"{where}: ssd:ParameterBinding"
            if binding.get("type", "application/x-ssp-parameter-set") != "application/x-ssp-parameter-set":
                raise self.fail(at, f"parameter source type {binding.get('type')!r} is not supported (SSV only)")
            inline = binding.find(f"{_q('ssd:ParameterValues')}/{_q('ssv:ParameterSet')}")
            if binding.get("source") is not None:
                member = self.member(binding.get("source"), at)
                parameter_set, at = self.xml(member, at), f"{member}: ssv:ParameterSet"
            elif inline is not None:
                parameter_set = inline
            else:
                raise self.fail(at, "neither a source nor inline ssd:ParameterValues")
            parameters = self.parameter_set(parameter_set, at)
            prefix = binding.get("prefix", "")
            parameters = {name[len(prefix):]: value for name, value in parameters.items() if name.startswith(prefix)}
            mapping = binding.find(_q("ssd:ParameterMapping"))
            if mapping is not None:
                parameters = self.mapped(parameters, mapping, where)
            values.update({name: value for name, (_type, value) in parameters.items()})
        return values

    def parameter_set(self, root: ET.Element, where: str) -> dict[str, tuple[str, Value]]:
        if root.tag != _q("ssv:ParameterSet"):
            raise self.fail(where, f"the root element is {_shown(root.tag)}, not ssv:ParameterSet")
        found: dict[str, tuple[str, Value]] = {}
        for item in root.findall(f"{_q('ssv:Parameters')}/{_q('ssv:Parameter')}"):
            name = item.get("name", "")
            at = f"{where}: ssv:Parameter {name!r}"
            typed = [child for child in item if child.tag.startswith(f"{{{NS['ssv']}}}")]
            if not typed:
                raise self.fail(at, "has no value (ssv:Real, ssv:Integer, ssv:Boolean or ssv:String)")
            type_name = _shown(typed[0].tag).split(":")[1]
            if type_name not in TYPES:
                raise self.fail(at, f"ssv:{type_name} values are not supported (Real, Integer, Boolean, String)")
            found[name] = (type_name, self.value(type_name, typed[0].get("value"), at))
        return found

    def value(self, type_: str, text: str | None, where: str) -> Value:
        try:
            if type_ == "Real":
                return float(text)
            if type_ == "Integer":
                return int(text)
            if type_ == "Boolean":
                return {"true": True, "false": False, "1": True, "0": False}[text.strip()]
        except (TypeError, ValueError, KeyError, AttributeError):
            raise self.fail(where, f"{text!r} is not an xs:{type_.lower() if type_ != 'Real' else 'double'}") from None
        if text is None:
            raise self.fail(where, "has no value attribute")
        return text

    def mapped(self, parameters: dict[str, tuple[str, Value]], mapping: ET.Element,
               where: str) -> dict[str, tuple[str, Value]]:
        """``parameters`` renamed (and transformed) by an SSM mapping: each entry gives its target the
        value of its source (one source may feed several targets); a parameter it does not map
        keeps its name."""
        at = f"{where}: ssd:ParameterMapping"
        if mapping.get("source") is not None:
            member = self.member(mapping.get("source"), at)
            root, at = self.xml(member, at), member
        else:
            root = mapping.find(_q("ssm:ParameterMapping"))
        if root is None or root.tag != _q("ssm:ParameterMapping"):
            raise self.fail(at, "no ssm:ParameterMapping (a source file or inline)")
        targets: dict[str, tuple[str, Value]] = {}
        for entry in root.findall(_q("ssm:MappingEntry")):
            source, target = entry.get("source", ""), entry.get("target", "")
            entry_at = f"{at}: ssm:MappingEntry {source!r}"
            if source not in parameters:
                continue  # a mapping may name parameters this set does not give
            type_, value = parameters[source]
            transformations = [child for child in entry if child.tag.startswith(f"{{{NS['ssc']}}}")]
            for transformation in transformations:
                if transformation.tag != _q("ssc:LinearTransformation") or type_ != "Real":
                    raise self.fail(entry_at, f"{_shown(transformation.tag)} on a {type_} parameter is not supported "
                                              "(ssc:LinearTransformation of Real values only)")
                factor = self.value("Real", transformation.get("factor", "1"), entry_at)
                offset = self.value("Real", transformation.get("offset", "0"), entry_at)
                value = value * factor + offset
            targets[target] = (type_, value)
        sources = {entry.get("source") for entry in root.findall(_q("ssm:MappingEntry"))}
        return {**{name: value for name, value in parameters.items() if name not in sources}, **targets}


def read_ssd(archive: zipfile.ZipFile, file: Path) -> SystemStructure:
    """The system structure of the package ``archive`` (the file ``file``), flattened (see the
    module docstring), every parameter binding resolved into start values (:class:`Component`
    ``parameters``, with the values system connectors give the inputs they drive; the top
    system's ``connector_values``); :class:`ConfigError` for what is not supported."""
    return _Reader(archive, file).structure()
