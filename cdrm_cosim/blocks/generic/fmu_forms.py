"""The generic blocks as C co-simulation FMUs: one fmugen discrete-time definition
(:data:`plant_models.fmugen.definition.DISCRETE`) per block type and parameter set, built from
the Python block itself, and the block that runs it (``[blocks.X] fmu_form = true``).

Each definition has the block's parameters as FMI parameters (start values: the block's values,
element-wise arrays as ``name[1]..name[n]``; ``period``: the block's period, s), its ports as
discrete inputs and outputs, its state as discrete locals, and the equations of the Python
block's kernel in the same floating-point order: ``outputs_c`` gives the outputs at a
communication point from the state and the inputs set there, ``update_c`` the state at t + dt
(``fmi2DoStep(t, dt)``, dt = the period, else fmi2Error). A feed-through Python block becomes a
:class:`~cdrm_cosim.blocks.fmu_block.FeedthroughFmuBlock` (its outputs declare a dependency on
every input), a non-feed-through one a plain :class:`~cdrm_cosim.blocks.fmu_block.FmuBlock`.

Blocks with a form: ``pid``, ``saturation``, ``transfer_function``, ``unit_delay``, the sources
``quintic``, ``exponential``, ``sinusoid``, ``circle``, and the measurement blocks ``quantizer``,
``latency``, ``sample_hold`` and ``sensor`` without noise (``std`` = 0). ``noise`` (and a noisy
``sensor``) has none: its draws are numpy's PCG64 and ziggurat normals, not reproduced in C.
Infinite limits and times (±inf) are ±DBL_MAX in the FMU (the same on every finite value); the
sources evaluate at the nanosecond clock's time nearest the FMU's (``block_time``), as the
Python sources get it. :func:`fmu_form` names the reason for a block without a form
(:class:`NoFmuForm`).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Callable

import numpy as np

from cdrm_cosim.blocks.fmu_block import FeedthroughFmuBlock, FmuBlock
from cdrm_cosim.blocks.generic import delay, measurement, pid, saturation, sources, transfer_function
from cdrm_cosim.blocks.python_block import PythonBlock
from plant_models.fmugen import PlantDefinition, State, Variable, cached_fmu
from plant_models.fmugen.definition import DISCRETE

#: the equations' check of the step: the discrete equations hold for dt = the block's period
_STEP_CHECK = ('if (fabs(h - P_period) > 1e-9 * P_period) '
               'PLANT_ERROR("step %.17g s differs from the block\'s period %.17g s", h, P_period);')

#: min(max(v, lower), upper) as Python's min and max give it for numbers
_CLIP = ("static double block_clip(double v, double lower, double upper)\n{\n"
         "    const double m = lower > v ? lower : v;\n    return upper < m ? upper : m;\n}\n")


#: the time of the orchestrator's nanosecond clock nearest t: t_ns · 1e-9 as the Python blocks
#: get it (the FMU's own time t0 + dt may differ from it in the last bit)
_TIME = "static double block_time(double t) { return floor(t * 1e9 + 0.5) * 1e-9; }\n"

#: helper functions, pasted into the definitions whose code calls them
_HELPERS = {"block_clip": _CLIP, "block_time": _TIME}


class NoFmuForm(ValueError):
    """The block has no FMU form; the message is the reason (one line)."""


@dataclass(frozen=True)
class Signal:
    """A port or state of a definition: ``name`` of ``size`` elements (unit SI)."""

    name: str
    size: int
    unit: str = ""
    description: str = ""


def _accessors(prefix: str, signals: list[Signal]) -> str:
    """``PREFIX_name_AT(i)`` for every signal: element i (0-based) whatever its size (fmugen's
    own macros take no index for a scalar)."""
    return "".join(f"#define {prefix}_{s.name}_AT(i) {prefix}_{s.name}{'(i)' if s.size > 1 else ''}\n"
                   for s in signals)


@dataclass(frozen=True)
class _Equations:
    """One block's definition in parts (see :func:`_definition`)."""

    parameters: list[tuple[Signal, tuple[float, ...], bool]]  #: (signal, start values, tunable)
    inputs: list[Signal]
    outputs: list[Signal]
    states: list[tuple[Signal, tuple[float, ...]]]  #: (signal, start values)
    outputs_c: str
    update_c: str
    helpers_c: str = ""
    initialize_c: str = ""
    integers: tuple[tuple[str, int, str], ...] = ()  #: Integer parameters (name, value, description)


