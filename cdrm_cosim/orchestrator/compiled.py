"""The compiled tick loop: stretches of ticks in which every block has a compiled step
(:mod:`cdrm_cosim.blocks.compiled`: FMUs through their C entry points, blocks whose step is
one numba kernel) run inside one numba function, many ticks per call.

The loop is the tick plan the Python loop replays (:meth:`Simulation._due
<cdrm_cosim.orchestrator.simulation.Simulation._due>`: publish, feed-through blocks, record,
the coupling's plan of the stateful blocks), translated once per hyperperiod into numba
source: each copy becomes an array copy between views of the same memory, each step the
block's kernel call with the same arguments; the values the observers record are written
into a preallocated buffer, handed to them after the call. Nothing else differs, so the
results are the Python loop's to the bit.

A stretch ends before a scenario event, before the final tick, at the end of the turn the
caller asked for, and at a failed step (the FMU's status, raised as its Python step raises
it). A step without a kernel (a Python block, an FMU with non-Real ports, a block whose step is
wrapped, e.g. for profiling) is called back from the loop: a ctypes function pointer to the
step the Python loop calls, at the same place in the tick; an exception it raises ends the
stretch there and is raised again after it, with the rows recorded before it. A simulation
none of whose blocks has a kernel stays in the Python loop.
"""

from __future__ import annotations

import ctypes
import hashlib
import heapq
import importlib.util
import os
import sys
from pathlib import Path
from typing import Callable, Protocol, Sequence

import numba
import numpy as np
from numba import carray, njit

from cdrm_cosim.blocks.base import Block
from cdrm_cosim.blocks.compiled import (
    DT,
    Address,
    CompiledStep,
    T,
    float64_pointer,
    generator_addresses,
    generator_at,
    int64_pointer,
    python_step,
)

#: the largest hyperperiod (in base ticks) translated into one loop
MAX_PHASES = 64

#: compiled loops of this process by (source, kernels): a repeated structure compiles once
_DRIVERS: dict[tuple, Callable] = {}


class RecordingObserver(Protocol):
    """An observer the compiled loop can serve: the arrays it reads, the ticks at which it
    reads them and how it takes the values read for it (one row per such tick, its arrays'
    values side by side; ``record_rows`` copies what it keeps: the loop reuses that memory)."""

    def recorded_arrays(self) -> list[np.ndarray]: ...

    def records_at(self, t_ns: np.ndarray) -> np.ndarray: ...

    def record_rows(self, t_ns: np.ndarray, values: np.ndarray) -> None: ...


#: the names the generated source uses besides its kernels. Views, copies and stores are
#: written out in the source rather than called: a cached helper called with each loop's own
#: shapes and offsets would gain one specialisation per loop, and numba's cache is not safe for
#: several processes compiling different specialisations of one function at once (numba issue
#: #10128: two pytest-xdist workers, or Dask sweep workers, on a cold cache). For the same
#: reason integers and booleans reach the kernels as values read from ``I`` (int64, bool),
#: not as literals, so a kernel has the one signature its Python call gives it.
_NAMES = {"carray": carray, "float64_pointer": float64_pointer, "generator_at": generator_at,
          "int64_pointer": int64_pointer, "np": np}


class _NotCompilable(Exception):
    """A plan the compiled loop cannot express."""


