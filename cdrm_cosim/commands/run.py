"""Run an experiment file: results.csv (streamed), run.json (provenance, status, real-time
factor) and figures in the run directory. Exit code 0 complete, 1 failed, 2 bad input."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cdrm_cosim.commands._experiment_args import add_experiment_arguments, load_from_arguments
from cdrm_cosim.figures import plot_run
from cdrm_cosim.runner import run_experiment

NAME = "run"
HELP = "run an experiment file"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_experiment_arguments(parser)
    parser.add_argument("--out", type=Path, help="run directory (default runs/<experiment name>)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


def run(args: argparse.Namespace) -> int:
    experiment = load_from_arguments(args)
    out_dir = args.out or Path("runs") / experiment.spec.experiment.name
    outcome = run_experiment(experiment, out_dir)
    if not args.no_figures and outcome.rows:
        plot_run(out_dir)
    line = f"{outcome.status}: {outcome.rows} rows in {out_dir / 'results.csv'}"
    if outcome.reason:
        line += f" — {outcome.reason}"
    print(line, file=sys.stderr if outcome.status != "complete" else sys.stdout)
    return outcome.exit_code
