"""Tension allocator block of any cable robot (``docs/cable_layer.md``): the generalised force
demand w → desired drum tensions t_d.

Block type ``"tension_allocator"``, feed-through (t_d at t from q, q̇, w at t), stateless
except for the "hold" policy's last feasible tensions and the running infeasible count.

Ports (n = n_dof, c = n_cables of the robot file ``robot``):

    inputs   q[n], qd[n] (the robot's position and velocity units),
             tau[w] (the generalised force demand, w = n_wrench entries: N·m for joints, N or N·m
             for a platform; the LCDR's 3 forces and 3 moments)
    outputs  tension[c]          desired drum tensions t_d (N), after the infeasible policy
             infeasible          1 when this step's allocation was infeasible, else 0
             infeasible_count    running count of infeasible steps since initialize
             failed_cable        0, or the cable (1-based) whose raw tension violated its
                                 bound the most in the last infeasible step

Per step: the robot's ``allocation_step(method)`` — min Σt² (``"qp"``) or Σt (``"lp"``) s.t.
A(q, q̇)·t = w, t_min ≤ t ≤ t_max (each cable's own bounds where the robot file gives them per
cable: the generic CDPR family), or a method of the robot's family (the CDRM's
``"recursive"``, Wang et al.'s Algorithm 1, one compiled call); with ``friction`` the cable
friction of the motion q̇ is in the structure matrix A.

Infeasible steps (no tensions within [t_min, t_max] produce w) are never silent: ``infeasible``
is 1, ``infeasible_count`` increments, ``failed_cable`` names the worst cable, and ``policy``
decides the output:

    "best_effort" (default)  the method's raw tensions (they aim at w but leave [t_min, t_max])
                             clipped to [t_min, t_max]: the force then differs from w, the
                             cables stay tensioned and within range;
    "hold"                   the tensions of the last feasible step (before the first feasible
                             step: the "best_effort" tensions);
    "raw"                    the unclipped tensions (may be < t_min, even negative: for
                             analysis; a real drive cannot push).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numba import njit

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.compiled import CompiledStep
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from cdrm_cosim.cable.daqp_native import warm_lp_step
from cdrm_cosim.cable.protocol import CableRobot
from cdrm_cosim.cable.warm_lp import WarmTensionLP
from cdrm_cosim.family import check_model
from plant_models.datafiles import ParameterError

#: what an infeasible step outputs (see the module docstring)
POLICIES = ("best_effort", "hold", "raw")


@register_block("tension_allocator")
class TensionAllocator(PythonBlock):
    """Generalised force demand → desired cable tensions; see the module docstring."""

    @dataclass(frozen=True)
    class Parameters:
        robot: str  #: nominal robot file (shipped name or path)
        method: Optional[str] = None  #: allocation method (default: the robot's first, e.g. "recursive")
        friction: bool = True  #: pass q̇ so the cable friction is in the structure matrix
        policy: str = "best_effort"  #: infeasible steps: "best_effort", "hold" or "raw"

        def __post_init__(self):
            robot = check_model(self.robot, CableRobot)
            if self.method is not None and self.method not in robot.allocation_methods:
                raise ParameterError("method", f"must be one of {', '.join(robot.allocation_methods)} for "
                                               f"{robot.name!r}, got {self.method!r}")
            if self.policy not in POLICIES:
                raise ParameterError("policy", f"must be one of {', '.join(POLICIES)}, got {self.policy!r}")

    feedthrough = True

    def declare_ports(self):
        robot = self.robot = check_model(self.params.robot, CableRobot)
        self._method = self.params.method or robot.allocation_methods[0]
        self._allocate = robot.allocation_step(self._method)
        n = robot.n_dof
        return (
            Port("q", n, robot.position_unit, "position"),
            Port("qd", n, robot.velocity_unit, "velocity"),
            Port("tau", robot.n_wrench, robot.force_unit, "generalised force demand"),
        ), self.output_ports_of(robot)

    @staticmethod
    def output_ports_of(robot: CableRobot) -> tuple[Port, ...]:
        """The allocator's outputs for ``robot`` (shared with blocks built on this one)."""
        return (
            Port("tension", robot.n_cables, "N", "desired drum tensions t_d"),
            Port("infeasible", 1, "", "1 when this step's allocation was infeasible"),
            Port("infeasible_count", 1, "", "infeasible steps so far"),
            Port("failed_cable", 1, "", "0, or the cable with the largest bound violation"),
        )

    def initialize(self, t0: float) -> None:
        #: each cable's bounds (N): the clipping and the violation of an infeasible step
        self._t_min, self._t_max = self.robot.tension_bounds()
        self._last_feasible = self._t_min.copy()
        for array in self.outputs.values():
            array[:] = 0.0
        self.outputs["tension"][:] = self._t_min
        self._tension = self.outputs["tension"]
        #: this step's allocation status (0 feasible) and the policy's state: the infeasible
        #: count, a feasible step seen, the infeasible / failed_cable outputs set
        self._status = np.zeros(1, dtype=np.int64)
        self._flags = np.zeros(3, dtype=np.int64)
        outputs = self.outputs
        self._policy = CompiledStep(apply_policy, (self._status, self._tension, self._t_min, self._t_max,
                                                   self._last_feasible, self._flags, POLICIES.index(self.params.policy),
                                                   outputs["infeasible"], outputs["infeasible_count"],
                                                   outputs["failed_cable"]))
        self._allocation = self._compiled_allocation()

    def _compiled_allocation(self) -> tuple[CompiledStep, ...] | None:
        """This step's allocation as kernels writing the tensions and ``self._status`` (0
        feasible): the robot's kernel for the method (a subclass with other inputs gives its
        own), or for ``"lp"`` the robot's structure kernel and the warm LP's step
        (:class:`~cdrm_cosim.cable.warm_lp.WarmTensionLP`); None: :meth:`_allocate_step` in Python."""
        robot, inputs = self.robot, self.inputs  # final here: the orchestrator has aliased the connected inputs
        kernel = robot.allocation_kernel(self._method, self.params.friction)
        if kernel is not None:
            return (CompiledStep(kernel[0], (inputs["q"], inputs["qd"], inputs["tau"], *kernel[1], self._tension,
                                             self._status)),)
        structure = robot.structure_kernel() if self._method == "lp" else None
        if structure is None:
            return None
        matrix = np.empty((robot.n_wrench, robot.n_cables))
        solver = WarmTensionLP(robot.n_wrench, robot.n_cables, *robot.tension_bounds())
        return (CompiledStep(structure[0], (inputs["q"], *structure[1], matrix)),
                CompiledStep(warm_lp_step, solver.kernel_arguments(matrix, inputs["tau"], self._tension, self._status),
                             status=True, failed=solver.raise_error))

    @property
    def count(self) -> int:
        """Infeasible steps since initialize."""
        return int(self._flags[0])

    def _allocate_step(self, tension: np.ndarray) -> int:
        """This step's allocation into ``tension`` by a method with no kernel: 0 when feasible."""
        inputs = self.inputs
        return self._allocate(inputs["q"], inputs["qd"], inputs["tau"], self.params.friction, tension)

    def step(self, t: float, dt: float) -> None:
        if self._allocation is None:
            self._status[0] = self._allocate_step(self._tension)
        else:
            for allocation in self._allocation:
                failure = allocation.kernel(*allocation.args)
                if allocation.status and failure:
                    allocation.failed(failure, t, dt)
        self._policy.kernel(*self._policy.args)

    def compiled_step(self) -> tuple[CompiledStep, ...] | None:
        """The allocation's kernels and the policy's, when the robot has kernels for the method."""
        return None if self._allocation is None else (*self._allocation, self._policy)


