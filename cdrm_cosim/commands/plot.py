"""Draw the figures of a run directory again (PNG, one per recorded block)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cdrm_cosim.reporting.figures import plot_run
from cdrm_cosim.reporting.run_dir import load_run

NAME = "plot"
HELP = "draw the figures of a run directory"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", type=Path, help="a run directory (holding results.csv and run.json)")


def run(args: argparse.Namespace) -> int:
    run = load_run(args.run_dir)  # a damaged run directory: one line naming the file (exit 2)
    for note in run.notes:  # an unfinished run, a row cut short: drawn from what is there
        print(f"note: {note}", file=sys.stderr)
    for path in plot_run(args.run_dir, run.table, run.metadata):
        print(path)
    return 0
