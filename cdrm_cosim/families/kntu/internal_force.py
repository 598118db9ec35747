"""Internal-force block of the KNTU planar robot (Babaghasabha et al., Eq. 11-14, ``docs/families/kntu.md``):
the wrench f → cable tensions τ = −(Ĵᵀ)⁺f + Q that keep every cable taut.

Block type ``"kntu_internal_force"``, feed-through. Ĵᵀ is built in the paper's form from the
measured pose and cable lengths and the kinematic estimate b̂ (the kinematic adaptation's
output, or the nominal b), so it is what the controller believes, not the truth.

    inputs   wrench[3] f, x[3] (camera pose), cable_length[4] (encoders, m), b_hat[5]
    outputs  tension[4]          desired tensions τ (N), after the infeasible policy
             internal[4]         Q = α n, n spanning the null space of Ĵᵀ (N)
             infeasible, infeasible_count, failed_cable   as the shared tension_allocator's

Q: the null space of Ĵᵀ is one-dimensional (4 cables, 3 DOF), so the Σt²-optimal α with every
tension in [t_min, t_max] has a closed form (:mod:`cdrm_cosim.cable.one_redundancy`); an
infeasible step is flagged, counted and handled by ``policy`` exactly as the shared
``tension_allocator`` does (it is that block with these inputs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.compiled import CompiledStep
from cdrm_cosim.blocks.python_block import register_block
from cdrm_cosim.cable.allocator import POLICIES, TensionAllocator
from cdrm_cosim.families.kntu import kernels
from cdrm_cosim.families.kntu.model import KntuRobot
from cdrm_cosim.family import check_model
from plant_models.datafiles import ParameterError


@register_block("kntu_internal_force")
class KntuInternalForce(TensionAllocator):
    """Wrench → taut cable tensions through the estimated Jacobian; see the module docstring."""

    @dataclass(frozen=True)
    class Parameters:
        robot: str = "kntu"  #: nominal robot file (attachment angles, tension bounds)
        policy: str = "best_effort"  #: infeasible steps: "best_effort", "hold" or "raw"

        def __post_init__(self):
            check_model(self.robot, KntuRobot)
            if self.policy not in POLICIES:
                raise ParameterError("policy", f"must be one of {', '.join(POLICIES)}, got {self.policy!r}")

    def declare_ports(self):
        robot = self.robot = check_model(self.params.robot, KntuRobot)
        self._jacobian_t = np.empty((3, 4))
        return (
            Port("wrench", 3, robot.force_unit, "wrench f the cables should apply"),
            Port("x", 3, robot.position_unit, "measured pose"),
            Port("cable_length", 4, "m", "measured cable lengths"),
            Port("b_hat", 5, "m,m,m,m2,m2", "kinematic parameter estimate (x_A, y_A, R_B, x_A R_B, y_A R_B)"),
        ), self.output_ports_of(robot) + (Port("internal", 4, "N", "internal forces Q in the null space of Ĵᵀ"),)

    def _compiled_allocation(self) -> tuple[CompiledStep]:
        """Ĵᵀ and the closed form in one kernel (:func:`~cdrm_cosim.families.kntu.kernels.internal_force_into`)."""
        inputs, robot = self.inputs, self.robot  # final here: the orchestrator has aliased the connected inputs
        return (CompiledStep(kernels.internal_force_into, (
            inputs["wrench"], inputs["x"], inputs["cable_length"], inputs["b_hat"], robot.geometry_rows,
            *robot.tension_bounds(), self._jacobian_t, self.outputs["tension"], self.outputs["internal"], self._status)),)
