"""Check an experiment file without running it: every key, block, signal, connection, rate
and event. Prints the independent parts and their schedules on success; a one-line error (exit code 2) otherwise."""

from __future__ import annotations

import argparse

from cdrm_cosim.commands._experiment_args import add_experiment_arguments, load_from_arguments

NAME = "validate"
HELP = "check an experiment file without running it"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_experiment_arguments(parser)


def run(args: argparse.Namespace) -> int:
    for experiment in load_from_arguments(args):
        parts = experiment.parts
        blocks = {name for p in parts for name in p.simulation.blocks}
        connections = {str(c) for p in parts for c in p.simulation.connections}
        split = (f", {len(parts)} independent parts (each stepped as its own simulation)" if len(parts) > 1 else "")
        print(f"{experiment.path}: ok — {len(blocks)} blocks, {len(connections)} connections, "
              f"base tick {experiment.tick_ns / 1e6:g} ms, {experiment.duration_ns / 1e9:g} s{split}")
        if experiment.levels:
            print(f"  plant fidelity: {experiment.fidelity or 'mixed'} (declared levels: {', '.join(experiment.levels)})")
        for part in parts:
            simulation = part.simulation
            print(f"  part {part.name!r}: base tick {simulation.tick_ns / 1e6:g} ms")
            print("    feed-through order: " + " -> ".join(b.name for b in simulation.feedthrough))
            print("    stepped after the tick (" + simulation.coupling_algorithm.name + "): "
                  + ", ".join(b.name for b in simulation.stateful))
    return 0