def _definition(block: PythonBlock, equations: _Equations, feedthrough: bool) -> PlantDefinition:
    """The fmugen definition of a block: its parameters, ``period``, ports and states, and
    ``update_c`` behind the step check."""
    period = block.period_ns * 1e-9  # the dt the orchestrator passes (t_ns * 1e-9 arithmetic)
    variables = [Variable("period", "parameter", "fixed", "s", period, "Sample period (s); every step must be one")]
    for signal, start, tunable in equations.parameters:
        variables.append(Variable(signal.name, "parameter", "tunable" if tunable else "fixed", signal.unit,
                                  start if signal.size > 1 else start[0], signal.description, signal.size))
    for name, value, description in equations.integers:
        variables.append(Variable(name, "parameter", "fixed", start=value, description=description, type="Integer"))
    for signal in equations.inputs:
        variables.append(Variable(signal.name, "input", "discrete", signal.unit, 0.0, signal.description, signal.size))
    for signal in equations.outputs:
        variables.append(Variable(signal.name, "output", "discrete", signal.unit, description=signal.description,
                                  size=signal.size, feedthrough=feedthrough and bool(equations.inputs)))
    states = tuple(State(signal.name, signal.size, signal.unit, start, signal.description)
                   for signal, start in equations.states)
    code = equations.helpers_c + equations.outputs_c + equations.update_c
    accessors = (_accessors("P", [s for s, _start, _tunable in equations.parameters]) + _accessors("U", equations.inputs)
                 + _accessors("Y", equations.outputs) + _accessors("X", [s for s, _start in equations.states]))
    return PlantDefinition(
        name=f"Block_{block.type_name}",
        description=f"cdrm-cosim generic block {block.type_name!r} ({type(block).__name__}) as a discrete-time FMU",
        variables=tuple(variables),
        states=states,
        integrator=DISCRETE,
        helpers_c=accessors + "".join(helper for name, helper in _HELPERS.items() if name in code) + equations.helpers_c,
        outputs_c=equations.outputs_c,
        update_c=_STEP_CHECK + "\n" + equations.update_c,
        initialize_c=equations.initialize_c,
        default_step=period,
    )


def _loop(n: int, body: str) -> str:
    return f"for (int i = 0; i < {n}; ++i) {{\n" + "".join(f"    {line}\n" for line in body.strip().split("\n")) + "}"


def _pid(block: pid.PID) -> tuple[_Equations, bool]:
    n, p = block.size, block.params
    element = [(Signal(name, n, "s" if name == "derivative_filter" else "", f"PID {name} (element-wise)"),
                _finite(getattr(block, "_" + name)), name in ("kp", "ki", "kd", "lower", "upper"))
               for name in block._element_names]
    element.append((Signal("tracking_time", 1, "s", "back-calculation tracking time T_t"), (p.tracking_time or 1.0,),
                    False))
    # the derivative of the measurement at this step, from the state before it (PID's kernel)
    helpers = ("static double pid_derivative(const double *p, const double *u, const double *x, int i)\n{\n"
               "    const double previous = X_first != 0.0 ? U_measurement_AT(i) : X_previous_AT(i);\n"
               "    return (P_derivative_filter_AT(i) * X_derivative_AT(i) + (U_measurement_AT(i) - previous))"
               " / (P_derivative_filter_AT(i) + P_period);\n}\n")
    outputs = _loop(n, """
const double error = U_reference_AT(i) - U_measurement_AT(i);
const double unsaturated = P_kp_AT(i) * error + X_integral_AT(i) - P_kd_AT(i) * pid_derivative(p, u, x, i);
Y_command_AT(i) = block_clip(unsaturated, P_lower_AT(i), P_upper_AT(i));""")
    update = _loop(n, """
const double error = U_reference_AT(i) - U_measurement_AT(i);
const double derivative = pid_derivative(p, u, x, i);
const double unsaturated = P_kp_AT(i) * error + X_integral_AT(i) - P_kd_AT(i) * derivative;
const double command = block_clip(unsaturated, P_lower_AT(i), P_upper_AT(i));
double increment = h * P_ki_AT(i) * error;
X_derivative_AT(i) = derivative;
X_previous_AT(i) = U_measurement_AT(i);
if (P_anti_windup == 0) {
    if ((unsaturated > P_upper_AT(i) && increment > 0.0) || (unsaturated < P_lower_AT(i) && increment < 0.0))
        increment = 0.0;
} else if (P_anti_windup == 1) {
    increment += h * (command - unsaturated) / P_tracking_time;
}
X_integral_AT(i) += increment;""") + "\nX_first = 0.0;"
    return _Equations(
        parameters=element,
        integers=(("anti_windup", pid._ANTI_WINDUP.index(p.anti_windup), "0 conditional, 1 back-calculation, 2 none"),),
        inputs=[Signal("reference", n, description="set point r"), Signal("measurement", n, description="measured value y")],
        outputs=[Signal("command", n, description="u = clip(kp e + I - kd dy/dt, lower, upper)")],
        states=[(Signal("integral", n, description="I (command units)"), (0.0,) * n),
                (Signal("derivative", n, description="filtered derivative of y"), (0.0,) * n),
                (Signal("previous", n, description="y of the previous step"), (0.0,) * n),
                (Signal("first", 1, description="1 before the first step"), (1.0,))],
        outputs_c=outputs, update_c=update, helpers_c=helpers), True


