"""The LCDR's two position controllers (Alikhani & Vali, ``docs/families/lcdr.md``): the wrench w the
cables should apply, J t = w, from the nominal model M̂ Ẍ + Ĝ (Eq. 2).

Both are feed-through blocks with the same ports and one numba call per step:

    inputs   x[3], xd[3]                                measured position (m) and velocity (m/s)
             x_desired[3], xd_desired[3], xdd_desired[3]
    outputs  wrench[6]          w = (force N, moment about P_m N·m) for the tension distribution
             position_error[3]  e = X − X_d (m)
             surface[3]         the sliding variable s (m/s); for the PID, for comparison,
                                ė + (K_p/K_d) e + (K_i/K_d) ∫e (the PID's feedback over K_d)

``lcdr_computed_torque`` (the paper's baseline, its ref. [5]), per axis:
    w_f = m̂ (ẍ_d − K_d ė − K_p e − K_i ∫e) + m̂ g ẑ
``lcdr_sliding_mode`` (Eq. 4-9 with the PIID surface):
    s   = ė + Λ₁ e + Λ₂ ∫e + Λ₃ ∫∫e
    w_f = m̂ (ẍ_d − Λ₁ ė − Λ₂ e − Λ₃ ∫e) + m̂ g ẑ − K sat(s/φ)
the equivalent control (ṡ = 0 on the nominal model) plus the reaching term with boundary
layer φ (m/s). With the true mass m, m ṡ = D − K sat(s/φ) + (m̂ − m)(…): outside the layer s
reaches it when K_i ≥ |D_i| + η_i (the paper's Eq. 8 condition with the disturbance bound
δ_i and the reaching margin η_i, both in N); K defaults to δ + η.

Both: the moment rows hold the nominal weight's moment about P_m, r̂_g × m̂ g ẑ (the paper's
M has no rotational inertia, so nothing else enters them). The integrals advance by forward
Euler, ∫e ← ∫e + e·dt, ∫∫e ← ∫∫e + ∫e·dt, at every step before the law uses them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numba import njit

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.compiled import DT, CompiledStep
from cdrm_cosim.blocks.generic._common import broadcast
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from cdrm_cosim.families.lcdr.model import LcdrRobot
from cdrm_cosim.family import check_model
from plant_models.datafiles import ParameterError, checked, non_negative, positive


@njit(cache=True, fastmath=False, error_model="numpy")
def _law_step(x, xd, x_d, xd_d, xdd_d, gains, reaching, integrals, hold, mass, dt, out):
    """One step of either law into ``out`` (wrench[6], position_error[3], surface[3]).

    ``gains`` rows (per axis): the weights of ė, e, ∫e, ∫∫e in the surface s, then of ė, e,
    ∫e in the acceleration correction; ``reaching`` rows: K (N; 0 for none) and φ (m/s);
    ``hold``: the wrench that holds the nominal weight (6)."""
    for i in range(3):
        e = x[i] - x_d[i]
        ed = xd[i] - xd_d[i]
        integrals[0, i] += e * dt
        integrals[1, i] += integrals[0, i] * dt
        s = gains[0, i] * ed + gains[1, i] * e + gains[2, i] * integrals[0, i] + gains[3, i] * integrals[1, i]
        accel = xdd_d[i] - gains[4, i] * ed - gains[5, i] * e - gains[6, i] * integrals[0, i]
        force = mass * accel + hold[i]
        k, phi = reaching[0, i], reaching[1, i]
        if k > 0.0:
            ratio = s / phi
            force -= k * (1.0 if ratio > 1.0 else (-1.0 if ratio < -1.0 else ratio))
        out[i] = force
        out[6 + i] = e
        out[9 + i] = s
    for i in range(3):
        out[3 + i] = hold[3 + i]


class _ForceLaw(PythonBlock):
    """The ports and the step of both laws; a subclass sets ``_gains`` and ``_reaching``."""

    feedthrough = True

    def _law(self) -> tuple[np.ndarray, np.ndarray]:
        """(gains 7 × 3, reaching 2 × 3) of the law (see :func:`_law_step`)."""
        raise NotImplementedError

    def declare_ports(self):
        robot = self.robot = check_model(self.params.robot, LcdrRobot)
        self._gains, self._reaching = self._law()
        self._integrals = np.zeros((2, 3))
        self._hold = robot.gravity_wrench()
        m, mps, mps2 = robot.position_unit, robot.velocity_unit, robot.acceleration_unit
        return (
            Port("x", 3, m, "measured position"), Port("xd", 3, mps, "measured velocity"),
            Port("x_desired", 3, m), Port("xd_desired", 3, mps), Port("xdd_desired", 3, mps2),
        ), (  # in the order the kernel writes them into the output buffer
            Port("wrench", 6, robot.force_unit, "wrench the cables should apply (about P_m)"),
            Port("position_error", 3, m, "e = X − X_d"),
            Port("surface", 3, mps, "sliding variable s"),
        )

    def initialize(self, t0: float) -> None:
        self._integrals[:] = 0.0
        inputs = self.inputs  # final here: the orchestrator has aliased the connected inputs
        self._inputs = tuple(inputs[name] for name in ("x", "xd", "x_desired", "xd_desired", "xdd_desired"))
        for array in self.outputs.values():
            array[:] = 0.0

        self._compiled = CompiledStep(_law_step, self._arguments(DT))

    def _arguments(self, dt) -> tuple:
        return (*self._inputs, self._gains, self._reaching, self._integrals, self._hold, self.robot.mass, dt,
                self.output_buffer)

    def step(self, t: float, dt: float) -> None:
        _law_step(*self._arguments(dt))

    def compiled_step(self) -> CompiledStep:
        return self._compiled


def _three(key: str, values: tuple[float, ...]) -> np.ndarray:
    if len(values) not in (1, 3):
        raise ParameterError(key, f"must have 1 or 3 entries, got {len(values)}")
    return broadcast(values, 3)


@register_block("lcdr_computed_torque")
class LcdrComputedTorque(_ForceLaw):
    """PID computed torque, the paper's baseline; see the module docstring."""

    @dataclass(frozen=True)
    class Parameters:
        robot: str = "lcdr"  #: nominal robot file
        K_p: tuple[float, ...] = checked(non_negative, default=(400.0,))  #: 1/s², 1 or 3 entries
        K_i: tuple[float, ...] = checked(non_negative, default=(1000.0,))  #: 1/s³
        K_d: tuple[float, ...] = checked(positive, default=(40.0,))  #: 1/s

        def __post_init__(self):
            check_model(self.robot, LcdrRobot)
            for key in ("K_p", "K_i", "K_d"):
                _three(key, getattr(self, key))

    def _law(self):
        p = self.params
        kp, ki, kd = _three("K_p", p.K_p), _three("K_i", p.K_i), _three("K_d", p.K_d)
        gains = np.array([np.ones(3), kp / kd, ki / kd, np.zeros(3), kd, kp, ki])
        return gains, np.zeros((2, 3))


