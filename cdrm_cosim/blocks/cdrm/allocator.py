"""Tension allocator block (seed 000, MODELS.md §1 "Recursive tension allocation", paper
Algorithm 1, Eq. 29-37): joint torque demand τ → desired drum tensions t_d.

Block type ``"cdrm_allocator"``, feed-through (t_d at t from q, q̇, τ at t), stateless except
for the "hold" policy's last feasible tensions and the running infeasible count.

Ports (n = n_dof, c = n_cables of the robot file ``robot``):

    inputs   q[n] (rad), qd[n] (rad/s), tau[n] (N·m, the joint-torque demand τ*)
    outputs  tension[c]          desired drum tensions t_d (N), after the infeasible policy
             infeasible          1 when this step's allocation was infeasible, else 0
             infeasible_count    running count of infeasible steps since initialize
             failed_joint        0, or the universal joint (1-based, from the base) that failed

Per step: what ``robot.allocate(q, τ, q̇ if friction else None, method)`` computes — min Σt²
s.t. A(q, q̇)·t = τ, t_min ≤ t ≤ t_max; with ``friction`` the capstan factors of the cable
motion J_L(q)q̇ at the disc holes are in the map A. ``"recursive"`` runs as one numba call
writing the output (``cdrm_kernels.allocate_tensions_into``, ≈ 2.5 µs for cdrm8).

Infeasible steps (no tensions within [t_min, t_max] produce τ) are never silent: ``infeasible``
is 1, ``infeasible_count`` increments, ``failed_joint`` names the joint — for ``"recursive"``
the first joint from the tip whose 3-cable QP failed (the allocator's ``failed_joint``), for
``"monolithic"`` (which names none) the joint of the cable with the largest bound violation
— and ``policy`` decides the output:

    "best_effort" (default)  the allocator's minimum-violation tensions (they produce τ exactly
                             but leave [t_min, t_max]) clipped to [t_min, t_max]: the torque
                             then differs from τ, the cables stay tensioned and within range;
    "hold"                   the tensions of the last feasible step (before the first feasible
                             step: the "best_effort" tensions);
    "raw"                    the unclipped minimum-violation tensions (may be < t_min, even
                             negative: for analysis; a real drive cannot push).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.cdrm._nominal import check_robot, nominal_robot
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from cdrm_cosim.config import ParameterError
from cdrm_cosim.models import cdrm_kernels as kernels

_METHODS = ("recursive", "monolithic")
_POLICIES = ("best_effort", "hold", "raw")


@register_block("cdrm_allocator")
class TensionAllocator(PythonBlock):
    """Joint torque demand → desired cable tensions; see the module docstring."""

    @dataclass(frozen=True)
    class Parameters:
        robot: str = "cdrm8"  #: nominal robot file (shipped name or path)
        method: str = "recursive"  #: "recursive" (paper Algorithm 1) or "monolithic" (one QP)
        friction: bool = True  #: pass q̇ so the hole friction is in the tension-to-torque map
        policy: str = "best_effort"  #: infeasible steps: "best_effort", "hold" or "raw"

        def __post_init__(self):
            if self.method not in _METHODS:
                raise ParameterError("method", f"must be one of {', '.join(_METHODS)}, got {self.method!r}")
            if self.policy not in _POLICIES:
                raise ParameterError("policy", f"must be one of {', '.join(_POLICIES)}, got {self.policy!r}")
            check_robot(self.robot)

    feedthrough = True

    def declare_ports(self):
        robot = self.robot = nominal_robot(self.params.robot)
        n, c = robot.n_dof, robot.n_cables
        return (
            Port("q", n, "rad", "joint angles"),
            Port("qd", n, "rad/s", "joint velocities"),
            Port("tau", n, "N.m", "joint torque demand"),
        ), (
            Port("tension", c, "N", "desired drum tensions t_d"),
            Port("infeasible", 1, "", "1 when this step's allocation was infeasible"),
            Port("infeasible_count", 1, "", "infeasible steps so far"),
            Port("failed_joint", 1, "", "0, or the universal joint whose allocation failed"),
        )

    def initialize(self, t0: float) -> None:
        self.count = 0
        self._have_feasible = False
        self._last_feasible = np.full(self.robot.n_cables, self.robot.t_min)
        for array in self.outputs.values():
            array[:] = 0.0
        self.outputs["tension"][:] = self.robot.t_min

    def step(self, t: float, dt: float) -> None:
        robot, params = self.robot, self.params
        inputs, outputs = self.inputs, self.outputs
        tension = outputs["tension"]
        if params.method == "recursive":  # one compiled call, straight into the output
            _objective, failed, _low, _high = kernels.allocate_tensions_into(
                inputs["q"], inputs["qd"], inputs["tau"], robot._scalars, robot._hole_y, robot._hole_z,
                params.friction, tension)
            if failed == 0:
                self._feasible(tension)
                return
            self._infeasible(tension, failed)
            return
        result = robot.allocate(inputs["q"], inputs["tau"], inputs["qd"] if params.friction else None, params.method)
        tension[:] = result.tension
        if result.status == "ok":
            self._feasible(tension)
        else:
            self._infeasible(tension, self._failed_joint(result))

    def _feasible(self, tension: np.ndarray) -> None:
        if self.params.policy == "hold":
            self._last_feasible[:] = tension
        self._have_feasible = True
        self.outputs["infeasible"][0] = 0.0
        self.outputs["failed_joint"][0] = 0.0

    def _infeasible(self, tension: np.ndarray, failed_joint: int) -> None:
        """``tension`` holds the allocator's raw result; apply the policy."""
        robot, outputs = self.robot, self.outputs
        self.count += 1
        outputs["infeasible"][0] = 1.0
        outputs["infeasible_count"][0] = self.count
        outputs["failed_joint"][0] = failed_joint
        if self.params.policy == "hold" and self._have_feasible:
            tension[:] = self._last_feasible
        elif self.params.policy != "raw":  # best_effort, or hold before the first feasible step
            np.clip(tension, robot.t_min, robot.t_max, out=tension)

    def _failed_joint(self, result) -> int:
        if result.failed_joint is not None:
            return int(result.failed_joint)
        robot = self.robot
        violation = np.maximum(robot.t_min - result.tension, result.tension - robot.t_max)
        return int(np.argmax(violation)) // 3 + 1
