"""Named generated plants that experiment files can ask for (``plant = "NAME"``); each is
built into ``fmus/`` on first use and reused while its content hash matches."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from plant_models.fmugen import build_fmu
from plant_models.fmugen.examples import first_order_lag, mass_spring_damper

#: the project's FMU directory (``fmus/`` beside the packages)
FMU_DIR = Path(__file__).resolve().parents[1] / "fmus"

EXAMPLES: dict[str, Callable] = {
    "examples/mass_spring_damper": mass_spring_damper,
    "examples/first_order_lag": first_order_lag,
}


def plant_names() -> list[str]:
    return sorted(EXAMPLES)


def ensure_plant_fmu(name: str, out_dir: Path = FMU_DIR) -> Path:
    """Path of the named plant's FMU, building it if missing or stale; KeyError if unknown."""
    if name not in EXAMPLES:
        raise KeyError(name)
    return build_fmu(EXAMPLES[name](), out_dir)
