"""Options shared by the commands that read an experiment file."""

from __future__ import annotations

import argparse
from pathlib import Path

from cdrm_cosim.errors import UsageError
from cdrm_cosim.loading.experiment import Experiment, load_experiment

#: the shipped experiments (``cdrm-cosim list experiments``), found by name: ``run cdrm8_payload``
EXPERIMENTS_DIR = Path(__file__).resolve().parents[2] / "experiments"


def add_experiment_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("experiments", type=Path, nargs="+", metavar="EXPERIMENT",
                        help="experiment file(s) (TOML) or SSP packages (.ssp), or the name of a shipped experiment "
                             "(cdrm-cosim list experiments)")
    parser.add_argument("--fidelity", metavar="LEVEL",
                        help="run every robot plant at this fidelity level, wired as the experiment's "
                             "[variants.LEVEL] declares (cdrm-cosim validate lists the declared levels)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override an experiment value, e.g. --set experiment.duration=1.0 (repeatable)")
    add_fmu_form_argument(parser)


def add_fmu_form_argument(parser: argparse.ArgumentParser) -> None:
    """``--fmu-form`` (``args.fmu_forms``): every built-in block with an FMU form as its FMU."""
    parser.add_argument("--fmu-form", dest="fmu_forms", action="store_true",
                        help="run every built-in block that has an FMU form (and no fmu_form = false) as its "
                             "generated C FMU; the results equal the Python blocks' (docs/fmus.md)")


def experiment_file(given: Path) -> Path:
    """The file an EXPERIMENT argument names: the path itself, or for a bare name that is no
    file here (``cdrm8_payload``) the shipped experiment of that name."""
    if given.exists() or given.suffix or len(given.parts) != 1:
        return given
    shipped = EXPERIMENTS_DIR / f"{given.name}.toml"
    if not shipped.is_file():
        raise UsageError(f"{given}: no such file, and no shipped experiment of that name (cdrm-cosim list experiments)")
    return shipped


def load_from_arguments(args: argparse.Namespace) -> list[Experiment]:
    """Every experiment of the command line, all validated before any runs."""
    return [load_experiment(experiment_file(path), args.overrides, args.fidelity, args.fmu_forms)
            for path in args.experiments]
