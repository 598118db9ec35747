"""Check an experiment file without running it: every key, block, signal, connection, rate
and event. Prints the schedule on success; a one-line error (exit code 2) otherwise."""

from __future__ import annotations

import argparse
from pathlib import Path

from cdrm_cosim.experiment import load_experiment

NAME = "validate"
HELP = "check an experiment file without running it"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("experiment", type=Path, help="experiment file (TOML)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override an experiment value (repeatable)")


def run(args: argparse.Namespace) -> int:
    experiment = load_experiment(args.experiment, args.overrides)
    simulation = experiment.simulation
    print(f"{args.experiment}: ok — {len(simulation.blocks)} blocks, {len(simulation.connections)} connections, "
          f"base tick {simulation.tick_ns / 1e6:g} ms, {experiment.duration_ns / 1e9:g} s")
    print("  feed-through order: " + " -> ".join(b.name for b in simulation.feedthrough))
    print("  stepped after the tick (" + simulation.coupling + "): " + ", ".join(b.name for b in simulation.stateful))
    return 0
