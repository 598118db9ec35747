"""The fixed-step multi-rate co-simulation loop.

Time is an integer count of nanoseconds stepping by the base tick (the GCD of all periods
and offsets). A block is due when t ≥ offset and (t − offset) mod period = 0. Within the
tick at t:
  1. due non-feed-through blocks (FMUs, delays) publish the outputs their last step produced
     (their values at t); scenario events due at t are applied;
  2. due feed-through blocks (controllers, sources) read their inputs (the published values,
     held since the source's last update) and step, in dependency order;
  3. observers record the signals at t;
  4. due non-feed-through blocks read their inputs and step from t to t + period, as the
     coupling algorithm says (:mod:`~cdrm_cosim.orchestrator.coupling`: Jacobi — all read,
     then all step — or Gauss-Seidel — in order, each reading the fresh outputs of those
     stepped before it in this tick).
A final tick at the end time publishes and records without stepping the non-feed-through
blocks further.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from cdrm_cosim.blocks.base import Block
from cdrm_cosim.orchestrator.compiled import CompiledTicks
from cdrm_cosim.orchestrator.coupling import coupling_algorithm
from cdrm_cosim.orchestrator.schedule import (
    Connection,
    base_tick,
    check_connection_rates,
    feedthrough_order,
)


@dataclass(frozen=True)
class Event:
    """At ``time_ns`` set parameter or input ``name`` of ``block`` to ``value``."""

    time_ns: int
    block: str
    name: str
    value: float | tuple[float, ...]


class Observer(Protocol):
    def observe(self, t_ns: int) -> None: ...


class Simulation:
    """Blocks, connections and events wired for stepping; see the module docstring."""

    def __init__(
        self,
        blocks: list[Block],
        connections: list[Connection],
        events: list[Event] = (),
        coupling: str = "jacobi",
        compiled_loop: bool = True,
    ):
        #: the coupling algorithm of the non-feed-through blocks (by name, see ``COUPLINGS``)
        self.coupling_algorithm = coupling_algorithm(coupling)
        self.blocks = {block.name: block for block in blocks}
        self.connections = list(connections)
        self.events = sorted(events, key=lambda e: e.time_ns)
        self.coupling = coupling
        #: whether stretches of compiled steps run in one compiled loop (the results are the same)
        self.compiled_loop = compiled_loop
        check_connection_rates(self.blocks, self.connections)
        self.tick_ns = base_tick([b.period_ns for b in blocks] + [b.offset_ns for b in blocks if b.offset_ns])
        self.feedthrough = [self.blocks[n] for n in feedthrough_order(self.blocks, self.connections)]
        self.stateful = [b for b in blocks if not b.feedthrough]
        # published values: feed-through blocks publish their output arrays directly,
        # non-feed-through blocks into copies refreshed when they are due (or directly, when
        # that cannot be told apart: see _publishes_in_place)
        self.signals: dict[tuple[str, str], np.ndarray] = {}
        self._published: dict[str, np.ndarray] = {}
        for block in blocks:
            if block.feedthrough:
                self.signals.update({(block.name, n): a for n, a in block.outputs.items()})
                continue
            in_place = self._publishes_in_place(block)
            published = self._published[block.name] = block.output_buffer if in_place else block.output_buffer.copy()
            offset = 0
            for port in block.output_ports:
                self.signals[(block.name, port.name)] = published[offset : offset + port.size]
                offset += port.size
        # per target block: (input array, published source array, fresh source array, source name)
        self._reads: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray, str]]] = {
            name: [] for name in self.blocks
        }
        for c in self.connections:
            target = self.blocks[c.target]
            published = self.signals[(c.source, c.source_port)]
            if target.feedthrough and target.alias_inputs:
                # a feed-through block reads published values only: its input *is* that array
                target.inputs[c.target_port] = published
                continue
            self._reads[c.target].append(
                (target.inputs[c.target_port], published, self.blocks[c.source].outputs[c.source_port], c.source)
            )

    def _publishes_in_place(self, block: Block) -> bool:
        """Whether a non-feed-through block's output buffer can serve as its published values
        (saving a copy per tick): when it is due at every tick from t = 0. Its outputs change
        only in its step, and both couplings read a block's published values only before it
        steps in a tick (after it, Gauss-Seidel reads its fresh outputs, the same array); the
        next tick would publish them before any read. Nobody can see the difference. (A
        block with an offset publishes, until it is first due, the values it had before its
        initialisation; an iterative coupling, stepping a block again, would need the copy.)"""
        return block.offset_ns == 0 and block.period_ns == self.tick_ns

    def signal(self, block: str, port: str) -> np.ndarray:
        """The published value array of an output (updated in place as the run goes)."""
        return self.signals[(block, port)]

    def setup(self, t0: float = 0.0) -> None:
        for block in self.blocks.values():
            block.setup()
        for block in self.blocks.values():
            block.initialize(t0)

    def terminate(self) -> None:
        for block in self.blocks.values():
            block.terminate()

    def _due(self, t_ns: int) -> tuple[list, list, list]:
        """What is due at ``t_ns``, ready for the tick loop: (published arrays with their
        blocks' output buffers, the feed-through plan, the coupling's plan of the stateful
        blocks). A plan lists, in execution order, (copies into inputs, step, dt); aliased
        inputs need no copy."""

        def due(block: Block) -> bool:
            return t_ns >= block.offset_ns and (t_ns - block.offset_ns) % block.period_ns == 0

        stepping = [(b, b.period_ns * 1e-9, self._reads[b.name]) for b in self.stateful if due(b)]
        publish = [(self._published[b.name], b.output_buffer) for b, _dt, _reads in stepping
                   if self._published[b.name] is not b.output_buffer]
        feedthrough = [([(r[0], r[1]) for r in self._reads[b.name]], b.step, b.period_ns * 1e-9)
                       for b in self.feedthrough if due(b)]
        return publish, feedthrough, self.coupling_algorithm.plan(stepping)

    def _pattern(self) -> tuple[int, int]:
        """(hyperperiod, settled): from ``settled`` (the last offset) on, the same blocks are due
        at t and at t + hyperperiod (the LCM of the periods), ns."""
        return math.lcm(*(b.period_ns for b in self.blocks.values())), max(b.offset_ns for b in self.blocks.values())

    def _schedule(self):
        """``due(t_ns)`` with the pattern of one hyperperiod (LCM of the periods) cached: after
        the last offset the same blocks are due at t and at t + hyperperiod."""
        hyperperiod, settled = self._pattern()
        if hyperperiod // self.tick_ns > 100_000:
            return self._due
        cache: dict[int, tuple] = {}

        def due(t_ns: int):
            if t_ns < settled:
                return self._due(t_ns)
            phase = (t_ns - settled) % hyperperiod
            entry = cache.get(phase)
            if entry is None:
                entry = cache[phase] = self._due(t_ns)
            return entry

        return due

    def enable_profiling(self) -> None:
        """Time every block's ``step`` (wall clock); read the results with :meth:`step_times`.
        The first step is kept apart: it may include loading compiled code."""
        self._step_ns: dict[str, list[int]] = {name: [0, 0, 0] for name in self.blocks}
        for block in self.blocks.values():
            step, totals = block.step, self._step_ns[block.name]

            def timed(t, dt, _step=step, _totals=totals, _clock=time.perf_counter_ns):
                start = _clock()
                _step(t, dt)
                elapsed = _clock() - start
                if _totals[1] == 0:
                    _totals[2] = elapsed
                else:
                    _totals[0] += elapsed
                _totals[1] += 1

            block.step = timed

    def step_times(self) -> dict[str, dict[str, float]]:
        """Per block: steps, mean µs per step after the first, µs of the first step."""
        return {
            name: {"steps": calls, "mean_us": total / (calls - 1) / 1000 if calls > 1 else 0.0, "first_us": first / 1000}
            for name, (total, calls, first) in getattr(self, "_step_ns", {}).items()
        }

    def run(self, end_ns: int, observers: list[Observer] = (), progress: Callable[[int], None] | None = None) -> None:
        """Step from 0 to ``end_ns`` (a multiple of the base tick); ``progress(t_ns)`` is called
        every 64 ticks (it may raise KeyboardInterrupt to stop between ticks)."""
        self.start(end_ns, observers, progress)
        self.advance(end_ns)

    def start(self, end_ns: int, observers: list[Observer] = (), progress: Callable[[int], None] | None = None) -> None:
        """Prepare a run from 0 to ``end_ns`` that :meth:`advance` then steps in chunks."""
        if end_ns % self.tick_ns:
            raise ValueError(f"end time {end_ns} ns is not a multiple of the base tick {self.tick_ns} ns")
        self.end_ns = end_ns
        self._observers = list(observers)
        self._progress = progress
        self._pending_events = list(self.events)
        self._due_at = self._schedule()
        self.t_ns = 0  #: the next tick to process
        self.finished = False
        self.compiled_ticks = 0  #: ticks processed by the compiled loop
        self._compiled = None
        if self.compiled_loop and not hasattr(self, "_step_ns"):  # profiled steps are timed in Python
            self._compiled = CompiledTicks(list(self.blocks.values()), self.tick_ns, *self._pattern(), self._due,
                                           self._observers)

    def prepare_compiled(self) -> None:
        """Load the compiled tick loop for the blocks' steps as they are now (call it after the
        first tick, when every block offers its compiled step), so that loading it is not part
        of the stepping that follows; without a compiled loop nothing."""
        if self._compiled is not None:
            self._compiled.prepare()

    def advance(self, until_ns: int) -> None:
        """Process every tick at t < ``until_ns``; once ``until_ns`` reaches the end time, also
        the final tick (publish and record at the end time) and set ``finished``."""
        if self.finished:
            return
        tick, end_ns = self.tick_ns, self.end_ns
        events, observers, progress = self._pending_events, self._observers, self._progress
        due, compiled = self._due_at, self._compiled
        t_ns = self.t_ns
        last_ns = end_ns if until_ns >= end_ns else until_ns - 1  # the last tick to process is at or before
        to_progress = 64 - (t_ns // tick) % 64  # ticks until the next progress call (every 64th tick)
        try:
            while t_ns <= last_ns:
                if compiled is not None:  # as many ticks as one compiled loop takes, before the final tick and events
                    done, failed = compiled.run(t_ns, min(last_ns, end_ns - tick,
                                                          events[0].time_ns - tick if events else end_ns))
                    t_ns += done * tick
                    self.compiled_ticks += done
                    if failed is not None:
                        failed()
                    if done >= to_progress and progress is not None:
                        progress(t_ns - (t_ns // tick) % 64 * tick)
                    to_progress = 64 - (t_ns // tick) % 64
                    compiled = None  # until an event, or the next 64th tick, may change what the blocks offer
                    if done:
                        continue
                t = t_ns * 1e-9
                publish, feedthrough, stepping = due(t_ns)
                for published, output_buffer in publish:
                    published[...] = output_buffer
                while events and events[0].time_ns <= t_ns:
                    event = events.pop(0)
                    self.blocks[event.block].set_parameter(event.name, event.value)
                    compiled = self._compiled
                for copies, step, dt in feedthrough:
                    for target, source in copies:
                        target[...] = source
                    step(t, dt)
                for observer in observers:
                    observer.observe(t_ns)
                if t_ns >= end_ns:
                    self.finished = True
                    break
                for copies, step, dt in stepping:
                    for target, source in copies:
                        target[...] = source
                    step(t, dt)
                t_ns += tick
                to_progress -= 1
                if not to_progress:
                    to_progress = 64
                    compiled = self._compiled
                    if progress is not None:
                        progress(t_ns)
        finally:
            self.t_ns = t_ns
