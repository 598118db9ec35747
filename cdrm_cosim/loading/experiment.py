"""Experiment files (TOML, data only): parse, validate, and build the simulation.

    [experiment]   name, description, duration (s), seed, coupling (a name of ``COUPLINGS``),
                   compiled_loop (default true)
    [plant]        robot, fidelity, period (s), start = {…}, fmi (2 or 3, default 2): the robot's plant
                   FMU(s), signals plant.PORT
    [plants.NAME]  the same for several plants in one experiment (signals NAME.PORT)
    [variants.LEVEL]  how the experiment is wired at each plant fidelity level it supports:
                   drop = [blocks absent at that level], blocks = {added or changed blocks},
                   connections = [added connections] (see :func:`apply_variant`)
    [blocks.NAME]  type = "<built-in block type>", period (s), [blocks.NAME.params] …
                   fmu_form = true: the built-in block as its generated C FMU (same results)
                   or fmu = "path.fmu" (relative to the experiment file), period, [blocks.NAME.start] …
                   or plant = "<generated plant name>", period, [blocks.NAME.start] …
    connections = ["source.port -> target.port", …]
    [[events]]     time (s), target = "block.parameter_or_input", value
    [outputs]      signals = ["block.port", …] (default: every output; "block.port as label.name"
                   records it under other column names), decimation (ticks) or interval (s, a
                   multiple of the base tick)

``ssp = "system.ssp"`` at the top takes the blocks and connections of an SSP package (its FMU
components and their connections, :mod:`cdrm_cosim.ssp.load`); ``[blocks.NAME]`` then gives a
component's period or start values, ``[outputs]`` what is recorded. ``load_experiment("X.ssp")``
loads a package alone (its default experiment's stop time and step sizes).

``extends = "other.toml"`` at the top takes every value from that experiment (a path relative
to this file) and overrides what this file sets. Every problem is a one-line :class:`ConfigError` ``file: key: reason`` raised before anything
runs; nothing in the file is evaluated as code.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import stat
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from cdrm_cosim.blocks import registered_block_types
from cdrm_cosim.blocks.base import Block
from cdrm_cosim.blocks.fmu_block import FeedthroughFmuBlock, FmuBlock, FmuLoadError, StartValueError
from cdrm_cosim.blocks.generic.fmu_forms import NoFmuForm, fmu_block
from cdrm_cosim.blocks.python_block import PythonBlock
from cdrm_cosim.errors import ArgumentConfigError
from cdrm_cosim.orchestrator.coupling import COUPLINGS
from cdrm_cosim.orchestrator.parts import independent_parts
from cdrm_cosim.orchestrator.schedule import Connection, ScheduleError, base_tick, seconds_to_ns
from cdrm_cosim.orchestrator.simulation import Event, Simulation
from cdrm_cosim.loading.plant_groups import (PlantGroup, PlantSection, build_plant, fmu_variable_refusal, period_s,
                                     time_s)
from cdrm_cosim.ssp.load import ssp_table
from plant_models.catalog import FMU_DIR, ensure_plant_fmu, plant_names
from plant_models.datafiles import (ConfigError, at_most, checked, deep_merge, from_table, non_negative, positive,
                                    read_toml_extending, shown, valid_name)
from plant_models.fmugen import CompilerNotFoundError, FMUBuildError

#: ``block.port``: a port name may have dots (an FMU's ``consumerFeed.p``; a block name has none)
_SIGNAL = re.compile(r"^\s*([A-Za-z_][\w-]*)\.([A-Za-z_](?:[\w.]*\w)?)\s*$")
_RENAMED = re.compile(r"^(?P<signal>.*?)\s+as\s+(?P<name>.*)$")


class Recorded(NamedTuple):
    """A recorded output: ``block.port`` of the simulation, written to results.csv as the
    columns ``label.name[k]`` (``label`` the block's name in the file, so ``plant.q`` keeps its
    name when the split plant's arm FMU provides it; ``name`` the port's, or the one
    ``"block.port as label.name"`` gives: a disturbance source's ``q`` recorded as ``force``)."""

    block: str
    port: str
    label: str
    name: str

    @property
    def signal(self) -> str:
        """``label.name``: how results.csv, run.json, [limits] and [report] name it."""
        return f"{self.label}.{self.name}"


def _one_of(*options: str):
    return lambda v: None if v in options else f"must be one of {', '.join(map(repr, options))}, got {v!r}"


@dataclass(frozen=True)
class ExperimentSection:
    #: a name (it names the run directory ``runs/NAME``): see :func:`~plant_models.datafiles.valid_name`
    name: str = checked(valid_name)
    duration: float = checked(period_s)  #: s, 1 ns to 1e6 s
    description: str = ""
    seed: int = checked(non_negative, default=0)
    coupling: str = checked(_one_of(*COUPLINGS), default="jacobi")
    profile: bool = False  #: time every block's steps; the means go to run.json
    #: let non-finite values (inf, NaN) in recorded signals pass instead of failing the run
    allow_non_finite: bool = False
    #: step stretches of ticks whose due blocks all have compiled steps in one compiled loop
    #: (:mod:`cdrm_cosim.orchestrator.compiled`); false: every tick in Python (same results)
    compiled_loop: bool = True


@dataclass(frozen=True)
class BlockSpec:
    period: float = checked(period_s)  #: s, 1 ns to 1e6 s
    offset: float = checked(time_s, default=0.0)
    type: str | None = None
    fmu: str | None = None
    plant: str | None = None
    params: dict = field(default_factory=dict)
    #: FMU start values: numbers, true/false, strings (String; Binary in hex), lists (FMI 3.0
    #: arrays), checked against each variable's type and range by the FMU block
    start: dict[str, Any] = field(default_factory=dict)
    #: a built-in block run as its generated C FMU (:mod:`cdrm_cosim.blocks.generic.fmu_forms`);
    #: absent: as ``run --fmu-form`` says (its FMU form if it has one), false: the Python block
    fmu_form: bool | None = None
    #: an FMU block whose outputs at t come from its inputs at t: run in feed-through order
    #: (:class:`~cdrm_cosim.blocks.fmu_block.FeedthroughFmuBlock`; FMI 2.0, Real ports)
    feedthrough: bool = False


@dataclass(frozen=True)
class VariantSection:
    """How the experiment is wired at one plant fidelity level (Simulink's variant subsystems):
    the blocks ``drop``-ped at that level (with every connection, recorded signal, event and
    report entry that names them), the ``blocks`` added (or changed, key by key) and the
    ``connections`` added; ``like`` starts from another level's variant. An empty table
    declares a level wired as the file is."""

    like: str | None = None
    drop: tuple[str, ...] = ()
    blocks: dict[str, dict] = checked(keys=valid_name, default_factory=dict)
    connections: tuple[str, ...] = ()


@dataclass(frozen=True)
class EventSpec:
    time: float = checked(time_s)  #: s, 0 to the experiment's duration
    target: str
    value: Any = None


@dataclass(frozen=True)
class ReportLoop:
    """One controlled loop of a comparison: the signals the report reads (``block.port``)."""

    label: str
    joint: str
    tension: str | None = None
    motor_torque: str | None = None
    theta: str | None = None
    infeasible: str | None = None
    #: further parameter estimates drawn beside θ̂ (e.g. the KNTU's kinematic b̂)
    estimates: tuple[str, ...] = ()
    #: the platform's tilt from level (rad), drawn in degrees with its maximum in the metrics
    tilt: str | None = None


@dataclass(frozen=True)
class ReportSection:
    """What ``cdrm-cosim report`` compares: loops against one reference, metrics after
    ``transient`` s, minimum tension after the estimate has converged, tensions against
    ``t_min`` N. ``converged`` (s) fixes that time; left out, it is the time after which every
    loop's θ̂ stays within ``convergence_band`` of its final value by the norm,
    ‖θ̂ − θ̂_final‖ ≤ band·‖θ̂_final‖ (the report also gives the time every entry stays within the
    band of its own final value)."""

    title: str
    reference: str
    loops: tuple[ReportLoop, ...]
    transient: float = checked(time_s, default=1.0)
    converged: float | None = checked(time_s, default=None)
    convergence_band: float = checked(positive, at_most(1e6), default=0.02)
    t_min: float | None = None
    #: N: drawn beside the tensions; the metrics count the time any cable spends above it + 0.5 N
    t_max: float | None = None
    #: s: the steady-state error is the RMS error from this time on (e.g. after the motion ends)
    steady_from: float | None = checked(time_s, default=None)
    #: two coordinates (0-based) drawn as a path, each loop against the reference (the LCDR's X-Y circle)
    path: tuple[int, ...] | None = checked(
        lambda v: None if v is None or len(v) == 2 else f"must name 2 coordinates, got {len(v)}", default=None)
    #: a model-vs-plant check: the model's joint torques and the plant's, same time base
    torque_model: str | None = None
    torque_plant: str | None = None


@dataclass(frozen=True)
class OutputsSection:
    signals: tuple[str, ...] | None = None
    #: record every ``decimation``-th base tick, or every ``interval`` s (a multiple of the base tick)
    decimation: int = checked(positive, at_most(1_000_000_000), default=1)
    interval: float | None = checked(period_s, default=None)


@dataclass(frozen=True)
class ExperimentFile:
    experiment: ExperimentSection
    blocks: dict[str, BlockSpec] = checked(keys=valid_name, default_factory=dict)
    plant: PlantSection | None = None
    plants: dict[str, PlantSection] = checked(keys=valid_name, default_factory=dict)
    connections: tuple[str, ...] = ()
    events: tuple[EventSpec, ...] = ()
    outputs: OutputsSection = field(default_factory=OutputsSection)
    report: ReportSection | None = None
    #: signal bounds: ``"block.port" = [lower, upper]`` (the port's units, every element); a
    #: recorded value outside them fails the run, naming block, port, element and time
    limits: dict[str, tuple[float, ...]] = field(default_factory=dict)


@dataclass
class ExperimentPart:
    """Blocks that exchange no signal with the rest of the experiment, stepped as their own
    simulation (see :mod:`cdrm_cosim.orchestrator.parts`); named after its first plant."""

    name: str
    simulation: Simulation
    #: the recorded outputs this part provides (a subset of :attr:`Experiment.signals`)
    signals: list[Recorded]


@dataclass
class Experiment:
    """A validated experiment, ready to run."""

    path: Path
    spec: ExperimentFile
    table: dict
    content_hash: str
    parts: list[ExperimentPart]
    #: the recorded outputs, in results.csv's order
    signals: list[Recorded]
    duration_ns: int
    #: the experiment's base tick: the GCD of every block's period and offset (ns)
    tick_ns: int
    #: the results.csv row interval (ns), a multiple of the base tick
    record_ns: int
    #: the plant fidelity level the experiment runs at (None without robot plants, or when
    #: its plants are at different levels) and the levels it declares
    fidelity: str | None = None
    levels: tuple[str, ...] = ()

    def block(self, name: str) -> Block:
        """A block by name (a copied source: the first part's copy)."""
        return next(p.simulation.blocks[name] for p in self.parts if name in p.simulation.blocks)


def apply_overrides(table: dict, overrides: list[str], path: Path) -> dict:
    """``--set key.path=value`` (value in TOML syntax, bare words taken as strings)."""
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ArgumentConfigError(path, "set", f"expected key=value, got {item!r}")
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text
        nested: Any = value
        for part in reversed(key.strip().split(".")):
            nested = {part: nested}
        table = deep_merge(table, nested)
    return table


def _parse_signal(text: str, path: Path, key: str) -> tuple[str, str]:
    match = _SIGNAL.match(text)
    if not match:
        raise ConfigError(path, key, f"expected 'block.port', got {text!r}")
    return match.group(1), match.group(2)


def _recorded(text: str, path: Path, key: str, blocks: dict[str, Block], resolve) -> Recorded:
    """One ``[outputs] signals`` entry: ``"label.port"``, or ``"label.port as label.name"``."""
    renamed = _RENAMED.match(text)
    signal = renamed.group("signal") if renamed else text
    label, port = _parse_signal(signal, path, key)
    block, _port = resolve(label, port, "output", key)  # (a plant's label: the block giving the port)
    if block not in blocks or port not in blocks[block].outputs:
        raise ConfigError(path, key, f"no output {signal!r}")
    shown_label, name = _parse_signal(renamed.group("name"), path, key) if renamed else (label, port)
    return Recorded(block, port, shown_label, name)


def _build_block(name: str, spec: BlockSpec, path: Path, seed: int, fmu_forms: bool = False) -> Block:
    """The block of ``[blocks.NAME]``; ``fmu_forms``: a built-in block without ``fmu_form`` runs
    as its FMU form when it has one (``run --fmu-form``)."""
    block = _construct_block(name, spec, path, seed)
    block.offset_ns = _ns(spec.offset, path, f"blocks.{name}.offset")
    if spec.fmu_form or (spec.fmu_form is None and fmu_forms and spec.type is not None):
        return _fmu_form(block, spec.fmu_form is None, path, f"blocks.{name}.fmu_form")
    return block


def _fmu_form(block: Block, optional: bool, path: Path, key: str) -> Block:
    """``block`` as its generated FMU (built into the FMU cache on first use); ``optional``: the
    block itself when it has no FMU form, else a ConfigError naming why not."""
    if not isinstance(block, PythonBlock):
        raise ConfigError(path, key, "only built-in blocks ('type') have an FMU form; this block is an FMU already")
    try:
        return fmu_block(block, FMU_DIR)
    except NoFmuForm as err:
        if optional:
            return block
        raise ConfigError(path, key, str(err)) from None
    except (CompilerNotFoundError, FMUBuildError) as err:
        raise ConfigError(path, key, " ".join(str(err).split())) from None


def _construct_block(name: str, spec: BlockSpec, path: Path, seed: int) -> Block:
    key = f"blocks.{name}"
    period_ns = _ns(spec.period, path, f"{key}.period")
    if sum(x is not None for x in (spec.type, spec.fmu, spec.plant)) != 1:
        raise ConfigError(
            path, key, "needs exactly one of 'type' (a built-in block), 'fmu' (a path) or 'plant' (a generated plant)"
        )
    if spec.feedthrough and spec.type is not None:
        raise ConfigError(path, f"{key}.feedthrough", "is for 'fmu' and 'plant' blocks (a built-in block says itself)")
    if spec.fmu is not None or spec.plant is not None:
        if spec.params:
            raise ConfigError(path, f"{key}.params", "FMU blocks take 'start' values, not 'params'")
        if spec.plant is not None:
            try:
                fmu_path = ensure_plant_fmu(spec.plant)
            except KeyError:
                raise ConfigError(path, f"{key}.plant", f"unknown plant {spec.plant!r} (known: {', '.join(plant_names())})") from None
            except CompilerNotFoundError as err:
                raise ConfigError(path, f"{key}.plant", str(err)) from None
        else:
            fmu_path = _fmu_file(path, spec.fmu, f"{key}.fmu")
        try:
            block = (FeedthroughFmuBlock if spec.feedthrough else FmuBlock)(name, period_ns, fmu_path, spec.start)
        except StartValueError as err:
            raise ConfigError(path, f"{key}.start.{err.variable}", err.reason) from None
        except FmuLoadError as err:
            raise ConfigError(path, f"{key}.fmu", str(err)) from None
        for variable in spec.start:
            refusal = fmu_variable_refusal(block.variables[variable], "start")
            if refusal:
                raise ConfigError(path, f"{key}.start.{variable}", refusal)
        return block
    block_types = registered_block_types()
    block_type = block_types.get(spec.type)
    if block_type is None:
        raise ConfigError(path, f"{key}.type", f"unknown block type {shown(spec.type)} (known: {', '.join(sorted(block_types))})")
    if spec.start:
        raise ConfigError(path, f"{key}.start", "only FMU blocks take start values; use 'params'")
    params_table = dict(spec.params)
    if "seed" in {f for f in block_type.Parameters.__dataclass_fields__} and "seed" not in params_table:
        params_table["seed"] = seed
    params = from_table(block_type.Parameters, params_table, path, f"{key}.params")
    try:
        return block_type(name, period_ns, params)
    except ConfigError:
        raise
    except (ArithmeticError, LookupError, TypeError, ValueError, OSError, RuntimeError) as err:
        # parameters each valid but unusable together (a singular system, a failing solver)
        raise ConfigError(path, f"{key}.params", f"cannot build the {spec.type!r} block: {type(err).__name__}: {err}") from None


#: the largest FMU file read (bytes)
MAX_FMU_BYTES = 1 << 30


def _fmu_file(path: Path, name: str, key: str) -> Path:
    """The FMU a block's ``fmu`` names (relative to the experiment file): a regular file."""
    try:
        fmu_path = (path.parent / name).resolve()
        info = os.stat(fmu_path)
    except FileNotFoundError:
        raise ConfigError(path, key, f"file not found: {fmu_path}") from None
    except (OSError, ValueError) as err:
        raise ConfigError(path, key, f"cannot read {shown(name)}: {err}") from None
    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(path, key, f"{shown(name)} is not a regular file")
    if info.st_size > MAX_FMU_BYTES:
        raise ConfigError(path, key, f"{shown(name)} has {info.st_size} bytes; an FMU may have at most {MAX_FMU_BYTES}")
    return fmu_path


def _event_value(value: Any, path: Path, key: str) -> Any:
    """An event's value: a finite number, or a non-empty list of finite numbers (a tuple)."""

    def number(item: Any, where: str) -> Any:
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise ConfigError(path, where, f"must be a number or a list of numbers, got {type(item).__name__} {shown(item)}")
        if not math.isfinite(item):
            raise ConfigError(path, where, f"must be finite, got {shown(item)}")
        return item

    if isinstance(value, list):
        if not value:
            raise ConfigError(path, key, "must be a number or a non-empty list of numbers, got []")
        return tuple(float(number(v, f"{key}[{i}]")) for i, v in enumerate(value))
    return number(value, key)


def _check_event_target(block: Block, spec: BlockSpec | None, name: str, value: Any, path: Path, key: str,
                        seed: int) -> Any:
    """Refuse, before the run, an event the run would fail on: an unknown parameter or
    variable, an FMU output, constant or fixed parameter, a value of the wrong size. Returns
    the value to set (a one-entry list for a scalar FMU variable becomes its number)."""
    target, count = f"{key}.target", len(value) if isinstance(value, tuple) else 1
    if isinstance(block, FmuBlock):
        if name in block.inputs:
            size = block.inputs[name].size
            if count not in (1, size):
                raise ConfigError(path, f"{key}.value", f"input {block.name}.{name} has {size} values, got {count}")
            return value
        variable = block.variables.get(name)
        if variable is None:
            tunable = [n for n, v in block.variables.items()
                       if v.causality == "parameter" and fmu_variable_refusal(v, "event", block.fmi_version) is None]
            known = ", ".join(tunable[:8]) + (", …" if len(tunable) > 8 else "") or "none"
            raise ConfigError(path, target, f"FMU block {block.name!r} has no input or variable {shown(name)} "
                                            f"(tunable parameters: {known}; inputs: {', '.join(block.inputs) or 'none'})")
        refusal = fmu_variable_refusal(variable, "event", block.fmi_version)
        if refusal:
            raise ConfigError(path, target, f"{name!r} {refusal}")
        if count != 1:
            raise ConfigError(path, f"{key}.value", f"{block.name}.{name} is one number, got {count} values")
        return value[0] if isinstance(value, tuple) else value
    if spec is None:
        return value
    # a Python block's settable parameters are what its set_parameter accepts: try it on a copy
    probe = _build_block(block.name, spec, path, seed)
    try:
        probe.set_parameter(name, value)
    except KeyError as err:
        reason = err.args[0] if err.args and isinstance(err.args[0], str) else f"no settable parameter {name!r}"
        raise ConfigError(path, target, reason) from None
    except (ValueError, TypeError, IndexError, AttributeError) as err:
        raise ConfigError(path, f"{key}.value", f"cannot set {block.name}.{name} to {shown(value)}: {err}") from None
    finally:
        probe.terminate()
    return value


def _ns(seconds: float, path: Path, key: str) -> int:
    try:
        return seconds_to_ns(seconds, key)
    except ScheduleError as err:
        raise ConfigError(path, err.key, err.reason) from None


def _plant_tables(table: dict) -> list[tuple[str, dict]]:
    """The robot plants' tables with their keys (``plant``, ``plants.NAME``)."""
    plants = [("plant", table["plant"])] if isinstance(table.get("plant"), dict) else []
    plants += [(f"plants.{name}", t) for name, t in table.get("plants", {}).items() if isinstance(t, dict)]
    return plants


def _named_block(signal: str) -> str:
    """The block a ``block.port`` text names (the text itself when it has no dot)."""
    return signal.split(".", 1)[0].strip()


def apply_variant(table: dict, variant: VariantSection, level: str, path: Path) -> dict:
    """The experiment table wired for ``level``: ``variant.drop`` removes those blocks and every
    connection, recorded signal, event and report entry naming them; ``variant.blocks`` adds
    blocks (or changes an existing one key by key); ``variant.connections`` are appended."""
    key = f"variants.{level}"
    blocks = dict(table.get("blocks", {}))
    for i, name in enumerate(variant.drop):
        if name not in blocks:
            raise ConfigError(path, f"{key}.drop[{i}]", f"no block named {name!r} in [blocks]")
        del blocks[name]
    dropped = set(variant.drop)
    wired = {**table, "blocks": deep_merge(blocks, variant.blocks)}
    wired["connections"] = [c for c in table.get("connections", [])
                            if not isinstance(c, str) or not {_named_block(side) for side in c.split("->")} & dropped]
    wired["connections"] += list(variant.connections)
    outputs = table.get("outputs", {})
    if isinstance(outputs.get("signals"), list):
        wired["outputs"] = {**outputs, "signals": [s for s in outputs["signals"]
                                                   if not isinstance(s, str) or _named_block(s) not in dropped]}
    wired["events"] = [e for e in table.get("events", [])
                       if not isinstance(e, dict) or _named_block(str(e.get("target", ""))) not in dropped]
    report = table.get("report")
    if isinstance(report, dict):
        def kept(entry: dict) -> dict:
            """The entry without the signals of dropped blocks (labels and the reference stay)."""
            return {k: [x for x in v if not isinstance(x, str) or _named_block(x) not in dropped]
                    if isinstance(v, list) else v for k, v in entry.items()
                    if k in ("label", "reference", "title") or not isinstance(v, str) or _named_block(v) not in dropped}

        wired["report"] = {**kept(report), "loops": [kept(loop) if isinstance(loop, dict) else loop
                                                      for loop in report.get("loops", [])]}
    return wired


def select_level(table: dict, variants: dict[str, VariantSection], path: Path,
                 fidelity: str | None) -> tuple[dict, str | None, tuple[str, ...]]:
    """The experiment table at the plant fidelity level it runs at — ``fidelity`` (the
    ``--fidelity`` flag) or the level of its plants — wired by that level's variant, the
    level, and the levels the experiment declares (its ``[variants]``, or without any the one
    level of its plants). An undeclared level is a ConfigError naming the declared ones."""
    table = {key: value for key, value in table.items() if key != "variants"}
    plants = _plant_tables(table)
    if not plants:
        if fidelity is not None:
            raise ArgumentConfigError(path, "fidelity", "the experiment has no robot plant ([plant] or [plants.NAME])")
        if variants:
            raise ConfigError(path, "variants", "variants choose a plant fidelity level, but there is no robot plant")
        return table, None, ()
    file_levels = {t.get("fidelity") for _key, t in plants}
    declared = tuple(variants) if variants else tuple(file_levels) if len(file_levels) == 1 else ()
    for key, plant in plants:
        if variants and plant.get("fidelity") not in variants:
            raise ConfigError(path, f"{key}.fidelity", f"level {plant.get('fidelity')!r} has no [variants] table "
                                                       f"(declared: {', '.join(declared)})")
    if fidelity is not None and fidelity not in declared:
        raise ArgumentConfigError(path, "fidelity", f"level {fidelity!r} is not declared by this experiment (declared: "
                                              f"{', '.join(declared) or 'none: its plants are at different levels'}); "
                                              f"a [variants.{fidelity}] table declares it")
    level = fidelity or (next(iter(file_levels)) if len(file_levels) == 1 else None)
    if variants and level is None:  # no variant wires plants at different levels
        shown_levels = ", ".join(f"{key} at {t.get('fidelity')!r}" for key, t in plants)
        raise ArgumentConfigError(path, "fidelity", f"the plants are at different levels ({shown_levels}); the experiment's "
                                              f"[variants] wire one level for every plant: give one of them "
                                              f"(declared: {', '.join(declared)})")
    if fidelity is not None:
        for key, _plant in plants:
            nested: dict = {"fidelity": fidelity}
            for part in reversed(key.split(".")):
                nested = {part: nested}
            table = deep_merge(table, nested)
    if variants:
        variant, like = variants[level], level
        for _ in variants:
            if variant.like is None:
                break
            if variant.like not in variants:
                raise ConfigError(path, f"variants.{like}.like", f"no variant {variant.like!r} (declared: {', '.join(declared)})")
            base, like = variants[variant.like], variant.like
            variant = VariantSection(base.like, base.drop + variant.drop, deep_merge(base.blocks, variant.blocks),
                                     base.connections + variant.connections)
        else:
            raise ConfigError(path, f"variants.{level}.like", "a cycle of 'like' variants")
        table = apply_variant(table, variant, level, path)
    return table, level, declared


_TABLES = ("experiment", "blocks", "plant", "plants", "variants", "outputs", "report", "limits")
_LISTS = ("connections", "events")


def _check_shapes(table: dict, path: Path) -> None:
    """The top-level tables are tables and the lists lists (what the variant selection walks
    before the file is typed)."""
    for key in _TABLES:
        if key in table and not isinstance(table[key], dict):
            raise ConfigError(path, key, f"must be a table, got {type(table[key]).__name__}")
    for key in _LISTS:
        if key in table and not isinstance(table[key], list):
            raise ConfigError(path, key, f"must be a list, got {type(table[key]).__name__}")
    for i, event in enumerate(table.get("events", [])):
        if not isinstance(event, dict):
            raise ConfigError(path, f"events[{i}]", f"must be a table ([[events]]), got {type(event).__name__}")
    for name, plant in table.get("plants", {}).items():
        if not isinstance(plant, dict):
            raise ConfigError(path, f"plants.{name}", f"must be a table, got {type(plant).__name__}")
    for key, plant in _plant_tables(table):
        if not isinstance(plant.get("fidelity", ""), str):
            raise ConfigError(path, f"{key}.fidelity", f"must be a level name (a string), got {type(plant['fidelity']).__name__}")
    report = table.get("report", {})
    if "loops" in report and not isinstance(report["loops"], list):
        raise ConfigError(path, "report.loops", f"must be a list of tables, got {type(report['loops']).__name__}")


def load_experiment(path: str | Path, overrides: list[str] = (), fidelity: str | None = None,
                    fmu_forms: bool = False) -> Experiment:
    """Read, validate and build an experiment; raises ConfigError on any problem.
    ``fidelity`` runs every plant at that level, wired as the experiment declares it;
    ``fmu_forms`` runs every built-in block that has an FMU form, and no ``fmu_form = false``, as
    that FMU."""
    path = Path(path)
    raw = {"ssp": path.name} if path.suffix == ".ssp" else read_toml_extending(path, lambda name, directory: directory / name)
    if "ssp" in raw:  # an SSP package's components and connections as blocks and connections
        raw = ssp_table(raw, path)
    table = apply_overrides(raw, list(overrides), path)
    _check_shapes(table, path)
    variants = table.get("variants", {})
    if not isinstance(variants, dict):
        raise ConfigError(path, "variants", "must be a table of [variants.LEVEL] tables")
    for level, variant in variants.items():
        if not isinstance(variant, dict):
            raise ConfigError(path, f"variants.{level}", "must be a table")
    variants = {level: from_table(VariantSection, t, path, f"variants.{level}") for level, t in variants.items()}
    table, level, levels = select_level(table, variants, path, fidelity)
    table = apply_overrides(table, list(overrides), path)  # --set wins over the level's variant too
    spec: ExperimentFile = from_table(ExperimentFile, table, path)
    plant_specs = dict(spec.plants)
    if spec.plant is not None:
        if "plant" in plant_specs:
            raise ConfigError(path, "plants.plant", "already given as [plant]")
        plant_specs = {"plant": spec.plant, **plant_specs}
    if not spec.blocks and not plant_specs:
        raise ConfigError(path, "blocks", "an experiment needs at least one block")
    level = _level_that_runs(plant_specs, fidelity, level, path)
    blocks: dict[str, Block] = {}
    connections: list[Connection] = []
    groups: dict[str, PlantGroup] = {}
    for name, plant_spec in plant_specs.items():
        key = "plant" if name == "plant" else f"plants.{name}"
        group, internal = build_plant(name, plant_spec, path, _ns(plant_spec.period, path, f"{key}.period"))
        groups[name] = group
        blocks.update(group.blocks)
        connections.extend(internal)
    for name, block_spec in spec.blocks.items():
        if name in blocks or name in groups:
            raise ConfigError(path, f"blocks.{name}", "the name is taken by a plant")
        blocks[name] = _build_block(name, block_spec, path, spec.experiment.seed, fmu_forms)

    def resolve(block: str, port: str, kind: str, key: str) -> tuple[str, str]:
        if block not in groups:
            return block, port
        group = groups[block]
        resolved = group.resolve(port, kind)
        if resolved is None:
            ports = sorted({p for b in group.blocks.values() for p in (b.outputs if kind == "output" else b.inputs)})
            raise ConfigError(path, key, f"plant {block!r} at this fidelity has no {kind} {port!r} ({kind}s: {', '.join(ports)})")
        return resolved, port

    connected_inputs: dict[tuple[str, str], str] = {}
    for i, text in enumerate(spec.connections):
        key = f"connections[{i}]"
        source_text, arrow, target_text = text.partition("->")
        if not arrow:
            raise ConfigError(path, key, f"expected 'source.port -> target.port', got {text!r}")
        source, source_port = resolve(*_parse_signal(source_text, path, key), "output", key)
        target, target_port = resolve(*_parse_signal(target_text, path, key), "input", key)
        for block, port, kind in ((source, source_port, "output"), (target, target_port, "input")):
            if block not in blocks:
                raise ConfigError(path, key, f"no block named {block!r}")
            ports = blocks[block].outputs if kind == "output" else blocks[block].inputs
            if port not in ports:
                known = ", ".join(ports) or "none"
                raise ConfigError(path, key, f"block {block!r} has no {kind} {port!r} ({kind}s: {known})")
        a, b = blocks[source].outputs[source_port].size, blocks[target].inputs[target_port].size
        if a != b:
            raise ConfigError(path, key, f"size mismatch: {source}.{source_port} has {a} values, {target}.{target_port} {b}")
        if (target, target_port) in connected_inputs:
            raise ConfigError(path, key, f"input {target}.{target_port} is already driven by {connected_inputs[(target, target_port)]}")
        connected_inputs[(target, target_port)] = text
        connections.append(Connection(source, source_port, target, target_port))
    events = []
    for i, event in enumerate(spec.events):
        key = f"events[{i}]"
        block, name = _parse_signal(event.target, path, f"{key}.target")
        if block in groups:
            block = groups[block].resolve(name, "input") or groups[block].owner_of_variable(name)
        if block not in blocks:
            raise ConfigError(path, f"{key}.target", f"no block named {shown(block)}")
        if (block, name) in connected_inputs:
            raise ConfigError(path, f"{key}.target", f"input {event.target} is driven by {connected_inputs[(block, name)]!r}; "
                                                     "an event would be overwritten at the next tick")
        if event.value is None:
            raise ConfigError(path, f"{key}.value", "missing required key")
        value = _event_value(event.value, path, f"{key}.value")
        if event.time > spec.experiment.duration:
            raise ConfigError(path, f"{key}.time", f"{event.time:g} s is after the end of the run "
                                                   f"(experiment.duration = {spec.experiment.duration:g} s)")
        value = _check_event_target(blocks[block], spec.blocks.get(block), name, value, path, key, spec.experiment.seed)
        events.append(Event(_ns(event.time, path, f"{key}.time"), block, name, value))
    if spec.outputs.signals is None:
        signals = [Recorded(name, port, name, port) for name, block in blocks.items() for port in block.outputs]
    else:
        signals = [_recorded(text, path, f"outputs.signals[{i}]", blocks, resolve)
                   for i, text in enumerate(spec.outputs.signals)]
    if spec.report is not None:
        recorded = {s.signal for s in signals}
        wanted = [("report.reference", spec.report.reference), ("report.torque_model", spec.report.torque_model),
                  ("report.torque_plant", spec.report.torque_plant)] + [
            (f"report.loops[{i}].{name}", getattr(loop, name))
            for i, loop in enumerate(spec.report.loops)
            for name in ("joint", "tension", "motor_torque", "theta", "infeasible")
        ] + [(f"report.loops[{i}].estimates[{j}]", signal)
             for i, loop in enumerate(spec.report.loops) for j, signal in enumerate(loop.estimates)]
        for key, signal in wanted:
            if signal is not None and signal not in recorded:
                raise ConfigError(path, key, f"{signal!r} is not a recorded output (add it to [outputs] signals)")
    parts = _build_parts(path, spec, blocks, groups, connections, events, signals, fmu_forms)
    tick_ns = base_tick([p.simulation.tick_ns for p in parts])
    duration_ns = _ns(spec.experiment.duration, path, "experiment.duration")
    for part in parts:
        if duration_ns % part.simulation.tick_ns:
            raise ConfigError(path, "experiment.duration",
                              f"must be a multiple of the base tick {part.simulation.tick_ns / 1e9:g} s (of part {part.name!r})")
    record_ns = tick_ns * spec.outputs.decimation
    if spec.outputs.interval is not None:
        if "decimation" in table.get("outputs", {}):
            raise ConfigError(path, "outputs.interval", "give either interval or decimation, not both")
        record_ns = _ns(spec.outputs.interval, path, "outputs.interval")
        if record_ns % tick_ns:
            raise ConfigError(path, "outputs.interval", f"must be a multiple of the base tick {tick_ns / 1e9:g} s")
    for event in events:
        if event.time_ns % tick_ns:
            raise ConfigError(path, "events", f"event time {event.time_ns / 1e9:g} s is not on the base tick")
    content_hash = hashlib.sha256(path.read_bytes() + repr((sorted(overrides), fidelity)).encode()).hexdigest()
    return Experiment(path, spec, table, content_hash, parts, signals, duration_ns, tick_ns, record_ns, level, levels)


def _level_that_runs(plant_specs: dict[str, PlantSection], fidelity: str | None, selected: str | None,
                     path: Path) -> str | None:
    """The plant fidelity level the experiment runs at, from the plants as they will be built
    (after every ``--set``): their one level, or None when they differ. A ``--set`` that puts a
    plant at another level than ``--fidelity`` (or than the level whose variant wired the
    file) is a ConfigError: the run would be wired for one level and run another."""
    levels = {name: plant.fidelity for name, plant in plant_specs.items()}
    ran = set(levels.values())
    actual = next(iter(ran)) if len(ran) == 1 else None
    wanted = fidelity or selected
    if wanted is not None and ran and ran != {wanted}:
        others = ", ".join(f"{'plant' if n == 'plant' else f'plants.{n}'}.fidelity = {v!r}"
                           for n, v in levels.items() if v != wanted)
        source = f"the level {wanted!r} asked" if fidelity else f"the level {wanted!r} the experiment was wired for"
        raise ArgumentConfigError(path, "set", f"{others} contradicts {source} (give the level alone to change it)")
    return actual


def _build_parts(path: Path, spec: ExperimentFile, blocks: dict[str, Block], groups: dict[str, PlantGroup],
                 connections: list[Connection], events: list[Event],
                 signals: list[Recorded], fmu_forms: bool = False) -> list[ExperimentPart]:
    """One simulation per independent part; a source block feeding several parts is built
    again for each further part."""
    node_of = {name: name for name in spec.blocks}
    for group in groups.values():
        node_of.update({name: group.name for name in group.blocks})
    driven = {node_of[c.target] for c in connections}
    nodes = list(groups) + list(spec.blocks)
    links = [(node_of[c.source], node_of[c.target]) for c in connections]
    copyable = {name for name in spec.blocks if name not in driven}
    parts, built, recorded = [], set(), set()
    for names in independent_parts(nodes, links, copyable):
        part_blocks: dict[str, Block] = {}
        for node in names:
            if node in built:
                part_blocks[node] = _build_block(node, spec.blocks[node], path, spec.experiment.seed, fmu_forms)
            else:
                part_blocks.update(groups[node].blocks if node in groups else {node: blocks[node]})
            built.add(node)
        try:
            simulation = Simulation(list(part_blocks.values()), [c for c in connections if c.target in part_blocks],
                                    [e for e in events if e.block in part_blocks], spec.experiment.coupling,
                                    compiled_loop=spec.experiment.compiled_loop)
        except ScheduleError as err:
            raise ConfigError(path, err.key, err.reason) from None
        part_signals = [s for s in signals if s[0] in part_blocks and s not in recorded]
        recorded.update(part_signals)
        name = next((n for n in names if n not in copyable), names[0])
        parts.append(ExperimentPart(name, simulation, part_signals))
    return parts

