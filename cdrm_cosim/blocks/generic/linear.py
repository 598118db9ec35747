"""Linear transformation: y = factor · u + offset, element-wise (an SSP connection's
``ssc:LinearTransformation``, docs/ssp.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from numba import njit

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.compiled import CompiledStep
from cdrm_cosim.blocks.generic._common import KernelStep, broadcast, element_count
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from plant_models.datafiles import checked, positive


@register_block("linear")
class Linear(KernelStep, PythonBlock):
    """y = factor · u + offset element-wise (feed-through: y at t from u at t, so a connection
    through it delivers at the same communication point as a direct one). ``factor`` and
    ``offset`` are lists of 1 entry (broadcast) or n; n = ``size`` or the longer list."""

    @dataclass(frozen=True)
    class Parameters:
        factor: tuple[float, ...] = (1.0,)
        offset: tuple[float, ...] = (0.0,)
        size: Optional[int] = checked(positive, default=None)

        def __post_init__(self):
            element_count(self, ("factor", "offset"), self.size)

    feedthrough = True

    def declare_ports(self):
        n = element_count(self.params, ("factor", "offset"), self.params.size)
        self._factor, self._offset = broadcast(self.params.factor, n), broadcast(self.params.offset, n)
        return (Port("u", n),), (Port("y", n, description="factor u + offset"),)

    def initialize(self, t0: float) -> None:
        self._compiled = CompiledStep(_linear_into, (self.inputs["u"], self._factor, self._offset, self.outputs["y"]))


@njit(cache=True)
def _linear_into(u, factor, offset, y):
    """y = factor · u + offset element by element (the product rounded, then the sum)."""
    for i in range(u.shape[0]):
        y[i] = u[i] * factor[i] + offset[i]
