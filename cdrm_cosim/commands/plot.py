"""Draw the figures of a run directory again (PNG, one per recorded block)."""

from __future__ import annotations

import argparse
from pathlib import Path

from cdrm_cosim.errors import UsageError
from cdrm_cosim.figures import plot_run

NAME = "plot"
HELP = "draw the figures of a run directory"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", type=Path, help="a run directory (holding results.csv and run.json)")


def run(args: argparse.Namespace) -> int:
    if not (args.run_dir / "results.csv").exists():
        raise UsageError(f"{args.run_dir}: no results.csv (not a run directory)")
    for path in plot_run(args.run_dir):
        print(path)
    return 0
