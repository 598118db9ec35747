"""The command line as a user runs it: files written, one-line errors, exit codes."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cdrm_cosim.families.cdrm import model as cdrm

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def _cli(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "cdrm_cosim.cli", *args], capture_output=True, text=True, **kwargs)


def test_version_and_help():
    assert _cli("--version").stdout.startswith("cdrm-cosim ")
    done = _cli("--help")
    assert done.returncode == 0 and "inverse-dynamics" in done.stdout and "bench" in done.stdout


def test_inverse_dynamics_writes_tensions_csv(tmp_path):
    done = _cli("inverse-dynamics", "--robot", "cdrm8", "--duration", "2", "--rate", "100", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    table = pd.read_csv(tmp_path / "tensions.csv")
    robot = cdrm.load_robot("cdrm8")
    forces = [f"generalised_force[{k}]" for k in range(1, robot.n_dof + 1)]
    tensions = [f"cable_tension[{k}]" for k in range(1, robot.n_cables + 1)]
    assert list(table.columns) == ["time", *forces, *tensions]
    assert len(table) == 201
    np.testing.assert_allclose(table["time"].to_numpy(), np.arange(201) / 100.0)
    # the written tensions reproduce the written joint torques through the wrench route
    trajectory = robot.reference_trajectory(2.0)
    for i in (0, 57, 133, 200):
        q, qd, _ = trajectory.evaluate(table["time"][i])
        torque = robot.cable_torques(q, table[tensions].to_numpy()[i], robot.cable_velocities(q, qd))
        np.testing.assert_allclose(torque, table[forces].to_numpy()[i], rtol=1e-9, atol=1e-12)
    assert table[tensions].to_numpy().min() >= robot.t_min - 1e-9
    metadata = json.loads((tmp_path / "tensions.json").read_text())
    assert metadata["units"]["cable_tension[1]"] == "N" and metadata["units"]["generalised_force[1]"] == "N.m"
    # the elements named as run.json names a signal's: the robot's coordinates and cables
    assert metadata["signals"] == [{"port": "generalised_force", "columns": forces, "elements": robot.dof_names},
                                   {"port": "cable_tension", "columns": tensions, "elements": robot.cable_names}]
    assert metadata["infeasible_samples"] == 0 and metadata["status"] == "complete"


def test_inverse_dynamics_is_reproducible(tmp_path):
    for name in ("a", "b"):
        assert _cli("inverse-dynamics", "--robot", "cdrm8", "--duration", "1", "--rate", "50", "--out", str(tmp_path / name)).returncode == 0
    assert (tmp_path / "a" / "tensions.csv").read_bytes() == (tmp_path / "b" / "tensions.csv").read_bytes()


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["inverse-dynamics", "--robot", "cdrm8", "--rate", "0"], "--rate: must be > 0"),
        (["inverse-dynamics", "--robot", "cdrm8", "--duration", "abc"], "not a number"),
        (["inverse-dynamics", "--robot", "cdrm9"], "no such robot file or shipped robot"),
        (["inverse-dynamics", "--robot", "cdrm8", "--payload", "-1"], "--payload: must be >= 0 kg"),
        (["inverse-dynamics", "--robot", "cdrm8", "--method", "greedy"],
         "--method: 'greedy' is not a method of cdrm8 (choose from recursive, qp, lp)"),
        (["inverse-dynamics"], "the following arguments are required: --robot"),
        (["bench", "nothing"], "invalid choice: 'nothing'"),
        (["no-such-command"], "invalid choice"),
    ],
)
def test_bad_flags_are_one_line_errors(args, fragment):
    done = _cli(*args)
    assert done.returncode == 2
    assert fragment in done.stderr
    assert done.stderr.strip().count("\n") == 0 and "Traceback" not in done.stderr


def test_list_names_robots_plants_blocks_and_experiments():
    done = _cli("list")
    assert done.returncode == 0
    for item in ("cdrm8", "examples/mass_spring_damper", "cdrm_adaptive", "pid", "experiments/cdrm8_payload.toml"):
        assert item in done.stdout


def test_plot_and_report_refuse_a_directory_that_is_not_a_run(tmp_path):
    for args in (["plot", str(tmp_path)], ["report", str(tmp_path), "--out", str(tmp_path / "r.md")]):
        done = _cli(*args)
        assert done.returncode == 2
        assert "not a run directory" in done.stderr and done.stderr.strip().count("\n") == 0


def test_plot_redraws_the_figures_of_a_run(tmp_path):
    run = tmp_path / "run"
    assert _cli("run", str(EXPERIMENTS / "pid_mass_spring.toml"), "--out", str(run), "--no-figures",
                "--set", "experiment.duration=0.2").returncode == 0
    done = _cli("plot", str(run))
    assert done.returncode == 0
    assert {p.name for p in run.glob("*.png")} == {"reference.png", "controller.png", "plant.png"}


@pytest.mark.parametrize("args", [["inverse-dynamics", "--calls", "20", "--robots", "cdrm8"],
                                  ["orchestrator", "--seconds", "0.05", "--repeat", "1"],
                                  ["fmus", "--help"],
                                  ["command", "--set", "experiment.duration=0.3", "--modes", "forked", "--no-warm-up"]])
def test_benchmarks_run(args):
    done = _cli("bench", *args)
    assert done.returncode == 0, done.stderr


def test_bad_fidelity_is_one_line_exit_2_through_the_interpreter(tmp_path):
    """As tests/test_cdrm_plants.py::test_cli_bad_fidelity_is_one_line_exit_2, but through
    ``sys.executable -m cdrm_cosim.cli`` (no ``cdrm-cosim`` on PATH needed; the package has no
    ``__main__``, so ``python -m cdrm_cosim`` does not run) and in process through ``main``."""
    from cdrm_cosim.cli import main

    args = ("export-fmus", "--robot", "cdrm8", "--fidelity", "rigid", "--out", str(tmp_path))
    done = _cli(*args, timeout=120)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and "unknown fidelity 'rigid'" in done.stderr
    assert main(list(args)) == 2
    assert not list(tmp_path.iterdir())


def test_help_and_version_import_no_command_module():
    """`cdrm-cosim --help` lists every command from the modules' source without importing them
    (nor numpy, numba behind them): start-up stays fast. A command's own --help imports it."""
    import subprocess
    import sys

    code = ("import contextlib, io, sys\nfrom cdrm_cosim import cli\n"
            "with contextlib.redirect_stdout(io.StringIO()) as out:\n    assert cli.main(sys.argv[1:]) == 0\n"
            "loaded = sorted(m for m in sys.modules if m.startswith(('numpy', 'numba', 'cdrm_cosim.commands.')))\n"
            "print(loaded, 'validate' in out.getvalue())")
    for args, expected in ((["--help"], "[] True"), (["--version"], "[] False")):
        shown = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, check=True).stdout
        assert shown.strip() == expected, (args, shown)
    shown = subprocess.run([sys.executable, "-c", code, "validate", "--help"], capture_output=True, text=True).stdout
    assert "cdrm_cosim.commands.validate" in shown
