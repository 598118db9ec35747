"""Sweep files (TOML, data only): a base experiment, what varies, what to collect.

    [sweep]
    name = "cdrm8_robustness"          # output under runs/sweeps/NAME unless --out
    experiment = "../experiments/cdrm8_adaptive_vs_pid.toml"   # relative to this file
    fidelity = "motor-cable"           # optional: the plant level of every member
    set = ["experiment.duration=5.0"]  # optional: fixed overrides of every member (--set syntax)
    seed = 1                           # the random draws'
    samples = 32                       # random members (per grid point, when both are given)
    metrics = ["rms_error", "min_tension"]   # the report's loop metrics, one column per loop

    [grid]                             # every combination of these values
    "blocks.adaptive_controller.params.Lambda" = [[5.0], [10.0], [20.0]]

    [random]                           # drawn per member: normal = [mean, sd],
    "plants.adaptive.start.payload_mass, plants.pid.start.payload_mass" = { uniform = [0.0, 1.0] }

A key is any ``--set`` key; several keys separated by commas take the same value (one payload
for both loops' plants). Members are numbered in a fixed order — the grid's points in the
order written, each with its ``samples`` draws from one seeded generator — so a sweep's
members, and with repeatable runs its results, are the same every time.

The member count is the product of the grid's lengths times the draws; it is computed (not
expanded) and checked against a limit (:data:`MAX_MEMBERS`, ``--max-members``) before any
member is made, after every key has been checked.
"""

from __future__ import annotations

import dataclasses

import itertools
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cdrm_cosim.errors import ArgumentConfigError, bad_argument
from plant_models.datafiles import ConfigError, checked, from_table, non_negative, read_toml, valid_name

#: the distributions of ``[random]`` and their parameters
DISTRIBUTIONS = {"normal": ("mean", "sd"), "uniform": ("low", "high"), "lognormal": ("mu", "sigma")}
#: the report's per-loop metrics a sweep can collect (``cdrm_cosim.reporting.report.LoopMetrics`` fields)
METRICS = ("rms_error", "max_error", "min_tension", "time_below_t_min", "infeasible_steps", "real_time_factor",
           "steady_rms_error", "max_tilt_deg", "converged_at", "rms_per_coordinate")
#: the most members a sweep may have unless the caller allows more (``--max-members``)
MAX_MEMBERS = 10_000
#: one key of ``--set``: dotted names, each part plain (a list position is a part too)
_KEY_PART = re.compile(r"[A-Za-z0-9_\-\[\]]+")


@dataclass(frozen=True)
class SweepSection:
    #: names the default output folder ``runs/sweeps/NAME``: one plain name (no path, no ``..``)
    name: str = checked(valid_name)
    experiment: str
    fidelity: str | None = None
    set: tuple[str, ...] = ()
    seed: int = checked(non_negative, default=0)  #: of numpy's generator: a whole number >= 0
    samples: int = checked(non_negative, default=0)
    metrics: tuple[str, ...] = ("rms_error", "min_tension")

    def __post_init__(self):
        from plant_models.datafiles import ParameterError

        for metric in self.metrics:
            if metric not in METRICS:
                raise ParameterError("metrics", f"unknown metric {metric!r} (known: {', '.join(METRICS)})")


@dataclass(frozen=True)
class Member:
    """One run of the sweep: its index, the varied values by key, its ``--set`` overrides."""

    index: int
    parameters: dict[str, Any]
    overrides: tuple[str, ...]

    @property
    def name(self) -> str:
        return f"member_{self.index:04d}"


@dataclass(frozen=True)
class SweepSpec:
    path: Path
    sweep: SweepSection
    grid: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    random: dict[str, tuple[str, tuple[float, float]]] = field(default_factory=dict)

    @property
    def experiment_path(self) -> Path:
        return (self.path.parent / self.sweep.experiment).resolve()

    @property
    def draws(self) -> int:
        """Random draws per grid point (1 without ``[random]``)."""
        return max(self.sweep.samples, 1) if self.random else 1

    @property
    def member_count(self) -> int:
        """How many members :meth:`members` makes, computed without making them."""
        return math.prod(len(values) for values in self.grid.values()) * self.draws

    def check_member_count(self, max_members: int = MAX_MEMBERS) -> int:
        """The member count; an error about the ``max_members`` argument when it exceeds it."""
        if isinstance(max_members, bool) or not isinstance(max_members, int) or max_members < 1:
            raise bad_argument("max_members", f"must be a whole number >= 1, got {max_members!r}")
        count = self.member_count
        if count > max_members:
            what = " x ".join([str(len(v)) for v in self.grid.values()] + ([f"{self.draws} draws"] if self.random else []))
            raise ArgumentConfigError(self.path, "max_members", f"{count} members ({what}, from "
                                      f"{'grid' if self.grid else 'sweep.samples'}) exceed the limit of {max_members}")
        return count

    def members(self) -> list[Member]:
        """Every member, in the fixed order of the module docstring (one at a time in Python,
        so a signal ends a long expansion at once)."""
        grid_keys = list(self.grid)
        rng = np.random.default_rng(self.sweep.seed)
        members = []
        for point in itertools.product(*(self.grid[k] for k in grid_keys)):
            for _ in range(self.draws):
                parameters = dict(zip(grid_keys, point))
                for key, (kind, (a, b)) in self.random.items():
                    parameters[key] = float(_draw(rng, kind, a, b))
                overrides = tuple(self.sweep.set) + tuple(
                    f"{single.strip()}={toml_value(value)}" for key, value in parameters.items() for single in key.split(","))
                members.append(Member(len(members), parameters, overrides))
        return members


