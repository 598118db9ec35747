"""Real-time pacing (run --realtime): the pacer's bookkeeping on a clock the test drives, and a
run with a deliberately slow block whose late ticks are counted in run.json. (The 10-s KNTU
pacing check at 1 kHz is a measurement: docs/benchmarks.md.)"""

import json
import time
from dataclasses import dataclass

import pytest

from cdrm_cosim import cli
from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.python_block import BLOCK_TYPES, PythonBlock, register_block
from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.running.pacing import Pacer
from cdrm_cosim.running.runner import run_experiment

SLOW_S = 0.005  #: the slow block's cost on its slow ticks (five 1-ms ticks)
SLOW_EVERY = 20


class _Slow(PythonBlock):
    """y = u; every SLOW_EVERY-th step computes (spins) for SLOW_S."""

    @dataclass(frozen=True)
    class Parameters:
        pass

    feedthrough = True

    def declare_ports(self):
        return (Port("u", 1),), (Port("y", 1),)

    def initialize(self, t0):
        self.steps = 0

    def step(self, t, dt):
        self.steps += 1
        if self.steps % SLOW_EVERY == 0:
            until = time.perf_counter() + SLOW_S
            while time.perf_counter() < until:
                pass
        self.outputs["y"][:] = self.inputs["u"]


if "test_slow" not in BLOCK_TYPES:
    register_block("test_slow")(_Slow)


class _Clock:
    """A clock that moves only when told to (the ticks' work) or slept on (the pacer)."""

    def __init__(self):
        self.now = 100.0
        self.slept = []

    def __call__(self):
        return self.now

    def sleep(self, seconds):
        self.slept.append(seconds)
        self.now += seconds


def test_pacer_waits_for_each_deadline_and_counts_late_ticks():
    clock = _Clock()
    pacer = Pacer(2.0, 1_000_000, 10_000_000, clock=clock, sleep=clock.sleep)  # 1 ms ticks at 2x: 0.5 ms each
    pacer.start(1_000_000)
    # the third tick takes 1.5 ms: it ends 1 ms late, the next two (0.1 ms each) win 0.4 ms back each
    work = [0.1e-3, 0.1e-3, 1.5e-3, 0.1e-3, 0.1e-3, 0.1e-3]
    for k, seconds in enumerate(work, start=2):
        clock.now += seconds
        pacer.tick(k * 1_000_000)
    summary = pacer.summary()
    assert summary["ticks"] == 6 and summary["overruns"] == 3
    assert summary["lateness_s"]["max"] == pytest.approx(1.0e-3)  # deadline 1.5 ms after the start, ended at 2.5
    assert summary["lateness_s"]["p50"] == pytest.approx(0.1e-3)  # of 0, 0, 1, 0.6, 0.2, 0 ms
    assert clock.slept == pytest.approx([0.4e-3, 0.4e-3, 0.2e-3])  # ticks 1, 2 and 6 waited; 3-5 went on at once
    assert summary["achieved_factor"] == pytest.approx(2.0)  # caught up by the end
    assert "3 late of 6" in pacer.line()


def test_pacer_refuses_a_factor_that_is_not_positive():
    with pytest.raises(ValueError, match="must be > 0"):
        Pacer(0.0, 1_000_000, 10_000_000)


def test_a_slow_block_makes_late_ticks_that_run_json_counts(tmp_path):
    path = tmp_path / "slow.toml"
    path.write_text("""
connections = ["reference.q -> slow.u"]

[experiment]
name = "slow"
duration = 0.2

[blocks.reference]
type = "sinusoid"
period = 0.001
params = { amplitude = [1.0], frequency = [1.0] }

[blocks.slow]
type = "test_slow"
period = 0.001
""")
    outcome = run_experiment(load_experiment(path), tmp_path / "run", show_progress=False, realtime=1.0)
    assert outcome.status == "complete"
    paced = json.loads((tmp_path / "run" / "run.json").read_text())["realtime"]
    slow_ticks = 200 // SLOW_EVERY  # at 19, 39, …, 199 ms: all after the clock started (after the tick at 0)
    assert paced["factor"] == 1.0 and paced["ticks"] == 199
    assert paced["overruns"] >= slow_ticks  # each slow tick ends 4 ms late, at least
    assert paced["lateness_s"]["max"] >= SLOW_S - 0.001
    assert 0 < paced["achieved_factor"] <= 1.0 + 1e-3


def test_realtime_needs_a_positive_factor(tmp_path, capsys):
    assert cli.main(["run", "experiments/pid_mass_spring.toml", "--realtime", "0", "--out", str(tmp_path)]) == 2
    assert "--realtime: the factor must be > 0" in capsys.readouterr().err


def test_run_json_has_no_pacing_without_the_flag(tmp_path):
    path = tmp_path / "fast.toml"
    path.write_text("""
[experiment]
name = "fast"
duration = 0.01

[blocks.reference]
type = "sinusoid"
period = 0.001
params = { amplitude = [1.0], frequency = [1.0] }
""")
    run_experiment(load_experiment(path), tmp_path / "run", show_progress=False)
    assert json.loads((tmp_path / "run" / "run.json").read_text())["realtime"] is None
