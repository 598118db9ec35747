"""Sketch a robot at a pose into a PNG: its family's ``draw``. The pose is the robot's
generalised position (for the CDRM its joint angles in rad, u1 pitch, u1 yaw, …), one value
(for every coordinate) or n_dof values; by default the robot's home pose (all zeros, or the
robot file's ``[home]``, as the LCDR's platform position). The cables are coloured by the
tensions that hold the robot at rest at that pose (its inverse dynamics at zero velocity through
its default allocation), with a colour bar in N."""

from __future__ import annotations

import argparse
import io
from pathlib import Path

import numpy as np

from cdrm_cosim.errors import UsageError
from cdrm_cosim.family import family_of, load_model
from cdrm_cosim.running.results import write_atomic
from plant_models.robot_files import load_robot_file

NAME = "draw"
HELP = "sketch a robot at a pose (PNG)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("robot", help="robot name or robot-file path (cdrm-cosim list robots)")
    parser.add_argument("--pose", help="comma-separated generalised position, 1 or n_dof values "
                                       "(default: the robot's home, all zeros unless its robot file gives one)")
    parser.add_argument("--out", type=Path, help="the PNG file (default ROBOT.png)")


def run(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    robot_file = load_robot_file(args.robot)
    model = load_model(args.robot)
    if args.pose is None:
        values = model.home_pose
    else:
        try:
            values = np.array([float(v) for v in args.pose.split(",")])
        except ValueError:
            raise UsageError(f"--pose: expected comma-separated numbers, got {args.pose!r}") from None
    if values.size not in (1, model.n_dof):
        raise UsageError(f"--pose: {robot_file.name} needs 1 or {model.n_dof} values, got {values.size}")
    pose = np.broadcast_to(values, (model.n_dof,)).copy()
    figure, _tensions = draw_figure(args.robot, pose)
    out = args.out or Path(f"{robot_file.name}.png")
    if not out.suffix and not out.exists():  # as matplotlib names a file given without extension
        out = out.with_name(out.name + ".png")
    encoded = io.BytesIO()  # encoded in memory, then written whole; a failed write (a full disk) is reported
    figure.savefig(encoded, dpi=120, bbox_inches="tight", format=Path(out).suffix[1:].lower() or "png")
    try:
        write_atomic(out, encoded.getvalue())
    except OSError as err:
        raise UsageError(f"--out: cannot write {out}: {err.strerror or err}") from None
    plt.close(figure)
    print(out)
    return 0


def draw_figure(robot: str, pose: np.ndarray):
    """The family's sketch of ``robot`` at ``pose``, its cables coloured by the tensions that
    hold it at rest there (inverse dynamics at zero velocity and acceleration through the
    robot's default allocation), with a colour bar in N; returns the figure and those
    tensions (None for a family whose sketch takes no tensions, drawn plain)."""
    import inspect

    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    from cdrm_cosim.reporting.animation import TENSION_CMAP

    robot_file = load_robot_file(robot)
    model = load_model(robot)
    draw = family_of(robot_file.family).draw
    pose = np.asarray(pose, dtype=float)
    try:
        takes = {"tensions", "style"} <= set(inspect.signature(draw).parameters)
    except (TypeError, ValueError):
        takes = False
    tensions = None
    if takes and getattr(model, "n_cables", 0):
        zero = np.zeros(model.n_dof)
        result = model.required_tensions(pose, zero, zero)
        tensions = np.asarray(result.tension, dtype=float)
        feasible = bool(getattr(result, "ok", True))
    if tensions is None or not np.isfinite(tensions).any():
        ax = draw(model, pose)
        return ax.figure, None
    finite = tensions[np.isfinite(tensions)]
    low, high = float(finite.min()), float(finite.max())
    norm = Normalize(low, high) if high > low else Normalize(low - 1.0, high + 1.0)
    ax = draw(model, pose, tensions=tensions, style={"cmap": TENSION_CMAP, "norm": norm})
    bar = ax.figure.colorbar(ScalarMappable(norm=norm, cmap=TENSION_CMAP), ax=ax, shrink=0.7,
                             pad=0.12 if ax.name == "3d" else 0.04)
    bar.set_label("cable tension at rest [N]" + ("" if feasible else " (no feasible allocation: least violating)"),
                  fontsize=8)
    return ax.figure, tensions
