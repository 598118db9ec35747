"""Functions run in forked child processes while the caller goes on (the next run steps, the
report's other runs are drawn): how ``cdrm-cosim run`` draws figures beside its stepping.

A child is a ``fork`` of the caller after its imports (a few ms: matplotlib, the models and
the run's data are already loaded); it runs one function, sends back its value or its error
as one line, and exits without the caller's exit handlers. At most ``limit`` children run at
once (default: the CPU count); :meth:`Background.wait` collects every outcome in the order
the jobs were submitted. Without ``os.fork`` (Windows), or with ``fork=False``, each job runs
in the caller at submission, with the same error capture: one code path, the same outcomes.
"""

from __future__ import annotations

import os
import pickle
import signal
import time
from dataclasses import dataclass
from typing import Any, BinaryIO, Callable

from cdrm_cosim.errors import UsageError


@dataclass(frozen=True)
class Outcome:
    """What one job gave: its value, or its error as one line."""

    label: str
    value: Any = None
    error: str | None = None  # one line: "ErrorType: message" (a UsageError / OSError: its message)
    usage: bool = False  # the error was bad input or an output that cannot be written (exit code 2)
    seconds: float = 0.0  # wall time of the job itself (s)
    cpu_seconds: float = 0.0  # CPU time of the job's process while it ran (s)

    @property
    def exit_code(self) -> int:
        """0 done, 2 bad input / unwritable output, 1 any other error."""
        return 0 if self.error is None else 2 if self.usage else 1


def _capture(label: str, function: Callable[..., Any], args: tuple) -> Outcome:
    start, cpu = time.perf_counter(), time.process_time()

    def ended(**fields) -> Outcome:
        return Outcome(label, seconds=time.perf_counter() - start, cpu_seconds=time.process_time() - cpu, **fields)

    try:
        value = function(*args)
    except UsageError as err:
        return ended(error=str(err), usage=True)
    except OSError as err:
        where = f"{err.filename}: " if getattr(err, "filename", None) else ""
        return ended(error=f"{where}{err.strerror or err}", usage=True)
    except Exception as err:  # noqa: BLE001 - reported as one line, the caller decides
        text = str(err).splitlines()[0] if str(err) else ""
        return ended(error=f"{type(err).__name__}: {text}".rstrip(": "))
    return ended(value=value)


@dataclass
class _Child:
    label: str
    pid: int
    pipe: BinaryIO  # the read end of the child's outcome
    reaped: bool = False  # waited for (its pid may be anyone's now)


class Background:
    """Jobs in forked children (see the module docstring). Use as a context manager: leaving
    it early (an error, an interrupt) ends the children still running (SIGTERM) and reaps them."""

    def __init__(self, limit: int | None = None, fork: bool = True):
        self.limit = max(1, limit or os.cpu_count() or 1)
        self.fork = fork and hasattr(os, "fork")
        self._pending: list[_Child | Outcome] = []

    def submit(self, label: str, function: Callable[..., Any], *args: Any, nice: int = 0) -> None:
        """Run ``function(*args)`` in a child (or here, without fork); its value must pickle.
        ``nice``: the child's niceness above the caller's (10: it takes the CPU the caller
        leaves, so a run stepping beside it keeps its pace on a busy machine)."""
        if not self.fork:
            self._pending.append(_capture(label, function, args))
            return
        while sum(isinstance(p, _Child) for p in self._pending) >= self.limit:
            oldest = next(i for i, p in enumerate(self._pending) if isinstance(p, _Child))
            self._pending[oldest] = self._collect(self._pending[oldest])
        read_fd, write_fd = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: one job, its outcome down the pipe, then out
            code = 0
            try:
                os.close(read_fd)
                for number in (signal.SIGINT, signal.SIGTERM):
                    signal.signal(number, signal.SIG_DFL)
                if nice:
                    os.nice(nice)
                outcome = _capture(label, function, args)
                try:
                    data = pickle.dumps(outcome)
                except Exception as err:  # noqa: BLE001 - a value that does not pickle is the job's error
                    data = pickle.dumps(Outcome(label, error=f"result not transferable: {err}", seconds=outcome.seconds,
                                                cpu_seconds=outcome.cpu_seconds))
                with os.fdopen(write_fd, "wb") as pipe:
                    pipe.write(data)
            except BaseException:  # noqa: BLE001 - nothing may escape into the caller's code
                code = 1
            finally:
                os._exit(code)
        os.close(write_fd)
        self._pending.append(_Child(label, pid, os.fdopen(read_fd, "rb")))

    def _collect(self, child: _Child) -> Outcome:
        data = child.pipe.read()
        child.pipe.close()
        _pid, status = os.waitpid(child.pid, 0)
        child.reaped = True
        try:
            return pickle.loads(data)
        except Exception:  # noqa: BLE001 - the child died before it could answer
            how = (f"killed by signal {os.WTERMSIG(status)}" if os.WIFSIGNALED(status)
                   else f"exit status {os.WEXITSTATUS(status)}")
            return Outcome(child.label, error=f"the drawing process ended without a result ({how})")

    def wait(self) -> list[Outcome]:
        """Every job's outcome, in submission order (waiting for the children still running)."""
        outcomes = [p if isinstance(p, Outcome) else self._collect(p) for p in self._pending]
        self._pending = []
        return outcomes

    def __enter__(self) -> "Background":
        return self

    def __exit__(self, *exc) -> None:
        for child in self._pending:
            if isinstance(child, _Child):
                if not child.reaped:
                    try:
                        os.kill(child.pid, signal.SIGTERM)
                        os.waitpid(child.pid, 0)
                    except OSError:
                        pass
                    child.reaped = True
                child.pipe.close()
        self._pending = []
