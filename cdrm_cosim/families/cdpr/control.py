"""The generic CDPR's task-space controllers (``docs/families/cdpr.md``, "Control"): the
generalised force the cables should apply, for the shared ``tension_allocator`` (A t = w).
Both blocks are feed-through and work for any generic robot (its nominal robot file's model);
n = n_dof, m = n_wrench, e = q − q_d, K_p and K_d have 1 or n entries (per coordinate).

``cdpr_pd``, PD with gravity compensation:

    inputs   q[n], qd[n]                     measured pose and its rate (the robot's coordinates)
             q_desired[n], qd_desired[n]
    outputs  wrench[m]        w = G(q) − K_p e − K_d ė on the first n rows; the other rows
                              (a translational robot's moments about P) are G's
             pose_error[n]    e

G(q) is the model's inverse dynamics at rest (the weight, and for a translational robot the
weight's moment about P, with the centre of mass rotated by the pose); K_p in N/m or N·m/rad,
K_d in N·s/m or N·m·s/rad. At rest on q_d the law holds the weight exactly: the nominal
model's steady error is zero; a mass error leaves e = K_p⁻¹ ΔG.

``cdpr_computed_torque``, the same ports and ``qdd_desired[n]``:

    w = ID(q, q̇, q̈_d − K_d ė − K_p e)

the model's Newton–Euler inverse dynamics at the measured state (K_p in 1/s², K_d in 1/s): on
the nominal model the error obeys ë + K_d ė + K_p e = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.compiled import CompiledStep
from cdrm_cosim.blocks.generic._common import broadcast
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from cdrm_cosim.families.cdpr import kernels
from cdrm_cosim.families.cdpr.model import CdprRobot
from cdrm_cosim.family import check_model
from plant_models.datafiles import ParameterError, checked, non_negative


def _gains(robot: CdprRobot, key: str, values: tuple[float, ...]) -> np.ndarray:
    if len(values) not in (1, robot.n_dof):
        raise ParameterError(key, f"must have 1 or {robot.n_dof} entries, got {len(values)}")
    return broadcast(values, robot.n_dof)


@dataclass(frozen=True)
class _Gains:
    """Both laws' parameters: the nominal robot file and the gains per coordinate."""

    robot: str  #: nominal robot file (a generic CDPR)
    K_p: tuple[float, ...] = checked(non_negative)  #: 1 or n_dof entries (units: the module docstring)
    K_d: tuple[float, ...] = checked(non_negative)  #: 1 or n_dof entries

    def __post_init__(self):
        robot = check_model(self.robot, CdprRobot)
        _gains(robot, "K_p", self.K_p)
        _gains(robot, "K_d", self.K_d)


class _TaskSpaceLaw(PythonBlock):
    """The ports and the gains of both laws; a subclass gives its kernel (:attr:`_kernel`,
    one numba call per step from :mod:`~cdrm_cosim.families.cdpr.kernels`)."""

    feedthrough = True
    Parameters = _Gains
    #: the block reads the desired acceleration
    uses_acceleration = False

    def declare_ports(self):
        robot = self.robot = check_model(self.params.robot, CdprRobot)
        self._kp, self._kd = _gains(robot, "K_p", self.params.K_p), _gains(robot, "K_d", self.params.K_d)
        n, unit, rate = robot.n_dof, robot.position_unit, robot.velocity_unit
        desired = (Port("q_desired", n, unit), Port("qd_desired", n, rate))
        if self.uses_acceleration:
            desired += (Port("qdd_desired", n, robot.acceleration_unit),)
        return (
            Port("q", n, unit, "measured pose"), Port("qd", n, rate, "measured pose rate"), *desired,
        ), (
            Port("wrench", robot.n_wrench, robot.force_unit, "generalised force the cables should apply"),
            Port("pose_error", n, unit, "e = q − q_d"),
        )

    def initialize(self, t0: float) -> None:
        for array in self.outputs.values():
            array[:] = 0.0
        # the inputs are final here (the orchestrator has aliased the connected ones)
        self._arguments = (*(self.inputs[port.name] for port in self.input_ports), self._kp, self._kd,
                           *self.robot.dynamics_model(), np.empty(3), np.empty((3, 3)), np.eye(3), *self._work(),
                           self.outputs["wrench"], self.outputs["pose_error"])
        self._compiled = CompiledStep(self._kernel, self._arguments)

    def _work(self) -> tuple[np.ndarray, ...]:
        """The kernel's work arrays after the frame's (none)."""
        return ()

    def step(self, t: float, dt: float) -> None:
        self._kernel(*self._arguments)

    def compiled_step(self) -> CompiledStep:
        return self._compiled


@register_block("cdpr_pd")
class CdprPd(_TaskSpaceLaw):
    """Task-space PD with gravity compensation; see the module docstring."""

    _kernel = staticmethod(kernels.pd_step)


@register_block("cdpr_computed_torque")
class CdprComputedTorque(_TaskSpaceLaw):
    """Computed torque on the model's Newton–Euler inverse dynamics; see the module docstring."""

    uses_acceleration = True
    _kernel = staticmethod(kernels.computed_torque_step)

    def _work(self) -> tuple[np.ndarray, ...]:
        """The commanded acceleration (n_dof) and the platform wrench (6)."""
        return np.empty(self.robot.n_dof), np.empty(6)