@njit(cache=True, fastmath=False, error_model="numpy")
def apply_policy(status, tension, t_min, t_max, last_feasible, flags, policy, infeasible, infeasible_count,
                 failed_cable):
    """The infeasible policy after an allocation (``status[0]``: 0 feasible) that wrote
    ``tension``; ``policy`` indexes :data:`POLICIES`; ``flags``: the infeasible count, a
    feasible step seen, the outputs flagged (see the module docstring)."""
    hold = policy == 1
    if status[0] == 0:
        if hold:
            last_feasible[:] = tension
        flags[1] = 1
        if flags[2]:
            infeasible[0] = 0.0
            failed_cable[0] = 0.0
            flags[2] = 0
        return
    flags[0] += 1
    flags[2] = 1
    infeasible[0] = 1.0
    infeasible_count[0] = flags[0]
    worst, worst_at = -np.inf, -1  # numpy's argmax: the first NaN, else the first largest violation
    for i in range(tension.shape[0]):
        below, above = t_min[i] - tension[i], tension[i] - t_max[i]
        if np.isnan(below) or np.isnan(above):
            worst_at = i
            break
        violation = below if below >= above else above
        if worst_at < 0 or violation > worst:
            worst, worst_at = violation, i
    failed_cable[0] = worst_at + 1
    if hold and flags[1]:
        tension[:] = last_feasible
    elif policy != 2:  # best_effort, or hold before the first feasible step
        for i in range(tension.shape[0]):  # np.clip's: a NaN stays NaN
            if tension[i] < t_min[i]:
                tension[i] = t_min[i]
            if tension[i] > t_max[i]:
                tension[i] = t_max[i]
