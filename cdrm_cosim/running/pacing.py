"""Real-time pacing (``cdrm-cosim run --realtime [FACTOR]``): simulated time kept at FACTOR ×
wall time, tick by tick.

The clock starts when the first tick has been processed (setup and compiled-code loading stay
out of it): the tick that brings simulated time to s is due at wall time
``origin + (s - first) / FACTOR``. After each tick the pacer sleeps until that deadline, or,
when the tick ended after it, counts an **overrun** and goes on at once (no catching up by
skipping: a late run stays late until ticks are cheap enough to win the time back). The
**lateness** of a tick is how long after its deadline it ended (0 when in time); run.json
records the overruns, the lateness percentiles p50 / p99 and the maximum, and the
**achieved factor** (simulated over wall time of the paced ticks).
"""

from __future__ import annotations

import time

import numpy as np


class Pacer:
    """Paces ticks of ``tick_ns`` up to ``end_ns`` at ``factor`` × wall time (see the module docstring)."""

    def __init__(self, factor: float, tick_ns: int, end_ns: int, clock=time.perf_counter, sleep=time.sleep):
        if not factor > 0:
            raise ValueError(f"the real-time factor must be > 0, got {factor}")
        self.factor = factor
        self._clock, self._sleep = clock, sleep
        self._lateness = np.zeros(max(1, end_ns // tick_ns))
        self._ticks = 0
        self._origin: float | None = None
        self._first_ns = 0
        self._last_ns = 0

    def start(self, t_ns: int) -> None:
        """The clock starts now, at simulated time ``t_ns``."""
        self._origin, self._first_ns, self._last_ns = self._clock(), t_ns, t_ns

    def tick(self, t_ns: int) -> None:
        """Simulated time reached ``t_ns``: wait for its deadline, or count the tick late."""
        deadline = self._origin + (t_ns - self._first_ns) * 1e-9 / self.factor
        late = self._clock() - deadline
        if self._ticks < self._lateness.size:
            self._lateness[self._ticks] = max(late, 0.0)
            self._ticks += 1
        self._last_ns = t_ns
        if late < 0:
            self._sleep(-late)

    @property
    def overruns(self) -> int:
        return int(np.count_nonzero(self._lateness[: self._ticks]))

    def achieved(self) -> float | None:
        """Simulated over wall time since the start (None before any time passed)."""
        wall = self._clock() - self._origin if self._origin is not None else 0.0
        return (self._last_ns - self._first_ns) * 1e-9 / wall if wall > 0 else None

    def line(self) -> str:
        """The progress line's summary: overruns, lateness p99 and max, achieved factor."""
        p99, worst = self._percentiles()[1:]
        achieved = self.achieved()
        return (f"{self.overruns} late of {self._ticks}, lateness p99 {p99 * 1e3:.2f} ms max {worst * 1e3:.2f} ms, "
                f"×{achieved:.3f}" if achieved is not None else f"{self.overruns} late of {self._ticks}")

    def _percentiles(self) -> tuple[float, float, float]:
        lateness = self._lateness[: self._ticks]
        if not lateness.size:
            return 0.0, 0.0, 0.0
        p50, p99 = np.percentile(lateness, [50, 99])
        return float(p50), float(p99), float(lateness.max())

    def summary(self) -> dict:
        """run.json's ``realtime``: the factor asked and achieved, ticks, overruns, lateness (s)."""
        p50, p99, worst = self._percentiles()
        return {"factor": self.factor, "achieved_factor": self.achieved(), "ticks": self._ticks,
                "overruns": self.overruns, "lateness_s": {"p50": p50, "p99": p99, "max": worst}}
