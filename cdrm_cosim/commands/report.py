"""Write a Markdown report comparing the controlled loops of one or more run directories:
figures (joint errors per joint, cable tensions with the t_min line, parameter estimates,
motor torques) and a metrics table (also as OUT_metrics.json)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cdrm_cosim.running.collector import freeze_for_forks
from cdrm_cosim.reporting.report import write_report
from cdrm_cosim.reporting.run_dir import looks_like_run

NAME = "report"
HELP = "Markdown report comparing the loops of run directories"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dirs", type=Path, nargs="+", metavar="RUN_DIR",
                        help="run directories, or a folder of them (every run directory in it, by name)")
    parser.add_argument("--out", type=Path, default=Path("report.md"), help="the report file (default report.md)")


def run_directories(given: list[Path]) -> list[Path]:
    """The run directories the arguments name: each one that is a run, and for a folder that
    is not, the run directories directly inside it, sorted by name (``run A B --out runs``)."""
    found: list[Path] = []
    for directory in given:
        inside = sorted(d for d in directory.iterdir() if d.is_dir() and looks_like_run(d)) \
            if directory.is_dir() and not looks_like_run(directory) else []
        found.extend(inside or [directory])
    return found


def run(args: argparse.Namespace) -> int:
    freeze_for_forks()  # each run's figures are drawn in a forked process
    notes: list[str] = []  # a damaged or unfinished run reported all the same: one line each
    out = write_report(run_directories(args.run_dirs), args.out, parallel=True, notes=notes)
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    print(out)
    return 0
