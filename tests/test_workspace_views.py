"""The workspace figure of three ranged coordinates: its slices and a 3-D view of the grid
points inside, checked from the drawn figure's artists against the table it is drawn from."""

import numpy as np

from cdrm_cosim.family import load_model
from cdrm_cosim.workspaces import analyse_robot
from cdrm_cosim.workspaces.analysis import WrenchSet
from cdrm_cosim.workspaces.outputs import VERDICTS, criterion_figure
from cdrm_cosim.workspaces.poses import PoseGrid


def test_the_3d_view_draws_every_grid_point_inside_and_only_those():
    robot = load_model("lcdr")
    grid = PoseGrid({"x": (-0.3, 0.3, 9), "y": (-0.3, 0.3, 9), "z": (-0.7, -0.1, 7)})
    table, _summary = analyse_robot("lcdr", "wrench-feasible", grid, wrench_set=WrenchSet(10.0, 0.0))
    margin = VERDICTS["wrench-feasible"][1]
    inside = table[table[margin] >= 0.0][["x", "y", "z"]].to_numpy()
    assert 0 < len(inside) < len(table)  # the box crosses the workspace's boundary
    fig = criterion_figure(robot, table, grid, "wrench-feasible")
    flat = [ax for ax in fig.axes if ax.name != "3d" and ax.get_label() != "<colorbar>"]
    view = next(ax for ax in fig.axes if ax.name == "3d")
    assert len(flat) == 3 and all(ax.collections for ax in flat)  # three slices, each with its map
    points = view.collections[0]
    drawn = np.column_stack([np.asarray(c, dtype=float) for c in points._offsets3d])
    assert sorted(map(tuple, drawn.round(12))) == sorted(map(tuple, inside.round(12)))
    exits = view.collections[1]._offsets3d  # the winches, where the robot's cables leave the frame
    starts, _ends = robot.cable_segments(grid.poses(robot)[0].mean(axis=0)[None, :])
    assert np.allclose(np.column_stack([np.asarray(c, dtype=float) for c in exits]), starts[0])
    assert len(view.lines) == 12  # the box's outline
    assert f"inside: {len(inside)} of {len(table)}" in view.get_title()
