"""What a run promises about its files (docs/run_files.md), one guarantee per test: output
paths stay inside the chosen directory, results.csv columns read back as run.json lists
them, re-runs are refused unless --force, bad recorded values fail the run, signals and
unwritable outputs end cleanly, a block may stop the run, and a failed part keeps the shared
columns going and can still be reported."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cdrm_cosim import cli
from cdrm_cosim.blocks.base import Port
from cdrm_cosim.blocks.python_block import BLOCK_TYPES, PythonBlock, register_block
from cdrm_cosim.errors import StopRequested
from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.running.results import CsvStream, OutputError, inside
from cdrm_cosim.running.runner import run_directory, run_experiment
from plant_models.datafiles import ConfigError
from waiting import DEADLINE_S, catches, data_rows, has_loaded, wait_until

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
WAVE = """
[experiment]
name = "{name}"
duration = {duration}
{extra_experiment}
[blocks.wave]
type = "sinusoid"
period = 0.001
params = {{ amplitude = [1.0, 2.0], frequency = [1.0] }}
{extra}
"""


def _wave(tmp_path: Path, name="wave_run", duration=1.0, extra="", extra_experiment="", file="wave.toml") -> Path:
    path = tmp_path / file
    path.write_text(WAVE.format(name=name, duration=duration, extra=extra, extra_experiment=extra_experiment))
    return path


def _cli(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "cdrm_cosim.cli", *map(str, args)], capture_output=True, text=True,
                          **kwargs)


def _one_line_error(done, code=2):
    assert done.returncode == code, (done.returncode, done.stderr)
    assert "Traceback" not in done.stderr and done.stderr.strip().count("\n") == 0, done.stderr
    return done.stderr


def _files(directory: Path) -> dict[str, bytes]:
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


# --- test-only blocks ------------------------------------------------------------------------

def _register(name):
    def decorate(cls):
        return BLOCK_TYPES.get(name) or register_block(name)(cls)
    return decorate


@_register("hardening_stopper")
class Stopper(PythonBlock):
    """Passes u on one period later (like an FMU: not feed-through) and asks to end the run
    once t ≥ at."""

    feedthrough = False

    @dataclass(frozen=True)
    class Parameters:
        at: float

    def declare_ports(self):
        return (Port("u"),), (Port("y"),)

    def step(self, t, dt):
        if t >= self.params.at - 1e-12:
            raise StopRequested(self.name, t, "target reached")
        self.outputs["y"][:] = self.inputs["u"]


@_register("hardening_fails")
class Fails(PythonBlock):
    """y = u (feed-through) until t ≥ at, then raises."""

    @dataclass(frozen=True)
    class Parameters:
        at: float

    def declare_ports(self):
        return (Port("u"),), (Port("y"),)

    def step(self, t, dt):
        if t >= self.params.at - 1e-12:
            raise RuntimeError("the block gave up")
        self.outputs["y"][:] = self.inputs["u"]


@_register("hardening_peek")
class Peek(PythonBlock):
    """Reads run.json once, at t ≥ at (while the run goes)."""

    seen: list = []

    @dataclass(frozen=True)
    class Parameters:
        path: str
        at: float = 0.1

    def declare_ports(self):
        return (), (Port("y"),)

    def step(self, t, dt):
        if t >= self.params.at and not self.outputs["y"][0]:
            Peek.seen.append(json.loads(Path(self.params.path).read_text()))
            self.outputs["y"][0] = 1.0


# --- 1. output paths -------------------------------------------------------------------------

def test_output_paths_cannot_leave_the_chosen_directory(tmp_path):
    root = tmp_path / "out"
    root.mkdir()
    (root / "link").symlink_to(tmp_path)  # a symbolic link leading out
    assert inside(root, "ok", "name") == root / "ok"
    for name in ("../escape", "a/b", "..", ".", "", "/etc/passwd", "link", "x\\..\\y", "nl\nx"):
        with pytest.raises(OutputError) as err:
            inside(root, name, "experiment name")
        assert "\n" not in str(err.value)
    # run directories of several experiments, and the default runs/NAME
    with pytest.raises(OutputError):
        run_directory(root, "../../escape", several=True)
    with pytest.raises(OutputError):
        run_directory(None, "../escape", several=False)
    assert run_directory(root, "fine", several=True) == root / "fine"

    # per-block PNGs: a run.json naming a block that would leave the run directory
    run = tmp_path / "run"
    assert _cli("run", _wave(tmp_path, duration=0.05), "--out", run, "--no-figures").returncode == 0
    metadata = json.loads((run / "run.json").read_text())
    metadata["signals"][0]["block"] = "../evil"
    (run / "run.json").write_text(json.dumps(metadata))
    _one_line_error(_cli("plot", run))
    assert not list(tmp_path.glob("*.png")) and not list(run.glob("*.png"))

    # report figure names come from run directory names; two runs of one name are refused
    other = tmp_path / "b" / "run"
    other.parent.mkdir()
    (tmp_path / "b" / "run").symlink_to(run)
    _one_line_error(_cli("report", run, other, "--out", tmp_path / "r.md"))


# --- 2. results.csv columns --------------------------------------------------------------------

def test_results_csv_columns_read_back_exactly_as_run_json_lists_them(tmp_path):
    run = tmp_path / "run"
    assert _cli("run", EXPERIMENTS / "pid_mass_spring.toml", "--out", run, "--no-figures",
                "--set", "experiment.duration=0.05").returncode == 0
    metadata = json.loads((run / "run.json").read_text())
    table = pd.read_csv(run / "results.csv")
    assert list(table.columns) == metadata["columns"] == list(metadata["units"])
    assert [c for s in metadata["signals"] for c in s["columns"]] == metadata["columns"][1:]
    # names that need CSV quoting still read back as written
    header = ["time", "a,b.q", 'say "x".q', " padded.q ", "line\nbreak.q", "plain.q[1]"]
    with CsvStream(tmp_path / "quoted.csv", header) as stream:
        stream.write_row(np.arange(len(header), dtype=float))
    assert list(pd.read_csv(tmp_path / "quoted.csv").columns) == header
    # a signal recorded twice would give two columns of one name: refused before running
    twice = _wave(tmp_path, extra='[outputs]\nsignals = ["wave.q", "wave.q"]', file="twice.toml")
    assert "twice" in _one_line_error(_cli("run", twice, "--out", tmp_path / "twice"))
    assert not (tmp_path / "twice").exists()


# --- 3. re-running into a directory ------------------------------------------------------------

def test_rerun_into_a_run_directory_is_refused_unless_force(tmp_path):
    run = tmp_path / "run"
    exp = _wave(tmp_path, duration=0.05, extra="""
