"""Tensions along a robot's reference motion (its robot file's ``[reference_motion]``; for the
CDRM Wang et al.'s Fig. 9): inverse dynamics, the structure matrix with cable friction, and
tension allocation at every sample.

Writes OUT/tensions.csv (``time`` in s, ``generalised_force[k]`` the required generalised
forces, ``cable_tension[k]`` the cable tensions in N), OUT/tensions.json (``signals``: each
quantity's columns and the robot's name of each element, as in run.json; units, robot,
allocation status, infeasible samples, wall time, and the provenance keys of run.json:
command, host, toolchain, the robot file's hashes) and
OUT/tensions.png (the tensions along the motion, one panel per joint's cables, with the t_min
line: the paper's Fig. 9).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cdrm_cosim import __version__
from cdrm_cosim.cable.protocol import CableRobot
from cdrm_cosim.errors import UsageError
from cdrm_cosim.family import load_model
from cdrm_cosim.running.results import CsvStream, strict_json
from cdrm_cosim.running.runner import robot_provenance

NAME = "inverse-dynamics"
HELP = "tensions along the robot file's reference motion (CDRM: Wang et al. Fig. 9)"


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robot", required=True, help="robot name or robot-file path (cdrm-cosim list robots)")
    parser.add_argument("--duration", type=positive_float, help="motion duration in s (default: robot file)")
    parser.add_argument("--rate", type=positive_float, default=1000.0, help="samples per second (default 1000)")
    parser.add_argument("--payload", type=float, default=0.0, help="point mass at the tip in kg (default 0)")
    parser.add_argument("--method", help="allocation method (default: the robot's first; e.g. recursive, qp, lp)")
    parser.add_argument("--out", type=Path, default=Path("runs/inverse-dynamics"), help="output directory")


def tensions_signal(port: str, names: list[str]) -> dict:
    """One quantity of tensions.csv as run.json names a signal: ``port[k]`` columns (k from 1),
    the robot's name of each element."""
    return {"port": port, "columns": [f"{port}[{k}]" for k in range(1, len(names) + 1)], "elements": list(names)}


def run(args: argparse.Namespace) -> int:
    if args.payload < 0:
        raise UsageError(f"--payload: must be >= 0 kg, got {args.payload}")
    robot = load_model(args.robot)
    if not isinstance(robot, CableRobot):
        raise UsageError(f"--robot: {args.robot!r} is not a cable robot")
    method = args.method or robot.allocation_methods[0]
    if method not in robot.allocation_methods:
        raise UsageError(f"--method: {method!r} is not a method of {robot.name} "
                         f"(choose from {', '.join(robot.allocation_methods)})")
    try:
        trajectory = robot.reference_trajectory(args.duration)
    except ValueError as err:
        raise UsageError(f"--robot: {err}") from None
    n_samples = int(round(trajectory.duration * args.rate)) + 1
    signals = [tensions_signal(port, names) for port, names in (("generalised_force", robot.dof_names),
                                                                  ("cable_tension", robot.cable_names))]
    header = ["time", *(c for signal in signals for c in signal["columns"])]
    force_units = robot.force_unit.split(",")
    units = {"time": "s", **{c: force_units[min(k, len(force_units) - 1)] for k, c in enumerate(signals[0]["columns"])},
             **{c: "N" for c in signals[1]["columns"]}}
    infeasible: list[dict] = []
    min_tension, max_tension = np.inf, -np.inf
    start = time.perf_counter()
    out_dir: Path = args.out
    with CsvStream(out_dir / "tensions.csv", header) as csv_out:
        for i in tqdm(range(n_samples), desc=f"{robot.name} inverse dynamics", unit="sample", delay=2.0):
            t = i / args.rate
            q, qd, qdd = trajectory.evaluate(t)
            result = robot.required_tensions(q, qd, qdd, payload=args.payload, method=method)
            if not result.ok:
                infeasible.append({"time": t, "failed_joint": result.failed_joint, "needed_range": result.needed_range})
            min_tension = min(min_tension, result.tension.min())
            max_tension = max(max_tension, result.tension.max())
            csv_out.write_row([t, *result.torque, *result.tension])
    wall = time.perf_counter() - start
    low, high = robot.tension_bounds()
    metadata = {
        "tool": NAME,
        "package_version": __version__,
        "robot": robot.name,
        "robot_file": str(robot.source),
        "method": method,
        "payload_kg": args.payload,
        "duration_s": trajectory.duration,
        "rate_hz": args.rate,
        "samples": n_samples,
        "units": units,
        # the columns of each quantity and the name of each element (as run.json's signals)
        "signals": signals,
        # one number each (the figure's lines); bounds per cable: the lowest t_min, the highest
        # t_max, and each cable's below
        "t_min_N": float(low.min()),
        "t_max_N": float(high.max()),
        "min_tension_N": float(min_tension),
        "max_tension_N": float(max_tension),
        "status": "complete" if not infeasible else "complete_with_infeasible_samples",
        "infeasible_samples": len(infeasible),
        "first_infeasible": infeasible[:20],
        "wall_time_s": wall,
        "microseconds_per_sample": 1e6 * wall / n_samples,
        # the provenance keys of run.json: command line, host, toolchain, the robot file's hashes
        **robot_provenance(robot.source, getattr(args, "argv", None) or sys.argv, NAME),
    }
    if not (np.all(low == low[0]) and np.all(high == high[0])):
        metadata["t_min_per_cable_N"], metadata["t_max_per_cable_N"] = low.tolist(), high.tolist()
    (out_dir / "tensions.json").write_text(strict_json(metadata) + "\n")
    from cdrm_cosim.reporting.figures import plot_inverse_dynamics

    figure = plot_inverse_dynamics(out_dir)
    print(f"wrote {out_dir / 'tensions.csv'} ({n_samples} samples, tensions {min_tension:.2f}..{max_tension:.2f} N, "
          f"{len(infeasible)} infeasible, {wall:.2f} s); figure {figure}")
    return 0
