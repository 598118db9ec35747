"""The cable-robot model protocol: what the shared blocks (tension allocator, motor loop,
inverse dynamics) and commands need of a family's controller-side model
(``docs/cable_layer.md``).

A family's model subclasses :class:`CableRobot` and implements the abstract members; the
rest has working defaults that a family may override with faster code (the CDRM's compiled
kernels). Conventions: ``q`` is the robot's generalised position (n_dof values: joint angles
of a manipulator, the pose of a platform), the structure matrix A(q, q̇) maps cable tensions
t (N, t ≥ 0 pulls) to the generalised force A·t, and without friction A = −(∂L/∂q)ᵀ. A robot
whose coordinates do not span the wrench its cables must balance (the LCDR: 3 translations,
6 wrench rows) has ``n_wrench`` > ``n_dof``: A's first n_dof rows are −(∂L/∂q)ᵀ, the others the
moments the cables must hold (``force_unit`` then lists n_wrench units). Cables share a drive
where ``drives`` says so (the LCDR's parallel pairs on one spool); by default each cable has its own.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, Callable

import numpy as np

from cdrm_cosim.cable.allocation import SHARED_METHODS, AllocationResult
from cdrm_cosim.cable.bounds import per_cable
from cdrm_cosim.cable.warm_lp import WarmTensionLP
from cdrm_cosim.trajectories import QuinticTrajectory
from plant_models.cable.parameters import Drive, ElasticCable

#: one allocation step writing its tensions: (q, q̇, w, with_friction, tension_out) → 0 when
#: feasible, else a nonzero failure code
AllocationStep = Callable[[np.ndarray, np.ndarray, np.ndarray, bool, np.ndarray], int]


class CableRobot(ABC):
    """A cable robot's controller-side model, built from its robot file's parameters."""

    #: units of q, q̇ and the generalised force (port units of the shared blocks)
    position_unit = "rad"
    velocity_unit = "rad/s"
    acceleration_unit = "rad/s2"
    force_unit = "N.m"

    #: number of generalised coordinates and of cables, and their names (CSV columns), set by
    #: the family's ``__init__``
    n_dof: int
    n_cables: int
    dof_names: list[str]
    cable_names: list[str]

    @property
    def n_wrench(self) -> int:
        """Rows of the structure matrix: the size of the generalised force demand w."""
        return self.n_dof

    @property
    def home_pose(self) -> np.ndarray:
        """The robot's rest position q (the robot's units): zeros unless the robot file says."""
        return np.zeros(self.n_dof)

    @property
    def drives(self) -> tuple[tuple[int, ...], ...]:
        """The cables (0-based) each motor winds, in motor order: one cable per motor by default.
        Cables sharing a drive have equal lengths in the model (a parallelogram's pair)."""
        return tuple((c,) for c in range(self.n_cables))

    def __init__(self, params: Any, source: Path | None = None):
        self.params = params
        self.source = source
        #: tension bounds (N) of the robot file's ``[tension]``: t_min keeps every cable taut;
        #: a family with bounds per cable sets arrays of n_cables (:meth:`tension_bounds`)
        self.t_min = params.tension.t_min
        self.t_max = params.tension.t_max

    def tension_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(t_min, t_max) per cable (two fresh arrays of n_cables, N), whether the robot has
        one pair for all cables or one per cable (:func:`~cdrm_cosim.cable.bounds.per_cable`)."""
        return per_cable(self.t_min, self.n_cables), per_cable(self.t_max, self.n_cables)

    @property
    def name(self) -> str:
        return self.params.robot.name

    @property
    def drive(self) -> Drive:
        """Drum, gear and motor parameters (the robot file's ``[drive]``)."""
        return self.params.drive

    @property
    def cable(self) -> ElasticCable:
        """Elastic cable parameters (the robot file's ``[cable]``)."""
        return self.params.cable

    # --- kinematics -----------------------------------------------------------------------
    @abstractmethod
    def cable_lengths(self, q: np.ndarray) -> np.ndarray:
        """L(q): drum-to-anchor length of every cable (m)."""

    @abstractmethod
    def cable_jacobian(self, q: np.ndarray) -> np.ndarray:
        """∂L/∂q (n_cables × n_dof)."""

    def cable_velocities(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """dL/dt = (∂L/∂q) q̇ (m/s)."""
        return self.cable_jacobian(q) @ np.asarray(qd, dtype=float)

    def cable_state_into(self, q: np.ndarray, qd: np.ndarray, out: np.ndarray) -> None:
        """L(q) into ``out[0]`` and (∂L/∂q) q̇ into ``out[1]`` (``out``: 2 × n_cables, m and
        m/s): the motor loop's per-step call; families may replace it by a compiled one."""
        out[0] = self.cable_lengths(q)
        out[1] = self.cable_velocities(q, qd)

    def cable_state_kernel(self) -> tuple[Callable, tuple] | None:
        """:meth:`cable_state_into` as a numba kernel and its model arguments, ``kernel(q, qd,
        *arguments, out)``, for the motor loop's compiled step; None (the default): the
        family has none, and the motor loop steps in Python."""
        return None

    # --- statics and dynamics --------------------------------------------------------------
    @abstractmethod
    def structure_matrix(self, q: np.ndarray, qd: np.ndarray | None = None) -> np.ndarray:
        """A(q, q̇): generalised force per unit drum tension (n_wrench × n_cables); with ``qd``
        the cable friction of that motion is included (where the robot has any)."""

    def structure_matrices(self, poses: np.ndarray) -> np.ndarray:
        """A(q) of many poses (P × n_dof) at once (P × n_wrench × n_cables), no friction: the
        workspace analysis's call (``docs/workspace.md``); a family may vectorise it."""
        poses = np.asarray(poses, dtype=float).reshape(-1, self.n_dof)
        out = np.empty((len(poses), self.n_wrench, self.n_cables))
        for k, q in enumerate(poses):
            out[k] = self.structure_matrix(q)
        return out

    def gravity_forces(self, poses: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """G(q) of many poses (P × n_wrench): the generalised force the cables must supply at
        rest (the inverse dynamics at zero velocity and acceleration), with ``payload`` (kg)."""
        poses = np.asarray(poses, dtype=float).reshape(-1, self.n_dof)
        zeros = np.zeros(self.n_dof)
        out = np.empty((len(poses), self.n_wrench))
        for k, q in enumerate(poses):
            out[k] = self.inverse_dynamics(q, zeros, zeros, payload)
        return out

    def cable_segments(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The straight free span of every cable at many poses: (starts, ends), each
        P × n_cables × 3 (m, world), for the interference test; a family whose cables run
        free between two points gives it."""
        raise NotImplementedError(f"robot {self.name!r}: its model gives no free cable spans (no interference test)")

    @abstractmethod
    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """The generalised force the motion needs (friction included), with a payload (kg)."""

    # --- tension allocation ----------------------------------------------------------------
    @property
    def allocation_methods(self) -> tuple[str, ...]:
        """The allocation methods this robot supports; the first is the default."""
        return tuple(SHARED_METHODS)

    def allocate(self, q: np.ndarray, force: np.ndarray, qd: np.ndarray | None = None,
                 method: str | None = None) -> AllocationResult:
        """Tensions (N) producing ``force`` within [t_min, t_max]; with ``qd`` the friction
        of the motion is in the map. ``method`` defaults to the robot's first."""
        method = method or self.allocation_methods[0]
        if method not in SHARED_METHODS:
            raise ValueError(f"unknown allocation method {method!r} (use {', '.join(self.allocation_methods)})")
        return SHARED_METHODS[method](self.structure_matrix(q, qd), np.asarray(force, dtype=float),
                                      self.t_min, self.t_max)

    def allocation_step(self, method: str) -> AllocationStep:
        """One allocation writing into a preallocated tension array (the allocator block's
        per-tick call): for ``"lp"`` a DAQP workspace of its own, warm-started from the previous
        step (:class:`~cdrm_cosim.cable.warm_lp.WarmTensionLP`), otherwise :meth:`allocate` and a copy."""
        if method == "lp":
            solver = WarmTensionLP(self.n_wrench, self.n_cables, self.t_min, self.t_max)
            structure = self.structure_matrix

            def warm(q, qd, force, with_friction, tension) -> int:
                return solver.solve_into(structure(q, qd if with_friction else None), force, tension)

            return warm

        def step(q, qd, force, with_friction, tension) -> int:
            result = self.allocate(q, force, qd if with_friction else None, method)
            tension[:] = result.tension
            return 0 if result.ok else 1

        return step

    def structure_kernel(self) -> tuple[Callable, tuple] | None:
        """The structure matrix as a numba kernel and its model arguments, ``kernel(q,
        *arguments, out)`` writing :meth:`structure_matrix` at q into ``out`` (n_wrench ×
        n_cables), for robots whose structure matrix does not depend on the velocity (no cable
        friction): the warm LP's compiled step reads it. None (the default): no such kernel."""
        return None

    def allocation_kernel(self, method: str, friction: bool = True) -> tuple[Callable, tuple] | None:
        """The per-tick allocation of ``method`` as a numba kernel and its model arguments,
        ``kernel(q, qd, force, *arguments, tension, status)`` writing the tensions (N) and
        ``status[0]`` (0 feasible, else nonzero) as :meth:`allocation_step` would with
        ``with_friction = friction``, for the allocator's compiled step; None (the default):
        that method steps in Python."""
        return None

    def allocation_parts(self, method: str) -> list[tuple[int, list[int], list[int]]] | None:
        """The parts ``method`` solves one after the other, when it does: ``[(label, rows,
        cables), …]`` in the order solved, each part's ``cables`` holding its ``rows`` once the
        cables of the parts before it are set (the workspace analysis's margin per part); None
        (the default) for an allocation of the whole force at once."""
        return None

    def required_tensions(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, payload: float = 0.0,
                          method: str | None = None) -> AllocationResult:
        """Inverse dynamics and allocation with friction: the tensions a motion needs."""
        return self.allocate(q, self.inverse_dynamics(q, qd, qdd, payload), qd, method)

    # --- the robot file's test motion -------------------------------------------------------
    def reference_trajectory(self, duration: float | None = None) -> QuinticTrajectory:
        """The rest-to-rest test motion of the robot file (``[reference_motion]``)."""
        motion = getattr(self.params, "reference_motion", None)
        if motion is None:
            raise ValueError(f"robot {self.name!r} has no [reference_motion] table")
        return QuinticTrajectory(np.array(motion.q_start), np.array(motion.q_end), duration or motion.duration)
