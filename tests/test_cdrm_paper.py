"""The first paper's claims as acceptance tests, on short versions of the experiments (the
quintic motion compressed to 2 s, 3 s simulated): the adaptive controller tracks better than
the PID baseline with and without the 0.5 kg payload, and once θ̂ has converged it keeps every
cable at or above t_min − 0.5 N while the PID lets cables sag below t_min."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.reporting.report import loop_metrics, write_report
from cdrm_cosim.running.runner import run_experiment

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
SHORT = ["experiment.duration=3.0", "blocks.reference.params.duration=2.0"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    dirs = {}
    for name in ("cdrm8_adaptive_vs_pid", "cdrm8_payload"):
        experiment = load_experiment(EXPERIMENTS / f"{name}.toml", SHORT)
        assert run_experiment(experiment, out / name, show_progress=False).status == "complete"
        dirs[name] = out / name
    return dirs


#: latest θ̂ convergence time (s) per run: measured 0.87 s (no load) and 2.45 s (payload)
CONVERGED_BY = {"cdrm8_adaptive_vs_pid": 1.5, "cdrm8_payload": 2.75}


@pytest.mark.parametrize("name", ["cdrm8_adaptive_vs_pid", "cdrm8_payload"])
def test_adaptive_tracks_better_and_keeps_the_cables_taut(runs, name):
    metrics = {m.label: m for m in loop_metrics(runs[name])}
    adaptive, pid = metrics["adaptive"], metrics["PID"]
    # RMS after the 1-s transient: PID/adaptive measured 71× (no load) and 24× (payload)
    assert adaptive.rms_error < pid.rms_error / 15
    # θ̂ converged (within 2 % of its final value, the report's band) well before the end, so
    # the tension claims below cover ≥ 0.25 s; and it has settled: over the last 0.5 s it moved
    # by < 1.5 % of its norm (measured 0.27 % and 0.58 %), so "final" is not a moving target
    assert adaptive.converged_at < CONVERGED_BY[name]
    table = pd.read_csv(runs[name] / "results.csv")
    theta = table[[c for c in table.columns if c.startswith("adaptive_controller.theta_hat")]].to_numpy()
    assert theta.shape[1] == 88
    half_second_ago = theta[np.searchsorted(table["time"].to_numpy(), 2.5)]
    assert np.linalg.norm(theta[-1] - half_second_ago) < 0.015 * np.linalg.norm(theta[-1])
    assert adaptive.min_tension >= 20.0 - 0.5
    assert adaptive.time_below_t_min == 0.0
    assert pid.min_tension < 20.0 - 0.5  # the paper's Fig. 12: the PID dips below t_min
    assert adaptive.infeasible_steps == 0


def test_each_loop_runs_as_its_own_simulation(runs):
    """The two loops share only the reference: two parts, each with its own copy of the
    reference, and each loop's real-time factor in the metrics is its part's."""
    metadata = json.loads((runs["cdrm8_adaptive_vs_pid"] / "run.json").read_text())
    parts = metadata["parts"]
    assert set(parts) == {"adaptive", "pid"}
    assert {"reference", "adaptive_controller", "adaptive"} <= set(parts["adaptive"]["blocks"])
    assert {"reference", "pid_controller", "pid"} <= set(parts["pid"]["blocks"])
    assert "reference.q" in parts["adaptive"]["signals"] and "pid.q" in parts["pid"]["signals"]
    metrics = {m.label: m for m in loop_metrics(runs["cdrm8_adaptive_vs_pid"])}
    assert metrics["adaptive"].real_time_factor == parts["adaptive"]["real_time_factor"] > 0
    assert metrics["PID"].real_time_factor == parts["pid"]["real_time_factor"] > 0


def test_report_has_figures_and_the_metrics_table(runs, tmp_path):
    report = write_report(list(runs.values()), tmp_path / "report.md")
    text = report.read_text()
    assert "| cdrm8_payload | adaptive |" in text and "| cdrm8_adaptive_vs_pid | PID |" in text
    figures = sorted(p.name for p in (tmp_path / "report_figures").glob("*.png"))
    for run in runs:
        for kind in ("joint_errors", "tension", "theta", "motor_torque"):
            assert f"{run}_{kind}.png" in figures
            assert f"report_figures/{run}_{kind}.png" in text


def test_model_validation_torques_agree_within_a_tenth_of_a_percent(tmp_path):
    """Paper Fig. 9: the plant (its own CRBA/RNEA and virtual-work cable forces) turns the model's
    tensions into the model's inverse-dynamics torques to 0.1 %; one cable per joint at t_min."""
    from cdrm_cosim.reporting.report import torque_agreement

    experiment = load_experiment(EXPERIMENTS / "cdrm8_model_validation.toml", ["experiment.duration=1.0"])
    assert run_experiment(experiment, tmp_path / "run", show_progress=False).status == "complete"
    assert torque_agreement(tmp_path / "run") < 1e-3
    (metrics,) = loop_metrics(tmp_path / "run")
    assert metrics.min_tension == pytest.approx(20.0, abs=1e-6)
    assert metrics.max_error < 5e-3  # the open-loop drift after 1 s, rad
    assert metrics.infeasible_steps == 0
