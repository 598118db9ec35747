"""Run an experiment into a run directory: results.csv streamed during the run, run.json
with provenance and status, figures at the end.

``results.csv``: ``time`` (s) first, then one column per recorded signal element
(``block.port`` or ``block.port[i]``); units are in ``run.json``. The experiment's
independent parts (:mod:`cdrm_cosim.orchestrator.parts`) are stepped in turns of
``CHUNK_NS`` of simulated time, and a row is written, and flushed, once every part still
running has passed it: a failed or interrupted run keeps all rows up to its last completed
tick; a part that fails leaves its columns empty (``nan``) from then on while the others
run to the end. ``run.json`` has the status, reason and real-time factor of the run and of
each part.
"""

from __future__ import annotations

import json
import platform
import signal
import threading
import time
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cdrm_cosim import __version__
from cdrm_cosim.blocks.fmu_block import FmuError
from cdrm_cosim.experiment import Experiment, ExperimentPart
from cdrm_cosim.results import CsvStream


class ResultRows:
    """The rows of results.csv on the recording grid (every ``record_ns``), filled by one
    :class:`PartRecorder` per part and written, in order, once every part has passed them.
    Columns of a part that failed stay empty (``nan``) from its failure on."""

    def __init__(self, stream: CsvStream, width: int, record_ns: int, end_ns: int):
        self._stream = stream
        self._width = width
        self.record_ns = record_ns
        self._end_ns = end_ns
        self._pending: dict[int, np.ndarray] = {}
        self._next = 0  #: index of the next row to write
        self.rows = 0
        self.last_time_ns: int | None = None

    def row(self, index: int) -> np.ndarray:
        row = self._pending.get(index)
        if row is None:
            row = self._pending[index] = np.full(self._width, np.nan)
            row[0] = index * self.record_ns * 1e-9
        return row

    def write_before(self, t_ns: int) -> None:
        """Write every row at a time < ``t_ns`` (all rows, when ``t_ns`` is past the end)."""
        while self._next * self.record_ns < t_ns and self._next * self.record_ns <= self._end_ns:
            self._stream.write_row(self.row(self._next))
            del self._pending[self._next]
            self.last_time_ns = self._next * self.record_ns
            self._next += 1
            self.rows += 1


class PartRecorder:
    """Observer of one part: at each of its ticks t it records its signals into the rows on
    the grid in [t, t + its tick) (its values are held between its ticks, as the published
    values of a slower block are)."""

    def __init__(self, rows: ResultRows, part: ExperimentPart, columns: dict[tuple[str, str, str], int]):
        self._rows = rows
        self._arrays = [(part.simulation.signal(block, port), columns[(block, port, label)])
                        for block, port, label in part.signals]
        self._tick_ns = part.simulation.tick_ns
        self._next_ns = 0  #: the next grid time to record

    def observe(self, t_ns: int) -> None:
        if t_ns + self._tick_ns <= self._next_ns:
            return
        record_ns = self._rows.record_ns
        index = -(-t_ns // record_ns)
        while index * record_ns < t_ns + self._tick_ns:
            row = self._rows.row(index)
            for array, offset in self._arrays:
                row[offset: offset + array.size] = array
            index += 1
        self._next_ns = index * record_ns


def column_names(experiment: Experiment) -> tuple[list[str], dict[str, str], dict[tuple[str, str, str], int]]:
    """CSV header, the unit of each column and the first column of each recorded signal."""
    header, units, first = ["time"], {"time": "s"}, {}
    for signal in experiment.signals:
        block_name, port_name, label = signal
        port = experiment.block(block_name).output_port(port_name)
        first[signal] = len(header)
        for element, unit in zip(port.element_names(), port.element_units()):
            column = f"{label}.{element}"
            header.append(column)
            units[column] = unit
    return header, units, first


@dataclass
class RunOutcome:
    status: str  # complete | failed | interrupted
    reason: str | None
    out_dir: Path
    rows: int

    @property
    def exit_code(self) -> int:
        return {"complete": 0, "failed": 1, "interrupted": 130}[self.status]


def _versions() -> dict[str, str]:
    packages = ("numpy", "scipy", "fmpy", "piqp", "control", "numba", "pin")
    return {"cdrm-cosim": __version__, "python": platform.python_version(),
            **{p: version(p) for p in packages}}


class _StopRequest:
    """While a run goes, SIGINT (Ctrl-C) only sets a flag that the loop checks between ticks."""

    def __init__(self) -> None:
        self.requested = False
        self._previous = None
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._request)

    def _request(self, _signum, _frame) -> None:
        self.requested = True

    def restore(self) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None


#: simulated time each part advances before the next one takes its turn (ns)
CHUNK_NS = 50_000_000


@dataclass
class _PartRun:
    """A part while the run goes: its simulation, its outcome and its stepping time."""

    part: ExperimentPart
    status: str = "complete"
    reason: str | None = None
    stepping_s: float = 0.0  # wall time of its ticks after the first
    started: bool = False

    @property
    def stepped_s(self) -> float:
        """Simulated time of its ticks after the first (s)."""
        simulation = self.part.simulation
        return max(0.0, (min(simulation.t_ns, simulation.end_ns) - simulation.tick_ns) / 1e9)

    def metadata(self) -> dict:
        simulation = self.part.simulation
        stepped = self.stepped_s
        return {
            "blocks": list(simulation.blocks),
            "signals": [f"{label}.{port}" for _block, port, label in self.part.signals],
            "status": self.status,
            "reason": self.reason,
            "base_tick_s": simulation.tick_ns / 1e9,
            "stepping_wall_time_s": self.stepping_s,
            # simulated over wall time while stepping (setup and the first tick excluded)
            "real_time_factor": stepped / self.stepping_s if self.stepping_s > 0 and stepped > 0 else None,
            "block_step_times": simulation.step_times() or None,
        }


