"""Unit delay: y(t + dt) = u(t); breaks algebraic loops."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from numba import njit

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.compiled import CompiledStep
from cdrm_cosim.blocks.generic._common import KernelStep, broadcast, element_count
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from plant_models.datafiles import checked, positive


@register_block("unit_delay")
class UnitDelay(KernelStep, PythonBlock):
    """y(t_0) = initial; the step at t outputs y(t + dt) = u(t). Not feed-through, so a loop of
    feed-through blocks closed through it is no algebraic loop. ``initial`` has 1 entry
    (broadcast) or n; n = ``size`` or len(initial)."""

    @dataclass(frozen=True)
    class Parameters:
        initial: tuple[float, ...] = (0.0,)  #: output before the first step
        size: Optional[int] = checked(positive, default=None)

        def __post_init__(self):
            element_count(self, ("initial",), self.size)

    feedthrough = False

    def declare_ports(self):
        n = element_count(self.params, ("initial",), self.params.size)
        return (Port("u", n),), (Port("y", n, description="u one period earlier"),)

    def initialize(self, t0: float) -> None:
        self.outputs["y"][:] = broadcast(self.params.initial, self.outputs["y"].size)
        self._compiled = CompiledStep(copy_into, (self.inputs["u"], self.outputs["y"]))


@njit(cache=True)
def copy_into(u, y):
    """y = u element by element."""
    for i in range(u.shape[0]):
        y[i] = u[i]