[blocks.gain]
type = "saturation"
period = 0.001
params = { lower = [-0.5], upper = [0.5], size = 2 }
""").read_text()
    first = tmp_path / "first.toml"
    first.write_text(exp.replace('params = { lower', 'params = { lower').replace(
        "[experiment]", 'connections = ["wave.q -> gain.u"]\n[experiment]'))
    assert _cli("run", first, "--out", run).returncode == 0
    assert {p.name for p in run.glob("*.png")} == {"wave.png", "gain.png"}
    (run / "notes.txt").write_text("mine")
    (run / "sub").mkdir()
    (run / "sub" / "gain.png").write_bytes(b"not the run's")
    (run / "wave.png.tmp").write_bytes(b"\x89PNG")  # what a drawing killed while writing wave.png left
    before = _files(run)
    second = _wave(tmp_path, duration=0.02, file="second.toml")
    assert "--force" in _one_line_error(_cli("run", second, "--out", run, "--no-figures"))
    assert _files(run) == before  # nothing touched
    assert _cli("run", second, "--out", run, "--no-figures", "--force").returncode == 0
    after = _files(run)
    # the previous run's files are gone (its gain.png and the temporary wave.png.tmp too), everything else stays
    assert set(after) == {"results.csv", "run.json", "notes.txt", "sub/gain.png"}
    assert after["notes.txt"] == b"mine" and after["sub/gain.png"] == b"not the run's"
    assert len(pd.read_csv(run / "results.csv")) == 21


def test_run_json_says_running_from_the_start(tmp_path):
    out = tmp_path / "run"
    path = _wave(tmp_path, duration=0.3, extra=f"""
