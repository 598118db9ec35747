"""Options shared by the commands that read an experiment file."""

from __future__ import annotations

import argparse
from pathlib import Path

from cdrm_cosim.experiment import Experiment, load_experiment


def add_experiment_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("experiments", type=Path, nargs="+", metavar="EXPERIMENT", help="experiment file(s) (TOML)")
    parser.add_argument("--fidelity", metavar="LEVEL",
                        help="run every robot plant at this fidelity level, wired as the experiment's "
                             "[variants.LEVEL] declares (cdrm-cosim validate lists the declared levels)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override an experiment value, e.g. --set experiment.duration=1.0 (repeatable)")


def load_from_arguments(args: argparse.Namespace) -> list[Experiment]:
    """Every experiment of the command line, all validated before any runs."""
    return [load_experiment(path, args.overrides, args.fidelity) for path in args.experiments]
