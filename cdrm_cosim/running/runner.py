"""Run an experiment into a run directory: results.csv streamed during the run, run.json
with provenance and status, figures at the end (docs/run_files.md: what a run promises about
its files).

``results.csv``: ``time`` (s) first, then one column per recorded signal element
(``block.port`` or ``block.port[i]``); ``run.json`` lists the columns, with their units. The
experiment's independent parts (:mod:`cdrm_cosim.orchestrator.parts`) are stepped in turns of
``CHUNK_NS`` of simulated time (:mod:`cdrm_cosim.running.stepping`), in this process or, with
``jobs``, in parallel processes (:mod:`cdrm_cosim.running.parallel_parts`: the same files), and a
row is written, and flushed, once every part still running has passed it: a failed or interrupted run keeps all rows up to its last completed
tick; a part that fails leaves its columns empty (``nan``) from then on while the others
run to the end (a source copied into several parts is recorded by each copy, so its columns
go on while any of them runs). Every block of rows is checked before it is written
(:mod:`cdrm_cosim.running.limits`): a non-finite value or one outside ``[limits]`` fails its part.
``run.json`` is written with status ``running`` before the first row and rewritten at the
end with the status, reason and real-time factor of the run and of each part.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import signal
import socket
import subprocess
import threading
import time
import tomllib
from dataclasses import dataclass
from datetime import datetime, timezone
from importlib.metadata import version
from pathlib import Path

from tqdm import tqdm

from cdrm_cosim.loading.experiment import Experiment, ExperimentPart, Recorded
from cdrm_cosim.loading import signal_names
from cdrm_cosim.running.limits import SignalCheck, resolve_limits
from cdrm_cosim.running.parallel_parts import ParallelParts, processes_for
from cdrm_cosim.running.results import CsvStream, OutputError, check_directory, inside, write_json_atomic
from cdrm_cosim.loading.signal_units import SignalUnits
from cdrm_cosim.running.pacing import Pacer
from cdrm_cosim.running.stepping import CHUNK_NS, PartRun, ResultRows, SerialParts, check_parts, chunk_ends, written_until
from plant_models.cable.closure import robot_warnings
from plant_models.datafiles import MAX_DEPTH, ConfigError
from plant_models.fmugen.build import compiler_identity
from plant_models.fmugen.definition import element_names
from plant_models.robot_files import _resolve_base as robot_extends_base  # how `extends` names a robot file
from plant_models.robot_files import robot_path


def column_names(experiment: Experiment) -> tuple[list[str], dict[str, str], dict[Recorded, int]]:
    """CSV header, the unit of each column (declared or inferred, :mod:`cdrm_cosim.loading.signal_units`)
    and the first column of each recorded signal."""
    header, units, first = ["time"], {"time": "s"}, {}
    signal_units = SignalUnits(experiment)
    for recorded in experiment.signals:
        port = experiment.block(recorded.block).output_port(recorded.port)
        first[recorded] = len(header)
        for element, unit in zip(element_names(recorded.name, port.size), signal_units.output(recorded.block, port)):
            column = f"{recorded.label}.{element}"
            header.append(column)
            units[column] = unit
    return header, units, first


def signal_layout(experiment: Experiment) -> list[dict]:
    """Per recorded signal: the block (as the experiment names it), port, its columns and the
    name of each element in the robot's terms (:mod:`cdrm_cosim.loading.signal_names`)."""
    header, _units, first = column_names(experiment)
    described = {"resolved_experiment": experiment.table, "experiment_file": str(experiment.path),
                 "blocks": {name: block.describe() for p in experiment.parts for name, block in p.simulation.blocks.items()}}
    layout = []
    for recorded in experiment.signals:
        size = experiment.block(recorded.block).output_port(recorded.port).size
        columns = header[first[recorded]: first[recorded] + size]
        layout.append({"block": recorded.label, "port": recorded.name, "columns": columns,
                       "elements": signal_names.element_names(described, columns, pretty=False)})
    return layout