@register_block("lcdr_sliding_mode")
class LcdrSlidingMode(_ForceLaw):
    """Sliding mode with the PIID surface (Eq. 4-9); see the module docstring."""

    @dataclass(frozen=True)
    class Parameters:
        robot: str = "lcdr"  #: nominal robot file
        Lambda_1: tuple[float, ...] = checked(non_negative, default=(40.0,))  #: 1/s, 1 or 3 entries
        Lambda_2: tuple[float, ...] = checked(non_negative, default=(400.0,))  #: 1/s²
        Lambda_3: tuple[float, ...] = checked(non_negative, default=(1000.0,))  #: 1/s³
        disturbance_bound: tuple[float, ...] = checked(non_negative, default=(10.0,))  #: δ (N)
        eta: tuple[float, ...] = checked(non_negative, default=(2.0,))  #: η (N), reaching margin
        K: Optional[tuple[float, ...]] = checked(non_negative, default=None)  #: N; default δ + η
        phi: tuple[float, ...] = checked(positive, default=(0.05,))  #: boundary layer (m/s)

        def __post_init__(self):
            check_model(self.robot, LcdrRobot)
            for key in ("Lambda_1", "Lambda_2", "Lambda_3", "disturbance_bound", "eta", "phi"):
                _three(key, getattr(self, key))
            if self.K is not None:
                _three("K", self.K)

    def _law(self):
        p = self.params
        l1, l2, l3 = _three("Lambda_1", p.Lambda_1), _three("Lambda_2", p.Lambda_2), _three("Lambda_3", p.Lambda_3)
        k = _three("disturbance_bound", p.disturbance_bound) + _three("eta", p.eta) if p.K is None else _three("K", p.K)
        gains = np.array([np.ones(3), l1, l2, l3, l1, l2, l3])
        return gains, np.array([k, _three("phi", p.phi)])
