"""Inner tension loop of a cascade (the KNTU paper's Fig. 3, ``docs/cable_layer.md``): desired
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

from cdrm_cosim.blocks.base import Port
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
        self.outputs["motor_torque"][:] = 0.0

    def step(self, t: float, dt: float) -> None:
        p, inputs = self.params, self.inputs
        if self._dt != dt:
            time_constant = p.lag_time
            self._a, self._b, self._c, self._d, self.discrete = discretise(
                (p.gain * time_constant, p.gain), (p.lag_ratio * time_constant, 1.0), dt, p.method)
            self._state = np.zeros((self.robot.n_cables, self._a.shape[0]))
            self._dt = dt
        error = inputs["tension_desired"] - inputs["tension_measured"]
        lag = self._state @ self._c + self._d * error
        self._state[:] = self._state @ self._a.T + np.outer(error, self._b)
        torque = self._k_t * inputs["tension_desired"] + lag - p.damping * inputs["motor_velocity"]
        np.clip(torque, -self._limit, self._limit, out=self.outputs["motor_torque"])