def _saturation(block: saturation.Saturation) -> tuple[_Equations, bool]:
    n = block.outputs["y"].size
    return _Equations(
        parameters=[(Signal("lower", n, description="lower limit (DBL_MAX: none)"), _finite(block._lower), True),
                    (Signal("upper", n, description="upper limit (DBL_MAX: none)"), _finite(block._upper), True)],
        inputs=[Signal("u", n)], outputs=[Signal("y", n, description="u clamped to [lower, upper]")], states=[],
        outputs_c=_loop(n, "Y_y_AT(i) = block_clip(U_u_AT(i), P_lower_AT(i), P_upper_AT(i));"),
        update_c=""), True


def _unit_delay(block: delay.UnitDelay) -> tuple[_Equations, bool]:
    n = block.outputs["y"].size
    initial = tuple(np.broadcast_to(np.asarray(block.params.initial, dtype=float), (n,)))
    return _Equations(
        parameters=[(Signal("initial", n, description="output before the first step"), initial, False)],
        inputs=[Signal("u", n)], outputs=[Signal("y", n, description="u one period earlier")],
        states=[(Signal("held", n, description="u of the previous step"), initial)],
        outputs_c=_loop(n, "Y_y_AT(i) = X_held_AT(i);"),
        update_c=_loop(n, "X_held_AT(i) = U_u_AT(i);"),
        initialize_c=_loop(n, "X_held_AT(i) = P_initial_AT(i);")), False


def _transfer_function(block: transfer_function.TransferFunction) -> tuple[_Equations, bool]:
    """The discrete realisation the Python block makes at its first step (same ``dt``: the
    period), as parameters A (row-major), B, C, D; one state row of p per element."""
    n, prm = block.params.size, block.params
    a, b, c, d, _discrete = transfer_function.discretise(prm.numerator, prm.denominator, block.period_ns * 1e-9,
                                                         prm.method)
    order = a.shape[0]
    parameters = [(Signal("D", 1, description="discrete feed-through"), (d,), False)]
    states = []
    outputs = _loop(n, "Y_y_AT(i) = P_D * U_u_AT(i);")
    update = ""
    if order:
        parameters = [(Signal("A", order * order, description="discrete state matrix, row-major"), tuple(a.ravel()), False),
                      (Signal("B", order, description="discrete input vector"), tuple(b), False),
                      (Signal("C", order, description="discrete output vector"), tuple(c), False)] + parameters
        states = [(Signal("x", n * order, description="state rows, one of p per element"), (0.0,) * (n * order))]
        d_term = " + P_D * U_u_AT(i)" if block.feedthrough else ""
        outputs = _loop(n, f"double sum = 0.0;\nfor (int j = 0; j < {order}; ++j) sum += X_x_AT(i * {order} + j) * "
                           f"P_C_AT(j);\nY_y_AT(i) = sum{d_term};")
        update = _loop(n, f"""
double next[{order}];
for (int k = 0; k < {order}; ++k) {{
    double s = 0.0;
    for (int j = 0; j < {order}; ++j) s += X_x_AT(i * {order} + j) * P_A_AT(k * {order} + j);
    next[k] = s + U_u_AT(i) * P_B_AT(k);
}}
for (int k = 0; k < {order}; ++k) X_x_AT(i * {order} + k) = next[k];""")
    return _Equations(parameters=parameters, inputs=[Signal("u", n, description="input")],
                      outputs=[Signal("y", n, description="G(s) u")], states=states,
                      outputs_c=outputs, update_c=update), block.feedthrough


