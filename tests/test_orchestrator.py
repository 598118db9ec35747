"""Multi-rate semantics against hand-computed sequences, a closed loop against python-control,
algebraic loops, failures midway, determinism."""

import json
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np
import pandas as pd
import pytest

from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.python_block import PythonBlock
from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.orchestrator.schedule import Connection, ScheduleError
from cdrm_cosim.orchestrator.simulation import Simulation
from cdrm_cosim.running.runner import run_experiment
from waiting import DEADLINE_S, data_rows, wait_until

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


class Clock(PythonBlock):
    """Outputs the time at which it last stepped (feed-through source)."""

    @dataclass(frozen=True)
    class Parameters:
        pass

    def declare_ports(self):
        return (), (Port("t"),)

    def step(self, t, dt):
        self.outputs["t"][0] = t


class Probe(PythonBlock):
    """Records (t, input) whenever it steps; passes its input on."""

    @dataclass(frozen=True)
    class Parameters:
        pass

    def declare_ports(self):
        self.log = []
        return (Port("u"),), (Port("y"),)

    def step(self, t, dt):
        self.log.append((round(t * 1000, 6), float(self.inputs["u"][0])))
        self.outputs["y"][:] = self.inputs["u"]


class Delay(Probe):
    """y(t + dt) = u(t): not feed-through."""

    feedthrough = False


def _simulate(blocks, connections, end_ms, coupling="jacobi"):
    simulation = Simulation(blocks, [Connection(*c) for c in connections], coupling=coupling)
    simulation.setup(0.0)
    simulation.run(end_ms * 1_000_000)
    simulation.terminate()
    return simulation


def _ms(x):
    return int(x * 1_000_000)


def test_fast_to_slow_samples_the_latest_value():
    clock, probe = Clock("clock", _ms(1), None), Probe("probe", _ms(4), None)
    _simulate([clock, probe], [("clock", "t", "probe", "u")], 12)
    assert probe.log == [(0.0, 0.0), (4.0, 0.004), (8.0, 0.008), (12.0, 0.012)]


def test_slow_to_fast_holds_the_value():
    clock, probe = Clock("clock", _ms(4), None), Probe("probe", _ms(1), None)
    _simulate([clock, probe], [("clock", "t", "probe", "u")], 9)
    assert [v for _, v in probe.log] == [0.0] * 4 + [0.004] * 4 + [0.008] * 2


def test_non_multiple_periods_are_refused():
    clock, probe = Clock("clock", _ms(2), None), Probe("probe", _ms(3), None)
    with pytest.raises(ScheduleError, match="not integer multiples"):
        Simulation([clock, probe], [Connection("clock", "t", "probe", "u")])


def test_delay_publishes_one_period_later():
    """A 2-ms non-feed-through block fed at 1 ms: its output at t is its input at t - 2 ms,
    updated only on its own ticks."""
    clock, delay, probe = Clock("clock", _ms(1), None), Delay("delay", _ms(2), None), Probe("probe", _ms(1), None)
    _simulate([clock, delay, probe], [("clock", "t", "delay", "u"), ("delay", "y", "probe", "u")], 6)
    assert [v for _, v in probe.log] == [0.0, 0.0, 0.0, 0.0, 0.002, 0.002, 0.004]


def test_algebraic_loop_is_refused_with_the_cycle_named():
    a, b = Probe("a", _ms(1), None), Probe("b", _ms(1), None)
    with pytest.raises(ScheduleError, match="algebraic loop .* a -> b -> a|algebraic loop .* b -> a -> b"):
        Simulation([a, b], [Connection("a", "y", "b", "u"), Connection("b", "y", "a", "u")])


class PlusOne(Probe):
    """Feed-through: y = u + 1 (logs its input)."""

    def step(self, t, dt):
        super().step(t, dt)
        self.outputs["y"][:] = self.inputs["u"] + 1.0


def test_unit_delay_breaks_the_loop():
    """a (feed-through, y = u + 1) and a 1-ms unit delay in a loop: a reads at t what it
    produced at t - 1 ms, so its input counts 0, 1, 2, 3 (the delay starts at 0). A delay
    that passed its input on in the same tick would be an algebraic loop; one that held its
    output longer would repeat values."""
    a, d = PlusOne("a", _ms(1), None), Delay("d", _ms(1), None)
    _simulate([a, d], [("a", "y", "d", "u"), ("d", "y", "a", "u")], 4)
    assert a.log == [(0.0, 0.0), (1.0, 1.0), (2.0, 2.0), (3.0, 3.0), (4.0, 4.0)]
    assert d.log == [(0.0, 1.0), (1.0, 2.0), (2.0, 3.0), (3.0, 4.0)]  # the final tick steps no delay


