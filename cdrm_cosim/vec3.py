"""3-vector algebra on tuples for the numba kernels (register values: no heap allocation),
and the compile options every kernel uses."""

from __future__ import annotations

from numba import njit

JIT = dict(cache=True, fastmath=False, error_model="numpy")
INLINE = dict(JIT, inline="always")


# --- 3-vector algebra on tuples ----------------------------------------------------------------
@njit(**INLINE)
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(**INLINE)
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(**INLINE)
def scale(s, a):
    return (s * a[0], s * a[1], s * a[2])


@njit(**INLINE)
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**INLINE)
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
