"""Benchmarks, printed (never pass/fail): ``cdrm-cosim bench TARGET [options]``; see
``cdrm-cosim bench TARGET --help`` for each target's options."""

from __future__ import annotations

import argparse
from pathlib import Path

from cdrm_cosim.benchmarks import targets
from cdrm_cosim.running.results import strict_json

NAME = "bench"
HELP = "benchmarks of the toolchain and of every robot family (printed, never pass/fail)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    subparsers = parser.add_subparsers(dest="target", metavar="TARGET", required=True, parser_class=type(parser))
    for name, module in targets().items():
        target = subparsers.add_parser(name, help=module.__doc__.splitlines()[0], description=module.__doc__)
        module.add_arguments(target)
        target.add_argument("--json", type=Path, help="also write the measured rows to this JSON file")
        target.set_defaults(bench=module)


def run(args: argparse.Namespace) -> int:
    rows = args.bench.run(args)
    if args.json:
        args.json.write_text(strict_json(rows) + "\n")
    return 0