def _finite(values) -> tuple[float, ...]:
    """Values with ±inf as ±DBL_MAX (fmugen start values are finite; a limit or time of
    DBL_MAX acts as inf on every finite number)."""
    return tuple(float(np.clip(v, -_MAX, _MAX)) for v in np.atleast_1d(np.asarray(values, dtype=float)))


_MAX = float(np.finfo(float).max)

_SOURCE_OUTPUTS = [Signal("q", 0, description="position at t"), Signal("qd", 0, description="velocity at t (per s)"),
                   Signal("qdd", 0, description="acceleration at t (per s2)")]


def _source(n: int, parameters, outputs_c: str) -> _Equations:
    """A reference source: no inputs, outputs q, qd, qdd of n at the time ``tn`` (:data:`_TIME`)."""
    outputs = [Signal(o.name, n, o.unit, o.description) for o in _SOURCE_OUTPUTS]
    return _Equations(parameters=parameters, inputs=[], outputs=outputs, states=[],
                      outputs_c="const double tn = block_time(t);\n" + outputs_c, update_c="")


def _quintic(block: sources.QuinticSource) -> tuple[_Equations, bool]:
    trajectory, n = block._trajectory, block.element_count()
    return _source(n, [
        (Signal("start", n, description="initial position"), tuple(trajectory.start), False),
        (Signal("end", n, description="final position"), tuple(trajectory.end), False),
        (Signal("duration", 1, "s", "motion time"), (float(trajectory.duration),), False),
        (Signal("t_start", 1, "s", "motion begins"), (float(trajectory.t_start),), False),
    ], """double sigma = block_clip((tn - P_t_start) / P_duration, 0.0, 1.0);
const double s2 = sigma * sigma;
const double position = s2 * sigma * (10.0 - 15.0 * sigma + 6.0 * s2);
const double velocity = 30.0 * s2 * ((1.0 - sigma) * (1.0 - sigma)) / P_duration;
const double acceleration = 60.0 * sigma * (1.0 - sigma) * (1.0 - 2.0 * sigma) / (P_duration * P_duration);
""" + _loop(n, """const double delta = P_end_AT(i) - P_start_AT(i);
Y_q_AT(i) = P_start_AT(i) + delta * position;
Y_qd_AT(i) = delta * velocity;
Y_qdd_AT(i) = delta * acceleration;""")), True


def _exponential(block: sources.ExponentialSource) -> tuple[_Equations, bool]:
    n = block.element_count()
    equations = _source(n, [
        (Signal("amplitude", n, description="A, final value of the rise"), tuple(block._a), False),
        (Signal("rate", n, "1/s", "r"), tuple(block._r), False),
        (Signal("offset", n, description="value before t_start, asymptote of the decay"), tuple(block._offset), False),
        (Signal("t_start", 1, "s", "rise begins"), (float(block.params.t_start),), False),
        (Signal("hold_time", 1, "s", "h, decay begins at t_start + h (DBL_MAX: never)"), _finite(block._hold), False),
    ], "const double tau = tn - P_t_start;\n" + _loop(n, """if (tau < 0.0) {
    Y_q_AT(i) = P_offset_AT(i); Y_qd_AT(i) = 0.0; Y_qdd_AT(i) = 0.0;
} else if (tau < P_hold_time) {
    const double decay = P_amplitude_AT(i) * exp(-P_rate_AT(i) * tau);
    Y_q_AT(i) = P_offset_AT(i) + P_amplitude_AT(i) - decay;
    Y_qd_AT(i) = P_rate_AT(i) * decay;
    Y_qdd_AT(i) = -P_rate_AT(i) * P_rate_AT(i) * decay;
} else {
    const double decay = P_amplitude_AT(i) * exp(-P_rate_AT(i) * (tau - P_hold_time));
    Y_q_AT(i) = P_offset_AT(i) + decay;
    Y_qd_AT(i) = -P_rate_AT(i) * decay;
    Y_qdd_AT(i) = P_rate_AT(i) * P_rate_AT(i) * decay;
}"""))
    return equations, True


