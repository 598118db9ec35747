"""Run experiment files: results.csv (streamed), run.json (provenance, status, real-time
factor) and figures in each run directory, optionally a report of them all. Every file is
validated before the first runs. Exit code 0 complete, 1 a run failed, 2 bad input."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cdrm_cosim.commands._experiment_args import add_experiment_arguments, load_from_arguments
from cdrm_cosim.figures import plot_run
from cdrm_cosim.report import write_report
from cdrm_cosim.runner import run_experiment

NAME = "run"
HELP = "run an experiment file"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_experiment_arguments(parser)
    parser.add_argument("--out", type=Path, help="run directory (default runs/<experiment name>); with several "
                                                 "experiments, the directory that holds one run directory each")
    parser.add_argument("--report", type=Path, metavar="REPORT.md", help="then write a report of the runs (cdrm-cosim report)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


def run(args: argparse.Namespace) -> int:
    experiments = load_from_arguments(args)
    several = len(experiments) > 1
    exit_code, run_dirs = 0, []
    for experiment in experiments:
        name = experiment.spec.experiment.name
        out_dir = (args.out / name if several else args.out) if args.out else Path("runs") / name
        outcome = run_experiment(experiment, out_dir)
        run_dirs.append(out_dir)
        if not args.no_figures and outcome.rows:
            plot_run(out_dir)
        line = f"{outcome.status}: {outcome.rows} rows in {out_dir / 'results.csv'}"
        if outcome.reason:
            line += f" — {outcome.reason}"
        print(line, file=sys.stderr if outcome.status != "complete" else sys.stdout)
        exit_code = max(exit_code, outcome.exit_code)
        if outcome.status == "interrupted":
            return outcome.exit_code
    if args.report:
        print(f"report: {write_report(run_dirs, args.report)}")
    return exit_code
