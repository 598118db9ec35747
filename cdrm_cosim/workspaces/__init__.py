"""Workspace analysis of any cable robot (``docs/workspace.md``): wrench closure, wrench
feasibility with the capacity margin, the static workspace and cable interference, over a
grid of poses or a pose list, in this process or on Dask.

    import cdrm_cosim
    table = cdrm_cosim.workspace("kntu", ranges={"x_G": (-0.3, 0.3, 61), "y_G": (-0.3, 0.3, 61)},
                                 orientations={"phi_G": [-0.35, 0.0, 0.35]}, criterion="wrench-closure")
    table.wrench_closure.mean()     # one row per pose: coordinates, verdicts, margins
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np

from cdrm_cosim.cable.bounds import reported
from cdrm_cosim.running.dask_cluster import check_cluster_arguments
from cdrm_cosim.errors import bad_argument
from cdrm_cosim.workspaces.analysis import CLEARANCE, CRITERIA, WrenchSet, criteria_of
from cdrm_cosim.workspaces.poses import PoseGrid

__all__ = ["workspace", "analyse_robot", "path_of_run", "CRITERIA", "WrenchSet", "PoseGrid"]


def _criteria_for(robot, names) -> tuple[str, ...]:
    """The criteria asked, ``all`` without interference for a robot whose model gives no
    free cable spans (asking for it by name is a UsageError)."""
    from cdrm_cosim.cable.protocol import CableRobot

    criteria = criteria_of(names)
    spans = type(robot).cable_segments is not CableRobot.cable_segments
    if not spans and "interference" in criteria:
        if "all" not in ([names] if isinstance(names, str) else list(names)):
            raise bad_argument("criterion", f"interference: robot {robot.name!r} gives no free cable spans")
        criteria = tuple(c for c in criteria if c != "interference")
    return criteria


def analyse_robot(robot_name: str, criterion="all", grid: PoseGrid | None = None, poses: np.ndarray | None = None,
                  wrench_set: WrenchSet = WrenchSet(), clearance: float = CLEARANCE, workers: int | None = None,
                  scheduler: str | None = None, progress: Callable[[int, int], None] | None = None,
                  argv: list[str] | None = None):
    """(table, summary): every pose's coordinates (and grid point) and every asked criterion's
    columns, and workspace.json's content."""
    import pandas as pd

    from cdrm_cosim.family import load_model
    from cdrm_cosim.workspaces.engine import analyse
    from cdrm_cosim.workspaces.outputs import summary

    check_cluster_arguments(workers, scheduler)
    robot = load_model(str(robot_name))
    criteria = _criteria_for(robot, criterion)
    negative = [name for name, value in (("clearance", clearance), ("force", wrench_set.force),
                                         ("moment", wrench_set.moment), ("payload", wrench_set.payload)) if value < 0]
    if negative:
        raise bad_argument(negative, "must be >= 0")
    if (grid is None) == (poses is None):
        raise bad_argument(("ranges", "poses"), "give a box or a pose list, one of them")
    if grid is not None:
        grid.check(robot)
        poses, points = grid.poses(robot)
    poses = np.ascontiguousarray(poses, dtype=float).reshape(-1, robot.n_dof)
    columns, dispatch = analyse(str(robot.source), poses, criteria, wrench_set, clearance, workers, scheduler, progress)
    table = pd.DataFrame(poses, columns=robot.dof_names)
    if grid is not None:
        table.insert(0, "grid_point", points)
    for name, values in columns.items():
        table[name] = values
    settings = {"criteria": list(criteria), "tension": [reported(robot.t_min), reported(robot.t_max)],
                "wrench_set": {"force_half_width_N": wrench_set.force, "moment_half_width_Nm": wrench_set.moment,
                               "payload_kg": wrench_set.payload, "centre": "gravity G(q)"},
                "clearance_m": clearance,
                "grid": None if grid is None else {"ranges": {k: list(v) for k, v in grid.ranges.items()},
                                                   "fixed": grid.fixed, "orientations": grid.orientations}}
    return table, summary(robot, table, grid, settings, dispatch, argv)


def workspace(robot: str, criterion: str | list[str] = "all", ranges: dict[str, tuple[float, float, int]] | None = None,
              at: dict[str, float] | None = None, orientations: dict[str, list[float]] | None = None,
              poses: np.ndarray | None = None, force: float = 0.0, moment: float = 0.0, payload: float = 0.0,
              clearance: float = CLEARANCE, workers: int | None = None, scheduler: str | None = None,
              out: str | Path | None = None, figures: bool = False) -> Any:
    """The workspace of ``robot`` (a shipped name or a robot file) as a DataFrame (one row per
    pose: coordinates, each criterion's verdict and margin); with ``out`` also
    workspace.csv, workspace.json and (``figures``) the maps. Bad input raises
    :class:`~cdrm_cosim.errors.UsageError`."""
    grid = PoseGrid(dict(ranges), dict(at or {}), dict(orientations or {})) if ranges else None
    table, info = analyse_robot(robot, criterion, grid, poses, WrenchSet(force, moment, payload), clearance, workers,
                                scheduler)
    if out is not None:
        from cdrm_cosim.family import load_model
        from cdrm_cosim.workspaces import outputs

        model = load_model(str(robot))
        outputs.write(Path(out), model, table, info)
        if figures and grid is not None:
            outputs.figures(Path(out), model, table, grid)
    return table


def path_of_run(run_dir: Path, robot, signal: str | None = None, samples: int = 2000):
    """(time, poses, signal) of a run's recorded path: the columns ``SIGNAL[1..n_dof]`` of its
    results.csv (default: the first signal with n_dof elements that a plant records), at most
    ``samples`` rows evenly spaced."""
    import pandas as pd

    try:
        table = pd.read_csv(Path(run_dir) / "results.csv")
    except (OSError, ValueError) as err:
        raise bad_argument("path", f"{run_dir}: {str(err).splitlines()[0]}") from None
    names = [c[: -len("[1]")] for c in table.columns if c.endswith("[1]")]
    found = [n for n in names if f"{n}[{robot.n_dof}]" in table.columns and f"{n}[{robot.n_dof + 1}]" not in table.columns]
    chosen = signal or next((n for n in found if n.split(".", 1)[1] in ("position", "q", "x", "y")), None)
    if chosen is None or chosen not in found:
        raise bad_argument("path", f"{run_dir}: no recorded signal {signal or 'of the pose'} with {robot.n_dof} "
                                   f"elements (the pose signal is one of {', '.join(found) or 'none'})")
    every = max(1, len(table) // samples)
    rows = table.iloc[::every]
    return (rows["time"].to_numpy(), rows[[f"{chosen}[{k}]" for k in range(1, robot.n_dof + 1)]].to_numpy(float),
            chosen)

