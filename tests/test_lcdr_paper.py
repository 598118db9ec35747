"""The LCDR paper's claims (Alikhani & Vali, Sec. 6) on 3-s versions of the shipped experiments at the
default motor-cable level (pairs on shared spools, elastic cables): under the 10 N sinusoidal
disturbance the PIID sliding mode tracks better than the PID computed torque, without it both
track, the platform stays level, every distribution is feasible; and the plant's cable wrench
equals the model's J t."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.family import load_model
from cdrm_cosim.running.runner import run_experiment
from plant_models.export import ensure_fmu
from fmu_slave import Slave, vec

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def _run(name, tmp_path_factory, *overrides):
    out = tmp_path_factory.mktemp(name)
    experiment = load_experiment(EXPERIMENTS / f"{name}.toml", ["experiment.duration=3.0", *overrides])
    assert run_experiment(experiment, out, show_progress=False).status == "complete"
    return pd.read_csv(out / "results.csv"), json.loads((out / "run.json").read_text())


@pytest.fixture(scope="module")
def disturbed(tmp_path_factory):
    return _run("lcdr_circle", tmp_path_factory)


@pytest.fixture(scope="module")
def quiet(tmp_path_factory):
    return _run("lcdr_circle_quiet", tmp_path_factory)


def _columns(results, prefix):
    return results[[c for c in results.columns if c.startswith(prefix + "[") or c == prefix]].to_numpy()


def _rms_error(results, loop):
    error = _columns(results, f"{loop}.position") - _columns(results, "reference.q")
    return float(np.sqrt((error[results["time"] >= 0.5] ** 2).mean()))


def test_sliding_mode_beats_pid_under_the_disturbance(disturbed):
    results, _ = disturbed
    smc, pid = _rms_error(results, "smc"), _rms_error(results, "pid")
    assert smc < pid / 5, (smc, pid)


def test_both_track_without_the_disturbance(quiet):
    results, _ = quiet
    for loop in ("smc", "pid"):
        assert _rms_error(results, loop) < 1e-3, loop


def test_platform_stays_level_and_every_distribution_is_feasible(disturbed):
    """The parallelograms hold the orientation by physics in a plant that could tilt."""
    results, _ = disturbed
    for loop in ("smc", "pid"):
        assert np.degrees(np.abs(results[f"{loop}.tilt"]).max()) < 0.2, loop
        assert results[f"{loop}_tensions.infeasible_count"].iloc[-1] == 0, loop
        desired = _columns(results, f"{loop}_tensions.tension")
        assert desired.min() >= 5.0 - 1e-9 and desired.max() <= 200.0 + 1e-9, loop


def test_distributed_tensions_produce_the_controllers_wrench():
    """J t = w to 1e-9 along the circle for the warm-started per-step LP."""
    robot = load_model("lcdr")
    step = robot.allocation_step("lp")
    tension = np.empty(robot.n_cables)
    for beta in np.linspace(0.0, 2 * np.pi, 40):
        x = np.array([-0.1 * np.cos(beta), -0.1 * np.sin(beta), -0.4])
        wrench = robot.inverse_dynamics(x, np.zeros(3), np.array([np.sin(beta), np.cos(beta), 0.0]))
        wrench[:3] += 8.0 * np.array([np.sin(3 * beta), np.cos(2 * beta), np.sin(beta)])
        assert step(x, np.zeros(3), wrench, False, tension) == 0
        np.testing.assert_allclose(robot.structure_matrix(x) @ tension, wrench, atol=1e-9)
        assert tension.min() >= robot.t_min - 1e-9


def test_plant_cable_wrench_equals_the_models_J_t(tmp_path):
    """The ideal-cable FMU, started level at several positions with arbitrary tensions: its
    cable wrench about P_m equals the controller model's J t (two independent codes)."""
    robot = load_model("lcdr")
    path = ensure_fmu("lcdr", "ideal-cable", tmp_path)["plant"]
    rng = np.random.default_rng(4)
    for x in ([-0.1, 0.0, -0.4], [0.05, -0.08, -0.5], [0.0, 0.1, -0.35]):
        tensions = rng.uniform(5.0, 60.0, robot.n_cables)
        slave = Slave(path, start=vec("x0", x))
        slave.set(vec("tension", tensions))
        wrench = slave.get("cable_wrench", 6)
        slave.close()
        np.testing.assert_allclose(wrench, robot.structure_matrix(np.array(x)) @ tensions, atol=1e-9)