def _draw(rng: np.random.Generator, kind: str, a: float, b: float) -> float:
    if kind == "normal":
        return rng.normal(a, b)
    if kind == "uniform":
        return rng.uniform(a, b)
    return rng.lognormal(a, b)


def toml_value(value: Any) -> str:
    """A value in TOML syntax for a ``--set`` override (numbers, booleans, strings, lists)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(float(value)) if isinstance(value, float) and math.isfinite(value) else repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {value!r}")


def default_out(spec: "SweepSpec") -> Path:
    """A sweep's output folder when none is given: ``runs/sweeps/<sweep name>`` (beside a
    run's ``runs/<experiment name>``, never inside the source tree's ``sweeps/``)."""
    from cdrm_cosim.running.results import inside

    return inside(Path("runs") / "sweeps", spec.sweep.name, "sweep name")


def load_sweep(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> SweepSpec:
    """Read and check a sweep file; a one-line ConfigError on any problem (the members'
    experiment is checked by loading it, see :func:`cdrm_cosim.sweeps.engine.check_sweep`).
    ``overrides`` (``--set KEY=VALUE``) join the file's ``set``: every member gets them,
    before its own varied values."""
    path = Path(path)
    table = read_toml(path)
    for key in table:
        if key not in ("sweep", "grid", "random"):
            raise ConfigError(path, key, "unknown key (known: grid, random, sweep)")
    if "sweep" not in table:
        raise ConfigError(path, "sweep", "missing required table")
    section = from_table(SweepSection, table["sweep"], path, "sweep")
    grid = {}
    for key, values in table.get("grid", {}).items():
        if not isinstance(values, list) or not values:
            raise ConfigError(path, f"grid.{key}", "must be a non-empty list of values")
        grid[key] = tuple(values)
    random = {}
    for key, spec in table.get("random", {}).items():
        if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
            raise ConfigError(path, f"random.{key}", f"must be one of {{{', '.join(f'{d} = [a, b]' for d in DISTRIBUTIONS)}}}")
        kind, parameters = next(iter(spec.items()))
        if (not isinstance(parameters, list) or len(parameters) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in parameters)):
            raise ConfigError(path, f"random.{key}.{kind}", f"must be [{', '.join(DISTRIBUTIONS[kind])}], two finite numbers")
        if kind in ("normal", "lognormal") and parameters[1] < 0 or kind == "uniform" and parameters[0] > parameters[1]:
            raise ConfigError(path, f"random.{key}.{kind}", f"bad parameters {parameters}")
        random[key] = (kind, (float(parameters[0]), float(parameters[1])))
    if random and section.samples == 0:
        raise ConfigError(path, "sweep.samples", "[random] needs samples > 0")
    if not grid and not random:
        raise ConfigError(path, "grid", "a sweep needs a [grid] or a [random] table")
    _check_keys(path, [("grid", key) for key in grid] + [("random", key) for key in random])
    if overrides:
        section = dataclasses.replace(section, set=tuple(section.set) + tuple(overrides))
    return SweepSpec(path, section, grid, random)


def _check_keys(path: Path, keys: list[tuple[str, str]]) -> None:
    """Every varied key well formed (dotted plain parts), and no single key varied twice."""
    seen: dict[str, str] = {}
    for table, key in keys:
        for single in key.split(","):
            single = single.strip()
            if not single or not all(_KEY_PART.fullmatch(part) for part in single.split(".")):
                raise ConfigError(path, f"{table}.{key}", f"{single!r} is not a --set key (dotted names, e.g. "
                                  "blocks.controller.params.Kp)")
            if single in seen:
                raise ConfigError(path, f"{table}.{key}", f"{single!r} is varied twice (also in {seen[single]})")
            seen[single] = f"{table}.{key}"
