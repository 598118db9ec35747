"""Figures drawn beside the stepping: the forked jobs of :mod:`cdrm_cosim.running.background` give the
same outcomes as jobs run in place, and ``cdrm-cosim run`` writes the same PNGs either way and
reports a figure that fails the same way (one line, the exit code, the other runs and the
report still done)."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

import cdrm_cosim.commands.run as run_command
from cdrm_cosim import cli
from cdrm_cosim.running.background import Background, Outcome
from cdrm_cosim.errors import UsageError

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def _square(x):
    return x * x, os.getpid()


def _refuse(name):
    raise UsageError(f"{name}: refused")


def _break(_):
    raise ValueError("no such panel\nsecond line")


def _die(_):
    os.kill(os.getpid(), signal.SIGKILL)


def _jobs(fork: bool, limit: int = 2) -> list[Outcome]:
    with Background(limit=limit, fork=fork) as jobs:
        jobs.submit("a", _square, 3)
        jobs.submit("b", _refuse, "b.png")
        jobs.submit("c", _break, None)
        jobs.submit("d", _square, 4)
        return jobs.wait()


@pytest.mark.parametrize("limit", [1, 2])
def test_forked_jobs_give_what_jobs_in_place_give(limit):
    forked, here = _jobs(True, limit), _jobs(False)
    assert [o.label for o in forked] == ["a", "b", "c", "d"]  # submission order
    assert [o.value[0] if o.value else None for o in forked] == [9, None, None, 16]
    assert {o.value[1] for o in forked if o.value}.isdisjoint({os.getpid()})  # really elsewhere
    assert {o.value[1] for o in here if o.value} == {os.getpid()}
    for a, b in zip(forked, here):
        assert (a.label, a.error, a.usage, a.exit_code) == (b.label, b.error, b.usage, b.exit_code)
    assert forked[1].error == "b.png: refused" and forked[1].exit_code == 2
    assert forked[2].error == "ValueError: no such panel" and forked[2].exit_code == 1  # one line
    assert forked[0].exit_code == 0


def test_children_run_at_the_niceness_asked():
    with Background() as jobs:
        jobs.submit("niceness", os.nice, 0, nice=5)
        jobs.submit("as the caller", os.nice, 0)
        nicer, same = jobs.wait()
    assert (nicer.value, same.value) == (os.nice(0) + 5, os.nice(0))


def test_a_drawing_process_that_dies_is_an_error():
    with Background() as jobs:
        jobs.submit("gone", _die, None)
        (outcome,) = jobs.wait()
    assert outcome.exit_code == 1 and "killed by signal 9" in outcome.error


def _killed_while_writing(path: Path) -> None:
    """Save a figure whose PNG encoder writes the first bytes, then the process is killed."""
    from PIL import Image

    from cdrm_cosim.reporting import figures

    def partly(_image, file, _filename):
        file.write(b"\x89PNG\r\n\x1a\n")
        file.flush()
        os.kill(os.getpid(), signal.SIGKILL)

    Image.SAVE["PNG"] = partly  # in this forked process only
    fig = figures.new_figure(2.0, 1.0)
    fig.add_subplot().plot([0.0, 1.0], [0.0, 1.0])
    figures.save(fig, path)


def test_a_drawing_process_killed_while_writing_a_png_leaves_no_png(tmp_path):
    with Background() as jobs:  # Ctrl-C ends the drawing processes the same way (SIG_DFL)
        jobs.submit("plant", _killed_while_writing, tmp_path / "plant.png")
        (outcome,) = jobs.wait()
    assert "killed by signal 9" in outcome.error
    assert list(tmp_path.iterdir()) == []  # neither a partial plant.png nor a temporary file


def test_leaving_early_ends_the_children_still_drawing():
    with pytest.raises(KeyboardInterrupt):
        with Background() as jobs:
            jobs.submit("slow", signal.pause)
            jobs.submit("done", _square, 2)
            pids = [child.pid for child in jobs._pending]
            jobs._collect(jobs._pending[1])  # one already reaped: its pid is not signalled again
            raise KeyboardInterrupt
    for pid in pids:
        with pytest.raises(ChildProcessError):  # reaped: no child of ours left
            os.waitpid(pid, os.WNOHANG)


def _copy(tmp_path: Path, name: str) -> Path:
    text = (EXPERIMENTS / "pid_mass_spring.toml").read_text().replace('name = "pid_mass_spring"', f'name = "{name}"')
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def _run_two(tmp_path: Path, out: Path, capsys) -> tuple[int, str]:
    experiments = [_copy(tmp_path, "first"), _copy(tmp_path, "second")]
    code = cli.main(["run", *map(str, experiments), "--out", str(out), "--set", "experiment.duration=0.2"])
    return code, capsys.readouterr().err


def _pngs(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*.png"))}


def test_figures_drawn_in_the_background_are_those_drawn_in_place(tmp_path, capsys, monkeypatch):
    code, _ = _run_two(tmp_path, tmp_path / "forked", capsys)
    assert code == 0
    monkeypatch.delattr(os, "fork")  # no fork: every job in the command's own process
    code, _ = _run_two(tmp_path, tmp_path / "here", capsys)
    assert code == 0
    forked, here = _pngs(tmp_path / "forked"), _pngs(tmp_path / "here")
    assert set(forked) == {f"{run}/{block}.png" for run in ("first", "second")
                           for block in ("reference", "controller", "plant")}
    assert forked == here  # the same bytes
    for run in ("first", "second"):
        assert ((tmp_path / "forked" / run / "results.csv").read_bytes()
                == (tmp_path / "here" / run / "results.csv").read_bytes())


@pytest.mark.parametrize("fork", [True, False])
@pytest.mark.parametrize("error, code", [(ValueError("no panel"), 1), (UsageError("x.png: outside the run"), 2)])
def test_a_figure_error_is_one_line_and_the_runs_go_on(tmp_path, capsys, monkeypatch, fork, error, code):
    def plot_run(out_dir):
        if Path(out_dir).name == "first":
            raise error
        return original(out_dir)

    original = run_command.plot_run
    monkeypatch.setattr(run_command, "plot_run", plot_run)
    if not fork:
        monkeypatch.delattr(os, "fork")
    out = tmp_path / "runs"
    exit_code, err = _run_two(tmp_path, out, capsys)
    assert exit_code == code
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    what = "ValueError: no panel" if code == 1 else "x.png: outside the run"
    assert lines == [f"error: figures of {out / 'first'}: {what}"]
    assert not list((out / "first").glob("*.png"))
    assert {p.name for p in (out / "second").glob("*.png")} == {"reference.png", "controller.png", "plant.png"}
    assert (out / "second" / "results.csv").is_file() and (out / "second" / "run.json").is_file()
