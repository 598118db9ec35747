"""``report``, ``plot`` and ``animate`` on damaged run directories (cdrm_cosim/reporting/run_dir.py, the
loader the three share): one good short run is made once, copies of it are damaged, and each
command is run through the CLI in-process. A damaged file is one line on stderr naming the
file and what is wrong with it, exit code 2, no traceback; where enough is there (a last row
cut mid-way, a run that did not finish) the command draws what is there with a note. The
killed run is made for real: a long run started with the CLI and SIGKILLed once its
results.csv has rows."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from cdrm_cosim import cli
from waiting import DEADLINE_S, data_rows, wait_until

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
#: a short run with a [report] table and robot plants, so that all three commands draw it
EXPERIMENT = EXPERIMENTS / "lcdr_circle.toml"
COMMANDS = ("report", "plot", "animate")


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    out = tmp_path_factory.mktemp("damaged") / "good"
    code = cli.main(["run", str(EXPERIMENT), "--set", "experiment.duration=0.2", "--out", str(out), "--no-figures",
                     "--jobs", "1"])
    assert code == 0
    return out


def _copy(good: Path, tmp_path: Path, name: str = "run") -> Path:
    run_dir = tmp_path / name
    shutil.copytree(good, run_dir)
    return run_dir


def _command(command: str, run_dir: Path, tmp_path: Path) -> list[str]:
    if command == "report":
        return ["report", str(run_dir), "--out", str(tmp_path / "out" / "report.md")]
    if command == "animate":
        return ["animate", str(run_dir), "--out", str(tmp_path / "out.gif"), "--fps", "2", "--duration", "1"]
    return ["plot", str(run_dir)]


def _cli(args: list[str], capsys) -> tuple[int, str, str]:
    code = cli.main(args)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _edit_json(run_dir: Path, change) -> None:
    metadata = json.loads((run_dir / "run.json").read_text())
    change(metadata)
    (run_dir / "run.json").write_text(json.dumps(metadata, indent=2))


def _set(*keys_and_value):
    *keys, value = keys_and_value

    def change(metadata):
        table = metadata
        for key in keys[:-1]:
            table = table[key]
        table[keys[-1]] = value
    return change


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines(keepends=True)


def _truncate_json(run_dir):
    text = (run_dir / "run.json").read_text()
    (run_dir / "run.json").write_text(text[: len(text) // 2])


def _header_only(run_dir):
    (run_dir / "results.csv").write_text(_lines(run_dir / "results.csv")[0])


def _mismatched_header(run_dir):
    lines = _lines(run_dir / "results.csv")
    fields = lines[0].split(",")
    fields[2] = "smc.other[1]"
    (run_dir / "results.csv").write_text(",".join(fields) + "".join(lines[1:]))


def _short_row(run_dir):
    lines = _lines(run_dir / "results.csv")
    lines[4] = lines[4].split(",", 1)[1]  # one field fewer, in the middle of the file
    (run_dir / "results.csv").write_text("".join(lines))


#: (damage, the file the error names, what it says); every command gives the same line
DAMAGES = {
    "run.json cut mid-way": (_truncate_json, "run.json", "cut short"),
    "run.json empty": (lambda d: (d / "run.json").write_text(""), "run.json", "empty"),
    "run.json invalid JSON": (lambda d: (d / "run.json").write_text('{"status": complete}'), "run.json",
                              "not valid JSON"),
    "run.json not an object": (lambda d: (d / "run.json").write_text("[1, 2]"), "run.json",
                               "a list, not a JSON object"),
    "run.json missing": (lambda d: (d / "run.json").unlink(), "run.json", "missing"),
    "run.json without status": (lambda d: _edit_json(d, lambda m: m.pop("status")), "run.json", "no 'status' key"),
    "run.json units a list": (lambda d: _edit_json(d, _set("units", [1])), "run.json",
                              "units: a list, expected an object"),
    "run.json signals a string": (lambda d: _edit_json(d, _set("signals", "abc")), "run.json",
                                  "signals: a string, expected a list"),
    "run.json signal without port": (lambda d: _edit_json(d, lambda m: m["signals"][0].pop("port")), "run.json",
                                     "signals[0].port: null, expected a string"),
    "run.json parts a list": (lambda d: _edit_json(d, _set("parts", [1])), "run.json", "parts: a list"),
    "run.json columns a number": (lambda d: _edit_json(d, _set("columns", 5)), "run.json",
                                  "columns: a number, expected a list"),
    "run.json real-time factor a string": (lambda d: _edit_json(d, _set("real_time_factor", "fast")), "run.json",
                                           "real_time_factor: a string, expected a number"),
    "run.json resolved_experiment a string": (lambda d: _edit_json(d, _set("resolved_experiment", "x")), "run.json",
                                              "resolved_experiment: a string, expected an object"),
    "run.json plants a list": (lambda d: _edit_json(d, _set("resolved_experiment", "plants", [1])), "run.json",
                               "resolved_experiment.plants: a list"),
    "results.csv header only": (_header_only, "results.csv", "no rows, only its header"),
    "results.csv empty": (lambda d: (d / "results.csv").write_text(""), "results.csv", "empty"),
    "results.csv missing": (lambda d: (d / "results.csv").unlink(), "results.csv", "missing"),
    "results.csv header not run.json's columns": (_mismatched_header, "results.csv",
                                                  "does not match"),
    "results.csv short row": (_short_row, "results.csv", "line 5 has"),
    "results.csv not text": (lambda d: (d / "results.csv").write_bytes(b"\xff\xfe\x00x\n1\n"), "results.csv",
                             "not UTF-8"),
    "not a directory": (lambda d: (shutil.rmtree(d), d.write_text("x")), "", "not a directory"),
    "no such directory": (shutil.rmtree, "", "no such directory"),
}

#: damages only the report reads (plot and animate do not use the [report] table's numbers)
REPORT_DAMAGES = {
    "report loops a string": (lambda d: _edit_json(d, _set("resolved_experiment", "report", "loops", "x")),
                              "resolved_experiment.report.loops: a string"),
    "report loops empty": (lambda d: _edit_json(d, _set("resolved_experiment", "report", "loops", [])),
                           "resolved_experiment.report.loops: a list of 0 entries"),
    "report transient a string": (lambda d: _edit_json(d, _set("resolved_experiment", "report", "transient", "x")),
                                  "resolved_experiment.report.transient: must be a number"),
    "report without a title": (lambda d: _edit_json(d, lambda m: m["resolved_experiment"]["report"].pop("title")),
                               "resolved_experiment.report.title: missing"),
}


def _one_line_error(code: int, err: str) -> str:
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), (code, err)
    return lines[0]


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("damage", DAMAGES)
def test_a_damaged_run_is_one_line_naming_the_file(good, tmp_path, capsys, damage, command):
    change, file, reason = DAMAGES[damage]
    run_dir = _copy(good, tmp_path)
    change(run_dir)
    line = _one_line_error(*_cli(_command(command, run_dir, tmp_path), capsys)[::2])
    assert f"{run_dir / file if file else run_dir}: " in line and reason in line, line


@pytest.mark.parametrize("damage", REPORT_DAMAGES)
def test_a_damaged_report_table_is_one_line(good, tmp_path, capsys, damage):
    change, reason = REPORT_DAMAGES[damage]
    run_dir = _copy(good, tmp_path)
    change(run_dir)
    line = _one_line_error(*_cli(_command("report", run_dir, tmp_path), capsys)[::2])
    assert f"{run_dir / 'run.json'}: " in line and reason in line, line
    assert not (tmp_path / "out" / "report_figures").exists()  # refused before anything is drawn


def _cut_mid_row(run_dir: Path) -> float:
    """Cut results.csv in the middle of its 51st row; the time of the last whole row."""
    lines = _lines(run_dir / "results.csv")
    (run_dir / "results.csv").write_text("".join(lines[:51]) + lines[51][: len(lines[51]) // 2])
    return float(lines[50].split(",")[0])


@pytest.mark.parametrize("command", COMMANDS)
def test_a_last_row_cut_mid_way_is_left_out_with_a_note(good, tmp_path, capsys, command):
    run_dir = _copy(good, tmp_path)
    last = _cut_mid_row(run_dir)
    code, out, err = _cli(_command(command, run_dir, tmp_path), capsys)
    assert code == 0 and "Traceback" not in err, err
    notes = err.strip().splitlines()
    assert all(line.startswith("note: ") for line in notes), err
    assert f"{run_dir / 'results.csv'}: its last row is cut mid-way" in err
    assert "50 whole rows, fewer than the 101 that run.json (status complete) counts" in err
    if command == "animate":  # the frames end at the last whole row
        assert f"to {last:g} s" in out, out
    if command == "report":
        report = (tmp_path / "out" / "report.md").read_text()
        assert "> **Note:** " in report and "its last row is cut mid-way" in report


def test_a_run_that_did_not_finish_is_reported_with_a_note(good, tmp_path, capsys):
    """A ``running`` run.json that holds its resolved experiment (the report can be drawn): the
    report says the run did not finish, in its section and on stderr."""
    run_dir = _copy(good, tmp_path)

    def unfinished(metadata):
        metadata["status"] = "running"
        for key in ("finished_at", "rows", "last_recorded_time_s", "parts", "violation", "wall_time_s"):
            metadata.pop(key, None)
    _edit_json(run_dir, unfinished)
    lines = _lines(run_dir / "results.csv")
    (run_dir / "results.csv").write_text("".join(lines[:31]))
    code, _out, err = _cli(_command("report", run_dir, tmp_path), capsys)
    assert code == 0, err
    assert f"note: {run_dir / 'run.json'}: the run did not finish: status running, 30 rows" in err
    report = (tmp_path / "out" / "report.md").read_text()
    assert "the run did not finish: status running, 30 rows" in report
    assert "(running)" in report  # the metrics table marks its loops


@pytest.fixture(scope="module")
def killed(tmp_path_factory):
    """A long run SIGKILLed once its results.csv has rows: what a killed run leaves."""
    run_dir = tmp_path_factory.mktemp("killed") / "run"
    process = subprocess.Popen([sys.executable, "-m", "cdrm_cosim.cli", "run", str(EXPERIMENT), "--set",
                                "experiment.duration=1000", "--out", str(run_dir), "--no-figures", "--jobs", "1"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        wait_until(lambda: data_rows(run_dir / "results.csv") >= 5, "5 rows written", alive=lambda: process.poll() is None)
        process.send_signal(signal.SIGKILL)
        assert process.wait(timeout=DEADLINE_S) == -signal.SIGKILL
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        process.stderr.close()
    assert json.loads((run_dir / "run.json").read_text())["status"] == "running"
    return run_dir


def test_a_killed_run_is_plotted_with_a_note(killed, tmp_path, capsys):
    run_dir = _copy(killed, tmp_path)
    rows = data_rows(run_dir / "results.csv")
    code, out, err = _cli(["plot", str(run_dir)], capsys)
    assert code == 0 and "Traceback" not in err, err
    assert f"note: {run_dir / 'run.json'}: the run did not finish: status running, {rows} rows" in err
    assert (run_dir / "smc.png").is_file() and str(run_dir / "smc.png") in out


@pytest.mark.parametrize("command, needed", [("report", "[report] table"), ("animate", "robot plant to draw")])
def test_a_killed_run_without_its_resolved_experiment_is_one_line(killed, tmp_path, capsys, command, needed):
    run_dir = _copy(killed, tmp_path)
    rows = data_rows(run_dir / "results.csv")
    line = _one_line_error(*_cli(_command(command, run_dir, tmp_path), capsys)[::2])
    assert line.startswith(f"error: {run_dir / 'run.json'}: the run did not finish (status running, {rows} rows"), line
    assert "no resolved_experiment" in line and needed in line, line
