"""The block contract: the one abstraction the orchestrator knows (docs/architecture.md).

A block — a plant FMU or a Python controller — has named input and output ports (scalars or
arrays of float64, SI units), parameters, a period (its sample time, integer nanoseconds) and
a feed-through flag, and is driven by the same calls:

    setup()             after construction, before the run: allocate, open files, load FMUs
    initialize(t0)      set the initial state; outputs valid at t0 afterwards
    (inputs written)    the orchestrator writes ``block.inputs[name][:]`` before each step (or,
                        for blocks with ``alias_inputs``, makes the input the source's array);
                        blocks never write into their inputs
    step(t, dt)         inputs hold values at t; afterwards the outputs hold
                          - feed-through blocks: the values at t (computed from the inputs at t;
                            a feed-through FMU reads them before its fmi2DoStep),
                          - other blocks (plant FMUs, delays): the values at t + dt;
                        the internal state advances to t + dt
    (outputs read)      ``block.outputs[name]`` (arrays owned by the block, updated in place)
    terminate()         release resources

Ports are numpy arrays allocated once (views into one input and one output buffer per
block), so connections are array copies with no per-tick allocation; blocks write their
outputs in place and never rebind the arrays. A Python block is plain numpy code behind these calls ("FMU-like").
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from plant_models.fmugen.definition import element_names


@dataclass(frozen=True)
class Port:
    """A named signal of ``size`` float64 values in ``unit`` (SI). Array ports map to FMU
    scalars ``name[1]..name[size]``."""

    name: str
    size: int = 1
    unit: str = ""  #: SI unit, or one per element separated by commas ("m,m,rad")
    description: str = ""

    def element_names(self) -> list[str]:
        """Column / FMU-variable names of the elements: ``name`` or ``name[1]..name[n]``."""
        return element_names(self.name, self.size)

    def element_units(self) -> list[str]:
        """The unit of each element: ``unit``, or one of its comma-separated units each."""
        units = self.unit.split(",") if "," in self.unit else [self.unit] * self.size
        return units if len(units) == self.size else [self.unit] * self.size


def _buffer_views(ports: tuple[Port, ...]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    buffer = np.zeros(sum(p.size for p in ports))
    views, offset = {}, 0
    for port in ports:
        views[port.name] = buffer[offset : offset + port.size]
        offset += port.size
    return buffer, views


class Block(ABC):
    """Base of every block. Subclasses set ``input_ports``/``output_ports`` before
    :meth:`allocate_ports` and implement :meth:`step`."""

    #: outputs at t depend on inputs at t (decides the evaluation order within a tick)
    feedthrough: bool = True
    #: the orchestrator may replace a connected input array by the source's published array
    #: (no copy per tick); true for blocks that only read ``self.inputs[name]`` in ``step``
    alias_inputs: bool = False
    #: groups of port names whose values share one unit, for a block that declares none
    #: (:mod:`cdrm_cosim.loading.signal_units`)
    shared_unit_ports: tuple[tuple[str, ...], ...] = ()

    def __init__(self, name: str, period_ns: int):
        if period_ns <= 0:
            raise ValueError(f"block {name!r}: period must be > 0 ns, got {period_ns}")
        self.name = name
        self.period_ns = int(period_ns)
        #: sample-time offset (ns, Simulink's [period, offset]): the block runs at
        #: t = offset + k·period; before its first run its outputs hold their initial values
        self.offset_ns = 0
        self.input_ports: tuple[Port, ...] = ()
        self.output_ports: tuple[Port, ...] = ()
        self.input_buffer = np.zeros(0)
        self.output_buffer = np.zeros(0)
        self.inputs: dict[str, np.ndarray] = {}
        self.outputs: dict[str, np.ndarray] = {}

    def allocate_ports(self, inputs: tuple[Port, ...], outputs: tuple[Port, ...]) -> None:
        """Declare the ports and allocate their values (zeros): one contiguous buffer for all
        inputs and one for all outputs, each port a view into it, so a block can hand its
        whole buffer to an FMU call or the orchestrator can publish it in one copy."""
        self.input_ports, self.output_ports = tuple(inputs), tuple(outputs)
        self.input_buffer, self.inputs = _buffer_views(self.input_ports)
        self.output_buffer, self.outputs = _buffer_views(self.output_ports)

    def input_port(self, name: str) -> Port | None:
        return next((p for p in self.input_ports if p.name == name), None)

    def output_port(self, name: str) -> Port | None:
        return next((p for p in self.output_ports if p.name == name), None)

    def setup(self) -> None:
        """Acquire resources; called once before :meth:`initialize`."""

    def initialize(self, t0: float) -> None:
        """Set the initial state at time ``t0`` (s)."""

    @abstractmethod
    def step(self, t: float, dt: float) -> None:
        """Advance from ``t`` to ``t + dt`` (s); see the module docstring for output timing."""

    def compiled_step(self):
        """This block's step as one numba kernel call (a
        :class:`~cdrm_cosim.blocks.compiled.CompiledStep`, or a tuple of them called in turn)
        for the compiled tick loop, or None
        (its ticks run in Python). Asked before each stretch of ticks, after ``initialize``."""
        return None

    def set_parameter(self, name: str, value: float | np.ndarray) -> None:
        """Change a parameter during the run (scenario events)."""
        raise KeyError(f"block {self.name!r} has no settable parameter {name!r}")

    def terminate(self) -> None:
        """Release resources; called once at the end of a run, also after a failure."""

    def describe(self) -> dict:
        """Versions, checksums and parameters for ``run.json``."""
        return {"type": type(self).__name__, "period_ns": self.period_ns, "offset_ns": self.offset_ns}
