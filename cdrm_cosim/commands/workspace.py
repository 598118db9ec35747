"""The workspace of a robot (``docs/workspace.md``): at every pose of a box (or of a pose list)
wrench closure, wrench feasibility over a box of wrenches about the gravity force with the
capacity margin, the static workspace (gravity alone; with the robot's default allocation's
verdict) and cable-cable interference, vectorised, here or on Dask; OUT/workspace.csv,
OUT/workspace.json, OUT/workspace_CRITERION.png; with ``--path RUN_DIR`` the run's path and
its margins (OUT/path.csv). Exit code 0, or 2 on bad input (one line)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cdrm_cosim.errors import bad_argument
from cdrm_cosim.workspaces.analysis import CLEARANCE

NAME = "workspace"
HELP = "workspace of a robot: wrench closure, wrench-feasible with capacity margin, static, interference"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("robot", metavar="ROBOT", help="robot name or robot file")
    parser.add_argument("--criterion", action="append", metavar="NAME",
                        help="wrench-closure | wrench-feasible | static | interference | all (repeatable; default all)")
    parser.add_argument("--range", dest="ranges", action="append", default=[], metavar="NAME=LOW:HIGH:POINTS",
                        help="a coordinate's box and resolution (repeatable), robot units")
    parser.add_argument("--at", action="append", default=[], metavar="NAME=VALUE",
                        help="fix a coordinate not ranged (default: the robot's home pose)")
    parser.add_argument("--orientation", dest="orientations", action="append", default=[], metavar="NAME=V1,V2,...",
                        help="a set of values of a coordinate: a grid point passes when every combination does")
    parser.add_argument("--poses", type=Path, metavar="CSV", help="a pose list (header: the robot's coordinates) instead of a box")
    parser.add_argument("--force", type=float, default=0.0, metavar="N", help="wrench set: ± N on every force row (default 0)")
    parser.add_argument("--moment", type=float, default=0.0, metavar="NM", help="wrench set: ± N·m on every moment/torque row")
    parser.add_argument("--payload", type=float, default=0.0, metavar="KG", help="payload in the gravity force (kg)")
    parser.add_argument("--clearance", type=float, default=CLEARANCE, metavar="M",
                        help=f"interference: least cable-cable distance (m, default {CLEARANCE:g})")
    parser.add_argument("--workers", type=int, help="local Dask cluster of N worker processes")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    parser.add_argument("--out", type=Path, help="output directory (default workspaces/<robot name>)")
    parser.add_argument("--path", type=Path, metavar="RUN_DIR", help="overlay this run's recorded path and its margins")
    parser.add_argument("--path-signal", metavar="SIGNAL", help="the run's pose signal (default: the plant's position)")
    parser.add_argument("--threshold", type=float, default=0.0, help="mark the path where its margin is below this")
    parser.add_argument("--no-figures", action="store_true", help="no figures")


def run(args: argparse.Namespace) -> int:
    from cdrm_cosim.running.dask_cluster import check_cluster_arguments
    from cdrm_cosim.family import load_model
    from cdrm_cosim.running.runner import _Progress
    from cdrm_cosim.workspaces import analyse_robot, path_of_run
    from cdrm_cosim.workspaces import outputs
    from cdrm_cosim.workspaces.analysis import WrenchSet, evaluate
    from cdrm_cosim.workspaces.poses import PoseGrid, parse_range, parse_values, poses_from_csv

    check_cluster_arguments(args.workers, args.scheduler)
    robot = load_model(args.robot)
    grid = poses = None
    if args.poses is not None:
        if args.ranges or args.orientations:
            raise bad_argument(("ranges", "poses"), "give a box or a pose list, one of them")
        poses = poses_from_csv(args.poses, robot)
    else:
        grid = PoseGrid(dict(parse_range(r) for r in args.ranges),
                        {name: values[0] for name, values in (parse_values(a, "at") for a in args.at)},
                        dict(parse_values(o, "orientations") for o in args.orientations))
    wrench_set = WrenchSet(args.force, args.moment, args.payload)
    bar = _Progress(total=len(poses) if poses is not None else grid.count, unit="pose", desc=robot.name,
                    delay=1.0, unit_scale=True)
    table, info = analyse_robot(args.robot, args.criterion or "all", grid, poses, wrench_set, args.clearance,
                                args.workers, args.scheduler, lambda done, total: bar.update(done), argv=sys.argv)
    bar.close()
    out = args.out or Path("workspaces") / robot.name
    path = None
    if args.path is not None:
        import pandas as pd

        times, path_poses, signal = path_of_run(args.path, robot, args.path_signal)
        columns = evaluate(robot, path_poses, tuple(info["settings"]["criteria"]), wrench_set, args.clearance)
        path = pd.DataFrame(path_poses, columns=robot.dof_names)
        path.insert(0, "time", times)
        for name, values in columns.items():
            path[name] = values
        info["path"] = {"run_dir": str(args.path), "signal": signal, "threshold": args.threshold, **{
            margin: {"min": float(path[margin].min()), "time_of_min": float(path["time"][path[margin].idxmin()]),
                     "times_below_threshold": _spans(path["time"].to_numpy(), path[margin].to_numpy() < args.threshold)}
            for _c, (_v, margin) in outputs.VERDICTS.items() if margin in path.columns}}
    outputs.write(out, robot, table, info)
    if path is not None:
        path.to_csv(out / "path.csv", index=False, float_format="%.17g")
    if not args.no_figures and grid is not None:
        outputs.figures(out, robot, table, grid, path, args.threshold)
    for criterion, entry in info["criteria"].items():
        share = f"{entry['fraction_of_box']:.1%} of the box" if "fraction_of_box" in entry else \
            f"{entry['poses_passing']}/{entry['poses']} poses"
        print(f"{criterion}: {share}, margin {entry['margin_min']:.4g} .. {entry['margin_max']:.4g}")
    for margin, entry in (info.get("path") or {}).items():
        if isinstance(entry, dict):
            print(f"path {margin}: min {entry['min']:.4g} at t = {entry['time_of_min']:.4g} s; "
                  f"below {args.threshold:g} during {entry['times_below_threshold'] or 'never'}")
    print(f"{len(table)} poses at {info['dispatch']['poses_per_s']:.4g} poses/s; {out / 'workspace.csv'}")
    return 0


def _spans(times, below) -> list[list[float]]:
    """The [start, end] time spans (s) where ``below`` holds."""
    spans, start = [], None
    for t, flag in zip(times, below):
        if flag and start is None:
            start = t
        elif not flag and start is not None:
            spans.append([float(start), float(t)])
            start = None
    if start is not None:
        spans.append([float(start), float(times[-1])])
    return spans