def check_columns(experiment: Experiment) -> list[str]:
    """The results.csv header; a ConfigError when two columns would share a name (pandas
    would rename one) or a column name is empty."""
    header, _units, _first = column_names(experiment)
    seen: set[str] = set()
    for column in header:
        if not column.strip():
            raise ConfigError(experiment.path, "outputs.signals", "a results.csv column would have an empty name")
        if column in seen:
            raise ConfigError(experiment.path, "outputs.signals",
                              f"results.csv would have the column {column!r} twice (a signal recorded twice, or two "
                              "blocks and ports giving the same name)")
        seen.add(column)
    return header


def part_signals(experiment: Experiment, part: ExperimentPart) -> list[Recorded]:
    """What a part records: its own signals, then those of every source copied into it
    whose columns another part owns (each copy gives the same values, so the columns go on
    while any copy runs)."""
    own = list(part.signals)
    return own + [s for s in experiment.signals if s[0] in part.simulation.blocks and s not in own]


# ---------------------------------------------------------------------------------------------
# The run directory: what a run writes there, and what it removes first with --force

RUN_FILES = ("results.csv", "run.json", "run.json.tmp")


def run_directory(out: Path | None, name: str, several: bool) -> Path:
    """The run directory of an experiment named ``name``: ``out`` itself, ``out/name`` when
    there are several experiments, ``runs/name`` by default — never outside that directory."""
    if out is None:
        return inside(Path("runs"), name, "experiment name")
    return inside(out, name, "experiment name") if several else Path(out)


def figure_files(experiment: Experiment, out_dir: Path) -> list[Path]:
    """The PNG figures a run of ``experiment`` writes (one per recorded block), each checked
    to stay inside ``out_dir``."""
    labels = list(dict.fromkeys(recorded.label for recorded in experiment.signals))
    return [inside(out_dir, f"{label}.png", "block name") for label in labels]


def _previous_run_files(out_dir: Path) -> list[Path]:
    """The files the run held in ``out_dir`` wrote: results.csv, run.json and one PNG per
    recorded block (the blocks from its run.json, or from its results.csv header)."""
    files = [out_dir / name for name in RUN_FILES]
    blocks: list[str] = []
    try:
        metadata = json.loads((out_dir / "run.json").read_text())
        if isinstance(metadata.get("signals"), list):
            blocks = [str(s.get("block")) for s in metadata["signals"] if isinstance(s, dict)]
        else:
            blocks = [c.partition(".")[0] for c in metadata.get("units", {}) if c != "time"]
    except (OSError, ValueError, AttributeError):
        pass
    if not blocks and (out_dir / "results.csv").is_file():
        try:
            import pandas as pd

            blocks = [str(c).partition(".")[0] for c in pd.read_csv(out_dir / "results.csv", nrows=0).columns[1:]]
        except (OSError, ValueError):
            pass
    for block in dict.fromkeys(blocks):
        try:
            files.append(inside(out_dir, f"{block}.png", "block name"))
        except OutputError:
            continue  # a name that would leave the directory is never removed
    return files


def holds_run(out_dir: Path) -> bool:
    return any((Path(out_dir) / name).exists() or (Path(out_dir) / name).is_symlink() for name in RUN_FILES[:2])


def prepare_run_directory(experiment: Experiment, out_dir: Path, figures: bool, force: bool) -> list[Path]:
    """Check before anything runs that ``out_dir`` can take this run: its output paths stay
    inside it, it is (or can be made) a writable directory, and it holds no other run unless
    ``force``. Returns the previous run's files to remove (with ``force``); removes nothing."""
    out_dir = Path(out_dir)
    if figures:
        figure_files(experiment, out_dir)
    check_directory(out_dir, "--out")
    if not out_dir.exists() or not holds_run(out_dir):
        return []
    if not force:
        raise OutputError(f"--out: {out_dir} holds another run (results.csv, run.json); "
                          "pass --force to replace it, or choose another directory")
    new = figure_files(experiment, out_dir)
    files = _previous_run_files(out_dir) + new
    # and the temporary file of a PNG whose drawing was killed while it was written (write_atomic)
    files += [f.with_name(f.name + ".tmp") for f in files if f.suffix == ".png"]
    return list(dict.fromkeys(files))