def _sinusoid(block: sources.SinusoidSource) -> tuple[_Equations, bool]:
    n, ramp = block.element_count(), float(block.params.ramp)
    return _source(n, [
        (Signal("amplitude", n, description="A"), tuple(block._a), True),
        (Signal("frequency", n, "Hz", "f"), tuple(block._f), False),
        (Signal("phase", n, "rad", "phi"), tuple(block._phase), False),
        (Signal("offset", n, description="offset"), tuple(block._offset), True),
        (Signal("t_end", 1, "s", "output = offset from then on (DBL_MAX: never)"), _finite(block._t_end), False),
        (Signal("ramp", 1, "s", "T_r, start from rest over T_r (0: at once)"), (ramp,), False),
    ], f"""double tau, rate, rate_d;
if (P_ramp > 0.0 && tn < P_ramp) {{
    const double s = tn / P_ramp;
    tau = P_ramp * s * s * s * (1.0 - 0.5 * s); rate = s * s * (3.0 - 2.0 * s); rate_d = 6.0 * s * (1.0 - s) / P_ramp;
}} else {{
    tau = tn - 0.5 * P_ramp; rate = 1.0; rate_d = 0.0;
}}
""" + _loop(n, f"""const double omega = 2.0 * {math.pi!r} * P_frequency_AT(i);
if (tn >= P_t_end) {{
    Y_q_AT(i) = P_offset_AT(i); Y_qd_AT(i) = 0.0; Y_qdd_AT(i) = 0.0;
}} else if (P_ramp > 0.0) {{
    const double angle = omega * tau + P_phase_AT(i);
    const double sine = P_amplitude_AT(i) * sin(angle), cosine = omega * P_amplitude_AT(i) * cos(angle);
    Y_q_AT(i) = P_offset_AT(i) + sine;
    Y_qd_AT(i) = cosine * rate;
    Y_qdd_AT(i) = -omega * omega * sine * rate * rate + cosine * rate_d;
}} else {{
    const double angle = omega * tn + P_phase_AT(i);
    const double sine = P_amplitude_AT(i) * sin(angle);
    Y_q_AT(i) = P_offset_AT(i) + sine;
    Y_qd_AT(i) = omega * P_amplitude_AT(i) * cos(angle);
    Y_qdd_AT(i) = -omega * omega * sine;
}}""")), True


