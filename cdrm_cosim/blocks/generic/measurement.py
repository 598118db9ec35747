"""Measurement models: quantizer, additive Gaussian noise, latency, sample-and-hold, and a
composite sensor (latency → noise → quantizer). Ports ``u`` (true value) → ``y`` (measured),
size n = ``size`` or the longest element-wise list (lists of 1 entry are broadcast)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numba import njit

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.compiled import CompiledStep
from cdrm_cosim.blocks.generic._common import KernelStep, broadcast, element_count
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from plant_models.datafiles import checked, non_negative, positive


@njit(cache=True)
def _quantized(value, resolution):
    """resolution·⌊value/resolution + 1/2⌋: the nearest multiple, ties rounded up."""
    return np.floor(value / resolution + 0.5) * resolution


@njit(cache=True)
def _delayed_into(u, ring, head, periods, out):
    """A pure delay of ``periods`` steps: u into the ring (its rows the last ``periods``
    samples, the next row to write ``head[0]``) and into ``out`` the sample from ``periods``
    steps ago (u itself for 0 periods)."""
    if periods == 0:
        for i in range(u.shape[0]):
            out[i] = u[i]
        return
    for i in range(u.shape[0]):
        ring[head[0], i] = u[i]
    head[0] = (head[0] + 1) % periods
    for i in range(u.shape[0]):
        out[i] = ring[head[0], i]


@njit(cache=True)
def _noise_step(u, rng, std, y):
    """y = σ w + u, w drawn from ``rng`` (n per step, as numpy draws them)."""
    w = rng.standard_normal(u.shape[0])
    for i in range(u.shape[0]):
        y[i] = std[i] * w[i] + u[i]


@njit(cache=True)
def _quantizer_step(u, resolution, y):
    for i in range(u.shape[0]):
        y[i] = _quantized(u[i], resolution[i])


@njit(cache=True)
def _sample_hold_step(u, count, decimation, y):
    """y = u at every ``decimation``-th step (``count[0]`` steps since the last sample), else held."""
    if count[0] == 0:
        for i in range(u.shape[0]):
            y[i] = u[i]
    count[0] = (count[0] + 1) % decimation


class _ElementwiseBlock(PythonBlock):
    """``u`` → ``y`` of size n from the element-wise parameter lists ``_element_names``."""

    _element_names: tuple[str, ...] = ()

    def declare_ports(self):
        n = element_count(self.params, self._element_names, self.params.size)
        self.size = n
        return (Port("u", n, description="true value"),), (Port("y", n, description="measured value"),)


@register_block("quantizer")
class Quantizer(KernelStep, _ElementwiseBlock):
    """y = q·⌊u/q + 1/2⌋, q = ``resolution`` > 0 (units of u): the nearest multiple of q, ties
    rounded towards +∞. Feed-through."""

    @dataclass(frozen=True)
    class Parameters:
        resolution: tuple[float, ...] = checked(positive)
        size: Optional[int] = checked(positive, default=None)

        def __post_init__(self):
            element_count(self, ("resolution",), self.size)

    _element_names = ("resolution",)
    feedthrough = True

    def initialize(self, t0: float) -> None:
        self._resolution = broadcast(self.params.resolution, self.size)
        self._compiled = CompiledStep(_quantizer_step, (self.inputs["u"], self._resolution, self.outputs["y"]))


@register_block("noise")
class Noise(KernelStep, _ElementwiseBlock):
    """y = u + σ w, w ~ N(0, 1) independent per element and step, σ = ``std`` ≥ 0 (units of u).
    w comes from ``numpy.random.Generator(PCG64(seed))`` re-created at ``initialize``: the same
    seed gives the same sequence (n draws per step, element order). Feed-through."""

    @dataclass(frozen=True)
    class Parameters:
        std: tuple[float, ...] = checked(non_negative)
        seed: int = checked(non_negative, default=0)
        size: Optional[int] = checked(positive, default=None)

        def __post_init__(self):
            element_count(self, ("std",), self.size)

    _element_names = ("std",)
    feedthrough = True

    def initialize(self, t0: float) -> None:
        self._std = broadcast(self.params.std, self.size)
        self._rng = np.random.Generator(np.random.PCG64(self.params.seed))
        self._compiled = CompiledStep(_noise_step, (self.inputs["u"], self._rng, self._std, self.outputs["y"]))


@register_block("latency")
class Latency(KernelStep, _ElementwiseBlock):
    """Pure delay of N = ``periods`` of the block's own periods: y(t) = u(t - N dt), ``initial``
    for t < t0 + N dt (ring buffer of N samples). N = 1 is ``unit_delay``. Feed-through only
    when N = 0 (then y = u); otherwise the step at t outputs y(t + dt) = u(t - (N - 1) dt)."""

    @dataclass(frozen=True)
    class Parameters:
        periods: int = checked(non_negative, default=1)  #: N
        initial: tuple[float, ...] = (0.0,)
        size: Optional[int] = checked(positive, default=None)

        def __post_init__(self):
            element_count(self, ("initial",), self.size)

    _element_names = ("initial",)

    def __init__(self, name: str, period_ns: int, params) -> None:
        super().__init__(name, period_ns, params)
        self.feedthrough = params.periods == 0

    def initialize(self, t0: float) -> None:
        initial = broadcast(self.params.initial, self.size)
        self.outputs["y"][:] = initial
        self._compiled = CompiledStep(_delayed_into, (self.inputs["u"], np.tile(initial, (max(self.params.periods, 1), 1)),
                                                      np.zeros(1, dtype=np.int64), self.params.periods, self.outputs["y"]))


@register_block("sample_hold")
class SampleHold(KernelStep, _ElementwiseBlock):
    """Sample-and-hold at a lower rate: at its k-th step (k = 0, 1, …) y = u if k mod M = 0
    (M = ``decimation``), else y keeps its value; so y changes every M periods. ``initial`` is
    the output before the first step. Feed-through."""

    @dataclass(frozen=True)
    class Parameters:
        decimation: int = checked(positive, default=1)  #: M
        initial: tuple[float, ...] = (0.0,)
        size: Optional[int] = checked(positive, default=None)

        def __post_init__(self):
            element_count(self, ("initial",), self.size)

    _element_names = ("initial",)
    feedthrough = True

    def initialize(self, t0: float) -> None:
        self.outputs["y"][:] = broadcast(self.params.initial, self.size)
        self._compiled = CompiledStep(_sample_hold_step, (self.inputs["u"], np.zeros(1, dtype=np.int64),
                                                          self.params.decimation, self.outputs["y"]))


@register_block("sensor")
class Sensor(KernelStep, _ElementwiseBlock):
    """Composite sensor: latency of N = ``latency`` periods → additive noise σ = ``std``
    (PCG64(seed)) → quantizer of ``resolution`` (omitted: no quantization), each as the
    corresponding single block: y = Q(u(t - N dt) + σ w). Output ``initial`` at t0 (and the
    delayed initial values, noisy and quantized, until the first sample arrives).
    Feed-through only when N = 0."""

    @dataclass(frozen=True)
    class Parameters:
        latency: int = checked(non_negative, default=0)
        std: tuple[float, ...] = checked(non_negative, default=(0.0,))
        seed: int = checked(non_negative, default=0)
        resolution: Optional[tuple[float, ...]] = checked(positive, default=None)
        initial: tuple[float, ...] = (0.0,)
        size: Optional[int] = checked(positive, default=None)

        def __post_init__(self):
            element_count(self, ("std", "resolution", "initial"), self.size)

    _element_names = ("std", "resolution", "initial")

    def __init__(self, name: str, period_ns: int, params) -> None:
        super().__init__(name, period_ns, params)
        self.feedthrough = params.latency == 0

    def initialize(self, t0: float) -> None:
        p, n = self.params, self.size
        initial = broadcast(p.initial, n)
        self._ring = np.tile(initial, (max(p.latency, 1), 1))  #: the last ``latency`` samples
        self._head = np.zeros(1, dtype=np.int64)  #: the ring's head
        self._std = broadcast(p.std, n)
        self._resolution = broadcast(p.resolution or (1.0,), n)
        self._rng = np.random.Generator(np.random.PCG64(p.seed))
        self._delayed = np.zeros(n)
        self.outputs["y"][:] = initial
        self._compiled = CompiledStep(_sensor_step, (
            self.inputs["u"], self._ring, self._head, p.latency, self._rng, self._std, self._delayed,
            self._resolution, p.resolution is not None, self.outputs["y"]))


@njit(cache=True)
def _sensor_step(u, ring, head, latency, rng, std, delayed, resolution, quantized, y):
    """One sensor step: u delayed by ``latency`` samples (:func:`_delayed_into`), plus σ w (w
    drawn from ``rng``, n per step, as numpy draws them), quantized as the quantizer does."""
    _delayed_into(u, ring, head, latency, delayed)
    w = rng.standard_normal(u.shape[0])
    for i in range(u.shape[0]):
        delayed[i] += std[i] * w[i]
        y[i] = _quantized(delayed[i], resolution[i]) if quantized else delayed[i]
