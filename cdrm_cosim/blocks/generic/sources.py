"""Reference sources: no inputs, outputs ``q``, ``qd``, ``qdd`` (position, velocity,
acceleration at t; units of the parameters, e.g. m or rad, per s, per s²). Feed-through
(outputs are for the step's own time t); their values after ``initialize(t0)`` are those at t0.

Element-wise parameters are lists of 1 entry (broadcast) or n entries; ``size`` (optional)
fixes n, otherwise n is the longest list's length (see ``_common``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from numba import njit

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.compiled import CompiledStep, T
from cdrm_cosim.blocks.generic._common import ParameterError, broadcast, element_count
from cdrm_cosim.blocks.python_block import PythonBlock, register_block
from plant_models.datafiles import checked, length, non_negative, positive
from cdrm_cosim.trajectories import QuinticTrajectory


class _Source(PythonBlock):
    """A source evaluating ``_evaluate(t, q, qd, qdd)`` at the step's time t."""

    feedthrough = True
    _element_names: tuple[str, ...] = ()

    def element_count(self) -> int:
        return element_count(self.params, self._element_names, getattr(self.params, "size", None))

    def declare_ports(self):
        n = self.element_count()
        return (), (
            Port("q", n, description="position at t"),
            Port("qd", n, description="velocity at t (per s)"),
            Port("qdd", n, description="acceleration at t (per s²)"),
        )

    def __init__(self, name: str, period_ns: int, params) -> None:
        super().__init__(name, period_ns, params)
        self._prepare()
        self._compiled: CompiledStep | None = None  #: the compiled step, made when first asked for

    def _prepare(self) -> None:
        """Precompute arrays from the parameters (called once at construction)."""

    def initialize(self, t0: float) -> None:
        self.step(t0, 0.0)

    def step(self, t: float, dt: float) -> None:
        self._evaluate(t, self.outputs["q"], self.outputs["qd"], self.outputs["qdd"])

    def _evaluate(self, t: float, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> None:
        raise NotImplementedError


@register_block("quintic")
class QuinticSource(_Source):
    """Quintic rest-to-rest motion (:class:`~cdrm_cosim.trajectories.QuinticTrajectory`):

    q(t) = start + (end - start)·(10σ³ - 15σ⁴ + 6σ⁵), σ = (t - t_start)/duration clipped to
    [0, 1]; zero velocity and acceleration at both ends, ``start`` before t_start, ``end`` after.
    """

    @dataclass(frozen=True)
    class Parameters:
        start: tuple[float, ...]  #: initial position (m or rad), 1 or n entries
        end: tuple[float, ...]  #: final position, 1 or n entries
        duration: float = checked(positive)  #: motion time (s)
        t_start: float = 0.0  #: motion begins (s)
        size: Optional[int] = checked(positive, default=None)

        def __post_init__(self):
            element_count(self, ("start", "end"), self.size)

    _element_names = ("start", "end")

    def _prepare(self) -> None:
        n = self.element_count()
        p = self.params
        self._trajectory = QuinticTrajectory(broadcast(p.start, n), broadcast(p.end, n), p.duration, p.t_start)

    def _evaluate(self, t, q, qd, qdd):
        self._trajectory.evaluate_into(t, q, qd, qdd)

    def compiled_step(self) -> CompiledStep:
        if self._compiled is None:
            self._compiled = CompiledStep(self._trajectory.kernel, self._trajectory.kernel_arguments(T, *self.outputs.values()))
        return self._compiled


@register_block("exponential")
class ExponentialSource(_Source):
    """First-order exponential approach, optionally followed by an exponential return
    (the KNTU experiment: x_d = 0.2(1 - e^(-0.25 t)) for t < 30 s, 0.2 e^(-0.25 (t - 30)) after).

    With τ = t - t_start, A = amplitude, r = rate (1/s), h = hold_time (s):

    - τ < 0:              q = offset, qd = qdd = 0
    - 0 ≤ τ < h (or no h): q = offset + A(1 - e^(-rτ)),  qd = A r e^(-rτ),  qdd = -A r² e^(-rτ)
    - τ ≥ h:              q = offset + A e^(-r(τ - h)),  qd = -A r e^(-r(τ - h)),  qdd = A r² e^(-r(τ - h))

    At τ = h the position jumps by A e^(-rh) (small when r h ≫ 1), as in Babaghasabha et al.'s x motion.
    """

    @dataclass(frozen=True)
    class Parameters:
        amplitude: tuple[float, ...]  #: A, final value of the rise (m or rad)
        rate: tuple[float, ...] = checked(positive)  #: r (1/s)
        offset: tuple[float, ...] = (0.0,)  #: value before t_start and asymptote of the decay
        t_start: float = 0.0  #: s
        hold_time: Optional[float] = checked(positive, default=None)  #: h, s after t_start
        size: Optional[int] = checked(positive, default=None)

        def __post_init__(self):
            element_count(self, ("amplitude", "rate", "offset"), self.size)

    _element_names = ("amplitude", "rate", "offset")

    def _prepare(self) -> None:
        n = self.element_count()
        p = self.params
        self._a, self._r, self._offset = (broadcast(v, n) for v in (p.amplitude, p.rate, p.offset))
        self._hold = math.inf if p.hold_time is None else p.hold_time
        self._rows = self.output_buffer.reshape(3, n)  #: q, qd, qdd as rows of the output buffer

    def step(self, t: float, dt: float) -> None:
        _exponential_into(t, self.params.t_start, self._hold, self._a, self._r, self._offset, self._rows)

    def compiled_step(self) -> CompiledStep:
        if self._compiled is None:
            self._compiled = CompiledStep(_exponential_into, (T, self.params.t_start, self._hold, self._a, self._r,
                                                              self._offset, self._rows))
        return self._compiled


@njit(cache=True, error_model="numpy")
def _exponential_into(t, t_start, hold, amplitude, rate, offset, rows):
    """The exponential source's q, qd, qdd at τ = t − t_start into ``rows`` (3 × n)."""
    tau = t - t_start
    for i in range(amplitude.shape[0]):
        if tau < 0.0:
            rows[0, i], rows[1, i], rows[2, i] = offset[i], 0.0, 0.0
        elif tau < hold:
            decay = amplitude[i] * math.exp(-rate[i] * tau)
            rows[0, i] = offset[i] + amplitude[i] - decay
            rows[1, i] = rate[i] * decay
            rows[2, i] = -rate[i] * rate[i] * decay
        else:
            decay = amplitude[i] * math.exp(-rate[i] * (tau - hold))
            rows[0, i] = offset[i] + decay
            rows[1, i] = -rate[i] * decay
            rows[2, i] = rate[i] * rate[i] * decay


@register_block("sinusoid")
class SinusoidSource(_Source):
    """q = offset + A sin(2π f t + φ), qd = 2π f A cos(2π f t + φ), qdd = -(2π f)² A sin(2π f t + φ)
    for t < t_end (if given); q = offset, qd = qdd = 0 from t_end on (KNTU: φ_d = (π/9) sin(πt/20)
    for t < 40 s, 0 after: amplitude π/9, frequency 0.025 Hz, t_end 40). ``amplitude`` and
    ``offset`` can be changed by a scenario event (the LCDR's disturbance is switched on so).

    ``ramp`` = T_r > 0 starts the motion from rest: the sinusoid runs on a warped time τ(t)
    whose rate rises smoothly from 0 to 1 over T_r, τ'(t) = 3s² − 2s³ with s = t/T_r, so
    τ(t) = T_r (s³ − s⁴/2) for t < T_r and τ = t − T_r/2 after (the path then lags by T_r/2);
    q = offset + A sin(ωτ + φ), qd = ωA cos(ωτ + φ) τ', qdd = −ω²A sin(ωτ + φ) τ'² + ωA cos(ωτ + φ) τ''
    with τ'' = 6 s (1 − s)/T_r: velocity and acceleration start at 0 and stay continuous."""

    @dataclass(frozen=True)
    class Parameters:
        amplitude: tuple[float, ...]  #: A (m or rad)
        frequency: tuple[float, ...] = checked(non_negative)  #: f (Hz)
        phase: tuple[float, ...] = (0.0,)  #: φ (rad)
        offset: tuple[float, ...] = (0.0,)
        t_end: Optional[float] = None  #: s; output = offset from then on
        ramp: float = checked(non_negative, default=0.0)  #: T_r (s): start from rest over T_r; 0: at once
        size: Optional[int] = checked(positive, default=None)

        def __post_init__(self):
            element_count(self, ("amplitude", "frequency", "phase", "offset"), self.size)

    _element_names = ("amplitude", "frequency", "phase", "offset")

    def _prepare(self) -> None:
        n = self.element_count()
        p = self.params
        self._a, self._f, self._phase, self._offset = (
            broadcast(v, n) for v in (p.amplitude, p.frequency, p.phase, p.offset)
        )
        self._omega = 2.0 * math.pi * self._f
        self._t_end = math.inf if p.t_end is None else p.t_end
        self._rows = self.output_buffer.reshape(3, n)  #: q, qd, qdd as rows of the output buffer

    def step(self, t: float, dt: float) -> None:
        _sinusoid_into(t, self._t_end, self.params.ramp, self._a, self._omega, self._phase, self._offset, self._rows)

    def compiled_step(self) -> CompiledStep:
        if self._compiled is None:
            self._compiled = CompiledStep(_sinusoid_into, (T, self._t_end, self.params.ramp, self._a, self._omega,
                                                           self._phase, self._offset, self._rows))
        return self._compiled

    def set_parameter(self, name: str, value) -> None:
        """Change ``amplitude`` or ``offset`` (scalar or n values) during the run."""
        if name not in ("amplitude", "offset"):
            super().set_parameter(name, value)
        {"amplitude": self._a, "offset": self._offset}[name][:] = value


@njit(cache=True, error_model="numpy")
def _sinusoid_into(t, t_end, ramp, amplitude, omega, phase, offset, rows):
    """The sinusoid source's q, qd, qdd at t into ``rows`` (3 × n), on the warped time τ(t) of
    a ``ramp`` > 0 (s) or on t itself."""
    if ramp > 0.0 and t < ramp:
        s = t / ramp
        tau, rate, rate_d = ramp * s * s * s * (1.0 - 0.5 * s), s * s * (3.0 - 2.0 * s), 6.0 * s * (1.0 - s) / ramp
    else:
        tau, rate, rate_d = t - 0.5 * ramp, 1.0, 0.0
    for i in range(amplitude.shape[0]):
        if t >= t_end:
            rows[0, i], rows[1, i], rows[2, i] = offset[i], 0.0, 0.0
        elif ramp > 0.0:
            angle = omega[i] * tau + phase[i]
            sine, cosine = amplitude[i] * math.sin(angle), omega[i] * amplitude[i] * math.cos(angle)
            rows[0, i] = offset[i] + sine
            rows[1, i] = cosine * rate
            rows[2, i] = -omega[i] * omega[i] * sine * rate * rate + cosine * rate_d
        else:
            angle = omega[i] * t + phase[i]
            sine = amplitude[i] * math.sin(angle)
            rows[0, i] = offset[i] + sine
            rows[1, i] = omega[i] * amplitude[i] * math.cos(angle)
            rows[2, i] = -omega[i] * omega[i] * sine


_PLANE_AXES = {  # normal axis → (e1, e2), right-handed: e1 × e2 = normal
    "x": (np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])),
    "y": (np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])),
    "z": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])),
}


