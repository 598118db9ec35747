"""List what the toolchain knows: robots, generated plants, block types, experiments."""

from __future__ import annotations

import argparse
from pathlib import Path

from cdrm_cosim.blocks import registered_block_types
from cdrm_cosim.models.cdrm_parameters import shipped_robot_names
from plant_models.catalog import plant_names

NAME = "list"
HELP = "list robots, plants, block types and experiments"
EXPERIMENTS_DIR = Path(__file__).resolve().parents[2] / "experiments"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("what", nargs="?", choices=["robots", "plants", "blocks", "experiments"],
                        help="one category (default: all)")


def run(args: argparse.Namespace) -> int:
    block_types = registered_block_types()
    sections = {
        "robots": shipped_robot_names(),
        "plants": plant_names(),
        "blocks": [f"{name}: {(cls.__doc__ or '').strip().splitlines()[0]}" for name, cls in sorted(block_types.items())],
        "experiments": sorted(str(p.relative_to(EXPERIMENTS_DIR.parent)) for p in EXPERIMENTS_DIR.glob("*.toml")),
    }
    for title, items in sections.items():
        if args.what in (None, title):
            print(f"{title}:")
            for item in items:
                print(f"  {item}")
    return 0
