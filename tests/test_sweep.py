"""Sweeps on Dask distributed: the members of a sweep file, a sweep on a local cluster with a
failing member isolated, a sweep through a real `dask scheduler` and two `dask worker`
processes, resume, and a Ctrl-C'd sweep resumed to the same table as an uninterrupted one."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cdrm_cosim import cli
from cdrm_cosim.loading.experiment import apply_overrides
from cdrm_cosim.sweeps.engine import run_sweep
from cdrm_cosim.sweeps.spec import load_sweep, toml_value
from plant_models.datafiles import ConfigError
from waiting import DEADLINE_S, wait_until

EXPERIMENT = Path(__file__).resolve().parents[1] / "experiments" / "lcdr_circle.toml"


def _sweep_file(tmp_path: Path, body: str, name: str = "s") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(f'[sweep]\nname = "{name}"\nexperiment = "{EXPERIMENT}"\n'
                    'set = ["experiment.duration=0.2"]\nmetrics = ["rms_error", "min_tension"]\n' + body)
    return path


def _table(out: Path) -> pd.DataFrame:
    return pd.read_csv(out / "sweep.csv").drop(columns=["wall_time_s"])


def test_members_are_the_grid_times_the_seeded_draws(tmp_path):
    path = _sweep_file(tmp_path, 'seed = 7\nsamples = 3\n[grid]\n"blocks.smc_controller.params.phi" = [[0.01], [0.02]]\n'
                                 '[random]\n"blocks.disturbance.params.frequency" = { uniform = [0.5, 2.0] }\n')
    members = load_sweep(path).members()
    assert len(members) == 6 and [m.index for m in members] == list(range(6))
    assert [m.parameters["blocks.smc_controller.params.phi"] for m in members] == [[0.01]] * 3 + [[0.02]] * 3
    assert members == load_sweep(path).members()  # the same draws every time
    draws = [m.parameters["blocks.disturbance.params.frequency"] for m in members]
    assert all(0.5 <= f <= 2.0 for f in draws) and len(set(draws)) == 6
    # every override reads back, through the experiment's own --set parser, as the value drawn
    table = apply_overrides({}, list(members[4].overrides), path)
    assert table["blocks"]["disturbance"]["params"]["frequency"] == draws[4]
    assert table["blocks"]["smc_controller"]["params"]["phi"] == [0.02]
    assert toml_value([1.5, True, "x"]) == '[1.5, true, "x"]'


def test_comma_keys_share_one_value(tmp_path):
    path = _sweep_file(tmp_path, 'samples = 2\n[random]\n"plants.smc.start.mass, plants.pid.start.mass" = '
                                 '{ normal = [2.0, 0.1] }\n')
    member = load_sweep(path).members()[1]
    table = apply_overrides({}, list(member.overrides), path)
    assert table["plants"]["smc"]["start"]["mass"] == table["plants"]["pid"]["start"]["mass"]


@pytest.mark.parametrize("name", ["../escape", "/tmp/abs", "a/b", "..", ""])
def test_a_sweep_name_is_one_plain_name(tmp_path, capsys, name):
    """The name makes the default folder runs/sweeps/NAME: nothing that leaves it."""
    path = tmp_path / "bad.toml"
    path.write_text(f'[sweep]\nname = "{name}"\nexperiment = "{EXPERIMENT}"\n[grid]\n"a.b" = [1]\n')
    with pytest.raises(ConfigError) as err:
        load_sweep(path)
    assert err.value.key == "sweep.name"
    assert cli.main(["sweep", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "sweep.name" in err and str(path) in err


def _huge_grid(tmp_path: Path) -> Path:
    """12 keys of 10 values each: 10^12 members (they would need petabytes)."""
    grid = "".join(f'"blocks.b{k}.params.x" = [{", ".join(str(v) for v in range(10))}]\n' for k in range(12))
    return _sweep_file(tmp_path, "[grid]\n" + grid)


def test_a_huge_grid_is_refused_before_any_member_is_made(tmp_path, capsys, monkeypatch):
    from cdrm_cosim.sweeps.spec import SweepSpec

    path = _huge_grid(tmp_path)
    assert load_sweep(path).member_count == 10**12

    def no_expansion(self):
        raise AssertionError("members expanded")

    monkeypatch.setattr(SweepSpec, "members", no_expansion)
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err and "grid" in err
    assert "1000000000000 members" in err and "limit of 10000" in err and "--max-members" in err
    assert not (tmp_path / "out").exists()
    with pytest.raises(ConfigError, match="limit of 5"):  # the API and the engine hold the same limit
        run_sweep(load_sweep(_sweep_file(tmp_path, '[grid]\n"a.b" = [1, 2, 3, 4, 5, 6]\n', name="six")),
                  tmp_path / "out", max_members=5)
    assert cli.main(["sweep", str(path), "--max-members", "0"]) == 2
    assert "--max-members: must be a whole number >= 1, got 0" in capsys.readouterr().err


def test_sigterm_during_expansion_ends_the_sweep_at_once(tmp_path):
    """Allowed by --max-members, 10^12 members would take days to make: SIGTERM ends it, one line, 143."""
    process = subprocess.Popen([sys.executable, "-m", "cdrm_cosim.cli", "sweep", str(_huge_grid(tmp_path)), "--out",
                                str(tmp_path / "out"), "--max-members", str(10**13)], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    first = process.stdout.readline()  # said just before the members are made
    assert first.startswith("sweep s: 1000000000000 members"), first
    process.send_signal(signal.SIGTERM)
    _out, err = process.communicate(timeout=DEADLINE_S)
    assert process.returncode == 143 and err.strip() == "terminated (SIGTERM)", err


@pytest.mark.parametrize("body, key", [
    ('[grid]\n"a" = []\n', "grid.a"),
    ('samples = 2\n[random]\n"a" = { beta = [1, 2] }\n', "random.a"),
    ('[random]\n"a" = { uniform = [0, 1] }\n', "sweep.samples"),
    ('metrics = ["speed"]\n[grid]\n"a" = [1]\n', "sweep.metrics"),
    ('', "grid"),
    ('seed = -1\n[grid]\n"a.b" = [1]\n', "sweep.seed"),
    ('seed = 1.5\n[grid]\n"a.b" = [1]\n', "sweep.seed"),
    ('[grid]\n"a..b" = [1]\n', "grid.a..b"),
    ('[grid]\n"a.b, " = [1]\n', "grid.a.b, "),
    ('samples = 2\n[grid]\n"a.b" = [1]\n[random]\n"c.d, a.b" = { uniform = [0, 1] }\n', "random.c.d, a.b"),
])
def test_bad_sweep_files_are_one_line_errors(tmp_path, body, key):
    path = tmp_path / "bad.toml"
    path.write_text(f'[sweep]\nname = "b"\nexperiment = "{EXPERIMENT}"\n' + body)
    with pytest.raises(ConfigError) as err:
        load_sweep(path)
    assert err.value.key == key and "\n" not in str(err.value)


def test_local_cluster_sweep_isolates_a_failing_member(tmp_path):
    """A member whose plant refuses its start value fails with its reason; the others complete
    and their metrics are those of the same run made alone."""
    path = _sweep_file(tmp_path, '[grid]\n"plants.smc.start.mass, plants.pid.start.mass" = [2.0, -1.0, 2.4]\n')
    outcome = run_sweep(load_sweep(path), tmp_path / "out", workers=2)
    statuses = [r.status for r in outcome.results]
    assert statuses == ["complete", "failed", "complete"]
    assert "mass" in outcome.results[1].reason
    table = pd.read_csv(tmp_path / "out" / "sweep.csv")
    assert list(table["status"]) == statuses and table["smc.rms_error"].notna().tolist() == [True, False, True]
    metadata = json.loads((tmp_path / "out" / "members" / "member_0002" / "run.json").read_text())
    assert metadata["resolved_experiment"]["plants"]["smc"]["start"]["mass"] == 2.4
    summary = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert summary["counts"] == {"complete": 2, "failed": 1}


def test_sweep_on_a_real_scheduler_and_two_workers(tmp_path):
    """`dask scheduler` and two `dask worker` processes on localhost, the sweep sent to them."""
    dask = shutil.which("dask")
    if dask is None:
        dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    scheduler_file = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    processes = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                   "--port", "0", "--no-dashboard", "--scheduler-file", str(scheduler_file)],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)]
    try:
        wait_until(lambda: scheduler_file.exists() and scheduler_file.stat().st_size > 0, "the scheduler's file",
                   alive=lambda: processes[0].poll() is None)
        address = json.loads(scheduler_file.read_text())["address"]
        for i in range(2):
            processes.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1", "--nworkers", "1",
                 "--no-dashboard", "--name", f"w{i}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env))
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        path = _sweep_file(tmp_path, '[grid]\n"blocks.disturbance.params.amplitude" = [[0.0], [5.0], [10.0], [15.0]]\n')
        outcome = run_sweep(load_sweep(path), tmp_path / "out", scheduler=address)
        assert [r.status for r in outcome.results] == ["complete"] * 4
        errors = [r.metrics["pid.rms_error"] for r in outcome.results]
        assert errors == sorted(errors)  # a larger disturbance, a larger PID error
    finally:
        for process in reversed(processes):
            process.terminate()
        for process in processes:
            process.wait(timeout=30)


def test_resume_reruns_only_what_is_not_complete(tmp_path):
    path = _sweep_file(tmp_path, '[grid]\n"blocks.disturbance.params.amplitude" = [[0.0], [10.0], [20.0]]\n')
    out = tmp_path / "out"
    run_sweep(load_sweep(path), out, workers=1)
    first = _table(out)
    run_json = out / "members" / "member_0001" / "run.json"
    metadata = json.loads(run_json.read_text())
    run_json.write_text(json.dumps({**metadata, "status": "interrupted"}))
    # member 2's results.csv cut to its header: a damaged run directory is run again, not fatal
    results = out / "members" / "member_0002" / "results.csv"
    results.write_text(results.read_text().splitlines()[0] + "\n")
    rerun = []
    run_sweep(load_sweep(path), out, workers=1, resume=True, progress=lambda r, done, total: rerun.append(r.member.index))
    assert sorted(rerun) == [1, 2]
    pd.testing.assert_frame_equal(_table(out), first)


def test_a_sweep_interrupted_by_ctrl_c_resumes_to_the_same_table(tmp_path):
    path = _sweep_file(tmp_path, '[grid]\n"blocks.disturbance.params.amplitude" = [[0.0], [4.0], [8.0], [12.0], [16.0], [20.0]]\n')
    whole = tmp_path / "whole"
    run_sweep(load_sweep(path), whole, workers=1)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "cdrm_cosim.cli", "sweep", str(path), "--out", str(out), "--workers", "1", "--no-figures"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for line in process.stdout:  # interrupt once the first member is in
        if line.startswith("[1/"):
            process.send_signal(signal.SIGINT)
            break
    process.communicate(timeout=120)
    assert process.returncode == 130
    interrupted = pd.read_csv(out / "sweep.csv")
    assert (interrupted["status"] != "complete").any() and (interrupted["status"] == "complete").any()
    resumed = subprocess.run(command + ["--resume"], capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0
    pd.testing.assert_frame_equal(_table(out), _table(whole))
    # progress: one line per member run now, with its wall time and, but for the last, the time left
    lines = [line for line in resumed.stdout.splitlines() if line.startswith("[")]
    assert lines and all(re.fullmatch(r"\[\d/6\] member_000\d: complete \(\d+\.\d s(; ~\d+ s left)?\)", line) for line in lines)
    assert lines[-1].startswith("[6/6]") and "left" not in lines[-1]


def test_per_coordinate_errors_and_their_figures(tmp_path):
    """``rms_per_coordinate``: one column per tracked coordinate, equal to the RMS after the
    report's transient computed here from results.csv; its figures are named without
    brackets, and a metric every member shares exactly (t_min held) still gets a histogram."""
    from cdrm_cosim import api
    from cdrm_cosim.sweeps.engine import MemberResult, SweepOutcome, member_metrics
    from cdrm_cosim.sweeps.figures import plot_sweep
    from cdrm_cosim.sweeps.spec import Member

    experiment = Path(__file__).resolve().parents[1] / "experiments" / "kntu_x_motion.toml"
    members = tmp_path / "sweep" / "members"
    results = []
    for index, width in enumerate((2.24, 2.25)):
        member = Member(index, {"plants.kinematic.start.frame_width": width},
                        (f"plants.kinematic.start.frame_width={width}",))
        api.run(experiment, set={"experiment.duration": 1.5, "plants.kinematic.start.frame_width": width},
                out=members / member.name)
        metrics, not_finite = member_metrics(members / member.name, ("rms_per_coordinate", "min_tension"))
        assert not_finite == []
        table = pd.read_csv(members / member.name / "results.csv")
        late = table[table["time"] >= 1.0]
        # each loop's columns carry its own plant's errors (the loops differ: a label swapped shows)
        for plant in ("dynamic", "kinematic", "pd"):
            for k in (1, 2, 3):
                error = late[f"{plant}.pose[{k}]"] - late[f"reference.q[{k}]"]
                assert metrics[f"{plant}.rms_per_coordinate[{k}]"] == pytest.approx(np.sqrt(np.mean(error**2)), rel=1e-12)
        assert "kinematic.rms_per_coordinate" not in metrics and metrics["kinematic.min_tension"] == pytest.approx(10.0)
        results.append(MemberResult(member, "complete", None, 1.0, metrics))
    # every loop holds t_min up to the last bit, as the 16 members of sweeps/kntu_geometry.toml did
    held = results[0].metrics["kinematic.min_tension"]
    results[1].metrics["kinematic.min_tension"] = float(np.nextafter(np.nextafter(held, np.inf), np.inf))
    paths = plot_sweep(SweepOutcome(tmp_path / "sweep", "complete", results), random=True)
    names = {p.name for p in paths}
    assert {"rms_per_coordinate_3_histogram.png", "min_tension_histogram.png"} <= names
    assert not any("[" in name for name in names)


@pytest.mark.parametrize("path", sorted((Path(__file__).resolve().parents[1] / "sweeps").glob("*.toml")),
                         ids=lambda p: p.stem)
def test_every_shipped_sweep_file_loads_with_members_that_validate(path):
    """Each shipped sweep's members are experiments that load (every varied key reaches a
    real value: a misspelt FMU start value or block parameter is an error here)."""
    from cdrm_cosim.loading.experiment import load_experiment

    spec = load_sweep(path)
    members = spec.members()
    assert members
    for member in (members[0], members[-1]):
        load_experiment(spec.experiment_path, list(member.overrides))  # the overrides include [sweep] set


def test_a_gain_grid_of_vectors_is_drawn_against_the_element_that_varies(tmp_path):
    """A grid over list values (Λ = [λ], Γ = s·(1, 0.1, 0.001, 0.001), as the shipped gain
    grid) is drawn against the first element that differs (λ, s), on a log axis when it spans
    a decade; a parameter that is no number or list of numbers is not drawn."""
    from cdrm_cosim.sweeps.engine import MemberResult, SweepOutcome
    from cdrm_cosim.sweeps.figures import grid_cells, parameter_axes, plot_sweep
    from cdrm_cosim.sweeps.spec import Member

    lambdas, scales = (5.0, 40.0), (0.25, 16.0)
    results = []
    for lam in lambdas:
        for s in scales:
            gamma = [s * g for g in (1.0, 0.1, 0.001, 0.001)]
            parameters = {"blocks.c.params.Lambda": [lam], "blocks.c.params.Gamma": gamma, "blocks.c.params.theta0": "zero"}
            results.append(MemberResult(Member(len(results), parameters, ()), "complete", None, 1.0,
                                        {"adaptive.rms_error": lam * s * 1e-5}))
    axes = parameter_axes(results)
    assert [(label, values) for label, _key, values in axes] == [
        ("blocks.c.params.Lambda[1]", [5.0, 5.0, 40.0, 40.0]), ("blocks.c.params.Gamma[1]", [0.25, 16.0, 0.25, 16.0])]
    xs, ys, grid = grid_cells(axes[0][2], axes[1][2], [r.metrics["adaptive.rms_error"] for r in results])
    assert (xs, ys) == ([5.0, 40.0], [0.25, 16.0])
    for lam in lambdas:
        for s in scales:  # rows: Γ's scale, columns: Λ
            assert grid[ys.index(s), xs.index(lam)] == lam * s * 1e-5
    assert grid_cells([1.0, 1.0], [2.0, 2.0], [0.1, 0.2]) is None  # the same cell twice: no grid
    (tmp_path / "sweep").mkdir()
    names = {p.name for p in plot_sweep(SweepOutcome(tmp_path / "sweep", "complete", results), random=False)}
    assert names == {"rms_error_vs_blocks_c_params_Lambda_1.png", "rms_error_vs_blocks_c_params_Gamma_1.png",
                     "rms_error_grid_adaptive.png"}  # and the 2 × 2 grid's cells


def test_members_that_ended_while_the_sweep_was_stopped_say_so(tmp_path):
    """Ctrl-C while member 1 runs on the worker and member 0's result is in: member 1 still
    finishes its run (the worker goes on until the cluster closes); sweep.csv marks it by its
    run directory — complete — not as 'not run'; the members never started are 'not run'."""
    path = _sweep_file(tmp_path, '[grid]\n"blocks.disturbance.params.amplitude" = [[0.0], [4.0], [8.0], [12.0]]\n')
    out = tmp_path / "out"

    def stop_once_member_1_is_done(result, done, total):
        run_json = out / "members" / "member_0001" / "run.json"
        wait_until(lambda: run_json.exists() and json.loads(run_json.read_text()).get("status") == "complete",
                   "member 1 complete")
        raise KeyboardInterrupt

    outcome = run_sweep(load_sweep(path), out, workers=1, progress=stop_once_member_1_is_done)
    assert outcome.status == "interrupted"
    table = pd.read_csv(out / "sweep.csv")
    assert list(table["status"])[:2] == ["complete", "complete"]
    assert table["smc.rms_error"].notna().tolist()[:2] == [True, True]
    assert set(table["status"][2:]) <= {"not run", "interrupted", "complete"}


DIVERGING = """
[experiment]
name = "diverging"
duration = 0.2

