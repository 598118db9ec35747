"""The unit of every recorded column, decided once when a run starts (run.json's ``units``).

A block states the units of its ports (an FMU's model description, a Python block's
:class:`~cdrm_cosim.blocks.base.Port`). A generic block — a reference source, a PID, a
delay — states none: its values take the unit of what they feed. So an output without a unit
takes the unit of the first connected input that has one, followed through the connections:
into a unitless input, on through the ports its block declares to share a unit
(``shared_unit_ports``: a PID's ``reference`` and ``measurement``), back to what feeds
those. So a PID's command takes the unit of the plant input it drives, and the reference
source feeding the PID the unit of the measured plant output. An output whose unit cannot be
found stays ``""``.
"""

from __future__ import annotations

from cdrm_cosim.blocks.base import Block, Port
from cdrm_cosim.loading.experiment import Experiment

#: how far a unit is followed through unitless ports before giving up
_MAX_HOPS = 20


class _Graph:
    """The experiment's blocks and connections, every part's (a copied source is one block)."""

    def __init__(self, experiment: Experiment):
        self.blocks: dict[str, Block] = {}
        self.feeds: dict[tuple[str, str], list[tuple[str, str]]] = {}  # output -> inputs
        self.fed_by: dict[tuple[str, str], list[tuple[str, str]]] = {}  # input -> outputs
        for part in experiment.parts:
            self.blocks.update({name: block for name, block in part.simulation.blocks.items()
                                if name not in self.blocks})
            for c in part.simulation.connections:
                for table, key, value in ((self.feeds, (c.source, c.source_port), (c.target, c.target_port)),
                                          (self.fed_by, (c.target, c.target_port), (c.source, c.source_port))):
                    if value not in table.setdefault(key, []):
                        table[key].append(value)

    def port(self, block: str, name: str, inputs: bool) -> Port | None:
        ports = self.blocks[block].input_ports if inputs else self.blocks[block].output_ports
        return next((p for p in ports if p.name == name), None)

    def unit(self, block: str, name: str, inputs: bool, size: int, seen: set) -> list[str] | None:
        """The element units of a port of ``size`` elements: its own, else found through
        the connections and the block's shared-unit ports; None when none is found."""
        key = (block, name, inputs)
        port = self.port(block, name, inputs)
        if port is None or port.size != size or key in seen or len(seen) > _MAX_HOPS:
            return None
        units = port.element_units()
        if all(units):
            return units
        seen.add(key)
        neighbours = self.feeds.get((block, name), []) if not inputs else self.fed_by.get((block, name), [])
        candidates = [(b, p, not inputs) for b, p in neighbours]
        shared = next((group for group in self.blocks[block].shared_unit_ports if name in group), ())
        for other in shared:
            if other != name:
                candidates += [(block, other, True), (block, other, False)]
        for candidate in candidates:
            found = self.unit(*candidate, size, seen)
            if found is not None:
                return found
        return None


class SignalUnits:
    """The element units of the experiment's outputs: declared, else inferred (see the
    module docstring); ``""`` for an element whose unit cannot be found."""

    def __init__(self, experiment: Experiment):
        self._graph = _Graph(experiment)

    def output(self, block: str, port: Port) -> list[str]:
        units = port.element_units()
        if all(units):
            return units
        found = self._graph.unit(block, port.name, False, port.size, set())
        return found if found is not None else units
