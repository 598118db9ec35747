"""A sketch of the KNTU planar robot at a pose: the frame, the winches, the cables and the
end-effector with its attachment points (``docs/families/kntu.md``)."""

from __future__ import annotations

import numpy as np

from cdrm_cosim.families.kntu.model import KntuRobot


def draw(robot: KntuRobot, pose: np.ndarray, ax=None, tensions=None, style=None):
    """Draw ``robot`` at pose (x_G, y_G, φ_G) (m, m, rad) on a matplotlib axes (made if not
    given) and return the axes.

    ``tensions`` (N, one per cable) colour the cables by ``style``'s ``cmap`` and ``norm``
    (see :func:`cdrm_cosim.reporting.animation.tension_colours`); ``style={"ghost": True}`` draws only
    the end-effector's outline and centre, faint (a reference pose beside the robot)."""
    import matplotlib.pyplot as plt

    if ax is None:
        ax = plt.figure(figsize=(5, 5)).add_subplot()
    pose = np.asarray(pose, dtype=float)
    winches, attachments = robot.winch_positions(), robot.attachment_points(pose)
    around = np.argsort(np.mod(robot.attachment_angles, 2 * np.pi))  # the body's outline, counter-clockwise
    body = attachments[np.append(around, around[0])]
    style = style or {}
    if style.get("ghost"):
        colour, alpha = style.get("color", "0.45"), style.get("alpha", 0.5)
        ax.plot(body[:, 0], body[:, 1], color=colour, alpha=alpha, linewidth=1.2, linestyle="--", zorder=5,
                label="reference")
        ax.plot(*pose[:2], "+", color=colour, alpha=alpha, zorder=5)
        return ax
    from cdrm_cosim.reporting.animation import tension_colours

    colours = tension_colours(tensions, robot.n_cables, style)
    frame = winches[[0, 1, 3, 2, 0]]
    ax.plot(frame[:, 0], frame[:, 1], color="0.6", linewidth=1, label="frame")
    ax.scatter(winches[:, 0], winches[:, 1], color="0.2", marker="s", s=30, label="winches")
    for i, (a, b) in enumerate(zip(winches, attachments)):
        colour, width = (f"C{i}", 1) if colours is None else (colours[i], 2)
        ax.plot([a[0], b[0]], [a[1], b[1]], color=colour, linewidth=width, label=f"cable {i + 1}", gid=f"cable {i + 1}")
    ax.fill(body[:, 0], body[:, 1], color="0.8", edgecolor="0.2", label="end-effector")
    ax.plot(*pose[:2], "k+", label="centre")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{robot.name} at (x, y, φ) = ({pose[0]:.3f} m, {pose[1]:.3f} m, {np.degrees(pose[2]):.1f}°)", fontsize=8)
    return ax
