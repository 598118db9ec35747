"""The CDRM controller-side model (Wang et al., ``docs/families/cdrm.md``): multilevel kinematics,
the tension-to-torque map by wrenches, Newton-Euler inverse dynamics and tension allocation,
behind the shared :class:`~cdrm_cosim.cable.protocol.CableRobot` protocol.

    from cdrm_cosim.families.cdrm.model import load_robot
    robot = load_robot("cdrm8")                # a shipped name or a path to a robot file
    tau = robot.inverse_dynamics(q, qd, qdd)   # N·m
    result = robot.allocate(q, tau, qd)        # result.tension in N

Arrays are numpy, SI units: q in rad, lengths in m, tensions in N, torques in N·m.
Joint order: u1 pitch, u1 yaw, u2 pitch, ...; cable c = 3(k-1) + (j-1) drives joint k.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cdrm_cosim.cable.allocation import AllocationResult
from cdrm_cosim.cable.protocol import CableRobot
from cdrm_cosim.families.cdrm import kernels
from plant_models.families.cdrm.parameters import CdrmParameters
from plant_models.robot_files import load_robot_file

__all__ = ["CdrmRobot", "load_robot", "AllocationResult"]


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array(((0.0, -v[2], v[1]), (v[2], 0.0, -v[0]), (-v[1], v[0], 0.0)))


def screw_exponential(screw: np.ndarray, angle: float) -> np.ndarray:
    """e^[S]θ for a unit rotational screw S = (ω, v) (Lynch & Park Eq. 3.88), 4×4."""
    omega, v = screw[:3], screw[3:]
    w = _skew(omega)
    w2 = w @ w
    transform = np.eye(4)
    transform[:3, :3] = np.eye(3) + np.sin(angle) * w + (1.0 - np.cos(angle)) * w2
    transform[:3, 3] = (angle * np.eye(3) + (1.0 - np.cos(angle)) * w + (angle - np.sin(angle)) * w2) @ v
    return transform


class CdrmRobot(CableRobot):
    """A CDRM with parameters from a robot file. See the module docstring for conventions."""

    def __init__(self, params: CdrmParameters, source: Path | None = None):
        super().__init__(params, source)
        n = params.robot.n_joints
        g, a = params.geometry, params.geometry.disc_offset
        self.n_joints = n
        self.n_dof = 2 * n
        self.n_cables = 3 * n
        self._dof_shape = (self.n_dof,)
        self.dof_names = [f"u{i}_{axis}" for i in range(1, n + 1) for axis in ("pitch", "yaw")]
        self.cable_names = [f"cable{k}_{j}" for k in range(1, n + 1) for j in range(1, 4)]
        joint_of_cable = np.repeat(np.arange(1, n + 1), 3)
        j_index = np.tile(np.arange(3), n)
        #: hole angle φ_kj = 2π(j-1)/3 + 2π(k-1)/(3N) (rad), docs/families/cdrm.md
        self.hole_angle = 2 * np.pi * j_index / 3 + 2 * np.pi * (joint_of_cable - 1) / (3 * n)
        self._hole_y = g.disc_radius * np.cos(self.hole_angle)
        self._hole_z = g.disc_radius * np.sin(self.hole_angle)
        #: cable length at home, drum to anchor (m)
        self.home_cable_length = (
            g.drum_to_base_length + joint_of_cable * 2 * a + (joint_of_cable - 1) * (g.link_pitch - 2 * a)
        )
        inertia = params.inertia
        self._body_mass = np.tile([inertia.cross_mass, inertia.link_mass], n)
        self._body_com = np.zeros((self.n_dof, 3))
        self._body_com[1::2, 0] = inertia.link_com_offset
        self._body_inertia = np.zeros((self.n_dof, 3, 3))
        self._body_inertia[0::2] = np.diag(inertia.cross_inertia)
        self._body_inertia[1::2] = np.diag(inertia.link_inertia)
        self._gravity = np.array(g.gravity)
        f = params.friction
        values = dict(
            link_pitch=g.link_pitch, disc_offset=a,
            hole_coefficient=f.hole_coefficient, hole_slip_speed=f.hole_slip_speed,
            joint_viscous=f.joint_viscous, t_min=self.t_min, t_max=self.t_max,
        )
        self._scalars = np.array([values[name] for name in kernels.SCALARS])
        #: the crossing geometry's arguments: joints, disc offset (m), rows hole y, hole z and
        #: home cable length (m)
        self._cable_state_model = (n, a, np.array([self._hole_y, self._hole_z, self.home_cable_length]))
        self.home_screws = np.zeros((6, self.n_dof))
        for i in range(n):
            centre = np.array([i * g.link_pitch, 0.0, 0.0])
            for col, axis in ((2 * i, np.array([0.0, 1.0, 0.0])), (2 * i + 1, np.array([0.0, 0.0, 1.0]))):
                self.home_screws[:3, col] = axis
                self.home_screws[3:, col] = -np.cross(axis, centre)
        #: tip pose at home (the tip is one link pitch beyond the last joint centre)
        self.home_tip_pose = np.eye(4)
        self.home_tip_pose[0, 3] = n * g.link_pitch

    def _q(self, q: np.ndarray) -> np.ndarray:
        """A float64 array of n_dof joint values (the kernels do no bounds checks)."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != self._dof_shape:
            raise ValueError(f"{self.name}: expected {self.n_dof} joint values, got shape {q.shape}")
        return q

    # --- kinematics (Eq. 1-8) -------------------------------------------------------------
    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """Tip pose T(q) = e^[S1]q1 ··· e^[S2N]q2N · M (4×4, m), product of exponentials."""
        transform = np.eye(4)
        for col, angle in enumerate(self._q(q)):
            transform = transform @ screw_exponential(self.home_screws[:, col], angle)
        return transform @ self.home_tip_pose

    def space_jacobian(self, q: np.ndarray) -> np.ndarray:
        """J_s (6 × n_dof): column k is the screw of revolute k at configuration q, (ω, v)."""
        return kernels.space_screws(self._q(q), self.n_joints, self.params.geometry.link_pitch)

    def cable_lengths(self, q: np.ndarray) -> np.ndarray:
        """Drum-to-anchor length of every cable (m), Eq. 6-7."""
        g = self.params.geometry
        return kernels.cable_lengths(
            self._q(q), self.n_joints, g.disc_offset, self._hole_y, self._hole_z, self.home_cable_length
        )

    def cable_state_into(self, q: np.ndarray, qd: np.ndarray, out: np.ndarray) -> None:
        """L(q) and J_L(q) q̇ into ``out`` (2 × n_cables, m and m/s) in one compiled call."""
        kernels.cable_state_step(q, qd, *self._cable_state_model, out)

    def cable_state_kernel(self):
        """``kernels.cable_state_step`` and this robot's crossing geometry."""
        return kernels.cable_state_step, self._cable_state_model

    def cable_jacobian(self, q: np.ndarray) -> np.ndarray:
        """∂L/∂q (n_cables × n_dof, m/rad), analytic (Eq. 8); block lower-triangular."""
        g = self.params.geometry
        return kernels.cable_jacobian(self._q(q), self.n_joints, g.disc_offset, self._hole_y, self._hole_z)

    # --- statics: tension to joint torque (Eq. 10-24) ----------------------------------------
    def cable_torque_matrix(self, q: np.ndarray, cable_velocity: np.ndarray | None = None) -> np.ndarray:
        """Joint torque per unit drum tension (n_dof × n_cables, N·m/N) by the paper's wrench
        route: every hole's contact force as a spatial wrench in {s}, mapped by J_sᵀ.

        With ``cable_velocity`` (dL/dt, m/s) and μ > 0 the hole friction is included; the
        map stays linear in the tensions because the capstan factors depend on q and the
        sliding direction only.
        """
        g, f = self.params.geometry, self.params.friction
        if cable_velocity is None or f.hole_coefficient == 0.0:
            velocity, mu = np.zeros(self.n_cables), 0.0
        else:
            velocity, mu = np.ascontiguousarray(cable_velocity, dtype=float), f.hole_coefficient
            if velocity.shape != (self.n_cables,):
                raise ValueError(f"{self.name}: expected {self.n_cables} cable velocities, got {velocity.shape}")
        return kernels.cable_torque_matrix(
            self._q(q), velocity, mu, f.hole_slip_speed, self.n_joints,
            g.link_pitch, g.disc_offset, self._hole_y, self._hole_z,
        )

    def cable_torques(
        self, q: np.ndarray, tension: np.ndarray, cable_velocity: np.ndarray | None = None
    ) -> np.ndarray:
        """Joint torques (N·m) that drum tensions ``tension`` (N) exert on the arm."""
        return self.cable_torque_matrix(q, cable_velocity) @ np.asarray(tension, dtype=float)

    # --- dynamics (Eq. 25-27) --------------------------------------------------------------
    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """τ = M(q)q̈ + C(q,q̇)q̇ + G(q) + F_v q̇ (N·m), Newton-Euler in screw form; ``payload``
        is a point mass (kg) at the tip."""
        return kernels.inverse_dynamics(
            self._q(q), self._q(qd), self._q(qdd), self._gravity, self._body_mass, self._body_com,
            self._body_inertia, self.params.geometry.link_pitch, self.params.friction.joint_viscous,
            float(payload),
        )

    def structure_matrix(self, q: np.ndarray, qd: np.ndarray | None = None) -> np.ndarray:
        """Joint torque per unit drum tension (n_dof × n_cables) in the allocator's reduced form
        (one force per joint crossing, with the capstan factors of the motion ``qd`` when given);
        equal to :meth:`cable_torque_matrix` (the hole-by-hole wrench route)."""
        q = self._q(q)
        f = self.params.friction
        return kernels.segment_torque_matrix(
            q, np.zeros(self.n_dof) if qd is None else self._q(qd), 0.0 if qd is None else f.hole_coefficient,
            f.hole_slip_speed, self.n_joints, self.params.geometry.disc_offset, self._hole_y, self._hole_z,
        )

    # --- tension allocation (Algorithm 1, Eq. 29-37) -----------------------------------------
    allocation_methods = ("recursive", "qp", "lp")

    def allocate(
        self, q: np.ndarray, tau: np.ndarray, qd: np.ndarray | None = None, method: str | None = None
    ) -> AllocationResult:
        """Cable tensions (N) producing joint torques ``tau`` (N·m) within bounds.

        ``method="recursive"`` (default): the paper's Algorithm 1, tip to base, one exact
        3-cable QP per joint, min Σt² per joint. ``"qp"``: one piqp QP over all cables (the
        paper's monolithic baseline); ``"lp"``: min Σt by DAQP. With ``qd`` the hole
        friction of the resulting cable motion is included in the torque map.
        """
        method = method or "recursive"
        if method != "recursive":
            return super().allocate(q, tau, qd, method)
        tau = self._q(tau)
        return _recursive_result(tau, *kernels.allocate_recursive(self.structure_matrix(q, qd), tau,
                                                                  self.t_min, self.t_max))

    def allocation_step(self, method: str):
        """``"recursive"``: the allocator's kernel (:meth:`allocation_kernel`) in one compiled
        call writing the tensions (≈ 2.5 µs for cdrm8); it returns the first failed universal
        joint (1-based) or 0."""
        if method != "recursive":
            return super().allocation_step(method)
        scalars, hole_y, hole_z, status = self._scalars, self._hole_y, self._hole_z, np.zeros(1, dtype=np.int64)

        def step(q, qd, tau, with_friction, tension) -> int:
            kernels.allocation_step(q, qd, tau, scalars, hole_y, hole_z, with_friction, tension, status)
            return int(status[0])

        return step

    def allocation_parts(self, method: str) -> list[tuple[int, list[int], list[int]]] | None:
        """``"recursive"``: universal joint k (1-based), tip to base: its rows 2k−1, 2k (pitch,
        yaw) held by its three cables 3k−2 … 3k once the distal joints' cables are set (Eq. 33-37)."""
        if method != "recursive":
            return None
        joints = self.n_dof // 2
        return [(k, [2 * k - 2, 2 * k - 1], [3 * k - 3, 3 * k - 2, 3 * k - 1]) for k in range(joints, 0, -1)]

    def allocation_kernel(self, method: str, friction: bool = True):
        """``"recursive"``: ``kernels.allocation_step`` (the friction-aware map when ``friction``
        and Algorithm 1 in one call; ``status[0]`` the first failed joint or 0); others: None."""
        if method != "recursive":
            return None
        return kernels.allocation_step, (self._scalars, self._hole_y, self._hole_z, bool(friction))

    def required_tensions(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, payload: float = 0.0, method: str | None = None
    ) -> AllocationResult:
        """Inverse dynamics, friction-aware cable map and allocation; ``"recursive"`` runs as
        one compiled call, faster than ``allocate(q, inverse_dynamics(q, qd, qdd, payload), qd)``.
        The joint torque τ* is in ``result.torque``."""
        if (method or "recursive") != "recursive":
            return super().required_tensions(q, qd, qdd, payload, method)
        return _recursive_result(*kernels.required_tensions(
            self._q(q), self._q(qd), self._q(qdd), float(payload), self._scalars, self._gravity,
            self._body_mass, self._body_com, self._body_inertia, self._hole_y, self._hole_z,
        ))


def _recursive_result(tau, tension, objective, failed, needed_min, needed_max) -> AllocationResult:
    if failed == 0:
        return AllocationResult(tension, "ok", objective, "recursive", None, None, tau)
    return AllocationResult(tension, "infeasible", objective, "recursive", failed, (needed_min, needed_max), tau)


def load_robot(name_or_path: str | Path) -> CdrmRobot:
    """Load a CDRM robot by shipped name (``"cdrm8"``) or robot-file path."""
    robot_file = load_robot_file(name_or_path)
    if robot_file.family.name != "cdrm":
        raise ValueError(f"{robot_file.path}: a {robot_file.family.name} robot, not a CDRM")
    return CdrmRobot(robot_file.params, robot_file.path)