def _circle(block: sources.CircleSource) -> tuple[_Equations, bool]:
    """The circle of the block's own tables: β, β', β'' coefficients (τ⁰ first) and the plane."""
    table, window = block._table, block._window
    m = table.shape[1]
    horner = "".join(f"static double circle_{row}(const double *p, double tau)\n{{\n    double value = 0.0;\n"
                     f"    for (int k = {m - 1}; k >= 0; --k) value = value * tau + P_{row}_AT(k);\n"
                     f"    return value;\n}}\n" for row in ("beta", "beta_d", "beta_dd"))
    equations = _source(3, [
        (Signal("beta", m, "rad", "beta(tau) coefficients, tau^0 first"), tuple(table[0]), False),
        (Signal("beta_d", m, "rad/s", "beta' coefficients"), tuple(table[1]), False),
        (Signal("beta_dd", m, "rad/s2", "beta'' coefficients"), tuple(table[2]), False),
        (Signal("centre", 3, "m", "circle centre"), tuple(table[3, :3]), False),
        (Signal("e1", 3, description="plane axis e1"), tuple(table[4, :3]), False),
        (Signal("e2", 3, description="plane axis e2"), tuple(table[5, :3]), False),
        (Signal("t_start", 1, "s", "motion begins"), (float(window[0]),), False),
        (Signal("duration", 1, "s", "motion time (DBL_MAX: unbounded)"), _finite(window[1]), False),
        (Signal("start_angle", 1, "rad", "theta at beta = 0"), (float(window[2]),), False),
        (Signal("radius", 1, "m", "R"), (float(window[3]),), False),
    ], """double tau = tn - P_t_start;
const int moving = 0.0 <= tau && tau <= P_duration;
if (tau < 0.0) tau = 0.0; else if (tau > P_duration) tau = P_duration;
const double theta = P_start_angle + circle_beta(p, tau);
const double rate = moving ? circle_beta_d(p, tau) : 0.0, accel = moving ? circle_beta_dd(p, tau) : 0.0;
const double c = cos(theta), s = sin(theta);
""" + _loop(3, """const double radial = c * P_e1_AT(i) + s * P_e2_AT(i);
const double tangent = -s * P_e1_AT(i) + c * P_e2_AT(i);
Y_q_AT(i) = P_centre_AT(i) + P_radius * radial;
Y_qd_AT(i) = P_radius * rate * tangent;
Y_qdd_AT(i) = P_radius * accel * tangent - P_radius * rate * rate * radial;"""))
    return _Equations(**{**equations.__dict__, "helpers_c": horner}), True


def _elementwise(n: int, parameters, outputs_c: str, update_c: str = "", states=(), initialize_c: str = "") -> _Equations:
    """A measurement block: ``u`` (true value) → ``y`` (measured) of n."""
    return _Equations(parameters=parameters, inputs=[Signal("u", n, description="true value")],
                      outputs=[Signal("y", n, description="measured value")], states=list(states),
                      outputs_c=outputs_c, update_c=update_c, initialize_c=initialize_c)


def _quantize(value: str) -> str:
    """The quantizer kernel's rounding (``measurement._quantized``) of ``value`` (resolution P_resolution)."""
    return f"floor({value} / P_resolution_AT(i) + 0.5) * P_resolution_AT(i)"


def _quantizer(block: measurement.Quantizer) -> tuple[_Equations, bool]:
    n = block.size
    resolution = tuple(np.broadcast_to(np.asarray(block.params.resolution, dtype=float), (n,)))
    return _elementwise(n, [(Signal("resolution", n, description="q > 0"), resolution, False)],
                        _loop(n, f"Y_y_AT(i) = {_quantize('U_u_AT(i)')};")), True


def _ring(n: int, periods: int, initial: tuple[float, ...]):
    """The states of a pure delay of ``periods`` ≥ 1 samples: the ring and its head."""
    return [(Signal("ring", n * periods, description="the last samples, one row of n per period"), initial * periods),
            (Signal("head", 1, description="row of the oldest sample"), (0.0,))]


#: the ring's push (the blocks' kernel ``measurement._delayed_into``), ``N`` periods
_PUSH = ("for (int i = 0; i < {n}; ++i) X_ring_AT((int)X_head * {n} + i) = U_u_AT(i);\n"
         "X_head = fmod(X_head + 1.0, {N}.0);")


def _latency(block: measurement.Latency) -> tuple[_Equations, bool]:
    n, periods = block.size, block.params.periods
    initial = tuple(np.broadcast_to(np.asarray(block.params.initial, dtype=float), (n,)))
    parameters = [(Signal("initial", n, description="output before the first delayed sample"), initial, False)]
    if periods == 0:
        return _elementwise(n, parameters, _loop(n, "Y_y_AT(i) = U_u_AT(i);")), True
    return _elementwise(n, parameters, _loop(n, f"Y_y_AT(i) = X_ring_AT((int)X_head * {n} + i);"),
                        _PUSH.format(n=n, N=periods), _ring(n, periods, initial)), False


def _sample_hold(block: measurement.SampleHold) -> tuple[_Equations, bool]:
    n = block.size
    initial = tuple(np.broadcast_to(np.asarray(block.params.initial, dtype=float), (n,)))
    return _elementwise(
        n, [(Signal("initial", n, description="output before the first step"), initial, False)],
        _loop(n, "Y_y_AT(i) = X_count == 0.0 ? U_u_AT(i) : X_held_AT(i);"),
        _loop(n, "if (X_count == 0.0) X_held_AT(i) = U_u_AT(i);") + f"\nX_count = fmod(X_count + 1.0, "
        f"{block.params.decimation}.0);",
        [(Signal("held", n, description="the last sample"), initial), (Signal("count", 1, description="k mod M"), (0.0,))],
        _loop(n, "X_held_AT(i) = P_initial_AT(i);")), True