[blocks.peek]
type = "hardening_peek"
period = 0.001
params = {{ path = "{out / 'run.json'}", at = 0.1 }}
""")
    Peek.seen.clear()
    outcome = run_experiment(load_experiment(path), out, show_progress=False)
    assert outcome.status == "complete"
    (during,) = Peek.seen
    assert during["status"] == "running" and during["started_at"] and during["finished_at"] is None
    assert during["columns"] == pd.read_csv(out / "results.csv").columns.tolist()
    final = json.loads((out / "run.json").read_text())
    assert final["status"] == "complete" and final["started_at"] == during["started_at"] and final["finished_at"]


# --- 4. wrong results are not saved as success -------------------------------------------------

INF_AT_HALF = """
[[events]]              # from 0.5 s: qd[2] = 2π A cos(2π t) overflows to -inf (q[2] and qdd[2] stay finite)
time = 0.5
target = "wave.amplitude"
value = [1.0, 1e308]
"""


def test_a_non_finite_value_fails_the_run_naming_block_port_element_and_time(tmp_path):
    path = _wave(tmp_path, extra=INF_AT_HALF)
    done = _cli("run", path, "--out", tmp_path / "run", "--no-figures")
    assert done.returncode == 1, done.stderr
    metadata = json.loads((tmp_path / "run" / "run.json").read_text())
    assert metadata["status"] == "failed"
    assert "wave.qd" in metadata["reason"] and "qd[2]" in metadata["reason"] and "t = 0.5 s" in metadata["reason"]
    violation = metadata["violation"]
    assert (violation["block"], violation["port"], violation["element"], violation["time_s"]) == ("wave", "qd", "qd[2]", 0.5)
    assert violation["kind"] == "non-finite" and violation["value"] == "-inf"
    table = pd.read_csv(tmp_path / "run" / "results.csv")
    assert len(table) == metadata["rows"] == 500 and table["time"].iloc[-1] == pytest.approx(0.499)
    assert np.isfinite(table.to_numpy()).all()  # the rows so far, every one whole and finite
    np.testing.assert_allclose(table["wave.q[2]"], 2.0 * np.sin(2 * np.pi * table["time"]), atol=1e-12)

    allowed = _wave(tmp_path, extra=INF_AT_HALF, extra_experiment="allow_non_finite = true", file="allowed.toml")
    assert _cli("run", allowed, "--out", tmp_path / "allowed", "--no-figures").returncode == 0
    table = pd.read_csv(tmp_path / "allowed" / "results.csv")
    assert len(table) == 1001 and np.isinf(table["wave.qd[2]"].iloc[-1])


def test_a_value_outside_its_limits_fails_the_run(tmp_path):
    path = _wave(tmp_path, extra='[limits]\n"wave.q" = [-1.5, 1.5]\n')
    outcome = run_experiment(load_experiment(path), tmp_path / "run", show_progress=False)
    assert outcome.status == "failed" and outcome.exit_code == 1
    # independently: the first grid time at which 2 sin(2π t) leaves [-1.5, 1.5]
    t = np.arange(1001) * 1e-3
    first = int(np.flatnonzero(np.abs(2.0 * np.sin(2 * np.pi * t)) > 1.5)[0])
    metadata = json.loads((tmp_path / "run" / "run.json").read_text())
    violation = metadata["violation"]
    assert violation["kind"] == "limits" and violation["element"] == "q[2]"
    assert violation["time_s"] == pytest.approx(t[first]) and violation["bounds"] == [-1.5, 1.5]
    assert "outside its limits [-1.5, 1.5]" in metadata["reason"]
    assert len(pd.read_csv(tmp_path / "run" / "results.csv")) == first


@pytest.mark.parametrize("limits, fragment", [
    ('"wave.nope" = [0.0, 1.0]', "not a recorded output"),
    ('"ghost.q" = [0.0, 1.0]', "no block 'ghost'"),
    ('"wave.q" = [2.0, 1.0]', "lower bound 2 > upper bound 1"),
    ('"wave.q" = [1.0]', "expected [lower, upper]"),
])
def test_bad_limits_are_one_line_errors_before_anything_runs(tmp_path, limits, fragment):
    path = _wave(tmp_path, extra=f"[limits]\n{limits}\n")
    for args in (["validate", path], ["run", path, "--out", tmp_path / "run"]):
        err = _one_line_error(_cli(*args))
        assert fragment in err and "limits." in err
    assert not (tmp_path / "run").exists()
    with pytest.raises(ConfigError):  # the Python API refuses it too, before writing anything
        run_experiment(load_experiment(path), tmp_path / "api", show_progress=False)
    assert not (tmp_path / "api").exists()


# --- 5. signals and faults ---------------------------------------------------------------------

def _long_run(tmp_path):
    exp = tmp_path / "long.toml"
    exp.write_text(WAVE.format(name="long", duration=600.0, extra="", extra_experiment="").replace(
        "period = 0.001", "period = 0.0001"))
    return exp


def test_sigterm_is_handled_like_ctrl_c(tmp_path):
    process = subprocess.Popen([sys.executable, "-m", "cdrm_cosim.cli", "run", str(_long_run(tmp_path)), "--out",
                                str(tmp_path / "run"), "--no-figures"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    results = tmp_path / "run" / "results.csv"
    wait_until(lambda: data_rows(results) > 100, "100 rows written", alive=lambda: process.poll() is None)
    process.send_signal(signal.SIGTERM)
    _out, err = process.communicate(timeout=DEADLINE_S)
    assert process.returncode == 143, err
    metadata = json.loads((tmp_path / "run" / "run.json").read_text())
    assert metadata["status"] == "interrupted" and "SIGTERM" in metadata["reason"]
    assert metadata["parts"]["wave"]["status"] == "interrupted" and "SIGTERM" in metadata["parts"]["wave"]["reason"]
    table = pd.read_csv(results)
    assert len(table) == metadata["rows"] > 10 and "Traceback" not in err


#: the moments of start-up a signal lands at, each an event seen from outside the process
#: (its handler installed, a C extension's import begun, the run's first file, its first rows)
START_UP_EVENTS = {
    "handlers installed": lambda pid, run_dir: True,
    "numpy importing": lambda pid, run_dir: has_loaded(pid, "_multiarray_umath"),
    "fmpy importing": lambda pid, run_dir: has_loaded(pid, "fmpy"),
    "numba importing": lambda pid, run_dir: has_loaded(pid, "llvmlite"),
    "run.json written": lambda pid, run_dir: (run_dir / "run.json").exists(),
    "rows written": lambda pid, run_dir: data_rows(run_dir / "results.csv") > 100,
}


@pytest.mark.parametrize("event", list(START_UP_EVENTS))
@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_start_up_is_one_line(tmp_path, signum, code, event):
    """Starting up takes about a second: a signal lands somewhere inside the imports (inside
    a C extension's import, inside a class body being created: cases that once ended by
    SIGINT itself or with a RuntimeError traceback), in loading the experiment, or in the
    first ticks. Always one line and the signal's exit code; a run that had started keeps
    what it wrote and says it was interrupted. (Before the command's first line runs, the
    signal has its default action, as for any program: the test waits for the handlers.)"""
    run_dir = tmp_path / "run"
    process = subprocess.Popen([sys.executable, "-m", "cdrm_cosim.cli", "run", str(_long_run(tmp_path)), "--out",
                                str(run_dir), "--no-figures"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    happened = START_UP_EVENTS[event]
    # the command installs its SIGINT and SIGTERM handlers together (Python's own SIGINT handler
    # is there from the interpreter's start: only SIGTERM's shows when the command's are)
    wait_until(lambda: catches(process.pid, signal.SIGTERM) and happened(process.pid, run_dir), event,
               alive=lambda: process.poll() is None)
    process.send_signal(signum)
    _out, err = process.communicate(timeout=DEADLINE_S)
    assert process.returncode == code, err
    assert "Traceback" not in err and err.strip().count("\n") == 0 and err.strip()
    if (run_dir / "results.csv").exists():
        metadata = json.loads((run_dir / "run.json").read_text())
        assert metadata["status"] == "interrupted"
        assert {part["status"] for part in metadata["parts"].values()} == {"interrupted"}


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_inside_a_class_body_is_still_the_signal(monkeypatch, capsys, signum, code):
    """Python reports an exception raised while a class is created (here: the signal's, as
    when Ctrl-C lands inside pandas' imports) as ``RuntimeError: Error calling __set_name__``."""

    class Field:
        def __set_name__(self, owner, name):
            os.kill(os.getpid(), signum)
            time.sleep(5)  # the handler raises here

    def load(_module):
        type("Record", (), {"kwargs": Field()})

    monkeypatch.setattr("cdrm_cosim.commands.load", load)
    # what the process had before (Python's default, or SIG_IGN for a suite started in the
    # background of a shell without job control, as `cmd &` in a script is)
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    assert cli.main(["list"]) == code
    err = capsys.readouterr().err
    assert err.strip() in ("interrupted", "terminated (SIGTERM)") and "\n" not in err.strip()
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before  # handlers restored


@pytest.mark.parametrize("args", [["list"], ["validate", EXPERIMENTS / "pid_mass_spring.toml"], ["--help"]])
def test_a_closed_pipe_ends_quietly(args):
    read, write = os.pipe()
    os.close(read)  # like `| head -1` having exited before the first line is written
    process = subprocess.Popen([sys.executable, "-m", "cdrm_cosim.cli", *map(str, args)], stdout=write,
                               stderr=subprocess.PIPE, text=True)
    os.close(write)
    _out, err = process.communicate(timeout=120)
    assert err == "", err
    # argparse drops a failed --help write itself; the commands say 141 (128 + SIGPIPE), as a shell does
    assert process.returncode == (0 if args == ["--help"] else 141)


def test_unusable_out_directories_are_one_line_errors(tmp_path):
    exp = _wave(tmp_path, duration=0.05)
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    read_only = tmp_path / "ro"
    read_only.mkdir()
    read_only.chmod(0o555)
    if os.geteuid() == 0:  # root writes into a 0555 directory: use a file system that refuses it
        read_only = Path("/sys/cdrm_cosim_test_out")
    for out, fragment in ((a_file, "not a directory"), (a_file / "sub", "not a directory"),
                          (Path("/dev/null"), "a device, not a directory"), (read_only, "cannot")):
        assert fragment in _one_line_error(_cli("run", exp, "--out", out)), out
    assert a_file.read_text() == "x"
    # a report onto a device is refused; a full disk under a file target is one line too
    run = tmp_path / "run"
    assert _cli("run", EXPERIMENTS / "pid_mass_spring.toml", "--out", run, "--no-figures",
                "--set", "experiment.duration=0.05").returncode == 0
    assert "not a regular file" in _one_line_error(_cli("report", run, "--out", "/dev/full"))
    assert "No space left on device" in _one_line_error(_cli("draw", "cdrm8", "--out", "/dev/full"))


def test_a_full_disk_midway_keeps_the_whole_rows_and_exits_2(tmp_path):
    import resource

    def limit_file_size():  # the next write beyond 40 kB fails (EFBIG), as on a full disk
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (40_000, 40_000))

    done = subprocess.run([sys.executable, "-m", "cdrm_cosim.cli", "run", str(_wave(tmp_path, duration=5.0)),
                           "--out", str(tmp_path / "run"), "--no-figures"], capture_output=True, text=True,
                          preexec_fn=limit_file_size)
    assert "cannot write" in _one_line_error(done)
    metadata = json.loads((tmp_path / "run" / "run.json").read_text())
    assert metadata["status"] == "failed" and "results.csv" in metadata["reason"]
    text = (tmp_path / "run" / "results.csv").read_text()
    assert text.endswith("\n") and len(text) <= 40_000
    table = pd.read_csv(tmp_path / "run" / "results.csv")
    assert len(table) > 100 and np.isfinite(table.to_numpy()).all()
    np.testing.assert_allclose(np.diff(table["time"]), 1e-3)


