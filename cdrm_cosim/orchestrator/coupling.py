"""How the non-feed-through blocks due at a tick (FMUs, delays) exchange values and step from
t to t + period — the co-simulation master algorithm, behind one small protocol (after
libcosim's ``algorithm`` interface) so a scheme can be added without touching the tick loop.

A coupling algorithm gets the due blocks in stepping order, the tick time t (s) and
``read(block, fresh)``, which copies a block's connected inputs from the values published at
t, or — for the sources named in ``fresh`` — from their outputs after this tick's step. It
must step every block once from t to t + dt. An iterative scheme (e.g. one that repeats a
step after restoring FMU state) would be a further class here.
"""

from __future__ import annotations

from typing import Callable, ClassVar, Collection, Protocol, Sequence

from cdrm_cosim.blocks.base import Block

#: copies a block's inputs; ``fresh`` names sources whose fresh outputs are used
Read = Callable[[Block, Collection[str]], None]


class CouplingAlgorithm(Protocol):
    """Steps the due non-feed-through blocks of one tick (see the module docstring)."""

    name: ClassVar[str]

    def step(self, due: Sequence[tuple[Block, float]], t: float, read: Read) -> None: ...


class Jacobi:
    """All due blocks read the values published at t, then all step (parallel in principle)."""

    name: ClassVar[str] = "jacobi"

    def step(self, due: Sequence[tuple[Block, float]], t: float, read: Read) -> None:
        for block, _dt in due:
            read(block, ())
        for block, dt in due:
            block.step(t, dt)


class GaussSeidel:
    """In stepping order: each block reads the fresh outputs of the blocks stepped before it
    in this tick (and the published values of the others), then steps."""

    name: ClassVar[str] = "gauss-seidel"

    def step(self, due: Sequence[tuple[Block, float]], t: float, read: Read) -> None:
        stepped: list[str] = []
        for block, dt in due:
            read(block, stepped)
            block.step(t, dt)
            stepped.append(block.name)


#: every coupling algorithm by the name an experiment file gives
COUPLINGS: dict[str, type[CouplingAlgorithm]] = {cls.name: cls for cls in (Jacobi, GaussSeidel)}


def coupling_algorithm(name: str) -> CouplingAlgorithm:
    """A fresh algorithm by name; ValueError naming the known ones."""
    if name not in COUPLINGS:
        raise ValueError(f"coupling must be one of {', '.join(map(repr, COUPLINGS))}, got {name!r}")
    return COUPLINGS[name]()
