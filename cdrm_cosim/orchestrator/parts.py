"""Independent parts of an experiment: groups of blocks that exchange no signal.

An experiment comparing two controllers holds two closed loops that share only their
reference. Each part is stepped as its own :class:`~cdrm_cosim.orchestrator.simulation.Simulation`:
its step time is measured on its own (the real-time factor of *one* loop), a part that fails
does not stop the others, and parts can later run on separate cores.

A *copyable* node is a source (a block no connection drives, e.g. the reference trajectory):
it joins every part it feeds, each part stepping its own copy. A source's outputs depend only
on time and its own parameters, so every copy produces the same values as the one shared block
would have.
"""

from __future__ import annotations

from typing import Iterable, Sequence


def independent_parts(nodes: Sequence[str], links: Iterable[tuple[str, str]], copyable: set[str]) -> list[list[str]]:
    """Partition ``nodes`` (in their order) into parts joined by no ``(source, target)`` link
    other than from a copyable source; a copyable source is listed in each part it feeds (the
    first part when it feeds none). Without any non-copyable node there is one part."""
    parent = {node: node for node in nodes}

    def root(node: str) -> str:
        while parent[node] != node:
            parent[node] = parent[parent[node]]
            node = parent[node]
        return node

    links = list(links)
    for source, target in links:
        if source not in copyable and target not in copyable:
            parent[root(source)] = root(target)
    order: list[str] = []  # part roots, in order of their first node
    members: dict[str, list[str]] = {}
    for node in nodes:
        if node in copyable:
            continue
        r = root(node)
        if r not in members:
            order.append(r)
            members[r] = []
        members[r].append(node)
    if not order:
        return [list(nodes)]
    sources: dict[str, list[str]] = {r: [] for r in order}
    for source in (n for n in nodes if n in copyable):
        fed = [r for r in order if any(s == source and root(t) == r for s, t in links if t not in copyable)]
        for r in fed or order[:1]:
            sources[r].append(source)
    return [sources[r] + members[r] for r in order]
