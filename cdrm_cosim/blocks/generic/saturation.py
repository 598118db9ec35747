"""Saturation: clamp every element to [lower, upper]."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.generic._common import broadcast, check_bounds, element_count
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from plant_models.datafiles import checked, positive


@register_block("saturation")
class Saturation(PythonBlock):
    """y = min(max(u, lower), upper) element-wise (feed-through). ``lower`` ≤ ``upper`` are
    lists of 1 entry (broadcast) or n; n = ``size`` or the longer list; ±inf allowed (TOML inf)."""

    @dataclass(frozen=True)
    class Parameters:
        lower: tuple[float, ...] = (-math.inf,)
        upper: tuple[float, ...] = (math.inf,)
        size: Optional[int] = checked(positive, default=None)

        def __post_init__(self):
            check_bounds(self.lower, self.upper, element_count(self, ("lower", "upper"), self.size))

    feedthrough = True

    def declare_ports(self):
        n = element_count(self.params, ("lower", "upper"), self.params.size)
        self._lower, self._upper = broadcast(self.params.lower, n), broadcast(self.params.upper, n)
        return (Port("u", n),), (Port("y", n, description="u clamped to [lower, upper]"),)

    def step(self, t: float, dt: float) -> None:
        np.clip(self.inputs["u"], self._lower, self._upper, out=self.outputs["y"])

    def set_parameter(self, name: str, value) -> None:
        """Change ``lower`` or ``upper`` during the run."""
        if name not in ("lower", "upper"):
            super().set_parameter(name, value)
        getattr(self, "_" + name)[:] = value
