"""The generic CDPR family's plant side (``[robot] model = "cdpr"``, ``docs/families/cdpr.md``):
any rigid platform pulled by n cables, described by its robot file alone — the motion
pattern (planar, spatial, translational), each cable's exit (eyelet or swivelling pulley),
attachment and drive, the platform's mass, centre of mass and inertia tensor.

Levels: ``wrench`` (input the generalised force: the rigid platform alone, for debugging),
``ideal-cable`` (input cable ``tension``: rigid massless cables), ``winch`` (input the
drives' ``motor_torque``: motors, drums, elastic unilateral cables with pretension; a drive
carrying a pair is loaded by both), ``split`` (the shared drive FMU, one drive per drive of
the file, and a platform FMU, coupled by the orchestrator through
:data:`~plant_models.families.cdpr.definitions.CDPR_SPLIT_COUPLINGS`), ``sag`` (the winch
level with every cable an elastic catenary under its weight, ``[cable] mass_per_length``). A spatial or
translational platform is a 6-DOF rigid body in the plant (quaternion attitude), a planar
one 3-DOF. The physics is C code generated from the robot file
(:mod:`~plant_models.families.cdpr.physics_c`), independent of the controller side.
"""

from __future__ import annotations

from pathlib import Path

from plant_models.cable.split_drive import split_pair
from plant_models.family import PlantFamily, PlantLevel

from . import definitions
from .definitions import CDPR_SPLIT_COUPLINGS
from .parameters import parameters_from_table


def _split(params) -> dict:
    name = params.robot.name
    return split_pair(name, f"{name} generic CDPR", len(params.drives()), params.drive,
                      params.plant.internal_step, definitions.split_platform(params))


FAMILY = PlantFamily(
    name="cdpr",
    description="Generic cable-driven parallel robot from its robot file: a rigid platform pulled by n cables, "
                "planar, spatial or translational (docs/families/cdpr.md)",
    parameters_from_table=parameters_from_table,
    robots_dir=Path(__file__).resolve().parent / "robots",
    levels={
        "wrench": PlantLevel("wrench", "generalised force in; the rigid platform alone (debugging)",
                             lambda p: {"plant": definitions.wrench(p)}),
        "ideal-cable": PlantLevel("ideal-cable", "cable tensions in; rigid massless cables",
                                  lambda p: {"plant": definitions.ideal_cable(p)}),
        "winch": PlantLevel("winch", "motor torques in; motors, drums, elastic unilateral cables",
                            lambda p: {"plant": definitions.winch(p)}),
        "sag": PlantLevel("sag", "winch with every cable an elastic catenary under its weight ([cable] "
                          "mass_per_length)", lambda p: {"plant": definitions.sag(p)}),
        "split": PlantLevel("split", "winch physics as a drive FMU and a platform FMU coupled by the orchestrator",
                            _split, CDPR_SPLIT_COUPLINGS),
    },
)
