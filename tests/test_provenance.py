"""run.json tells the truth about a run and is strict JSON: the fidelity level that ran, the
provenance (command, start time, host, toolchain commit, sha256 of every experiment and robot
file with their ``extends`` chains), null (named in ``non_finite``) for non-finite values;
the progress bar never passes its total; ``list blocks`` prints whole first sentences."""

from __future__ import annotations

import hashlib
import io
import json
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from cdrm_cosim import cli
from cdrm_cosim.commands.list_ import first_sentence, wrapped
from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.running.results import strict_json, write_atomic, write_json_atomic
from cdrm_cosim.running.runner import progress_bar, provenance, run_experiment, toolchain_revision
from cdrm_cosim.running.stepping import CHUNK_NS
from plant_models.datafiles import ConfigError

ROOT = Path(__file__).resolve().parents[1]
FLAGSHIP = ROOT / "experiments" / "cdrm8_adaptive_vs_pid.toml"
ROBOTS = ROOT / "plant_models" / "families" / "cdrm" / "robots"

# the pid block's default limits are ±inf: they reach run.json's block parameters
PID_RUN = """
connections = ["wave.q -> pid.reference", "wave.qd -> pid.measurement"]

[experiment]
name = "{name}"
duration = 0.05

[blocks.wave]
type = "sinusoid"
period = 0.001
params = {{ amplitude = [1.0, 2.0], frequency = [1.0] }}

[blocks.pid]
type = "pid"
period = 0.001
params = {{ kp = [1.0, 1.0] }}
"""


def _strict(text: str):
    """``json.loads`` that refuses NaN, Infinity and -Infinity (as Node's JSON.parse does)."""
    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")
    return json.loads(text, parse_constant=refuse)


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _pid_experiment(tmp_path: Path, name="pid_run") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(PID_RUN.format(name=name))
    return path


# --- 1. the fidelity level that ran ------------------------------------------------------------

def test_run_json_records_the_level_that_ran(tmp_path):
    experiment = load_experiment(FLAGSHIP, ["experiment.duration=0.01"], "split")
    outcome = run_experiment(experiment, tmp_path / "run", show_progress=False)
    assert outcome.status == "complete", outcome.reason
    metadata = _strict((tmp_path / "run" / "run.json").read_text())
    assert metadata["fidelity"] == "split"
    assert metadata["plant_fidelity"] == {"adaptive": "split", "pid": "split"}
    assert {name: t["fidelity"] for name, t in metadata["resolved_experiment"]["plants"].items()} == {
        "adaptive": "split", "pid": "split"}
    fmus = {name: b["model_name"] for name, b in metadata["blocks"].items() if b["type"] == "FmuBlock"}
    assert fmus == {"adaptive_drive": "cdrm8_split_drive", "adaptive_arm": "cdrm8_split_arm",
                    "pid_drive": "cdrm8_split_drive", "pid_arm": "cdrm8_split_arm"}


def test_a_set_that_contradicts_fidelity_is_refused():
    """--fidelity split with --set plants.pid.fidelity=motor-cable would run pid at motor-cable
    wired for split while run.json said split: a one-line error instead."""
    with pytest.raises(ConfigError, match="set: plants.pid.fidelity = 'motor-cable' contradicts the level 'split' asked"):
        load_experiment(FLAGSHIP, ["plants.pid.fidelity=motor-cable"], "split")
    with pytest.raises(ConfigError, match="different levels"):  # was a KeyError: None
        load_experiment(FLAGSHIP, ["plants.adaptive.fidelity=split"])
    both = load_experiment(FLAGSHIP, ["plants.adaptive.fidelity=split", "plants.pid.fidelity=split"])
    assert both.fidelity == "split"


# --- 2. provenance ---------------------------------------------------------------------------

def test_run_json_has_the_provenance_of_a_cli_run(tmp_path, capsys):
    base = _pid_experiment(tmp_path, "pid_base")
    child = tmp_path / "child.toml"
    child.write_text('extends = "pid_base.toml"\n[experiment]\nname = "pid_child"\n')
    argv = ["run", str(child), "--out", str(tmp_path / "run"), "--no-figures"]
    assert cli.main(argv) == 0
    metadata = _strict((tmp_path / "run" / "run.json").read_text())
    assert metadata["command"] == ["cdrm-cosim", *argv]  # cli.main(argv) in-process: not pytest's sys.argv
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}\+00:00", metadata["started_at"])
    assert "start_time" not in metadata and "started" not in metadata  # one name: started_at
    host = metadata["host"]
    assert host["name"] and re.fullmatch(r"\d+\.\d+\.\d+.*", host["python"]) and host["platform"]
    assert [(Path(f["path"]).name, f["sha256"]) for f in metadata["files"]["experiment"]] == [
        ("child.toml", _sha(child)), ("pid_base.toml", _sha(base))]
    assert metadata["files"]["robots"] == []
    toolchain = metadata["toolchain"]
    assert toolchain is None or (re.fullmatch(r"[0-9a-f]{40}", toolchain["git_commit"])
                                 and toolchain["git_dirty"] in (True, False, None))