SITE = """
import os, tempfile
_original = tempfile.TemporaryFile
_allowed = os.path.realpath(os.environ["CDRM_TEST_WRITABLE"])
def TemporaryFile(*args, dir=None, **kwargs):  # every directory read-only but the temporary one
    if dir is not None and not os.path.realpath(dir).startswith(_allowed):
        raise PermissionError(13, "Permission denied (simulated read-only)", dir)
    return _original(*args, dir=dir, **kwargs)
tempfile.TemporaryFile = TemporaryFile
"""


def test_an_unwritable_numba_cache_does_not_crash(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": "/etc/hostname/numba"}  # under a regular file: never writable
    assert _cli("--version", env=env).returncode == 0
    done = _cli("validate", EXPERIMENTS / "pid_mass_spring.toml", env=env)
    assert done.returncode == 0, done.stderr
    # and with the package directory and the user cache read-only as well
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(SITE)
    writable = tmp_path / "tmp"
    writable.mkdir()
    env.update(PYTHONPATH=os.pathsep.join([str(site), env.get("PYTHONPATH", "")]), TMPDIR=str(writable),
               CDRM_TEST_WRITABLE=str(writable), XDG_CACHE_HOME="/etc/hostname/cache")
    assert _cli("--version", env=env).returncode == 0
    done = _cli("validate", EXPERIMENTS / "pid_mass_spring.toml", env=env)
    assert done.returncode == 0 and "ok" in done.stdout, done.stderr


# --- 6. a block asks to stop -------------------------------------------------------------------

STOP = """
connections = ["wave.q -> stopper.u"{more_connections}]
[experiment]
name = "stop"
duration = 1.0
[blocks.stopper]
type = "hardening_stopper"
period = 0.001
params = {{ at = 0.3 }}
[blocks.wave]
type = "sinusoid"
period = 0.001
params = {{ amplitude = [1.0], frequency = [1.0] }}
{more}
"""


def test_a_block_can_stop_the_run(tmp_path, capsys):
    path = tmp_path / "stop.toml"
    path.write_text(STOP.format(more_connections="", more=""))
    assert cli.main(["run", str(path), "--out", str(tmp_path / "run"), "--no-figures"]) == 0
    assert "stopped" in capsys.readouterr().out
    metadata = json.loads((tmp_path / "run" / "run.json").read_text())
    assert metadata["status"] == "stopped"
    assert metadata["reason"] == "stopped by 'stopper' at t = 0.3 s: target reached"
    table = pd.read_csv(tmp_path / "run" / "results.csv")
    # the row at the stop time is whole (the block stops while stepping from it) and is the last
    assert table["time"].iloc[-1] == pytest.approx(0.3) and len(table) == metadata["rows"] == 301
    np.testing.assert_array_equal(table["wave.q"], np.sin(2 * np.pi * table["time"].to_numpy()))

    # in one part of several: that part ends, the other runs to the end, the run is "stopped"
    path.write_text(STOP.format(more_connections=', "wave.q -> other.u"', more="""
[blocks.other]
type = "saturation"
period = 0.001
params = { lower = [-0.5], upper = [0.5] }
"""))
    assert cli.main(["run", str(path), "--out", str(tmp_path / "two"), "--no-figures"]) == 0
    metadata = json.loads((tmp_path / "two" / "run.json").read_text())
    assert metadata["status"] == "stopped" and metadata["parts"]["stopper"]["status"] == "stopped"
    assert metadata["reason"] == "part 'stopper': stopped by 'stopper' at t = 0.3 s: target reached"
    table = pd.read_csv(tmp_path / "two" / "results.csv")
    t, y = table["time"].to_numpy(), table["stopper.y"].to_numpy()
    assert len(table) == 1001 and np.isfinite(table["other.y"]).all() and np.isfinite(table["wave.q"]).all()
    assert np.isfinite(y[t < 0.3 + 1e-9]).all() and np.isnan(y[t > 0.3 + 1e-9]).all()


# --- 7. a failed part: shared columns go on, the report still works ----------------------------

TWO_PARTS = """
connections = ["wave.q -> a_loop.u", "wave.q -> b_loop.u"]

[experiment]
name = "two_parts"
duration = 1.0

[blocks.a_loop]
type = "hardening_fails"
period = 0.001
params = {{ at = {fail_at} }}

[blocks.wave]
type = "sinusoid"
period = 0.001
params = {{ amplitude = [1.0], frequency = [1.0] }}

[blocks.b_loop]
type = "saturation"
period = 0.002
params = {{ lower = [-0.5], upper = [0.5] }}

[outputs]
signals = ["wave.q", "a_loop.y", "b_loop.y"]

[report]
title = "two parts"
reference = "wave.q"
transient = 0.1
loops = [{{ label = "A", joint = "a_loop.y", infeasible = "a_loop.y" }}, {{ label = "B", joint = "b_loop.y", infeasible = "b_loop.y" }}]
"""


def test_a_failed_part_keeps_shared_columns_and_can_be_reported(tmp_path, capsys):
    path = tmp_path / "two.toml"
    path.write_text(TWO_PARTS.format(fail_at=0.3))
    experiment = load_experiment(path)
    assert [p.name for p in experiment.parts] == ["a_loop", "b_loop"]
    assert ("wave", "q", "wave", "q") in experiment.parts[0].signals  # the first part owns the reference's columns
    out = tmp_path / "run"
    assert cli.main(["run", str(path), "--out", str(out), "--no-figures", "--report", str(tmp_path / "r.md")]) == 1
    metadata = json.loads((out / "run.json").read_text())
    assert metadata["parts"]["a_loop"]["status"] == "failed" and metadata["parts"]["b_loop"]["status"] == "complete"
    table = pd.read_csv(out / "results.csv")
    t = table["time"].to_numpy()
    assert len(table) == 1001
    # the reference's columns go on to the end (from the copy in b_loop's part), exact
    np.testing.assert_array_equal(table["wave.q"].to_numpy(), np.sin(2 * np.pi * 1.0 * t + 0.0))
    a = table["a_loop.y"].to_numpy()
    assert np.isfinite(a[t < 0.3 - 1e-9]).all() and np.isnan(a[t > 0.3 - 1e-9]).all()
    # the report: written, the failed part named, metrics of what there is
    text = (tmp_path / "r.md").read_text()
    assert "Part `a_loop` failed" in text and "RuntimeError: the block gave up" in text and "A (failed)" in text
    metrics = {m["label"]: m for m in json.loads((tmp_path / "r_metrics.json").read_text())}
    assert metrics["A"]["part_status"] == "failed" and metrics["B"]["part_status"] == "complete"
    assert metrics["A"]["infeasible_steps"] == int(np.sin(2 * np.pi * 0.299))  # the last value its part recorded
    assert np.isfinite(metrics["A"]["rms_error"]) and metrics["A"]["rms_error"] == 0.0
    assert cli.main(["report", str(out), "--out", str(tmp_path / "again.md")]) == 0
