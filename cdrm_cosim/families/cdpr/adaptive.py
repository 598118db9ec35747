"""The generic CDPR's task-space adaptive controller (Slotine–Li over the platform's mass,
first moments and inertia; ``docs/families/cdpr.md``, "Task-space adaptive control"), the
generalisation of the KNTU's ``kntu_adaptive`` to any generic robot. The regressor and the
step are :mod:`~cdrm_cosim.families.cdpr.adaptive_kernels` (one numba call per step).

Block type ``"cdpr_adaptive"``, feed-through; n = n_dof, m = n_wrench, p = 10 inertial
parameters θ = (m, h_x, h_y, h_z, I_xx, I_yy, I_zz, I_xy, I_xz, I_yz) about P in the platform
frame (h = m r_g; I_P the inertia tensor about P), of which the motion pattern sees 4
(planar: m, h_x, h_y, I_zz; translational: m, h), or all 10 (spatial).

    inputs   q[n], qd[n]                              measured pose and its rate
             q_desired[n], qd_desired[n], qdd_desired[n]
    outputs  wrench[m]        w = Y(q, q̇, q̇_r, q̈_r) θ̂ − K_D S on the first n rows (the
                              generalised force for the shared ``tension_allocator``)
             sliding[n]       S = ė + Λ e, e = q − q_d
             pose_error[n]    e
             theta_hat[10]    the estimate θ̂ used for this step's w

q̇_r = q̇_d − Λ e, q̈_r = q̈_d − Λ ė; θ̂_(k+1) = θ̂_k − dt Γ Y_nᵀ S (forward Euler of
θ̂' = −Γ Yᵀ S, Y_n the first n rows). Parameters: ``Lambda`` (1/s) and ``K_D`` (N·s/m,
N·m·s/rad) with 1 or n entries, ``Gamma`` (1 entry for every parameter the pattern sees, or
10) — 0 (default) switches adaptation off: the model's computed feed-forward plus a PD —
and ``theta0``, θ̂(0) (10 entries; default the nominal robot's).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.compiled import DT, CompiledStep
from cdrm_cosim.blocks.generic._common import broadcast
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from cdrm_cosim.families.cdpr import adaptive_kernels
from cdrm_cosim.families.cdpr.model import CdprRobot
from cdrm_cosim.family import check_model
from plant_models.datafiles import ParameterError, checked, non_negative


def inertial_parameters(robot: CdprRobot) -> np.ndarray:
    """θ (10) of the robot file: (m, m r_g, I_P = I_c + m (|r_g|² 1 − r_g r_gᵀ) entries)."""
    m, r = robot.mass, robot.centre_of_mass
    inertia = robot.inertia + m * (float(r @ r) * np.eye(3) - np.outer(r, r))
    return np.array([m, *(m * r), inertia[0, 0], inertia[1, 1], inertia[2, 2],
                     inertia[0, 1], inertia[0, 2], inertia[1, 2]])


def regressor(robot: CdprRobot, q, qd, qr_d, qr_dd) -> np.ndarray:
    """Y(q, q̇, q̇_r, q̈_r) (n_wrench × 10): M q̈_r + C q̇_r + G = Y θ (fresh array)."""
    out = np.empty((robot.n_wrench, 10))
    adaptive_kernels.regressor_into(*(np.ascontiguousarray(v, dtype=float) for v in (q, qd, qr_d, qr_dd)),
                                    robot._code, np.ascontiguousarray(robot.gravity), np.empty(3), np.empty((3, 3)),
                                    np.eye(3), np.empty((6, 3)), out)
    return out


def _entries(key: str, values: tuple, allowed: tuple[int, ...]) -> None:
    if len(values) not in allowed:
        raise ParameterError(key, f"must have {' or '.join(map(str, sorted(set(allowed))))} entries, got {len(values)}")


@register_block("cdpr_adaptive")
class CdprAdaptive(PythonBlock):
    """Slotine–Li task-space adaptive control; see the module docstring."""

    @dataclass(frozen=True)
    class Parameters:
        robot: str  #: nominal robot file (a generic CDPR)
        Lambda: tuple[float, ...] = checked(non_negative, default=(10.0,))  #: Λ (1/s), 1 or n_dof entries
        K_D: tuple[float, ...] = checked(non_negative, default=(100.0,))  #: K_D, 1 or n_dof entries
        Gamma: tuple[float, ...] = checked(non_negative, default=(0.0,))  #: Γ, 1, the pattern's p or 10 entries
        theta0: Optional[tuple[float, ...]] = None  #: θ̂(0) (10 entries); default the nominal robot's

        def __post_init__(self):
            robot = check_model(self.robot, CdprRobot)
            active = len(adaptive_kernels.ACTIVE[robot.motion])
            for key in ("Lambda", "K_D"):
                _entries(key, getattr(self, key), (1, robot.n_dof))
            _entries("Gamma", self.Gamma, (1, active, 10))
            if self.theta0 is not None:
                _entries("theta0", self.theta0, (10,))

    feedthrough = True

    def declare_ports(self):
        robot = self.robot = check_model(self.params.robot, CdprRobot)
        p, n = self.params, robot.n_dof
        self._gains = np.vstack((broadcast(p.Lambda, n), broadcast(p.K_D, n)))
        active = adaptive_kernels.ACTIVE[robot.motion]
        self._gamma = np.zeros(10)
        if len(p.Gamma) == 10:
            self._gamma[:] = p.Gamma
        else:
            self._gamma[list(active)] = broadcast(p.Gamma, len(active))
        self._gamma[[k for k in range(10) if k not in active]] = 0.0
        self._theta0 = inertial_parameters(robot) if p.theta0 is None else np.array(p.theta0, dtype=float)
        self._theta = self._theta0.copy()
        pose, rate, accel = robot.position_unit, robot.velocity_unit, robot.acceleration_unit
        return (
            Port("q", n, pose, "measured pose"), Port("qd", n, rate, "measured pose rate"),
            Port("q_desired", n, pose), Port("qd_desired", n, rate), Port("qdd_desired", n, accel),
        ), (
            Port("wrench", robot.n_wrench, robot.force_unit, "generalised force the cables should apply"),
            Port("sliding", n, rate, "S = ė + Λe"),
            Port("pose_error", n, pose, "e = q − q_d"),
            Port("theta_hat", 10, "kg,kg.m,kg.m,kg.m,kg.m2,kg.m2,kg.m2,kg.m2,kg.m2,kg.m2",
                 "inertial parameter estimate (m, h, I_P) about P, platform frame"),
        )

    def initialize(self, t0: float) -> None:
        robot, n = self.robot, self.robot.n_dof
        inputs = self.inputs  # final here: the orchestrator has aliased the connected inputs
        self._inputs = tuple(inputs[name] for name in ("q", "qd", "q_desired", "qd_desired", "qdd_desired"))
        self._work = (np.empty(3), np.empty((3, 3)), np.eye(3), np.empty((6, 3)), np.empty(n), np.empty(n),
                      np.empty((robot.n_wrench, 10)))
        self._theta[:] = self._theta0
        for array in self.outputs.values():
            array[:] = 0.0
        self.outputs["theta_hat"][:] = self._theta0
        out = self.outputs
        self._outputs = (out["wrench"], out["sliding"], out["pose_error"], out["theta_hat"])
        self._gravity = np.ascontiguousarray(robot.gravity)
        self._compiled = CompiledStep(adaptive_kernels.adaptive_step, self._arguments(DT))

    def _arguments(self, dt) -> tuple:
        return (*self._inputs, self.robot._code, self._gravity, self._gains, self._gamma, self._theta, dt,
                *self._work, *self._outputs)

    def step(self, t: float, dt: float) -> None:
        adaptive_kernels.adaptive_step(*self._arguments(dt))

    def compiled_step(self) -> CompiledStep:
        return self._compiled
