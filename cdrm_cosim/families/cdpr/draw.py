"""A sketch of a generic CDPR at a pose: exits, cables and platform, in 2-D for a planar
robot and in 3-D otherwise (``docs/families/cdpr.md``)."""

from __future__ import annotations

import numpy as np

from cdrm_cosim.families.cdpr.model import CdprRobot
from plant_models.families.cdpr.parameters import pulley_exit


def draw(robot: CdprRobot, pose: np.ndarray, ax=None, tensions=None, style=None):
    """Draw ``robot`` at ``pose`` (its q) on a matplotlib axes (made if not given; 3-D for a
    spatial or translational robot) and return it; a cable over a pulley is drawn over its
    wrap to the tangent point. ``tensions`` (N) colour the cables by
    ``style``'s ``cmap`` and ``norm``; ``style={"ghost": True}`` draws the platform only, faint."""
    import matplotlib.pyplot as plt

    planar = robot.motion == "planar"
    if ax is None:
        ax = plt.figure(figsize=(5, 5)).add_subplot(projection=None if planar else "3d")
    elif not planar and ax.name != "3d":
        figure, spec = ax.figure, ax.get_subplotspec()
        ax.remove()
        ax = figure.add_subplot(spec, projection="3d")
    dims = 2 if planar else 3
    position, rotation = robot.frame(pose)
    points = position + robot.attachments @ rotation.T
    style = style or {}
    if style.get("ghost"):
        ax.plot(*points[:, :dims].T, "o", color=style.get("color", "0.45"), alpha=style.get("alpha", 0.5),
                label="reference")
        return ax
    from cdrm_cosim.reporting.animation import tension_colours

    colours = tension_colours(tensions, robot.n_cables, style)
    ax.plot(*robot.exits[:, :dims].T, "s", color="0.2", markersize=4, label="exits")
    for i, (d, b) in enumerate(zip(robot.exits, points)):
        colour, width = (f"C{i % 10}", 1) if colours is None else (colours[i], 2)
        path = [d, b]
        if robot.radii[i] > 0.0:  # over the pulley's wrap to its tangent point, then straight
            *tangent, beta, straight = pulley_exit(d, robot.axes[i], robot.radii[i], b)
            if straight >= 0.0:
                e = b - d - ((b - d) @ robot.axes[i]) * robot.axes[i]
                e /= np.linalg.norm(e)
                arc = np.linspace(0.0, beta, 12)[:, None]
                path = list(d + robot.radii[i] * ((1 - np.cos(arc)) * e + np.sin(arc) * robot.axes[i])) + [b]
        ax.plot(*np.array(path)[:, :dims].T, color=colour, linewidth=width, gid=f"cable {i + 1}")
    ax.plot(*points[:, :dims].T, "o", color="0.2", markersize=3, label="attachments")
    ax.plot(*position[:dims], "k+", label="P")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if planar:
        ax.set_aspect("equal")
    else:
        ax.set_zlabel("z [m]")
    ax.set_title(f"{robot.name} at q = {np.array2string(np.asarray(pose, float), precision=3)}", fontsize=8)
    return ax