[blocks.reference]
type = "sinusoid"
period = 0.001
params = {{ amplitude = [1.0], frequency = [1.0] }}

[blocks.plant]
type = "sinusoid"
period = 0.001
params = {{ amplitude = [{amplitude}], frequency = [2.0] }}

[report]
title = "a loop whose error squares overflow"
reference = "reference.q"
transient = 0.0
loops = [{{ label = "plant", joint = "plant.q" }}]
"""


def test_a_member_whose_metrics_overflow_is_diverged_not_complete(tmp_path, capfd):
    """Values that stay finite but whose squares overflow (1e300): the run completes, its
    RMS error is not finite; the member is 'diverged' with the metric named, its cell empty,
    and numpy's overflow warning does not reach stderr."""
    experiment = tmp_path / "diverging.toml"
    experiment.write_text(DIVERGING.format(amplitude="1.0"))
    path = tmp_path / "s.toml"
    path.write_text(f'[sweep]\nname = "s"\nexperiment = "{experiment}"\nmetrics = ["rms_error", "max_error"]\n'
                    '[grid]\n"blocks.plant.params.amplitude" = [[1.0], [1e300]]\n')
    outcome = run_sweep(load_sweep(path), tmp_path / "out", workers=1)
    assert [r.status for r in outcome.results] == ["complete", "diverged"]
    assert "plant.rms_error" in outcome.results[1].reason and "plant.max_error" not in outcome.results[1].reason
    table = pd.read_csv(tmp_path / "out" / "sweep.csv")
    assert table["plant.rms_error"].isna().tolist() == [False, True]
    assert table["plant.max_error"].iloc[1] == pytest.approx(1e300, rel=1e-3)  # finite: kept
    assert "RuntimeWarning" not in capfd.readouterr().err


