"""Write an experiment's FMU blocks as an SSP 1.0 package (docs/ssp.md): SystemStructure.ssd
(components, connectors with types and units, connections, the step sizes and the default
experiment), resources/NAME.fmu (each FMU the experiment uses) and resources/NAME.ssv (each
component's start values). Blocks that are not FMUs are left out, one line each; their
connections become open connectors of the system. Exit code 0 written, 2 bad input."""

from __future__ import annotations

import argparse
from pathlib import Path

from cdrm_cosim.commands._experiment_args import add_fmu_form_argument, experiment_file
from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.ssp.export import export_ssp

NAME = "export-ssp"
HELP = "write an experiment's FMU blocks as an SSP 1.0 package (.ssp)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("experiment", type=Path, metavar="EXPERIMENT",
                        help="experiment file (TOML), or the name of a shipped one")
    parser.add_argument("--out", type=Path, required=True, metavar="X.ssp", help="the package to write (replaced)")
    parser.add_argument("--fidelity", metavar="LEVEL",
                        help="the robot plants at this fidelity level, wired as the experiment's [variants.LEVEL]")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override an experiment value, e.g. --set experiment.duration=1.0 (repeatable)")
    add_fmu_form_argument(parser)


def run(args: argparse.Namespace) -> int:
    experiment = load_experiment(experiment_file(args.experiment), args.overrides, args.fidelity, args.fmu_forms)
    written = export_ssp(experiment, args.out)
    for name, reason in written.left_out.items():
        print(f"left out {name}: {reason}; its connections are open connectors of the system")
    print(f"wrote {written.path}: {len(written.components)} FMU components ({', '.join(written.components)}), "
          f"{written.connections} connections")
    return 0
