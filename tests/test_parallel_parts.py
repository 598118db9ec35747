"""Parallel parts (``--jobs``): the independent parts of one experiment stepped in forked
processes give the serial run's files byte for byte — whole, with a part failing midway (in
its process, or by a bad value found when the rows are merged), with a block stopping its
part — a killed part process fails its part only, a killed run leaves no part process, Ctrl-C / SIGTERM end the run with its rows and leave no process behind, and bad
``--jobs`` values are one-line errors."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pandas as pd
import psutil
import pytest

import cdrm_cosim
from cdrm_cosim import cli
from cdrm_cosim.running import parallel_parts
from cdrm_cosim.errors import UsageError
from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.running.parallel_parts import processes_for
from cdrm_cosim.running.runner import run_experiment
from waiting import DEADLINE_S, data_rows, wait_until

ROOT = Path(__file__).resolve().parents[1]
COMPARISON = ROOT / "experiments" / "cdrm8_adaptive_vs_pid.toml"
#: run.json keys that are times, or say how the run was asked for and stepped
TIMES = {"started_at", "finished_at", "wall_time_s", "real_time_factor", "real_time_factor_overall", "command", "jobs"}
PART_TIMES = {"stepping_wall_time_s", "real_time_factor"}


@pytest.fixture(params=["every turn", "batched"])
def reports(request, monkeypatch):
    """A part process reports after every turn (the most merges, each turn's rows apart) or,
    as by default, at most every ``REPORT_S`` (several turns' rows in one report)."""
    if request.param == "every turn":
        monkeypatch.setattr(parallel_parts, "REPORT_S", 0.0)  # the forked processes inherit it
    return request.param


def _run_both(tmp_path: Path, experiment: Path, *options: str) -> tuple[Path, Path]:
    """The experiment run serially and with two processes (in-process CLI, as a user runs it)."""
    dirs = []
    for jobs in ("1", "2"):
        out = tmp_path / f"jobs{jobs}"
        cli.main(["run", str(experiment), "--out", str(out), "--no-figures", "--jobs", jobs, *options])
        dirs.append(out)
    return dirs[0], dirs[1]


def _without_times(metadata: dict) -> dict:
    kept = {k: v for k, v in metadata.items() if k not in TIMES}
    kept["parts"] = {name: {k: v for k, v in part.items() if k not in PART_TIMES} for name, part in kept["parts"].items()}
    return kept


def _assert_same_run(serial: Path, parallel: Path) -> tuple[dict, dict]:
    assert (serial / "results.csv").read_bytes() == (parallel / "results.csv").read_bytes()
    one, two = (json.loads((d / "run.json").read_text()) for d in (serial, parallel))
    assert one["jobs"] == 1 and two["jobs"] == 2
    assert _without_times(one) == _without_times(two)
    return one, two


def test_the_comparison_in_two_processes_writes_the_serial_files(tmp_path, reports):
    serial, parallel = _run_both(tmp_path, COMPARISON, "--set", "experiment.duration=1.5")
    one, two = _assert_same_run(serial, parallel)
    assert two["status"] == "complete" and two["rows"] == 151
    for name in ("adaptive", "pid"):  # each part timed in its own process
        assert two["parts"][name]["stepping_wall_time_s"] > 0 and two["parts"][name]["real_time_factor"] > 0


@pytest.mark.parametrize("limits", ["none", "one part", "every part"])
def test_a_part_failing_in_its_process_gives_the_serial_files(tmp_path, limits, reports):
    """Three parts in two processes (the first and third in one); the third's FMU fails at
    0.5 s (fmi2Error) while the others run to the end. With a limit, the first part's
    command leaves it at ~0.12 s: found while merging, while its process goes on stepping
    the third (what it stepped of the first since is not kept). With limits on every part,
    the second fails at once and the run ends with the third's failure at 0.5 s."""
    from test_parts import _two_loops

    path = _two_loops(tmp_path)
    bounds = {"none": "", "one part": '"controller.command" = [-20.0, 5.0]\n',
              "every part": '"controller.command" = [-20.0, 5.0]\n"gain.y" = [-1.0, 0.04]\n'}[limits]
    path.write_text(path.read_text() + "[limits]\n" + bounds)
    serial, parallel = _run_both(tmp_path, path)
    _one, two = _assert_same_run(serial, parallel)
    assert two["status"] == "failed" and two["parts"]["probe"]["status"] == "failed"
    assert "exceeded threshold" in two["parts"]["probe"]["reason"]
    assert two["parts"]["controller"]["status"] == ("complete" if limits == "none" else "failed")
    assert two["parts"]["gain"]["status"] == ("failed" if limits == "every part" else "complete")
    assert two["rows"] == (498 if limits == "every part" else 2001)  # to the tick before 0.498 s
    if limits != "none":
        assert two["violation"]["kind"] == "limits"


def test_a_bad_value_found_while_merging_gives_the_serial_files(tmp_path, reports):
    """pid.q leaves its limits midway: the parent finds it in the merged rows, ends that part
    (its process is told to stop stepping it) and keeps nothing it stepped after."""
    limited = tmp_path / "limited.toml"
    limited.write_text(f'extends = "{COMPARISON}"\n[limits]\n"pid.q" = [-0.02, 0.02]\n')
    serial, parallel = _run_both(tmp_path, limited, "--set", "experiment.duration=2.0")
    _one, two = _assert_same_run(serial, parallel)
    assert two["parts"]["pid"]["status"] == "failed" and two["parts"]["adaptive"]["status"] == "complete"
    assert two["violation"]["kind"] == "limits" and 0.1 < two["violation"]["time_s"] < 1.9
    table = pd.read_csv(parallel / "results.csv")
    after = table["time"] >= two["violation"]["time_s"]
    assert table.loc[after, "pid.q[1]"].isna().all() and table.loc[after, "adaptive.q[1]"].notna().all()


def test_a_block_stopping_its_part_gives_the_serial_files(tmp_path, reports):
    """A block of one part raises StopRequested at 0.3 s (in its process): that part ends
    "stopped" with the row at the stop time, the other runs to the end."""
    from test_hardening_runs import STOP

    path = tmp_path / "stop.toml"
    path.write_text(STOP.format(more_connections=', "wave.q -> other.u"', more="""
[blocks.other]
type = "saturation"
period = 0.001
params = { lower = [-0.5], upper = [0.5] }
"""))
    serial, parallel = _run_both(tmp_path, path)
    _one, two = _assert_same_run(serial, parallel)
    assert two["status"] == "stopped" and two["parts"]["stopper"]["status"] == "stopped" and two["rows"] == 1001


def _start(tmp_path: Path, duration: float, jobs: str = "2") -> tuple[subprocess.Popen, list[psutil.Process]]:
    """The comparison run by the CLI in its own session; returns once both part processes
    step (they are named ``part:<part>``) and the run has written rows (both have stepped)."""
    process = subprocess.Popen([sys.executable, "-m", "cdrm_cosim.cli", "run", str(COMPARISON), "--set",
                                f"experiment.duration={duration}", "--out", str(tmp_path / "run"), "--no-figures",
                                "--jobs", jobs], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    parts: list[psutil.Process] = []

    def both_step() -> bool:
        nonlocal parts
        try:
            parts = [c for c in psutil.Process(process.pid).children() if c.name().startswith("part:")]
        except psutil.Error:
            parts = []
        return len(parts) == 2 and data_rows(tmp_path / "run" / "results.csv") > 10

    wait_until(both_step, "both part processes stepping", alive=lambda: process.poll() is None)
    return process, parts


def _gone(processes: list[psutil.Process]) -> bool:
    """All ended (they stop between two ticks, or die with the run's process)."""
    _gone_ones, alive = psutil.wait_procs(processes, timeout=DEADLINE_S)
    return not alive


KILLED = "the process stepping this part ended unexpectedly (killed by SIGKILL)"
TERMINATED = "its process was sent SIGTERM"


@pytest.mark.parametrize("signum, code, status, reason", [
    (signal.SIGKILL, 1, "failed", KILLED),  # it dies: its part failed
    (signal.SIGTERM, 143, "interrupted", TERMINATED),  # it ends its part between two ticks
], ids=["SIGKILL", "SIGTERM"])
def test_a_signalled_part_process_ends_its_part_only(tmp_path, signum, code, status, reason):
    """A part process signalled by itself (not through the run): its part ends with the rows
    it stepped — the serial run's values — its columns empty after them; the other part runs
    to the end; the run's status and reason name the part."""
    process, parts = _start(tmp_path, 20.0)
    next(p for p in parts if p.name() == "part:pid").send_signal(signum)
    _out, err = process.communicate(timeout=DEADLINE_S)
    assert process.returncode == code, err
    metadata = json.loads((tmp_path / "run" / "run.json").read_text())
    assert metadata["status"] == status and metadata["reason"] == f"part 'pid': {reason}"
    assert metadata["parts"]["adaptive"]["status"] == "complete"
    assert metadata["parts"]["pid"]["status"] == status and metadata["parts"]["pid"]["reason"] == reason
    assert "Traceback" not in err and err.strip().splitlines()[-1].endswith(f"part 'pid': {reason}"), err
    table = pd.read_csv(tmp_path / "run" / "results.csv")
    assert len(table) == metadata["rows"] == 2001 and table["adaptive.q[1]"].notna().all()
    pid = table["pid.q[1]"].to_numpy()
    last = np.flatnonzero(~np.isnan(pid))[-1]
    assert 0.0 < table["time"].iloc[last] < 19.0 and np.isnan(pid[last + 1:]).all()
    # what the ended part recorded is its serial values
    serial = tmp_path / "serial"
    run_experiment(load_experiment(COMPARISON, [f"experiment.duration={table['time'].iloc[last] + 0.01:.2f}"]), serial,
                   show_progress=False)
    np.testing.assert_array_equal(pid[: last + 1], pd.read_csv(serial / "results.csv")["pid.q[1]"].to_numpy()[: last + 1])
    assert _gone(parts)


@pytest.mark.parametrize("signum, code, to_group", [(signal.SIGINT, 130, True), (signal.SIGTERM, 143, False)])
def test_a_signal_stops_every_part_process_and_keeps_the_rows(tmp_path, signum, code, to_group):
    """Ctrl-C reaches the whole process group (the part processes ignore it; the run stops
    them); SIGTERM is sent to the run's process alone."""
    process, parts = _start(tmp_path, 60.0)
    if to_group:
        os.killpg(process.pid, signum)
    else:
        process.send_signal(signum)
    _out, err = process.communicate(timeout=DEADLINE_S)
    assert process.returncode == code, err
    assert "Traceback" not in err and err.strip().count("\n") == 0 and err.startswith("interrupted:"), err
    metadata = json.loads((tmp_path / "run" / "run.json").read_text())
    assert metadata["status"] == "interrupted" and metadata["jobs"] == 2
    assert {p["status"] for p in metadata["parts"].values()} == {"interrupted"}  # stopped by the run, not failed
    assert {p["reason"] for p in metadata["parts"].values()} == {metadata["reason"]}
    table = pd.read_csv(tmp_path / "run" / "results.csv")
    assert 0 < len(table) == metadata["rows"] < 6001
    assert np.isfinite(table.to_numpy()).all()  # every row written is whole
    assert _gone(parts)


def test_a_killed_run_leaves_no_part_process(tmp_path):
    """SIGKILL to the run's process (nothing of it can react): its part processes end with it."""
    process, parts = _start(tmp_path, 120.0)
    process.kill()
    process.wait(timeout=DEADLINE_S)  # not communicate(): a part process left would hold the pipes open
    assert _gone(parts)
    assert json.loads((tmp_path / "run" / "run.json").read_text())["status"] == "running"


@pytest.mark.parametrize("value", ["0", "-1", "two", "1.5", "", "auto2"])
def test_bad_jobs_values_are_one_line_errors(tmp_path, capsys, value):
    assert cli.main(["run", str(COMPARISON), "--out", str(tmp_path / "run"), "--jobs", value]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --jobs: must be 'auto' or a whole number >= 1") and err.count("\n") == 1, err
    assert not (tmp_path / "run").exists()
    with pytest.raises(UsageError, match="^jobs: "):
        cdrm_cosim.run(COMPARISON, out=tmp_path / "api", jobs=value)
    assert not (tmp_path / "api").exists()


def test_how_many_processes_step_the_parts(tmp_path, monkeypatch):
    cpus = len(os.sched_getaffinity(0))
    with monkeypatch.context() as alone:  # as in a process with no other thread (an earlier test may leave one)
        alone.setattr(threading, "active_count", lambda: 1)
        assert processes_for(None, 2) == min(2, cpus) and processes_for(None, 1) == 1
    assert processes_for(1, 2) == 1 and processes_for(5, 2) == 2 and processes_for(2, 3) == 2
    release = threading.Event()
    other = threading.Thread(target=release.wait)
    other.start()
    try:  # auto forks no process that runs other threads; an explicit number is the user's choice
        assert processes_for(None, 2) == 1 and processes_for(2, 2) == 2
    finally:
        release.set()
        other.join()
    # one part: serial whatever --jobs says (no process forked)
    one = cdrm_cosim.run(ROOT / "experiments" / "pid_mass_spring.toml", set={"experiment.duration": 0.2},
                         out=tmp_path / "one", jobs=2)
    assert one.status == "complete" and one.metadata["jobs"] == 1
