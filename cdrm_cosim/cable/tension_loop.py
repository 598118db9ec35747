"""Inner tension loop of a cascade (Babaghasabha et al.'s Fig. 3, ``docs/cable_layer.md``): desired
and measured cable tensions → motor torques, for robots whose plant has drives.

Block type ``"tension_loop"``, feed-through. Per cable, with e = t_d − t_m (N):

    τ_m = sat(k_t t_d + C(s) e − K_v θ̇_m),   C(s) = K (T s + 1)/(α T s + 1)

k_t t_d is the feed-forward that holds t_d at rest (k_t = r_d/n), C(s) a lag compensator
(α > 1: gain K at low frequency, K/α at high frequency, the phase lag between 1/(αT) and
1/T) designed in continuous time and discretised at the block's period with python-control
(``method``, default Tustin), and K_v θ̇_m active damping of the motor-cable resonance
(the drum on the elastic cable is an undamped oscillator that tension feedback alone only
stiffens). Saturation at ±motor_torque_max of the robot's ``[drive]``.

    inputs   tension_desired[c] (N), tension_measured[c] (N, load cells), motor_velocity[c] (rad/s)
    outputs  motor_torque[c] (N·m)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.compiled import CompiledStep
from cdrm_cosim.blocks.generic.transfer_function import METHODS, discretise
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from cdrm_cosim.cable.protocol import CableRobot
from cdrm_cosim.family import check_model
from plant_models.datafiles import ParameterError, checked, non_negative, positive


@register_block("tension_loop")
class TensionLoop(PythonBlock):
    """Desired vs measured tension → motor torque through a lag compensator; see the module docstring."""

    @dataclass(frozen=True)
    class Parameters:
        robot: str  #: nominal robot file ([drive])
        gain: float = checked(non_negative, default=0.0)  #: K (N·m per N of tension error)
        lag_time: float = checked(positive, default=0.05)  #: T (s)
        lag_ratio: float = checked(positive, default=10.0)  #: α (> 1 for a lag)
        damping: float = checked(non_negative, default=0.0)  #: K_v (N·m·s/rad)
        method: str = "tustin"  #: c2d method

        def __post_init__(self):
            check_model(self.robot, CableRobot)
            if self.method not in METHODS:
                raise ParameterError("method", f"must be one of {', '.join(METHODS)}, got {self.method!r}")

    feedthrough = True

    def declare_ports(self):
        robot = self.robot = check_model(self.params.robot, CableRobot)
        c = robot.n_cables
        self._k_t, self._limit = robot.drive.cable_per_motor_angle, robot.drive.motor_torque_max
        return (
            Port("tension_desired", c, "N"), Port("tension_measured", c, "N"), Port("motor_velocity", c, "rad/s"),
        ), (Port("motor_torque", c, "N.m", "motor torque command, saturated"),)

    def initialize(self, t0: float) -> None:
        self._dt = None
        self._compiled = None
        self.outputs["motor_torque"][:] = 0.0

    def step(self, t: float, dt: float) -> None:
        p, inputs = self.params, self.inputs
        if self._dt != dt:
            time_constant = p.lag_time
            a, b, c, d, self.discrete = discretise(
                (p.gain * time_constant, p.gain), (p.lag_ratio * time_constant, 1.0), dt, p.method)
            self._realisation = (np.ascontiguousarray(a), np.ascontiguousarray(b), np.ascontiguousarray(c), d)
            self._state = np.zeros((self.robot.n_cables, a.shape[0]))
            self._dt = dt
            self._compiled = CompiledStep(_tension_loop_step, (
                inputs["tension_desired"], inputs["tension_measured"], inputs["motor_velocity"], *self._realisation,
                self._state, self._k_t, p.damping, self._limit, self.outputs["motor_torque"]))
        self._compiled.kernel(*self._compiled.args)

    def compiled_step(self) -> CompiledStep | None:
        """The law's kernel, once the first step has discretised the lag for its step."""
        return self._compiled


@njit(cache=True, fastmath=False, error_model="numpy")
def _tension_loop_step(desired, measured, velocity, a, b, c, d, state, k_t, damping, limit, torque):
    """τ_m = sat(k_t t_d + C(z) e − K_v θ̇_m) per cable, the lag's state advanced by e (one call)."""
    n = a.shape[0]
    scratch = np.empty(n)
    for i in range(desired.shape[0]):
        error = desired[i] - measured[i]
        lag = d * error
        for k in range(n):
            lag += c[k] * state[i, k]
        for k in range(n):
            value = b[k] * error
            for j in range(n):
                value += a[k, j] * state[i, j]
            scratch[k] = value
        for k in range(n):
            state[i, k] = scratch[k]
        u = k_t * desired[i] + lag - damping * velocity[i]
        torque[i] = limit if u > limit else (-limit if u < -limit else u)
