"""An experiment's FMU blocks as an SSP 1.0 package (docs/ssp.md).

Every block that is an :class:`~cdrm_cosim.blocks.fmu_block.FmuBlock` (a generated plant, a
foreign ``fmu = "…"`` block, any block with an FMU form) becomes a component whose source is
its FMU file, copied into ``resources/NAME.fmu``; its connectors are the FMU's inputs, outputs
and parameters. A connection between two FMU blocks becomes one connection per element
(``q[1] -> q[1]``…: SSP connectors are scalars). A connection to or from any other block (a
Python block) becomes an open connector of the system, named after the block outside
(``controller_command``) for a system input and after the FMU output (``plant_position``)
for a system output; those blocks are left out and listed. Each component's start values go
to ``resources/NAME.ssv``, bound to it (libcosim reads component bindings only and ignores
a binding's prefix, so one set per component is the form every tool reads alike). The
communication step of each FMU is an ``osp:StepSizeHint``, the base tick an
``osp:FixedStepAlgorithm`` in the default experiment, whose stop time is the duration.
"""

from __future__ import annotations

import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from cdrm_cosim.blocks.base import Block
from cdrm_cosim.blocks.fmu_block import FmuBlock
from cdrm_cosim.errors import UsageError
from cdrm_cosim.loading.experiment import Experiment
from cdrm_cosim.orchestrator.schedule import Connection as PortConnection
from cdrm_cosim.ssp.ssd import SSD_NAME, Component, Connection, Connector, SystemStructure, ssd_xml, ssv_xml

#: FMI 2.0 / 3.0 variable types as SSP connector types (others have no connector)
_SSP_TYPES = {"Real": "Real", "Float64": "Real", "Float32": "Real", "Boolean": "Boolean", "String": "String",
              "Integer": "Integer", "Enumeration": "Integer",
              **{f"{s}Int{b}": "Integer" for s in ("", "U") for b in (8, 16, 32, 64)}}


#: the date of every member of a written package (zip's earliest)
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


@dataclass(frozen=True)
class ExportedSsp:
    """What :func:`export_ssp` wrote: the package, its components and the blocks left out
    (name → why)."""

    path: Path
    components: tuple[str, ...]
    connections: int
    left_out: dict[str, str]


def _blocks_and_connections(experiment: Experiment) -> tuple[dict[str, Block], list[PortConnection]]:
    """Every block (a source copied into several parts once) and every connection."""
    blocks: dict[str, Block] = {}
    connections: list[PortConnection] = []
    for part in experiment.parts:
        for name, block in part.simulation.blocks.items():
            blocks.setdefault(name, block)
        connections += [c for c in part.simulation.connections if c not in connections]
    return blocks, connections


def _connector(variable, kind: str, name: str | None = None) -> Connector:
    type_ = _SSP_TYPES[variable.type]
    return Connector(name or variable.name, kind, type_, (variable.unit or None) if type_ == "Real" else None)


def _connectors(block: FmuBlock) -> tuple[Connector, ...]:
    """The FMU's inputs, outputs and parameters that SSP 1.0 can name (scalars of its types)."""
    return tuple(_connector(v, v.causality) for v in block.model_description.modelVariables
                 if v.causality in ("input", "output", "parameter") and v.type in _SSP_TYPES
                 and not getattr(v, "dimensions", None))


def _elements(block: FmuBlock, port: str, inputs: bool) -> list:
    """The FMU variables of a port, element by element; UsageError for an FMI 3.0 array port."""
    ports = block.input_ports if inputs else block.output_ports
    names = next(p for p in ports if p.name == port).element_names()
    if any(name not in block.variables or getattr(block.variables[name], "dimensions", None) for name in names):
        raise UsageError(f"block {block.name!r}: port {port!r} is an FMI 3.0 array variable; SSP 1.0 connectors are "
                         "scalars (export the FMI 2.0 form of the FMU)")
    return [block.variables[name] for name in names]


