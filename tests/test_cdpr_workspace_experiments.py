"""The generic CDPR's workspace experiments (``experiments/cdpr_<robot>_*.toml``): for every
shipped spatial robot and the translational camera a rest-to-rest path and a figure-eight (a
circle for the camera), computed torque through the tension allocator, at ``ideal-cable``,
``winch`` and ``sag``. The default suite checks what each declares; the full-length runs
(seconds of wall time each) are marked slow."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cdrm_cosim import cli
from cdrm_cosim.loading.experiment import load_experiment

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
ROBOTS = {"cogiro": ("rest_to_rest", "figure_eight"), "ipanema_1": ("rest_to_rest", "figure_eight"),
          "caroca": ("rest_to_rest", "figure_eight"), "nist_robocrane": ("rest_to_rest", "figure_eight"),
          "spatial8": ("figure_eight",), "stadium_camera4": ("rest_to_rest", "circle")}
PATHS = [EXPERIMENTS / f"cdpr_{robot}_{motion}.toml" for robot, motions in ROBOTS.items() for motion in motions]
LEVELS = ("ideal-cable", "winch", "sag")


@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_each_workspace_experiment_declares_the_levels(path):
    experiment = load_experiment(path)
    assert set(LEVELS) <= set(experiment.levels)


#: the largest RMS error (pooled over the position coordinates, m) each motion may leave at
#: any level: the rest-to-rest is tracked to a fraction of a millimetre, the figure-eight
#: starts at 2 B w in y with the platform at rest (its catch-up dominates the RMS)
RMS_MAX = {"rest_to_rest": 1e-3, "figure_eight": 1e-2, "circle": 1e-3}


@pytest.mark.slow
@pytest.mark.parametrize("path, level", [(p, lv) for p in PATHS for lv in LEVELS],
                         ids=[f"{p.stem}-{lv}" for p in PATHS for lv in LEVELS])
def test_workspace_experiment_tracks_within_the_tension_bounds(tmp_path, path, level):
    out = tmp_path / "run"
    assert cli.main(["run", str(path), "--fidelity", level, "--out", str(out), "--no-figures",
                     "--report", str(tmp_path / "R.md")]) == 0
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    data = pd.read_csv(out / "results.csv")
    error = data[[c for c in data.columns if c.startswith("controller.pose_error")]].to_numpy()
    motion = next(m for m in RMS_MAX if path.stem.endswith(m))
    rms = np.sqrt((error[:, :3] ** 2).mean())
    if level == "sag" and "stadium_camera4" in path.stem:
        # 0.07 kg/m: the straight-cable motor loop's tensions exceed the asked ones and the
        # pod is lost (docs/families/cdpr.md, section 6.6, "What sag costs"): measured 11 m RMS
        assert rms > 1.0
        return
    assert rms < RMS_MAX[motion]
    t_max = tomllib.loads(path.read_text())["report"]["t_max"]
    tension = data[[c for c in data.columns if c.startswith("plant.cable_tension")]].to_numpy()
    assert tension.max() <= t_max + 0.5
    report = (tmp_path / "R.md").read_text()
    assert "RMS tracking error of each coordinate" in report
