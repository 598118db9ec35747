"""The built-in generic blocks against independent computations: sources against finite
differences and closed forms, PID against hand-computed sequences, the transfer function
against python-control, delays / measurement models against explicit sequences, and
parameter errors as one-line ConfigErrors."""

import math
from pathlib import Path

import control
import numpy as np
import pytest

import cdrm_cosim.blocks.generic  # noqa: F401  (registers the block types)
from cdrm_cosim.blocks.python_block import BLOCK_TYPES
from plant_models.datafiles import ConfigError, from_table

FILE = Path("experiment.toml")


def make(type_name, table, period_s=1e-3, name="b"):
    """Construct a block as the orchestrator does, run setup and initialize(0)."""
    cls = BLOCK_TYPES[type_name]
    params = from_table(cls.Parameters, table, FILE, f"blocks.{name}")
    block = cls(name, round(period_s * 1e9), params)
    block.setup()
    block.initialize(0.0)
    return block


def run(block, inputs, dt):
    """Step through a sequence of input dicts (t_k = k dt); return the outputs after each step."""
    outputs = []
    for k, values in enumerate(inputs):
        for port, value in values.items():
            block.inputs[port][:] = value
        block.step(k * dt, dt)
        outputs.append({port: array.copy() for port, array in block.outputs.items()})
    return outputs


def evaluate(block, t):
    block.step(t, 1e-3)
    return tuple(block.outputs[p].copy() for p in ("q", "qd", "qdd"))


def assert_derivatives_consistent(block, times, h=1e-6, atol=1e-6):
    for t in times:
        q_plus, qd_plus, _ = evaluate(block, t + h)
        q_minus, qd_minus, _ = evaluate(block, t - h)
        _, qd, qdd = evaluate(block, t)
        np.testing.assert_allclose(qd, (q_plus - q_minus) / (2 * h), atol=atol, rtol=1e-6)
        np.testing.assert_allclose(qdd, (qd_plus - qd_minus) / (2 * h), atol=atol, rtol=1e-6)


# ---------------------------------------------------------------- sources


def test_all_types_registered():
    expected = {"quintic", "exponential", "sinusoid", "circle", "pid", "transfer_function", "unit_delay",
                "saturation", "quantizer", "noise", "latency", "sample_hold", "sensor"}
    assert expected <= set(BLOCK_TYPES)


def test_quintic_source_ends_and_derivatives():
    block = make("quintic", {"start": [0.0], "end": [1.0, -2.0, 0.5], "duration": 2.0, "t_start": 0.5})
    assert block.output_port("q").size == 3 and block.input_ports == ()
    np.testing.assert_allclose(block.outputs["q"], 0.0)  # valid at t0 after initialize
    q, qd, qdd = evaluate(block, 2.5)
    np.testing.assert_allclose(q, [1.0, -2.0, 0.5], atol=1e-15)
    np.testing.assert_allclose(qd, 0.0, atol=1e-15)
    q, _, _ = evaluate(block, 1.5)  # midpoint: halfway
    np.testing.assert_allclose(q, [0.5, -1.0, 0.25], atol=1e-15)
    assert_derivatives_consistent(block, np.linspace(0.6, 2.4, 7))


def test_exponential_two_phase_kntu():
    block = make("exponential", {"amplitude": [0.2], "rate": [0.25], "hold_time": 30.0})
    for t in (0.0, 3.0, 29.0):
        q, qd, qdd = evaluate(block, t)
        assert q[0] == pytest.approx(0.2 * (1 - math.exp(-0.25 * t)), abs=1e-15)
        assert qd[0] == pytest.approx(0.05 * math.exp(-0.25 * t), abs=1e-15)
        assert qdd[0] == pytest.approx(-0.0125 * math.exp(-0.25 * t), abs=1e-15)
    for t in (30.0, 31.0, 50.0):
        q, qd, _ = evaluate(block, t)
        assert q[0] == pytest.approx(0.2 * math.exp(-0.25 * (t - 30)), abs=1e-15)
        assert qd[0] == pytest.approx(-0.05 * math.exp(-0.25 * (t - 30)), abs=1e-15)
    assert_derivatives_consistent(block, [0.5, 10.0, 29.5, 30.5, 45.0])


