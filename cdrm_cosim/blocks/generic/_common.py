"""Shared helpers of the generic blocks: element-wise parameters and cross-field errors.

Element-wise parameters are TOML lists of 1 entry (broadcast to every element) or ``n``
entries. ``n`` is the block's ``size`` parameter when given, otherwise the length of the
longest element-wise list (1 if all have one entry). A list of another length is an error.

Cross-field checks run in the ``Parameters`` dataclasses' ``__post_init__`` and raise
:class:`~plant_models.datafiles.ParameterError`; ``from_table`` turns it into the usual one-line
:class:`~plant_models.datafiles.ConfigError` ``FILE: PREFIX.KEY: reason``.
"""

from __future__ import annotations

from typing import Any, Iterable

import numpy as np

from cdrm_cosim.blocks.compiled import CompiledStep
from plant_models.datafiles import ParameterError


class KernelStep:
    """For a generic block whose step is one numba kernel call: ``initialize`` sets
    ``self._compiled`` (the kernel and its arrays), and both tick loops run that call, the
    Python loop through :meth:`step`, the compiled loop through :meth:`compiled_step`."""

    _compiled: CompiledStep

    def step(self, t: float, dt: float) -> None:
        self._compiled.kernel(*self._compiled.args)

    def compiled_step(self) -> CompiledStep:
        return self._compiled


def element_count(params: Any, names: Iterable[str], size: int | None = None) -> int:
    """The element count ``n`` of a block (see the module docstring); raise
    :class:`ParameterError` when an element-wise list has neither 1 nor ``n`` entries."""
    lengths = {}
    for name in names:
        value = getattr(params, name)
        if value is None:
            continue
        if len(value) == 0:
            raise ParameterError(name, "must have at least one entry")
        lengths[name] = len(value)
    if size is not None:
        n, origin = size, f"size = {size}"
    else:
        n = max(lengths.values(), default=1)
        origin = f"the longest element-wise list has {n} entries"
    for name, count in lengths.items():
        if count not in (1, n):
            raise ParameterError(name, f"must have 1 or {n} entries ({origin}), got {count}")
    return n


def broadcast(values: tuple[float, ...], n: int) -> np.ndarray:
    """A fresh float64 array of ``n`` elements from a list of 1 or ``n`` entries."""
    return np.broadcast_to(np.asarray(values, dtype=float), (n,)).copy()


def check_bounds(lower: tuple[float, ...], upper: tuple[float, ...], n: int) -> None:
    """Raise :class:`ParameterError` unless lower ≤ upper element-wise."""
    lo, hi = broadcast(lower, n), broadcast(upper, n)
    bad = np.flatnonzero(~(lo <= hi))
    if bad.size:
        i = int(bad[0])
        raise ParameterError("lower", f"must be <= upper, got lower[{i}] = {lo[i]} > upper[{i}] = {hi[i]}")