@register_block("circle")
class CircleSource(_Source):
    """A circle of radius R about ``centre`` in the plane normal to axis ``normal``
    (``"z"``: the XY plane, e1 = x, e2 = y; ``"x"``: e1 = y, e2 = z; ``"y"``: e1 = z, e2 = x).
    Outputs of size 3 (m, m/s, m/s²):

        θ = start_angle + β(τ),  τ = clip(t - t_start, 0, duration)
        q   = c + R (cos θ e1 + sin θ e2)
        qd  = R β' (-sin θ e1 + cos θ e2)
        qdd = R β'' (-sin θ e1 + cos θ e2) - R β'² (cos θ e1 + sin θ e2)

    β(τ) = rate·τ (constant angular rate, rad/s), or the polynomial Σ_k coefficients[k] τ^k
    (coefficients from τ⁰ up; LCDR: [0, 0, 0, 0.5026, -0.1508, 0.0121] over 5 s).
    β' = β'' = 0 outside [t_start, t_start + duration] (the point rests there).
    """

    @dataclass(frozen=True)
    class Parameters:
        centre: tuple[float, ...] = checked(length(3))  #: m
        radius: float = checked(positive)  #: m
        normal: str = "z"  #: plane normal axis: "x", "y" or "z"
        start_angle: float = 0.0  #: θ at β = 0 (rad), measured from e1 towards e2
        rate: Optional[float] = None  #: constant β' (rad/s); or give coefficients
        coefficients: Optional[tuple[float, ...]] = None  #: β polynomial, τ⁰ first (rad, rad/s^k)
        t_start: float = 0.0  #: s
        duration: Optional[float] = checked(positive, default=None)  #: s; unbounded if absent

        def __post_init__(self):
            if self.normal not in _PLANE_AXES:
                raise ParameterError("normal", f'must be "x", "y" or "z", got {self.normal!r}')
            if (self.rate is None) == (self.coefficients is None):
                raise ParameterError("rate", "give exactly one of rate and coefficients")
            if self.coefficients is not None and len(self.coefficients) == 0:
                raise ParameterError("coefficients", "must have at least one entry")

    def element_count(self) -> int:
        return 3

    def _prepare(self) -> None:
        p = self.params
        e1, e2 = _PLANE_AXES[p.normal]
        beta = np.polynomial.Polynomial((0.0, p.rate) if p.rate is not None else p.coefficients)
        #: rows: β, β', β'' coefficients (τ⁰ first, zero-padded), then centre, e1, e2
        n = len(beta.coef)
        self._table = np.zeros((6, max(n, 3)))
        for row, polynomial in enumerate((beta, beta.deriv(1), beta.deriv(2))):
            self._table[row, :len(polynomial.coef)] = polynomial.coef
        self._table[3, :3], self._table[4, :3], self._table[5, :3] = p.centre, e1, e2
        self._window = np.array([p.t_start, math.inf if p.duration is None else p.duration, p.start_angle, p.radius])
        self._rows = self.output_buffer.reshape(3, 3)  #: q, qd, qdd as rows of the output buffer

    def step(self, t: float, dt: float) -> None:
        _circle_into(t, self._table, self._window, self._rows)

    def compiled_step(self) -> CompiledStep:
        if self._compiled is None:
            self._compiled = CompiledStep(_circle_into, (T, self._table, self._window, self._rows))
        return self._compiled


@njit(cache=True, error_model="numpy")
def _horner(coefficients, tau):
    value = 0.0
    for k in range(coefficients.shape[0] - 1, -1, -1):
        value = value * tau + coefficients[k]
    return value


@njit(cache=True, error_model="numpy")
def _circle_into(t, table, window, rows):
    """The circle source's q, qd, qdd at t into ``rows`` (3 × 3) (``table`` and ``window`` as
    :meth:`CircleSource._prepare` builds them)."""
    tau = t - window[0]
    moving = 0.0 <= tau <= window[1]
    if tau < 0.0:
        tau = 0.0
    elif tau > window[1]:
        tau = window[1]
    theta = window[2] + _horner(table[0], tau)
    rate = _horner(table[1], tau) if moving else 0.0
    accel = _horner(table[2], tau) if moving else 0.0
    radius, c, s = window[3], math.cos(theta), math.sin(theta)
    for i in range(3):
        radial = c * table[4, i] + s * table[5, i]
        tangent = -s * table[4, i] + c * table[5, i]
        rows[0, i] = table[3, i] + radius * radial
        rows[1, i] = radius * rate * tangent
        rows[2, i] = radius * accel * tangent - radius * rate * rate * radial