def _advance(run: _PartRun, until_ns: int, setup: bool = False) -> None:
    """Step one part up to ``until_ns`` (after setting it up); a failure ends that part only
    (KeyboardInterrupt propagates)."""
    if run.status != "complete":
        return
    start = time.perf_counter()
    try:
        if setup:
            run.part.simulation.setup(0.0)
        run.part.simulation.advance(until_ns)
    except FmuError as err:
        run.status, run.reason = "failed", str(err)
    except Exception as err:  # a Python block raised: this part failed, its rows stay
        run.status, run.reason = "failed", f"{type(err).__name__}: {err}"
    if run.started:
        run.stepping_s += time.perf_counter() - start
    run.started = True


def run_experiment(experiment: Experiment, out_dir: Path, show_progress: bool = True) -> RunOutcome:
    """Run every part of the experiment in turns of ``CHUNK_NS`` simulated time (the first
    turn is each part's first tick: setup and compiled-code loading stay out of the timing)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    header, units, columns = column_names(experiment)
    end_ns = experiment.duration_ns
    runs = [_PartRun(part) for part in experiment.parts]
    status, reason = "complete", None
    start = time.perf_counter()
    with CsvStream(out_dir / "results.csv", header) as stream:
        rows = ResultRows(stream, len(header), experiment.record_ns, end_ns)
        bar = tqdm(total=end_ns / 1e9, unit="s", desc=experiment.spec.experiment.name, delay=2.0,
                   disable=not show_progress, bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]")
        stop = _StopRequest()

        def between_ticks(_t_ns: int) -> None:
            if stop.requested:  # Ctrl-C takes effect between ticks: every written row is whole
                raise KeyboardInterrupt

        try:
            for run in runs:
                simulation = run.part.simulation
                if experiment.spec.experiment.profile:
                    simulation.enable_profiling()
                simulation.start(end_ns, [PartRecorder(rows, run.part, columns)], between_ticks)
                _advance(run, simulation.tick_ns, setup=True)
            shown = 0
            for chunk_end in range(CHUNK_NS, end_ns + CHUNK_NS, CHUNK_NS):
                for run in runs:
                    _advance(run, chunk_end)
                rows.write_before(_written_until(runs, chunk_end if chunk_end < end_ns else end_ns + 1))
                if all(r.status != "complete" for r in runs):
                    break
                bar.update(min((min(chunk_end, end_ns) - shown) / 1e9, bar.total - bar.n))  # no float overshoot
                shown = min(chunk_end, end_ns)
        except KeyboardInterrupt:
            status, reason = "interrupted", "interrupted by the user (Ctrl-C)"
            rows.write_before(_written_until(runs, end_ns + 1))
        finally:
            stop.restore()
            bar.close()
            for run in runs:
                run.part.simulation.terminate()
    wall = time.perf_counter() - start
    failed = [r for r in runs if r.status != "complete"]
    if status == "complete" and failed:
        status = "failed"
        reason = "; ".join(f"part {r.part.name!r}: {r.reason}" for r in failed)
    simulated = (rows.last_time_ns or 0) / 1e9
    stepping = sum(r.stepping_s for r in runs)
    stepped = max((r.stepped_s for r in runs), default=0.0)
    metadata = {
        "experiment": experiment.spec.experiment.name,
        "experiment_file": str(experiment.path),
        "experiment_sha256": experiment.content_hash,
        "status": status,
        "reason": reason,
        "last_recorded_time_s": simulated,
        "rows": rows.rows,
        "duration_s": end_ns / 1e9,
        "base_tick_s": experiment.tick_ns / 1e9,
        # the plant fidelity level the run used, and the levels the experiment declares
        "fidelity": experiment.fidelity,
        "fidelity_levels": list(experiment.levels),
        "coupling": experiment.spec.experiment.coupling,
        "seed": experiment.spec.experiment.seed,
        "wall_time_s": wall,
        # the whole experiment (every part) over the stepping wall time of all parts
        "real_time_factor": stepped / stepping if stepped > 0 and stepping > 0 else None,
        "real_time_factor_overall": simulated / wall if wall > 0 else None,
        # each independent part (e.g. one closed loop of a comparison) on its own
        "parts": {r.part.name: r.metadata() for r in runs},
        "units": units,
        "blocks": {name: block.describe() for p in experiment.parts for name, block in p.simulation.blocks.items()},
        "resolved_experiment": experiment.table,
        "versions": _versions(),
    }
    (out_dir / "run.json").write_text(json.dumps(metadata, indent=2, default=str) + "\n")
    return RunOutcome(status, reason, out_dir, rows.rows)


def _written_until(runs: list[_PartRun], until_ns: int) -> int:
    """Rows before this time are complete: every part still running has passed them."""
    def reached(simulation) -> int:
        return simulation.end_ns + 1 if simulation.finished else simulation.t_ns

    running = [r.part.simulation for r in runs if r.status == "complete"]
    if not running:  # every part failed: the rows up to the latest failure
        return min(until_ns, max(reached(r.part.simulation) for r in runs))
    return min([until_ns] + [reached(s) for s in running])
