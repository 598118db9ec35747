"""List what the toolchain knows: robot families, robots, plants (every family's fidelity
levels and the generated example plants), block types, experiments."""

from __future__ import annotations

import argparse
import shutil
import textwrap

from cdrm_cosim.blocks import registered_block_types
from cdrm_cosim.commands._experiment_args import EXPERIMENTS_DIR
from cdrm_cosim.family import families
from plant_models.catalog import plant_names
from plant_models.robot_files import load_robot_file

NAME = "list"
HELP = "list robot families, robots, plants, block types and experiments"
CATEGORIES = ("families", "robots", "plants", "blocks", "experiments")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("what", nargs="?", choices=CATEGORIES, help="one category (default: all)")


#: abbreviations whose full stop ends no sentence
_ABBREVIATIONS = ("e.g", "i.e", "cf", "etc", "vs", "approx", "Eq", "Fig", "resp")


def first_sentence(text: str | None) -> str:
    """The first sentence of a docstring, whole: its first paragraph (lines joined) up to the
    first full stop that ends a sentence — followed by a space or the end, outside
    parentheses and ``literals``, not an abbreviation such as "e.g." — or the whole paragraph
    when it has none."""
    paragraph = " ".join((text or "").strip().split("\n\n")[0].split())
    depth, literal = 0, False
    for i, char in enumerate(paragraph):
        if char == "`":
            literal = not literal
        elif literal:
            continue
        elif char in "([{":
            depth += 1
        elif char in ")]}":
            depth = max(0, depth - 1)
        elif char == "." and depth == 0 and (i + 1 == len(paragraph) or paragraph[i + 1] == " "):
            word = paragraph[:i].rsplit(" ", 1)[-1].lstrip("(")
            if word not in _ABBREVIATIONS and not word.endswith(tuple("." + a for a in _ABBREVIATIONS)):
                return paragraph[: i + 1]
    return paragraph


def _first_line(text: str | None) -> str:
    return first_sentence(text)


def wrapped(item: str, width: int | None = None) -> str:
    """One listed item indented by two spaces, its further lines by four, wrapped to
    ``width`` columns (default: the terminal's, 80 when it has none)."""
    width = width or shutil.get_terminal_size((80, 24)).columns
    return textwrap.fill(item, width=max(width, 40), initial_indent="  ", subsequent_indent="    ",
                         break_long_words=False, break_on_hyphens=False)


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
                print(wrapped(item))
    return 0
