"""Discrete PID controller, element-wise, with output limits and anti-windup."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from numba import njit

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.compiled import DT, CompiledStep
from cdrm_cosim.blocks.generic._common import ParameterError, broadcast, check_bounds, element_count
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from plant_models.datafiles import checked, non_negative, positive

_ANTI_WINDUP = ("conditional", "back_calculation", "none")


@register_block("pid")
class PID(PythonBlock):
    """Per element i (inputs ``reference`` r, ``measurement`` y; output ``command`` u), at the
    step k (time t_k, period dt = the ``dt`` of the step):

        e_k   = r_k - y_k
        d_k   = (T_f d_(k-1) + y_k - y_(k-1)) / (T_f + dt)      derivative of the *measurement*
                (backward Euler of T_f ḋ + d = ẏ; T_f = 0: plain difference (y_k - y_(k-1))/dt;
                 y_(-1) = y_0 so the first step has no derivative kick)
        v_k   = kp e_k + I_k - kd d_k                            unsaturated command
        u_k   = clip(v_k, lower, upper)
        I_(k+1) = I_k + dt·ki·e_k  (forward Euler; I_0 = 0)   anti-windup by ``anti_windup``:
          "conditional"      (default, conditional integration / clamping): the update is skipped
                             for element i when v_k > upper and ki·e_k > 0, or v_k < lower and
                             ki·e_k < 0 (the error would drive it further into saturation);
          "back_calculation": I_(k+1) = I_k + dt·(ki·e_k + (u_k - v_k)/tracking_time);
          "none"            : no anti-windup.

    The integral I is kept in command units (ki already applied), so a gain change during the run
    (``set_parameter``) does not bump the command. Gains kp (command/error), ki (command/(error·s)),
    kd (command·s/error), limits and T_f (s) are element-wise lists of 1 entry (broadcast to all
    n elements) or n entries; n = ``size`` or the longest list. Feed-through: u_k uses r_k, y_k.
    """

    @dataclass(frozen=True)
    class Parameters:
        kp: tuple[float, ...] = (0.0,)
        ki: tuple[float, ...] = (0.0,)
        kd: tuple[float, ...] = (0.0,)
        lower: tuple[float, ...] = (-math.inf,)  #: command lower limit
        upper: tuple[float, ...] = (math.inf,)  #: command upper limit
        derivative_filter: tuple[float, ...] = checked(non_negative, default=(0.0,))  #: T_f (s)
        anti_windup: str = "conditional"  #: "conditional", "back_calculation" or "none"
        tracking_time: Optional[float] = checked(positive, default=None)  #: T_t (s), back-calculation
        size: Optional[int] = checked(positive, default=None)

        def __post_init__(self):
            n = element_count(self, PID._element_names, self.size)
            check_bounds(self.lower, self.upper, n)
            if self.anti_windup not in _ANTI_WINDUP:
                raise ParameterError("anti_windup", f"must be one of {', '.join(_ANTI_WINDUP)}, got {self.anti_windup!r}")
            if self.anti_windup == "back_calculation" and self.tracking_time is None:
                raise ParameterError("tracking_time", 'required when anti_windup = "back_calculation"')

    _element_names = ("kp", "ki", "kd", "lower", "upper", "derivative_filter")
    feedthrough = True
    #: the set point and the measurement are in one unit (:mod:`cdrm_cosim.loading.signal_units`)
    shared_unit_ports = (("reference", "measurement"),)

    def declare_ports(self):
        n = element_count(self.params, self._element_names, self.params.size)
        self.size = n
        for name in self._element_names:
            setattr(self, "_" + name, broadcast(getattr(self.params, name), n))
        return (
            Port("reference", n, description="set point r"),
            Port("measurement", n, description="measured value y"),
        ), (Port("command", n, description="u = clip(kp e + I - kd dy/dt, lower, upper)"),)

    def initialize(self, t0: float) -> None:
        n = self.size
        self._integral = np.zeros(n)
        self._derivative = np.zeros(n)
        self._previous = np.zeros(n)
        self._first = True
        self.outputs["command"][:] = 0.0
        self._compiled = CompiledStep(_pid_step, self._arguments(DT))

    def _arguments(self, dt) -> tuple:
        """The kernel's arguments for a step of ``dt``."""
        return (self.inputs["reference"], self.inputs["measurement"], self.outputs["command"], self._previous,
                self._derivative, self._integral, self._kp, self._ki, self._kd, self._derivative_filter, self._lower,
                self._upper, dt, _ANTI_WINDUP.index(self.params.anti_windup), self.params.tracking_time or 1.0)

    def step(self, t: float, dt: float) -> None:
        if self._first:
            self._previous[:] = self.inputs["measurement"]
            self._first = False
        _pid_step(*self._arguments(dt))

    def compiled_step(self) -> CompiledStep | None:
        """The kernel, once the first step has set the previous measurement."""
        return None if self._first else self._compiled

    def set_parameter(self, name: str, value) -> None:
        """Change ``kp``, ``ki``, ``kd``, ``lower`` or ``upper`` (scalar or n values) during the run."""
        if name not in ("kp", "ki", "kd", "lower", "upper"):
            super().set_parameter(name, value)
        getattr(self, "_" + name)[:] = value


@njit(cache=True)
def _pid_step(r, y, u, previous, derivative, integral, kp, ki, kd, tf, lower, upper, dt, mode, tracking_time):
    """One step of the law in :class:`PID`'s docstring, element by element, in place.
    ``mode`` indexes ``_ANTI_WINDUP``: 0 conditional, 1 back-calculation, 2 none."""
    for i in range(r.shape[0]):
        error = r[i] - y[i]
        derivative[i] = (tf[i] * derivative[i] + (y[i] - previous[i])) / (tf[i] + dt)
        previous[i] = y[i]
        unsaturated = kp[i] * error + integral[i] - kd[i] * derivative[i]
        u[i] = min(max(unsaturated, lower[i]), upper[i])
        increment = dt * ki[i] * error
        if mode == 0:
            if (unsaturated > upper[i] and increment > 0.0) or (unsaturated < lower[i] and increment < 0.0):
                increment = 0.0
        elif mode == 1:
            increment += dt * (u[i] - unsaturated) / tracking_time
        integral[i] += increment
