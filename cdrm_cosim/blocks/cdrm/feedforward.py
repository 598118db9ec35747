"""Model-based feed-forward: the joint torques the nominal model needs for a desired motion.

Block ``"cdrm_inverse_dynamics"`` (feed-through): inputs ``q``, ``qd``, ``qdd`` (desired
joint motion, rad, rad/s, rad/s²); output ``tau`` = M(q)q̈ + C(q,q̇)q̇ + G(q) + F_v q̇ (N·m,
paper Eq. 27) with ``payload`` kg at the tip. Feeding it and the desired motion to a
``cdrm_allocator`` gives the model's tensions along the motion (the paper's Fig. 9 route).
"""

from __future__ import annotations

from dataclasses import dataclass

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.cdrm._nominal import check_robot, nominal_robot
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from cdrm_cosim.config import checked, non_negative


@register_block("cdrm_inverse_dynamics")
class InverseDynamics(PythonBlock):
    """τ = ID(q, q̇, q̈) of the nominal robot, Newton-Euler (see the module docstring)."""

    @dataclass(frozen=True)
    class Parameters:
        robot: str = "cdrm8"  #: nominal robot file (shipped name or path)
        payload: float = checked(non_negative, default=0.0)  #: kg, point mass at the tip

        def __post_init__(self):
            check_robot(self.robot)

    feedthrough = True

    def declare_ports(self):
        self.robot = nominal_robot(self.params.robot)
        n = self.robot.n_dof
        return (
            Port("q", n, "rad", "desired joint angles"),
            Port("qd", n, "rad/s", "desired joint velocities"),
            Port("qdd", n, "rad/s2", "desired joint accelerations"),
        ), (Port("tau", n, "N.m", "joint torques the model needs"),)

    def step(self, t: float, dt: float) -> None:
        self.outputs["tau"][:] = self.robot.inverse_dynamics(
            self.inputs["q"], self.inputs["qd"], self.inputs["qdd"], self.params.payload
        )
