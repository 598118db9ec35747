"""Linear transformation: y = factor · u + offset, element-wise (an SSP connection's
``ssc:LinearTransformation``, docs/ssp.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.generic._common import broadcast, element_count
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from plant_models.datafiles import checked, positive


@register_block("linear")
class Linear(PythonBlock):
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

    def step(self, t: float, dt: float) -> None:
        np.multiply(self.inputs["u"], self._factor, out=self.outputs["y"])
        self.outputs["y"] += self._offset