def remove_files(files: list[Path]) -> None:
    """Remove these files (regular files and symbolic links only; never a directory)."""
    for path in files:
        try:
            if path.is_symlink() or path.is_file():
                path.unlink()
        except FileNotFoundError:
            pass
        except OSError as err:
            raise OutputError(f"--force: cannot remove {path}: {err.strerror or err}") from None


@dataclass
class RunOutcome:
    status: str  # complete | failed | interrupted | stopped
    reason: str | None
    out_dir: Path
    rows: int
    signal_number: int = signal.SIGINT  #: the signal that interrupted the run

    @property
    def exit_code(self) -> int:
        if self.status == "interrupted":
            return 128 + int(self.signal_number)
        return {"complete": 0, "stopped": 0, "failed": 1}[self.status]


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError

    packages = ("numpy", "scipy", "fmpy", "piqp", "control", "numba", "pin")
    try:  # as cdrm_cosim.__version__ (not imported from the package: it imports the API, which imports this)
        own = version("cdrm-cosim")
    except PackageNotFoundError:
        own = "0.0.0+source"
    return {"cdrm-cosim": own, "python": platform.python_version(),
            **{p: version(p) for p in packages}, "cc": compiler_identity()}  # cc: what built the plant FMUs


# ---------------------------------------------------------------------------------------------
# Provenance: who ran what, where, with which files (run.json: command, host, toolchain, files)

#: the directory that holds the toolchain's packages (a git checkout's top level, when it is one)
TOOLCHAIN_ROOT = Path(__file__).resolve().parents[1]


def _git(root: Path, *arguments: str) -> str | None:
    """The output of one read-only git command in ``root`` (None when git is missing, fails
    or hangs). ``--no-optional-locks``: nothing in the checkout is written, not even the index."""
    try:
        done = subprocess.run(["git", "--no-optional-locks", "-C", str(root), *arguments], capture_output=True,
                              text=True, timeout=10, stdin=subprocess.DEVNULL,
                              env={**os.environ, "GIT_OPTIONAL_LOCKS": "0", "LC_ALL": "C"})
    except (OSError, subprocess.SubprocessError, ValueError):
        return None
    return done.stdout if done.returncode == 0 else None


def toolchain_revision(root: Path = TOOLCHAIN_ROOT) -> dict | None:
    """``{"git_commit", "git_dirty"}`` of the toolchain when it runs from a git checkout
    (``root`` is the checkout's top level: not an install inside someone else's repository);
    None otherwise, or when git is missing. Dirty: a tracked file differs from the commit."""
    top = _git(root, "rev-parse", "--show-toplevel")
    if top is None:
        return None
    try:
        if Path(top.strip()).resolve() != Path(root).resolve():
            return None
    except (OSError, ValueError):
        return None
    commit = _git(root, "rev-parse", "HEAD")
    if commit is None or not commit.strip():
        return None
    status = _git(root, "status", "--porcelain", "--untracked-files=no")
    return {"git_commit": commit.strip(), "git_dirty": None if status is None else bool(status.strip())}


def host_description() -> dict:
    """The machine and Python a run ran on."""
    try:
        name = socket.gethostname()
    except OSError:
        name = None
    return {"name": name, "python": platform.python_version(), "python_implementation": platform.python_implementation(),
            "platform": platform.platform()}


