"""Run an experiment into a run directory: results.csv streamed during the run, run.json
with provenance and status, figures at the end.

``results.csv``: ``time`` (s) first, then one column per recorded signal element
(``block.port`` or ``block.port[i]``); units are in ``run.json``. Every row is flushed as it
is written, so a failed or interrupted run keeps all rows up to its last completed tick.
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
from cdrm_cosim.experiment import Experiment
from cdrm_cosim.results import CsvStream


class ResultsRecorder:
    """Observer writing the chosen signals at every ``decimation``-th tick."""

    def __init__(self, stream: CsvStream, experiment: Experiment):
        simulation = experiment.simulation
        self._stream = stream
        self._arrays = [simulation.signal(block, port) for block, port, _label in experiment.signals]
        self._row = np.zeros(1 + sum(a.size for a in self._arrays))
        self._slices = []
        offset = 1
        for array in self._arrays:
            self._slices.append(self._row[offset : offset + array.size])
            offset += array.size
        self._every_ns = simulation.tick_ns * experiment.spec.outputs.decimation
        self.rows = 0
        self.last_time_ns: int | None = None

    def observe(self, t_ns: int) -> None:
        if t_ns % self._every_ns == 0:
            self._row[0] = t_ns * 1e-9
            for target, array in zip(self._slices, self._arrays):
                target[:] = array
            self._stream.write_row(self._row)
            self.rows += 1
            self.last_time_ns = t_ns


def column_names(experiment: Experiment) -> tuple[list[str], dict[str, str]]:
    """CSV header and the unit of each column."""
    header, units = ["time"], {"time": "s"}
    for block_name, port_name, label in experiment.signals:
        port = experiment.simulation.blocks[block_name].output_port(port_name)
        for element in port.element_names():
            column = f"{label}.{element}"
            header.append(column)
            units[column] = port.unit
    return header, units


class _SteppingClock:
    """Wall time from the second recorded tick on: excludes setup and the first tick, where
    compiled code is loaded (or compiled on a fresh install)."""

    def __init__(self) -> None:
        self.start_ns: int | None = None
        self.start_wall = 0.0

    def observe(self, t_ns: int) -> None:
        if self.start_ns is None and t_ns > 0:
            self.start_ns, self.start_wall = t_ns, time.perf_counter()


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


def run_experiment(experiment: Experiment, out_dir: Path, show_progress: bool = True) -> RunOutcome:
    out_dir.mkdir(parents=True, exist_ok=True)
    simulation = experiment.simulation
    header, units = column_names(experiment)
    status, reason, failed_at = "complete", None, None
    start = time.perf_counter()
    recorder = None
    with CsvStream(out_dir / "results.csv", header) as stream:
        recorder = ResultsRecorder(stream, experiment)
        bar = tqdm(total=experiment.duration_ns / 1e9, unit="s", desc=experiment.spec.experiment.name,
                   delay=2.0, disable=not show_progress, bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]")
        shown = [0]
        stop = _StopRequest()

        def progress(t_ns: int) -> None:
            if stop.requested:  # Ctrl-C takes effect between ticks: every written row is whole
                raise KeyboardInterrupt
            if t_ns - shown[0] >= 10_000_000:  # every 10 ms of simulated time
                bar.update((t_ns - shown[0]) / 1e9)
                shown[0] = t_ns

        clock = _SteppingClock()
        if experiment.spec.experiment.profile:
            simulation.enable_profiling()
        try:
            simulation.setup(0.0)
            simulation.run(experiment.duration_ns, [recorder, clock], progress)
        except FmuError as err:
            status, reason = "failed", str(err)
        except KeyboardInterrupt:
            status, reason = "interrupted", "interrupted by the user (Ctrl-C)"
        except Exception as err:  # a Python block raised: the run failed, the rows stay
            status, reason = "failed", f"{type(err).__name__}: {err}"
        finally:
            stop.restore()
            bar.close()
            simulation.terminate()
    end = time.perf_counter()
    wall = end - start
    if status != "complete":
        failed_at = None if recorder.last_time_ns is None else recorder.last_time_ns / 1e9
    simulated = (recorder.last_time_ns or 0) / 1e9
    metadata = {
        "experiment": experiment.spec.experiment.name,
        "experiment_file": str(experiment.path),
        "experiment_sha256": experiment.content_hash,
        "status": status,
        "reason": reason,
        "last_recorded_time_s": failed_at if status != "complete" else simulated,
        "rows": recorder.rows,
        "duration_s": experiment.duration_ns / 1e9,
        "base_tick_s": simulation.tick_ns / 1e9,
        "coupling": simulation.coupling,
        "seed": experiment.spec.experiment.seed,
        "wall_time_s": wall,
        # simulated over wall time while stepping (setup and the first tick excluded)
        "real_time_factor": (simulated - clock.start_ns / 1e9) / (end - clock.start_wall)
        if clock.start_ns is not None and simulated * 1e9 > clock.start_ns else None,
        "real_time_factor_overall": simulated / wall if wall > 0 else None,
        "block_step_times": simulation.step_times() or None,
        "units": units,
        "blocks": {name: block.describe() for name, block in simulation.blocks.items()},
        "resolved_experiment": experiment.table,
        "versions": _versions(),
    }
    (out_dir / "run.json").write_text(json.dumps(metadata, indent=2, default=str) + "\n")
    return RunOutcome(status, reason, out_dir, recorder.rows)
