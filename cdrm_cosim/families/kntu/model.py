"""The KNTU planar cable robot's controller-side model (Babaghasabha et al., ``docs/families/kntu.md``):
cable lengths and directions, the Jacobian (the paper's Eq. 4, corrected: each cable from its
own winch), the dynamics (Eq. 1-3), the dynamic regressor Y_D (Eq. 16) and the kinematic
regressor Y_K (Eq. 21-22), behind the shared :class:`~cdrm_cosim.cable.protocol.CableRobot`.

    from cdrm_cosim.family import load_model
    robot = load_model("kntu")                 # the paper's nominal robot
    robot.cable_lengths(x); robot.jacobian_transpose(x); robot.inverse_dynamics(x, xd, xdd)

Pose x = (x_G, y_G, φ_G) in m, m, rad; vertical plane, gravity along −y. Cable i leaves
winch A_i (``parameters.WINCH_SIGNS``) and ends at B_i = p + R_B(cos φ_i, sin φ_i),
φ_i = φ_G + θ_Bi. Jᵀ's column i is S_i = ((B_i − A_i)/l_i, R_B(cos φ_i S_iy − sin φ_i S_ix)):
the unit vector from winch to attachment and its moment arm, so J = ∂L/∂x and the cables'
wrench on the end-effector is f = −Jᵀ t.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cdrm_cosim.cable.allocation import AllocationResult, allocate_one_redundancy
from cdrm_cosim.cable.protocol import CableRobot
from cdrm_cosim.families.kntu import kernels
from plant_models.families.kntu.parameters import WINCH_SIGNS, KntuParameters




class KntuRobot(CableRobot):
    """A KNTU planar robot from its robot file (see the module docstring)."""

    position_unit = "m,m,rad"
    velocity_unit = "m/s,m/s,rad/s"
    acceleration_unit = "m/s2,m/s2,rad/s2"
    force_unit = "N,N,N.m"

    def __init__(self, params: KntuParameters, source: Path | None = None):
        super().__init__(params, source)
        self.n_dof, self.n_cables = params.n_dof, params.n_cables
        self.dof_names = ["x_G", "y_G", "phi_G"]
        self.cable_names = [f"cable{i}" for i in range(1, 5)]
        g = params.geometry
        self.attachment_angles = np.array(g.attachment_angles)
        #: the kinematic parameters b = (x_A, y_A, R_B, x_A R_B, y_A R_B) of Eq. 21-22 (m, m², …)
        self.kinematic_parameters = np.array([g.frame_width, g.frame_height, g.attachment_radius,
                                              g.frame_width * g.attachment_radius,
                                              g.frame_height * g.attachment_radius])
        #: rows θ_Bi (rad), s_x, s_y of the winches A_i = (s_x x_A/2, s_y y_A/2): the kernels' geometry
        #: (C-contiguous: the Python steps and the compiled loop then give the kernels one signature)
        self.geometry_rows = np.ascontiguousarray(np.vstack((self.attachment_angles, np.array(WINCH_SIGNS).T)))
        #: the dynamic parameters a = (m, I_z) of Y_D (kg, kg·m²)
        self.dynamic_parameters = np.array([params.inertia.mass, params.inertia.inertia_z])

    # --- kinematics -------------------------------------------------------------------------
    def winch_positions(self) -> np.ndarray:
        """A_i as rows (4 × 2, m)."""
        return np.array(self.params.winch_positions())

    def attachment_points(self, x: np.ndarray) -> np.ndarray:
        """B_i as rows (4 × 2, m) at pose x."""
        phi = x[2] + self.attachment_angles
        radius = self.params.geometry.attachment_radius
        return np.column_stack((x[0] + radius * np.cos(phi), x[1] + radius * np.sin(phi)))

    def cable_lengths(self, x: np.ndarray) -> np.ndarray:
        """l_i = |B_i − A_i| (m)."""
        return np.linalg.norm(self.attachment_points(np.asarray(x, float)) - self.winch_positions(), axis=1)

    def jacobian_transpose(self, x: np.ndarray, lengths: np.ndarray | None = None,
                           kinematic: np.ndarray | None = None) -> np.ndarray:
        """Jᵀ (3 × 4) of Eq. 4 with each cable from its own winch. With ``lengths`` (measured
        l_i) and ``kinematic`` (an estimate b̂), the entries are the paper's, linear in b:
        S_ix = (x_G − s_x x_A/2 + R_B cos φ_i)/l_i, S_iy = (y_G − s_y y_A/2 + R_B sin φ_i)/l_i,
        S_iz = (R_B(y_G cos φ_i − x_G sin φ_i) + s_x (x_A R_B)/2 sin φ_i − s_y (y_A R_B)/2 cos φ_i)/l_i
        (the R_B² terms of R_B(cos φ_i S_iy − sin φ_i S_ix) cancel); by default the robot's own b
        and the lengths of its geometry at x."""
        x = np.ascontiguousarray(x, dtype=float)
        b = self.kinematic_parameters if kinematic is None else np.ascontiguousarray(kinematic, dtype=float)
        lengths = self.cable_lengths(x) if lengths is None else np.ascontiguousarray(lengths, dtype=float)
        out = np.empty((3, 4))
        kernels.jacobian_transpose_into(x, lengths, b, self.geometry_rows, out)
        return out

    def cable_jacobian(self, x: np.ndarray) -> np.ndarray:
        """∂L/∂x = J (4 × 3)."""
        return self.jacobian_transpose(x).T

    def kinematic_regressor(self, x: np.ndarray, lengths: np.ndarray, internal: np.ndarray) -> np.ndarray:
        """Y_K(x, L, Q) (3 × 5) of Eq. 22: Jᵀ(b̂)Q − Jᵀ(b)Q = Y_K (b̂ − b) at the same measured
        lengths, for the internal forces Q (N)."""
        out = np.empty((3, 5))
        kernels.kinematic_regressor_into(np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(lengths, dtype=float),
                                         np.ascontiguousarray(internal, dtype=float), self.geometry_rows, out)
        return out

    # --- statics and dynamics ---------------------------------------------------------------
    def structure_matrix(self, x: np.ndarray, xd: np.ndarray | None = None) -> np.ndarray:
        """f = −Jᵀ t: the wrench per unit tension (3 × 4); no cable friction."""
        return -self.jacobian_transpose(x)

    def cable_segments(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Winch A_i to attachment B_i of every cable at every pose (P × 4 × 3 each, z = 0)."""
        attachments = self._attachments(np.asarray(poses, dtype=float).reshape(-1, 3))
        starts = np.zeros((len(attachments), 4, 3))
        starts[:, :, :2] = self.winch_positions()
        ends = np.zeros_like(starts)
        ends[:, :, :2] = attachments
        return starts, ends

    def _attachments(self, poses: np.ndarray) -> np.ndarray:
        """B_i of every pose (P × 4 × 2)."""
        phi = poses[:, 2:3] + self.attachment_angles
        radius = self.params.geometry.attachment_radius
        return np.stack((poses[:, 0:1] + radius * np.cos(phi), poses[:, 1:2] + radius * np.sin(phi)), axis=2)

    def structure_matrices(self, poses: np.ndarray) -> np.ndarray:
        """A = −Jᵀ at every pose (P × 3 × 4), vectorised: column i = −(S_ix, S_iy, (B_i − G) × S_i)."""
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        attachments = self._attachments(poses)
        direction = attachments - self.winch_positions()
        direction /= np.linalg.norm(direction, axis=2, keepdims=True)
        arm = attachments - poses[:, None, :2]
        moment = arm[:, :, 0] * direction[:, :, 1] - arm[:, :, 1] * direction[:, :, 0]
        return -np.stack((direction[:, :, 0], direction[:, :, 1], moment), axis=1)

    def mass_matrix(self, payload: float = 0.0) -> np.ndarray:
        """M = diag(m, m, I_z) (Eq. 3), with a point ``payload`` (kg) at the centre."""
        m = self.params.inertia.mass + payload
        return np.diag([m, m, self.params.inertia.inertia_z])

    def inverse_dynamics(self, x, xd, xdd, payload: float = 0.0) -> np.ndarray:
        """M ẍ + G (N, N, N·m), G = (0, m g, 0); C = 0 for this robot (Eq. 3)."""
        m = self.params.inertia.mass + payload
        return self.mass_matrix(payload) @ np.asarray(xdd, float) + np.array([0.0, m * self.params.geometry.gravity, 0.0])

    def gravity_forces(self, poses: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """G = (0, m g, 0) at every pose (P × 3): the same everywhere."""
        return np.broadcast_to(self.inverse_dynamics(np.zeros(3), np.zeros(3), np.zeros(3), payload),
                               (len(np.asarray(poses).reshape(-1, 3)), 3)).copy()

    def dynamic_regressor(self, xdd_r: np.ndarray) -> np.ndarray:
        """Y_D (3 × 2) over a = (m, I_z): Y_D a = M ẍ_r + C ẋ_r + G (Eq. 16; C = 0)."""
        return np.array([[xdd_r[0], 0.0], [xdd_r[1] + self.params.geometry.gravity, 0.0], [0.0, xdd_r[2]]])

    # --- tension allocation -----------------------------------------------------------------
    allocation_methods = ("null_space", "qp", "lp")

    def allocate(self, x, force, xd=None, method: str | None = None) -> AllocationResult:
        """``"null_space"`` (default): t = t̄ + Q with t̄ the minimum-norm solution of −Jᵀt = f
        (Eq. 12-13) and Q = α n in the one-dimensional null space of Jᵀ (Eq. 14), α the
        closed-form minimum of Σt² within [t_min, t_max]; ``"qp"``/``"lp"`` the shared solvers."""
        if (method or "null_space") != "null_space":
            return super().allocate(x, force, xd, method)
        return allocate_one_redundancy(self.structure_matrix(x), np.asarray(force, float), self.t_min, self.t_max)
