"""Can a generic CDPR's cables hold its platform at the home pose? (``docs/families/cdpr.md``,
"Degenerate robots"). Checked by :func:`check_home_statics` whenever a robot file loads, with
the shared checks of :mod:`plant_models.cable.closure`: a fully constrained robot needs force
closure (its cables balance any wrench of its motion pattern), and every robot — suspended
ones rely on this alone — must hold its weight within each cable's [t_min, t_max]. With
``[robot] allow_degenerate = true`` a failure is a one-line warning instead of an error."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from plant_models.cable.closure import force_closure, holds_static_wrench, refuse_or_warn


def home_static_wrench(params) -> np.ndarray:
    """What the cables must apply at rest at home (6: force, moment about P, world): the
    weight's opposite −m g and its moment −(R r_g) × m g."""
    _position, rotation = params.home_frame()
    weight = params.platform.mass * params.platform.gravity_vector_3d()
    return -np.concatenate((weight, np.cross(rotation @ params.centre_of_mass(), weight)))


def check_home_statics(params, structure: np.ndarray, rows: list[int], path: Path) -> None:
    """Refuse (one-line ConfigError) a fully constrained robot whose cables have no force
    closure at home on the pattern's ``rows`` of ``structure`` (W, 6 × n: column i the unit
    pull towards the exit and its moment about P), and any robot that cannot hold its weight
    there within each cable's [t_min, t_max]; a one-line warning instead when the file allows it."""
    allowed = params.robot.allow_degenerate
    A = structure[rows]
    if not params.platform.suspended:
        reason = force_closure(A)
        if reason is not None:
            refuse_or_warn(path, "cables", f"no force closure at the home pose: {reason}", allowed)
            return
    reason = holds_static_wrench(A, home_static_wrench(params)[rows], params.tension_minima(),
                                 params.tension_maxima())
    refuse_or_warn(path, "platform.mass, tension.t_max",
                   None if reason is None else f"the cables cannot hold the weight at the home pose: {reason}", allowed)
