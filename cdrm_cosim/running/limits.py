"""What a run refuses to record as a success: non-finite values (inf, NaN) in any recorded
signal, unless ``[experiment] allow_non_finite = true``, and values outside the experiment's
``[limits]`` (``"block.port" = [lower, upper]``, the port's units, every element).

:func:`resolve_limits` checks the ``[limits]`` table against the recorded signals (a one-line
:class:`~plant_models.datafiles.ConfigError` before anything runs); :class:`SignalCheck` tests
a block of recorded rows at once (vectorised, a few µs per 200-ms chunk of a run, never per
tick) and names the first bad value: block, port, element, time.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from plant_models.datafiles import ConfigError

_SIGNAL = re.compile(r"^\s*(?P<block>[^.\s][^.]*?)\s*\.\s*(?P<port>[^.\s]+)\s*$")


def resolve_limits(experiment) -> dict[tuple[str, str], tuple[float, float]]:
    """``{(block, port): (lower, upper)}`` of the experiment's ``[limits]``; raises a
    ConfigError naming the key when a signal is unknown or not recorded, or a bound pair is
    not ``[lower, upper]`` with lower ≤ upper (NaN is no bound)."""
    recorded = {(s.label, s.name) for s in experiment.signals}
    limits = {}
    for key, bounds in (experiment.spec.limits or {}).items():
        where = f"limits.{key}"
        match = _SIGNAL.match(key)
        if not match:
            raise ConfigError(experiment.path, where, f"expected 'block.port', got {key!r}")
        signal = (match.group("block"), match.group("port"))
        if signal not in recorded:
            known = sorted({label for label, _port in recorded})
            block_known = signal[0] in known
            raise ConfigError(experiment.path, where,
                              f"{key!r} is not a recorded output" + (" (add it to [outputs] signals)" if block_known
                                                                     else f" (no block {signal[0]!r}; blocks: {', '.join(known)})"))
        bounds = tuple(bounds)
        if len(bounds) != 2:
            raise ConfigError(experiment.path, where, f"expected [lower, upper], got {len(bounds)} values")
        lower, upper = (float(b) for b in bounds)
        if math.isnan(lower) or math.isnan(upper):
            raise ConfigError(experiment.path, where, "a bound is nan (use -inf or inf for no bound)")
        if lower > upper:
            raise ConfigError(experiment.path, where, f"lower bound {lower:g} > upper bound {upper:g}")
        if signal in limits:
            raise ConfigError(experiment.path, where, f"{signal[0]}.{signal[1]} has limits twice")
        limits[signal] = (lower, upper)
    return limits


@dataclass(frozen=True)
class Violation:
    """The first bad recorded value of a part."""

    kind: str  # "non-finite" | "limits"
    block: str  # the name the experiment file uses (the column prefix)
    port: str
    element: str  # e.g. "q[3]"
    column: str
    row: int  # index into the recording grid
    time_s: float
    value: float
    bounds: tuple[float, float] | None = None

    def message(self) -> str:
        if self.kind == "non-finite":
            return (f"non-finite value {self.value!r} in {self.block}.{self.port} (element {self.element}) "
                    f"at t = {self.time_s:.9g} s")
        lower, upper = self.bounds
        return (f"{self.block}.{self.port} (element {self.element}) = {self.value!r} at t = {self.time_s:.9g} s "
                f"is outside its limits [{lower:g}, {upper:g}]")

    def as_dict(self) -> dict:
        return {"kind": self.kind, "block": self.block, "port": self.port, "element": self.element,
                "column": self.column, "time_s": self.time_s, "value": repr(self.value),
                "bounds": list(self.bounds) if self.bounds else None}


class SignalCheck:
    """Checks the columns of one part's recorded signals, a block of rows at a time.

    ``columns``: ``[(first column, size, block label, port, element names)]``."""

    def __init__(self, columns, header: list[str], limits: dict[tuple[str, str], tuple[float, float]],
                 allow_non_finite: bool):
        index, lower, upper, self._where = [], [], [], []
        for first, size, label, port, elements in columns:
            low, high = limits.get((label, port), (-np.inf, np.inf))
            for i in range(size):
                index.append(first + i)
                lower.append(low)
                upper.append(high)
                self._where.append((label, port, elements[i], header[first + i]))
        self.index = np.array(index, dtype=np.intp)
        self.lower, self.upper = np.array(lower), np.array(upper)
        self._limited = bool(np.isfinite(self.lower).any() or np.isfinite(self.upper).any())
        self._allow_non_finite = allow_non_finite
        self.active = bool(index) and (self._limited or not allow_non_finite)

    def first_violation(self, block: np.ndarray, first_row: int, record_ns: int) -> Violation | None:
        """The earliest bad value in ``block`` (rows × every column of results.csv; row 0 is
        grid row ``first_row``), or None."""
        if not self.active or block.size == 0:
            return None
        values = block[:, self.index]
        if self._allow_non_finite:
            bad = (values < self.lower) | (values > self.upper) if self._limited else None
        elif self._limited:
            bad = ~((values >= self.lower) & (values <= self.upper) & np.isfinite(values))
        else:
            if np.isfinite(values).all():  # the common case: one pass, no temporary mask kept
                return None
            bad = ~np.isfinite(values)
        if bad is None or not bad.any():
            return None
        row, column = np.unravel_index(int(np.argmax(bad)), bad.shape)  # row-major: earliest row first
        label, port, element, name = self._where[column]
        value = float(values[row, column])
        kind = "non-finite" if not math.isfinite(value) and not self._allow_non_finite else "limits"
        bounds = None if kind == "non-finite" else (float(self.lower[column]), float(self.upper[column]))
        return Violation(kind, label, port, element, name, first_row + int(row),
                         (first_row + int(row)) * record_ns * 1e-9, value, bounds)