def _sha256(path: Path) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def extends_chain(path: Path, resolve) -> list[Path]:
    """A TOML file and every file its ``extends`` reaches (``resolve(name, directory)``), the
    file itself first; it stops at a file that cannot be read, a cycle or ``MAX_DEPTH``."""
    chain = [Path(path)]
    while len(chain) <= MAX_DEPTH:
        try:
            base = tomllib.loads(chain[-1].read_text(encoding="utf-8")).get("extends")
            if not isinstance(base, str):
                break
            following = Path(resolve(base, chain[-1].parent))
            if not following.is_file() or following.resolve() in {c.resolve() for c in chain}:
                break
        except (OSError, ValueError, tomllib.TOMLDecodeError):
            break
        chain.append(following)
    return chain


def _file_entries(chain: list[Path], **extra) -> list[dict]:
    """path, sha256 and the files that extend it (``extended_by``) of each file of a chain."""
    return [{"path": str(p), "sha256": _sha256(p), **extra, "extended_by": [str(chain[i - 1])] if i else []}
            for i, p in enumerate(chain)]


def _robot_files(experiment: Experiment) -> list[dict]:
    """Every robot file the experiment uses — the plants' (a path relative to the experiment
    file) and the blocks' ``robot`` parameter (as the block loads it) — each with the files
    its ``extends`` chain reaches, once each, with what uses it."""
    used: dict[Path, list[str]] = {}
    table = experiment.table
    plants = ([("plant", table["plant"])] if isinstance(table.get("plant"), dict) else []) + [
        (f"plants.{name}", t) for name, t in (table.get("plants") or {}).items() if isinstance(t, dict)]
    for key, plant in plants:
        robot = plant.get("robot")
        if isinstance(robot, str) and robot:
            if robot.endswith(".toml") and not Path(robot).is_absolute():
                robot = str((experiment.path.parent / robot).resolve())
            used.setdefault(robot_path(robot), []).append(f"{key}.robot")
    for part in experiment.parts:
        for name, block in part.simulation.blocks.items():
            robot = getattr(getattr(block, "params", None), "robot", None)
            if isinstance(robot, str) and robot:
                users = used.setdefault(robot_path(robot), [])
                if f"blocks.{name}.params.robot" not in users:
                    users.append(f"blocks.{name}.params.robot")
    entries: dict[str, dict] = {}
    for path, users in used.items():
        for entry in _file_entries(extends_chain(path, robot_extends_base)):
            known = entries.get(entry["path"])
            if known is not None:
                known["used_by"] += [u for u in users if u not in known["used_by"]]
                known["extended_by"] += [e for e in entry["extended_by"] if e not in known["extended_by"]]
            else:
                entries[entry["path"]] = {**entry, "used_by": list(users)}
    return list(entries.values())


def _ssp_package(chain: list[Path]) -> list[dict]:
    """The SSP package an experiment file's ``ssp`` key names (the first file of its ``extends``
    chain that has one; the path relative to the experiment file, as the loader takes it) with
    its sha256, or nothing (a run of the ``.ssp`` itself lists it as the experiment file)."""
    for path in chain:
        if path.suffix == ".ssp":
            return []
        try:
            name = tomllib.loads(path.read_text(encoding="utf-8")).get("ssp")
        except (OSError, ValueError, tomllib.TOMLDecodeError):
            return []
        if isinstance(name, str):
            package = chain[0].parent / name
            return [{"path": str(package), "sha256": _sha256(package), "used_by": [str(path)]}]
    return []


def provenance(experiment: Experiment, argv: list[str] | None) -> dict:
    """run.json's provenance keys: ``command`` (the argv, or None from the Python API),
    ``host``, ``toolchain`` (git commit and dirty flag, or None) and ``files`` (sha256 of the
    experiment file(s), each ``extends`` chain whole, of the SSP package an experiment file's
    ``ssp`` names (key ``ssp``, only then) and of every robot file used)."""
    chain = extends_chain(experiment.path, lambda name, directory: directory / name)
    package = _ssp_package(chain)
    return {
        "command": list(argv) if argv is not None else None,
        "host": host_description(),
        "toolchain": toolchain_revision(),
        "files": {
            "experiment": _file_entries(chain),
            **({"ssp": package} if package else {}),
            "robots": _robot_files(experiment),
        },
    }


