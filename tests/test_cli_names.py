"""A shipped experiment found by its name, and a report over a folder of runs."""

import json
from pathlib import Path

import pandas as pd
import pytest

from cdrm_cosim import cli

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
SHORT = ["--no-figures", "--set", "experiment.duration=0.02"]


NAMES = ("kntu_generic_pd", "cdpr_spatial8_pd")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A folder of two runs, each given by its file's path."""
    folder = tmp_path_factory.mktemp("names") / "runs"
    assert cli.main(["run", *(str(EXPERIMENTS / f"{name}.toml") for name in NAMES), *SHORT, "--out", str(folder)]) == 0
    return folder


def test_run_by_name_is_the_shipped_file(runs, tmp_path, monkeypatch):
    """``run kntu_generic_pd`` from a folder without that file runs experiments/kntu_generic_pd.toml."""
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", NAMES[0], *SHORT, "--out", str(tmp_path / "by_name")]) == 0
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "by_name" / "results.csv"),
                                  pd.read_csv(runs / NAMES[0] / "results.csv"))
    recorded = json.loads((tmp_path / "by_name" / "run.json").read_text())
    assert Path(recorded["experiment_file"]).resolve() == (EXPERIMENTS / f"{NAMES[0]}.toml").resolve()


def test_an_unknown_name_is_one_line_naming_the_list(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "no_such_experiment", *SHORT, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no shipped experiment" in err and "cdrm-cosim list experiments" in err
    assert not (tmp_path / "x").exists()


def test_report_over_a_folder_reports_every_run_in_it(runs, tmp_path):
    (runs / "notes").mkdir(exist_ok=True)  # a folder that is no run is passed over
    assert cli.main(["report", str(runs), "--out", str(tmp_path / "folder.md")]) == 0
    metrics = json.loads((tmp_path / "folder_metrics.json").read_text())
    assert sorted({m["run"] for m in metrics}) == sorted(NAMES)


def test_a_number_for_a_list_is_answered_with_the_form_to_write(tmp_path, capsys):
    """``--set ...K_p=150`` for a list parameter: one line with the form that works, which runs."""
    args = ["run", NAMES[1], *SHORT, "--out", str(tmp_path / "gains")]
    assert cli.main([*args, "--set", "blocks.controller.params.K_p=150"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "blocks.controller.params.K_p" in err and "write [150]" in err
    assert cli.main([*args, "--set", "blocks.controller.params.K_p=[150]"]) == 0
