"""Joint-space adaptive controller of the CDRM (Wang et al. Eq. 38-45, ``docs/families/cdrm.md``):
Slotine-Li law with the Newton-Euler regressor Y(q, q̇, q̇_r, q̈_r) of
:mod:`cdrm_cosim.families.cdrm.regressor`.

Block type ``"cdrm_adaptive"``, feed-through (τ at t from the measurements and the reference
at t). Ports (n = n_dof, p = 11 n = len(θ) of the robot file ``robot``):

    inputs   q[n] (rad), qd[n] (rad/s)                        measured joint state
             q_desired[n] (rad), qd_desired[n] (rad/s), qdd_desired[n] (rad/s²)
    outputs  tau[n]          joint torque command τ (N·m)
             theta_hat[p]    the estimate θ̂ used for this step's τ (layout: cdrm_regressor)
             s_norm          ‖s‖ (rad/s)
             joint_error[n]  e = q - q_d (rad)

Law at step k (time t, period dt = the step's dt):

    e = q - q_d,  ė = q̇ - q̇_d,  q̇_r = q̇_d - Λe,  q̈_r = q̈_d - Λė,  s = q̇ - q̇_r = ė + Λe
    τ = Y(q, q̇, q̇_r, q̈_r) θ̂_k - K_D s
    θ̂_(k+1) = Π(θ̂_k - dt Γ Yᵀ s)         (forward Euler of dθ̂/dt = -Γ Yᵀ s)

Π is the box projection [lower, upper] per entry: with ``projection = "physical"`` masses and
friction coefficients are kept ≥ 0 (others free); ``"none"`` (default) is the paper's
unconstrained law (cdrm8 never needed the projection in the tests' runs). Λ (1/s) and K_D
(N·m·s/rad) are diagonal, lists of 1 or n entries. Γ is diagonal (units θ-unit²/(N·m·rad)),
given as 1 entry (all), 4 entries (per parameter kind, ``cdrm_regressor.KINDS``: mass,
first moment, inertia, friction) or p entries; Γ = 0 switches adaptation off (a PD + θ̂(0)
feed-forward). θ̂(0): ``theta0 = "zero"`` (the paper's test) or ``"nominal"`` (θ of the
``robot`` file, with ``nominal_payload`` kg at the tip). The regressor and the update run in
one numba kernel (``regressor_kernels.adaptive_block_step``; the compiled tick loop calls it
too), allocation-free: ≈ 4 µs per
step at 8 DOF, ≈ 9 µs at 16 DOF.

Gains that work for cdrm8 on the joint-torque plant at 1 kHz, θ̂(0) = 0, the reference motion
compressed to 2 s (tests/test_cdrm_adaptive_block.py): Λ = 10, K_D = (0.6, 0.6, 0.12, 0.12,
0.06, 0.06, 0.04, 0.04), Γ = (1, 0.1, 1e-3, 1e-3) per kind: RMS joint error after 1 s
6.8e-4 rad (no load) and 4.7e-3 rad (0.5 kg payload), against 0.14 and 0.28 rad with Γ = 0.
K_D is bounded by the discrete loop (distal apparent inertia ~1e-4 kg·m², K_D·dt/I ≪ 1);
Γ = (3, 0.3, 3e-3, 3e-3) with Λ = 20 is better unloaded but diverges with the payload.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.compiled import DT, CompiledStep
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from cdrm_cosim.families.cdrm import regressor as reg
from cdrm_cosim.families.cdrm import regressor_kernels as kernels
from cdrm_cosim.families.cdrm.model import CdrmRobot
from cdrm_cosim.family import check_model
from plant_models.datafiles import ParameterError, checked, non_negative

_THETA0 = ("zero", "nominal")
_PROJECTIONS = ("none", "physical")


def _check_count(key: str, values: tuple, allowed: tuple[int, ...]) -> None:
    if len(values) not in allowed:
        wanted = " or ".join(str(a) for a in sorted(set(allowed)))
        raise ParameterError(key, f"must have {wanted} entries, got {len(values)}")


@register_block("cdrm_adaptive")
class AdaptiveController(PythonBlock):
    """Slotine-Li adaptive joint controller; see the module docstring."""

    @dataclass(frozen=True)
    class Parameters:
        robot: str = "cdrm8"  #: nominal robot file (shipped name or path): sizes, gravity, geometry
        Lambda: tuple[float, ...] = checked(non_negative, default=(10.0,))  #: Λ (1/s), 1 or n
        K_D: tuple[float, ...] = checked(non_negative, default=(0.5,))  #: K_D (N·m·s/rad), 1 or n
        Gamma: tuple[float, ...] = checked(non_negative, default=(0.0,))  #: Γ, 1, 4 (per kind) or p
        theta0: str = "zero"  #: θ̂(0): "zero" or "nominal"
        nominal_payload: float = checked(non_negative, default=0.0)  #: kg, for theta0 = "nominal"
        projection: str = "none"  #: "none" or "physical" (masses, friction ≥ 0)

        def __post_init__(self):
            robot = check_model(self.robot, CdrmRobot)
            n = robot.n_dof
            _check_count("Lambda", self.Lambda, (1, n))
            _check_count("K_D", self.K_D, (1, n))
            _check_count("Gamma", self.Gamma, (1, len(reg.KINDS), reg.n_parameters(n)))
            if self.theta0 not in _THETA0:
                raise ParameterError("theta0", f"must be one of {', '.join(_THETA0)}, got {self.theta0!r}")
            if self.projection not in _PROJECTIONS:
                raise ParameterError(
                    "projection", f"must be one of {', '.join(_PROJECTIONS)}, got {self.projection!r}"
                )

    feedthrough = True

    def declare_ports(self):
        p = self.params
        robot = check_model(p.robot, CdrmRobot)
        self.robot = robot
        n = self.n_dof = robot.n_dof
        m = self.n_params = reg.n_parameters(n)
        self.parameter_names = reg.parameter_names(robot)
        self._kinds = reg.parameter_kinds(n)
        self._lambda = np.broadcast_to(np.asarray(p.Lambda, float), (n,)).copy()
        self._kd = np.broadcast_to(np.asarray(p.K_D, float), (n,)).copy()
        self._gamma = self._gamma_vector(p.Gamma)
        self._lower = np.full(m, -np.inf)
        self._upper = np.full(m, np.inf)
        if p.projection == "physical":
            self._lower[(self._kinds == 0) | (self._kinds == 3)] = 0.0
        self._theta = np.zeros(m)
        self._y = np.zeros((n, m))
        self._work = np.zeros((n, kernels.WORK_COLUMNS))
        self._qd_r = np.zeros(n)
        self._qdd_r = np.zeros(n)
        self._s = np.zeros(n)
        self._gravity = np.array(robot.params.geometry.gravity, dtype=float)
        self._link_pitch = float(robot.params.geometry.link_pitch)
        joint = lambda name, unit, what: Port(name, n, unit, what)  # noqa: E731
        return (
            joint("q", "rad", "measured joint angles"),
            joint("qd", "rad/s", "measured joint velocities"),
            joint("q_desired", "rad", "desired joint angles q_d"),
            joint("qd_desired", "rad/s", "desired joint velocities"),
            joint("qdd_desired", "rad/s2", "desired joint accelerations"),
        ), (
            joint("tau", "N.m", "joint torque command Y θ̂ - K_D s"),
            Port("theta_hat", m, ",".join(reg.parameter_layout(robot)["units"]),
                 "parameter estimate θ̂ used at this step (cdrm_regressor layout)"),
            Port("s_norm", 1, "rad/s", "‖s‖, s = ė + Λe"),
            joint("joint_error", "rad", "e = q - q_d"),
        )

    def _gamma_vector(self, values) -> np.ndarray:
        values = np.asarray(values, dtype=float)
        if values.size == len(reg.KINDS):
            return values[self._kinds].copy()
        return np.broadcast_to(values, (self.n_params,)).copy()

    def initial_theta(self) -> np.ndarray:
        """θ̂(0) from ``theta0`` (a fresh array)."""
        p = self.params
        if p.theta0 == "nominal":
            return reg.theta_from_robot(self.robot, p.nominal_payload)
        return np.zeros(self.n_params)

    def initialize(self, t0: float) -> None:
        self._theta[:] = self.initial_theta()
        np.clip(self._theta, self._lower, self._upper, out=self._theta)
        self.outputs["theta_hat"][:] = self._theta
        for name in ("tau", "s_norm", "joint_error"):
            self.outputs[name][:] = 0.0
        self._compiled = CompiledStep(kernels.adaptive_block_step, self._arguments(DT))  # inputs final here

    def _arguments(self, dt) -> tuple:
        i, o = self.inputs, self.outputs
        return (o["theta_hat"], o["s_norm"], o["tau"], self._theta, o["joint_error"], i["q"], i["qd"],
                i["q_desired"], i["qd_desired"], i["qdd_desired"], self._lambda, self._kd, self._gamma, self._lower,
                self._upper, dt, self._y, self._work, self._qd_r, self._qdd_r, self._s, self._gravity,
                self._link_pitch)

    def step(self, t: float, dt: float) -> None:
        kernels.adaptive_block_step(*self._arguments(dt))

    def compiled_step(self) -> CompiledStep:
        """:func:`~cdrm_cosim.families.cdrm.regressor_kernels.adaptive_block_step`, the kernel
        :meth:`step` calls."""
        return self._compiled

    @property
    def theta(self) -> np.ndarray:
        """The current estimate (θ̂ for the next step), read-only view."""
        view = self._theta.view()
        view.flags.writeable = False
        return view

    def set_theta(self, theta) -> None:
        """Overwrite θ̂ (tests, warm starts)."""
        self._theta[:] = theta

    def set_parameter(self, name: str, value) -> None:
        """Change ``Lambda``, ``K_D`` (1 or n values) or ``Gamma`` (1, 4 or p values) during the run."""
        if name == "Lambda":
            self._lambda[:] = value
        elif name == "K_D":
            self._kd[:] = value
        elif name == "Gamma":
            self._gamma[:] = self._gamma_vector(np.atleast_1d(value))
        else:
            super().set_parameter(name, value)

    def describe(self) -> dict:
        """Also θ̂'s layout (entry names, kinds, units), for the figures."""
        return {**super().describe(), "n_parameters": self.n_params,
                "estimate_layout": {"theta_hat": reg.parameter_layout(self.robot)}}