def _sensor(block: measurement.Sensor) -> tuple[_Equations, bool]:
    p, n = block.params, block.size
    if any(s != 0.0 for s in p.std):
        raise NoFmuForm("a sensor with noise (std > 0) has no FMU form: its noise is numpy's PCG64 + ziggurat "
                        "standard normals, not reproduced in C")
    initial = tuple(np.broadcast_to(np.asarray(p.initial, dtype=float), (n,)))
    resolution = tuple(np.broadcast_to(np.asarray(p.resolution or (1.0,), dtype=float), (n,)))
    parameters = [(Signal("initial", n, description="output at t0"), initial, False),
                  (Signal("resolution", n, description="quantizer resolution"), resolution, False)]
    sample = "U_u_AT(i)" if p.latency == 0 else f"X_ring_AT((int)X_head * {n} + i)"
    value = f"({sample} + 0.0)"  # y = Q(delayed + 0 w): std = 0 adds +0.0
    measured = _quantize(value) if p.resolution is not None else value
    if p.latency == 0:
        return _elementwise(n, parameters, _loop(n, f"Y_y_AT(i) = {measured};")), True
    # before its first step the sensor outputs ``initial`` itself (not quantized)
    outputs = _loop(n, f"Y_y_AT(i) = X_stepped != 0.0 ? {measured} : P_initial_AT(i);")
    states = _ring(n, p.latency, initial) + [(Signal("stepped", 1, description="1 after the first step"), (0.0,))]
    return _elementwise(n, parameters, outputs, _PUSH.format(n=n, N=p.latency) + "\nX_stepped = 1.0;", states), False


#: the definition of each block type with an FMU form
_FORMS: dict[type, Callable[[PythonBlock], tuple[_Equations, bool]]] = {
    pid.PID: _pid,
    saturation.Saturation: _saturation,
    delay.UnitDelay: _unit_delay,
    transfer_function.TransferFunction: _transfer_function,
    sources.QuinticSource: _quintic,
    sources.ExponentialSource: _exponential,
    sources.SinusoidSource: _sinusoid,
    sources.CircleSource: _circle,
    measurement.Quantizer: _quantizer,
    measurement.Latency: _latency,
    measurement.SampleHold: _sample_hold,
    measurement.Sensor: _sensor,
}

#: block types without an FMU form, and why
_NO_FORM = {measurement.Noise: "its noise is numpy's PCG64 + ziggurat standard normals, not reproduced in C"}


def fmu_form(block: PythonBlock) -> PlantDefinition:
    """The fmugen definition of ``block`` (its parameters as they are now); :class:`NoFmuForm`
    naming the reason for a block type without one."""
    form = _FORMS.get(type(block))
    if type(block) in _NO_FORM:
        raise NoFmuForm(f"block type {block.type_name!r} has no FMU form: {_NO_FORM[type(block)]}")
    if form is None:
        known = ", ".join(sorted(kind.type_name for kind in _FORMS))
        raise NoFmuForm(f"block type {block.type_name!r} has no FMU form (blocks with one: {known})")
    equations, feedthrough = form(block)
    return _definition(block, equations, feedthrough)


def fmu_block(block: PythonBlock, cache_dir: str | os.PathLike) -> FmuBlock:
    """``block`` as the FMU of its :func:`fmu_form` (built into the content-keyed cache
    ``cache_dir``, reused when there): a feed-through block if ``block`` is one; same name,
    period, offset and shared-unit ports (so run.json's units are the Python block's)."""
    path = cached_fmu(fmu_form(block), cache_dir)
    kind = FeedthroughFmuBlock if block.feedthrough else FmuBlock
    fmu = kind(block.name, block.period_ns, path)
    fmu.offset_ns = block.offset_ns
    fmu.shared_unit_ports = block.shared_unit_ports  # units found through it as through the block
    return fmu