class Affine(PythonBlock):
    """Not feed-through: publishes its state x; a step sets x = gain·u + bias and logs (t, u)."""

    feedthrough = False

    @dataclass(frozen=True)
    class Parameters:
        gain: float
        bias: float

    def declare_ports(self):
        self.log = []
        return (Port("u"),), (Port("y"),)

    def step(self, t, dt):
        self.log.append((round(t * 1000, 6), float(self.inputs["u"][0])))
        self.outputs["y"][0] = self.params.gain * self.inputs["u"][0] + self.params.bias


def _affine_loop(coupling, order=("a", "b")):
    """a: x_a ← x_b + 1 and b: x_b ← 2·x_a, both 1-ms, non-feed-through, exchanging their
    states every tick; ``order`` is the declaration (= stepping) order; a feed-through probe
    records what b publishes."""
    blocks = {"a": Affine("a", _ms(1), Affine.Parameters(1.0, 1.0)),
              "b": Affine("b", _ms(1), Affine.Parameters(2.0, 0.0))}
    probe = Probe("probe", _ms(1), None)
    _simulate([blocks[n] for n in order] + [probe], [("a", "y", "b", "u"), ("b", "y", "a", "u"),
                                                     ("b", "y", "probe", "u")], 5, coupling=coupling)
    return blocks["a"].log, blocks["b"].log, probe.log


def test_jacobi_exchanges_the_values_published_at_t():
    """Both read the states at t, then both step: (x_a, x_b) = (0,0), (1,0), (1,2), (3,2),
    (3,6), (7,6); the order of the blocks does not matter."""
    for order in (("a", "b"), ("b", "a")):
        a_log, b_log, probe_log = _affine_loop("jacobi", order)
        assert [u for _, u in a_log] == [0.0, 0.0, 2.0, 2.0, 6.0]  # x_b(t)
        assert [u for _, u in b_log] == [0.0, 1.0, 1.0, 3.0, 3.0]  # x_a(t)
        assert probe_log == [(0.0, 0.0), (1.0, 0.0), (2.0, 2.0), (3.0, 2.0), (4.0, 6.0), (5.0, 6.0)]


def test_gauss_seidel_passes_fresh_outputs_on_in_stepping_order():
    """a steps first, b reads a's state after this tick's step: (0,0), (1,2), (3,6), (7,14),
    (15,30), (31,62). Declared b first, b steps first and a reads fresh b: (0,0), (1,0),
    (3,2), (7,6), (15,14), (31,30)."""
    a_log, b_log, probe_log = _affine_loop("gauss-seidel")
    assert [u for _, u in a_log] == [0.0, 2.0, 6.0, 14.0, 30.0]  # x_b(t), published
    assert [u for _, u in b_log] == [1.0, 3.0, 7.0, 15.0, 31.0]  # x_a(t + 1 ms), fresh
    assert [u for _, u in probe_log] == [0.0, 2.0, 6.0, 14.0, 30.0, 62.0]
    a_log, b_log, probe_log = _affine_loop("gauss-seidel", ("b", "a"))
    assert [u for _, u in b_log] == [0.0, 1.0, 3.0, 7.0, 15.0]  # x_a(t), published
    assert [u for _, u in a_log] == [0.0, 2.0, 6.0, 14.0, 30.0]  # x_b(t + 1 ms), fresh
    assert [u for _, u in probe_log] == [0.0, 0.0, 2.0, 6.0, 14.0, 30.0]


def test_gauss_seidel_with_different_rates_reads_fresh_only_from_blocks_due_now():
    """a at 1 ms, b at 2 ms: at the ticks where only a is due, a reads b's held published
    state; where both are due, b (stepped after a) reads a's fresh state."""
    a = Affine("a", _ms(1), Affine.Parameters(1.0, 1.0))
    b = Affine("b", _ms(2), Affine.Parameters(2.0, 0.0))
    _simulate([a, b], [("a", "y", "b", "u"), ("b", "y", "a", "u")], 6, coupling="gauss-seidel")
    # t=0: a ← 0+1 = 1, b ← 2·1 = 2 (published from 2 ms); t=1: a ← 0+1 = 1 (b still publishes 0);
    # t=2: a ← 2+1 = 3, b ← 6; t=3: a ← 3; t=4: a ← 7, b ← 14; t=5: a ← 7
    assert a.log == [(0.0, 0.0), (1.0, 0.0), (2.0, 2.0), (3.0, 2.0), (4.0, 6.0), (5.0, 6.0)]
    assert b.log == [(0.0, 1.0), (2.0, 3.0), (4.0, 7.0)]


