"""The CDRM controller-side model (seed 000, MODELS.md §1): multilevel kinematics, the
tension-to-torque map by wrenches, Newton-Euler inverse dynamics and tension allocation.

    from cdrm_cosim.models import cdrm
    robot = cdrm.load_robot("cdrm8")          # a shipped name or a path to a robot file
    tau = robot.inverse_dynamics(q, qd, qdd)   # N·m
    result = robot.allocate(q, tau, qd)        # result.tension in N

Arrays are numpy, SI units: q in rad, lengths in m, tensions in N, torques in N·m.
Joint order: u1 pitch, u1 yaw, u2 pitch, ...; cable c = 3(k-1) + (j-1) drives joint k.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cdrm_cosim.models import cdrm_kernels as kernels
from cdrm_cosim.models.allocation import AllocationResult, allocate_monolithic
from cdrm_cosim.models.cdrm_parameters import CdrmParameters, load_parameters, robot_path
from cdrm_cosim.trajectories import QuinticTrajectory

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


class CdrmRobot:
    """A CDRM with parameters from a robot file. See the module docstring for conventions."""

    def __init__(self, params: CdrmParameters, source: Path | None = None):
        self.params = params
        self.source = source
        n = params.robot.n_joints
        g, a = params.geometry, params.geometry.disc_offset
        self.n_joints = n
        self.n_dof = 2 * n
        self.n_cables = 3 * n
        self._dof_shape = (self.n_dof,)
        self.t_min = params.tension.t_min
        self.t_max = params.tension.t_max
        self.joint_names = [f"u{i}_{axis}" for i in range(1, n + 1) for axis in ("pitch", "yaw")]
        self.cable_names = [f"cable{k}_{j}" for k in range(1, n + 1) for j in range(1, 4)]
        joint_of_cable = np.repeat(np.arange(1, n + 1), 3)
        j_index = np.tile(np.arange(3), n)
        #: hole angle φ_kj = 2π(j-1)/3 + 2π(k-1)/(3N) (rad), MODELS.md §1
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
        self.home_screws = np.zeros((6, self.n_dof))
        for i in range(n):
            centre = np.array([i * g.link_pitch, 0.0, 0.0])
            for col, axis in ((2 * i, np.array([0.0, 1.0, 0.0])), (2 * i + 1, np.array([0.0, 0.0, 1.0]))):
                self.home_screws[:3, col] = axis
                self.home_screws[3:, col] = -np.cross(axis, centre)
        #: tip pose at home (the tip is one link pitch beyond the last joint centre)
        self.home_tip_pose = np.eye(4)
        self.home_tip_pose[0, 3] = n * g.link_pitch

    @property
    def name(self) -> str:
        return self.params.robot.name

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

    def cable_jacobian(self, q: np.ndarray) -> np.ndarray:
        """∂L/∂q (n_cables × n_dof, m/rad), analytic (Eq. 8); block lower-triangular."""
        g = self.params.geometry
        return kernels.cable_jacobian(self._q(q), self.n_joints, g.disc_offset, self._hole_y, self._hole_z)

    def cable_velocities(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """dL/dt (m/s) = J_L(q) q̇."""
        return self.cable_jacobian(q) @ np.asarray(qd, dtype=float)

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

    # --- tension allocation (Algorithm 1, Eq. 29-37) -----------------------------------------
    def allocate(
        self, q: np.ndarray, tau: np.ndarray, qd: np.ndarray | None = None, method: str = "recursive"
    ) -> AllocationResult:
        """Cable tensions (N) producing joint torques ``tau`` (N·m), min Σt², within bounds.

        ``method="recursive"``: the paper's Algorithm 1, tip to base, one exact 3-cable QP per
        joint. ``"monolithic"``: one piqp QP over all cables (the baseline). With ``qd`` the
        hole friction of the resulting cable motion is included in the torque map.
        """
        q = self._q(q)
        tau = self._q(tau)
        f = self.params.friction
        matrix = kernels.segment_torque_matrix(
            q, np.zeros(self.n_dof) if qd is None else self._q(qd), 0.0 if qd is None else f.hole_coefficient,
            f.hole_slip_speed, self.n_joints, self.params.geometry.disc_offset, self._hole_y, self._hole_z,
        )
        if method == "monolithic":
            return allocate_monolithic(matrix, tau, self.t_min, self.t_max)
        if method != "recursive":
            raise ValueError(f"unknown allocation method {method!r} (use 'recursive' or 'monolithic')")
        return _recursive_result(tau, *kernels.allocate_recursive(matrix, tau, self.t_min, self.t_max))

    def required_tensions(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, payload: float = 0.0
    ) -> AllocationResult:
        """Inverse dynamics, friction-aware cable map and recursive allocation in one compiled
        call: ``allocate(q, inverse_dynamics(q, qd, qdd, payload), qd)``, faster. The joint
        torque τ* is in ``result.torque``."""
        return _recursive_result(*kernels.required_tensions(
            self._q(q), self._q(qd), self._q(qdd), float(payload), self._scalars, self._gravity,
            self._body_mass, self._body_com, self._body_inertia, self._hole_y, self._hole_z,
        ))

    # --- the paper's test motion -------------------------------------------------------------
    def reference_trajectory(self, duration: float | None = None) -> QuinticTrajectory:
        """The quintic rest-to-rest motion of the robot file (Eq. 62); ``duration`` in s."""
        motion = self.params.reference_motion
        return QuinticTrajectory(
            np.array(motion.q_start), np.array(motion.q_end), duration or motion.duration
        )


def _recursive_result(tau, tension, objective, failed, needed_min, needed_max) -> AllocationResult:
    if failed == 0:
        return AllocationResult(tension, "ok", objective, "recursive", None, None, tau)
    return AllocationResult(tension, "infeasible", objective, "recursive", failed, (needed_min, needed_max), tau)


def load_robot(name_or_path: str | Path) -> CdrmRobot:
    """Load a CDRM robot by shipped name (``"cdrm8"``) or robot-file path."""
    return CdrmRobot(load_parameters(name_or_path), robot_path(name_or_path))
