"""What a workspace analysis writes (``docs/workspace.md``): ``workspace.csv`` (pose, each
criterion's verdict and margin), ``workspace.json`` (per criterion the volume or area, the
fraction of the box, the bounding box; the settings; units; provenance like run.json's),
figures, and for ``--path`` the run's path with its margins (``path.csv``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from cdrm_cosim.running.results import strict_json
from cdrm_cosim.workspaces.analysis import COLUMNS

#: each criterion's verdict column and the margin shown as colour
VERDICTS = {criterion: tuple(columns)[:2] for criterion, columns in COLUMNS.items()}


def units(robot, table: pd.DataFrame) -> dict[str, str]:
    """The unit of every column of the table."""
    pose_units = robot.position_unit.split(",")
    pose_units = pose_units * robot.n_dof if len(pose_units) == 1 else pose_units
    found = dict(zip(robot.dof_names, pose_units))
    for columns in COLUMNS.values():
        found.update({name: robot.force_unit if unit == "force_unit" else unit or "bool"
                      for name, unit in columns.items() if name in table.columns})
    found.update({name: robot.force_unit for name in part_columns(table)})
    return found


def part_columns(table: pd.DataFrame) -> list[str]:
    """The ``part_margin[k]`` columns: the static margin of each part of an allocation that
    solves parts in turn (the CDRM's universal joints)."""
    return [name for name in table.columns if name.startswith("part_margin[")]


def summary(robot, table: pd.DataFrame, grid, settings: dict, dispatch: dict, argv: list[str] | None) -> dict:
    """workspace.json: per criterion the poses passing, and for a grid the grid points passing
    at every orientation, their volume (cell × count), fraction and bounding box."""
    from cdrm_cosim.running.runner import robot_provenance

    criteria = {}
    for criterion, (verdict, margin) in VERDICTS.items():
        if verdict not in table.columns:
            continue
        entry = {"poses_passing": int(table[verdict].sum()), "poses": len(table),
                 "margin_min": float(table[margin].min()), "margin_max": float(table[margin].max())}
        if grid is not None:
            passing = table.groupby("grid_point")[verdict].all()
            names = list(grid.ranges)
            inside = table[table["grid_point"].isin(passing.index[passing])].drop_duplicates("grid_point")
            entry.update({"grid_points_passing": int(passing.sum()), "fraction_of_box": float(passing.mean()),
                          "volume": float(passing.sum()) * grid.cell(),
                          "volume_unit": "*".join(units(robot, table)[n] for n in names),
                          "bounding_box": {n: [float(inside[n].min()), float(inside[n].max())] if len(inside) else None
                                           for n in names}})
        if criterion == "static" and part_columns(table):
            # each part of the allocation: the poses where it holds its rows (margin ≥ 0)
            entry["parts"] = {name: {"poses_passing": int((table[name] >= 0.0).sum()),
                                     "margin_min": float(table[name].min()), "margin_max": float(table[name].max())}
                              for name in part_columns(table)}
        criteria[criterion] = entry
    return {"robot": robot.name, "robot_file": str(robot.source), "criteria": criteria, "settings": settings,
            "units": units(robot, table), "dispatch": dispatch, **robot_provenance(robot.source, argv, "workspace")}


def write(out_dir: Path, robot, table: pd.DataFrame, info: dict) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    table.to_csv(out_dir / "workspace.csv", index=False, float_format="%.17g")
    (out_dir / "workspace.json").write_text(strict_json(info) + "\n")


def figures(out_dir: Path, robot, table: pd.DataFrame, grid, path: pd.DataFrame | None = None,
            threshold: float = 0.0) -> list[Path]:
    """One PNG per criterion, ``OUT/workspace_CRITERION.png`` (:func:`criterion_figure`)."""
    import matplotlib.pyplot as plt

    written = []
    for criterion, (_verdict, margin) in VERDICTS.items():
        if margin not in table.columns:
            continue
        fig = criterion_figure(robot, table, grid, criterion, path, threshold)
        target = out_dir / f"workspace_{criterion}.png"
        fig.savefig(target, dpi=110)
        plt.close(fig)
        written.append(target)
    return written


def criterion_figure(robot, table: pd.DataFrame, grid, criterion: str, path: pd.DataFrame | None = None,
                     threshold: float = 0.0):
    """A criterion's figure: a 2-D map (two ranged coordinates; the robot's cables at the
    middle of the box drawn where its model gives them, the path overlaid), slices of the third
    coordinate and a 3-D view of the grid points inside for three, a line for one; the margin
    (lowest over the orientations) as colour and the boundary (margin 0) as a black line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cdrm_cosim.loading.signal_names import pretty_name
    from cdrm_cosim.reporting.figures import pretty_units

    column_units = units(robot, table)
    label = lambda name: f"{pretty_name(name)} [{pretty_units(column_units[name])}]"  # noqa: E731
    names = list(grid.ranges)
    axes_values = grid.axes()
    margin = VERDICTS[criterion][1]
    lowest = table.groupby("grid_point")[margin].min().to_numpy()
    shape = tuple(len(axes_values[n]) for n in names)
    field = lowest.reshape(shape)
    finite = field[np.isfinite(field)]
    limit = float(np.abs(finite).max()) if finite.size else 1.0
    slices = [None] if len(names) <= 2 else list(np.unique(np.linspace(0, shape[2] - 1, 3).round().astype(int)))
    count = len(slices) + (len(names) == 3)  # three coordinates: their slices and a 3-D view
    fig = plt.figure(figsize=(5.2 * count, 4.4))
    panels = [fig.add_subplot(1, count, k + 1) for k in range(len(slices))]
    if len(names) == 3:
        _draw_volume(fig, fig.add_subplot(1, count, count, projection="3d"), robot, grid, field, names, label,
                     margin, limit)
    for panel, index in zip(panels, slices):
        if len(names) == 1:
            panel.plot(axes_values[names[0]], field)
            panel.axhline(0.0, color="k", lw=0.8)
            panel.set_xlabel(label(names[0]))
            panel.set_ylabel(label(margin))
            continue
        values = field if index is None else field[:, :, index]
        x, y = axes_values[names[0]], axes_values[names[1]]
        image = panel.pcolormesh(x, y, np.clip(values, -limit, limit).T, cmap="RdYlGn", vmin=-limit, vmax=limit,
                                 shading="nearest")
        if np.nanmin(values) < 0 < np.nanmax(values) and min(values.shape) > 1:
            panel.contour(x, y, values.T, levels=[0.0], colors="k", linewidths=1.0)
        fig.colorbar(image, ax=panel, label=label(margin))
        _draw_robot(panel, robot, grid, names)
        if path is not None and index is None:
            panel.plot(path[names[0]], path[names[1]], color="b", lw=1.2, label="run path")
            low = path[path[margin] < threshold]
            if len(low):
                panel.scatter(low[names[0]], low[names[1]], color="m", s=8, zorder=5,
                              label=f"{margin} < {threshold:g}")
            panel.legend(loc="best", fontsize=7)
        title = criterion if index is None else (f"{criterion}, {pretty_name(names[2])} = "
                                                 f"{axes_values[names[2]][index]:.4g}")
        panel.set(title=title, xlabel=label(names[0]), ylabel=label(names[1]))
        panel.set_aspect("equal", adjustable="box")
    fig.suptitle(f"{robot.name}: {criterion} (lowest margin over {grid.orientation_count} orientation(s))", fontsize=9)
    fig.tight_layout()
    return fig


#: the most grid points a 3-D view draws (every k-th inside one beyond)
VOLUME_POINTS = 20_000


def _draw_volume(fig, panel, robot, grid, field: np.ndarray, names: list[str], label, margin: str,
                 limit: float) -> None:
    """The grid points inside the workspace (margin ≥ 0, lowest over the orientations) in 3-D,
    coloured by their margin, in the box's outline; the cable exits where the coordinates are
    the world position."""
    axes_values = grid.axes()
    inside = np.argwhere(np.isfinite(field) & (field >= 0.0))
    shown = inside[::max(1, -(-len(inside) // VOLUME_POINTS))]
    coordinates = [axes_values[name][shown[:, k]] for k, name in enumerate(names)]
    points = panel.scatter(*coordinates, c=np.clip(field[tuple(shown.T)], -limit, limit), cmap="RdYlGn", vmin=-limit,
                           vmax=limit, s=3, depthshade=False)
    corners = np.array([[axes_values[n][[0, -1]][(corner >> k) & 1] for k, n in enumerate(names)] for corner in range(8)])
    for a in range(8):
        for k in range(3):
            if not (a >> k) & 1:
                panel.plot(*corners[[a, a | (1 << k)]].T, color="0.6", lw=0.6)
    if names == ["x", "y", "z"]:
        try:
            exits = robot.cable_segments(grid.poses(robot)[0].mean(axis=0)[None, :])[0][0]
        except NotImplementedError:
            exits = None
        if exits is not None:
            panel.scatter(*exits.T, marker="s", color="k", s=14, depthshade=False, label="exits / winches")
            panel.legend(loc="upper left", fontsize=7)
    fig.colorbar(points, ax=panel, label=label(margin), shrink=0.7, pad=0.15)
    panel.set(title=f"inside: {len(inside)} of {field.size} grid points", xlabel=label(names[0]),
              ylabel=label(names[1]), zlabel=label(names[2]))


def _draw_robot(panel, robot, grid, names) -> None:
    """The cables at the middle of the box (their exits marked) where the model gives spans
    and the map's axes are world x and y."""
    if names[:2] not in (["x", "y"], ["x_G", "y_G"]):
        return
    try:
        centre = grid.poses(robot)[0].mean(axis=0)
        starts, ends = robot.cable_segments(centre[None, :])
    except NotImplementedError:
        return
    for start, end in zip(starts[0], ends[0]):
        panel.plot([start[0], end[0]], [start[1], end[1]], color="0.3", lw=0.8)
    panel.scatter(starts[0][:, 0], starts[0][:, 1], marker="s", color="k", s=18, zorder=4, label="exits / winches")
