"""The LCDR's controller-side model (Alikhani & Vali, ``docs/families/lcdr.md``): inverse kinematics
(Eq. 1), the 6 × 9 structure matrix J (Eq. 3) and the dynamics M Ẍ + G = J t + D (Eq. 2),
behind the shared :class:`~cdrm_cosim.cable.protocol.CableRobot`.

    from cdrm_cosim.family import load_model
    robot = load_model("lcdr")
    robot.cable_lengths(X); robot.structure_matrix(X); robot.inverse_dynamics(X, Xd, Xdd)

The model assumes what the parallelograms promise: the platform translates only, so its
position X = P_m (m) is the whole state and the attachment offsets c_i are constant. The
cables' wrench about P_m is J t with J's column i = (u_i, c_i × u_i), u_i the unit vector from
attachment i to its anchor (the paper's Ê_i points the other way; its J carries the sign).
With the paper's M = blockdiag(m_e I₃, 0) and G = (m_e g ẑ, r_g × m_e g ẑ) (g = 9.81 m/s²,
gravity along −z) the dynamics read J t = M Ẍ + G − D: the force rows accelerate the mass
against its weight, the moment rows hold the weight's moment about P_m.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cdrm_cosim.cable.protocol import CableRobot
from cdrm_cosim.families.lcdr import kernels
from plant_models.families.lcdr.parameters import SPOOLS, LcdrParameters


class LcdrRobot(CableRobot):
    """An LCDR from its robot file (see the module docstring)."""

    position_unit = "m"
    velocity_unit = "m/s"
    acceleration_unit = "m/s2"
    force_unit = "N,N,N,N.m,N.m,N.m"

    def __init__(self, params: LcdrParameters, source: Path | None = None):
        super().__init__(params, source)
        self.n_dof, self.n_cables = params.n_dof, params.n_cables
        self.dof_names = ["x", "y", "z"]
        self.cable_names = [f"cable{i}" for i in range(1, params.n_cables + 1)]
        #: anchors A_i (world) and attachment offsets c_i (from P_m), rows (m)
        self.anchors = np.ascontiguousarray(params.anchors())
        self.attachments = np.ascontiguousarray(params.attachments())
        self.mass = params.inertia.mass
        self.centre_of_mass = np.array(params.inertia.centre_of_mass)
        self.gravity = params.geometry.gravity
        self.home = np.array(params.home.position)
        self._lengths, self._units = np.empty(self.n_cables), np.empty((self.n_cables, 3))
        self._state_units = np.empty((self.n_cables, 3))

    @property
    def n_wrench(self) -> int:
        return 6

    @property
    def home_pose(self) -> np.ndarray:
        """The robot file's ``[home] position`` (m)."""
        return self.home.copy()

    @property
    def drives(self) -> tuple[tuple[int, ...], ...]:
        return SPOOLS

    # --- kinematics -------------------------------------------------------------------------
    def cable_lengths(self, x: np.ndarray) -> np.ndarray:
        """L_i = |A_i − (X + c_i)| (m, Eq. 1): a pair's two cables are equal."""
        lengths = np.empty(self.n_cables)
        kernels.cable_units_into(np.ascontiguousarray(x, dtype=float), self.anchors, self.attachments, lengths,
                                 self._units)
        return lengths

    def cable_units(self, x: np.ndarray) -> np.ndarray:
        """u_i (n_cables × 3): unit vectors from the attachments to the anchors."""
        units = np.empty((self.n_cables, 3))
        kernels.cable_units_into(np.ascontiguousarray(x, dtype=float), self.anchors, self.attachments, self._lengths,
                                 units)
        return units

    def cable_jacobian(self, x: np.ndarray) -> np.ndarray:
        """∂L/∂X = −u_iᵀ (n_cables × 3)."""
        return -self.cable_units(x)

    def cable_state_into(self, x: np.ndarray, xd: np.ndarray, out: np.ndarray) -> None:
        kernels.cable_state_into(x, xd, self.anchors, self.attachments, self._state_units, out)

    def cable_state_kernel(self):
        """``kernels.cable_state_into`` with the anchors, attachments and its work array."""
        return kernels.cable_state_into, (self.anchors, self.attachments, self._state_units)

    # --- statics and dynamics ---------------------------------------------------------------
    def structure_matrix(self, x: np.ndarray, xd: np.ndarray | None = None) -> np.ndarray:
        """J (6 × 9, Eq. 3): the wrench (N, N·m about P_m) per newton of each cable; no friction."""
        out = np.empty((6, self.n_cables))
        kernels.structure_into(np.ascontiguousarray(x, dtype=float), self.anchors, self.attachments, self._lengths,
                               self._units, out)
        return out

    def structure_kernel(self):
        """``kernels.structure_into`` with the anchors, the attachments and work arrays of its own."""
        return kernels.structure_into, (self.anchors, self.attachments, np.empty(self.n_cables),
                                        np.empty((self.n_cables, 3)))

    def cable_segments(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Anchor A_i to attachment X + c_i of every cable at every pose (P × 9 × 3 each, m)."""
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        return (np.broadcast_to(self.anchors, (len(poses), self.n_cables, 3)).copy(),
                poses[:, None, :] + self.attachments)

    def structure_matrices(self, poses: np.ndarray) -> np.ndarray:
        """J at every pose (P × 6 × 9), vectorised: column i = (u_i, c_i × u_i)."""
        _starts, ends = self.cable_segments(poses)
        units = self.anchors - ends
        units /= np.linalg.norm(units, axis=2, keepdims=True)
        return np.concatenate((units, np.cross(self.attachments, units)), axis=2).transpose(0, 2, 1)

    # --- tension allocation ------------------------------------------------------------------
    #: the least total tension first (Eq. 13, warm-started DAQP per step), then min Σt²
    allocation_methods = ("lp", "qp")

    def gravity_wrench(self, payload: float = 0.0) -> np.ndarray:
        """G = (m g ẑ, r_g × m g ẑ) (N, N·m): the wrench that holds the weight (Eq. 2)."""
        weight = np.array([0.0, 0.0, (self.mass + payload) * self.gravity])
        return np.concatenate((weight, np.cross(self.centre_of_mass, weight)))

    def gravity_forces(self, poses: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """G at every pose (P × 6): the same everywhere (the platform translates only)."""
        return np.broadcast_to(self.gravity_wrench(payload), (len(np.asarray(poses).reshape(-1, 3)), 6)).copy()

    def inverse_dynamics(self, x, xd, xdd, payload: float = 0.0) -> np.ndarray:
        """M Ẍ + G (N, N·m; Eq. 2 with D = 0): the wrench J t must supply; ``payload`` (kg) at
        the centre of mass."""
        wrench = self.gravity_wrench(payload)
        wrench[:3] += (self.mass + payload) * np.asarray(xdd, dtype=float)
        return wrench