def robot_provenance(robot_source: str | Path, argv: list[str] | None, used_by: str) -> dict:
    """run.json's provenance keys for an output made from one robot file alone (``workspace``,
    ``inverse-dynamics``): ``command``, ``host``, ``toolchain`` and ``files.robots`` (the robot
    file's ``extends`` chain, sha256 each, used by the command ``used_by``)."""
    return {"command": list(argv) if argv is not None else None, "host": host_description(),
            "toolchain": toolchain_revision(),
            "files": {"robots": _file_entries(extends_chain(Path(robot_source), robot_extends_base),
                                              used_by=[used_by])}}


class _StopRequest:
    """While a run goes, SIGINT (Ctrl-C) and SIGTERM only set a flag that the loop checks
    between ticks."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.requested: int | None = None
        self._previous: dict[int, object] = {}
        if threading.current_thread() is threading.main_thread():
            for number in self.SIGNALS:
                self._previous[number] = signal.signal(number, self._request)

    def _request(self, signum, _frame) -> None:
        if self.requested is None:
            self.requested = signum

    def reason(self) -> str:
        if self.requested == signal.SIGTERM:
            return "interrupted by SIGTERM"
        return "interrupted by the user (Ctrl-C)"

    def restore(self) -> None:
        for number, previous in self._previous.items():
            signal.signal(number, previous)
        self._previous = {}


class _Bar(tqdm):
    """tqdm without its monitor thread (it only tunes the redraw rate of bars updated rarely;
    ours moves every chunk): a thread left running would keep the next experiment's parts
    from forking (:func:`~cdrm_cosim.running.parallel_parts.processes_for`)."""

    monitor_interval = 0


class _Progress:
    """The tqdm bar; a bar that cannot be written (a closed stderr) is dropped, not fatal."""

    def __init__(self, **kwargs):
        try:
            self._bar = _Bar(**kwargs)
        except OSError:
            self._bar = None

    def update(self, end_ns: int) -> None:
        """Move the bar to ``end_ns`` (ns of simulated time; the bar counts whole nanoseconds,
        shown in seconds, so it never passes its total: no TqdmWarning, no negative time left)."""
        if self._bar is None:
            return
        try:
            step = min(int(end_ns), int(self._bar.total)) - int(self._bar.n)
            if step > 0:
                self._bar.update(step)
        except (OSError, ValueError, TypeError):  # a bar that cannot be drawn never fails the run
            self._bar = None

    def postfix(self, text: str) -> None:
        """Show ``text`` after the bar (e.g. the pacing's overruns and lateness)."""
        if self._bar is None:
            return
        try:
            self._bar.set_postfix_str(text, refresh=False)
        except (OSError, ValueError, TypeError):
            self._bar = None

    def close(self) -> None:
        try:
            if self._bar is not None:
                self._bar.close()
        except OSError:
            pass


def progress_bar(end_ns: int, name: str, show: bool = True, **kwargs) -> _Progress:
    """The run's bar: simulated time in integer nanoseconds (``unit_scale`` shows seconds)."""
    return _Progress(total=int(end_ns), unit="s", unit_scale=1e-9, desc=name, delay=2.0, disable=not show,
                     bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]", **kwargs)


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


@dataclass
class _Columns:
    """results.csv's layout: its header, every column's unit, the first column of each
    recorded signal, and the ``[limits]`` they are checked against."""

    header: list[str]
    units: dict[str, str]
    first: dict[Recorded, int]
    limits: dict[tuple[str, str], tuple[float, float]]


@dataclass
class _Stepped:
    """How stepping ended: the run's status and reason so far, a write error, the rows."""

    status: str = "complete"
    reason: str | None = None
    write_error: OSError | None = None
    rows: ResultRows | None = None


def run_experiment(experiment: Experiment, out_dir: Path, show_progress: bool = True,
                   argv: list[str] | None = None, jobs: int | None = 1, realtime: float | None = None) -> RunOutcome:
    """Run every part of the experiment in turns of ``CHUNK_NS`` simulated time (the first
    turn is each part's first tick: setup and compiled-code loading stay out of the timing).
    ``argv``: the command line that asked for the run (run.json's ``command``; None, written
    as null, from the Python API). ``jobs``: at most this many processes step the parts in
    parallel (None: auto; 1: all in this process, serially), see
    :func:`~cdrm_cosim.running.parallel_parts.processes_for`; the files are the same either way.

    Raises ConfigError (bad ``[limits]``, clashing column names) before anything is written,
    and :class:`~cdrm_cosim.running.results.OutputError` when the run directory cannot be written (a
    failure midway is recorded in run.json first, when it still can be)."""
    out_dir = Path(out_dir)
    columns = results_layout(experiment)
    runs = part_runs(experiment, columns)
    processes = processes_for(1 if realtime else jobs, len(runs))
    pacer = Pacer(realtime, experiment.tick_ns, experiment.duration_ns) if realtime else None
    base = starting_metadata(experiment, columns, runs, processes, argv)
    stop = _StopRequest()  # from here on Ctrl-C / SIGTERM end the run with its files written
    start = time.perf_counter()
    try:
        stepped = step_and_record(experiment, out_dir, base, columns, runs, processes, pacer, stop, show_progress)
    finally:
        stop.restore()
    wall = time.perf_counter() - start
    status, reason = run_status(runs, stepped.status, stepped.reason)
    metadata = final_metadata(experiment, base, columns, runs, stepped.rows, status, reason, wall, pacer)
    reason = _write_final_metadata(out_dir, metadata, stepped.write_error, reason)
    # a run interrupted through a part whose process alone was sent SIGTERM ends as SIGTERM would
    signal_number = stop.requested or (signal.SIGTERM if any(r.status == "interrupted" for r in runs) else signal.SIGINT)
    return RunOutcome(status, reason, out_dir, stepped.rows.rows if stepped.rows is not None else 0, signal_number)


def results_layout(experiment: Experiment) -> _Columns:
    """The experiment's results.csv layout and limits (ConfigErrors before anything is written)."""
    limits = resolve_limits(experiment)
    header = check_columns(experiment)
    _header, units, first = column_names(experiment)
    return _Columns(header, units, first, limits)


def part_runs(experiment: Experiment, columns: _Columns) -> list[PartRun]:
    """One :class:`PartRun` per independent part: the columns it fills and their checks."""
    runs = []
    for part in experiment.parts:
        layout = [(columns.first[s], experiment.block(s.block).output_port(s.port), s)
                  for s in part_signals(experiment, part)]
        run = PartRun(part, experiment.duration_ns, columns=[(first, port.size, s) for first, port, s in layout])
        run.check = SignalCheck([(first, port.size, s.label, s.name, element_names(s.name, port.size))
                                 for first, port, s in layout],
                                columns.header, columns.limits, experiment.spec.experiment.allow_non_finite)
        runs.append(run)
    return runs


def starting_metadata(experiment: Experiment, columns: _Columns, runs: list[PartRun], processes: int,
                      argv: list[str] | None) -> dict:
    """run.json as the run starts (status ``running``)."""
    shared = {recorded.signal: [r.part.name for r in runs if any(s == recorded for _f, _n, s in r.columns)]
              for recorded in experiment.signals}
    base = {
        "experiment": experiment.spec.experiment.name,
        "experiment_file": str(experiment.path),
        "experiment_sha256": experiment.content_hash,
        "status": "running",
        "reason": None,
        "started_at": _now(),
        "finished_at": None,
        "duration_s": experiment.duration_ns / 1e9,
        "base_tick_s": experiment.tick_ns / 1e9,
        # the plant fidelity level the run used (None when its plants are at different
        # levels), each plant's, and the levels the experiment declares
        "fidelity": experiment.fidelity,
        "plant_fidelity": plant_levels(experiment),
        "fidelity_levels": list(experiment.levels),
        "coupling": experiment.spec.experiment.coupling,
        "seed": experiment.spec.experiment.seed,
        "columns": columns.header,
        "signals": signal_layout(experiment),
        "limits": {f"{b}.{p}": list(v) for (b, p), v in columns.limits.items()},
        "allow_non_finite": experiment.spec.experiment.allow_non_finite,
        "shared_signals": {k: v for k, v in shared.items() if len(v) > 1},
        "jobs": processes,  # the processes that stepped the parts (1: serially, in the run's own process)
        **provenance(experiment, argv),
    }
    # robot files accepted with [robot] allow_degenerate = true: their one-line warnings (as on stderr)
    base["warnings"] = robot_warnings(entry["path"] for entry in base["files"]["robots"])
    return base


def step_and_record(experiment: Experiment, out_dir: Path, base: dict, columns: _Columns, runs: list[PartRun],
                    processes: int, pacer: Pacer | None, stop: _StopRequest, show_progress: bool) -> _Stepped:
    """Write run.json's start, then step the parts turn by turn, streaming results.csv: to the
    end, to the first part's failure, or to an interrupt (every row written so far kept)."""
    end_ns = experiment.duration_ns
    stepped = _Stepped()
    parts = None
    try:
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
            write_json_atomic(out_dir / "run.json", base)
        except OSError as err:
            raise OutputError(f"cannot write {out_dir / 'run.json'}: {err.strerror or err}") from None
        with CsvStream(out_dir / "results.csv", columns.header) as stream:
            rows = stepped.rows = ResultRows(stream, len(columns.header), experiment.record_ns, end_ns)

            def between_ticks(_t_ns: int) -> None:
                if stop.requested:  # Ctrl-C takes effect between ticks: every written row is whole
                    raise KeyboardInterrupt

            profile = experiment.spec.experiment.profile
            parts = (ParallelParts(runs, rows, columns.first, end_ns, profile, between_ticks, processes) if processes > 1
                     else SerialParts(runs, rows, columns.first, end_ns, profile, between_ticks))
            bar = None
            try:
                parts.first_tick()
                check_parts(runs, rows)
                bar = progress_bar(end_ns, experiment.spec.experiment.name, show_progress)
                _advance_to_the_end(experiment, parts, runs, rows, bar, pacer)
            except KeyboardInterrupt:
                stepped.status, stepped.reason = "interrupted", stop.reason()
                parts.interrupted()
                check_parts(runs, rows)
                rows.write_before(written_until(runs, end_ns + 1))
                for run in runs:  # the parts it caught before their end (not those that had finished)
                    if run.status == "complete" and not run.finished:
                        run.status, run.reason = "interrupted", stepped.reason
            finally:
                if bar is not None:
                    bar.close()
    except OSError as err:  # results.csv could not be written (a full disk, a file size limit)
        stepped.write_error = err
        stepped.status, stepped.reason = "failed", f"cannot write {out_dir / 'results.csv'}: {err.strerror or err}"
    finally:
        if parts is not None:
            parts.close()  # the children ended (parallel), or every simulation terminated (serial)
    return stepped


def _advance_to_the_end(experiment: Experiment, parts, runs: list[PartRun], rows: ResultRows, bar,
                        pacer: Pacer | None) -> None:
    """The turns after the first tick: each part advanced to the turn's end, its rows checked,
    every row all running parts have passed written, until the end or every part ended."""
    end_ns = experiment.duration_ns
    chunks = chunk_ends(end_ns)
    if pacer is not None:
        pacer.start(experiment.tick_ns)
        chunks = chunk_ends(end_ns, experiment.tick_ns)[1:]  # one tick each, from the second
    for chunk_end in chunks:
        parts.advance(chunk_end)
        check_parts(runs, rows)
        # once every part ended, all their rows (parallel parts may be reported ended past this chunk)
        ended = all(r.status != "complete" for r in runs)
        rows.write_before(written_until(runs, chunk_end if chunk_end < end_ns and not ended else end_ns + 1))
        if ended:
            break
        bar.update(min(chunk_end, end_ns))
        if pacer is not None and chunk_end <= end_ns:  # (the final tick steps nothing)
            pacer.tick(chunk_end)
            if chunk_end % CHUNK_NS < experiment.tick_ns:  # the live line, every CHUNK_NS
                bar.postfix(pacer.line())


def run_status(runs: list[PartRun], status: str, reason: str | None) -> tuple[str, str | None]:
    """The run's status and reason: stepping's, else — when a part ended early — how the
    first of the worst ended (``failed`` before ``interrupted`` before ``stopped``)."""
    ended = [r for r in runs if r.status != "complete"]
    if status != "complete" or not ended:
        return status, reason
    worst = next(kind for kind in ("failed", "interrupted", "stopped") if any(r.status == kind for r in ended))
    if len(runs) == 1:
        return worst, ended[0].reason
    return worst, "; ".join(f"part {r.part.name!r}: {r.reason}" for r in ended if r.status == worst)


def final_metadata(experiment: Experiment, base: dict, columns: _Columns, runs: list[PartRun],
                   rows: ResultRows | None, status: str, reason: str | None, wall: float,
                   pacer: Pacer | None) -> dict:
    """run.json as the run ends: the start's, with the status, rows, timing and each part's."""
    simulated = ((rows.last_time_ns if rows is not None else None) or 0) / 1e9
    stepping = sum(r.stepping_s for r in runs)
    stepped = max((r.stepped_s for r in runs), default=0.0)
    return {
        **base,
        "status": status,
        "reason": reason,
        "finished_at": _now(),
        "last_recorded_time_s": simulated,
        "rows": rows.rows if rows is not None else 0,
        "wall_time_s": wall,
        # the whole experiment (every part) over the stepping wall time of all parts, summed
        # (the same with parallel parts: what stepping costs, not how long it took)
        "real_time_factor": stepped / stepping if stepped > 0 and stepping > 0 else None,
        # the simulated duration over the run's wall time (setup, writing and, with parallel
        # parts, starting the processes included): what parallel parts speed up
        "real_time_factor_overall": simulated / wall if wall > 0 else None,
        # --realtime: the factor asked and achieved, overruns (ticks that ended late), lateness
        "realtime": pacer.summary() if pacer is not None else None,
        # each independent part (e.g. one closed loop of a comparison) on its own
        "parts": {r.part.name: r.metadata() for r in runs},
        "violation": next((r.violation.as_dict() for r in runs if r.violation), None),
        "units": columns.units,
        "blocks": {name: block.describe() for p in experiment.parts for name, block in p.simulation.blocks.items()},
        "resolved_experiment": experiment.table,
        "versions": _versions(),
    }


def _write_final_metadata(out_dir: Path, metadata: dict, write_error: OSError | None, reason: str | None) -> str | None:
    """Write the final run.json; an OutputError when it or results.csv could not be written.
    Returns the run's reason."""
    try:
        write_json_atomic(out_dir / "run.json", metadata)
    except OSError as err:
        write_error = write_error or err
        if reason is None or not reason.startswith("cannot write"):
            reason = f"cannot write {out_dir / 'run.json'}: {err.strerror or err}"
    if write_error is not None:
        raise OutputError(reason)
    return reason


def plant_levels(experiment: Experiment) -> dict[str, str]:
    """The fidelity level each robot plant was built at (by its name in the file)."""
    plants = dict(experiment.spec.plants)
    if experiment.spec.plant is not None:
        plants = {"plant": experiment.spec.plant, **plants}
    return {name: plant.fidelity for name, plant in plants.items()}
