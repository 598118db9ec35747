"""Stepping the independent parts of an experiment and merging their rows: the pieces that
the serial run (:class:`SerialParts`, every part in this process) and the parallel run
(:mod:`cdrm_cosim.running.parallel_parts`, parts in forked processes) share, so both step, record,
check and write the rows of results.csv with the same code.

A part is stepped in turns of ``CHUNK_NS`` of simulated time; after each turn the new rows
are checked (:func:`check_parts`) and every row all running parts have passed is written
(:func:`written_until`, :meth:`ResultRows.write_before`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import Callable

import numpy as np

from cdrm_cosim.blocks.fmu_block import FmuError
from cdrm_cosim.errors import StopRequested
from cdrm_cosim.loading.experiment import ExperimentPart, Recorded
from cdrm_cosim.running.limits import SignalCheck, Violation
from cdrm_cosim.running.results import CsvStream

#: simulated time each part advances before the next one takes its turn (ns): long enough that
#: a turn's fixed cost (a few numpy calls, the rows' checks) is small against its ticks
CHUNK_NS = 200_000_000


def chunk_ends(end_ns: int, chunk_ns: int = CHUNK_NS) -> range:
    """The simulated times (ns) each turn of ``chunk_ns`` steps the parts up to; the last one
    passes the end."""
    return range(chunk_ns, end_ns + chunk_ns, chunk_ns)


class ResultRows:
    """The rows of results.csv on the recording grid (every ``record_ns``), filled by one
    :class:`PartRecorder` per part (or with the rows a part's process sent, :meth:`put`) and
    written, in order, once every part has passed them. Columns of a part that failed stay
    empty (``nan``) from its failure on. ``stream`` None: rows that are only collected (in a
    part's process) and handed on with :meth:`take`."""

    def __init__(self, stream: CsvStream | None, width: int, record_ns: int, end_ns: int):
        self._stream = stream
        self.width = width
        self.record_ns = record_ns
        self._end_ns = end_ns
        self._pending: dict[int, np.ndarray] = {}
        self._blank = np.full(width, np.nan)  #: a new row's values before its time (copied: 4× np.full's speed)
        self._next = 0  #: index of the next row to write
        self.rows = 0
        self.last_time_ns: int | None = None

    def row(self, index: int) -> np.ndarray:
        row = self._pending.get(index)
        if row is None:
            row = self._pending[index] = self._blank.copy()
            row[0] = index * self.record_ns * 1e-9
        return row

    def fill(self, indices: np.ndarray, columns: np.ndarray | slice, values: np.ndarray) -> None:
        """Set the ``columns`` of rows ``indices[k]`` to ``values[k]``: the rows not made yet are
        made together, as views of one new block (one assignment for all of them)."""
        pending = self._pending
        listed = indices.tolist()
        made = [k for k, index in enumerate(listed) if index in pending] if pending else []
        for k in made:
            pending[listed[k]][columns] = values[k]
        if made:
            new = np.delete(np.arange(len(listed)), made)
            indices, values, listed = indices[new], values[new], indices[new].tolist()
        if not listed:
            return
        block = np.empty((len(listed), self.width))
        block[:] = self._blank
        block[:, 0] = indices * self.record_ns * 1e-9
        block[:, columns] = values
        pending.update(zip(listed, block))

    def block(self, start: int, stop: int) -> np.ndarray:
        """Rows ``start`` ≤ index < ``stop`` (not yet written) as one array (a copy)."""
        return np.array([self.row(i) for i in range(start, stop)]).reshape(-1, self.width)

    def take(self, start: int, stop: int, columns: np.ndarray) -> np.ndarray:
        """The ``columns`` of rows [start, stop) as one array; those rows are then forgotten."""
        values = self.block(start, stop)[:, columns]
        for i in range(start, stop):
            self._pending.pop(i, None)
        return values

    def put(self, start: int, values: np.ndarray, columns: np.ndarray) -> None:
        """Set the ``columns`` of rows ``start``, ``start + 1``, … to the lines of ``values``."""
        for offset, line in enumerate(values):
            self.row(start + offset)[columns] = line

    def blank(self, start: int, stop: int, first: int, size: int) -> None:
        """Empty columns ``first .. first + size`` of the unwritten rows in [start, stop)."""
        for i in range(max(start, self._next), stop):
            row = self._pending.get(i)
            if row is not None:
                row[first: first + size] = np.nan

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
    values of a slower block are). ``signals``: the part's own recorded signals and those of
    the sources copied into it (see :func:`cdrm_cosim.running.runner.part_signals`)."""

    def __init__(self, rows: ResultRows, part: ExperimentPart, columns: dict[Recorded, int],
                 signals: list[Recorded] | None = None):
        self._rows = rows
        recorded = [(part.simulation.signal(s.block, s.port), columns[s])
                    for s in (part.signals if signals is None else signals)]
        self._values = [array for array, _offset in recorded]
        self._offsets = [offset for _array, offset in recorded]
        #: the results.csv columns of :meth:`recorded_arrays`' values side by side
        self._columns = np.array([offset + k for array, offset in recorded for k in range(array.size)], dtype=np.intp)
        #: the same as a slice when they are consecutive (a faster assignment)
        contiguous = self._columns.size and (np.diff(self._columns) == 1).all()
        self._column_slice = slice(int(self._columns[0]), int(self._columns[-1]) + 1) if contiguous else self._columns
        self._tick_ns = part.simulation.tick_ns
        #: the next grid time to record (ns); set from its reports when the part steps in another process
        self.next_ns = 0

    @property
    def next_index(self) -> int:
        """The grid rows before this index have been recorded."""
        return self.next_ns // self._rows.record_ns

    def observe(self, t_ns: int) -> None:
        self.record(t_ns, self._values)

    def recorded_arrays(self) -> list[np.ndarray]:
        """The published arrays it records (for the compiled loop, which reads them for it)."""
        return self._values

    def records_at(self, t_ns: np.ndarray) -> np.ndarray:
        """Whether its tick at each of these times records a row (a grid time in [t, t + tick))."""
        record_ns = self._rows.record_ns
        return -(-t_ns // record_ns) * record_ns < t_ns + self._tick_ns

    def record_rows(self, t_ns: np.ndarray, values: np.ndarray) -> None:
        """Record the values the compiled loop read for it: a row of :meth:`recorded_arrays`'
        values side by side per tick at ``t_ns`` (each into the grid rows :meth:`record` would
        fill, made in one block: :meth:`ResultRows.fill`)."""
        record_ns, tick_ns = self._rows.record_ns, self._tick_ns
        if t_ns.size and int(t_ns[0]) + tick_ns <= self.next_ns:  # ticks recorded before (a prefix)
            live = t_ns + tick_ns > self.next_ns
            t_ns, values = t_ns[live], values[live]
        if t_ns.size == 0:
            return
        first = -(-t_ns // record_ns)  # each tick's grid rows: first ≤ index < stop
        stop = -(-(t_ns + tick_ns) // record_ns)
        counts = stop - first
        if (counts == 1).all():  # (a record interval ≥ the tick: one row each)
            indices = first
        else:
            ticks = np.repeat(np.arange(t_ns.size), counts)
            indices = first[ticks] + np.arange(ticks.size) - np.repeat(np.cumsum(counts) - counts, counts)
            values = values[ticks]
        self._rows.fill(indices, self._column_slice, values)
        self.next_ns = int(stop[-1]) * record_ns

    def record(self, t_ns: int, values: list[np.ndarray]) -> None:
        """Record ``values`` (of :meth:`recorded_arrays`, at ``t_ns``) into its rows."""
        if t_ns + self._tick_ns <= self.next_ns:
            return
        record_ns = self._rows.record_ns
        index = -(-t_ns // record_ns)
        while index * record_ns < t_ns + self._tick_ns:
            row = self._rows.row(index)
            for value, offset in zip(values, self._offsets):
                row[offset: offset + value.size] = value
            index += 1
        self.next_ns = index * record_ns


@dataclass(frozen=True)
class PartProgress:
    """What stepping changed in a part (the :class:`PartRun` fields of the same names): what a
    part's process reports after each turn, with the rows it recorded."""

    status: str
    reason: str | None
    stepping_s: float
    started: bool
    t_ns: int | None
    finished: bool
    keep: int | None
    end_ns: int | None
    step_times: dict
    recorded_ns: int  #: the grid rows before this time (ns) have been recorded


@dataclass
class PartRun:
    """A part while the run goes: its simulation, its outcome and its stepping time."""

    part: ExperimentPart
    duration_ns: int  #: the experiment's duration (ns)
    recorder: PartRecorder | None = None
    check: SignalCheck | None = None
    status: str = "complete"  # complete (also while it runs) | failed | stopped | interrupted
    reason: str | None = None
    stepping_s: float = 0.0  # wall time of its ticks after the first
    started: bool = False
    t_ns: int | None = None  #: the next tick of its simulation (ns); None before it started
    finished: bool = False  #: its simulation processed its final tick
    step_times: dict = field(default_factory=dict)  #: the blocks' step times (profiling)
    checked: int = 0  #: grid rows before this index have been checked
    #: once ended: its rows before ``keep`` are its own values; rows before ``end_ns`` are whole
    keep: int | None = None
    end_ns: int | None = None
    violation: Violation | None = None
    settled: bool = False  #: its columns after ``keep`` have been emptied
    columns: list[tuple[int, int, Recorded]] = field(default_factory=list)

    @cached_property
    def column_index(self) -> np.ndarray:
        """Every results.csv column this part records (indices)."""
        return np.concatenate([np.arange(first, first + size) for first, size, _s in self.columns] or [[]]).astype(int)

    @property
    def stepped_s(self) -> float:
        """Simulated time of its ticks after the first (s)."""
        if self.t_ns is None:
            return 0.0
        return max(0.0, (min(self.t_ns, self.duration_ns) - self.part.simulation.tick_ns) / 1e9)

    def end(self, status: str, reason: str, record_ns: int) -> None:
        """The part ends (failed, stopped or interrupted) at its current tick."""
        self.status, self.reason = status, reason
        t_ns = self.t_ns or 0
        if status == "stopped":  # the rows up to the stop time, the row at it when recorded
            self.end_ns = min(self.recorder.next_ns, t_ns + 1)
            self.keep = -(-self.end_ns // record_ns)
        else:  # an error: the rows before its tick; its values recorded so far stay
            self.end_ns = t_ns
            self.keep = self.recorder.next_index

    def progress(self) -> PartProgress:
        names = [f.name for f in fields(PartProgress) if f.name != "recorded_ns"]
        return PartProgress(**{name: getattr(self, name) for name in names}, recorded_ns=self.recorder.next_ns)

    def follow(self, progress: PartProgress) -> None:
        """Take over the progress its process reported."""
        for f in fields(PartProgress):
            if f.name != "recorded_ns":
                setattr(self, f.name, getattr(progress, f.name))
        self.recorder.next_ns = progress.recorded_ns

    def metadata(self) -> dict:
        simulation = self.part.simulation
        stepped = self.stepped_s
        return {
            "blocks": list(simulation.blocks),
            "signals": [s.signal for s in self.part.signals],
            "status": self.status,
            "reason": self.reason,
            "violation": self.violation.as_dict() if self.violation else None,
            "base_tick_s": simulation.tick_ns / 1e9,
            "stepping_wall_time_s": self.stepping_s,
            # simulated over wall time while stepping (setup and the first tick excluded)
            "real_time_factor": stepped / self.stepping_s if self.stepping_s > 0 and stepped > 0 else None,
            "block_step_times": self.step_times or None,
        }


def advance_part(run: PartRun, until_ns: int, record_ns: int, setup: bool = False) -> None:
    """Step one part up to ``until_ns`` (after setting it up); a failure or a block's stop
    request ends that part only (KeyboardInterrupt propagates)."""
    if run.status != "complete":
        return
    simulation = run.part.simulation
    ended = None
    start = time.perf_counter()
    try:
        if setup:
            simulation.setup(0.0)
        simulation.advance(until_ns)
    except StopRequested as err:  # a block asked to end the run early: not a failure
        ended = ("stopped", str(err))
    except FmuError as err:
        ended = ("failed", str(err))
    except Exception as err:  # a Python block raised: this part failed, its rows stay
        ended = ("failed", f"{type(err).__name__}: {err}")
    finally:
        run.t_ns, run.finished, run.step_times = simulation.t_ns, simulation.finished, simulation.step_times()
    if ended is not None:
        run.end(*ended, record_ns)
    if run.started:
        run.stepping_s += time.perf_counter() - start
    run.started = True


def start_part(run: PartRun, rows: ResultRows, columns: dict[Recorded, int], end_ns: int, profile: bool,
               between_ticks: Callable[[int], None]) -> None:
    """Give the part its recorder and take its first tick (setup and compiled-code loading
    stay out of its stepping time)."""
    simulation = run.part.simulation
    if profile:
        simulation.enable_profiling()
    run.recorder = PartRecorder(rows, run.part, columns, [s for _f, _n, s in run.columns])
    simulation.start(end_ns, [run.recorder], between_ticks)
    run.t_ns = 0
    advance_part(run, simulation.tick_ns, rows.record_ns, setup=True)
    if run.status == "complete":
        simulation.prepare_compiled()
    between_ticks(0)


class SerialParts:
    """Every part stepped in this process, one after the other in each turn. The same
    methods as :class:`cdrm_cosim.running.parallel_parts.ParallelParts`: ``first_tick``,
    ``advance``, ``interrupted``, ``close``."""

    def __init__(self, runs: list[PartRun], rows: ResultRows, columns: dict[Recorded, int], end_ns: int,
                 profile: bool, between_ticks: Callable[[int], None]):
        self._runs, self._rows, self._columns = runs, rows, columns
        self._end_ns, self._profile, self._between_ticks = end_ns, profile, between_ticks

    def first_tick(self) -> None:
        for run in self._runs:
            start_part(run, self._rows, self._columns, self._end_ns, self._profile, self._between_ticks)

    def advance(self, chunk_end: int) -> None:
        for run in self._runs:
            advance_part(run, chunk_end, self._rows.record_ns)

    def interrupted(self) -> None:
        """After a KeyboardInterrupt: every part already stopped between its ticks."""

    def close(self) -> None:
        for run in self._runs:
            run.part.simulation.terminate()


def check_parts(runs: list[PartRun], rows: ResultRows) -> None:
    """Check every part's newly recorded rows (one array per part, not per tick); a bad value
    fails its part from that row on. Then empty the columns of ended parts after their last
    valid row, unless a copy in a part that still runs (or ran longer) provides them."""
    for run in runs:
        if run.recorder is None:
            continue
        stop = run.recorder.next_index if run.keep is None or run.violation else run.keep
        if run.violation is not None or run.check is None or stop <= run.checked:
            continue
        violation = run.check.first_violation(rows.block(run.checked, stop), run.checked, rows.record_ns)
        run.checked = stop
        if violation is not None:
            run.violation = violation
            run.status, run.reason = "failed", violation.message()
            run.keep = violation.row
            run.end_ns = min(violation.row * rows.record_ns, run.end_ns if run.end_ns is not None else violation.row * rows.record_ns)
            run.settled = False
    for run in runs:
        if run.keep is None or run.settled or run.recorder is None:
            continue
        run.settled = True
        for first, size, signal in run.columns:
            recorders = [r for r in runs if r.recorder is not None and any(s == signal for _f, _n, s in r.columns)]
            if any(r.keep is None for r in recorders):
                continue  # a running copy records these columns
            rows.blank(max(r.keep for r in recorders), max(r.recorder.next_index for r in recorders), first, size)


def written_until(runs: list[PartRun], until_ns: int) -> int:
    """Rows before this time are complete: every part still running has passed them."""
    def reached(run: PartRun) -> int:
        if run.t_ns is None:  # not started (interrupted while setting up)
            return 0
        return run.duration_ns + 1 if run.finished else run.t_ns

    running = [r for r in runs if r.status == "complete"]
    if not running:  # every part ended: the rows up to the latest end
        return min(until_ns, max(reached(r) if r.end_ns is None else r.end_ns for r in runs))
    return min([until_ns] + [reached(r) for r in running])
