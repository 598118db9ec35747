"""The generic CDPR's controller-side model (``docs/families/cdpr.md``): cable lengths, the
Jacobian ∂L/∂q (swivelling pulleys included), the structure matrix and the Newton–Euler
inverse dynamics of any rigid platform its robot file describes, behind the shared
:class:`~cdrm_cosim.cable.protocol.CableRobot`.

    from cdrm_cosim.family import load_model
    robot = load_model("cdpr_spatial8")
    robot.cable_lengths(q); robot.cable_jacobian(q); robot.inverse_dynamics(q, qd, qdd)

Pose q by motion pattern: ``planar`` (x, y, φ) (m, m, rad); ``spatial`` (P, θ) with θ the
rotation vector (rad): R = exp([θ]×), world angular velocity ω = T(θ) θ̇; ``translational``
P (m), the platform assumed level (R = I). With u_i = ∂L_i/∂B_i (the unit vector from the
cable's exit or pulley tangent point to its attachment B_i = P + ρ_i, ρ_i = R b_i), the
Jacobian's row i is (u_iᵀ, (ρ_i × u_i)ᵀ T(θ)) (planar: (u_x, u_y, (ρ × u)_z); translational:
u_iᵀ) and the structure matrix A = −Jᵀ; translational: A's column i = −(u_i, ρ_i × u_i), the
force and the moment about P the cable must hold.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cdrm_cosim.cable.allocation import AllocationResult, allocate_one_redundancy
from cdrm_cosim.cable.bounds import collapsed
from cdrm_cosim.cable.protocol import CableRobot
from cdrm_cosim.families.cdpr import kernels
from plant_models.families.cdpr.parameters import CdprParameters


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of two 3-vectors (np.cross costs ten times more on such small arrays)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def angular_velocity_jacobian(theta: np.ndarray) -> np.ndarray:
    """T(θ) with ω = T θ̇ (world): T = I + a [θ]× + b [θ]×² (the left Jacobian of SO(3))."""
    out = np.empty((3, 3))
    kernels.velocity_jacobian_into(np.ascontiguousarray(theta, dtype=float), out)
    return out


def angular_acceleration(theta: np.ndarray, theta_d: np.ndarray, theta_dd: np.ndarray) -> np.ndarray:
    """α = T θ̈ + Ṫ θ̇ (world, rad/s²), Ṫ θ̇ = ȧ θ×θ̇ + ḃ θ×(θ×θ̇) + b θ̇×(θ×θ̇) with
    ȧ = (a'/θ)(θ·θ̇), ḃ = (b'/θ)(θ·θ̇)."""
    _a, b, da, db = kernels.coefficients(math.sqrt(float(theta @ theta)))
    rate = float(theta @ theta_d)
    both = cross(theta, theta_d)
    return (angular_velocity_jacobian(theta) @ theta_dd + da * rate * both + db * rate * cross(theta, both)
            + b * cross(theta_d, both))


class CdprRobot(CableRobot):
    """A generic CDPR from its robot file (see the module docstring)."""

    def __init__(self, params: CdprParameters, source: Path | None = None):
        super().__init__(params, source)
        self.motion = params.platform.motion
        self.n_dof, self.n_cables = params.n_dof, params.n_cables
        self.dof_names = {"planar": ["x", "y", "phi"], "spatial": ["x", "y", "z", "theta_x", "theta_y", "theta_z"],
                          "translational": ["x", "y", "z"]}[self.motion]
        self.position_unit, self.velocity_unit, self.acceleration_unit, self.force_unit = {
            "planar": ("m,m,rad", "m/s,m/s,rad/s", "m/s2,m/s2,rad/s2", "N,N,N.m"),
            "spatial": ("m,m,m,rad,rad,rad", "m/s,m/s,m/s,rad/s,rad/s,rad/s", "m/s2,m/s2,m/s2,rad/s2,rad/s2,rad/s2",
                        "N,N,N,N.m,N.m,N.m"),
            "translational": ("m", "m/s", "m/s2", "N,N,N,N.m,N.m,N.m"),
        }[self.motion]
        self.cable_names = [f"cable{i}" for i in range(1, self.n_cables + 1)]
        #: the tension bounds (N): each cable's ``[[cables]]`` t_min / t_max, else ``[tension]``'s;
        #: one number when every cable has the same, else an array of n (:meth:`tension_bounds`)
        self.t_min, self.t_max = collapsed(params.tension_minima()), collapsed(params.tension_maxima())
        #: exits D_i (world), attachments b_i (platform frame), unit pulley axes, radii (0: eyelet), rows (m)
        self.exits = np.ascontiguousarray(params.exits())
        self.attachments = np.ascontiguousarray(params.attachments())
        self.axes = np.ascontiguousarray(params.pulley_axes())
        self.radii = np.ascontiguousarray(params.pulley_radii())
        self.mass = params.platform.mass
        self.centre_of_mass = params.centre_of_mass()
        self.inertia = params.inertia_tensor()
        self.gravity = params.platform.gravity_vector_3d()
        self._code = {"planar": kernels.PLANAR, "spatial": kernels.SPATIAL, "translational": kernels.TRANSLATIONAL}[self.motion]
        #: the kernels' work arrays: P, R, T(θ), L, u_i, ρ_i × u_i, J
        self._work = (np.empty(3), np.empty((3, 3)), np.eye(3), np.empty(self.n_cables), np.empty((self.n_cables, 3)),
                      np.empty((self.n_cables, 3)), np.empty((self.n_cables, self.n_dof)))
        self._geometry = (self._code, self.exits, self.attachments, self.axes, self.radii)

    @property
    def n_wrench(self) -> int:
        return self.params.n_wrench

    @property
    def home_pose(self) -> np.ndarray:
        return self.params.home_pose()

    @property
    def drives(self) -> tuple[tuple[int, ...], ...]:
        return self.params.drives()

    # --- kinematics -------------------------------------------------------------------------
    def frame(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """P (3, m) and R (3 × 3) of pose q (fresh arrays)."""
        position, rotation = np.empty(3), np.empty((3, 3))
        kernels.frame_into(np.ascontiguousarray(q, dtype=float), self._code, position, rotation, np.empty((3, 3)))
        return position, rotation

    def _jacobian(self, q: np.ndarray) -> tuple[np.ndarray, ...]:
        """The work arrays (P, R, T, L, u, ρ × u, J) at pose q."""
        kernels.jacobian_into(np.ascontiguousarray(q, dtype=float), *self._geometry, *self._work)
        return self._work

    def geometry(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(L, u, ρ × u) at pose q: lengths (m), the unit vectors ∂L_i/∂B_i and their moment
        arms about P (rows; fresh arrays)."""
        work = self._jacobian(q)
        return work[3].copy(), work[4].copy(), work[5].copy()

    def cable_lengths(self, q: np.ndarray) -> np.ndarray:
        """L_i (m): the straight segment, plus r_i β_i over a pulley (counted from D_i)."""
        return self._jacobian(q)[3].copy()

    def cable_jacobian(self, q: np.ndarray) -> np.ndarray:
        """∂L/∂q (n_cables × n_dof); see the module docstring."""
        return self._jacobian(q)[6].copy()

    def cable_state_into(self, q: np.ndarray, qd: np.ndarray, out: np.ndarray) -> None:
        kernels.state_into(np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(qd, dtype=float),
                           *self._geometry, *self._work, out)

    # --- statics and dynamics ---------------------------------------------------------------
    def structure_matrix(self, q: np.ndarray, qd: np.ndarray | None = None) -> np.ndarray:
        """A (n_wrench × n_cables): −Jᵀ; translational: −(u_i, ρ_i × u_i) per column. No friction."""
        out = np.empty((self.n_wrench, self.n_cables))
        kernels.structure_into(np.ascontiguousarray(q, dtype=float), *self._geometry, *self._work, out)
        return out

    def platform_wrench(self, q, qd, qdd, payload: float = 0.0) -> np.ndarray:
        """Newton–Euler: the wrench (F, M_P) (N, N·m about P, world) the cables must apply for
        the motion, with a point ``payload`` (kg) at the centre of mass:
        a_c = a_P + α × c + ω × (ω × c), F = m (a_c − g), M_P = I_w α + ω × I_w ω + c × F,
        c = R r_g, I_w = R I Rᵀ."""
        q, qd, qdd = (np.asarray(v, dtype=float) for v in (q, qd, qdd))
        _position, rotation = self.frame(q)
        if self.motion == "planar":
            acc, omega, alpha = np.array([qdd[0], qdd[1], 0.0]), np.array([0.0, 0.0, qd[2]]), np.array([0.0, 0.0, qdd[2]])
        elif self.motion == "spatial":
            acc, omega, alpha = qdd[:3], angular_velocity_jacobian(q[3:]) @ qd[3:], angular_acceleration(q[3:], qd[3:], qdd[3:])
        else:
            acc, omega, alpha = qdd, np.zeros(3), np.zeros(3)
        c = rotation @ self.centre_of_mass
        inertia = rotation @ self.inertia @ rotation.T
        force = (self.mass + payload) * (acc + cross(alpha, c) + cross(omega, cross(omega, c)) - self.gravity)
        moment = inertia @ alpha + cross(omega, inertia @ omega) + cross(c, force)
        return np.concatenate((force, moment))

    def inverse_dynamics(self, q, qd, qdd, payload: float = 0.0) -> np.ndarray:
        """The generalised force A t must equal for the motion (n_wrench): planar (F_x, F_y, M_z);
        spatial (F, T(θ)ᵀ M_P); translational (F, M_P)."""
        return self._generalised(q, self.platform_wrench(q, qd, qdd, payload))

    def _generalised(self, q, wrench: np.ndarray) -> np.ndarray:
        """The generalised force of a platform wrench (F, M_P): see :meth:`inverse_dynamics`."""
        if self.motion == "planar":
            return wrench[[0, 1, 5]]
        if self.motion == "spatial":
            wrench[3:] = angular_velocity_jacobian(np.asarray(q, dtype=float)[3:]).T @ wrench[3:]
        return wrench

    def gravity_force(self, q: np.ndarray) -> np.ndarray:
        """G(q): the generalised force that holds the platform at rest at q, from F = −m g and
        M_P = c × F (the inverse dynamics at rest, in the controllers' per-step call)."""
        out = np.empty(self.n_wrench)
        position, rotation, tmat = self._work[:3]
        kernels.gravity_into(np.ascontiguousarray(q, dtype=float), self._code, self.mass, self.gravity,
                             self.centre_of_mass, position, rotation, tmat, out)
        return out

    # --- tension allocation -----------------------------------------------------------------
    @property
    def allocation_methods(self) -> tuple[str, ...]:
        """One redundant cable: the closed-form ``null_space`` first; more: the warm LP; none
        (a suspended robot, n_cables ≤ n_wrench): the QP alone (the LP needs a redundant cable)."""
        if self.n_cables == self.n_wrench + 1:
            return ("null_space", "qp", "lp")
        return ("lp", "qp") if self.n_cables > self.n_wrench else ("qp",)

    def allocate(self, q, force, qd=None, method: str | None = None) -> AllocationResult:
        """``"null_space"``: the closed-form minimum of Σt² on the one-dimensional null space;
        ``"qp"``/``"lp"`` the shared solvers."""
        if (method or self.allocation_methods[0]) != "null_space":
            return super().allocate(q, force, qd, method or self.allocation_methods[0])
        return allocate_one_redundancy(self.structure_matrix(q), np.asarray(force, float), self.t_min, self.t_max)
