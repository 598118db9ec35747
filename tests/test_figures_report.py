"""Figures and report of the flagship comparison (shortened to 2 s): bounded legends, a unit on
every axis, the θ̂ marker only on loops with θ̂, the inverse-dynamics figure, no figure folder
left by a failed report, and θ̂'s two convergence times as the report states them."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import cdrm_cosim.reporting.figures as F
import cdrm_cosim.reporting.report as R
from cdrm_cosim.errors import UsageError
from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.running.runner import run_experiment

ROOT = Path(__file__).resolve().parent.parent
EXPERIMENTS = ROOT / "experiments"
#: a legend may name every line of a panel plus a few levels and markers
LEGEND_BOUND = 20
#: units the CDRM θ̂ figure derives from the regressor's parameter kinds
THETA_UNITS = {"kg", "kg.m", "kg.m2", "N.m.s/rad"}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("flagship") / "cdrm8_adaptive_vs_pid"
    experiment = load_experiment(EXPERIMENTS / "cdrm8_adaptive_vs_pid.toml", ["experiment.duration=2.0"])
    assert run_experiment(experiment, out, show_progress=False).status == "complete"
    return out


class _Drawn:
    """Every figure saved through cdrm_cosim.reporting.figures.save: its file name and, per axes, the
    labels, legend entries and line labels."""

    def __init__(self):
        self.figures: dict[str, dict] = {}

    def record(self, fig, path: Path) -> None:
        axes = []
        for ax in fig.axes:
            if not ax.get_visible():
                continue
            legend = ax.get_legend()
            axes.append({
                "title": ax.get_title(), "xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel(),
                "legend": [t.get_text() for t in legend.get_texts()] if legend else [],
                "lines": [line.get_label() for line in ax.get_lines()],
            })
        figure_legends = [[t.get_text() for t in legend.get_texts()] for legend in fig.legends]
        self.figures[Path(path).name] = {"axes": axes, "figure_legends": figure_legends}


@pytest.fixture()
def drawn(monkeypatch):
    record = _Drawn()
    original = F.save

    def save(fig, path):
        record.record(fig, path)
        original(fig, path)

    monkeypatch.setattr(F, "save", save)
    return record


def _report(run_dir: Path, out: Path) -> Path:
    return R.write_report([run_dir], out)


def test_legends_are_bounded(run_dir, drawn, tmp_path):
    F.plot_run(run_dir)
    _report(run_dir, tmp_path / "r.md")
    assert "adaptive_controller.png" in drawn.figures and "cdrm8_adaptive_vs_pid_tension.png" in drawn.figures
    for name, figure in drawn.figures.items():
        for ax in figure["axes"]:
            assert len(ax["legend"]) <= LEGEND_BOUND, (name, ax["ylabel"], len(ax["legend"]))
        for legend in figure["figure_legends"]:
            assert len(legend) <= LEGEND_BOUND, name
    # the θ̂ panels name bodies, not 88 entries; cables are named as the model names them
    theta = drawn.figures["adaptive_controller.png"]["axes"]
    assert any("link4" in ax["legend"] and "u1_cross" in ax["legend"] for ax in theta)
    tension = drawn.figures["cdrm8_adaptive_vs_pid_tension.png"]["axes"]
    assert {f"cable{k}_{j}" for k in range(1, 5) for j in range(1, 4)} <= set(tension[-1]["legend"])


def _unit(label: str) -> str | None:
    match = re.search(r"\[([^\[\]]+)\]$", label.strip())
    return match.group(1) if match else None


def test_every_axis_label_has_a_unit_from_run_json(run_dir, drawn, tmp_path):
    F.plot_run(run_dir)
    _report(run_dir, tmp_path / "r.md")
    metadata = json.loads((run_dir / "run.json").read_text())
    known = {F.pretty_unit(u) for u in {u for u in metadata["units"].values() if u} | THETA_UNITS}  # N·m, kg·m²
    for name, figure in drawn.figures.items():
        for ax in figure["axes"]:
            for label in (ax["xlabel"], ax["ylabel"]):
                if label and not label.startswith("infeasible_count"):  # a count: no unit ("[–]")
                    assert _unit(label) in known, (name, label)
    # the reference (a generic block recording no unit) gets its coordinates' rad, the joints
    # their model names instead of e1..e8
    reference = drawn.figures["reference.png"]["axes"][0]
    assert _unit(reference["ylabel"]) == "rad" and "u1_pitch" in reference["legend"]
    errors = drawn.figures["cdrm8_adaptive_vs_pid_joint_errors.png"]["axes"]
    assert [ax["ylabel"] for ax in errors][:2] == ["e u1_pitch [rad]", "e u1_yaw [rad]"]
    for ax, column in zip(drawn.figures["adaptive.png"]["axes"], ("adaptive.q[1]", "adaptive.cable_tension[1]")):
        assert _unit(ax["ylabel"]) == F.pretty_unit(metadata["units"][column])


def test_theta_marker_only_on_loops_with_theta(run_dir, drawn, tmp_path):
    _report(run_dir, tmp_path / "r.md")
    for kind in ("tension", "motor_torque"):
        axes = {ax["title"]: ax for ax in drawn.figures[f"cdrm8_adaptive_vs_pid_{kind}.png"]["axes"]}
        assert any(label.startswith("θ̂ converged") for label in axes["adaptive"]["lines"]), kind
        assert not any("converged" in label for label in axes["PID"]["lines"]), kind
    torque = {ax["title"]: ax for ax in drawn.figures["cdrm8_adaptive_vs_pid_motor_torque.png"]["axes"]}
    assert any(label.startswith("±τ_m,max = 2 N·m") for label in torque["PID"]["lines"])  # cdrm8's drive limit
    assert any(label.startswith("t_min = 20 N") for label in axes_of(drawn, "tension")["PID"]["lines"])


def axes_of(drawn, kind):
    return {ax["title"]: ax for ax in drawn.figures[f"cdrm8_adaptive_vs_pid_{kind}.png"]["axes"]}


def test_inverse_dynamics_writes_its_figure(tmp_path):
    done = subprocess.run([sys.executable, "-c", "from cdrm_cosim.cli import main; raise SystemExit(main())",
                           "inverse-dynamics", "--robot", "cdrm8", "--duration", "1", "--rate", "100",
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    figure = tmp_path / "tensions.png"
    assert figure.is_file() and figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "tensions.csv").is_file()


def test_a_failed_report_leaves_no_figure_folder(run_dir, tmp_path, monkeypatch):
    # a bad signal in the [report] table: refused before anything is written
    broken = tmp_path / "broken"
    shutil.copytree(run_dir, broken)
    metadata = json.loads((broken / "run.json").read_text())
    metadata["resolved_experiment"]["report"]["loops"][1]["tension"] = "pid.no_such_signal"
    (broken / "run.json").write_text(json.dumps(metadata))
    with pytest.raises(UsageError):
        R.write_report([broken], tmp_path / "a.md")
    assert not (tmp_path / "a_figures").exists() and not (tmp_path / "a.md").exists()

    # a failure while drawing: the figures drawn so far and the folder go again
    def fail(*args, **kwargs):
        raise RuntimeError("drawing failed")

    monkeypatch.setattr(R, "_figure_theta", fail)
    with pytest.raises(RuntimeError):
        R.write_report([run_dir], tmp_path / "b.md")
    assert not (tmp_path / "b_figures").exists() and not (tmp_path / "b.md").exists()


def _settled(time: np.ndarray, outside: np.ndarray) -> float:
    """The first time from which on no row is outside (computed here, apart from the report)."""
    last = -1
    for i, flag in enumerate(outside):
        if flag:
            last = i
    return float(time[0]) if last < 0 else float(time[min(last + 1, len(time) - 1)])


def test_the_two_convergence_times_match_the_report(run_dir, tmp_path):
    out = _report(run_dir, tmp_path / "r.md")
    table = pd.read_csv(run_dir / "results.csv")
    theta = table[[c for c in table.columns if c.startswith("adaptive_controller.theta_hat[")]].to_numpy()
    time = table["time"].to_numpy()
    final = theta[-1]
    band = 0.02
    norm = _settled(time, [np.sqrt(((row - final) ** 2).sum()) > band * np.sqrt((final**2).sum()) for row in theta])
    every = _settled(time, [any(abs(a - b) > band * abs(b) for a, b in zip(row, final)) for row in theta])
    assert every >= norm
    metrics = {m["label"]: m for m in json.loads((tmp_path / "r_metrics.json").read_text())}
    assert metrics["adaptive"]["theta_converged_norm_at"] == pytest.approx(norm)
    assert metrics["adaptive"]["theta_converged_every_at"] == pytest.approx(every)
    assert metrics["adaptive"]["converged_at"] == pytest.approx(norm)  # the tension metrics use the norm
    assert metrics["PID"]["theta_converged_norm_at"] is None and metrics["PID"]["converged_at"] is None
    assert metrics["PID"]["tension_from"] == 0.0  # no θ̂ of its own: its tensions count from the start
    text = out.read_text()
    header = next(line for line in text.splitlines() if line.startswith("| run | loop |"))
    cells = [c.strip() for c in header.strip("|").split("|")]
    row = next(line for line in text.splitlines() if line.startswith("| cdrm8_adaptive_vs_pid | adaptive |"))
    values = dict(zip(cells, (c.strip() for c in row.strip("|").split("|"))))
    assert values["θ̂ converged (norm) [s]"] == f"{norm:.2f}"
    assert values["θ̂ converged (every estimate) [s]"] == f"{every:.2f}"
    assert values["tension metrics from [s]"] == f"{norm:.2f}"
    pid = next(line for line in text.splitlines() if line.startswith("| cdrm8_adaptive_vs_pid | PID |"))
    assert dict(zip(cells, (c.strip() for c in pid.strip("|").split("|"))))["θ̂ converged (norm) [s]"] == "–"


def _report_files(out: Path) -> dict[str, bytes]:
    files = {out.name: out.read_bytes(), out.stem + "_metrics.json": (out.parent / (out.stem + "_metrics.json")).read_bytes()}
    files.update({p.name: p.read_bytes() for p in (out.parent / (out.stem + "_figures")).iterdir()})
    return files


def test_a_parallel_report_writes_what_a_serial_one_writes(run_dir, tmp_path):
    other = tmp_path / "runs" / "second"  # another run: the PID loop's first joint 0.01 rad off
    shutil.copytree(run_dir, other)
    table = pd.read_csv(other / "results.csv")
    table["pid.q[1]"] += 0.01
    table.to_csv(other / "results.csv", index=False)
    runs = [run_dir, other]
    serial = _report_files(R.write_report(runs, tmp_path / "serial" / "r.md"))
    parallel = _report_files(R.write_report(runs, tmp_path / "parallel" / "r.md", parallel=True))
    assert serial.keys() == parallel.keys()
    assert {name for name in serial if name.startswith("second_")} >= {"second_theta.png", "second_pose_strip.png"}
    assert serial == parallel  # the same bytes


def test_a_parallel_report_that_fails_while_drawing_leaves_no_figures(run_dir, tmp_path, monkeypatch):
    other = tmp_path / "runs" / "second"
    shutil.copytree(run_dir, other)

    def fail(run, *args, **kwargs):
        if run.path == other:
            raise ValueError("drawing failed")
        return original(run, *args, **kwargs)

    original = R._figure_theta
    monkeypatch.setattr(R, "_figure_theta", fail)
    with pytest.raises(RuntimeError, match="report figures of second: ValueError: drawing failed"):
        R.write_report([run_dir, other], tmp_path / "b.md", parallel=True)
    assert not (tmp_path / "b_figures").exists() and not (tmp_path / "b.md").exists()


def test_a_new_report_removes_what_a_killed_drawing_left(run_dir, tmp_path):
    """A report written again removes its earlier figures of the run, the ``.png.tmp`` of a
    figure whose drawing was killed while writing among them (one this run does not draw
    again: the platform path is the LCDR's), other files stay."""
    figure_dir = tmp_path / "r_figures"
    figure_dir.mkdir()
    left = figure_dir / f"{run_dir.name}_path.png.tmp"
    left.write_bytes(b"\x89PNG")
    (figure_dir / "mine.png").write_bytes(b"not the report's")
    R.write_report([run_dir], tmp_path / "r.md")
    assert not left.exists() and (figure_dir / "mine.png").read_bytes() == b"not the report's"
    assert (figure_dir / f"{run_dir.name}_tension.png").is_file()
