"""Every shipped experiment runs at every plant fidelity level it declares (0.1 s of each), and
run.json records the level the run used. The default level runs as a user runs it (in the
compiled tick loop where its blocks allow); the other levels step in Python, so that the default
suite does not compile a tick loop for each (seconds each on a cold cache): that their compiled
loops give the same results is ``tests/test_compiled_loop.py``'s (its slow cases). A generic
robot's figure-eight experiment whose rest-to-rest twin has the same blocks (only the reference
differs) is slow here, its twin runs by default."""

import json
from pathlib import Path

import pytest

from cdrm_cosim import cli
from cdrm_cosim.loading.experiment import load_experiment

EXPERIMENTS = sorted((Path(__file__).resolve().parents[1] / "experiments").glob("*.toml"))
RUNS = [(path, level) for path in EXPERIMENTS for level in (load_experiment(path).levels or (None,))]


def twin_in_default_run(path: Path) -> bool:
    """A figure-eight experiment whose rest-to-rest twin (the same blocks) is shipped."""
    return path.stem.endswith("_figure_eight") and path.with_name(
        path.stem.replace("_figure_eight", "_rest_to_rest") + ".toml").is_file()


CASES = [pytest.param(path, level, marks=(pytest.mark.slow,) if twin_in_default_run(path) else (),
                      id=f"{path.stem}-{level}") for path, level in RUNS]


def test_every_closed_loop_cdrm_experiment_declares_every_level():
    """A closed loop on a CDRM plant can run at each of the family's four levels."""
    for name in ("cdrm8_adaptive_vs_pid", "cdrm8_payload", "cdrm8_pid_joint_torque"):
        path = next(p for p in EXPERIMENTS if p.stem == name)
        assert set(load_experiment(path).levels) == {"joint-torque", "ideal-cable", "motor-cable", "split"}, name


@pytest.mark.parametrize("path, level", CASES)
def test_shipped_experiment_runs_at_each_declared_level(tmp_path, path, level):
    args = ["run", str(path), "--set", "experiment.duration=0.1", "--out", str(tmp_path), "--no-figures"]
    if level and level != load_experiment(path).fidelity:
        args += ["--set", "experiment.compiled_loop=false"]
    assert cli.main(args + (["--fidelity", level] if level else [])) == 0
    metadata = json.loads((tmp_path / "run.json").read_text())
    assert metadata["status"] == "complete", metadata["reason"]
    assert metadata["fidelity"] == (level or None)
    plants = [metadata["resolved_experiment"].get("plant")] + list(metadata["resolved_experiment"].get("plants", {}).values())
    for plant in filter(None, plants):
        assert plant["fidelity"] == level or level is None  # without declared levels each plant keeps its own
    assert metadata["rows"] > 1
