"""Driving-space motor loop of any cable robot (``docs/cable_layer.md``; Wang et al.'s
Eq. 46-52): desired tensions and desired motion → motor torques.

Block type ``"motor_loop"``, feed-through (τ_m at t from the inputs at t). Designed to run
faster than the joint loop (the shipped CDRM experiments run it at 2 kHz, the joint loop at
the paper's 1 kHz, the motor-cable FMU at the motor loop's period so each torque is held for
one motor-loop step). The robot enters through the cable-robot protocol only: its cable
lengths and their rate (``cable_state_into``), its ``[drive]``, ``[cable]`` and ``t_min``.

Ports (n = n_dof, c = n_cables, m = the number of drives of the nominal robot file ``robot``:
m = c unless cables share a drive, as the LCDR's parallel pairs share a spool):

    inputs   tension_desired[c] t_d (N), q_desired[n] q_d, qd_desired[n] q̇_d (the robot's
             position and velocity units), motor_angle[m] θ_m (rad),
             motor_velocity[m] θ̇_m (rad/s)   (measured)
    outputs  motor_torque[m] τ_m (N·m, saturated at ±motor_torque_max),
             motor_angle_error[m] e_m = θ_m − θ_m,d (rad)

A drive winding k cables (equal lengths in the model) works on their mean desired tension t_d
and the length of its first cable; its feed-forward is k_t·(k t_d), the load of all k.

Drive model and sign conventions (the plants', docs/cable_layer.md): the cable's free length is
λ = λ0 − k_t θ_m with k_t = drum_radius / gear_ratio, so θ_m > 0 winds cable in (pays out
−k_t θ_m) and raises the tension; t = K (L(q) − λ) (+ damping) with K = EA/λ; the motor obeys
J_m θ̈_m + B_m θ̇_m + k_t t = sat(τ_m): a positive τ_m winds in against the tension. λ0 is the
pretension free length λ0 = EA·L(q0)/(EA + t_min) (every cable at its t_min at q0 with θ_m = 0);
the block computes it the same way from the nominal robot and its ``q0`` parameter, which must
equal the plant's initial pose.

Law, per cable, at the step k (time t, period dt):

    λ_d      = EA·L(q_d) / (EA + t_d)         free length holding t_d at L(q_d): exactly
                                               L(q_d) − t_d/K with K = EA/λ_d
    θ_m,d    = (λ0 − λ_d) / k_t                 (Eq. 46-47: length plus the stretch for t_d)
    θ̇_m,d    = −λ̇_d / k_t,  λ̇_d = EA/(EA + t_d)·J_L(q_d) q̇_d − EA·L(q_d)/(EA + t_d)²·ṫ_d
               J_L(q_d) q̇_d analytic; ṫ_d by ``tension_rate``:
                 "neglect" (default): ṫ_d = 0 — a step in t_d then enters as a step of θ_m,d only;
                 "difference": backward difference (t_d,k − t_d,k−1)/dt (0 at the first step);
                 a t_d step then gives a one-step θ̇_m,d impulse and a θ̈_m,r doublet
    e_m      = θ_m − θ_m,d,   ė_m = θ̇_m − θ̇_m,d,   s_m = ė_m + Λ_m e_m          (Eq. 48-49)
    θ̇_m,r    = θ̇_m,d − Λ_m e_m
    θ̈_m,r    = (θ̇_m,r,k − θ̇_m,r,k−1) / dt  (backward difference of the block's own θ̇_m,r;
               0 at the first step)
    τ_m      = sat(k_t t_d + Ĵ_m θ̈_m,r + B̂_m θ̇_m − K_m s_m, ±motor_torque_max)   (Eq. 50-52)

With the plant at the desired state (θ_m = θ_m,d, θ̇_m = θ̇_m,d = 0, steady t_d) τ_m = k_t t_d:
the feed-forward balances the tension exactly. Closed loop (rigid arm, exact model):
J_m ṡ_m + K_m s_m = k_t (t_d − t), and t − t_d = K k_t e_m at the desired length, so e_m
decays with rate Λ_m once s_m has (rate ≈ K_m/J_m). Discrete limit: with the FMU holding
τ_m for one period dt, the velocity feedback −K_m θ̇_m is stable only for K_m·dt/J_m < 2
(K_m < 0.04 N·m·s/rad at 4 kHz with J_m = 5e-6 kg·m²).

Gains for the CDRM cdrm8 (defaults Λ_m = 200 1/s, K_m = 0.01 N·m·s/rad; K_m·dt/J_m = 0.5 at 4 kHz, 1.0 at
2 kHz),
measured on the motor-cable FMU stepped at the loop's period: a torque-free +10 N tension step
settles to ±0.3 N in ≈ 22 ms (≈ 4/Λ_m); holding home from the pretensioned start,
|q| ≤ 1.8e-3 rad, tensions within 2.2 % of t_d after 0.5 s; open loop along a 2.5-s quintic
(t_d from inverse dynamics + allocator at 1 kHz) joint error RMS 6e-5 rad, tension error RMS
0.1 N. Λ_m = 400, K_m = 0.02 tracks ≈ 4× tighter but saturates τ_m at start-up; K_m ≥ 0.045
is unstable at 4 kHz. At 1 kHz use K_m ≤ 0.005 (K_m·dt/J_m ≤ 1).

Parameters: ``Lambda_m`` (1/s) and ``K_m`` (N·m·s/rad) lists of 1 (broadcast) or c entries;
``motor_inertia_estimate`` Ĵ_m / ``motor_damping_estimate`` B̂_m default to the robot file's
``drive.motor_inertia`` / ``drive.motor_damping``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numba import njit

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.compiled import DT, CompiledStep
from cdrm_cosim.blocks.generic._common import broadcast, element_count
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from cdrm_cosim.cable.protocol import CableRobot
from cdrm_cosim.family import check_model
from plant_models.datafiles import ParameterError, checked, non_negative, positive

_TENSION_RATES = ("neglect", "difference")


@njit(cache=True, fastmath=False, error_model="numpy")
def _desired_angles(t_d, length, lambda0, stiffness_ea, k_t, out):
    """θ_m,d = (λ0 − EA·L(q_d)/(EA + t_d)) / k_t into ``out`` (the same arithmetic as the law)."""
    for c in range(t_d.shape[0]):
        out[c] = (lambda0[c] - stiffness_ea / (stiffness_ea + t_d[c]) * length[c]) / k_t


@njit(cache=True, fastmath=False, error_model="numpy")
def _motor_law(
    t_d, t_d_rate, length, length_rate, theta, theta_dot, lambda0, multiplicity, stiffness_ea, k_t, gain_lambda,
    gain_k, inertia, damping, torque_max, dt, first, previous_rate, torque, error,
):
    """The law of the module docstring, per drive (``t_d``: the tension of each of its
    ``multiplicity`` cables); updates ``previous_rate`` (θ̇_m,r)."""
    for c in range(t_d.shape[0]):
        scale = stiffness_ea / (stiffness_ea + t_d[c])
        free_length = scale * length[c]
        theta_d = (lambda0[c] - free_length) / k_t
        free_rate = scale * length_rate[c] - scale * free_length / stiffness_ea * t_d_rate[c]
        theta_dot_d = -free_rate / k_t
        e = theta[c] - theta_d
        rate_r = theta_dot_d - gain_lambda[c] * e
        accel_r = 0.0 if first else (rate_r - previous_rate[c]) / dt
        previous_rate[c] = rate_r
        s = theta_dot[c] - rate_r
        u = k_t * (multiplicity[c] * t_d[c]) + inertia * accel_r + damping * theta_dot[c] - gain_k[c] * s
        if u > torque_max:
            u = torque_max
        elif u < -torque_max:
            u = -torque_max
        torque[c] = u
        error[c] = e


@njit(cache=True, fastmath=False, error_model="numpy")
def _motor_step(tension, theta, theta_dot, drive_cables, per_drive, cable_state, state, scalars, dt, first,
                difference, out):
    """One step of the law in one compiled call (the block's per-tick path), after the model
    wrote L(q_d) and J_L(q_d) q̇_d of every cable into ``cable_state`` (``cable_state_into``).

    ``drive_cables`` (drives × most cables per drive, −1 padded): each drive's cables, the first
    its length; ``per_drive`` rows: λ0, Λ_m, K_m, the drive's number of cables; ``state`` rows:
    the drive's t_d (mean over its cables), L(q_d), J_L q̇_d, t_d of the previous step, ṫ_d,
    θ̇_m,r of the previous step; ``scalars``: EA, k_t, Ĵ_m, B̂_m, motor_torque_max; ``out``: the
    output buffer (motor_torque, motor_angle_error)."""
    m = drive_cables.shape[0]
    t_d, length, length_rate, t_d_previous, t_d_rate = state[0], state[1], state[2], state[3], state[4]
    for d in range(m):
        total = 0.0
        for k in range(drive_cables.shape[1]):
            c = drive_cables[d, k]
            if c >= 0:
                total += tension[c]
        t_d[d] = total / per_drive[3, d]
        length[d] = cable_state[0, drive_cables[d, 0]]
        length_rate[d] = cable_state[1, drive_cables[d, 0]]
    if difference and not first:
        for i in range(m):
            t_d_rate[i] = (t_d[i] - t_d_previous[i]) / dt
    for i in range(m):
        t_d_previous[i] = t_d[i]
    _motor_law(t_d, t_d_rate, length, length_rate, theta, theta_dot, per_drive[0], per_drive[3], scalars[0],
               scalars[1], per_drive[1], per_drive[2], scalars[2], scalars[3], scalars[4], dt, first, state[5],
               out[:m], out[m:2 * m])


@register_block("motor_loop")
class MotorLoop(PythonBlock):
    """Desired tensions and joint motion → saturated motor torques; see the module docstring."""

    @dataclass(frozen=True)
    class Parameters:
        robot: str  #: nominal robot file (shipped name or path)
        q0: tuple[float, ...] = (0.0,)  #: initial pose of the plant, 1 or n_dof entries
        Lambda_m: tuple[float, ...] = checked(positive, default=(200.0,))  #: Λ_m (1/s)
        K_m: tuple[float, ...] = checked(non_negative, default=(0.01,))  #: K_m (N·m·s/rad)
        motor_inertia_estimate: Optional[float] = checked(non_negative, default=None)  #: Ĵ_m (kg·m²)
        motor_damping_estimate: Optional[float] = checked(non_negative, default=None)  #: B̂_m (N·m·s/rad)
        tension_rate: str = "neglect"  #: ṫ_d in θ̇_m,d: "neglect" or "difference"

        def __post_init__(self):
            robot = check_model(self.robot, CableRobot)
            if len(self.q0) not in (1, robot.n_dof):
                raise ParameterError("q0", f"must have 1 or {robot.n_dof} entries, got {len(self.q0)}")
            element_count(self, ("Lambda_m", "K_m"), len(robot.drives))
            if self.tension_rate not in _TENSION_RATES:
                raise ParameterError(
                    "tension_rate", f"must be one of {', '.join(_TENSION_RATES)}, got {self.tension_rate!r}"
                )

    feedthrough = True

    def declare_ports(self):
        robot = self.robot = check_model(self.params.robot, CableRobot)
        n, c = robot.n_dof, robot.n_cables
        p, drive = self.params, robot.drive
        self.k_t = drive.cable_per_motor_angle
        self.stiffness_ea = robot.cable.axial_stiffness
        self.inertia = drive.motor_inertia if p.motor_inertia_estimate is None else p.motor_inertia_estimate
        self.damping = drive.motor_damping if p.motor_damping_estimate is None else p.motor_damping_estimate
        self.torque_max = drive.motor_torque_max
        self.q0 = broadcast(p.q0, n)
        length0 = robot.cable_lengths(self.q0)
        #: the plant's pretension free lengths λ0 = EA·L(q0)/(EA + t_min) (m; each cable's own t_min)
        self.lambda0 = self.stiffness_ea * length0 / (self.stiffness_ea + robot.tension_bounds()[0])
        drives = robot.drives
        m = len(drives)
        self.gain_lambda = broadcast(p.Lambda_m, m)
        self.gain_k = broadcast(p.K_m, m)
        first = [cables[0] for cables in drives]
        self._drive_cables = np.full((m, max(len(cables) for cables in drives)), -1, dtype=np.int64)
        for d, cables in enumerate(drives):
            self._drive_cables[d, :len(cables)] = cables
        self._per_drive = np.array([self.lambda0[first], self.gain_lambda, self.gain_k,
                                    [float(len(cables)) for cables in drives]])
        self._difference = p.tension_rate == "difference"
        self._scalars = np.array([self.stiffness_ea, self.k_t, self.inertia, self.damping, self.torque_max])
        self._state = np.zeros((6, m))
        self._cable_state = np.zeros((2, c))  #: L(q_d) and J_L(q_d) q̇_d per cable, written by the robot model
        self._cable_state_into = robot.cable_state_into
        self._cable_state_kernel = robot.cable_state_kernel()
        return (
            Port("tension_desired", c, "N", "desired cable tensions t_d"),
            Port("q_desired", n, robot.position_unit, "desired position q_d"),
            Port("qd_desired", n, robot.velocity_unit, "desired velocity"),
            Port("motor_angle", m, "rad", "measured motor angles θ_m"),
            Port("motor_velocity", m, "rad/s", "measured motor velocities"),
        ), (
            Port("motor_torque", m, "N.m", "motor torque command, saturated"),
            Port("motor_angle_error", m, "rad", "e_m = θ_m − θ_m,d"),
        )

    def desired_motor_angle(self, tension: np.ndarray, q_desired: np.ndarray) -> np.ndarray:
        """θ_m,d (rad) for desired tensions and pose (the law's first two lines; for checks)."""
        c = self.robot.n_cables
        cable_state, out = np.zeros((2, c)), np.zeros(c)
        q_desired = np.ascontiguousarray(q_desired, dtype=float)
        self._cable_state_into(q_desired, np.zeros_like(q_desired), cable_state)
        _desired_angles(np.ascontiguousarray(tension, dtype=float), cable_state[0], self.lambda0, self.stiffness_ea,
                        self.k_t, out)
        return out

    def initialize(self, t0: float) -> None:
        self._first = True
        self._state[:] = 0.0
        self._cable_state[:] = 0.0
        for array in self.outputs.values():
            array[:] = 0.0
        inputs = self.inputs  # final here: the orchestrator has aliased the connected inputs
        self._compiled = None
        if self._cable_state_kernel is not None:
            kernel, model = self._cable_state_kernel
            self._compiled = (CompiledStep(kernel, (inputs["q_desired"], inputs["qd_desired"], *model,
                                                    self._cable_state)),
                              CompiledStep(_motor_step, self._law_arguments(DT, False)))

    def _law_arguments(self, dt, first: bool) -> tuple:
        inputs = self.inputs
        return (inputs["tension_desired"], inputs["motor_angle"], inputs["motor_velocity"], self._drive_cables,
                self._per_drive, self._cable_state, self._state, self._scalars, dt, first, self._difference,
                self.output_buffer)

    def step(self, t: float, dt: float) -> None:
        inputs = self.inputs
        self._cable_state_into(inputs["q_desired"], inputs["qd_desired"], self._cable_state)
        _motor_step(*self._law_arguments(dt, self._first))
        self._first = False

    def compiled_step(self) -> tuple[CompiledStep, ...] | None:
        """The cable state's kernel (when the robot has one) and the law's, after the first step."""
        return None if self._first else self._compiled
