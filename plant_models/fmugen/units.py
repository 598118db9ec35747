"""Minimal SI unit-string parser producing FMI 2.0 ``<BaseUnit>`` exponents.

Syntax: factors separated by ``.`` or ``*``; everything after a ``/`` is in
the denominator (``"N.s/m"``, ``"m/s2"``, ``"kg.m2"``, ``"rad/s"``).  A factor
is a known symbol followed by an optional integer exponent, written ``s2``,
``s^2`` or ``s-1``.  ``""`` and ``"1"`` mean dimensionless (no unit attribute).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

BASE_KEYS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

# symbol -> (factor, {base: exponent})
_SYMBOLS: dict[str, tuple[float, dict[str, int]]] = {
    "m": (1.0, {"m": 1}),
    "kg": (1.0, {"kg": 1}),
    "g": (1e-3, {"kg": 1}),
    "s": (1.0, {"s": 1}),
    "A": (1.0, {"A": 1}),
    "K": (1.0, {"K": 1}),
    "mol": (1.0, {"mol": 1}),
    "cd": (1.0, {"cd": 1}),
    "rad": (1.0, {"rad": 1}),
    "deg": (math.pi / 180.0, {"rad": 1}),
    "mm": (1e-3, {"m": 1}),
    "N": (1.0, {"kg": 1, "m": 1, "s": -2}),
    "Pa": (1.0, {"kg": 1, "m": -1, "s": -2}),
    "J": (1.0, {"kg": 1, "m": 2, "s": -2}),
    "W": (1.0, {"kg": 1, "m": 2, "s": -3}),
    "Hz": (1.0, {"s": -1}),
    "V": (1.0, {"kg": 1, "m": 2, "s": -3, "A": -1}),
    "C": (1.0, {"s": 1, "A": 1}),
    "Ohm": (1.0, {"kg": 1, "m": 2, "s": -3, "A": -2}),
}

_FACTOR = re.compile(r"^([A-Za-z]+)(?:\^?(-?\d+))?$")


@dataclass(frozen=True)
class ParsedUnit:
    """A unit as factor * product(base ** exponent)."""

    name: str
    factor: float
    exponents: dict[str, int]


def parse_unit(unit: str) -> ParsedUnit | None:
    """Parse ``unit``; ``None`` for dimensionless; ``ValueError`` if unknown."""
    u = unit.strip()
    if u in ("", "1", "-"):
        return None
    parts = u.split("/")
    if len(parts) > 2:
        raise ValueError(f"unit {unit!r}: at most one '/' is allowed")
    factor = 1.0
    exps: dict[str, int] = {}
    for sign, part in zip((1, -1), parts):
        for tok in re.split(r"[.*]", part):
            tok = tok.strip()
            if tok == "1" and sign == 1:
                continue
            m = _FACTOR.match(tok)
            if not m or m.group(1) not in _SYMBOLS:
                raise ValueError(f"unit {unit!r}: unknown factor {tok!r} (known: {sorted(_SYMBOLS)})")
            f, e = _SYMBOLS[m.group(1)]
            p = int(m.group(2)) if m.group(2) else 1
            factor *= f ** (sign * p)
            for k, v in e.items():
                exps[k] = exps.get(k, 0) + sign * p * v
    return ParsedUnit(u, factor, {k: v for k, v in exps.items() if v})
