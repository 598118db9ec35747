"""The report's smallest capacity margin along each loop's path, against the margin of every
recorded pose computed independently: the distance of the gravity wrench to the facets of
scipy's convex hull of the available wrench set's corners (A t at every corner of the
tension box), from the per-pose structure matrix and inverse dynamics."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from margins import hull_margin

from cdrm_cosim import cli
from cdrm_cosim.family import load_model

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def test_each_loops_smallest_margin_is_that_of_its_worst_recorded_pose(tmp_path):
    run = tmp_path / "kntu"
    assert cli.main(["run", str(EXPERIMENTS / "kntu_x_motion.toml"), "--no-figures", "--out", str(run),
                     "--set", "experiment.duration=0.4"]) == 0
    assert cli.main(["report", str(run), "--out", str(tmp_path / "report.md")]) == 0
    reported = {m["label"]: m for m in json.loads((tmp_path / "report_metrics.json").read_text())}
    metadata = json.loads((run / "run.json").read_text())
    table = pd.read_csv(run / "results.csv")
    assert len(table) < 2000  # every recorded pose is evaluated
    loops = metadata["resolved_experiment"]["report"]["loops"]
    for loop in loops:
        block = loop["joint"].split(".")[0]
        robot = load_model(metadata["resolved_experiment"]["plants"][block]["robot"])
        zeros = np.zeros(robot.n_dof)
        poses = table[[f"{loop['joint']}[{k}]" for k in range(1, robot.n_dof + 1)]].to_numpy()
        margins = [hull_margin(robot.structure_matrix(q), robot.inverse_dynamics(q, zeros, zeros, 0.0),
                               np.zeros(robot.n_wrench), robot.t_min, robot.t_max) for q in poses]
        worst = int(np.argmin(margins))
        entry = reported[loop["label"]]
        assert abs(entry["min_capacity_margin"] - margins[worst]) <= 1e-8 * max(1.0, abs(margins[worst]))
        assert entry["capacity_margin_at"] == table["time"][worst]
        assert entry["capacity_margin_unit"] == "N, N·m"
    text = (tmp_path / "report.md").read_text()
    assert "| run | loop | min capacity margin | at [s] |" in text
    for loop in loops:
        entry = reported[loop["label"]]
        assert (f"| kntu | {loop['label']} | {entry['min_capacity_margin']:.4g} N, N·m | "
                f"{entry['capacity_margin_at']:.3f} |") in text


def test_the_two_pass_search_finds_a_valley_between_its_coarse_samples():
    """A 2001-row KNTU path whose margin dips into a valley centred between two coarse samples:
    the smallest margin and its time are those of every row's margin from the hull."""
    from cdrm_cosim.workspaces.path_margin import PATH_SAMPLES, path_margin

    rows = 2001
    time = np.arange(rows) * 1e-3
    centre = 1005  # between the coarse samples (every 11th row)
    assert centre % -(-rows // PATH_SAMPLES) != 0
    y = -0.1 + 0.45 * np.exp(-0.5 * ((np.arange(rows) - centre) / 25.0) ** 2)  # up towards the top edge
    poses = np.column_stack([np.linspace(-0.2, 0.2, rows), y, np.zeros(rows)])
    table = pd.DataFrame({"time": time, **{f"plant.pose[{k + 1}]": poses[:, k] for k in range(3)}})
    found = path_margin(table, {"resolved_experiment": {"plant": {"robot": "kntu"}}}, "plant.pose")
    robot = load_model("kntu")
    zeros = np.zeros(3)
    margins = [hull_margin(robot.structure_matrix(q), robot.inverse_dynamics(q, zeros, zeros, 0.0), zeros,
                           robot.t_min, robot.t_max) for q in poses]
    worst = int(np.argmin(margins))
    assert abs(worst - centre) < 25 and worst % 11 != 0  # the valley's floor lies off the coarse grid
    assert found.minimum == pytest.approx(margins[worst], abs=1e-8) and found.time_s == time[worst]


def test_a_robot_without_a_capacity_margin_is_reported_without_one(tmp_path):
    """stadium_camera4 (4 cables on a point, 6 wrench rows) has no capacity margin: its run is
    reported, without a margin table."""
    run = tmp_path / "camera"
    assert cli.main(["run", str(EXPERIMENTS / "cdpr_stadium_camera4_rest_to_rest.toml"), "--no-figures", "--out",
                     str(run), "--set", "experiment.duration=0.2"]) == 0
    assert cli.main(["report", str(run), "--out", str(tmp_path / "report.md")]) == 0
    assert "min capacity margin" not in (tmp_path / "report.md").read_text()
