"""µs per fmi2DoStep (1 ms) of each CDRM plant FMU (``cdrm-cosim bench fmus``): (a) through fmpy's FMU2Slave
(setReal / doStep / getReal with Python lists), (b) with preallocated ctypes value-reference
and value buffers calling the fmi2 functions directly; real-time factor = 1 ms / step time.

Two input scenarios: ``held`` (every FMU; constant t_min-level torques/tensions: the cable
levels buckle and the arm folds to joint angles of ~1.3-1.9 rad) and ``tracking``
(motor-cable only; the motor torques of a closed-loop 2-s motion, recorded once with a motor
PD tracking the cable lengths of a quintic joint motion, then replayed: a new input vector
every step, the arm in its working range, hole friction slipping and sticking)."""

from __future__ import annotations

import argparse
import gc
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2True, fmi2ValueReference

from cdrm_cosim.families.cdrm import model as cdrm
from plant_models.export import export_fmus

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


def tracking_torques(robot, md, slave, steps: int) -> list[list[float]]:
    """Motor torques of a closed-loop motion of a freshly initialised motor-cable FMU: quintic
    joint motion home -> reference end pose in 0.8 s, then hold; each motor tracks its cable's
    length change by PD on the motor angle around a 50 N feed-forward tension."""
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ids = lambda name: [vr[f"{name}[{i + 1}]"] for i in range(robot.n_cables)]  # noqa: E731
    th_vr, thd_vr, tau_vr = ids("motor_angle"), ids("motor_velocity"), ids("motor_torque")
    kt = robot.params.drive.drum_radius / robot.params.drive.gear_ratio
    q_end = np.array(robot.params.reference_motion.q_end)
    L0 = robot.cable_lengths(np.zeros(robot.n_dof))
    torques, t = [], 0.0
    for k in range(steps):
        s = min(k * STEP / 0.8, 1.0)
        q = q_end * (10 * s**3 - 15 * s**4 + 6 * s**5)
        qd = q_end * (30 * s**2 - 60 * s**3 + 30 * s**4) / 0.8
        th_ref = (L0 - robot.cable_lengths(q)) / kt
        thd_ref = -(robot.cable_jacobian(q) @ qd) / kt
        th, thd = np.array(slave.getReal(th_vr)), np.array(slave.getReal(thd_vr))
        tau = list(map(float, kt * 50.0 + 0.05 * (th_ref - th) + 7e-4 * (thd_ref - thd)))
        slave.setReal(tau_vr, tau)
        slave.doStep(t, STEP)
        t += STEP
        torques.append(tau)
    return torques


def time_fmu(path: Path, robot, steps: int, unzip_root: Path, scenario: str = "held") -> dict:
    md, slave = _open(path, unzip_root)
    in_vr, in_val = _inputs(robot, md)
    if scenario == "tracking":
        seq = tracking_torques(robot, md, slave, steps + 50)
        slave.terminate()
        slave.freeInstance()
        return _time_sequence(path, md, robot, seq, steps, unzip_root)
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
    return {"fmu": path.stem, "scenario": "held", "status": int(status), "internal_step_s": float(internal),
            "fmpy_us": plain, "buffers_us": raw, "dostep_only_us": alone,
            "rtf_fmpy": 1e3 * STEP * 1e3 / plain, "rtf_buffers": 1e3 * STEP * 1e3 / raw,
            "n_inputs": nin, "n_outputs": nout}


def _time_sequence(path: Path, md, robot, seq: list[list[float]], steps: int, unzip_root: Path) -> dict:
    """(a) and (b) of a recorded motor-torque sequence replayed from the initial state (the
    first 50 steps untimed; the FMU is deterministic, so the replay repeats the motion)."""
    vr = {v.name: v.valueReference for v in md.modelVariables}
    in_vr = [vr[f"motor_torque[{i + 1}]"] for i in range(robot.n_cables)]
    out_vr = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    nin, nout = len(in_vr), len(out_vr)
    result = {}
    for mode in ("fmpy", "buffers"):
        _, slave = _open(path, unzip_root)
        fns = slave._functions
        do_step, set_real, get_real = fns["fmi2DoStep"], fns["fmi2SetReal"], fns["fmi2GetReal"]
        comp = slave.component
        vr_in, vr_out = (fmi2ValueReference * nin)(*in_vr), (fmi2ValueReference * nout)(*out_vr)
        v_out = (fmi2Real * nout)()
        bufs = [(fmi2Real * nin)(*u) for u in seq]
        t = 0.0
        for k in range(50):
            slave.setReal(in_vr, seq[k]); slave.doStep(t, STEP); t += STEP
        gc.disable()
        start = time.perf_counter_ns()
        if mode == "fmpy":
            for k in range(50, 50 + steps):
                slave.setReal(in_vr, seq[k])
                slave.doStep(t, STEP)
                slave.getReal(out_vr)
                t += STEP
        else:
            for k in range(50, 50 + steps):
                set_real(comp, vr_in, nin, bufs[k])
                status = do_step(comp, t, STEP, fmi2True)
                get_real(comp, vr_out, nout, v_out)
                t += STEP
        result[mode] = (time.perf_counter_ns() - start) / 1000.0 / steps
        gc.enable()
        slave.terminate()
        slave.freeInstance()
    internal = next(v for v in md.modelVariables if v.name == "internal_step").start
    return {"fmu": path.stem, "scenario": "tracking", "status": int(status), "internal_step_s": float(internal),
            "fmpy_us": result["fmpy"], "buffers_us": result["buffers"], "dostep_only_us": float("nan"),
            "rtf_fmpy": 1e3 * STEP * 1e3 / result["fmpy"], "rtf_buffers": 1e3 * STEP * 1e3 / result["buffers"],
            "n_inputs": nin, "n_outputs": nout}


def format_table(rows: list[dict]) -> str:
    lines = ["| FMU | inputs | internal step | (a) fmpy µs/step | (b) buffers µs/step | doStep only µs | RTF (a) "
             "| RTF (b) |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        alone = "–" if r["dostep_only_us"] != r["dostep_only_us"] else f"{r['dostep_only_us']:.1f}"
        lines.append(f"| {r['fmu']} | {r.get('scenario', 'held')} | {r['internal_step_s']:g} s | {r['fmpy_us']:.1f} | "
                     f"{r['buffers_us']:.1f} | {alone} | {r['rtf_fmpy']:.0f}× | {r['rtf_buffers']:.0f}× |")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory(prefix="fmu_bench_") as tmp:
        for name in [n.strip() for n in args.robots.split(",") if n.strip()]:
            robot = cdrm.load_robot(name)
            paths = [path for roles in export_fmus(name, "all", args.fmu_dir).values() for path in roles.values()]
            for path in paths:
                scenarios = ["held", "tracking"] if path.stem.endswith("_motor_cable") else ["held"]
                for scenario in scenarios:
                    row = time_fmu(path, robot, args.steps, Path(tmp), scenario)
                    row["robot"] = name
                    rows.append(row)
                    print(f"  {path.stem} ({scenario}): {row['buffers_us']:.1f} µs/step (buffers)", flush=True)
    print(format_table(rows))
    return rows


__all__ = ["add_arguments", "run", "time_fmu", "tracking_torques", "format_table"]
