"""A robot family from outside the package (``pendulum_family.py``, a one-cable pendulum) is
registered and run through the CLI at both of its plant levels, with no generic file edited:
the registry, the robot-file dispatch, the FMU generation, the shared cable blocks and the
fidelity variants all take it as they take the CDRM."""

import json

import numpy as np
import pandas as pd
import pytest

import cdrm_cosim.family as controller_registry
import plant_models.family as plant_registry
from cdrm_cosim import cli

import pendulum_family

EXPERIMENT = """
connections = [
    "reference.q -> controller.reference",
    "plant.q -> controller.measurement",
]

[experiment]
name = "pendulum_lift"
duration = 3.0

[plant]
robot = "pendulum1"
fidelity = "ideal-cable"
period = 0.001

[blocks.reference]
type = "quintic"
period = 0.001
params = { start = [0.0], end = [0.5], duration = 1.5 }

[blocks.controller]
type = "pid"
period = 0.001
params = { kp = [40.0], ki = [40.0], kd = [4.0] }

[blocks.allocator]
type = "tension_allocator"
period = 0.001
params = { robot = "pendulum1" }

[outputs]
signals = ["reference.q", "plant.q", "plant.cable_length", "plant.cable_tension"]

[variants.ideal-cable]
connections = ["controller.command -> allocator.tau", "plant.q -> allocator.q", "plant.qd -> allocator.qd",
               "allocator.tension -> plant.tension"]

[variants.joint-torque]
drop = ["allocator"]
connections = ["controller.command -> plant.tau"]
"""


@pytest.fixture
def pendulum(monkeypatch):
    """The pendulum family registered for one test (the registries are restored after it)."""
    monkeypatch.setattr(plant_registry.PLANT_FAMILIES, "_items", plant_registry.plant_families())
    monkeypatch.setattr(controller_registry.FAMILIES, "_items", controller_registry.families())
    controller_registry.load_model.cache_clear()
    controller_registry.register_family(pendulum_family.FAMILY)
    yield pendulum_family.FAMILY
    controller_registry.load_model.cache_clear()


@pytest.mark.parametrize("level", ["ideal-cable", "joint-torque"])
def test_extra_family_runs_through_the_cli(pendulum, tmp_path, capsys, level):
    path = tmp_path / "pendulum_lift.toml"
    path.write_text(EXPERIMENT)
    out = tmp_path / level
    assert cli.main(["run", str(path), "--fidelity", level, "--out", str(out), "--no-figures"]) == 0
    metadata = json.loads((out / "run.json").read_text())
    assert metadata["status"] == "complete" and metadata["fidelity"] == level
    assert metadata["fidelity_levels"] == ["ideal-cable", "joint-torque"]
    results = pd.read_csv(out / "results.csv")
    # the loop lifted the mass to the reference (a PID with integral action against gravity)
    assert abs(results["plant.q"].iloc[-1] - 0.5) < 0.01
    # the plant FMU's cable length (its own C) equals the controller model's (numpy)
    model = controller_registry.load_model("pendulum1")
    for angle, cable_length in results[["plant.q", "plant.cable_length"]].to_numpy()[::50]:
        assert cable_length == pytest.approx(model.cable_lengths(np.array([angle]))[0], abs=1e-12)
    if level == "ideal-cable":  # once the allocator's first tension arrives the cable stays taut
        assert results["plant.cable_tension"].iloc[1:].min() >= model.t_min - 1e-9
    else:
        assert (results["plant.cable_tension"] == 0.0).all()


def test_extra_family_is_listed(pendulum, capsys):
    assert cli.main(["list"]) == 0
    listing = capsys.readouterr().out
    assert "pendulum: one-cable pendulum" in listing
    assert "pendulum1 (pendulum):" in listing
    assert "pendulum ideal-cable: cable tension in" in listing
    assert cli.main(["export-fmus", "--robot", "pendulum1", "--fidelity", "nope"]) == 2
    assert "unknown fidelity 'nope' for a pendulum robot (known: joint-torque, ideal-cable)" in capsys.readouterr().err