class _Writer:
    """Numba source of one loop: views of the arrays it touches (their addresses in ``A``),
    kernels as globals, floats in ``S``, integers and booleans in ``I``."""

    def __init__(self) -> None:
        self.addresses: list[int] = []
        self.views: dict[tuple[int, int], str] = {}
        self.view_lines: list[str] = []
        self.lines: list[str] = []
        self.scalars: list[float] = []
        self.integers: list[int] = []
        self.names: dict[str, object] = dict(_NAMES)
        self.objects: list[object] = []
        self.kernels: list[Callable] = []
        self.failures: list[tuple[CompiledStep, float]] = []

    def array(self, array: np.ndarray) -> str:
        """A view of the array's memory: C-contiguous float64 or int64, or float64 with
        non-negative strides (a transposed or sliced array)."""
        if not (isinstance(array, np.ndarray) and array.ndim >= 1 and (
                array.dtype in (np.float64, np.int64) and array.flags.c_contiguous
                or array.dtype == np.float64 and array.size and min(array.strides) >= 0 and array.strides[-1] % 8 == 0)):
            raise _NotCompilable
        key = (array.ctypes.data, array.shape, array.strides, array.dtype.str)
        if key not in self.views:
            name = self.views[key] = f"v{len(self.views)}"
            address = self.address(key[0])
            if array.flags.c_contiguous:
                pointer = "float64_pointer" if array.dtype == np.float64 else "int64_pointer"
                self.view_lines.append(f"    {name} = carray({pointer}({address}), {array.shape!r})")
            else:  # a float64 array of its shape and byte strides over the elements it spans
                extent = sum((n - 1) * stride for n, stride in zip(array.shape, array.strides)) // 8 + 1
                self.view_lines.append(f"    {name} = np.lib.stride_tricks.as_strided(carray(float64_pointer("
                                       f"{address}), ({extent},)), {array.shape!r}, {array.strides!r})")
        return self.views[key]

    def object(self, value: np.random.Generator) -> str:
        """A random generator: built in the loop from its bit generator's addresses (the block
        keeps it alive; ``objects`` holds it too), not passed at each call."""
        if not any(value is known for known in self.objects):
            self.objects.append(value)
            addresses = ", ".join(self.address(a) for a in generator_addresses(value))
            self.view_lines.append(f"    O{len(self.objects) - 1} = generator_at({addresses})")
        return f"O{next(i for i, known in enumerate(self.objects) if known is value)}"

    def address(self, value: int) -> str:
        self.addresses.append(value)
        return f"A[{len(self.addresses) - 1}]"

    def literal(self, value) -> str:
        """A float as an entry of ``S``, an integer as one of ``I`` and a boolean as one of
        ``I`` compared with 0 (so that loops differing only in their numbers share one compiled
        function, and a kernel gets the types its Python call gives it)."""
        if isinstance(value, (bool, np.bool_, int, np.integer)):
            self.integers.append(int(value))
            entry = f"I[{len(self.integers) - 1}]"
            return f"({entry} != 0)" if isinstance(value, (bool, np.bool_)) else entry
        if isinstance(value, (float, np.floating)):
            self.scalars.append(float(value))
            return f"S[{len(self.scalars) - 1}]"
        raise _NotCompilable

    def flags(self, values: list[int]) -> int:
        """The index in ``I`` of a run of integers (per phase: whether an operation is due)."""
        self.integers += values
        return len(self.integers) - len(values)

    def argument(self, value, dt: float) -> str:
        if value is T:
            return "t"
        if value is DT:
            return self.literal(dt)
        if isinstance(value, Address):
            return self.address(value.value)
        if isinstance(value, np.ndarray):
            return self.array(value)
        if isinstance(value, np.random.Generator):
            return self.object(value)
        return self.literal(value)

    def copy(self, indent: str, target: np.ndarray, source: np.ndarray) -> None:
        if target.shape != source.shape or target.ndim != 1:
            raise _NotCompilable
        self.lines += _element_copy(indent, f"{self.array(target)}[e]", f"{self.array(source)}[e]", target.size)

    def step(self, indent: str, step: CompiledStep | tuple[CompiledStep, ...], dt: float) -> None:
        if isinstance(step, tuple):  # a block's step as kernels called in turn
            for part in step:
                self.step(indent, part, dt)
            return
        if step.kernel not in self.kernels:
            self.kernels.append(step.kernel)
        kernel = f"K{self.kernels.index(step.kernel)}"
        self.names[kernel] = step.kernel
        call = f"{kernel}({', '.join(self.argument(a, dt) for a in step.args)})"
        if not step.status:
            self.lines.append(indent + call)
            return
        self.failures.append((step, dt))
        self.lines += [f"{indent}status = {call}", f"{indent}if status != 0:",
                       f"{indent}    return k, {len(self.failures) - 1}, status, j"]


def _array_key(array: np.ndarray) -> tuple:
    """What identifies an array's memory as the loop views it."""
    return array.ctypes.data, array.shape, array.strides, array.dtype.str


def _common_order(sequences: list[list[tuple]]) -> list[tuple] | None:
    """One order of every key that keeps each sequence's order (the phases' operations merged,
    earliest first where free), or None when none does or a sequence repeats a key."""
    rank: dict[tuple, int] = {}
    after: dict[tuple, set] = {}
    before = {}
    for sequence in sequences:
        if len(set(sequence)) != len(sequence):
            return None
        for key in sequence:
            if key not in rank:
                rank[key], after[key], before[key] = len(rank), set(), 0
        for a, b in zip(sequence, sequence[1:]):
            if b not in after[a]:
                after[a].add(b)
                before[b] += 1
    keys = list(rank)
    ready = [rank[key] for key in keys if before[key] == 0]
    heapq.heapify(ready)
    order = []
    while ready:
        key = keys[heapq.heappop(ready)]
        order.append(key)
        for later in after[key]:
            before[later] -= 1
            if before[later] == 0:
                heapq.heappush(ready, rank[later])
    return order if len(order) == len(keys) else None


