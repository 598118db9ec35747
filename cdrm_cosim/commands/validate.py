"""Check an experiment file without running it: every key, block, signal, connection, rate,
event and ``[limits]`` bound. Prints the independent parts and their schedules on success; a
one-line error (exit code 2) otherwise."""

from __future__ import annotations

import argparse

from cdrm_cosim.commands._experiment_args import add_experiment_arguments, load_from_arguments
from cdrm_cosim.running.limits import resolve_limits
from cdrm_cosim.running.runner import check_columns
from plant_models.fmugen import read_only_cache

NAME = "validate"
HELP = "check an experiment file without running it"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_experiment_arguments(parser)


def run(args: argparse.Namespace) -> int:
    with read_only_cache():  # validate never writes into the FMU cache: missing FMUs are built in a temporary folder
        experiments = load_from_arguments(args)
    for experiment in experiments:  # every file checked before anything is printed
        resolve_limits(experiment)
        check_columns(experiment)
    for experiment in experiments:
        parts = experiment.parts
        blocks = {name for p in parts for name in p.simulation.blocks}
        connections = {str(c) for p in parts for c in p.simulation.connections}
        split = (f", {len(parts)} independent parts (each stepped as its own simulation)" if len(parts) > 1 else "")
        print(f"{experiment.path}: ok — {len(blocks)} blocks, {len(connections)} connections, "
              f"base tick {experiment.tick_ns / 1e6:g} ms, {experiment.duration_ns / 1e9:g} s{split}")
        if experiment.levels:
            print(f"  plant fidelity: {experiment.fidelity or 'mixed'} (declared levels: {', '.join(experiment.levels)})")
        limits = resolve_limits(experiment)
        if limits:
            print("  limits: " + ", ".join(f"{b}.{p} in [{lo:g}, {hi:g}]" for (b, p), (lo, hi) in limits.items()))
        for part in parts:
            simulation = part.simulation
            print(f"  part {part.name!r}: base tick {simulation.tick_ns / 1e6:g} ms")
            print("    feed-through order: " + " -> ".join(b.name for b in simulation.feedthrough))
            print("    stepped after the tick (" + simulation.coupling_algorithm.name + "): "
                  + ", ".join(b.name for b in simulation.stateful))
    return 0
