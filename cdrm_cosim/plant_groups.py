"""Robot plants in an experiment: the FMU block(s) of a robot at a fidelity level, named as
one plant (``NAME.PORT``) whether it is one FMU or the split drive + arm pair."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from cdrm_cosim.blocks.base import Block
from cdrm_cosim.blocks.fmu_block import FmuBlock
from cdrm_cosim.config import ConfigError
from cdrm_cosim.orchestrator.schedule import Connection
from plant_models.catalog import FMU_DIR
from plant_models.fmugen import CompilerNotFoundError

if TYPE_CHECKING:
    from cdrm_cosim.experiment import PlantSection


#: internal couplings of the split plant: (drive output, arm input) and (arm output, drive input)
SPLIT_COUPLING = (
    ("drive", "cable_payout", "arm", "cable_payout"),
    ("drive", "cable_payout_velocity", "arm", "cable_payout_velocity"),
    ("arm", "cable_tension", "drive", "cable_tension"),
)


@dataclass
class PlantGroup:
    """A plant's FMU blocks: one, or the split pair ``NAME_drive`` and ``NAME_arm``."""

    name: str
    blocks: dict[str, Block]

    def resolve(self, port: str, kind: str) -> str | None:
        """The block providing ``NAME.port`` (the arm first; coupled inputs are internal)."""
        if len(self.blocks) == 1:
            return self.name
        for part in ("arm", "drive"):
            block = self.blocks[f"{self.name}_{part}"]
            ports = block.outputs if kind == "output" else block.inputs
            internal = kind == "input" and any(c[2:] == (part, port) for c in SPLIT_COUPLING)
            if port in ports and not internal:
                return block.name
        return None

    def owner_of_variable(self, variable: str) -> str:
        """The FMU block with that variable (the arm when both have it)."""
        owners = [n for n, b in self.blocks.items() if variable in b.variables]
        return owners[-1] if owners else next(iter(self.blocks))


def build_plant(
    name: str, spec: PlantSection, path: Path, fidelity: str | None, period_ns: int
) -> tuple[PlantGroup, list[Connection]]:
    """The plant FMU block(s) of a robot at a fidelity, built into fmus/ on first use."""
    from plant_models.cdrm_plant.definitions import LEVELS
    from plant_models.cdrm_plant.export import ensure_fmu

    key = "plant" if name == "plant" else f"plants.{name}"
    level = fidelity or spec.fidelity
    if level not in LEVELS:
        where = "--fidelity" if fidelity else f"{key}.fidelity"
        raise ConfigError(path, where, f"unknown fidelity {level!r} (known: {', '.join(LEVELS)})")
    robot = spec.robot
    if robot.endswith(".toml") and not Path(robot).is_absolute():
        robot = str((path.parent / robot).resolve())
    try:
        fmu_paths = ensure_fmu(robot, level, FMU_DIR)
    except CompilerNotFoundError as err:
        raise ConfigError(path, f"{key}.fidelity", str(err)) from None
    except ConfigError as err:
        raise ConfigError(path, f"{key}.robot", str(err)) from None
    names = [name] if len(fmu_paths) == 1 else [f"{name}_drive", f"{name}_arm"]
    group = PlantGroup(name, {n: FmuBlock(n, period_ns, p) for n, p in zip(names, fmu_paths)})
    for variable, value in spec.start.items():
        owners = [b for b in group.blocks.values() if variable in b.variables]
        if not owners:
            raise ConfigError(path, f"{key}.start.{variable}", f"no FMU variable {variable!r} at fidelity {level!r}")
        for block in owners:
            block.start_values[variable] = value
    internal = []
    if len(names) == 2:
        internal = [Connection(f"{name}_{a}", ap, f"{name}_{b}", bp) for a, ap, b, bp in SPLIT_COUPLING]
    return group, internal
