"""An SSP package as an experiment table (docs/ssp.md): what ``cdrm-cosim run X.ssp`` runs, and
what ``ssp = "X.ssp"`` at the top of an experiment file adds to it.

Each FMU component becomes a block ``fmu = "<its FMU, extracted>"`` (a component inside the
sub-system ``S`` the block ``S_comp``: :mod:`cdrm_cosim.ssp.ssd` reads the package flat) whose
start values are the parameter values bound to it (the system's bindings over the component's
own); the connections between components become connections of whole ports (an array port
``q`` is the connectors ``q[1]..q[n]``, joined element k to element k); a system connector's
value becomes the start value of what it drives (an input without a connection keeps it). A
connection with an ``ssc:LinearTransformation`` goes through a ``linear`` block
(:mod:`cdrm_cosim.blocks.generic.linear`, feed-through, at the receiving block's step) named
``TARGET_PORT_linear``: the input receives factor · u + offset at the communication point at
which a plain connection delivers u.
The step of a component is the experiment's ``[blocks.NAME] period``, else its
``osp:StepSizeHint``, else the system's base step (``osp:FixedStepAlgorithm`` or
OMSimulator's ``oms:FixedStepMaster``), else a one-line error; the duration is the
experiment's, else the default experiment's stop time. From there on the experiment is
loaded and run as any other (:func:`cdrm_cosim.loading.experiment.load_experiment`).
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import tempfile
import zipfile
from pathlib import Path

from fmpy import read_model_description

from cdrm_cosim.blocks.fmu_block import group_ports
from cdrm_cosim.ssp.ssd import SSD_NAME, Component, Connection, SystemStructure, read_ssd
from plant_models.datafiles import ConfigError, deep_merge, valid_name

#: where the FMUs of an imported package are extracted, one directory per package content
CACHE = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "cdrm-cosim" / "ssp"
#: the port names a connection can name (as :mod:`cdrm_cosim.loading.experiment` parses them)
_PORT = re.compile(r"^[A-Za-z_](?:[\w.]*\w)?$")


def _extracted(archive: zipfile.ZipFile, ssp: Path, members: list[str]) -> Path:
    """The package's ``members`` extracted once into the cache (keyed by the file's content)."""
    digest = hashlib.sha256(ssp.read_bytes()).hexdigest()[:20]
    directory = CACHE / digest
    if not directory.is_dir():
        CACHE.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(dir=CACHE, prefix=f".{digest}."))
        try:
            for member in members:
                target = staging / member
                target.parent.mkdir(parents=True, exist_ok=True)
                with archive.open(member) as source, open(target, "wb") as out:
                    shutil.copyfileobj(source, out)
            os.replace(staging, directory)
        except OSError:
            if not directory.is_dir():
                raise
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    return directory


def _where(component: Component) -> str:
    """A component as messages name it: its path in the ssd (``S.comp`` in a sub-system)."""
    return f"{SSD_NAME}: ssd:Component {component.path or component.name!r}"


def _connection_where(c: Connection) -> str:
    """A connection as messages name it (between the blocks its ends belong to)."""
    return f"{SSD_NAME}: ssd:Connection {c.start_element}.{c.start_connector} -> {c.end_element}.{c.end_connector}"


def _variables(component: Component, fmu: Path, ssp: Path) -> list:
    """The model variables of a component's FMU."""
    try:
        return read_model_description(str(fmu), validate=False).modelVariables
    except Exception as err:  # fmpy raises several kinds for a bad archive or XML
        raise ConfigError(ssp, _where(component),
                          f"cannot read {component.source}: {' '.join(str(err).split())}") from None


def _ports(component: Component, variables: list, ssp: Path) -> dict[str, tuple[str, str, int, int]]:
    """Each input/output variable that is a port element (as :class:`FmuBlock` groups them):
    variable → (kind, port, element index, port size)."""
    found = {}
    for kind in ("input", "output"):
        numeric = [v for v in variables if v.causality == kind and v.type not in ("String", "Binary")]
        try:
            ports = group_ports(numeric)
        except ValueError as err:
            raise ConfigError(ssp, _where(component), str(err)) from None
        for port, elements in ports.items():
            for index, variable in enumerate(elements):
                found[variable.name] = (kind, port, index, len(elements))
    return found