def test_exponential_offset_and_start():
    table = {"amplitude": [1.0, 2.0], "rate": [2.0], "offset": [0.5], "t_start": 1.0, "hold_time": 3.0}
    block = make("exponential", table)
    q, qd, _ = evaluate(block, 0.5)
    np.testing.assert_allclose(q, 0.5)
    np.testing.assert_allclose(qd, 0.0)
    q, _, _ = evaluate(block, 2.0)
    np.testing.assert_allclose(q, 0.5 + np.array([1.0, 2.0]) * (1 - math.exp(-2.0)), rtol=1e-14)
    q, _, _ = evaluate(block, 5.0)  # decay phase, 1 s after hold_time: back towards the offset
    np.testing.assert_allclose(q, 0.5 + np.array([1.0, 2.0]) * math.exp(-2.0), rtol=1e-14)
    assert_derivatives_consistent(block, [1.3, 3.0, 4.5])


def test_sinusoid_kntu_and_derivatives():
    block = make("sinusoid", {"amplitude": [math.pi / 9], "frequency": [0.025], "t_end": 40.0})
    for t in (0.0, 7.0, 10.0, 33.3):
        q, _, _ = evaluate(block, t)
        assert q[0] == pytest.approx(math.pi / 9 * math.sin(math.pi * t / 20), abs=1e-15)
    q, qd, qdd = evaluate(block, 41.0)
    assert (q[0], qd[0], qdd[0]) == (0.0, 0.0, 0.0)
    block = make("sinusoid", {"amplitude": [1.0, 0.3], "frequency": [2.0, 0.7], "phase": [0.4], "offset": [1.0, -1.0]})
    assert_derivatives_consistent(block, np.linspace(0.0, 1.0, 5), atol=1e-5)


def test_sinusoid_ramp_starts_from_rest_and_joins_the_sinusoid():
    """A figure-eight's x = -A + A cos(ωt) (phase π/2) from rest: q, qd, qdd are 0-offset at
    t = 0, the derivatives agree with finite differences through and after the ramp, and from
    T_r on the output is the plain sinusoid delayed by T_r/2."""
    table = {"amplitude": [0.8, 0.3], "frequency": [0.2, 0.4], "phase": [math.pi / 2, 0.0], "offset": [-0.8, 0.0]}
    ramp = 1.5
    block = make("sinusoid", {**table, "ramp": ramp})
    q, qd, qdd = evaluate(block, 0.0)
    np.testing.assert_allclose(q, [0.0, 0.0], atol=1e-15)
    assert np.all(qd == 0.0) and np.all(qdd == 0.0)
    assert_derivatives_consistent(block, [0.1, 0.5, 0.75, 1.2, ramp - 1e-4, ramp + 1e-4, 2.5, 4.0], atol=1e-5)
    plain = make("sinusoid", table)
    for t in (ramp, 2.0, 4.4):
        for ramped, unramped in zip(evaluate(block, t), evaluate(plain, t - ramp / 2)):
            np.testing.assert_allclose(ramped, unramped, rtol=1e-12, atol=1e-14)


def test_sinusoid_amplitude_switched_by_an_event():
    """A disturbance off until an event sets its amplitude (the LCDR experiments)."""
    block = make("sinusoid", {"amplitude": [0.0], "frequency": [1.0], "size": 2})
    assert np.all(evaluate(block, 0.25)[0] == 0.0)
    block.set_parameter("amplitude", [10.0, 5.0])
    np.testing.assert_allclose(evaluate(block, 0.25)[0], [10.0, 5.0], rtol=1e-14)
    with pytest.raises(KeyError):
        block.set_parameter("frequency", 2.0)


