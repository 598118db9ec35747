"""List what the toolchain knows: robot families, robots, plants (every family's fidelity
levels and the generated example plants), block types, experiments."""

from __future__ import annotations

import argparse
from pathlib import Path

from cdrm_cosim.blocks import registered_block_types
from cdrm_cosim.family import families
from plant_models.catalog import plant_names
from plant_models.robot_files import load_robot_file

NAME = "list"
HELP = "list robot families, robots, plants, block types and experiments"
EXPERIMENTS_DIR = Path(__file__).resolve().parents[2] / "experiments"
CATEGORIES = ("families", "robots", "plants", "blocks", "experiments")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("what", nargs="?", choices=CATEGORIES, help="one category (default: all)")


def _first_line(text: str | None) -> str:
    return (text or "").strip().splitlines()[0] if (text or "").strip() else ""


def _sections() -> dict[str, list[str]]:
    known = families()
    block_types = registered_block_types()
    family_of_block = {cls: name for name, family in known.items() for cls in family.blocks}
    robots, plants = [], []
    for name, family in known.items():
        for robot in family.plant.robot_names():
            params = load_robot_file(family.plant.robots_dir / f"{robot}.toml").params
            robots.append(f"{robot} ({name}): {params.robot.description}")
        plants += [f"{name} {level.name}: {level.description}" for level in family.plant.levels.values()]
    return {
        "families": [f"{name}: {family.plant.description}" for name, family in known.items()],
        "robots": robots,
        "plants": plants + [f"{name} (generated example)" for name in plant_names()],
        "blocks": [f"{name}{f' ({family_of_block[cls]})' if cls in family_of_block else ''}: {_first_line(cls.__doc__)}"
                   for name, cls in sorted(block_types.items())],
        "experiments": sorted(str(p.relative_to(EXPERIMENTS_DIR.parent)) for p in EXPERIMENTS_DIR.glob("*.toml")),
    }


def run(args: argparse.Namespace) -> int:
    for title, items in _sections().items():
        if args.what in (None, title):
            print(f"{title}:")
            for item in items:
                print(f"  {item}")
    return 0
