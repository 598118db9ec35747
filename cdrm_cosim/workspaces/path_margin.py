"""The capacity margin along a run's recorded path (``docs/workspace.md``, section "Along a
run's path"): at every recorded pose of a loop's plant, the signed distance of the gravity
wrench G(q) to the boundary of the available wrench set {A(q) t : t_min ≤ t ≤ t_max} — the
``wrench-feasible`` margin of the workspace analysis with no extra wrench box. Its minimum
says how close the run came to a pose where the cables cannot hold the robot at rest within
their bounds (negative: it passed through one).

The minimum is searched in two passes (a CDRM pose costs about 1 ms): about
:data:`PATH_SAMPLES` recorded poses evenly spaced, then every recorded pose between the
coarse neighbours of its :data:`REFINED_MINIMA` smallest values; a dip narrower than the
coarse spacing elsewhere on the path can be missed."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from cdrm_cosim.workspaces.analysis import evaluate
from plant_models.datafiles import ConfigError

#: the coarse pass: about this many recorded poses, evenly spaced, per loop
PATH_SAMPLES = 200
#: the refined pass: every recorded pose around this many of the coarse pass's smallest margins
REFINED_MINIMA = 3


@dataclass(frozen=True)
class PathMargin:
    """The smallest capacity margin along one loop's path and where it was."""

    robot: str  # the robot file's name (or path) as the experiment gives it
    minimum: float  # the robot's force unit (N, or the norm over N and N·m rows)
    time_s: float  # s, the recorded time of the minimum
    unit: str  # "N", or e.g. "N, N·m" for a margin over force and moment rows


def plant_robot(metadata: dict, signal: str) -> str | None:
    """The robot (name, or a robot file's path made absolute from the experiment file) of the
    plant whose block records ``signal`` (``plant.pose``: the ``[plant]`` table; ``adaptive.q``:
    ``[plants.adaptive]``), from run.json's resolved experiment; None for another block."""
    block = signal.split(".", 1)[0]
    resolved = metadata.get("resolved_experiment") or {}
    plant = resolved.get("plant") if block == "plant" else (resolved.get("plants") or {}).get(block)
    robot = plant.get("robot") if isinstance(plant, dict) else None
    if not isinstance(robot, str):
        return None
    if robot.endswith(".toml") or "/" in robot:
        return str((Path(metadata.get("experiment_file") or ".").parent / robot).resolve())
    return robot


def path_margin(table: pd.DataFrame, metadata: dict, signal: str) -> PathMargin | None:
    """The minimum capacity margin over the rows of ``table`` (results.csv) of the pose
    ``signal`` (``SIGNAL[1..n_dof]`` columns), or None where the signal is not a robot plant's
    pose (no robot, another number of columns, no finite row, a robot file no longer there), or
    of a robot with fewer cables than wrench rows (it has no capacity margin: a suspended
    point mass such as stadium_camera4)."""
    from cdrm_cosim.family import load_model
    from cdrm_cosim.reporting.figures import pretty_units

    robot_name = plant_robot(metadata, signal)
    if robot_name is None:
        return None
    try:
        robot = load_model(robot_name)
    except ConfigError:
        return None
    if robot.n_cables < robot.n_wrench:
        return None
    columns = [f"{signal}[{k}]" for k in range(1, robot.n_dof + 1)]
    if not set(columns) <= set(table.columns) or f"{signal}[{robot.n_dof + 1}]" in table.columns:
        return None
    poses = table[columns].to_numpy(float)
    finite = np.flatnonzero(np.isfinite(poses).all(axis=1))
    if not finite.size:
        return None
    margin = np.full(len(poses), np.inf)

    def evaluate_rows(rows: np.ndarray) -> None:
        rows = rows[np.isinf(margin[rows])]
        if rows.size:
            margin[rows] = evaluate(robot, poses[rows], ("wrench-feasible",))["capacity_margin"]

    every = max(1, -(-finite.size // PATH_SAMPLES))
    coarse = finite[::every]
    evaluate_rows(coarse)
    for position in np.argsort(margin[coarse])[:REFINED_MINIMA]:  # every row between its coarse neighbours
        evaluate_rows(finite[max(0, position * every - every + 1):position * every + every])
    worst = int(np.argmin(margin))
    return PathMargin(robot_name, float(margin[worst]), float(table["time"].to_numpy()[worst]),
                      pretty_units(robot.force_unit))