def test_feedthrough_chain_runs_in_dependency_order():
    clock, first, second = Clock("clock", _ms(1), None), Probe("first", _ms(1), None), Probe("second", _ms(1), None)
    # declared out of order: second reads first, first reads clock
    _simulate([second, first, clock], [("first", "y", "second", "u"), ("clock", "t", "first", "u")], 2)
    assert second.log == [(0.0, 0.0), (1.0, 0.001), (2.0, 0.002)]


def _closed_loop_reference(duration_s=2.0, h=1e-3, m=1.0, k=100.0, c=2.0, x0=0.1, kp=50.0, ki=20.0, kd=5.0,
                           limit=20.0, ref_duration=1.0):
    """The same loop computed independently: exact ZOH discretisation by python-control,
    the PID recursion written out, the quintic reference from its formula."""
    plant = control.c2d(control.ss([[0.0, 1.0], [-k / m, -c / m]], [[0.0], [1.0 / m]], [[1.0, 0.0]], [[0.0]]), h)
    ad, bd = np.asarray(plant.A), np.asarray(plant.B)[:, 0]
    x = np.array([x0, 0.0])
    integral, previous = 0.0, x0
    positions = []
    for step in range(int(round(duration_s / h)) + 1):
        t = step * h
        s = min(t / ref_duration, 1.0)
        reference = 0.1 - 0.1 * (10 * s**3 - 15 * s**4 + 6 * s**5)
        y = x[0]
        positions.append(y)
        error = reference - y
        unsaturated = kp * error + integral - kd * (y - previous) / h
        u = min(max(unsaturated, -limit), limit)
        if not ((unsaturated > limit and error > 0) or (unsaturated < -limit and error < 0)):
            integral += h * ki * error
        previous = y
        x = ad @ x + bd * u
    return np.array(positions)


def test_pid_closed_loop_equals_the_discrete_loop_of_python_control(tmp_path):
    experiment = load_experiment(EXPERIMENTS / "pid_mass_spring.toml")
    outcome = run_experiment(experiment, tmp_path, show_progress=False)
    assert outcome.status == "complete"
    table = pd.read_csv(tmp_path / "results.csv")
    expected = _closed_loop_reference()
    assert len(table) == len(expected)
    assert np.abs(table["plant.position"].to_numpy() - expected).max() <= 1e-9
    assert abs(expected[-1]) < 0.01 < abs(expected[0])  # and the loop did regulate


def test_runs_are_byte_identical(tmp_path):
    for name in ("a", "b"):
        assert run_experiment(load_experiment(EXPERIMENTS / "pid_mass_spring.toml"), tmp_path / name,
                              show_progress=False).status == "complete"
    assert (tmp_path / "a" / "results.csv").read_bytes() == (tmp_path / "b" / "results.csv").read_bytes()


def test_run_metadata(tmp_path):
    run_experiment(load_experiment(EXPERIMENTS / "pid_mass_spring.toml"), tmp_path, show_progress=False)
    metadata = json.loads((tmp_path / "run.json").read_text())
    assert metadata["status"] == "complete" and metadata["reason"] is None
    assert metadata["units"]["plant.position"] == "m"
    assert len(metadata["experiment_sha256"]) == 64
    assert len(metadata["blocks"]["plant"]["sha256"]) == 64
    assert metadata["real_time_factor"] > 0.0  # a speed, not a pass/fail criterion (see benchmarks)


def test_fmu_error_midway_keeps_rows_and_says_why(tmp_path):
    """A generated plant that returns fmi2Error once its state passes a threshold."""
    from plant_models.fmugen import build_fmu
    from plant_models.fmugen.examples import threshold_error_plant

    fmu = build_fmu(threshold_error_plant(), tmp_path / "fmus")
    exp_file = tmp_path / "failing.toml"
    exp_file.write_text(f"""
[experiment]
name = "failing"
duration = 5.0
[blocks.plant]
fmu = "{fmu}"
period = 0.01
""")
    outcome = run_experiment(load_experiment(exp_file), tmp_path / "run", show_progress=False)
    assert outcome.status == "failed" and outcome.exit_code == 1
    metadata = json.loads((tmp_path / "run" / "run.json").read_text())
    assert metadata["status"] == "failed"
    assert "fmi2DoStep returned error" in metadata["reason"]
    table = pd.read_csv(tmp_path / "run" / "results.csv")
    assert len(table) == metadata["rows"] > 1
    assert table["time"].iloc[-1] == pytest.approx(metadata["last_recorded_time_s"])
    assert table["time"].iloc[-1] < 5.0
    np.testing.assert_allclose(np.diff(table["time"]), 0.01)


