"""µs per fmi2DoStep (1 ms) of each CDRM plant FMU: (a) through fmpy's FMU2Slave
(setReal / doStep / getReal with Python lists), (b) with preallocated ctypes value-reference
and value buffers calling the fmi2 functions directly; real-time factor = 1 ms / step time."""

from __future__ import annotations

import argparse
import ctypes
import gc
import shutil
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2True, fmi2ValueReference

from cdrm_cosim.models import cdrm
from plant_models.cdrm_plant import LEVELS, export_fmus

STEP = 1e-3


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robots", default="cdrm8", help="comma-separated robot names (default cdrm8)")
    parser.add_argument("--steps", type=int, default=2000, help="timed 1 ms steps per row (default 2000)")
    parser.add_argument("--fmu-dir", type=Path, default=Path("fmus"), help="where the FMUs are built/cached")


def _vr_names(md, name: str) -> list[int]:
    return [v.valueReference for v in md.modelVariables if v.name == name or v.name.startswith(name + "[")]


def _inputs(robot, md) -> tuple[list[int], np.ndarray]:
    """The held inputs of the benchmark: holding torques/tensions around t_min."""
    names = {v.name.split("[")[0] for v in md.modelVariables if v.causality == "input"}
    p = robot.params
    kt = p.drive.drum_radius / p.drive.gear_ratio
    vrs: list[int] = []
    vals: list[float] = []
    for name in sorted(names):
        ids = _vr_names(md, name)
        value = {"tau": 0.0, "tension": robot.t_min, "motor_torque": kt * robot.t_min,
                 "cable_tension": robot.t_min}.get(name, 0.0)
        vrs += ids
        vals += [value] * len(ids)
    return vrs, np.array(vals)


def _open(path: Path, unzip_root: Path):
    md = read_model_description(str(path))
    unzip = unzip_root / path.stem
    with zipfile.ZipFile(path) as zf:
        zf.extractall(unzip)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=str(unzip), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="bench")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return md, slave


def time_fmu(path: Path, robot, steps: int, unzip_root: Path) -> dict:
    md, slave = _open(path, unzip_root)
    in_vr, in_val = _inputs(robot, md)
    out_vr = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    in_list, out_list = list(in_vr), list(out_vr)
    vals = list(map(float, in_val))
    # (a) plain fmpy
    t = 0.0
    for _ in range(50):
        slave.setReal(in_list, vals); slave.doStep(t, STEP); slave.getReal(out_list); t += STEP
    gc.disable()
    start = time.perf_counter_ns()
    for _ in range(steps):
        slave.setReal(in_list, vals)
        slave.doStep(t, STEP)
        slave.getReal(out_list)
        t += STEP
    plain = (time.perf_counter_ns() - start) / 1000.0 / steps
    gc.enable()
    # (b) preallocated buffers, raw fmi2 functions
    fns = slave._functions
    do_step, set_real, get_real = fns["fmi2DoStep"], fns["fmi2SetReal"], fns["fmi2GetReal"]
    comp = slave.component
    nin, nout = len(in_vr), len(out_vr)
    vr_in = (fmi2ValueReference * nin)(*in_vr)
    v_in = (fmi2Real * nin)(*vals)
    vr_out = (fmi2ValueReference * nout)(*out_vr)
    v_out = (fmi2Real * nout)()
    gc.disable()
    start = time.perf_counter_ns()
    for _ in range(steps):
        set_real(comp, vr_in, nin, v_in)
        status = do_step(comp, t, STEP, fmi2True)
        get_real(comp, vr_out, nout, v_out)
        t += STEP
    raw = (time.perf_counter_ns() - start) / 1000.0 / steps
    gc.enable()
    # (c) doStep alone (no input/output traffic)
    start = time.perf_counter_ns()
    for _ in range(steps):
        do_step(comp, t, STEP, fmi2True)
        t += STEP
    alone = (time.perf_counter_ns() - start) / 1000.0 / steps
    slave.terminate()
    slave.freeInstance()
    internal = next(v for v in md.modelVariables if v.name == "internal_step").start
    return {"fmu": path.stem, "status": int(status), "internal_step_s": float(internal),
            "fmpy_us": plain, "buffers_us": raw, "dostep_only_us": alone,
            "rtf_fmpy": 1e3 * STEP * 1e3 / plain, "rtf_buffers": 1e3 * STEP * 1e3 / raw,
            "n_inputs": nin, "n_outputs": nout}


def format_table(rows: list[dict]) -> str:
    lines = ["| FMU | internal step | (a) fmpy µs/step | (b) buffers µs/step | doStep only µs | RTF (a) | RTF (b) |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['fmu']} | {r['internal_step_s']:g} s | {r['fmpy_us']:.1f} | {r['buffers_us']:.1f} | "
                     f"{r['dostep_only_us']:.1f} | {r['rtf_fmpy']:.0f}× | {r['rtf_buffers']:.0f}× |")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory(prefix="fmu_bench_") as tmp:
        for name in [n.strip() for n in args.robots.split(",") if n.strip()]:
            robot = cdrm.load_robot(name)
            for path in export_fmus(robot, "all", args.fmu_dir):
                row = time_fmu(path, robot, args.steps, Path(tmp))
                row["robot"] = name
                rows.append(row)
                print(f"  {path.stem}: {row['buffers_us']:.1f} µs/step (buffers)", flush=True)
    shutil.rmtree(tmp, ignore_errors=True) if False else None
    print(format_table(rows))
    return rows


__all__ = ["add_arguments", "run", "time_fmu", "format_table", "LEVELS"]
