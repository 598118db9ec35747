"""The Python API: cdrm_cosim.run returns the run's results, units, metadata and metrics,
the same numbers the command line writes; importing the package stays light."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cdrm_cosim
from cdrm_cosim import cli
from cdrm_cosim.errors import UsageError
from plant_models.datafiles import ConfigError

EXPERIMENT = Path(__file__).resolve().parents[1] / "experiments" / "lcdr_circle.toml"


def test_run_returns_results_units_and_metrics_like_the_command_line(tmp_path):
    run = cdrm_cosim.run(EXPERIMENT, set={"experiment.duration": 0.3, "blocks.disturbance.params.amplitude": [5.0]},
                         fidelity="ideal-cable", out=tmp_path / "api")
    assert run.status == "complete" and run.reason is None
    assert run.metadata["fidelity"] == "ideal-cable"
    assert run.units["smc.position[1]"] == "m" and run.units["time"] == "s"
    assert abs(run.results["time"].iloc[-1] - 0.3) < 1e-12
    assert run.metadata["resolved_experiment"]["blocks"]["disturbance"]["params"]["amplitude"] == [5.0]
    assert [m["label"] for m in run.metrics] == ["sliding mode, PIID surface", "PID computed torque"]
    assert cli.main(["run", str(EXPERIMENT), "--fidelity", "ideal-cable", "--out", str(tmp_path / "cli"), "--no-figures",
                     "--set", "experiment.duration=0.3", "--set", "blocks.disturbance.params.amplitude=[5.0]"]) == 0
    assert (tmp_path / "cli" / "results.csv").read_bytes() == (tmp_path / "api" / "results.csv").read_bytes()
    assert np.isfinite(run.results.to_numpy()).all()


def test_importing_the_package_does_not_load_the_toolchain():
    code = "import sys, cdrm_cosim; print(sorted(m for m in sys.modules if m.startswith(('cdrm_cosim', 'pandas', 'numba'))))"
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert loaded.strip() == "['cdrm_cosim']"


def test_the_api_functions_stay_functions_once_every_subpackage_is_loaded():
    """``cdrm_cosim.run``, ``sweep`` and ``workspace`` are the API's functions even after the
    toolchain's packages are imported (a subpackage of the same name would take the name)."""
    code = ("import importlib, pkgutil, cdrm_cosim\n"
            "for module in pkgutil.iter_modules(cdrm_cosim.__path__, 'cdrm_cosim.'):\n"
            "    importlib.import_module(module.name)\n"
            "print([callable(getattr(cdrm_cosim, name)) for name in ('run', 'sweep', 'workspace')])")
    shown = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert shown.strip() == "[True, True, True]"


SWEEP = Path(__file__).resolve().parents[1] / "sweeps" / "kntu_geometry.toml"
BOX = {"x_G": (-0.1, 0.1, 3), "y_G": (-0.1, 0.1, 3)}
# (the API call, the argument its error names, the command line of the same mistake, its flag)
API_MISTAKES = [
    (lambda out: cdrm_cosim.run(EXPERIMENT, fidelity="nope", out=out), "fidelity",
     ["run", str(EXPERIMENT), "--fidelity", "nope"], "--fidelity"),
    (lambda out: cdrm_cosim.run(EXPERIMENT, jobs=0, out=out), "jobs", ["run", str(EXPERIMENT), "--jobs", "0"], "--jobs"),
    (lambda out: cdrm_cosim.sweep(SWEEP, workers=0, out=out), "workers", ["sweep", str(SWEEP), "--workers", "0"],
     "--workers"),
    (lambda out: cdrm_cosim.sweep(SWEEP, max_members=1, out=out), "max_members",
     ["sweep", str(SWEEP), "--max-members", "1"], "--max-members"),
    (lambda out: cdrm_cosim.workspace("kntu", criterion="foo", ranges=BOX), "criterion",
     ["workspace", "kntu", "--criterion", "foo", "--range", "x_G=-0.1:0.1:3"], "--criterion"),
    (lambda out: cdrm_cosim.workspace("kntu", ranges={"x_G": (0.1, -0.1, 3)}), "ranges",
     ["workspace", "kntu", "--range", "x_G=0.1:-0.1:3"], "--range"),
    (lambda out: cdrm_cosim.workspace("kntu", ranges={"zz": (0.1, 0.2, 3)}), "ranges/at/orientations",
     ["workspace", "kntu", "--range", "zz=0.1:0.2:3"], "--range/--at/--orientation"),
    (lambda out: cdrm_cosim.workspace("kntu", ranges=BOX, orientations={"phi_G": []}), "orientations",
     ["workspace", "kntu", "--range", "x_G=-0.1:0.1:3", "--orientation", "phi_G="], "--orientation"),
    (lambda out: cdrm_cosim.workspace("kntu", ranges=BOX, force=-1.0), "force",
     ["workspace", "kntu", "--range", "x_G=-0.1:0.1:3", "--force", "-1"], "--force"),
    (lambda out: cdrm_cosim.workspace("kntu", ranges=BOX, workers=2, scheduler="tcp://nowhere:1"), "workers/scheduler",
     ["workspace", "kntu", "--range", "x_G=-0.1:0.1:3", "--workers", "2", "--scheduler", "tcp://nowhere:1"],
     "--workers/--scheduler"),
]


@pytest.mark.parametrize("call, argument, command_line, flag", API_MISTAKES, ids=[m[1] for m in API_MISTAKES])
def test_an_api_mistake_names_the_argument_and_the_command_line_its_flag(tmp_path, capsys, call, argument,
                                                                          command_line, flag):
    with pytest.raises((UsageError, ConfigError)) as raised:
        call(tmp_path / "api")
    message = str(raised.value)
    assert "--" not in message and (message.startswith(f"{argument}: ") or f": {argument}: " in message), message
    assert cli.main([*command_line, "--out", str(tmp_path / "cli")]) == 2
    shown = capsys.readouterr().err
    assert shown.count("\n") == 1 and (shown.startswith(f"error: {flag}: ") or f": {flag}: " in shown), shown
