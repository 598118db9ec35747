"""Check an experiment file without running it: every key, block, signal, connection, rate
and event. Prints the schedule on success; a one-line error (exit code 2) otherwise."""

from __future__ import annotations

import argparse

from cdrm_cosim.commands._experiment_args import add_experiment_arguments, load_from_arguments

NAME = "validate"
HELP = "check an experiment file without running it"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_experiment_arguments(parser)


def run(args: argparse.Namespace) -> int:
    for experiment in load_from_arguments(args):
        simulation = experiment.simulation
        print(f"{experiment.path}: ok — {len(simulation.blocks)} blocks, {len(simulation.connections)} connections, "
              f"base tick {simulation.tick_ns / 1e6:g} ms, {experiment.duration_ns / 1e9:g} s")
        print("  feed-through order: " + " -> ".join(b.name for b in simulation.feedthrough))
        print("  stepped after the tick (" + simulation.coupling + "): " + ", ".join(b.name for b in simulation.stateful))
    return 0
