"""Saturation: clamp every element to [lower, upper]."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from numba import njit

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.compiled import CompiledStep
from cdrm_cosim.blocks.generic._common import KernelStep, broadcast, check_bounds, element_count
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from plant_models.datafiles import checked, positive


@register_block("saturation")
class Saturation(KernelStep, PythonBlock):
    """y = min(max(u, lower), upper) element-wise (feed-through). ``lower`` ≤ ``upper`` are
    lists of 1 entry (broadcast) or n; n = ``size`` or the longer list; a bound left out is none
    (a TOML inf is refused: parameters are finite)."""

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

    def initialize(self, t0: float) -> None:
        self._compiled = CompiledStep(_clip_into, (self.inputs["u"], self._lower, self._upper, self.outputs["y"]))

    def set_parameter(self, name: str, value) -> None:
        """Change ``lower`` or ``upper`` during the run."""
        if name not in ("lower", "upper"):
            super().set_parameter(name, value)
        getattr(self, "_" + name)[:] = value


@njit(cache=True)
def _clip_into(u, lower, upper, y):
    """y = np.clip(u, lower, upper) element by element, as numpy's clip takes it: a NaN stays
    NaN, max(v, lower) is ``v if v > lower else lower`` and min(v, upper) ``v if v < upper else
    upper`` (so a bound equal to v, −0.0 against 0.0 included, gives the bound)."""
    for i in range(u.shape[0]):
        v = u[i]
        if not np.isnan(v):
            v = v if v > lower[i] else lower[i]
        if not np.isnan(v):
            v = v if v < upper[i] else upper[i]
        y[i] = v
