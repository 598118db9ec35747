"""Per-call wall-clock timing shared by the benchmarks."""

from __future__ import annotations

import gc
import time
from typing import Callable, Sequence

import numpy as np


def time_calls(function: Callable, states: Sequence[tuple], calls: int) -> np.ndarray:
    """Wall time (µs) of each of ``calls`` calls ``function(*state)``, cycling through
    ``states``, after 50 warm-up calls, with the garbage collector paused."""
    for state in states[:50]:
        function(*state)
    samples = np.empty(calls)
    clock = time.perf_counter_ns
    gc.disable()
    try:
        for i in range(calls):
            state = states[i % len(states)]
            start = clock()
            function(*state)
            samples[i] = clock() - start
    finally:
        gc.enable()
    return samples / 1000.0