def _element_copy(indent: str, target: str, source: str, size: int) -> list[str]:
    """``target = source`` for e = 0 … size − 1, element by element: a slice assignment
    (``a[:] = b``) would make numba compile its shape-mismatch error message, string formatting
    included, about 4 s in every process that compiles a loop (the shapes agree here by
    construction)."""
    return [f"{indent}for e in range({size}):", f"{indent}    {target} = {source}"]


class _PythonStep:
    """A plan's step that has no kernel, for the compiled loop: a ctypes callback ``int(double
    t, double dt)`` running it, 0 or 1 after it raised; ``failed`` raises that exception again
    (the loop stops at it, as the Python loop stops at the raise)."""

    def __init__(self, step: Callable[[float, float], None]):
        self._step = step
        self._error: BaseException | None = None
        self._callback = _CALLBACK(self._call)  # kept alive with this object
        self.compiled = CompiledStep(python_step, (Address(ctypes.cast(self._callback, ctypes.c_void_p).value), T, DT),
                                     status=True, failed=self._failed)

    def _call(self, t: float, dt: float) -> int:
        try:
            self._step(t, dt)
        except BaseException as error:  # noqa: BLE001 (raised again by _failed, after the stretch)
            self._error = error
            return 1
        return 0

    def _failed(self, status: int, t: float, dt: float) -> None:
        error, self._error = self._error, None
        raise error


#: the C prototype of a called-back step
_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double, ctypes.c_double)


def _compiled_step(step: Callable, python_steps: dict) -> CompiledStep | tuple[CompiledStep, ...]:
    """The compiled step (or steps) behind a plan's ``block.step`` (a block's own, unwrapped
    step with a kernel), else the call back of ``step`` (one per step in ``python_steps``)."""
    block = getattr(step, "__self__", None)
    if isinstance(block, Block) and "step" not in vars(block):
        compiled = block.compiled_step()
        if compiled is not None:
            return compiled
    if step not in python_steps:
        python_steps[step] = _PythonStep(step)
    return python_steps[step].compiled


class _Loop:
    """One compiled loop: its addresses, failure handlers and, per observer, the columns of
    the recorded buffer holding its arrays (start, stop)."""

    def __init__(self, driver: Callable, writer: _Writer, columns: list[tuple[int, int]]):
        self.driver = driver
        self.objects = writer.objects
        self.addresses = np.array(writer.addresses, dtype=np.int64)
        self.scalars = np.array(writer.scalars, dtype=np.float64)
        self.integers = np.array(writer.integers, dtype=np.int64)
        self.failures = writer.failures
        self.columns = columns
        self.width = columns[-1][1] if columns else 0

    def call(self, ticks: int, phase: int, t0_ns: int, recorded: np.ndarray, buffer: np.ndarray) -> tuple:
        """Run ``ticks`` ticks from ``t0_ns`` (phase ``phase`` of the hyperperiod), recording the
        ticks ``recorded`` into ``buffer``: (ticks done, failed step or −1, status, rows)."""
        return self.driver(self.addresses, self.scalars, self.integers, ticks, phase, t0_ns, recorded, buffer)


