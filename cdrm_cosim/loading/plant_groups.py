"""Robot plants in an experiment: the FMU block(s) of a robot at a fidelity level, named as
one plant (``NAME.PORT``) whether the level is one FMU or several coupled inside (the split
drive + arm). The robot file names its family, and the family's level its FMUs and their
internal couplings (:mod:`plant_models.family`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any
from pathlib import Path

from cdrm_cosim.blocks.base import Block
from cdrm_cosim.blocks.fmu_block import FmuBlock, StartValueError
from cdrm_cosim.orchestrator.schedule import Connection
from plant_models.catalog import FMU_DIR
from plant_models.datafiles import ConfigError, checked, non_negative, positive, shown
from plant_models.export import ensure_fmu
from plant_models.fmugen import CompilerNotFoundError
from plant_models.robot_files import load_robot_file


#: the shortest period and time step: one tick of the integer-nanosecond grid (s)
TICK_S = 1e-9
#: the longest duration, period or time in an experiment (s; ≈ 11.6 days, 1e15 ns)
TIME_MAX_S = 1e6


def period_s(value: float) -> str | None:
    """A period or duration (s): on the integer-nanosecond tick grid, 1 ns to 1e6 s."""
    if value <= 0:
        return positive(value)
    if value < TICK_S:
        return (f"{shown(value)} s is not a whole number of nanoseconds (the tick grid): must be between "
                f"{TICK_S:g} s and {TIME_MAX_S:g} s")
    if value > TIME_MAX_S:
        return f"must be between {TICK_S:g} s and {TIME_MAX_S:g} s (≈ 11.6 days), got {shown(value)}"
    return None


def time_s(value: float) -> str | None:
    """A time or offset (s): 0 to 1e6 s."""
    if value < 0:
        return non_negative(value)
    if not 0.0 <= value <= TIME_MAX_S:
        return f"must be between 0 and {TIME_MAX_S:g} s, got {shown(value)}"
    return None


#: FMU variable types a number from an experiment file can set (FMI 2.0, then FMI 3.0); the
#: FMU block converts it with the variable's own FMI call (Integer and Enumeration rounded
#: half away from zero, Boolean true when nonzero)
NUMERIC_FMU_TYPES = ("Real", "Integer", "Boolean", "Enumeration", "Float64", "Float32",
                     *(f"{s}Int{b}" for s in ("", "U") for b in (8, 16, 32, 64)))
#: types a start value (not an event) may also set: a TOML string, for Binary its bytes in hex
START_ONLY_FMU_TYPES = ("String", "Binary")


def fmu_variable_refusal(variable, when: str, fmi: str = "2.0") -> str | None:
    """Why an FMU variable (fmpy's model-description entry) cannot be set by a ``start``
    value (``when="start"``, before initialisation) or by an event (``when="event"``, during
    the run: the same rules in FMI 2.0 and 3.0, worded with ``fmi``, the FMU's version), or
    None when it can."""
    what = f"{variable.causality} {variable.variability} variable"
    if variable.type not in NUMERIC_FMU_TYPES and not (when == "start" and variable.type in START_ONLY_FMU_TYPES):
        return (f"is an FMU {variable.type} variable; a number can set only "
                f"{', '.join(NUMERIC_FMU_TYPES)} variables")
    if variable.variability == "constant":
        return "is an FMU constant; it cannot be set"
    if when == "event":
        if variable.causality == "output":
            return "is an FMU output; an event can set only tunable parameters and inputs"
        if variable.causality == "parameter" and variable.variability == "fixed":
            return (f"is a fixed FMU parameter: FMI {fmi} forbids setting it after initialisation "
                    "(give it as a start value instead)")
        if variable.causality in ("parameter", "input"):
            return None
        return f"cannot be set during the run ({what}); an event can set only tunable parameters and inputs"
    if variable.causality in ("parameter", "input") or variable.initial in ("exact", "approx"):
        return None
    return f"cannot be given a start value ({what}, initial {variable.initial or 'calculated'})"


def fmi_version(value: int) -> str | None:
    """The FMI version of a robot plant's FMUs: 2 or 3."""
    if value in (2, 3) and not isinstance(value, bool):
        return None
    return f"must be 2 or 3 (the FMI version of the plant FMUs), got {shown(value)}"


@dataclass(frozen=True)
class PlantSection:
    """A ``[plant]`` / ``[plants.NAME]`` table: ``robot`` (the true parameters: a robot name or
    a file relative to the experiment), ``fidelity`` (a level of the robot's family), period,
    FMU start values (parameters such as ``payload_mass``). Signals are ``NAME.PORT`` at every
    level; a level of several FMUs names them ``NAME_ROLE`` (``plant_drive``, ``plant_arm``).
    ``fmi = 3`` runs the FMI 3.0 form of the same FMUs (native array ports, the same results)."""

    robot: str
    fidelity: str
    period: float = checked(period_s)
    start: dict[str, Any] = field(default_factory=dict)  #: checked per variable type by the FMU block
    fmi: int = checked(fmi_version, default=2)


@dataclass
class PlantGroup:
    """A plant's FMU blocks by role, in stepping order; a name several have is the last one's."""

    name: str
    blocks: dict[str, Block]
    #: roles of the level's internal-coupling inputs: (role, input)
    coupled_inputs: frozenset[tuple[str, str]] = frozenset()
    roles: dict[str, str] = field(default_factory=dict)  #: block name → role

    def resolve(self, port: str, kind: str) -> str | None:
        """The block providing ``NAME.port`` (the last role first; coupled inputs are internal)."""
        if len(self.blocks) == 1:
            return self.name
        for block in reversed(list(self.blocks.values())):
            ports = block.outputs if kind == "output" else block.inputs
            internal = kind == "input" and (self.roles[block.name], port) in self.coupled_inputs
            if port in ports and not internal:
                return block.name
        return None

    def owner_of_variable(self, variable: str) -> str:
        """The FMU block with that variable (the last role when several have it)."""
        owners = [n for n, b in self.blocks.items() if variable in b.variables]
        return owners[-1] if owners else next(iter(self.blocks))


def build_plant(name: str, spec: PlantSection, path: Path, period_ns: int) -> tuple[PlantGroup, list[Connection]]:
    """The plant FMU block(s) of a robot at ``spec.fidelity``, built into fmus/ on first use,
    and the level's internal connections."""
    key = "plant" if name == "plant" else f"plants.{name}"
    robot = spec.robot
    if not robot or "\x00" in robot:
        raise ConfigError(path, f"{key}.robot", f"must be a robot name or a robot-file path, got {shown(robot)}")
    if robot.endswith(".toml") and not Path(robot).is_absolute():
        robot = str((path.parent / robot).resolve())
    try:
        robot_file = load_robot_file(robot)
        level = robot_file.family.level(spec.fidelity)
        fmu_paths = ensure_fmu(robot_file, spec.fidelity, FMU_DIR, fmi_version=spec.fmi)
    except KeyError as err:
        raise ConfigError(path, f"{key}.fidelity", err.args[0]) from None
    except CompilerNotFoundError as err:
        raise ConfigError(path, f"{key}.fidelity", str(err)) from None
    except ConfigError as err:
        raise ConfigError(path, f"{key}.robot", str(err)) from None
    except (OSError, RuntimeError, ValueError) as err:  # building the FMU failed: say so on one line
        raise ConfigError(path, f"{key}.robot", f"cannot build the plant FMU ({type(err).__name__}: {err})") from None
    block_names = {role: name if len(fmu_paths) == 1 else f"{name}_{role}" for role in fmu_paths}
    blocks = {block_names[role]: FmuBlock(block_names[role], period_ns, fmu) for role, fmu in fmu_paths.items()}
    group = PlantGroup(name, blocks, frozenset((to_role, port) for _a, _p, to_role, port in level.couplings),
                       {block: role for role, block in block_names.items()})
    for variable, value in spec.start.items():
        owners = [b for b in group.blocks.values() if b.start_target(variable) is not None]
        if not owners:
            raise ConfigError(path, f"{key}.start.{variable}", f"no FMU variable {shown(variable)} at fidelity {spec.fidelity!r}")
        for block in owners:
            refusal = fmu_variable_refusal(block.start_target(variable)[0], "start")
            if refusal:
                raise ConfigError(path, f"{key}.start.{variable}", refusal)
        for block in owners:
            block.set_start(variable, value)
            try:
                block.check_start_values()
            except StartValueError as err:
                raise ConfigError(path, f"{key}.start.{variable}", err.reason) from None
    internal = [Connection(block_names[a], a_port, block_names[b], b_port) for a, a_port, b, b_port in level.couplings]
    return group, internal
