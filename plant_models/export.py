"""Build a robot's plant FMUs at one fidelity level or all (content-hash cached by fmugen):
the robot file names its family, the family's level its FMU definitions."""

from __future__ import annotations

import os
from pathlib import Path

from plant_models.fmugen import build_fmu
from plant_models.robot_files import RobotFile, load_robot_file


def level_names(robot: RobotFile, fidelity: str) -> list[str]:
    """The levels of ``fidelity`` (a level or ``"all"``); KeyError naming the known ones."""
    if fidelity == "all":
        return list(robot.family.levels)
    robot.family.level(fidelity)
    return [fidelity]


def export_fmus(robot: str | os.PathLike | RobotFile, fidelity: str = "all", out_dir: str | os.PathLike = "fmus",
                force: bool = False) -> dict[str, dict[str, Path]]:
    """Build (or reuse, by content hash) the FMUs of ``fidelity`` (a level or ``"all"``) for
    ``robot`` (a shipped name, a robot-file path or a loaded robot file) into ``out_dir``.
    Returns, per level, the FMU path of each role (e.g. ``{"split": {"drive": …, "arm": …}}``).
    A bad robot file raises ConfigError; an unknown level KeyError."""
    robot = robot if isinstance(robot, RobotFile) else load_robot_file(robot)
    built: dict[str, dict[str, Path]] = {}
    for level in level_names(robot, fidelity):
        definitions = robot.family.level(level).definitions(robot.params)
        built[level] = {role: build_fmu(defn, out_dir, force=force) for role, defn in definitions.items()}
    return built


def ensure_fmu(robot: str | os.PathLike | RobotFile, fidelity: str, out_dir: str | os.PathLike = "fmus") -> dict[str, Path]:
    """The FMU path of each role of one fidelity level, built on first use and reused afterwards."""
    if fidelity == "all":
        raise KeyError("one fidelity level is needed here, not 'all'")
    return export_fmus(robot, fidelity, out_dir)[fidelity]
