"""FMI 3.0 co-simulation through the FMU block, stepped in CI with an FMU of our own.

``tests/fmi3_fixture`` holds the Counter FMU: ``counter.c`` (the FMI 3.0 functions declared
from the standard's signatures, no copied header) and ``modelDescription.xml.in``;
``build.py`` compiles it with gcc into a temporary directory (skipped only without gcc).
Counter has a Float64 input ``u``, a Boolean input ``enable``, a tunable Float64 parameter
``gain``, a fixed Int32 parameter ``stop_after``, and the outputs ``y`` (y' = gain * u while
enable, else y holds: exact for the piecewise-constant input of a co-simulation step) and
Int32 ``count`` (completed steps); the step that makes count reach stop_after returns
``terminateSimulation = true``.

Checked: ports and modelDescription starts, y against the hand-computed integral (variable
step sizes too), count, the enable rule, typed start values (Float64 / Int32 / Boolean, and
the typed refusals), tunable and fixed parameters during the run, the termination request
(StopRequested from the block; status ``stopped`` of a run from an experiment file with
``fmu = "Counter.fmu"``), FMU errors with the FMU's own log line, and fmpy's own
``simulate_fmu`` on the same FMU (an independent importer) giving the same y."""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cdrm_cosim import cli
from cdrm_cosim.blocks.fmu_block import FmuBlock, FmuError, FmuLoadError
from cdrm_cosim.errors import StopRequested
from fmi3_fixture.build import build_counter_fmu, gcc

PERIOD_NS = 10_000_000  # 10 ms
H = PERIOD_NS * 1e-9  # the dt the simulation passes


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    """build(stop_after=0) -> a Counter.fmu, compiled once per distinct argument."""
    if gcc() is None:
        pytest.skip("gcc not found on PATH: the FMI 3.0 test FMU (tests/fmi3_fixture/counter.c) cannot be built")
    built: dict[int, Path] = {}

    def _build(stop_after: int = 0) -> Path:
        if stop_after not in built:
            built[stop_after] = build_counter_fmu(tmp_path_factory.mktemp(f"counter{stop_after}"), stop_after=stop_after)
        return built[stop_after]

    return _build


@pytest.fixture(scope="module")
def counter_fmu(build) -> Path:
    return build()


def started(path: Path, start: dict | None = None) -> FmuBlock:
    block = FmuBlock("plant", PERIOD_NS, path, start)
    block.setup()
    block.initialize(0.0)
    return block


def integrate(y: float, gain: float, steps) -> list[float]:
    """The hand-computed integral: y after each (u, enable, h), in the FMU's operation order."""
    out = []
    for u, enable, h in steps:
        if enable:
            y += gain * u * h
        out.append(y)
    return out


# --------------------------------------------------------------------------- loading


def test_ports_types_and_model_description_starts(counter_fmu):
    block = started(counter_fmu)
    try:
        assert block.fmi3 and block.model_description.fmiVersion == "3.0"
        types = {v.name: v.type for v in block.model_description.modelVariables}
        assert types == {"time": "Float64", "u": "Float64", "enable": "Boolean", "gain": "Float64",
                         "stop_after": "Int32", "y": "Float64", "count": "Int32"}
        assert [p.name for p in block.input_ports] == ["u", "enable"]
        assert [p.name for p in block.output_ports] == ["y", "count"]
        # unconnected inputs start at the modelDescription's start: u = 0, enable = true
        assert block.inputs["u"][0] == 0.0 and block.inputs["enable"][0] == 1.0
        assert block.outputs["y"][0] == 0.0 and block.outputs["count"][0] == 0.0
        slave = block._slave
        assert slave.getVersion() == "3.0"
        assert slave.getFloat64([3]) == [1.0] and slave.getInt32([4]) == [0] and slave.getBoolean([2]) == [True]
    finally:
        block.terminate()


