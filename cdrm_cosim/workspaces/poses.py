"""The poses a workspace analysis visits (``docs/workspace.md``): a grid over some of the
robot's coordinates (a box and a resolution), the others fixed (at the robot's home pose
unless given), times a set of orientations (the total-orientation workspace: a grid point
belongs to it when every orientation of the set passes); or a pose list from a CSV file."""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import product
from pathlib import Path

import numpy as np

from cdrm_cosim.errors import UsageError, bad_argument

#: the most poses one analysis holds (each pose's structure matrix and columns in memory)
MAX_POSES = 20_000_000


@dataclass
class PoseGrid:
    """``ranges``: coordinate → (low, high, points); ``fixed``: coordinate → value;
    ``orientations``: coordinate → the set's values (their Cartesian product is the set)."""

    ranges: dict[str, tuple[float, float, int]]
    fixed: dict[str, float] = field(default_factory=dict)
    orientations: dict[str, list[float]] = field(default_factory=dict)

    def check(self, robot, max_poses: int = MAX_POSES) -> None:
        """A UsageError (one line) for a coordinate the robot lacks, an empty box, a zero
        resolution or more than ``max_poses`` poses."""
        names = list(self.ranges) + list(self.fixed) + list(self.orientations)
        for name in names:
            if name not in robot.dof_names:
                raise bad_argument(("ranges", "at", "orientations"), f"{robot.name} has no coordinate {name!r} "
                                 f"(its coordinates: {', '.join(robot.dof_names)})")
        if len(set(names)) != len(names):
            raise bad_argument(("ranges", "at", "orientations"), "a coordinate is given twice")
        if not self.ranges:
            raise bad_argument("ranges", "give at least one coordinate's box (low, high, points)")
        for name, (low, high, points) in self.ranges.items():
            if not (np.isfinite(low) and np.isfinite(high)) or not high > low:
                raise bad_argument("ranges", f"{name}: an empty box ({low!r} to {high!r})")
            if points < 1:
                raise bad_argument("ranges", f"{name}: resolution must be >= 1 point, got {points}")
        if any(not values for values in self.orientations.values()):
            raise bad_argument("orientations", "an empty set of values")
        count = self.count
        if count > max_poses:
            raise UsageError(f"{count} poses ({self.positions} grid points x {self.orientation_count} orientations) "
                             f"exceed the memory limit of {max_poses}: coarsen the grid or the orientation set")

    @property
    def positions(self) -> int:
        return int(np.prod([points for _l, _h, points in self.ranges.values()], dtype=float))

    @property
    def orientation_count(self) -> int:
        return int(np.prod([len(v) for v in self.orientations.values()], dtype=float))

    @property
    def count(self) -> int:
        return self.positions * self.orientation_count

    def axes(self) -> dict[str, np.ndarray]:
        return {name: np.linspace(low, high, points) for name, (low, high, points) in self.ranges.items()}

    def cell(self) -> float:
        """The volume (area, length) one grid point stands for, in the ranges' units."""
        return float(np.prod([(high - low) / max(points - 1, 1) for low, high, points in self.ranges.values()]))

    def poses(self, robot) -> tuple[np.ndarray, np.ndarray]:
        """(poses P × n_dof, the grid point index of each pose): grid points outer, orientations inner."""
        base = np.array(robot.home_pose, dtype=float)
        for name, value in self.fixed.items():
            base[robot.dof_names.index(name)] = value
        grid = np.array(list(product(*self.axes().values())), dtype=float).reshape(self.positions, len(self.ranges))
        turns = np.array(list(product(*self.orientations.values())), dtype=float).reshape(self.orientation_count,
                                                                                           len(self.orientations))
        poses = np.repeat(base[None, :], len(grid) * len(turns), axis=0)
        for k, name in enumerate(self.ranges):
            poses[:, robot.dof_names.index(name)] = np.repeat(grid[:, k], len(turns))
        for k, name in enumerate(self.orientations):
            poses[:, robot.dof_names.index(name)] = np.tile(turns[:, k], len(grid))
        return poses, np.repeat(np.arange(len(grid)), len(turns))


def parse_range(text: str) -> tuple[str, tuple[float, float, int]]:
    """``NAME=LOW:HIGH:POINTS``."""
    name, _, spec = text.partition("=")
    parts = spec.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        return name.strip(), (float(parts[0]), float(parts[1]), int(parts[2]))
    except ValueError:
        raise bad_argument("ranges", f"expected NAME=LOW:HIGH:POINTS, got {text!r}") from None


def parse_values(text: str, option: str) -> tuple[str, list[float]]:
    """``NAME=V1,V2,...``."""
    name, _, spec = text.partition("=")
    try:
        return name.strip(), [float(v) for v in spec.split(",") if v.strip()]
    except ValueError:
        raise bad_argument(option, f"expected NAME=VALUE[,VALUE...], got {text!r}") from None


def poses_from_csv(path: Path, robot) -> np.ndarray:
    """A pose list: a CSV with a header naming the robot's coordinates (every one)."""
    import pandas as pd

    try:
        table = pd.read_csv(path)
    except (OSError, ValueError) as err:
        raise bad_argument("poses", f"{path}: {str(err).splitlines()[0]}") from None
    missing = [n for n in robot.dof_names if n not in table.columns]
    if missing:
        raise bad_argument("poses", f"{path}: no column {', '.join(missing)} (the header names {', '.join(robot.dof_names)})")
    if table.empty:
        raise bad_argument("poses", f"{path}: no poses")
    poses = table[robot.dof_names].to_numpy(dtype=float)
    if not np.all(np.isfinite(poses)):
        raise bad_argument("poses", f"{path}: a pose is not finite")
    if len(poses) > MAX_POSES:
        raise bad_argument("poses", f"{path}: {len(poses)} poses exceed the memory limit of {MAX_POSES}")
    return poses
