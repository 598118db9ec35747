"""Tension bounds as the shared cable code takes them (``docs/cable_layer.md``).

A robot's ``t_min`` / ``t_max`` (N) is one value for every cable (the CDRM, the KNTU, the
LCDR: their ``[tension]`` table) or one value per cable (the generic CDPR family, whose
``[[cables]]`` entries may give their own bounds). Everything that uses the bounds — the
allocators, the allocator block's clipping, the motor loop's pretension, the workspace
kernels — takes them through :func:`per_cable`, so both kinds run the same code: a scalar
becomes n equal values, and n equal values give the very numbers the scalar gave.
"""

from __future__ import annotations

import numpy as np


def per_cable(value, n_cables: int) -> np.ndarray:
    """A tension bound (N) as one value per cable: ``value`` a scalar (every cable's) or
    ``n_cables`` values; a fresh, writable, contiguous float array (ValueError for another length)."""
    values = np.asarray(value, dtype=float)
    if values.ndim > 1 or (values.ndim == 1 and values.size != n_cables):
        raise ValueError(f"a tension bound is one value or one per cable ({n_cables}), got shape {values.shape}")
    return np.array(np.broadcast_to(values, (n_cables,)), dtype=float)


def collapsed(values) -> float | np.ndarray:
    """Bounds per cable as a robot holds them: one number when every cable has the same (as
    a robot with one ``[tension]`` pair: a scalar works wherever one did), else the array."""
    values = np.atleast_1d(np.asarray(values, dtype=float))
    return float(values[0]) if np.all(values == values[0]) else values.copy()


def reported(value) -> float | list[float]:
    """A bound for a JSON summary: one number when every cable has the same, else the list."""
    value = collapsed(value)
    return value if isinstance(value, float) else value.tolist()
