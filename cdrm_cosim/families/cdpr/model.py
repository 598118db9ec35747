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

from pathlib import Path

import numpy as np

from cdrm_cosim.cable.allocation import AllocationResult
from cdrm_cosim.cable.bounds import collapsed
from cdrm_cosim.cable.protocol import CableRobot
from cdrm_cosim.families.cdpr import kernels
from plant_models.families.cdpr.parameters import CdprParameters


def angular_velocity_jacobian(theta: np.ndarray) -> np.ndarray:
    """T(θ) with ω = T θ̇ (world): T = I + a [θ]× + b [θ]×² (the left Jacobian of SO(3))."""
    out = np.empty((3, 3))
    kernels.velocity_jacobian_into(np.ascontiguousarray(theta, dtype=float), out)
    return out


def angular_acceleration(theta: np.ndarray, theta_d: np.ndarray, theta_dd: np.ndarray) -> np.ndarray:
    """α = T θ̈ + Ṫ θ̇ (world, rad/s²): :func:`~cdrm_cosim.families.cdpr.kernels.angular_acceleration`."""
    theta = np.ascontiguousarray(theta, dtype=float)
    return np.array(kernels.angular_acceleration(theta, np.ascontiguousarray(theta_d, dtype=float),
                                                 np.ascontiguousarray(theta_dd, dtype=float),
                                                 angular_velocity_jacobian(theta)))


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
        #: the geometry kernels' work arrays: P, R, T(θ), L, u_i, ρ_i × u_i, J, and the pose they
        #: hold (none yet: NaN); shared by the blocks of this robot (one model per robot file)
        self._work = (np.empty(3), np.empty((3, 3)), np.eye(3), np.empty(self.n_cables), np.empty((self.n_cables, 3)),
                      np.empty((self.n_cables, 3)), np.empty((self.n_cables, self.n_dof)), np.full(self.n_dof, np.nan))
        #: P, R, T(θ) of the dynamics kernels (the pose of the controller's call, not of the geometry)
        self._frame = (np.empty(3), np.empty((3, 3)), np.eye(3))
        self._geometry = (self._code, self.exits, self.attachments, self.axes, self.radii)
        #: the rows of A the cables can load: a translational platform that is one point (every
        #: attachment and the centre of mass at P) has zero moment rows whatever the pose, so
        #: its closed-form allocations use its 3 force rows
        point = self.motion == "translational" and not self.attachments.any() and not self.centre_of_mass.any()
        self.loaded_rows = 3 if point else params.n_wrench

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
        """The work arrays (P, R, T, L, u, ρ × u, J, q) at pose q."""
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

    def cable_segments(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every cable's free span at every pose: from its exit (the eyelet D_i, or the pulley's
        tangent point) to its attachment B_i (P × n_cables × 3 each, m, world)."""
        poses = np.ascontiguousarray(np.asarray(poses, dtype=float).reshape(-1, self.n_dof))
        starts, ends = np.empty((len(poses), self.n_cables, 3)), np.empty((len(poses), self.n_cables, 3))
        kernels.cable_segments_into(poses, *self._geometry, starts, ends)
        return starts, ends

    def cable_state_into(self, q: np.ndarray, qd: np.ndarray, out: np.ndarray) -> None:
        kernels.state_into(np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(qd, dtype=float),
                           *self._geometry, *self._work, out)

    def cable_state_kernel(self):
        """``kernels.state_into`` with this robot's geometry and work arrays."""
        return kernels.state_into, (*self._geometry, *self._work)

    # --- statics and dynamics ---------------------------------------------------------------
    def structure_matrix(self, q: np.ndarray, qd: np.ndarray | None = None) -> np.ndarray:
        """A (n_wrench × n_cables): −Jᵀ; translational: −(u_i, ρ_i × u_i) per column. No friction."""
        out = np.empty((self.n_wrench, self.n_cables))
        kernels.structure_into(np.ascontiguousarray(q, dtype=float), *self._geometry, *self._work, out)
        return out

    def structure_kernel(self):
        """``kernels.structure_into`` with the geometry and the model's work arrays (their pose
        memo shared with its other kernels, as :meth:`allocation_kernel`'s)."""
        return kernels.structure_into, (*self._geometry, *self._work)

    def platform_wrench(self, q, qd, qdd, payload: float = 0.0) -> np.ndarray:
        """Newton–Euler: the wrench (F, M_P) (N, N·m about P, world) the cables must apply for
        the motion, with a point ``payload`` (kg) at the centre of mass
        (:func:`~cdrm_cosim.families.cdpr.kernels.platform_wrench_into`)."""
        out = np.empty(6)
        kernels.platform_wrench_into(*self._dynamics_arguments(q, qd, qdd, payload), out)
        return out

    def inverse_dynamics(self, q, qd, qdd, payload: float = 0.0) -> np.ndarray:
        """The generalised force A t must equal for the motion (n_wrench): planar (F_x, F_y, M_z);
        spatial (F, T(θ)ᵀ M_P); translational (F, M_P)
        (:func:`~cdrm_cosim.families.cdpr.kernels.inverse_dynamics_into`)."""
        out = np.empty(self.n_wrench)
        kernels.inverse_dynamics_into(*self._dynamics_arguments(q, qd, qdd, payload), np.empty(6), out)
        return out

    def _dynamics_arguments(self, q, qd, qdd, payload: float) -> tuple:
        """The Newton–Euler kernels' arguments before their outputs."""
        return (*(np.ascontiguousarray(v, dtype=float) for v in (q, qd, qdd)), *self.dynamics_model(payload),
                *self._frame)

    def dynamics_model(self, payload: float = 0.0) -> tuple:
        """The Newton–Euler kernels' model arguments: motion code, mass + payload (kg), g
        (m/s²), r_g (m, platform frame), I (kg·m², about the centre of mass, platform frame)."""
        return self._code, self.mass + payload, self.gravity, self.centre_of_mass, self.inertia

    def gravity_force(self, q: np.ndarray) -> np.ndarray:
        """G(q): the generalised force that holds the platform at rest at q, from F = −m g and
        M_P = c × F (the inverse dynamics at rest, in the controllers' per-step call)."""
        out = np.empty(self.n_wrench)
        position, rotation, tmat = self._frame
        kernels.gravity_into(np.ascontiguousarray(q, dtype=float), self._code, self.mass, self.gravity,
                             self.centre_of_mass, position, rotation, tmat, out)
        return out

    # --- tension allocation -----------------------------------------------------------------
    @property
    def allocation_methods(self) -> tuple[str, ...]:
        """By the redundancy r = n_cables − :attr:`loaded_rows`, a closed form first: r = 0
        ``direct`` (the only tensions), r = 1 ``null_space`` (min Σt², closed form), r = 2
        ``polygon`` (min Σt, closed form); more: the warm LP; fewer (r < 0): the QP alone."""
        redundancy = self.n_cables - self.loaded_rows
        closed_form = {0: "direct", 1: "null_space", 2: "polygon"}.get(redundancy)
        if redundancy <= 0 or self.loaded_rows < self.n_wrench:  # the LP needs a redundant cable of all rows
            solvers = ("qp",)
        else:
            solvers = ("qp", "lp") if redundancy == 1 else ("lp", "qp")
        return ((closed_form,) if closed_form else ()) + solvers

    def allocate(self, q, force, qd=None, method: str | None = None) -> AllocationResult:
        """The closed forms (:attr:`allocation_methods`; the same kernel as the allocator's
        compiled step) or the shared solvers ``"qp"``/``"lp"``."""
        method = method or self.allocation_methods[0]
        if method not in _CLOSED_FORMS:
            return super().allocate(q, force, qd, method)
        tension, status = np.empty(self.n_cables), np.zeros(1, dtype=np.int64)
        kernel, arguments = self.allocation_kernel(method)
        q = np.ascontiguousarray(q, dtype=float)
        force = np.ascontiguousarray(force, dtype=float)
        kernel(q, np.zeros_like(q), force, *arguments, tension, status)
        objective = float(tension.sum()) if method == "polygon" else float(tension @ tension)
        return AllocationResult(tension, "infeasible" if status[0] else "ok", objective, method, torque=force)

    def allocation_kernel(self, method: str, friction: bool = True):
        """The closed forms: ``kernels.closed_form_allocation`` (the structure matrix and the
        closed form of :attr:`loaded_rows` rows in one call; no cable friction, so ``friction``
        changes nothing); the solvers: None."""
        if method not in _CLOSED_FORMS:
            return None
        return kernels.closed_form_allocation, (*self._geometry, *self._work, np.empty((self.n_wrench, self.n_cables)),
                                                self.loaded_rows, *self.tension_bounds(), np.empty(self.n_cables))


#: the closed-form allocation methods (:meth:`CdprRobot.allocation_methods`)
_CLOSED_FORMS = ("direct", "null_space", "polygon")
