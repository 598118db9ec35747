"""The ``cdrm-cosim`` command line. Each sub-command lives in ``cdrm_cosim.commands``.

Exit codes: 0 success, 1 the run itself failed, 2 bad input (flags, robot or experiment
files) — reported as one line on stderr, without a traceback.
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

from cdrm_cosim import __version__
from cdrm_cosim.commands import COMMANDS
from cdrm_cosim.errors import UsageError
from plant_models.datafiles import ConfigError


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2) instead of usage dumps."""

    def error(self, message: str):  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message} (see --help)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="cdrm-cosim",
        description="FMU co-simulation toolchain for cable-driven robots.",
    )
    parser.add_argument("--version", action="version", version=f"cdrm-cosim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for module in COMMANDS:
        command = sub.add_parser(module.NAME, help=module.HELP, description=module.__doc__)
        module.add_arguments(command)
        command.set_defaults(run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "command", None):
            parser.print_help()
            return 2
        return int(args.run(args) or 0)
    except (UsageError, ConfigError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