def test_a_real_command_line_is_recorded_as_given(tmp_path):
    path = _pid_experiment(tmp_path)
    args = ["run", str(path), "--out", str(tmp_path / "run"), "--no-figures", "--set", "experiment.duration=0.01"]
    done = subprocess.run([sys.executable, "-m", "cdrm_cosim.cli", *args], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    command = _strict((tmp_path / "run" / "run.json").read_text())["command"]
    assert Path(command[0]).name == "cli.py" and command[1:] == args


def test_the_api_records_no_command(tmp_path):
    experiment = load_experiment(_pid_experiment(tmp_path))
    run_experiment(experiment, tmp_path / "run", show_progress=False)
    metadata = _strict((tmp_path / "run" / "run.json").read_text())
    assert "command" in metadata and metadata["command"] is None


def test_every_robot_file_is_hashed_through_its_extends_chain(tmp_path):
    """Plants' robot files and blocks' ``robot`` parameters, each with the files it extends."""
    mine = tmp_path / "mine.toml"
    mine.write_text('extends = "cdrm8"\n[robot]\nname = "cdrm8_mine"\n')
    experiment = load_experiment(FLAGSHIP, [f'blocks.adaptive_allocator.params.robot="{mine}"'])
    files = provenance(experiment, None)["files"]["robots"]
    by_name = {Path(f["path"]).name: f for f in files}
    assert set(by_name) == {"cdrm8.toml", "mine.toml"}
    assert by_name["mine.toml"]["sha256"] == _sha(mine)
    assert by_name["cdrm8.toml"]["sha256"] == _sha(ROBOTS / "cdrm8.toml")
    assert by_name["mine.toml"]["used_by"] == ["blocks.adaptive_allocator.params.robot"]
    assert by_name["cdrm8.toml"]["extended_by"] == [str(mine)] and by_name["mine.toml"]["extended_by"] == []
    assert {"plants.adaptive.robot", "plants.pid.robot", "blocks.adaptive_allocator.params.robot",
            "blocks.pid_allocator.params.robot"} <= set(by_name["cdrm8.toml"]["used_by"])


def test_no_git_or_no_checkout_gives_no_toolchain_commit(tmp_path, monkeypatch):
    assert toolchain_revision(tmp_path) is None  # not a checkout
    monkeypatch.setenv("PATH", str(tmp_path))  # no git at all: never a failure
    assert toolchain_revision() is None
    assert toolchain_revision(tmp_path) is None


# --- 3. strict JSON --------------------------------------------------------------------------

def test_run_json_is_strict_json_with_the_non_finite_keys_named(tmp_path):
    experiment = load_experiment(_pid_experiment(tmp_path))
    outcome = run_experiment(experiment, tmp_path / "run", show_progress=False)
    assert outcome.status == "complete", outcome.reason
    text = (tmp_path / "run" / "run.json").read_text()
    assert "Infinity" not in text and "NaN" not in text
    metadata = _strict(text)
    assert metadata["blocks"]["pid"]["parameters"]["lower"] == [None]
    assert metadata["blocks"]["pid"]["parameters"]["upper"] == [None]
    assert metadata["non_finite"] == ["blocks.pid.parameters.lower", "blocks.pid.parameters.upper"]


def test_strict_json_of_objects_and_lists(tmp_path):
    import numpy as np

    text = strict_json({"a": {"b": [1.0, float("nan")], "c": np.float32("-inf")}, "d": np.arange(2), "e": 1.5})
    assert _strict(text) == {"a": {"b": [1.0, None], "c": None}, "d": [0, 1], "e": 1.5, "non_finite": ["a.b", "a.c"]}
    assert "non_finite" not in _strict(strict_json({"x": 1.0}))
    rows = _strict(strict_json([{"rms": float("inf")}, {"rms": 2.0}]))  # report_metrics.json is a list
    assert rows == [{"rms": None, "non_finite": ["rms"]}, {"rms": 2.0}]
    write_json_atomic(tmp_path / "x.json", {"v": float("inf")})
    assert _strict((tmp_path / "x.json").read_text()) == {"v": None, "non_finite": ["v"]}


# --- 4. the progress bar ---------------------------------------------------------------------

def _drive_bar(end_ns: int) -> tuple[int, int, str, list[str]]:
    """Drive the run's bar chunk by chunk, past the end too: its count, total, output and the
    warnings it gave (plain values: a bar past its total cannot even be shown in a traceback)."""
    out = io.StringIO()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        bar = progress_bar(end_ns, "x", file=out, mininterval=0)
        tqdm_bar = bar._bar
        tqdm_bar.delay = 0
        errors = []
        try:
            for chunk_end in range(CHUNK_NS, end_ns + 3 * CHUNK_NS, CHUNK_NS):
                bar.update(min(chunk_end, end_ns + CHUNK_NS))
            bar.update(end_ns)
        except Exception as err:  # noqa: BLE001 — tqdm fails to draw a bar past its total
            errors.append(f"{type(err).__name__}: {err}")
        n, total = tqdm_bar.n, tqdm_bar.total
        if errors:
            tqdm_bar.disable = True  # nothing more drawn, even when tqdm deletes it
        else:
            bar.close()
        del bar, tqdm_bar
    return n, total, out.getvalue(), errors + [str(w.message) for w in caught]


@pytest.mark.parametrize("end_ns", [10_000_000_000, 2_000_000_000, 700_000_000, 12_345_000_000, 1_000_000])
def test_the_progress_bar_never_passes_its_total(end_ns):
    n, total, text, caught = _drive_bar(end_ns)
    assert caught == []  # no TqdmWarning ("clamping frac to range [0, 1]")
    assert n == total == end_ns
    final = text.replace("\r", "\n").strip().splitlines()[-1]
    assert f"{end_ns / 1e9:.2f}/{end_ns / 1e9:.2f} s" in final, final
    assert "<-" not in text and "100%" in final  # no negative time left


# --- 5. list blocks --------------------------------------------------------------------------

def test_first_sentence_is_whole():
    doc = """Pure delay of N = ``periods`` of the block's own periods: y(t) = u(t - N dt), ``initial``
    for t < t0 + N dt (ring buffer of N samples, e.g. 3). N = 1 is ``unit_delay``."""
    assert first_sentence(doc) == ("Pure delay of N = ``periods`` of the block's own periods: y(t) = u(t - N dt), "
                                   "``initial`` for t < t0 + N dt (ring buffer of N samples, e.g. 3).")
    assert first_sentence("A motion (:class:`~a.b.C`):\n\n    q = x. Done.") == "A motion (:class:`~a.b.C`):"
    assert first_sentence("One line, no stop") == "One line, no stop"
    assert first_sentence(None) == ""


def test_list_blocks_prints_whole_sentences_wrapped(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "60")
    assert cli.main(["list", "blocks"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0] == "blocks:"
    assert all(len(line) <= 60 for line in lines if " " in line.strip()), [l for l in lines if len(l) > 60]
    entries = re.split(r"\n  (?=\S)", out.split("\n", 1)[1])
    joined = {e.split(":", 1)[0]: " ".join(e.split()) for e in entries}
    assert joined["latency"].endswith("(ring buffer of N samples).")
    assert joined["unit_delay"].endswith("u(t).")
    assert joined["saturation"].endswith("element-wise (feed-through).")
    assert all(e.rstrip().endswith((".", ":", ")")) for e in joined.values()), joined
    assert wrapped("x " * 50, 40).count("\n") >= 2


def test_an_atomic_write_writes_through_links_and_special_files(tmp_path):
    """A run's files replace themselves by rename; a symbolic link or a pipe given as the
    target is written through and stays what it was (a device such as /dev/full alike)."""
    import os
    import stat
    import threading

    write_atomic(tmp_path / "plain.txt", "text")
    assert (tmp_path / "plain.txt").read_text() == "text" and not (tmp_path / "plain.txt.tmp").exists()
    target = tmp_path / "target.png"
    target.write_bytes(b"old")
    (tmp_path / "link.png").symlink_to(target)
    write_atomic(tmp_path / "link.png", b"new")
    assert (tmp_path / "link.png").is_symlink() and target.read_bytes() == b"new"
    pipe = tmp_path / "pipe"
    os.mkfifo(pipe)
    received = []
    reader = threading.Thread(target=lambda: received.append(pipe.read_bytes()), daemon=True)
    reader.start()
    write_atomic(pipe, b"through")
    reader.join(10)
    assert received == [b"through"] and stat.S_ISFIFO(os.lstat(pipe).st_mode)


def test_tensions_json_has_the_provenance_of_run_json(tmp_path):
    """inverse-dynamics records its command line, host, toolchain and the robot file's hash
    (through its ``extends`` chain), as run.json does."""
    from plant_models.robot_files import robot_path

    argv = ["inverse-dynamics", "--robot", "cdrm8", "--duration", "0.2", "--rate", "20", "--out", str(tmp_path / "id")]
    assert cli.main(argv) == 0
    metadata = _strict((tmp_path / "id" / "tensions.json").read_text())
    assert metadata["command"] == ["cdrm-cosim", *argv] and metadata["tool"] == "inverse-dynamics"
    assert metadata["host"]["python"] and "toolchain" in metadata
    robot_file = Path(robot_path("cdrm8"))
    assert [(Path(f["path"]).resolve(), f["sha256"], f["used_by"]) for f in metadata["files"]["robots"]] == [
        (robot_file.resolve(), _sha(robot_file), ["inverse-dynamics"])]
