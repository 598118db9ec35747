"""Build the CDRM plant FMUs of a robot into a directory (reused when up to date).

FMUs are rebuilt when the robot file or the generator changes (content hash stored in
each FMU) and reused otherwise. Levels: joint-torque, ideal-cable, motor-cable, split
(drive + arm FMUs), or all.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cdrm_cosim.config import UsageError
from plant_models.cdrm_plant import LEVELS, PlantExportError, export_fmus
from plant_models.fmugen import CompilerNotFoundError, FMUBuildError

NAME = "export-fmus"
HELP = "build the plant FMUs of a robot (joint-torque, ideal-cable, motor-cable, split)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robot", default="cdrm8", help="robot name or robot-file path (default cdrm8)")
    parser.add_argument("--fidelity", default="all", help=f"one of {', '.join(LEVELS)} or all (default all)")
    parser.add_argument("--out", type=Path, default=Path("fmus"), help="output directory (default fmus/)")
    parser.add_argument("--force", action="store_true", help="rebuild even when the FMU is up to date")


def run(args: argparse.Namespace) -> int:
    try:
        paths = export_fmus(args.robot, args.fidelity, args.out, force=args.force)
    except PlantExportError as err:
        raise UsageError(f"--fidelity: {err}") from None
    except CompilerNotFoundError as err:
        raise UsageError(f"no C compiler (gcc) found: {err}") from None
    except FMUBuildError as err:
        print(f"error: FMU build failed: {str(err).splitlines()[0]}")
        return 1
    for path in paths:
        print(path)
    return 0