def test_offset_block_runs_at_offset_plus_multiples_of_its_period():
    """Sample time [4 ms, 1 ms] fed by a 1-ms clock: runs at 1, 5, 9 ms with the clock's
    value at those times; its output holds its initial value before the first run."""
    clock, probe, after = Clock("clock", _ms(1), None), Probe("probe", _ms(4), None), Probe("after", _ms(1), None)
    probe.offset_ns = _ms(1)
    _simulate([clock, probe, after], [("clock", "t", "probe", "u"), ("probe", "y", "after", "u")], 10)
    assert [t for t, _ in probe.log] == [1.0, 5.0, 9.0]
    assert [v for _, v in probe.log] == pytest.approx([0.001, 0.005, 0.009], abs=1e-15)
    assert [v for _, v in after.log] == pytest.approx([0.0] + [0.001] * 4 + [0.005] * 4 + [0.009] * 2, abs=1e-15)


def test_offset_in_an_experiment_file(tmp_path):
    exp = tmp_path / "offset.toml"
    exp.write_text("""
[experiment]
name = "offset"
duration = 0.01
[blocks.wave]
type = "sinusoid"
period = 0.004
offset = 0.001
params = { amplitude = [1.0], frequency = [25.0] }
""")
    run_experiment(load_experiment(exp), tmp_path / "run", show_progress=False)
    table = pd.read_csv(tmp_path / "run" / "results.csv")
    assert len(table) == 11  # base tick = gcd(4 ms, 1 ms) = 1 ms
    wave = table["wave.q"].to_numpy()
    expected = [0.0] + [np.sin(2 * np.pi * 25.0 * t) for t in (0.001,) * 4 + (0.005,) * 4 + (0.009,) * 2]
    np.testing.assert_allclose(wave, expected, atol=1e-15)


def test_ctrl_c_keeps_the_rows_and_says_interrupted(tmp_path):
    import signal
    import subprocess
    import sys

    exp = tmp_path / "long.toml"
    exp.write_text("""
[experiment]
name = "long"
duration = 600.0
[blocks.wave]
type = "sinusoid"
period = 0.0001
params = { amplitude = [1.0], frequency = [1.0] }
""")
    process = subprocess.Popen([sys.executable, "-m", "cdrm_cosim.cli", "run", str(exp), "--out", str(tmp_path / "run"),
                                "--no-figures"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    results = tmp_path / "run" / "results.csv"
    wait_until(lambda: data_rows(results) > 100, "100 rows written", alive=lambda: process.poll() is None)
    process.send_signal(signal.SIGINT)
    _out, err = process.communicate(timeout=DEADLINE_S)
    assert process.returncode == 130, err
    metadata = json.loads((tmp_path / "run" / "run.json").read_text())
    assert metadata["status"] == "interrupted" and "Ctrl-C" in metadata["reason"]
    table = pd.read_csv(results)
    assert len(table) == metadata["rows"] > 10
    np.testing.assert_allclose(np.diff(table["time"]), 1e-4, rtol=1e-9)
    assert "Traceback" not in err


def test_scenario_events_set_an_input_and_a_parameter(tmp_path):
    """At 0.5 s a 10 N force is switched on and at 1.0 s the spring is stiffened to 400 N/m;
    the recorded motion equals the exact ZOH recursion with the same switches."""
    exp = tmp_path / "events.toml"
    exp.write_text("""
[experiment]
name = "events"
duration = 1.5
[blocks.plant]
plant = "examples/mass_spring_damper"
period = 0.001
start = { x0 = 0.1 }
[[events]]
time = 0.5
target = "plant.force"
value = 10.0
[[events]]
time = 1.0
target = "plant.k"
value = 400.0
""")
    assert run_experiment(load_experiment(exp), tmp_path / "run", show_progress=False).status == "complete"
    position = pd.read_csv(tmp_path / "run" / "results.csv")["plant.position"].to_numpy()
    h, x, expected = 1e-3, np.array([0.1, 0.0]), []
    for step in range(1501):
        expected.append(x[0])
        k = 400.0 if step >= 1000 else 100.0
        force = 10.0 if step >= 500 else 0.0
        discrete = control.c2d(control.ss([[0.0, 1.0], [-k, -2.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]]), h)
        x = np.asarray(discrete.A) @ x + np.asarray(discrete.B)[:, 0] * force
    np.testing.assert_allclose(position, expected, atol=1e-9)
