"""The independent parts of one experiment stepped in parallel processes (``--jobs``).

After the experiment is loaded, this process forks one child per group of parts (``jobs``
groups, parts dealt out in turn); the children inherit the imported modules and compiled
kernels, and each sets up its own blocks (its own FMU instances: nothing set up before the
fork is used by two processes). A child steps its parts exactly as the serial run does
(:mod:`cdrm_cosim.running.stepping`) and, after a turn of ``CHUNK_NS`` (at most every ``REPORT_S``),
sends a report over its pipe: each part's progress and the rows it recorded (its columns
only). This process merges the reports into the same :class:`~cdrm_cosim.running.stepping.ResultRows`
and, turn by turn once every running part has passed it, checks and writes the rows with
the serial code, so results.csv is byte for byte the serial one.

Signals: the children ignore SIGINT (a Ctrl-C reaches the whole process group); this process
stops them between their ticks (:meth:`ParallelParts.interrupted`) and takes in the rows they
recorded. A child sent SIGTERM on its own ends its parts as interrupted between their ticks
and reports them; the other children's parts go on. A child dies with this process (``PR_SET_PDEATHSIG``); a child that
dies (killed, a crash in an FMU), or that cannot be started, fails its parts (at their last
reported tick) while the others go on.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Callable

import numpy as np

from cdrm_cosim.errors import bad_argument
from cdrm_cosim.loading.experiment import Recorded
from cdrm_cosim.running.stepping import (PartProgress, PartRecorder, PartRun, ResultRows, advance_part, chunk_ends,
                                 start_part)

#: the parent's message to a child: stop between your ticks (an int instead: end that part)
STOP = "stop"
#: how long a child may take to stop between its ticks before it is killed (s)
STOP_TIMEOUT_S = 10.0
#: how often the parent looks at its stop flag while it waits for reports (s)
POLL_S = 0.05
#: a child reports at most this often (wall s): the rows of several turns then go in one
#: report (fewer messages to pickle and merge); a slower turn is reported at its end
REPORT_S = 0.02
#: the reason of a part whose process was sent SIGTERM
TERMINATED = "its process was sent SIGTERM"


def parse_jobs(value: str | int | None) -> int | None:
    """The ``jobs`` argument: ``"auto"`` (or None) → None; a whole number ≥ 1 → itself; else
    a one-line UsageError."""
    if value is None or (isinstance(value, str) and value.strip() == "auto"):
        return None
    number = value
    if isinstance(value, str):
        try:
            number = int(value.strip())
        except ValueError:
            number = None
    if isinstance(number, bool) or not isinstance(number, int) or number < 1:
        raise bad_argument("jobs", f"must be 'auto' or a whole number >= 1, got {value!r}")
    return number


def usable_cpus() -> int:
    """The CPUs this process may run on (its affinity mask)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def processes_for(jobs: int | None, parts: int) -> int:
    """How many processes step the parts; 1: this process alone, serially. One part, no
    ``fork`` on this platform, or a run from another thread than the main one: 1. ``jobs``
    None (auto): min(parts, usable CPUs), and 1 while other threads run in this process
    (forking those is not safe); a number: min(jobs, parts)."""
    if parts < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return 1
    if threading.current_thread() is not threading.main_thread():
        return 1
    if jobs is None:
        jobs = usable_cpus() if threading.active_count() == 1 else 1
    return max(1, min(jobs, parts))


@dataclass(frozen=True)
class Report:
    """What a child sends after each turn (the first: after the parts' first tick)."""

    #: per part: its index, its progress, the first grid row it sends and those rows (its columns)
    parts: list[tuple[int, PartProgress, int, np.ndarray]]
    last: bool  #: the child sends nothing more


@dataclass
class _Group:
    """One child and the parts it steps, seen from the parent."""

    indices: list[int]
    process: multiprocessing.process.BaseProcess
    conn: Connection
    inbox: deque = field(default_factory=deque)
    done: bool = False  #: it sent its last report
    dead: bool = False  #: its pipe closed without one
    released: set = field(default_factory=set)  #: parts it was told to end


