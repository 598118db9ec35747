"""The report says what the run did: whether its parts ran in parallel (run.json ``jobs``), the
whole run's real-time factor from the run's wall time when they did, each loop's tension
metrics and ``converged_at`` from that loop alone (a PID loop's do not move when only the
adaptive gains change), a run without a ``[report]`` table skipped with a note in a report
over several runs, and what kind of RMS its "RMS error" is."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import cdrm_cosim.reporting.report as R
from cdrm_cosim import api, cli

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
#: the adaptive loop's gains of the flagship, and the same with Γ scaled by 4
GAMMA = "blocks.adaptive_controller.params.Gamma"


@pytest.fixture(scope="module")
def flagship(tmp_path_factory):
    """The flagship comparison, 1.5 s, twice: as shipped and with only the adaptive loop's Γ changed."""
    root = tmp_path_factory.mktemp("truth")
    runs = {}
    for name, gamma in (("shipped", [1.0, 0.1, 0.001, 0.001]), ("gamma4", [4.0, 0.4, 0.004, 0.004])):
        run = api.run(EXPERIMENTS / "cdrm8_adaptive_vs_pid.toml", set={"experiment.duration": 1.5, GAMMA: gamma},
                      out=root / name)
        assert run.status == "complete"
        runs[name] = run.path
    return runs


def _metadata(jobs: int) -> dict:
    """run.json's timing keys of a 2-s run of two parts stepped 1.0 s and 0.9 s, 1.25 s in all."""
    return {"jobs": jobs, "last_recorded_time_s": 2.0, "wall_time_s": 1.25, "real_time_factor": 2.0 / 1.9,
            "real_time_factor_overall": 2.0 / 1.25,
            "parts": {"a": {"stepping_wall_time_s": 1.0, "real_time_factor": 2.0},
                      "b": {"stepping_wall_time_s": 0.9, "real_time_factor": 2.0 / 0.9}}}


def test_the_report_says_whether_the_parts_ran_in_parallel():
    parallel, serial = R._timing_text(_metadata(2)), R._timing_text(_metadata(1))
    assert "in parallel" in parallel and "one after the other" not in parallel
    assert "one after the other" in serial and "in parallel" not in serial


def test_the_real_time_factor_of_parallel_parts_is_over_the_runs_wall_time():
    """Parallel: the first real-time factor the text gives is run.json's overall one (2 s over
    the run's 1.25 s = 1.6), not the summed parts' (2 s over 1.9 s = 1.1)."""
    text = R._timing_text(_metadata(2))
    first = re.search(r"real-time factor\W*(\d+\.\d)", text)
    assert first is not None and first.group(1) == "1.6", text
    serial = R._timing_text(_metadata(1))  # serially the stepping factor comes first, as run.json defines it
    assert re.search(r"real-time factor\W*(\d+\.\d)", serial).group(1) == "1.1"


def test_a_loops_tension_metrics_come_from_that_loop_alone(flagship):
    shipped = {m.label: m for m in R.loop_metrics(flagship["shipped"])}
    changed = {m.label: m for m in R.loop_metrics(flagship["gamma4"])}
    # the adaptive gains change the adaptive loop's convergence ...
    assert shipped["adaptive"].converged_at != changed["adaptive"].converged_at
    # ... and nothing of the PID loop's: it has no θ̂ convergence, its tensions count from the start
    for pid in (shipped["PID"], changed["PID"]):
        assert pid.converged_at is None and pid.theta_converged_norm_at is None and pid.tension_from == 0.0
    assert shipped["PID"].min_tension == changed["PID"].min_tension
    assert shipped["PID"].time_below_t_min == changed["PID"].time_below_t_min
    # computed here: the PID's lowest tension after the first sample
    table = pd.read_csv(flagship["shipped"] / "results.csv")
    tensions = table[[c for c in table.columns if c.startswith("pid.cable_tension[")]][table["time"] > 0]
    assert shipped["PID"].min_tension == pytest.approx(float(tensions.to_numpy().min()), abs=1e-12)
    # the adaptive loop's from its own θ̂'s norm time
    adaptive = shipped["adaptive"]
    assert adaptive.converged_at == adaptive.theta_converged_norm_at == adaptive.tension_from
    own = table[[c for c in table.columns if c.startswith("adaptive.cable_tension[")]][table["time"] >= adaptive.tension_from]
    assert adaptive.min_tension == pytest.approx(float(own.to_numpy().min()), abs=1e-12)


def test_a_report_over_several_runs_skips_one_without_a_report_table(flagship, tmp_path, capsys):
    plain = api.run(EXPERIMENTS / "pid_mass_spring.toml", set={"experiment.duration": 0.2}, out=tmp_path / "plain")
    assert plain.status == "complete"
    out = tmp_path / "r.md"
    assert cli.main(["report", str(flagship["shipped"]), str(plain.path), "--out", str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    skipped = [line for line in err if "plain" in line]
    assert len(skipped) == 1 and skipped[0].startswith("note: ") and "no [report] table" in skipped[0]
    text = out.read_text()
    assert "| shipped | adaptive |" in text and "no [report] table, skipped" in text
    # a single run without one is still refused in one line
    assert cli.main(["report", str(plain.path), "--out", str(tmp_path / "s.md")]) == 2
    assert "no [report] table" in capsys.readouterr().err


def test_the_rms_error_says_it_is_per_component(flagship, tmp_path):
    out = R.write_report([flagship["shipped"]], tmp_path / "r.md")
    text = out.read_text()
    header = next(line for line in text.splitlines() if line.startswith("| run | loop |"))
    assert "RMS error, per component" in header
    assert "not of the norm" in text
    (adaptive, _pid) = R.loop_metrics(flagship["shipped"])
    table = pd.read_csv(flagship["shipped"] / "results.csv")
    late = table[table["time"] >= 1.0]
    error = late[[f"adaptive.q[{k}]" for k in range(1, 9)]].to_numpy() - late[[f"reference.q[{k}]" for k in range(1, 9)]].to_numpy()
    assert adaptive.rms_error == pytest.approx(np.sqrt(np.mean(error**2)), rel=1e-12)  # pooled components
    assert adaptive.rms_error == pytest.approx(np.sqrt(np.mean(np.sum(error**2, axis=1))) / np.sqrt(8), rel=1e-12)
    metrics = json.loads((tmp_path / "r_metrics.json").read_text())
    assert {m["label"]: m["converged_at"] for m in metrics}["PID"] is None