def test_a_list_valued_parameter_is_numeric_columns_set_and_default_folder(tmp_path, monkeypatch):
    """A gain vector swept as lists: sweep.csv gives one numeric column per element, KEY[k];
    ``--set`` reaches every member after the file's ``set``; the default folder is
    runs/sweeps/NAME of the working directory."""
    path = _sweep_file(tmp_path, '[grid]\n"blocks.smc_controller.params.phi" = [[0.01], [0.03]]\n'
                                 '"plants.smc.start.mass" = [2.0]\n', name="gains")
    monkeypatch.chdir(tmp_path)
    assert cli.main(["sweep", str(path), "--set", "experiment.duration=0.1", "--workers", "1", "--no-figures"]) == 0
    out = tmp_path / "runs" / "sweeps" / "gains"
    for member in ("member_0000", "member_0001"):  # the file says 0.2 s, --set 0.1 s
        assert pd.read_csv(out / "members" / member / "results.csv")["time"].iloc[-1] == pytest.approx(0.1)
    table = pd.read_csv(out / "sweep.csv")
    assert "blocks.smc_controller.params.phi" not in table.columns
    assert table["blocks.smc_controller.params.phi[1]"].dtype == float
    assert table["blocks.smc_controller.params.phi[1]"].tolist() == [0.01, 0.03]
    assert table["plants.smc.start.mass"].tolist() == [2.0, 2.0]
