"""A 3-D sketch of a CDRM at a pose: links, universal joints, discs and the cables through
their holes (for figures and animations; conventions in ``docs/families/cdrm.md``)."""

from __future__ import annotations

import numpy as np

from cdrm_cosim.families.cdrm import kernels
from cdrm_cosim.families.cdrm.model import CdrmRobot


def _disc_points(centre: np.ndarray, rotation: np.ndarray, radius: float, angles: np.ndarray) -> np.ndarray:
    """Points at ``angles`` on a disc of ``radius`` normal to the frame's x axis (m)."""
    return centre + radius * (np.outer(np.cos(angles), rotation[:, 1]) + np.outer(np.sin(angles), rotation[:, 2]))


def draw(robot: CdrmRobot, pose: np.ndarray, ax=None, tensions=None, style=None):
    """Draw ``robot`` at joint angles ``pose`` (rad) on a 3-D matplotlib axes (made if not
    given) and return the axes. Cable (k, j) is drawn from the base disc through the holes of
    links 1..k−1 to its anchor on link k's proximal disc.

    ``tensions`` (N, one per cable) colour the cables by ``style``'s ``cmap`` and ``norm``
    (see :func:`cdrm_cosim.reporting.animation.tension_colours`); ``style={"ghost": True}`` draws only
    the links and joints, faint (a reference pose beside the robot), leaving the title and
    the limits alone."""
    import matplotlib.pyplot as plt

    if ax is None:
        ax = plt.figure(figsize=(6, 4)).add_subplot(projection="3d")
    q = np.ascontiguousarray(pose, dtype=float)
    g = robot.params.geometry
    n, a, r = robot.n_joints, g.disc_offset, g.disc_radius
    link_rotation, _cross, centre = kernels.link_frames(q, n, g.link_pitch)
    centres = centre[1:]  # joint centres P_1..P_N and the tip
    style = style or {}
    if style.get("ghost"):
        colour, alpha = style.get("color", "0.45"), style.get("alpha", 0.35)
        ax.plot(*centres.T, color=colour, alpha=alpha, linewidth=2.5, linestyle="--", label="reference")
        ax.scatter(*centres[:-1].T, color=colour, alpha=alpha, s=12)
        return ax
    from cdrm_cosim.reporting.animation import tension_colours

    colours = tension_colours(tensions, robot.n_cables, style)
    ax.plot(*centres.T, color="0.2", linewidth=3, label="links")
    ax.scatter(*centres[:-1].T, color="tab:red", s=20, label="universal joints")
    ring = np.linspace(0.0, 2 * np.pi, 33)
    discs = [(np.array([-a, 0.0, 0.0]), link_rotation[0])]
    for i in range(1, n + 1):
        axis = link_rotation[i][:, 0]
        discs.append((centres[i - 1] + a * axis, link_rotation[i]))  # proximal disc of link i
        if i < n:
            discs.append((centres[i] - a * axis, link_rotation[i]))  # distal disc of link i
    for disc_centre, rotation in discs:
        ax.plot(*_disc_points(disc_centre, rotation, r, ring).T, color="0.5", linewidth=0.8)
    for c in range(robot.n_cables):
        k = c // 3 + 1
        angle = np.array([robot.hole_angle[c]])
        holes = [_disc_points(disc_centre, rotation, r, angle)[0] for disc_centre, rotation in discs[: 2 * k]]
        colour, width = (f"C{(k - 1) % 10}", 0.7) if colours is None else (colours[c], 1.4)
        ax.plot(*np.array(holes).T, color=colour, linewidth=width, gid=f"cable {c + 1}")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"{robot.name} at q = ({', '.join(f'{v:.2f}' for v in q)}) rad", fontsize=8)
    span = max(np.ptp(centres, axis=0).max(), 2 * r) / 2 + r
    middle = centres.mean(axis=0)
    for setter, m in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), middle):
        setter(m - span, m + span)
    return ax