def _connections(structure: SystemStructure, ports: dict[str, dict], periods: dict[str, float],
                 ssp: Path) -> tuple[list[str], dict[str, dict]]:
    """The connections between components as whole-port connections ``"a.p -> b.q"``, and the
    ``linear`` blocks the transformed ones go through (by name)."""
    groups: dict[tuple[str, str, str, str], list[tuple[int, int, int, int, Connection]]] = {}
    for c in structure.connections:
        if c.start_element is None or c.end_element is None:
            continue
        where = _connection_where(c)
        ends = []
        for element, connector, kind in ((c.start_element, c.start_connector, "output"),
                                         (c.end_element, c.end_connector, "input")):
            port = ports[element].get(connector)
            if port is None or port[0] != kind:
                raise ConfigError(ssp, where, f"{connector!r} is not a numeric {kind} variable of {element!r}'s FMU "
                                              f"(a connection joins an output to an input)")
            if not _PORT.match(port[1]):
                raise ConfigError(ssp, where, f"port name {port[1]!r} is not supported (letters, digits, '_' and inner dots)")
            ends.append(port)
        (_k, source_port, i, n), (_k2, target_port, j, m) = ends
        groups.setdefault((c.start_element, source_port, c.end_element, target_port), []).append((i, j, n, m, c))
    connections, linear = [], {}
    for (source, source_port, target, target_port), pairs in groups.items():
        n, m = pairs[0][2], pairs[0][3]
        if n != m or sorted((i, j) for i, j, *_rest in pairs) != [(k, k) for k in range(n)]:
            raise ConfigError(ssp, _connection_where(pairs[0][4]),
                              f"joins part of the port {source}.{source_port} ({n} elements) to {target}.{target_port} "
                              f"({m}); supported: every element k to element k of ports of one size")
        elements = [c for _i, _j, _n, _m, c in sorted(pairs, key=lambda pair: pair[1])]
        if all((c.factor, c.offset) == (1.0, 0.0) for c in elements):
            connections.append(f"{source}.{source_port} -> {target}.{target_port}")
            continue
        name = _linear_name(target, target_port, set(ports) | set(linear), elements[0], ssp)
        linear[name] = {"type": "linear", "period": periods[target],
                        "params": {"factor": [c.factor for c in elements], "offset": [c.offset for c in elements]}}
        connections += [f"{source}.{source_port} -> {name}.u", f"{name}.y -> {target}.{target_port}"]
    return connections, linear


def _linear_name(target: str, port: str, taken: set[str], connection: Connection, ssp: Path) -> str:
    """The name of the ``linear`` block of a transformed connection into ``target.port``; not
    one of the ``taken`` block names."""
    name = re.sub(r"[^A-Za-z0-9_-]", "_", f"{target}_{port}_linear")
    reason = valid_name(name) or ("is the name of another block" if name in taken else None)
    if reason:
        raise ConfigError(ssp, _connection_where(connection),
                          f"the block {name!r} of its ssc:LinearTransformation: {reason}")
    return name


def _name(structure: SystemStructure, ssp: Path) -> str:
    """The experiment's name: the ssd's, else the file's, made a valid name."""
    for candidate in (structure.name, ssp.stem):
        name = re.sub(r"[^A-Za-z0-9_-]", "_", candidate)[:64]
        if name and valid_name(name) is None:
            return name
    return "ssp"


