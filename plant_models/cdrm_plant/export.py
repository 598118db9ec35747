"""Build the CDRM plant FMUs of a robot (content-hash cached by fmugen)."""

from __future__ import annotations

import os
from pathlib import Path

from plant_models.fmugen import build_fmu

from .definitions import LEVELS, plant_definitions


class PlantExportError(ValueError):
    """Unknown robot or fidelity: the message is one line naming the fix."""


def _params(robot):
    """Robot parameters from a robot name/path or an object with ``.params``."""
    if hasattr(robot, "params"):
        return robot.params
    from cdrm_cosim.config import ConfigError
    from cdrm_cosim.models.cdrm_parameters import load_parameters

    try:
        return load_parameters(robot)
    except ConfigError:
        raise
    except (OSError, ValueError, KeyError) as err:  # pragma: no cover - defensive
        raise PlantExportError(f"unknown robot {robot!r}: {err}") from None


def _levels(fidelity: str) -> list[str]:
    if fidelity == "all":
        return list(LEVELS)
    if fidelity not in LEVELS:
        raise PlantExportError(f"unknown fidelity {fidelity!r}: choose one of {', '.join(LEVELS)} or 'all'")
    return [fidelity]


def export_fmus(robot="cdrm8", fidelity: str = "all", out_dir: str | os.PathLike = "fmus",
                force: bool = False) -> list[Path]:
    """Build (or reuse, by content hash) the FMUs of ``fidelity`` (a level or ``"all"``) for
    ``robot`` (a shipped name, a robot-file path or a loaded robot) into ``out_dir``.
    Returns the FMU paths; ``split`` contributes two (drive, arm)."""
    levels = _levels(fidelity)
    params = _params(robot)
    paths: list[Path] = []
    for level in levels:
        for defn in plant_definitions(params, level):
            paths.append(build_fmu(defn, out_dir, force=force))
    return paths


def ensure_fmu(robot="cdrm8", fidelity: str = "motor-cable", out_dir: str | os.PathLike = "fmus") -> list[Path]:
    """The FMU path(s) of one fidelity level, built on first use and reused afterwards."""
    if fidelity == "all":
        raise PlantExportError("ensure_fmu needs one fidelity level, not 'all'")
    return export_fmus(robot, fidelity, out_dir)
