"""Independent parts: blocks that exchange no signal run as their own simulations, with
copied sources, one merged results.csv, and a failure confined to its part."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.orchestrator.parts import independent_parts
from cdrm_cosim.running.runner import run_experiment

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def test_partition_copies_shared_sources_into_every_part_they_feed():
    links = [("ref", "a"), ("a", "c"), ("c", "a"), ("ref", "b"), ("b", "d"), ("clock", "d")]
    assert independent_parts(["ref", "clock", "a", "b", "c", "d"], links, {"ref", "clock"}) == [
        ["ref", "a", "c"], ["ref", "clock", "b", "d"]]
    # a link between the loops joins them; a source feeding nothing goes with the first part
    assert independent_parts(["ref", "idle", "a", "b"], [("ref", "a"), ("a", "b")], {"ref", "idle"}) == [
        ["ref", "idle", "a", "b"]]
    assert independent_parts(["ref"], [], {"ref"}) == [["ref"]]


def _two_loops(tmp_path: Path) -> Path:
    """The pid_mass_spring loop and, beside it at another rate, a block on the same reference
    and a plant that fails (fmi2Error) once its state passes 0.5 (at t = 0.5 s)."""
    from plant_models.fmugen import build_fmu
    from plant_models.fmugen.examples import threshold_error_plant

    fmu = build_fmu(threshold_error_plant(threshold=0.5), tmp_path / "fmus")
    path = tmp_path / "two_loops.toml"
    base = (EXPERIMENTS / "pid_mass_spring.toml").read_text()
    path.write_text(base.replace('"controller.command -> plant.force",', '''"controller.command -> plant.force",
    "reference.q -> gain.u", "failing.pos -> probe.u",''').replace(
        '"controller.command"]', '"controller.command", "gain.y", "failing.pos", "probe.y"]') + f"""
[blocks.gain]
type = "saturation"
period = 0.002
params = {{ upper = [0.05] }}

[blocks.failing]
fmu = "{fmu}"
period = 0.002

[blocks.probe]
type = "saturation"
period = 0.002
""")
    return path


def test_a_failing_part_keeps_the_others_running(tmp_path):
    path = _two_loops(tmp_path)
    experiment = load_experiment(path)
    # the FMU source with no inputs and its reader make a third part
    assert [p.name for p in experiment.parts] == ["controller", "gain", "probe"]
    assert experiment.parts[2].simulation.tick_ns == 2_000_000 and experiment.tick_ns == 1_000_000
    outcome = run_experiment(experiment, tmp_path / "run", show_progress=False)
    assert outcome.status == "failed"
    metadata = json.loads((tmp_path / "run" / "run.json").read_text())
    assert "part 'probe'" in metadata["reason"] and "exceeded threshold" in metadata["reason"]
    assert metadata["parts"]["controller"]["status"] == "complete"
    assert metadata["parts"]["gain"]["status"] == "complete"
    assert metadata["parts"]["probe"]["status"] == "failed"
    assert metadata["parts"]["controller"]["real_time_factor"] > 0.0
    both = pd.read_csv(tmp_path / "run" / "results.csv")
    assert len(both) == 2001 and both["time"].iloc[-1] == 2.0  # the healthy loop ran to the end

    # an independent route: the healthy loop alone gives the same columns bit for bit
    alone = tmp_path / "alone"
    assert run_experiment(load_experiment(EXPERIMENTS / "pid_mass_spring.toml"), alone,
                          show_progress=False).status == "complete"
    single = pd.read_csv(alone / "results.csv")
    for column in single.columns:
        np.testing.assert_array_equal(both[column].to_numpy(), single[column].to_numpy())
    # the failing loop: values held between its 2-ms ticks, empty after its failure at 0.5 s
    failed = both["failing.pos"].to_numpy()
    t = both["time"].to_numpy()
    last = np.flatnonzero(~np.isnan(failed))[-1]
    assert 0.49 < t[last] < 0.5 and np.isnan(failed[last + 1:]).all()
    np.testing.assert_allclose(failed[: last + 1], np.floor(t[: last + 1] / 0.002 + 1e-9) * 0.002, atol=1e-12)
    # the copied reference feeds the second part the same values, held over its 2-ms ticks
    ref = both["reference.q"].to_numpy()
    np.testing.assert_array_equal(both["gain.y"].to_numpy(), np.minimum(ref[(np.arange(len(t)) // 2) * 2], 0.05))
