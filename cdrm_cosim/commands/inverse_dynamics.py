"""Tensions along the robot's quintic reference motion (paper Fig. 9): inverse dynamics,
cable map with hole friction, and tension allocation at every sample.

Writes OUT/tensions.csv (time in s, required joint torques in N·m, cable tensions in N) and
OUT/tensions.json (units, robot, allocation status, infeasible samples, wall time).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cdrm_cosim import __version__
from cdrm_cosim.config import UsageError
from cdrm_cosim.models import cdrm
from cdrm_cosim.results import CsvStream

NAME = "inverse-dynamics"
HELP = "tensions along the quintic reference motion (paper Fig. 9)"


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robot", default="cdrm8", help="robot name or robot-file path (default cdrm8)")
    parser.add_argument("--duration", type=positive_float, help="motion duration in s (default: robot file)")
    parser.add_argument("--rate", type=positive_float, default=1000.0, help="samples per second (default 1000)")
    parser.add_argument("--payload", type=float, default=0.0, help="point mass at the tip in kg (default 0)")
    parser.add_argument("--method", choices=["recursive", "monolithic"], default="recursive",
                        help="allocation: the paper's Algorithm 1 (default) or one piqp QP")
    parser.add_argument("--out", type=Path, default=Path("runs/inverse-dynamics"), help="output directory")


def run(args: argparse.Namespace) -> int:
    if args.payload < 0:
        raise UsageError(f"--payload: must be >= 0 kg, got {args.payload}")
    robot = cdrm.load_robot(args.robot)
    trajectory = robot.reference_trajectory(args.duration)
    n_samples = int(round(trajectory.duration * args.rate)) + 1
    header = ["time", *robot.joint_names, *robot.cable_names]
    units = {"time": "s", **{n: "N*m" for n in robot.joint_names}, **{n: "N" for n in robot.cable_names}}
    infeasible: list[dict] = []
    min_tension, max_tension = np.inf, -np.inf
    start = time.perf_counter()
    out_dir: Path = args.out
    with CsvStream(out_dir / "tensions.csv", header) as csv_out:
        for i in tqdm(range(n_samples), desc=f"{robot.name} inverse dynamics", unit="sample", delay=2.0):
            t = i / args.rate
            q, qd, qdd = trajectory.evaluate(t)
            if args.method == "recursive":
                result = robot.required_tensions(q, qd, qdd, payload=args.payload)
            else:
                tau = robot.inverse_dynamics(q, qd, qdd, payload=args.payload)
                result = robot.allocate(q, tau, qd, method="monolithic")
            if not result.ok:
                infeasible.append({"time": t, "failed_joint": result.failed_joint, "needed_range": result.needed_range})
            min_tension = min(min_tension, result.tension.min())
            max_tension = max(max_tension, result.tension.max())
            csv_out.write_row([t, *result.torque, *result.tension])
    wall = time.perf_counter() - start
    metadata = {
        "command": NAME,
        "package_version": __version__,
        "robot": robot.name,
        "robot_file": str(robot.source),
        "method": args.method,
        "payload_kg": args.payload,
        "duration_s": trajectory.duration,
        "rate_hz": args.rate,
        "samples": n_samples,
        "units": units,
        "t_min_N": robot.t_min,
        "t_max_N": robot.t_max,
        "min_tension_N": float(min_tension),
        "max_tension_N": float(max_tension),
        "status": "complete" if not infeasible else "complete_with_infeasible_samples",
        "infeasible_samples": len(infeasible),
        "first_infeasible": infeasible[:20],
        "wall_time_s": wall,
        "microseconds_per_sample": 1e6 * wall / n_samples,
    }
    (out_dir / "tensions.json").write_text(json.dumps(metadata, indent=2) + "\n")
    print(f"wrote {out_dir / 'tensions.csv'} ({n_samples} samples, tensions {min_tension:.2f}..{max_tension:.2f} N, "
          f"{len(infeasible)} infeasible, {wall:.2f} s)")
    return 0
