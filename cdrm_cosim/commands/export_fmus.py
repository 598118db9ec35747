"""Build the plant FMUs of a robot into a directory (reused when up to date).

The robot file names its family, and the family its fidelity levels (``cdrm-cosim list
plants``); ``--fidelity all`` builds every level (the ``split`` level is two FMUs). FMUs are
rebuilt when the robot file or the generator changes (content hash stored in each FMU) and
reused otherwise.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cdrm_cosim.errors import UsageError
from plant_models.export import export_fmus
from plant_models.fmugen import CompilerNotFoundError, FMUBuildError

NAME = "export-fmus"
HELP = "build the plant FMUs of a robot at one fidelity level or all"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robot", required=True, help="robot name or robot-file path (cdrm-cosim list robots)")
    parser.add_argument("--fidelity", default="all", help="a level of the robot's family, or all (default all)")
    parser.add_argument("--out", type=Path, default=Path("fmus"), help="output directory (default fmus/)")
    parser.add_argument("--force", action="store_true", help="rebuild even when the FMU is up to date")


def run(args: argparse.Namespace) -> int:
    try:
        built = export_fmus(args.robot, args.fidelity, args.out, force=args.force)
    except KeyError as err:
        raise UsageError(f"--fidelity: {err.args[0]} or 'all'") from None
    except CompilerNotFoundError as err:
        raise UsageError(f"no C compiler (gcc) found: {err}") from None
    except FMUBuildError as err:
        print(f"error: FMU build failed: {str(err).splitlines()[0]}")
        return 1
    for roles in built.values():
        for path in roles.values():
            print(path)
    return 0
