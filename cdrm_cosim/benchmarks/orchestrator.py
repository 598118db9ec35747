"""Orchestrator overhead: µs per tick for chains of 1, 4 and 16 no-op Python blocks, and a
plant FMU (a robot's level with ``--robot``/``--fidelity``, e.g. cdrm8 motor-cable; else the
generated mass-spring example) stepped through the orchestrator against a minimal
hand-written fmpy loop over the same FMU (target ≤ 1.5×)."""

from __future__ import annotations

import argparse
import ctypes
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.fmu_block import FmuBlock
from cdrm_cosim.blocks.python_block import PythonBlock
from cdrm_cosim.orchestrator.schedule import Connection
from cdrm_cosim.orchestrator.simulation import Simulation
from cdrm_cosim.errors import UsageError
from plant_models.catalog import FMU_DIR, ensure_plant_fmu
from plant_models.export import ensure_fmu

TICK_NS = 1_000_000


class _PassThrough(PythonBlock):
    """y = u, nothing else: what remains of a tick is the orchestrator's own work."""

    @dataclass(frozen=True)
    class Parameters:
        pass

    def declare_ports(self):
        return (Port("u", 8),), (Port("y", 8),)

    def step(self, t, dt):
        pass


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per measurement (default 2)")
    parser.add_argument("--repeat", type=int, default=3, help="repetitions; the best is reported (default 3)")
    parser.add_argument("--robot", help="time this robot's plant FMU (default: the generated mass-spring example)")
    parser.add_argument("--fidelity", default="motor-cable", help="the robot's plant level (default motor-cable; "
                                                                   "a level of one FMU)")


def _plant_fmu(args: argparse.Namespace) -> Path:
    if args.robot is None:
        return ensure_plant_fmu("examples/mass_spring_damper")
    try:
        roles = ensure_fmu(args.robot, args.fidelity, FMU_DIR)
    except KeyError as err:
        raise UsageError(f"--fidelity: {err.args[0]}") from None
    if len(roles) != 1:
        raise UsageError(f"--fidelity: {args.fidelity!r} is {len(roles)} FMUs; choose a level of one FMU")
    return next(iter(roles.values()))


def _best_of(repeat: int, function) -> float:
    return min(function() for _ in range(repeat))


def _chain_seconds(n_blocks: int, ticks: int) -> float:
    blocks = [_PassThrough(f"b{i}", TICK_NS, _PassThrough.Parameters()) for i in range(n_blocks)]
    connections = [Connection(f"b{i}", "y", f"b{i + 1}", "u") for i in range(n_blocks - 1)]
    simulation = Simulation(blocks, connections)
    simulation.setup()
    start = time.perf_counter()
    simulation.run(ticks * TICK_NS)
    return time.perf_counter() - start


def _orchestrated_fmu_seconds(path: Path, ticks: int) -> float:
    simulation = Simulation([FmuBlock("plant", TICK_NS, path)], [])
    simulation.setup()
    start = time.perf_counter()
    simulation.run(ticks * TICK_NS)
    elapsed = time.perf_counter() - start
    simulation.terminate()
    return elapsed


def _hand_loop_seconds(path: Path, ticks: int) -> float:
    """The least a Python loop can do per step: setReal(inputs), doStep, getReal(outputs)."""
    md = read_model_description(str(path))
    unzip = extract(str(path), tempfile.mkdtemp(prefix="bench-"))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="hand")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    inputs = [v.valueReference for v in md.modelVariables if v.causality == "input"]
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    in_refs, out_refs = (ctypes.c_uint * len(inputs))(*inputs), (ctypes.c_uint * len(outputs))(*outputs)
    in_values, out_values = np.zeros(len(inputs)), np.zeros(len(outputs))
    in_ptr = in_values.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    out_ptr = out_values.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    set_real, get_real, do_step = (slave._functions[n] for n in ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep"))
    component = slave.component
    start = time.perf_counter()
    for k in range(ticks):
        set_real(component, in_refs, len(inputs), in_ptr)
        do_step(component, k * 1e-3, 1e-3, 1)
        get_real(component, out_refs, len(outputs), out_ptr)
    elapsed = time.perf_counter() - start
    slave.terminate()
    slave.freeInstance()
    return elapsed


def run(args: argparse.Namespace) -> list[dict]:
    ticks = int(round(args.seconds * 1000))
    rows = []
    print(f"orchestrator overhead, {ticks} ticks of 1 ms, best of {args.repeat}")
    print("| blocks | µs per tick | µs per block-step |")
    print("|---:|---:|---:|")
    for n in (1, 4, 16):
        seconds = _best_of(args.repeat, lambda: _chain_seconds(n, ticks))
        rows.append({"blocks": n, "us_per_tick": 1e6 * seconds / ticks})
        print(f"| {n} | {1e6 * seconds / ticks:.2f} | {1e6 * seconds / ticks / n:.2f} |")
    path = _plant_fmu(args)
    orchestrated = _best_of(args.repeat, lambda: _orchestrated_fmu_seconds(path, ticks))
    hand = _best_of(args.repeat, lambda: _hand_loop_seconds(path, ticks))
    ratio = orchestrated / hand
    rows.append({"fmu": path.name, "orchestrated_us_per_step": 1e6 * orchestrated / ticks,
                 "hand_loop_us_per_step": 1e6 * hand / ticks, "ratio": ratio})
    print(f"{path.name}: orchestrator {1e6 * orchestrated / ticks:.1f} µs/step, hand loop {1e6 * hand / ticks:.1f} µs/step, "
          f"ratio {ratio:.2f}  [target ≤ 1.5: {'met' if ratio <= 1.5 else 'missed'}]")
    return rows