def _start_values(block: FmuBlock) -> dict[str, tuple[str, object]]:
    values = {}
    for name, value in block.start_values.items():
        variable = block.variables[name]
        if isinstance(value, (list, tuple)) or variable.type not in _SSP_TYPES:
            raise UsageError(f"block {block.name!r}: start value {name!r} ({variable.type}"
                             f"{' array' if isinstance(value, (list, tuple)) else ''}) has no SSP 1.0 parameter form")
        type_ = _SSP_TYPES[variable.type]
        values[name] = (type_, {"Real": float, "Integer": int, "Boolean": bool, "String": str}[type_](value))
    return values


def system_structure(experiment: Experiment) -> tuple[SystemStructure, dict[str, FmuBlock], dict[str, str]]:
    """The experiment's FMU blocks as a system structure (sources ``resources/NAME.fmu``, no
    parameters: :func:`export_ssp` writes those), the FMU blocks by name and the blocks left out
    with the reason."""
    blocks, port_connections = _blocks_and_connections(experiment)
    fmus = {name: block for name, block in blocks.items() if isinstance(block, FmuBlock)}
    left_out = {name: f"not an FMU block ({type(block).__name__})" for name, block in blocks.items() if name not in fmus}
    for block in fmus.values():
        if block.offset_ns:
            raise UsageError(f"block {block.name!r}: an offset ({block.offset_ns / 1e9:g} s) has no SSP 1.0 form")
    connections: list[Connection] = []
    system_connectors: dict[str, Connector] = {}
    for c in port_connections:
        source, target = fmus.get(c.source), fmus.get(c.target)
        if source is None and target is None:
            continue
        outputs = _elements(source, c.source_port, False) if source else None
        inputs = _elements(target, c.target_port, True) if target else None
        for k in range(len(outputs or inputs)):
            if outputs and inputs:
                connections.append(Connection(c.source, outputs[k].name, c.target, inputs[k].name))
            elif outputs:  # into a left-out block: an output of the system, named after the FMU output
                name = f"{c.source}_{outputs[k].name}"
                system_connectors[name] = _connector(outputs[k], "output", name)
                connection = Connection(c.source, outputs[k].name, None, name)
                if connection not in connections:
                    connections.append(connection)
            else:  # from a left-out block: an input of the system, named after that block's output
                name = f"{c.source}_{c.source_port}" + (f"[{k + 1}]" if len(inputs) > 1 else "")
                system_connectors[name] = _connector(inputs[k], "input", name)
                connections.append(Connection(None, name, c.target, inputs[k].name))
    components = tuple(Component(name, f"resources/{name}.fmu", _connectors(block), block.period_ns / 1e9,
                                 feedthrough=block.feedthrough) for name, block in fmus.items())
    name = experiment.spec.experiment.name
    structure = SystemStructure(name=name, system=name, components=components, connections=tuple(connections),
                                connectors=tuple(system_connectors.values()), start_time=0.0,
                                stop_time=experiment.duration_ns / 1e9, base_step_s=experiment.tick_ns / 1e9)
    return structure, fmus, left_out


def export_ssp(experiment: Experiment, out: Path) -> ExportedSsp:
    """Write ``out`` (an .ssp file, replaced atomically): see the module docstring."""
    structure, fmus, left_out = system_structure(experiment)
    if not fmus:
        raise UsageError(f"{experiment.path}: the experiment has no FMU block to export")
    out = Path(out)
    if not out.parent.is_dir():
        raise UsageError(f"--out: directory {out.parent} does not exist")
    bindings, parameter_sets = {}, {}
    for name, block in fmus.items():
        values = _start_values(block)
        if values:
            bindings[name] = f"resources/{name}.ssv"
            parameter_sets[bindings[name]] = ssv_xml(f"{name}_start_values", values)
    handle, temporary = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".part")
    os.close(handle)
    try:
        members = {SSD_NAME: ssd_xml(structure, bindings),
                   **{c.source: fmus[c.name].path.read_bytes() for c in structure.components}, **parameter_sets}
        with zipfile.ZipFile(temporary, "w") as archive:
            for member, data in members.items():  # a fixed date: the same experiment gives the same bytes
                archive.writestr(zipfile.ZipInfo(member, date_time=_ZIP_DATE), data, zipfile.ZIP_DEFLATED)
        os.replace(temporary, out)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
    return ExportedSsp(out, tuple(fmus), len(structure.connections), left_out)