def _package(ssp: Path, path: Path) -> tuple[SystemStructure, Path]:
    """The package's system structure, checked for what a run needs, and the directory its
    FMUs are extracted to."""
    try:
        archive = zipfile.ZipFile(ssp)
    except FileNotFoundError:
        raise ConfigError(path, "ssp", f"file not found: {ssp}") from None
    except (zipfile.BadZipFile, OSError) as err:
        raise ConfigError(ssp, "", f"not an SSP package (not a zip archive: {err})") from None
    with archive:
        structure = read_ssd(archive, ssp)
        if not structure.components:
            raise ConfigError(ssp, SSD_NAME, "no FMU component in the system or its sub-systems (nothing to run)")
        if structure.start_time != 0.0:
            raise ConfigError(ssp, f"{SSD_NAME}: ssd:DefaultExperiment",
                              f"startTime {structure.start_time:g} s is not supported (runs start at 0 s)")
        for component in structure.components:
            where = _where(component)
            reason = valid_name(component.name)
            if reason:
                raise ConfigError(ssp, where, f"as a block name: {reason}")
            if component.source not in archive.namelist():
                raise ConfigError(ssp, where, f"source {component.source!r} is not in the package")
        return structure, _extracted(archive, ssp, sorted({c.source for c in structure.components}))


def _period(component: Component, structure: SystemStructure, given: dict, ssp: Path) -> float:
    """A component's step (s): the experiment file's, else its step-size hint, else the base step."""
    for period in (given.get("period"), component.step_s, structure.base_step_s):
        if period is not None:
            return period
    raise ConfigError(ssp, _where(component),
                      f"no step size: give [blocks.{component.name}] period in an experiment file with "
                      f"ssp = \"{ssp.name}\", or an osp:StepSizeHint in the package")


def ssp_table(table: dict, path: Path) -> dict:
    """The experiment table ``table`` (of the file ``path``) with the package its ``ssp`` key
    names (a path relative to the file) as blocks and connections (see the module docstring)."""
    name = table.get("ssp")
    if not isinstance(name, str):
        raise ConfigError(path, "ssp", f"must be the path of an .ssp file (a string), got {type(name).__name__}")
    if not isinstance(table.get("connections", []), list):
        raise ConfigError(path, "connections", f"must be a list, got {type(table['connections']).__name__}")
    ssp = path.parent / name  # (``run X.ssp``: the table {"ssp": "X.ssp"} of X.ssp itself)
    structure, directory = _package(ssp, path)
    given = {block: spec for block, spec in table.get("blocks", {}).items() if isinstance(spec, dict)} \
        if isinstance(table.get("blocks"), dict) else {}
    ports, blocks = {}, {}
    for component in structure.components:
        fmu = directory / component.source
        variables = _variables(component, fmu, ssp)
        ports[component.name] = _ports(component, variables, ssp)
        names = {v.name for v in variables}
        # a parameter naming no variable of the FMU is ignored, as SSP lets tools do
        start = {name: value for name, value in component.parameters.items() if name in names}
        blocks[component.name] = {"fmu": str(fmu), "period": _period(component, structure,
                                                                     given.get(component.name, {}), ssp),
                                  "start": start, **({"feedthrough": True} if component.feedthrough else {})}
    experiment = table.get("experiment", {}) if isinstance(table.get("experiment"), dict) else {}
    defaults = {"name": _name(structure, ssp)}
    if structure.stop_time is not None:
        defaults["duration"] = structure.stop_time
    elif "duration" not in experiment:
        raise ConfigError(ssp, f"{SSD_NAME}: ssd:DefaultExperiment",
                          f"no stopTime: give [experiment] duration in an experiment file with ssp = \"{ssp.name}\"")
    connections, linear = _connections(structure, ports, {name: spec["period"] for name, spec in blocks.items()}, ssp)
    if linear and experiment.get("coupling") == "gauss-seidel":
        raise ConfigError(path, "experiment.coupling", f"'gauss-seidel' with the transformed connections of {ssp.name} "
                                                       f"({', '.join(linear)}) is not supported: their linear blocks "
                                                       "read the values published at t, a plain connection the fresh "
                                                       "ones (use 'jacobi')")
    rest = {key: value for key, value in table.items() if key != "ssp"}
    return deep_merge(rest, {"experiment": {**defaults, **experiment},
                             "blocks": deep_merge({**blocks, **linear}, given),
                             "connections": connections + list(table.get("connections", []))})
