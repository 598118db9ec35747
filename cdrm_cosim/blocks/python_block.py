"""Python blocks: typed parameters from experiment files, and the registry of block types.

A block type is a :class:`PythonBlock` subclass registered under a name::

    @register_block("saturation")
    class Saturation(PythonBlock):
        \"\"\"Clamp every element to [lower, upper].\"\"\"

        @dataclass(frozen=True)
        class Parameters:
            lower: float
            upper: float
            size: int = checked(positive, default=1)

        feedthrough = True

        def declare_ports(self):
            n = self.params.size
            return (Port("u", n),), (Port("y", n),)

        def step(self, t, dt):
            np.clip(self.inputs["u"], self.params.lower, self.params.upper, out=self.outputs["y"])

The experiment file's parameter table for the block is validated against ``Parameters``
with :func:`plant_models.datafiles.from_table` (unknown keys, types, value checks: one-line errors).
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any, ClassVar

from cdrm_cosim.blocks.base import Block, Port

BLOCK_TYPES: dict[str, type["PythonBlock"]] = {}


def register_block(type_name: str):
    """Class decorator adding a block type to :data:`BLOCK_TYPES` under ``type_name``."""

    def decorate(cls: type["PythonBlock"]) -> type["PythonBlock"]:
        if type_name in BLOCK_TYPES:
            raise ValueError(f"block type {type_name!r} registered twice")
        cls.type_name = type_name
        BLOCK_TYPES[type_name] = cls
        return cls

    return decorate


class PythonBlock(Block):
    """A block written in numpy; ``Parameters`` is its typed parameter dataclass."""

    type_name: ClassVar[str] = ""
    Parameters: ClassVar[type]
    alias_inputs = True  # Python blocks look their inputs up in ``self.inputs`` at every step

    def __init__(self, name: str, period_ns: int, params: Any):
        super().__init__(name, period_ns)
        self.params = params
        inputs, outputs = self.declare_ports()
        self.allocate_ports(inputs, outputs)

    def declare_ports(self) -> tuple[tuple[Port, ...], tuple[Port, ...]]:
        """Return (input ports, output ports); sizes may depend on ``self.params``."""
        raise NotImplementedError

    def describe(self) -> dict:
        return {**super().describe(), "type": self.type_name, "parameters": asdict(self.params)}
