"""CDRM plant FMUs at four fidelity levels, generated with :mod:`plant_models.fmugen`.

    from plant_models.cdrm_plant import export_fmus, ensure_fmu
    paths = export_fmus("cdrm8", "all", "fmus/")       # five FMUs (split = drive + arm)
    [arm] = ensure_fmu("cdrm8", "motor-cable", "fmus/")

Levels (``LEVELS``): ``joint-torque`` (inputs ``tau``), ``ideal-cable`` (inputs ``tension``,
rigid cables, hole friction), ``motor-cable`` (inputs ``motor_torque``; motors, drums,
elastic unilateral cables with pretension), ``split`` (a drive FMU and an arm FMU).
The physics (CRBA + RNEA + Cholesky, cable forces by virtual work) is C code in
:mod:`plant_models.cdrm_plant.physics_c`, independent of ``cdrm_cosim.models``.
Variables of each FMU are documented in ``docs/fmus.md``.
"""

from .definitions import INTERNAL_STEP, LEVELS, model_name, plant_definitions
from .export import PlantExportError, ensure_fmu, export_fmus

__all__ = ["LEVELS", "INTERNAL_STEP", "model_name", "plant_definitions", "export_fmus", "ensure_fmu",
           "PlantExportError"]