def _exit_reason(process) -> str:
    code = process.exitcode
    if code is None:
        return "it stopped answering"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def _prctl(option: int, argument) -> None:
    """Linux ``prctl``; nothing elsewhere."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(option, argument, 0, 0, 0)
    except (OSError, AttributeError, TypeError):
        pass


class _Control:
    """The child's side of the parent's messages, read between ticks."""

    def __init__(self, conn: Connection):
        self._conn = conn
        self.ended: set[int] = set()
        self.terminated = False  #: this process was sent SIGTERM
        self.armed = False  #: every part has started: SIGTERM now ends them (before: at once after)

    def terminate(self, _signum=None, _frame=None) -> None:
        """The SIGTERM handler: the parts end at their next tick."""
        self.terminated = True

    def between_ticks(self, _t_ns: int = 0) -> None:
        """Raise KeyboardInterrupt when the parent says stop (or is gone), or on SIGTERM."""
        if self.terminated and self.armed:
            raise KeyboardInterrupt
        while self._conn.poll():
            try:
                message = self._conn.recv()
            except (EOFError, OSError):
                raise KeyboardInterrupt from None
            if message == STOP:
                raise KeyboardInterrupt
            self.ended.add(message)


class ParallelParts:
    """The parts stepped in ``processes`` forked children; the same methods as
    :class:`cdrm_cosim.running.stepping.SerialParts`. ``between_ticks(t_ns)`` raises
    KeyboardInterrupt once the run is to stop; it is called while waiting for reports."""

    def __init__(self, runs: list[PartRun], rows: ResultRows, columns: dict[Recorded, int], end_ns: int,
                 profile: bool, between_ticks: Callable[[int], None], processes: int):
        self.processes = processes
        self._runs, self._rows, self._columns = runs, rows, columns
        self._end_ns, self._profile, self._between_ticks = end_ns, profile, between_ticks
        self._groups: list[_Group] = []

    # -- the parent ---------------------------------------------------------------------------
    def first_tick(self) -> None:
        """Fork the children (each sets its parts up and takes their first tick) and take in
        their first reports."""
        for run in self._runs:  # this process's view of each part's rows, set from the reports
            run.recorder = PartRecorder(self._rows, run.part, self._columns, [s for _f, _n, s in run.columns])
        context = multiprocessing.get_context("fork")
        parent = os.getpid()
        for g in range(self.processes):
            indices = list(range(g, len(self._runs), self.processes))
            mine, theirs = context.Pipe()
            name = "part:" + "+".join(self._runs[i].part.name for i in indices)
            process = context.Process(target=self._child, args=(indices, theirs, mine, parent, name), name=name,
                                      daemon=True)
            try:
                process.start()
            except OSError as err:  # no process to be had (a process or memory limit): its parts fail
                mine.close()
                for i in indices:
                    self._runs[i].end("failed", f"no process could be started for it: {err.strerror or err}",
                                      self._rows.record_ns)
                continue
            finally:
                theirs.close()
            self._groups.append(_Group(indices, process, mine))
        self._take_until(0)

    def advance(self, chunk_end: int) -> None:
        """Take in reports until every running part has stepped up to ``chunk_end`` (ns)."""
        self._take_until(chunk_end)

    def interrupted(self) -> None:
        """After Ctrl-C / SIGTERM: stop every child between its ticks and take in all the rows
        they recorded."""
        self._stop_children()
        for group in self._groups:
            while group.inbox:
                self._apply(group.inbox.popleft())
            if group.dead:
                self._lost(group)

    def close(self) -> None:
        """Every child ended and reaped, every pipe closed."""
        self._stop_children()
        for group in self._groups:
            group.process.join()
            group.conn.close()

    def _stop_children(self) -> None:
        """Tell every child that still steps to stop, and read its reports (a child blocked on
        a full pipe could not hear it) until it sent its last; one that has not within
        ``STOP_TIMEOUT_S`` is killed."""
        for group in self._live():
            self._send(group, STOP)
        deadline = time.monotonic() + STOP_TIMEOUT_S
        while self._live() and time.monotonic() < deadline:
            self._receive(check_stop=False)
        for group in self._live():
            group.process.kill()
            group.dead = True

    def _live(self) -> list[_Group]:
        return [g for g in self._groups if not g.done and not g.dead]

    @staticmethod
    def _send(group: _Group, message) -> None:
        try:
            group.conn.send(message)
        except OSError:  # it is gone: its pipe's end tells
            pass

    def _behind(self, group: _Group, until_ns: int) -> bool:
        """Some running part of the group has not been reported past ``until_ns`` (its first
        tick, for 0)."""
        return any(run.status == "complete" and (run.t_ns is None or not run.finished and run.t_ns < until_ns)
                   for run in (self._runs[i] for i in group.indices))

    def _take_until(self, until_ns: int) -> None:
        for group in self._groups:  # parts ended here (a bad value) need no more stepping
            for i in group.indices:
                if self._runs[i].status != "complete" and i not in group.released and not group.done:
                    group.released.add(i)
                    self._send(group, i)
        for group in self._groups:
            while self._behind(group, until_ns):
                if group.inbox:
                    self._apply(group.inbox.popleft())
                    continue
                if group.dead:
                    self._lost(group)
                    break
                if group.done:
                    break
                self._receive()

    def _receive(self, check_stop: bool = True) -> None:
        """Read the reports that arrive within ``POLL_S``; note a closed pipe."""
        live = {g.conn: g for g in self._live()}
        for conn in wait(list(live), POLL_S) if live else ():
            group = live[conn]
            try:
                report = conn.recv()
            except (EOFError, OSError):
                group.dead = True
                continue
            group.inbox.append(report)
            group.done = report.last
        if check_stop:
            self._between_ticks(0)

    def _apply(self, report: Report) -> None:
        for i, progress, first, values in report.parts:
            run = self._runs[i]
            if run.status != "complete":  # ended here (a bad value): what it stepped since is not kept
                continue
            self._rows.put(first, values, run.column_index)
            run.follow(progress)

    def _lost(self, group: _Group) -> None:
        """Its child died: its running parts fail at their last reported tick."""
        group.process.join(1.0)
        reason = f"the process stepping this part ended unexpectedly ({_exit_reason(group.process)})"
        for i in group.indices:
            if self._runs[i].status == "complete":
                self._runs[i].end("failed", reason, self._rows.record_ns)

    # -- a child ------------------------------------------------------------------------------
    def _child(self, indices: list[int], conn: Connection, parents_end: Connection, parent: int, name: str) -> None:
        control = _Control(conn)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, control.terminate)
        _prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG: end with the parent
        _prctl(15, name[:15].encode())  # PR_SET_NAME: `ps` shows which parts it steps
        if os.getppid() != parent:
            os._exit(1)
        parents_end.close()
        for group in self._groups:  # the pipes of the children forked before this one
            group.conn.close()
        runs = [self._runs[i] for i in indices]
        rows = [ResultRows(None, self._rows.width, self._rows.record_ns, self._end_ns) for _run in runs]  # one per part
        sent = [0] * len(runs)

        def report(last: bool) -> None:
            parts = []
            for k, run in enumerate(runs):
                if run.recorder is None:
                    continue
                stop = run.recorder.next_index
                parts.append((indices[k], run.progress(), sent[k], rows[k].take(sent[k], stop, run.column_index)))
                sent[k] = stop
            conn.send(Report(parts, last))

        def running() -> bool:
            for i in control.ended:
                run = self._runs[i]
                if run.status == "complete":
                    run.status = "failed"  # ended by the parent (a bad value): no longer stepped
            return any(run.status == "complete" for run in runs)

        try:
            try:
                for run in runs:
                    run.recorder = None
                for run, own in zip(runs, rows):
                    start_part(run, own, self._columns, self._end_ns, self._profile, control.between_ticks)
                control.armed = True
                report(last=not running())
                reported = time.perf_counter()
                for chunk_end in chunk_ends(self._end_ns):
                    control.between_ticks()
                    if not running():  # the parent ended the last running part: say so, with the rows since the last report
                        report(last=True)
                        break
                    for run in runs:
                        advance_part(run, chunk_end, self._rows.record_ns)
                    last = not running() or chunk_end >= self._end_ns
                    if last or time.perf_counter() - reported >= REPORT_S:
                        report(last)
                        reported = time.perf_counter()
                    if last:
                        break
            except KeyboardInterrupt:
                if control.terminated:
                    for run in runs:
                        if run.status == "complete" and not run.finished:
                            run.end("interrupted", TERMINATED, self._rows.record_ns)
                report(last=True)
        except OSError:  # the parent is gone
            pass
        finally:
            for run in runs:
                run.part.simulation.terminate()
            conn.close()
