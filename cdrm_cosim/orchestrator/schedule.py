"""Static scheduling: the integer-nanosecond clock, rate checks, evaluation order.

Rules (libcosim's fixed-step algorithm, Simulink's rate transitions):
- every period is a whole number of nanoseconds; the base tick is their GCD;
- a connection joins blocks whose periods are integer multiples of one another;
- feed-through blocks run in dependency order; a cycle of feed-through blocks is an
  algebraic loop and is refused with the cycle named (a ``unit_delay`` block breaks it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

from cdrm_cosim.blocks.base import Block


class ScheduleError(ValueError):
    """A rate or ordering problem; ``key`` names what in the experiment caused it."""

    def __init__(self, key: str, reason: str):
        self.key = key
        self.reason = reason
        super().__init__(f"{key}: {reason}")


@dataclass(frozen=True)
class Connection:
    """``source.source_port -> target.target_port`` (zero-order hold)."""

    source: str
    source_port: str
    target: str
    target_port: str

    def __str__(self) -> str:
        return f"{self.source}.{self.source_port} -> {self.target}.{self.target_port}"


def seconds_to_ns(seconds: float, key: str) -> int:
    """Exact conversion of a period or time in s to integer ns, or a named error."""
    exact = Fraction(str(seconds)) * 1_000_000_000
    if exact.denominator != 1:
        raise ScheduleError(key, f"{seconds} s is not a whole number of nanoseconds")
    if exact < 0:
        raise ScheduleError(key, f"must be >= 0 s, got {seconds}")
    return int(exact)


def base_tick(periods_ns: list[int]) -> int:
    return math.gcd(*periods_ns)


def check_connection_rates(blocks: dict[str, Block], connections: list[Connection]) -> None:
    for connection in connections:
        a, b = blocks[connection.source].period_ns, blocks[connection.target].period_ns
        if max(a, b) % min(a, b):
            raise ScheduleError(
                f"connections[{connection}]",
                f"periods {a / 1e6:g} ms and {b / 1e6:g} ms are not integer multiples of one another",
            )


def feedthrough_order(blocks: dict[str, Block], connections: list[Connection]) -> list[str]:
    """Feed-through blocks sorted so each runs after the feed-through blocks it reads."""
    feedthrough = [name for name, block in blocks.items() if block.feedthrough]
    depends: dict[str, list[str]] = {name: [] for name in feedthrough}
    for c in connections:
        if c.target in depends and c.source in depends and c.source not in depends[c.target]:
            depends[c.target].append(c.source)
    order: list[str] = []
    state: dict[str, int] = {}  # 1 = on the current path, 2 = done

    def visit(name: str, path: list[str]) -> None:
        if state.get(name) == 2:
            return
        if state.get(name) == 1:
            cycle = path[path.index(name):] + [name]
            raise ScheduleError(
                "connections",
                "algebraic loop through feed-through blocks " + " -> ".join(cycle)
                + " (insert a unit_delay block to break it)",
            )
        state[name] = 1
        for source in depends[name]:
            visit(source, path + [name])
        state[name] = 2
        order.append(name)

    for name in feedthrough:
        visit(name, [])
    return order