def test_circle_polynomial_lcdr():
    """Start (-0.1, 0, -0.4), radius 0.1 in the XY plane, β(t) = 0.5026 t³ - 0.1508 t⁴ + 0.0121 t⁵."""
    table = {"centre": [0.0, 0.0, -0.4], "radius": 0.1, "start_angle": math.pi,
             "coefficients": [0, 0, 0, 0.5026, -0.1508, 0.0121], "duration": 5.0}
    block = make("circle", table)
    np.testing.assert_allclose(block.outputs["q"], [-0.1, 0.0, -0.4], atol=1e-15)
    for t in np.linspace(0.0, 5.0, 11):
        q, qd, qdd = evaluate(block, t)
        beta = 0.5026 * t**3 - 0.1508 * t**4 + 0.0121 * t**5
        theta = math.atan2(q[1], q[0] - 0.0)
        assert np.hypot(q[0], q[1]) == pytest.approx(0.1, abs=1e-15)  # on the circle
        assert q[2] == pytest.approx(-0.4, abs=1e-15)
        assert math.remainder(theta - (math.pi + beta), 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
        assert qd[2] == 0.0 and qdd[2] == 0.0
        assert np.dot(qd, q - [0.0, 0.0, -0.4]) == pytest.approx(0.0, abs=1e-15)  # tangent velocity
    assert_derivatives_consistent(block, np.linspace(0.2, 4.8, 9))
    q, qd, _ = evaluate(block, 6.0)  # rests after the duration at β(5)
    np.testing.assert_allclose(qd, 0.0)
    beta5 = 0.5026 * 125 - 0.1508 * 625 + 0.0121 * 3125
    np.testing.assert_allclose(q, [0.1 * math.cos(math.pi + beta5), 0.1 * math.sin(math.pi + beta5), -0.4], atol=1e-15)


@pytest.mark.parametrize("normal", ["x", "y", "z"])
def test_circle_constant_rate_plane(normal):
    centre = np.array([0.3, -0.2, 1.0])
    block = make("circle", {"centre": list(centre), "radius": 0.25, "normal": normal, "rate": 1.5})
    axis = {"x": 0, "y": 1, "z": 2}[normal]
    for t in np.linspace(0.1, 3.0, 6):
        q, qd, qdd = evaluate(block, t)
        offset = q - centre
        assert offset[axis] == pytest.approx(0.0, abs=1e-15)
        assert np.linalg.norm(offset) == pytest.approx(0.25, abs=1e-14)
        assert np.linalg.norm(qd) == pytest.approx(0.25 * 1.5, abs=1e-14)
        np.testing.assert_allclose(qdd, -(1.5**2) * offset, atol=1e-14)  # centripetal only
        # counter-clockwise about the normal axis (right-handed)
        assert np.cross(offset, qd)[axis] > 0
    assert_derivatives_consistent(block, [0.5, 2.0])


# ---------------------------------------------------------------- PID


def test_pid_constant_error_integral_ramp():
    dt = 0.1
    block = make("pid", {"kp": [2.0], "ki": [3.0], "size": 2}, period_s=dt)
    out = run(block, [{"reference": [1.0, -0.5], "measurement": [0.0, 0.0]}] * 5, dt)
    for k, o in enumerate(out):  # u_k = kp e + ki e k dt (forward Euler, I_0 = 0)
        np.testing.assert_allclose(o["command"], np.array([1.0, -0.5]) * (2.0 + 3.0 * dt * k), rtol=1e-14)


def test_pid_derivative_on_measurement_filtered():
    dt, tf, kd = 0.01, 0.05, 0.7
    block = make("pid", {"kd": [kd], "derivative_filter": [tf]}, period_s=dt)
    y = [0.0, 0.0, 0.1, 0.3, 0.3, 0.2]
    out = run(block, [{"reference": [5.0], "measurement": [v]} for v in y], dt)
    d, previous = 0.0, y[0]  # backward Euler of tf·ḋ + d = ẏ, by hand
    for k, v in enumerate(y):
        d = (tf * d + v - previous) / (tf + dt)
        previous = v
        assert out[k]["command"][0] == pytest.approx(-kd * d, abs=1e-14)  # reference changes don't kick
    block = make("pid", {"kd": [kd]}, period_s=dt)  # no filter: plain difference
    out = run(block, [{"reference": [0.0], "measurement": [v]} for v in (1.0, 1.5)], dt)
    assert out[0]["command"][0] == 0.0
    assert out[1]["command"][0] == pytest.approx(-kd * 0.5 / dt, rel=1e-14)


PID_DT = 0.125  # binary-exact steps: the hand-computed sequences are exact


def run_saturated_pid(anti_windup, **extra):
    """Error 1 for 20 steps with the command limited to 1, then error -1: returns commands."""
    table = {"kp": [0.5], "ki": [1.0], "upper": [1.0], "lower": [-10.0], "anti_windup": anti_windup, **extra}
    block = make("pid", table, period_s=PID_DT)
    inputs = [{"reference": [1.0], "measurement": [0.0]}] * 20 + [{"reference": [0.0], "measurement": [1.0]}] * 10
    commands, integrals = [], []
    for k, values in enumerate(inputs):
        for port, value in values.items():
            block.inputs[port][:] = value
        block.step(k * PID_DT, PID_DT)
        commands.append(block.outputs["command"][0])
        integrals.append(block._integral[0])  # I_(k+1)
    return np.array(commands), np.array(integrals)


def test_pid_conditional_integration_stops_windup():
    u, integral = run_saturated_pid("conditional")
    # by hand: I_k = 0.125 k, v_k = 0.5 + 0.125 k reaches the limit 1 at k = 4 (still integrated:
    # v = upper is not beyond it), then the integral is frozen at 0.625
    np.testing.assert_array_equal(u[:20], [min(0.5 + 0.125 * k, 1.0) for k in range(20)])
    np.testing.assert_array_equal(integral[4:20], 0.625)
    # error reverses: v = -0.5 + I, I decreasing by 0.125 per step from 0.625
    np.testing.assert_array_equal(u[20:], [-0.5 + 0.625 - 0.125 * j for j in range(10)])
    assert u[20] < 1.0  # leaves saturation at once


def test_pid_without_anti_windup_winds_up():
    u, integral = run_saturated_pid("none")
    assert integral[19] == 20 * 0.125
    np.testing.assert_array_equal(u[20:], [min(-0.5 + 2.5 - 0.125 * j, 1.0) for j in range(10)])
    assert u[27] == 1.0  # still saturated 8 steps after the error reversed


def test_pid_back_calculation():
    tt = 0.25
    u, integral = run_saturated_pid("back_calculation", tracking_time=tt)
    i = 0.0  # by hand
    e = [1.0] * 20 + [-1.0] * 10
    for k in range(30):
        v = 0.5 * e[k] + i
        expected = min(max(v, -10.0), 1.0)
        assert u[k] == pytest.approx(expected, abs=1e-12)
        i += PID_DT * (1.0 * e[k] + (expected - v) / tt)
        assert integral[k] == pytest.approx(i, abs=1e-12)
    assert integral[19] < 1.0  # bounded, unlike "none" (2.5 before the reversal)
    assert u[21] < 1.0


# ---------------------------------------------------------------- transfer function


@pytest.mark.filterwarnings("ignore::scipy.signal.BadCoefficients")  # the reference c2d of "euler"
@pytest.mark.parametrize("method", ["zoh", "tustin", "foh", "euler", "backward_diff"])
@pytest.mark.parametrize("num, den", [([0.5, 1.0], [0.05, 1.0]), ([2.0], [1.0, 3.0, 2.0])])
def test_transfer_function_matches_python_control(method, num, den):
    dt, steps = 0.01, 400
    block = make("transfer_function", {"numerator": num, "denominator": den, "method": method, "size": 2}, period_s=dt)
    strictly_proper = len(num) < len(den)
    assert block.feedthrough == (not strictly_proper or method not in ("zoh", "euler"))
    u = np.ones(steps)
    u[: steps // 4] = 0.0
    u[steps // 2 :] = -0.5
    out = run(block, [{"u": [v, 2 * v]} for v in u], dt)
    y = np.array([o["y"] for o in out])
    reference = control.c2d(control.tf(num, den), dt, method=method)
    T = np.arange(steps + 1) * dt
    expected = control.forced_response(reference, T, np.append(u, u[-1])).outputs
    if block.feedthrough:
        np.testing.assert_allclose(y[:, 0], expected[:steps], rtol=0, atol=1e-12)
    else:  # the step at t_k outputs the value at t_(k+1)
        np.testing.assert_allclose(y[:, 0], expected[1:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(y[:, 1], 2 * y[:, 0], rtol=0, atol=1e-12)  # elements independent, same G


def test_transfer_function_dc_gain():
    num, den = [0.3, 1.5], [0.1, 1.0, 2.0]  # G(0) = 1.5 / 2 by hand
    dt = 0.01
    block = make("transfer_function", {"numerator": num, "denominator": den}, period_s=dt)
    out = run(block, [{"u": [1.0]}] * 3000, dt)
    assert out[-1]["y"][0] == pytest.approx(0.75, abs=1e-10)
    assert control.dcgain(block.discrete) == pytest.approx(0.75, abs=1e-12)
    step = control.step_response(block.discrete, T=np.arange(3001) * dt)
    np.testing.assert_allclose([o["y"][0] for o in out], step.outputs[1:], atol=1e-12)


def test_transfer_function_static_gain_and_dt_change():
    block = make("transfer_function", {"numerator": [3.0], "denominator": [2.0]})
    assert block.feedthrough
    out = run(block, [{"u": [2.0]}], 1e-3)
    assert out[0]["y"][0] == pytest.approx(3.0)
    block = make("transfer_function", {"numerator": [1.0], "denominator": [1.0, 1.0]})
    block.step(0.0, 1e-3)
    with pytest.raises(RuntimeError, match="dt"):
        block.step(1e-3, 2e-3)


# ---------------------------------------------------------------- delays, saturation


def test_unit_delay_sequence():
    block = make("unit_delay", {"initial": [7.0, 8.0]})
    assert not block.feedthrough
    np.testing.assert_array_equal(block.outputs["y"], [7.0, 8.0])
    out = run(block, [{"u": [k, -k]} for k in range(1, 5)], 1e-3)
    np.testing.assert_array_equal([o["y"] for o in out], [[k, -k] for k in range(1, 5)])  # y(t_{k+1}) = u(t_k)


def simulate_outputs_on_grid(block, u):
    """y(t_k) for k = 0..len(u), as the orchestrator sees it (non-feed-through: output after step k-1)."""
    y = [block.outputs["y"].copy()]
    for k, v in enumerate(u):
        block.inputs["u"][:] = v
        block.step(k * 1e-3, 1e-3)
        y.append(block.outputs["y"].copy())
    return np.array(y)


@pytest.mark.parametrize("periods", [1, 2, 5])
def test_latency_sequence(periods):
    block = make("latency", {"periods": periods, "initial": [-1.0]})
    assert block.feedthrough is False
    u = np.arange(1.0, 13.0)
    y = simulate_outputs_on_grid(block, u)[:, 0]
    expected = [-1.0 if k < periods else u[k - periods] for k in range(len(u) + 1)]  # y(t_k) = u(t_{k-N})
    np.testing.assert_array_equal(y, expected)


def test_latency_one_equals_unit_delay_and_zero_is_identity():
    rng = np.random.default_rng(1)
    u = rng.normal(size=(20, 3))
    a = simulate_outputs_on_grid(make("latency", {"periods": 1, "size": 3}), u)
    b = simulate_outputs_on_grid(make("unit_delay", {"size": 3}), u)
    np.testing.assert_array_equal(a, b)
    block = make("latency", {"periods": 0, "size": 3})
    assert block.feedthrough
    out = run(block, [{"u": v} for v in u], 1e-3)
    np.testing.assert_array_equal([o["y"] for o in out], u)


def test_saturation():
    block = make("saturation", {"lower": [-1.0, 0.0], "upper": [1.0]})
    out = run(block, [{"u": [-3.0, -3.0]}, {"u": [0.5, 0.5]}, {"u": [3.0, 3.0]}], 1e-3)
    np.testing.assert_array_equal([o["y"] for o in out], [[-1.0, 0.0], [0.5, 0.5], [1.0, 1.0]])


# ---------------------------------------------------------------- measurement


def test_quantizer_rounds_to_nearest_multiple():
    block = make("quantizer", {"resolution": [0.1e-3, 0.2 * math.pi / 180]})
    u = np.array([0.123456, 0.0123])
    out = run(block, [{"u": u}, {"u": -u}], 1e-3)
    res = np.array([1e-4, math.pi / 900])
    for o, v in zip(out, (u, -u)):
        assert np.all(np.abs(o["y"] - v) <= res / 2 + 1e-15)
        np.testing.assert_allclose(o["y"] / res, np.round(o["y"] / res), atol=1e-9)  # a multiple
    block = make("quantizer", {"resolution": [0.5]})
    out = run(block, [{"u": [v]} for v in (0.2, 0.26, 0.74, -0.26, 1.0, 0.25, -0.25, 0.75)], 1e-3)
    assert [o["y"][0] for o in out] == [0.0, 0.5, 0.5, -0.5, 1.0, 0.5, 0.0, 1.0]  # ties go up


def noise_sequence(seed, steps=4000, std=(0.01, 0.5, 2.0)):
    block = make("noise", {"std": list(std), "seed": seed})
    out = run(block, [{"u": [1.0, 2.0, 3.0]}] * steps, 1e-3)
    return np.array([o["y"] for o in out]) - [1.0, 2.0, 3.0]


def test_noise_reproducible_and_statistics():
    a, b, c = noise_sequence(42), noise_sequence(42), noise_sequence(43)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    std = np.array([0.01, 0.5, 2.0])
    n = a.shape[0]
    # sample std within ~5 standard errors (std of the sample std ≈ σ/sqrt(2n))
    np.testing.assert_allclose(a.std(axis=0), std, atol=0, rtol=5 / math.sqrt(2 * n))
    assert np.all(np.abs(a.mean(axis=0)) < 5 * std / math.sqrt(n))
    expected = np.random.Generator(np.random.PCG64(42)).standard_normal((n, 3)) * std  # the documented stream
    np.testing.assert_allclose(a, expected, rtol=1e-12, atol=1e-12)
    block = make("noise", {"std": [1.0], "seed": 42})  # re-initialising restarts the sequence
    first = run(block, [{"u": [0.0]}] * 3, 1e-3)
    block.initialize(0.0)
    again = run(block, [{"u": [0.0]}] * 3, 1e-3)
    assert [o["y"][0] for o in first] == [o["y"][0] for o in again]


def test_sample_hold_decimation():
    block = make("sample_hold", {"decimation": 3, "initial": [-9.0]})
    assert block.outputs["y"][0] == -9.0
    out = run(block, [{"u": [float(k)]} for k in range(10)], 1e-3)
    assert [o["y"][0] for o in out] == [0, 0, 0, 3, 3, 3, 6, 6, 6, 9]


def test_sensor_chain_equals_blocks_in_series():
    rng = np.random.default_rng(3)
    u = rng.normal(size=(30, 2))
    sensor = make("sensor", {"latency": 2, "std": [0.01], "seed": 5, "resolution": [0.05], "size": 2})
    assert not sensor.feedthrough
    latency = make("latency", {"periods": 2, "size": 2})
    noise = make("noise", {"std": [0.01], "seed": 5, "size": 2})
    quantizer = make("quantizer", {"resolution": [0.05], "size": 2})
    for k, v in enumerate(u):
        t = k * 1e-3
        sensor.inputs["u"][:] = v
        sensor.step(t, 1e-3)
        latency.inputs["u"][:] = v
        latency.step(t, 1e-3)
        noise.inputs["u"][:] = latency.outputs["y"]
        noise.step(t, 1e-3)
        quantizer.inputs["u"][:] = noise.outputs["y"]
        quantizer.step(t, 1e-3)
        np.testing.assert_array_equal(sensor.outputs["y"], quantizer.outputs["y"])


# ---------------------------------------------------------------- parameter errors


@pytest.mark.parametrize(
    "type_name, table, key, reason",
    [
        ("pid", {"kp": [1.0, 2.0], "ki": [1.0, 2.0, 3.0]}, "blocks.b.kp", "must have 1 or 3 entries"),
        ("pid", {"kp": [1.0, 2.0], "size": 3}, "blocks.b.kp", "must have 1 or 3 entries (size = 3), got 2"),
        ("pid", {"lower": [0.0, 2.0], "upper": [1.0]}, "blocks.b.lower", "must be <= upper"),
        ("pid", {"anti_windup": "back_calculation"}, "blocks.b.tracking_time", "required"),
        ("pid", {"anti_windup": "magic"}, "blocks.b.anti_windup", "must be one of"),
        ("pid", {"kpp": [1.0]}, "blocks.b.kpp", "unknown key"),
        ("pid", {"kp": 1.0}, "blocks.b.kp", "must be a list of numbers"),
        ("saturation", {"lower": [1.0], "upper": [-1.0]}, "blocks.b.lower", "must be <= upper"),
        ("quantizer", {"resolution": [0.0]}, "blocks.b.resolution", "must be > 0"),
        ("quantizer", {}, "blocks.b.resolution", "missing required key"),
        ("noise", {"std": [-1.0]}, "blocks.b.std", "must be >= 0"),
        ("latency", {"periods": -1}, "blocks.b.periods", "must be >= 0"),
        ("sample_hold", {"decimation": 0}, "blocks.b.decimation", "must be > 0"),
        ("quintic", {"start": [0.0, 1.0], "end": [1.0, 2.0, 3.0], "duration": 1.0}, "blocks.b.start", "must have 1 or 3"),
        ("quintic", {"start": [0.0], "end": [1.0], "duration": 0.0}, "blocks.b.duration", "must be > 0"),
        ("exponential", {"amplitude": [], "rate": [1.0]}, "blocks.b.amplitude", "at least one entry"),
        ("circle", {"centre": [0.0, 0.0], "radius": 1.0, "rate": 1.0}, "blocks.b.centre", "must have 3 entries"),
        ("circle", {"centre": [0.0, 0.0, 0.0], "radius": 1.0}, "blocks.b.rate", "exactly one of"),
        ("circle", {"centre": [0.0, 0.0, 0.0], "radius": 1.0, "rate": 1.0, "normal": "w"}, "blocks.b.normal", "must be"),
        ("transfer_function", {"numerator": [1.0, 0.0, 0.0], "denominator": [1.0, 1.0]}, "blocks.b.numerator", "improper"),
        ("transfer_function", {"numerator": [1.0], "denominator": [0.0]}, "blocks.b.denominator", "non-zero"),
        ("transfer_function", {"numerator": [1.0], "denominator": [1.0, 1.0], "method": "magic"}, "blocks.b.method", "must be one of"),
    ],
)
def test_parameter_errors_are_one_line(type_name, table, key, reason):
    with pytest.raises(ConfigError) as info:
        make(type_name, table)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{FILE}: {key}: "), message
    assert reason in message


def test_cross_field_errors_name_the_key_through_from_table():
    cls = BLOCK_TYPES["saturation"].Parameters
    with pytest.raises(ConfigError) as info:
        from_table(cls, {"lower": [2.0], "upper": [1.0]}, FILE, "blocks.s")
    assert info.value.key == "blocks.s.lower"
    assert from_table(cls, {"lower": [-1.0], "upper": [1.0]}, FILE, "blocks.s").upper == (1.0,)
