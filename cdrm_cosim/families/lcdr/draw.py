"""A sketch of the LCDR at a position: the two base triangles, the nine cables and the
platform, in a 3-D view (``docs/families/lcdr.md``)."""

from __future__ import annotations

import numpy as np

from cdrm_cosim.families.lcdr.model import LcdrRobot


def draw(robot: LcdrRobot, pose: np.ndarray, ax=None, tensions=None, style=None):
    """Draw ``robot`` with its platform at X = ``pose`` (m) on a matplotlib 3-D axes (made if
    not given, or replaced by one at the same place if a 2-D axes is given) and return it.

    ``tensions`` (N, one per cable) colour the cables by ``style``'s ``cmap`` and ``norm``
    (see :func:`cdrm_cosim.reporting.animation.tension_colours`); ``style={"ghost": True}`` draws only
    the platform's outline, faint (a reference position beside the robot)."""
    import matplotlib.pyplot as plt

    if ax is None:
        ax = plt.figure(figsize=(5, 5)).add_subplot(projection="3d")
    elif ax.name != "3d":
        figure, spec = ax.figure, ax.get_subplotspec()
        ax.remove()
        ax = figure.add_subplot(spec, projection="3d")
    pose = np.asarray(pose, dtype=float)
    anchors, points = robot.anchors, pose + robot.attachments
    outline = points[np.argsort(np.arctan2(robot.attachments[:, 1], robot.attachments[:, 0]))]
    style = style or {}
    if style.get("ghost"):
        ax.plot(*np.vstack((outline, outline[:1])).T, color=style.get("color", "0.45"), alpha=style.get("alpha", 0.5),
                linewidth=1.5, linestyle="--", label="reference")
        return ax
    from cdrm_cosim.reporting.animation import tension_colours

    colours = tension_colours(tensions, robot.n_cables, style)
    for name, rows, colour in (("upper base", [0, 2, 4, 0], "0.5"), ("lower base", [6, 7, 8, 6], "0.7")):
        triangle = anchors[rows]
        ax.plot(triangle[:, 0], triangle[:, 1], triangle[:, 2], color=colour, linewidth=1, label=name)
    for i, (a, b) in enumerate(zip(anchors, points)):
        colour = f"C{i // 2}" if i < 6 else "C3"
        colour, width = (colour, 1) if colours is None else (colours[i], 2)
        ax.plot([a[0], b[0]], [a[1], b[1]], [a[2], b[2]], color=colour, linewidth=width,
                label=("upper pairs" if i == 0 else "lower cables" if i == 6 else None), gid=f"cable {i + 1}")
    ax.plot(*np.vstack((outline, outline[:1])).T, color="0.2", linewidth=1.5, label="platform")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_box_aspect((1, 1, 1.2))
    ax.set_title(f"{robot.name} at X = ({pose[0]:.3f}, {pose[1]:.3f}, {pose[2]:.3f}) m", fontsize=8)
    return ax