def test_a_wrong_instantiation_token_fails_with_the_fmu_log(counter_fmu, tmp_path):
    path = tmp_path / "Counter.fmu"
    with zipfile.ZipFile(counter_fmu) as zin, zipfile.ZipFile(path, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                start = text.index('instantiationToken="') + len('instantiationToken="')
                text = text[:start] + "{00000000-0000-0000-0000-000000000000}" + text[text.index('"', start):]
                data = text.encode()
            zout.writestr(item, data)
    block = FmuBlock("plant", PERIOD_NS, path)
    try:
        with pytest.raises(FmuError, match=r"instantiate failed.*wrong instantiationToken"):
            block.setup()
    finally:
        block.terminate()


# --------------------------------------------------------------------------- stepping


def test_y_is_the_integral_of_piecewise_constant_u_and_count_counts_steps(counter_fmu):
    block = started(counter_fmu)
    try:
        # constant step, then other step sizes (canHandleVariableCommunicationStepSize)
        steps = [(2.0, True, H)] * 5 + [(-1.25, True, H)] * 4 + [(0.5, True, 0.025), (3.0, True, 0.001), (-2.0, True, 0.1)]
        expected = integrate(0.0, 1.0, steps)
        t = 0.0
        for k, ((u, _enable, h), y) in enumerate(zip(steps, expected)):
            block.inputs["u"][:] = u
            block.step(t, h)
            t += h
            assert block.outputs["y"][0] == y, k  # the same operations as the FMU: exact
            assert block.outputs["count"][0] == k + 1
        assert block._slave.getFloat64([0]) == [pytest.approx(t, abs=1e-15)]  # the FMU's time
        assert expected[-1] == pytest.approx(5 * 2.0 * H - 4 * 1.25 * H + 0.5 * 0.025 + 3.0 * 0.001 - 0.2, abs=1e-12)
    finally:
        block.terminate()


def test_enable_false_holds_y_and_booleans_are_nonzero_values(counter_fmu):
    block = started(counter_fmu)
    try:
        block.inputs["u"][:] = 4.0
        held = []
        for k, enable in enumerate((1.0, 0.0, 0.0, 0.3, -2.0, 0.0, 1e-300)):
            block.inputs["enable"][:] = enable
            before = block.outputs["y"][0]
            block.step(k * H, H)
            after = block.outputs["y"][0]
            held.append(after == before)
            assert block.outputs["count"][0] == k + 1  # steps count whatever enable
        assert held == [False, True, True, False, False, True, False]
        assert block.outputs["y"][0] == integrate(0.0, 1.0, [(4.0, e != 0.0, H) for e in (1, 0, 0, 1, 1, 0, 1)])[-1]
        block.inputs["enable"][:] = float("nan")
        with pytest.raises(FmuError, match=r"input 'enable' = nan .* cannot be sent as Boolean"):
            block.step(7 * H, H)
    finally:
        block.terminate()


# --------------------------------------------------------------------------- start values and parameters


def test_typed_start_values_use_float64_int32_and_boolean_calls(counter_fmu):
    start = {"gain": 2.5, "stop_after": 4, "enable": False, "u": 0.5, "y": 1.0}
    block = started(counter_fmu, start)
    try:
        slave = block._slave
        assert slave.getFloat64([3]) == [2.5] and slave.getInt32([4]) == [4] and slave.getBoolean([2]) == [False]
        assert slave.getFloat64([1]) == [0.5]
        # start values on unconnected inputs are their values until something writes them
        assert block.inputs["u"][0] == 0.5 and block.inputs["enable"][0] == 0.0
        assert block.outputs["y"][0] == 1.0 and block.outputs["count"][0] == 0.0  # y (initial exact) from its start
        block.step(0.0, H)
        assert block.outputs["y"][0] == 1.0 and block.outputs["count"][0] == 1.0  # enable false: y holds
        block.inputs["enable"][:] = 1.0
        block.step(H, H)
        assert block.outputs["y"][0] == 1.0 + 2.5 * 0.5 * H
        block.set_parameter("gain", -1.0)  # tunable Float64 during the run
        block.step(2 * H, H)
        assert block.outputs["y"][0] == integrate(1.0, 2.5, [(0.5, True, H)])[0] + -1.0 * 0.5 * H
        with pytest.raises(FmuError, match=r"set Int32 stop_after failed.*stop_after \(fixed\) cannot be set"):
            block.set_parameter("stop_after", 10)  # fixed: the FMU refuses it after initialisation
        with pytest.raises(StopRequested):  # stop_after = 4 from the start value
            block.step(3 * H, H)
    finally:
        block.terminate()


@pytest.mark.parametrize("start, message", [
    ({"stop_after": 2.5}, "Int32 variable needs a whole number"),
    ({"stop_after": 2**31}, "whole number in the int32 range"),
    ({"enable": 2}, "Boolean variable needs true/false"),
    ({"gain": "high"}, r"must be a number \(a Float64 variable\)"),
    ({"time": 1.0}, "calculated"),
    ({"count": 3}, "calculated and cannot be set"),  # an output with initial = calculated
    ({"nothing": 1.0}, "no variable named"),
])
def test_badly_typed_start_values_are_refused_in_one_line(counter_fmu, start, message):
    with pytest.raises(FmuLoadError, match=message) as err:
        FmuBlock("plant", PERIOD_NS, counter_fmu, start)
    assert "\n" not in str(err.value)


# --------------------------------------------------------------------------- termination


def test_terminate_simulation_raises_stop_requested(counter_fmu):
    block = started(counter_fmu, {"stop_after": 5})
    try:
        block.inputs["u"][:] = 1.0
        with pytest.raises(StopRequested) as stop:
            for k in range(10):
                block.step(k * H, H)
        assert k == 4  # the fifth step asks to stop (after completing: lastSuccessfulTime = 5 h)
        assert stop.value.block == "plant" and stop.value.time_s == pytest.approx(5 * H, abs=1e-12)
        assert stop.value.reason == "count reached stop_after = 5 at t = 0.05 s"  # the FMU's log line
        assert block._slave.getInt32([6]) == [5]
        with pytest.raises(FmuError, match=r"fmi3DoStep returned error at t = 0.05 s: .*fmi3DoStep after the FMU asked to terminate"):
            block.step(5 * H, H)
    finally:
        block.terminate()
    assert block._slave is None


EXPERIMENT = """
[experiment]
name = "fmi3_counter"
duration = 1.0

[blocks.plant]
fmu = "Counter.fmu"
period = 0.01

{events}
"""

#: (time, input, value): u and enable piecewise constant, changed by events
EVENTS = [(0.0, "u", 2.0), (0.1, "u", -1.0), (0.15, "enable", 0.0), (0.2, "enable", 1.0), (0.25, "u", 0.5)]


def _inputs_at(t: float) -> tuple[float, bool]:
    u, enable = 0.0, True
    for time, name, value in EVENTS:
        if time <= t + 1e-12:
            u, enable = (value, enable) if name == "u" else (u, value != 0.0)
    return u, enable


def test_a_run_from_an_experiment_file_steps_and_stops(build, tmp_path, capsys):
    fmu = build(stop_after=30)
    (tmp_path / "Counter.fmu").write_bytes(fmu.read_bytes())
    events = "\n".join(f'[[events]]\ntime = {t}\ntarget = "plant.{name}"\nvalue = {value}\n' for t, name, value in EVENTS)
    path = tmp_path / "counter.toml"
    path.write_text(EXPERIMENT.format(events=events))
    assert cli.main(["run", str(path), "--out", str(tmp_path / "run"), "--no-figures"]) == 0
    assert "stopped" in capsys.readouterr().out
    metadata = json.loads((tmp_path / "run" / "run.json").read_text())
    assert metadata["status"] == "stopped"
    # the 30th step (from t = 0.29 s) completes to 0.3 s and asks to stop: the FMU's last
    # successful time is the stop time; the row the block stopped stepping from is the last
    assert metadata["reason"] == "stopped by 'plant' at t = 0.3 s: count reached stop_after = 30 at t = 0.3 s"
    table = pd.read_csv(tmp_path / "run" / "results.csv")
    assert len(table) == metadata["rows"] == 30 and table["time"].iloc[-1] == pytest.approx(0.29)
    times = table["time"].to_numpy()
    np.testing.assert_array_equal(table["plant.count"], np.arange(30))
    expected = [0.0] + integrate(0.0, 1.0, [(*_inputs_at(t), H) for t in times[:-1]])
    np.testing.assert_allclose(table["plant.y"], expected, rtol=1e-13, atol=1e-15)
    # the hand values: 10 steps of 2.0, 5 of -1.0, 5 held, 5 of -1.0, 4 of 0.5 (to t = 0.29)
    assert table["plant.y"].iloc[-1] == pytest.approx((10 * 2.0 - 5 - 5 + 4 * 0.5) * H, abs=1e-12)


def test_experiment_file_start_values_of_fmi3_variables(counter_fmu, tmp_path):
    """A Float64 start value of an FMI 3.0 FMU given in an experiment file reaches the FMU."""
    from cdrm_cosim.loading.experiment import load_experiment

    (tmp_path / "Counter.fmu").write_bytes(counter_fmu.read_bytes())
    path = tmp_path / "counter.toml"
    path.write_text(EXPERIMENT.format(events="").replace('period = 0.01\n', 'period = 0.01\nstart = { gain = 2.5 }\n'))
    experiment = load_experiment(path)
    assert experiment.block("plant").start_values == {"gain": 2.5}


# --------------------------------------------------------------------------- another importer


def test_fmpy_simulate_fmu_gives_the_same_y(build):
    """fmpy's own co-simulation loop (its Input, doStep and Recorder) on the same FMU, with the
    same piecewise-constant inputs as a table with steps at the event times, against the
    FMU block stepped tick by tick."""
    from fmpy import simulate_fmu

    fmu = build(stop_after=30)
    rows = [(0.0, *_inputs_at(0.0))]
    for time, name, value in EVENTS:
        if time == 0.0:
            continue
        u, enable = rows[-1][1], rows[-1][2]
        rows.append((time, u, enable))  # the value up to the event, then the new one from it on
        rows.append((time, value if name == "u" else u, (value != 0.0) if name == "enable" else enable))
    rows.append((1.0, rows[-1][1], rows[-1][2]))
    signals = np.array(rows, dtype=[("time", np.float64), ("u", np.float64), ("enable", np.bool_)])
    start = {"gain": 1.5}
    result = simulate_fmu(str(fmu), start_time=0.0, stop_time=1.0, output_interval=H, input=signals,
                          start_values=start, output=["y", "count"])
    # fmpy records the step that asked to stop, then ends: rows at 0, 0.01, ..., 0.3
    assert len(result) == 31 and result["time"][-1] == pytest.approx(0.3)
    np.testing.assert_array_equal(result["count"], np.arange(31))

    block = started(fmu, start)
    y = [block.outputs["y"][0]]
    try:
        with pytest.raises(StopRequested):
            for k in range(100):
                block.inputs["u"][:], block.inputs["enable"][:] = _inputs_at(k * H)
                block.step(k * H, H)
                y.append(block.outputs["y"][0])
    finally:
        block.terminate()
    assert k == 29 and len(y) == 30  # the block raises before reading the outputs of the stopping step
    np.testing.assert_allclose(result["y"][:30], y, rtol=1e-12, atol=1e-15)
    expected = [0.0] + integrate(0.0, 1.5, [(*_inputs_at(k * H), H) for k in range(30)])
    np.testing.assert_allclose(result["y"], expected, rtol=1e-12, atol=1e-15)
    assert math.isclose(expected[-1], 1.5 * (10 * 2.0 - 5 - 5 + 5 * 0.5) * H, abs_tol=1e-12)


def test_fmi3_refusals_are_worded_for_fmi3(counter_fmu, tmp_path, capsys):
    """An event on the fixed Int32 parameter stop_after is refused with FMI 3.0's rule."""
    (tmp_path / "Counter.fmu").write_bytes(counter_fmu.read_bytes())
    path = tmp_path / "counter.toml"
    path.write_text(EXPERIMENT.format(events='[[events]]\ntime = 0.1\ntarget = "plant.stop_after"\nvalue = 3\n'))
    assert cli.main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "FMI 3.0 forbids setting it after initialisation" in err and "FMI 2.0" not in err
