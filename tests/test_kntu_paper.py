"""The KNTU paper's claims (Babaghasabha et al., Sec. 4.3) on 10-s versions of the shipped experiments, at
the ideal-cable level with the camera in the loop: tracking errors of order 1e-3, every cable
taut, and the PD's vertical sag against its closed-form prediction."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.family import load_model
from cdrm_cosim.running.runner import run_experiment

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


@pytest.fixture(scope="module", params=["kntu_x_motion", "kntu_rotation"])
def run(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(request.param)
    experiment = load_experiment(EXPERIMENTS / f"{request.param}.toml", ["experiment.duration=10.0"])
    assert run_experiment(experiment, out, show_progress=False).status == "complete"
    return pd.read_csv(out / "results.csv"), json.loads((out / "run.json").read_text())


def _columns(results, prefix):
    return results[[c for c in results.columns if c.startswith(prefix)]].to_numpy()


def test_tracking_errors_of_order_1e_3(run):
    results, _ = run
    after_transient = results["time"] >= 1.0
    for loop in ("dynamic", "kinematic"):
        error = _columns(results, f"{loop}.pose")[after_transient] - _columns(results, "reference.q")[after_transient]
        assert np.sqrt((error ** 2).mean(axis=0)).max() < 2e-3, loop
        assert np.abs(error).max() < 5e-3, loop


def test_every_cable_stays_taut(run):
    results, _ = run
    t_min = load_model("kntu").t_min
    for loop in ("dynamic", "kinematic"):
        tension = _columns(results, f"{loop}.cable_tension")[1:]  # the plant's first sample precedes any command
        assert tension.min() >= t_min - 0.5, loop
        assert results[f"{loop}_forces.infeasible_count"].iloc[-1] == 0, loop


def test_pd_sags_by_the_missing_weight_over_its_stiffness(run):
    """Without adaptation the PD holds the as-built 6 kg with the nominal 5 kg's feed-forward: at
    rest the vertical sliding surface carries the deficit, K_D Λ ỹ = −(m − m̂) g."""
    results, metadata = run
    true_mass, nominal = load_model("kntu_true").params.inertia.mass, load_model("kntu")
    gains = metadata["resolved_experiment"]["blocks"]["pd_controller"]["params"]
    stiffness = gains["K_D"][1] * gains["Lambda"][0]  # K_D Λ on the y axis
    predicted = -(true_mass - nominal.params.inertia.mass) * nominal.params.geometry.gravity / stiffness
    assert results["pd.pose[2]"].iloc[-1] == pytest.approx(predicted, rel=0.05)
    # the adaptive loops learn the mass instead and do not sag
    assert abs(results["dynamic.pose[2]"].iloc[-1]) < abs(predicted) / 2
    assert abs(results["dynamic_controller.a_hat[1]"].iloc[-1] - true_mass) < abs(nominal.params.inertia.mass - true_mass)