class CompiledTicks:
    """Runs the stretches of a simulation's ticks that it can in a compiled loop (see the
    module docstring). ``plans(p)`` is the tick plan of phase ``p`` (ticks with ``t // tick
    % phases == p``, after ``settled``)."""

    def __init__(self, blocks: Sequence[Block], tick_ns: int, hyperperiod_ns: int, settled_ns: int,
                 plans: Callable[[int], tuple[list, list, list]], observers: Sequence[object]):
        self._blocks = list(blocks)
        self._tick = tick_ns
        self._phases = hyperperiod_ns // tick_ns
        #: the first tick from which the pattern of due blocks repeats every hyperperiod
        self._settled = settled_ns
        self._plans = plans
        self._observers = list(observers)
        self._loops: dict[tuple, _Loop | None] = {}
        self._tick_indices = np.zeros(0, dtype=np.int64)  # 0, 1, 2 …: grown as needed
        self._buffers: dict[int, np.ndarray] = {}  # the recorded values of one call, by row width: reused
        self.usable = self._phases <= MAX_PHASES and all(
            callable(getattr(o, name, None)) for o in self._observers
            for name in ("recorded_arrays", "records_at", "record_rows"))

    def run(self, t_ns: int, last_ns: int) -> tuple[int, Callable[[], None] | None]:
        """Process the ticks at ``t_ns`` … ``last_ns`` that one compiled loop can (none when it
        cannot): (ticks done, None) or, after a failed step, (ticks before it, a call raising
        its error)."""
        ticks = (last_ns - t_ns) // self._tick + 1
        if not self.usable or t_ns < self._settled or ticks < 2:
            return 0, None
        loop = self._loop()
        if loop is None:
            return 0, None
        times = np.arange(t_ns, t_ns + ticks * self._tick, self._tick, dtype=np.int64)
        masks = [observer.records_at(times) for observer in self._observers]
        wanted = (masks[0] if len(masks) == 1 else np.logical_or.reduce(masks)) if masks else None
        every = wanted is not None and bool(wanted.all())  # (the common case: a row at every tick)
        recorded = self._ticks(ticks) if every else np.flatnonzero(wanted) if masks else self._ticks(0)
        buffer = self._buffer(recorded.size, loop.width)
        done, failed, status, rows = loop.call(ticks, (t_ns // self._tick) % self._phases, t_ns, recorded, buffer)
        ticks_recorded = recorded[:rows]
        times_recorded = times[:rows] if every else times[ticks_recorded]
        for observer, mask, (start, stop) in zip(self._observers, masks, loop.columns):
            mine = mask[:rows] if every else mask[ticks_recorded]
            if mine.all():
                observer.record_rows(times_recorded, buffer[:rows, start:stop])
            else:
                observer.record_rows(times_recorded[mine], buffer[:rows][mine, start:stop])
        if failed < 0:
            return int(done), None
        step, dt = loop.failures[failed]
        t = int(times[done]) * 1e-9
        return int(done), lambda: step.failed(int(status), t, dt)

    def _ticks(self, count: int) -> np.ndarray:
        """0 … count − 1 (a view of one array kept for the next calls)."""
        if self._tick_indices.size < count:
            self._tick_indices = np.arange(max(count, 2 * self._tick_indices.size), dtype=np.int64)
        return self._tick_indices[:count]

    def _buffer(self, rows: int, width: int) -> np.ndarray:
        """A (rows × width) array for one call's recorded values, reused by the next calls (the
        observers copy what they are handed): no fresh memory to fault in at every call."""
        kept = self._buffers.get(width)
        if kept is None or kept.shape[0] < rows:
            kept = self._buffers[width] = np.empty((max(rows, 2 * (0 if kept is None else kept.shape[0])), width))
        return kept[:rows]

    def prepare(self) -> None:
        """Translate and load the loop of the blocks' present compiled steps now (numba's
        cache, or a compile), so that the first stretch does not."""
        loop = self._loop() if self.usable else None
        if loop is not None:  # a call of no ticks: numba compiles or loads it for these argument types
            loop.call(0, 0, 0, np.zeros(0, dtype=np.int64), np.empty((0, loop.width)))

    def _loop(self) -> _Loop | None:
        steps = [block.compiled_step() for block in self._blocks]
        if all(step is None for step in steps):
            return None
        key = tuple(steps)  # by identity; the keys keep them alive (no id reused by another step)
        if key not in self._loops:
            try:
                self._loops[key] = self._translate()
            except _NotCompilable:
                self._loops[key] = None
        return self._loops[key]

    def _translate(self) -> _Loop:
        """The numba source of the plans of one hyperperiod, compiled (once per structure)."""
        writer = _Writer()
        first = -(-self._settled // (self._tick * self._phases)) * self._tick * self._phases
        arrays = [a for observer in self._observers for a in observer.recorded_arrays()]
        columns, offset = [], 0
        for observer in self._observers:
            width = sum(array.size for array in observer.recorded_arrays())
            columns.append((offset, offset + width))
            offset += width
        python_steps: dict = {}

        def operations(t_ns: int) -> list[tuple[tuple, Callable[[str], None]]]:
            """The plan at ``t_ns`` as (key, write(indent)) in execution order; equal keys in
            two phases are the same operation."""
            publish, feedthrough, stepping = self._plans(t_ns)
            found = []

            def copy(target, source):
                found.append((("copy", _array_key(target), _array_key(source)),
                              lambda indent: writer.copy(indent, target, source)))

            def step(function, dt):
                found.append((("step", function, dt),
                              lambda indent: writer.step(indent, _compiled_step(function, python_steps), dt)))

            for published, output_buffer in publish:
                copy(published, output_buffer)
            for copies, function, dt in feedthrough:
                for target, source in copies:
                    copy(target, source)
                step(function, dt)
            found.append((("record",), record))
            for copies, function, dt in stepping:
                for target, source in copies:
                    copy(target, source)
                step(function, dt)
            return found

        def record(indent: str) -> None:
            writer.lines.append(f"{indent}if j < m and recorded[j] == k:")
            offset = 0
            for array in arrays:
                if array.ndim != 1:
                    raise _NotCompilable
                writer.lines += _element_copy(indent + "    ", f"buffer[j, {offset} + e]", f"{writer.array(array)}[e]",
                                              array.size)
                offset += array.size
            writer.lines.append(f"{indent}    j += 1")

        plans = [operations(first + phase * self._tick) for phase in range(self._phases)]
        order = _common_order([[key for key, _write in plan] for plan in plans])
        if order is not None:  # every operation written once, guarded by the phases it is due in
            writes = {key: write for plan in plans for key, write in plan}
            due = [{key for key, _write in plan} for plan in plans]
            for key in order:
                phases = [int(key in keys) for keys in due]
                if all(phases):
                    writes[key]("        ")
                else:
                    writer.lines.append(f"        if I[{writer.flags(phases)} + p] != 0:")
                    writes[key]("            ")
        else:  # the phases order their operations differently: one branch per phase
            for phase, plan in enumerate(plans):
                writer.lines.append(f"        {'if' if phase == 0 else 'elif'} p == {phase}:")
                for _key, write in plan:
                    write("            ")
        source = "\n".join([
            "def loop(A, S, I, ticks, phase, t0_ns, recorded, buffer):",
            *writer.view_lines,
            "    j = 0", "    m = recorded.shape[0]", "    status = 0",
            "    for k in range(ticks):",
            f"        t = (t0_ns + k * {self._tick}) * 1e-9",
            f"        p = (phase + k) % {self._phases}", *writer.lines,
            "    return ticks, -1, status, j", ""])
        key = (source, tuple(writer.kernels))
        if key not in _DRIVERS:
            _DRIVERS[key] = _driver(source, writer.names)
        return _Loop(_DRIVERS[key], writer, columns)


def loop_cache() -> Path:
    """Where generated loops are kept, compiled (``CDRM_COSIM_LOOP_CACHE``, else the user's
    cache directory)."""
    given = os.environ.get("CDRM_COSIM_LOOP_CACHE")
    base = Path(given) if given else Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "cdrm-cosim"
    return base / "compiled-loops" if not given else base


def _in_memory(source: str, names: dict[str, object]) -> Callable:
    namespace = dict(names)
    exec(compile(source, "<compiled tick loop>", "exec"), namespace)  # noqa: S102 (our own generated source)
    return njit(namespace["loop"])


def _driver(source: str, names: dict[str, object]) -> Callable:
    """The loop compiled by numba, cached on disk: its source goes into a module named by the
    hash of that source, of numba's version, of this module and the compiled-step module (the
    views, copies and FMI calls) and of every module file its kernels come from (a changed
    kernel makes another module), importing its kernels by name; numba caches it beside. A kernel that is not a module's global (or a cache that cannot be written)
    compiles in memory only."""
    kernels = {name: value for name, value in names.items() if name.startswith("K")}
    imports = []
    digest = hashlib.sha256(source.encode() + numba.__version__.encode())
    for helpers in (__file__, sys.modules[CompiledStep.__module__].__file__):  # the views, copies, FMI calls
        digest.update(Path(helpers).read_bytes())
    for name, kernel in sorted(kernels.items()):
        function = getattr(kernel, "py_func", None)
        module = sys.modules.get(getattr(function, "__module__", ""), None)
        if module is None or getattr(module, function.__name__, None) is not kernel or not getattr(module, "__file__", None):
            return _in_memory(source, names)
        imports.append(f"from {module.__name__} import {function.__name__} as {name}")
        digest.update(Path(module.__file__).read_bytes())
    text = "\n".join(["# generated by cdrm_cosim.orchestrator.compiled: one compiled tick loop",
                       "from numba import njit",
                       "import numpy as np", "from numba import carray",
                       "from cdrm_cosim.blocks.compiled import float64_pointer, generator_at, int64_pointer",
                       *imports, "", "", "@njit(cache=True)", source])
    directory = loop_cache()
    path = directory / f"loop_{digest.hexdigest()[:24]}.py"
    try:
        if not path.is_file():
            directory.mkdir(parents=True, exist_ok=True)
            partial = path.with_suffix(f".{os.getpid()}.tmp")
            partial.write_text(text)
            os.replace(partial, path)
    except OSError:
        return _in_memory(source, names)
    name = f"cdrm_cosim_loop_{path.stem}"
    if name not in sys.modules:  # importable by name: numba's cache refers to it so
        spec = importlib.util.spec_from_file_location(name, path)
        sys.modules[name] = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(sys.modules[name])
    return sys.modules[name].loop
