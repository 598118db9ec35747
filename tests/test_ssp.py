"""SSP 1.0 export and import (docs/ssp.md), checked against independent routes: FMPy's SSD reader
(which validates against the SSP 1.0 schemas) and SSP simulation, libcosim's SSP loader, a
re-read of the files, and SSP packages from OMSimulator's public test suite.

Step semantics compared: our Jacobi coupling reads, at each tick t, the outputs published at t
and steps every FMU from t to t + h; libcosim's fixed-step algorithm does the same, so its
values after step k equal our row k. FMPy's ``simulate_ssp`` steps every component with the
inputs left by the previous step's transfer (all connectors start at 0.0, not at the FMUs'
initial outputs) and records the values after the step under the step's start time, so its
row k equals our row k + 1 when every connected output starts at 0 (the velocity coupling of
the two-plant system below; FMPy also drives every unconnected input with 0.0 and does not
apply parameter bindings itself: it gets the same values through ``parameter_set``).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import re
import subprocess
import sys
import types
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd, read_ssv

import cdrm_cosim
from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.ssp.export import export_ssp
from cdrm_cosim.ssp.ssd import NS, read_ssd as our_read_ssd
from plant_models.datafiles import ConfigError
from plant_models.fmugen import build_fmu
from test_foreign_fmus import typed_plant

REPO = Path(__file__).resolve().parents[1]
OMSIMULATOR = Path(os.environ.get("OMSIMULATOR_MIRROR", "/work/.mirror/OpenModelica+OMSimulator/repo"))

#: two generated mass-spring-damper plants, each driven by the other's velocity (a 1 N s/m
#: damper coupling): an all-FMU system whose connected outputs start at 0 (see the docstring)
TWO_PLANTS = """\
connections = ["a.velocity -> b.force", "b.velocity -> a.force"]

[experiment]
name = "two_plants"
duration = 1.0

[blocks.a]
plant = "examples/mass_spring_damper"
period = 0.001
start = { x0 = 0.1 }

[blocks.b]
plant = "examples/mass_spring_damper"
period = 0.001
start = { k = 50.0, c = 0.5 }
"""


def _cli(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "cdrm_cosim.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=REPO, **kwargs)


def _in_process(*args):
    """``cdrm-cosim ARGS`` through ``cli.main`` in this process (what the command prints and
    returns, with no interpreter start): for the many bad-input cases; ``_cli`` runs one of them
    as a real process."""
    from cdrm_cosim import cli

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main([str(a) for a in args])
    return types.SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


def _one_line_error(done, *fragments):
    assert done.returncode == 2, (done.returncode, done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in done.stderr, done.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def two_plants(tmp_path_factory):
    """The two-plant experiment, its SSP export and our run of the experiment (1 s, 1 ms)."""
    directory = tmp_path_factory.mktemp("two_plants")
    toml = directory / "two_plants.toml"
    toml.write_text(TWO_PLANTS)
    ssp = export_ssp(load_experiment(toml), directory / "two_plants.ssp").path
    ours = cdrm_cosim.run(toml, out=directory / "run_toml", jobs=1).results
    return toml, ssp, ours


def _connections(ssd) -> set[tuple]:
    return {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}


# --------------------------------------------------------------------------- export, read back


def test_export_pid_mass_spring_leaves_the_python_blocks_out_as_open_connectors(tmp_path):
    out = tmp_path / "pid.ssp"
    done = _cli("export-ssp", "experiments/pid_mass_spring.toml", "--out", out)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert [line.split(":")[0] for line in lines[:2]] == ["left out reference", "left out controller"]
    assert lines[2].startswith(f"wrote {out}: 1 FMU components (plant), 2 connections")
    ssd = read_ssd(str(out))  # FMPy validates the ssd against the SSP 1.0 schema
    assert [(e.name, e.source) for e in ssd.system.elements] == [("plant", "resources/plant.fmu")]
    assert _connections(ssd) == {("plant", "position", None, "plant_position"),
                                 (None, "controller_command", "plant", "force")}
    assert {(c.name, c.kind) for c in ssd.system.connectors} == {("plant_position", "output"),
                                                                ("controller_command", "input")}
    plant = ssd.system.elements[0]
    kinds = {c.name: c.kind for c in plant.connectors}
    assert kinds["force"] == "input" and kinds["position"] == "output" and kinds["x0"] == "parameter"
    experiment = load_experiment(REPO / "experiments/pid_mass_spring.toml")
    with zipfile.ZipFile(out) as archive:
        assert archive.read("resources/plant.fmu") == experiment.block("plant").path.read_bytes()
        structure = our_read_ssd(archive, out)
    parameters = read_ssv(str(out), "resources/plant.ssv").parameters  # FMPy validates the SSV too
    assert [(p.name, p.type, float(p.value)) for p in parameters] == [("x0", "Real", 0.1)]
    units = {c.name: c.unit for c in structure.components[0].connectors}
    assert units["force"] == "N" and units["position"] == "m" and units["acceleration"] == "m/s2"
    with zipfile.ZipFile(out) as archive:  # each unit declared by its SI base-unit exponents
        root = ET.fromstring(archive.read("SystemStructure.ssd"))
    declared = {unit.get("name"): unit.find(f"{{{NS['ssc']}}}BaseUnit").attrib
                for unit in root.iter(f"{{{NS['ssc']}}}Unit")}
    assert declared["N"] == {"kg": "1", "m": "1", "s": "-2"} and declared["N.s/m"] == {"kg": "1", "s": "-1"}
    assert declared["m/s2"] == {"m": "1", "s": "-2"} and set(declared) == {u for u in units.values() if u}
    assert (structure.stop_time, structure.base_step_s, structure.components[0].step_s) == (2.0, 0.001, 0.001)


def test_export_of_an_all_fmu_experiment_reads_back(two_plants, tmp_path):
    toml, ssp, _ours = two_plants
    assert export_ssp(load_experiment(toml), tmp_path / "again.ssp").path.read_bytes() == ssp.read_bytes()
    ssd = read_ssd(str(ssp))
    assert [e.name for e in ssd.system.elements] == ["a", "b"]
    assert _connections(ssd) == {("a", "velocity", "b", "force"), ("b", "velocity", "a", "force")}
    assert ssd.system.connectors == []
    assert {p.name: float(p.value) for p in read_ssv(str(ssp), "resources/a.ssv").parameters} == {"x0": 0.1}
    assert {p.name: float(p.value) for p in read_ssv(str(ssp), "resources/b.ssv").parameters} == {"k": 50.0, "c": 0.5}
    with zipfile.ZipFile(ssp) as archive:  # FMPy's reader leaves the default experiment out: ours reads it
        structure = our_read_ssd(archive, ssp)
    assert (structure.stop_time, structure.base_step_s) == (1.0, 0.001)
    assert [(c.name, c.step_s, c.parameters) for c in structure.components] == [
        ("a", 0.001, {"x0": 0.1}), ("b", 0.001, {"k": 50.0, "c": 0.5})]


# --------------------------------------------------------------------------- runs compared


def test_our_import_of_the_ssp_reproduces_our_run_bitwise(two_plants, tmp_path):
    _toml, ssp, ours = two_plants
    imported = cdrm_cosim.run(ssp, out=tmp_path / "run_ssp", jobs=1)
    assert imported.status == "complete"
    assert (tmp_path / "run_ssp" / "results.csv").read_bytes() == (ssp.parent / "run_toml" / "results.csv").read_bytes()
    assert imported.units["a.position"] == "m"
    files = json.loads((tmp_path / "run_ssp" / "run.json").read_text())["files"]  # the package is the experiment file
    assert "ssp" not in files and [e["path"] for e in files["experiment"]] == [str(ssp)]


def test_fmpy_simulate_ssp_equals_our_run(two_plants):
    """FMPy's row k (values after the step from k h) against our row k + 1; start values through
    ``parameter_set`` with FMPy's component-path names (it applies no binding itself)."""
    _toml, ssp, ours = two_plants
    parameters = [Parameter(name=f"{c}.{p.name}", type=p.type, value=float(p.value))
                  for c in ("a", "b") for p in read_ssv(str(ssp), f"resources/{c}.ssv").parameters]
    result = simulate_ssp(str(ssp), stop_time=1.0, step_size=1e-3, parameter_set=ParameterSet(parameters=parameters))
    assert len(result) == 1000
    for column, ours_column in (("a.position", "a.position"), ("a.velocity", "a.velocity"),
                                ("b.position", "b.position"), ("b.velocity", "b.velocity"),
                                ("b.force", "a.velocity"), ("a.force", "b.velocity")):
        difference = np.abs(result[column] - ours[ours_column].to_numpy()[1:1001]).max()
        assert difference <= 1e-12, (column, difference)
    assert np.abs(ours["b.position"]).max() > 0.05  # the coupling moves b


def test_fmpy_runs_a_package_with_open_connectors_as_we_import_it(tmp_path):
    """kntu_generic_pd exported: the planar plant FMU alone, its tension inputs open connectors
    of the system (the PD and the allocator left out). FMPy drives the open system inputs with
    0.0, our import leaves the inputs at their start value 0: the platform falls freely in both,
    and FMPy's row k equals our row k + 1 in all 21 output columns."""
    experiment = load_experiment(REPO / "experiments/kntu_generic_pd.toml", ["experiment.duration=0.5"])
    ssp = export_ssp(experiment, tmp_path / "kntu.ssp").path
    ours = cdrm_cosim.run(ssp, out=tmp_path / "run", jobs=1).results
    result = simulate_ssp(str(ssp), stop_time=0.5, step_size=1e-3)
    columns = [c for c in ours.columns if c != "time"]
    assert len(columns) == 21 and set(columns) <= set(result.dtype.names) and len(result) == 500
    for column in columns:
        difference = np.abs(result[column] - ours[column].to_numpy()[1:501]).max()
        assert difference <= 1e-12, (column, difference)
    assert ours["plant.velocity[2]"].iloc[-1] == pytest.approx(-9.81 * 0.5, rel=1e-6)  # free fall


_LIBCOSIM = """
import json, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
log_output_level(CosimLogLevel.ERROR)
execution = CosimExecution.from_ssp_file(sys.argv[1])  # step sizes from the package's OSP annotations
observer = CosimObserver.create_last_value()
execution.add_observer(observer)
slaves = {info.name.decode(): info.index for info in execution.slave_infos()}
columns = json.loads(sys.argv[2])
refs = {}
for name, variable in columns:
    refs[(name, variable)] = next(v.reference for v in execution.slave_variables(slaves[name]) if v.name.decode() == variable)
rows = []
for _ in range(int(sys.argv[3])):
    execution.step(1)
    rows.append([execution.status().current_time] +
                [observer.last_real_values(slaves[n], [refs[(n, v)]])[0] for n, v in columns])
print(json.dumps(rows))
"""


def _libcosim_rows(tmp_path: Path, ssp: Path, columns: list, steps: int) -> np.ndarray:
    """libcosim's run of ``ssp`` for ``steps`` steps (a process of its own): per step the time
    (ns) and the last values of ``columns`` ([component, variable] pairs)."""
    script = tmp_path / "libcosim_ssp.py"
    script.write_text(_LIBCOSIM)
    done = subprocess.run([sys.executable, str(script), str(ssp), json.dumps(columns), str(steps)], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    return np.array(json.loads(done.stdout.strip().splitlines()[-1]))


def test_libcosim_runs_the_exported_ssp_as_we_do(two_plants, tmp_path):
    """libcosim's SSP loader reads the package itself (components, connections, the bound SSV
    files, the osp:StepSizeHint and base step); its values after step k equal our row k."""
    _toml, ssp, ours = two_plants
    columns = [["a", "position"], ["a", "velocity"], ["b", "position"], ["b", "velocity"]]
    rows = _libcosim_rows(tmp_path, ssp, columns, 1000)
    np.testing.assert_array_equal(rows[:, 0], np.arange(1, 1001) * 1_000_000)  # ns
    for i, (name, variable) in enumerate(columns):
        difference = np.abs(rows[:, i + 1] - ours[f"{name}.{variable}"].to_numpy()[1:1001]).max()
        assert difference <= 1e-12, (name, variable, difference)


#: the all-FMU loops of generic blocks and a plant (``--fmu-form``): experiment, its step (s), the
#: steps compared, the [component, variable] pairs compared with libcosim and FMPy
ALL_FMU_LOOPS = {
    "pid_mass_spring": (1e-3, 500, [["plant", "position"], ["controller", "command"]]),
    "cdrm8_pid_joint_torque": (5e-4, 500, [["plant", "q[3]"], ["plant", "q[8]"], ["controller", "command[3]"]]),
    "kntu_pid_wrench": (1e-3, 500, [["plant", "pose[2]"], ["plant", "pose[3]"], ["controller", "command[2]"]]),
}


@pytest.mark.parametrize("name", list(ALL_FMU_LOOPS))
def test_an_all_fmu_pid_loop_round_trips_and_runs_in_libcosim_and_fmpy_one_step_later(name, tmp_path):
    """A loop of generic blocks with their FMU forms (``--fmu-form``) and a plant FMU: every
    component an FMU, the PID marked cdrm:FeedThrough. Our import runs it as the Python blocks
    run, bit for bit. libcosim and FMPy step every FMU on the values of the last transfer, so
    the PID's command at t uses the measurement of t − h: their runs equal ours with the PID
    imported as a plain (not feed-through) FMU block (libcosim's value after step k our row k,
    FMPy's our row k + 1, as the module docstring says), and differ from the loop by that step
    of delay."""
    step, steps, pairs = ALL_FMU_LOOPS[name]
    shipped = REPO / f"experiments/{name}.toml"
    duration = steps * step
    ssp = export_ssp(load_experiment(shipped, [f"experiment.duration={duration}"], None, True), tmp_path / "pid.ssp").path
    assert [c.feedthrough for c in our_read_ssd(zipfile.ZipFile(ssp), ssp).components if c.name == "controller"] == [True]
    python = cdrm_cosim.run(shipped, set={"experiment.duration": duration}, out=tmp_path / "python", jobs=1).results
    imported = cdrm_cosim.run(ssp, out=tmp_path / "imported", jobs=1).results
    assert [c for c in python.columns if c not in imported.columns] == []
    for column in python.columns:
        assert imported[column].to_numpy().tobytes() == python[column].to_numpy().tobytes(), column
    delayed = tmp_path / "delayed.toml"
    delayed.write_text(f'ssp = "{ssp}"\n[blocks.controller]\nfeedthrough = false\n')
    plain = cdrm_cosim.run(delayed, out=tmp_path / "delayed", jobs=1).results
    rows = _libcosim_rows(tmp_path, ssp, pairs, steps)
    fmpy = simulate_ssp(str(ssp), stop_time=duration, step_size=step)
    assert len(fmpy) == steps
    for i, (component, variable) in enumerate(pairs):
        ours = plain[f"{component}.{variable}"].to_numpy()[1:steps + 1]
        assert np.abs(rows[:, i + 1] - ours).max() <= 1e-12, ("libcosim", variable)
        assert np.abs(fmpy[f"{component}.{variable}"] - ours).max() <= 1e-12, ("FMPy", variable)
    first = f"{pairs[0][0]}.{pairs[0][1]}"
    assert np.abs(rows[:, 1] - python[first].to_numpy()[1:steps + 1]).max() > 1e-4  # the step of delay shows


def test_a_split_robot_plant_with_array_ports_runs_in_libcosim_as_we_import_it(tmp_path):
    """The cdrm8 split plant (arm and drive FMUs joined by 12-element array ports: 88 scalar
    connections) exported from the joint PID experiment, its Python blocks left out. Our import
    groups the scalar connections back into ports; libcosim runs the package's FMU-to-FMU
    connections (its parser refuses connections to the system's own connectors, so its copy
    goes without the open connectors, which nothing drives in a run of the package alone)."""
    experiment = load_experiment(REPO / "experiments/cdrm8_pid_joint_torque.toml", ["experiment.duration=0.1"], "split")
    ssp = export_ssp(experiment, tmp_path / "split.ssp").path
    ours = cdrm_cosim.run(ssp, out=tmp_path / "run", jobs=1).results
    with zipfile.ZipFile(ssp) as archive:
        text = archive.read("SystemStructure.ssd").decode()
    kept = [line for line in text.splitlines() if "<ssd:Connection " not in line
            or ("startElement" in line and "endElement" in line)]
    closed = _edited(ssp, tmp_path / "closed.ssp", text, "\n".join(kept))
    columns = [["plant_arm", f"q[{k}]"] for k in range(1, 9)] + [["plant_drive", "motor_angle[12]"]]
    rows = _libcosim_rows(tmp_path, closed, columns, 200)
    for i, (name, variable) in enumerate(columns):
        np.testing.assert_array_equal(rows[:, i + 1], ours[f"{name}.{variable}"].to_numpy()[1:201], err_msg=variable)
    assert np.abs(ours["plant_arm.q[1]"]).max() > 0.01  # the arm moves (it falls: no torque drives it)


def test_a_foreign_fmu_with_typed_variables_exports_and_runs_in_libcosim(tmp_path):
    """A foreign ``fmu = "…"`` block (fmugen's typed test plant: Integer, Boolean and String
    parameters, Integer and Boolean ports) closing a loop with a generated plant: its typed
    connectors and start values reach the package, FMPy reads them back, and libcosim's run
    equals our import and our run of the experiment. (FMPy's ``simulate_ssp`` would drive the
    unconnected input ``bias`` with 0.0 and start the loop from 0.0, not from y(0) = 2: other
    semantics, so not compared here.)"""
    typed = build_fmu(typed_plant(), tmp_path / "typed")
    toml = tmp_path / "typed.toml"
    toml.write_text(f'connections = ["typed.y -> plant.force", "plant.position -> typed.u"]\n\n'
                    '[experiment]\nname = "typed"\nduration = 0.2\n\n'
                    f'[blocks.typed]\nfmu = "{typed}"\nperiod = 0.001\n'
                    'start = { gain = 0.5, count = 3, enabled = true, label = "ssp" }\n\n'
                    '[blocks.plant]\nplant = "examples/mass_spring_damper"\nperiod = 0.001\n')
    ssp = export_ssp(load_experiment(toml), tmp_path / "typed.ssp").path
    kinds = {c.name: c.kind for e in read_ssd(str(ssp)).system.elements if e.name == "typed" for c in e.connectors}
    assert kinds["count"] == "parameter" and kinds["u"] == "input" and kinds["n_out"] == "output"
    with zipfile.ZipFile(ssp) as archive:  # FMPy's connectors keep no type: ours do
        connectors = {c.name: (c.kind, c.type) for c in our_read_ssd(archive, ssp).components[0].connectors}
    assert connectors["count"] == ("parameter", "Integer") and connectors["enabled"] == ("parameter", "Boolean")
    assert connectors["label"] == ("parameter", "String") and connectors["n_out"] == ("output", "Integer")
    assert connectors["b_in"] == ("input", "Boolean") and connectors["y"] == ("output", "Real")
    assert [(p.name, p.type, p.value) for p in read_ssv(str(ssp), "resources/typed.ssv").parameters] == [
        ("gain", "Real", "0.5"), ("count", "Integer", "3"), ("enabled", "Boolean", "true"), ("label", "String", "ssp")]
    ours = cdrm_cosim.run(toml, out=tmp_path / "run_toml", jobs=1).results
    imported = cdrm_cosim.run(ssp, out=tmp_path / "run_ssp", jobs=1).results
    pd.testing.assert_frame_equal(imported, ours)
    assert ours["typed.y"].iloc[0] == 0.5 * 3 * 1 + 0.5  # gain count enabled + bias
    columns = [["typed", "y"], ["typed", "xo"], ["plant", "position"]]
    rows = _libcosim_rows(tmp_path, ssp, columns, 200)
    for i, (name, variable) in enumerate(columns):
        np.testing.assert_array_equal(rows[:, i + 1], ours[f"{name}.{variable}"].to_numpy()[1:201], err_msg=variable)


def test_the_left_out_blocks_attached_again_give_the_original_run(tmp_path):
    """pid_mass_spring exported (its reference and PID left out as open connectors), then an
    experiment file that takes the package (``ssp = …``) and adds the two Python blocks back
    with the original connections: the run is the original run, bitwise."""
    original = REPO / "experiments/pid_mass_spring.toml"
    ssp = export_ssp(load_experiment(original), tmp_path / "pid.ssp").path
    text = original.read_text()
    plant = re.search(r"^\[blocks\.plant\]\n(?:[^\[\n].*\n)*", text, re.MULTILINE)
    attached = tmp_path / "attached.toml"
    attached.write_text(f'ssp = "{ssp}"\n' + text[:plant.start()] + text[plant.end():])
    cdrm_cosim.run(original, out=tmp_path / "original", jobs=1)
    cdrm_cosim.run(attached, out=tmp_path / "attached", jobs=1)
    assert (tmp_path / "attached/results.csv").read_bytes() == (tmp_path / "original/results.csv").read_bytes()


def test_an_experiment_file_gives_an_ssp_its_steps_duration_and_outputs(two_plants, tmp_path):
    _toml, ssp, ours = two_plants
    experiment = tmp_path / "from_ssp.toml"
    experiment.write_text(f'ssp = "{ssp}"\n\n[experiment]\nname = "from_ssp"\nduration = 0.5\n\n'
                          '[blocks.b]\nperiod = 0.001\nstart = { k = 50.0 }\n\n[outputs]\nsignals = ["b.position"]\n')
    run = cdrm_cosim.run(experiment, out=tmp_path / "run", jobs=1)
    assert list(run.results.columns) == ["time", "b.position"] and len(run.results) == 501
    np.testing.assert_array_equal(run.results["b.position"], ours["b.position"][:501])
    files = json.loads((tmp_path / "run" / "run.json").read_text())["files"]  # the package's provenance
    assert files["ssp"] == [{"path": str(ssp), "sha256": hashlib.sha256(ssp.read_bytes()).hexdigest(),
                             "used_by": [str(experiment)]}]


# --------------------------------------------------------------------------- bad input


def _edited(ssp: Path, out: Path, old: str, new: str) -> Path:
    """``ssp`` with every ``old`` replaced by ``new`` in its ssd."""
    with zipfile.ZipFile(ssp) as source, zipfile.ZipFile(out, "w") as target:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "SystemStructure.ssd":
                text = data.decode()
                assert old in text
                data = text.replace(old, new).encode()
            target.writestr(item, data)
    return out


@pytest.mark.parametrize("case", ["missing", "garbled", "broken"])
def test_a_missing_or_garbled_package_is_a_one_line_error(two_plants, tmp_path, case):
    ssp = tmp_path / f"{case}.ssp"
    if case == "garbled":
        ssp.write_bytes(b"PK\x03\x04 not really a zip")
    elif case == "broken":
        _edited(two_plants[1], ssp, "</ssd:System>", "</ssd:Sys>")
    expected = {"missing": ("missing.ssp", "file not found"), "garbled": ("garbled.ssp", "not an SSP package"),
                "broken": ("broken.ssp: SystemStructure.ssd", "not well-formed XML")}[case]
    command = _cli if case == "broken" else _in_process  # (one as a real process)
    _one_line_error(command("run", ssp, "--out", tmp_path / "r"), *expected)


@pytest.mark.parametrize("old, new, fragments", [
    ("<ssd:Connections>", '<ssd:SignalDictionaries><ssd:SignalDictionary name="d" /></ssd:SignalDictionaries>'
                          "<ssd:Connections>",
     ("ssd:System 'two_plants'", "signal dictionaries (ssd:SignalDictionaries) are not supported")),
    ('type="application/x-fmu-sharedlibrary" source="resources/b.fmu"',
     'type="application/x-ssp-definition" source="resources/b.fmu"',
     ("ssd:Component 'b'", "component type 'application/x-ssp-definition' is not supported")),
    ('startConnector="velocity" endElement="b"', 'startConnector="speed" endElement="b"',
     ("ssd:Connection a.speed -> b.force", "element 'a' has no connector 'speed'")),
])
def test_unsupported_or_wrong_elements_are_one_line_errors(two_plants, tmp_path, old, new, fragments):
    bad = _edited(two_plants[1], tmp_path / "bad.ssp", old, new)
    _one_line_error(_in_process("run", bad, "--out", tmp_path / "r"), "bad.ssp: SystemStructure.ssd", *fragments)


def test_a_system_binding_with_prefix_and_inline_mapping_gives_the_same_start_values(two_plants, tmp_path):
    """b's start values moved from its own SSV file to an inline parameter set on the system
    (names with a prefix, a name without it left alone, one renamed and scaled by an inline SSM mapping: 2 × 25 N/m = 50 N/m):
    the package must run exactly as the exported one."""
    _toml, ssp, _ours = two_plants
    ssv = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    ssm = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
    inline = (f'<ssd:ParameterBindings><ssd:ParameterBinding prefix="set.">'
              f'<ssd:ParameterValues><ssv:ParameterSet xmlns:ssv="{ssv}" version="1.0" name="p"><ssv:Parameters>'
              '<ssv:Parameter name="set.b.c"><ssv:Real value="0.5" /></ssv:Parameter>'
              '<ssv:Parameter name="set.half_k"><ssv:Real value="25" /></ssv:Parameter>'
              '<ssv:Parameter name="b.m"><ssv:Real value="7" /></ssv:Parameter>'  # no prefix: not applied
              '</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>'
              f'<ssd:ParameterMapping><ssm:ParameterMapping xmlns:ssm="{ssm}" version="1.0">'
              '<ssm:MappingEntry source="half_k" target="b.k"><ssc:LinearTransformation factor="2" offset="0" />'
              '</ssm:MappingEntry></ssm:ParameterMapping></ssd:ParameterMapping>'
              "</ssd:ParameterBinding></ssd:ParameterBindings><ssd:Elements>")
    moved = _edited(_edited(ssp, tmp_path / "unbound.ssp", '<ssd:ParameterBinding type="application/x-ssp-parameter-set" '
                                                           'source="resources/b.ssv" />', ""),
                    tmp_path / "moved.ssp", "<ssd:Elements>", inline)
    run = cdrm_cosim.run(moved, out=tmp_path / "run", jobs=1)
    assert run.metadata["blocks"]["b"]["start_values"] == {"c": 0.5, "k": 50.0}
    assert (tmp_path / "run" / "results.csv").read_bytes() == (ssp.parent / "run_toml" / "results.csv").read_bytes()


def test_a_package_without_step_sizes_needs_them_from_an_experiment_file(two_plants, tmp_path):
    hinted = _edited(two_plants[1], tmp_path / "hinted.ssp", '<osp:FixedStepAlgorithm baseStepSize="0.001" />', "")
    stepless = _edited(hinted, tmp_path / "stepless.ssp", '<osp:StepSizeHint value="0.001" />', "")
    _one_line_error(_cli("run", stepless, "--out", tmp_path / "r"), "stepless.ssp: SystemStructure.ssd: "
                    "ssd:Component 'a'", "no step size")
    experiment = tmp_path / "steps.toml"
    experiment.write_text('ssp = "stepless.ssp"\n\n[experiment]\nname = "steps"\nduration = 0.01\n\n'
                          "[blocks.a]\nperiod = 0.001\n\n[blocks.b]\nperiod = 0.001\n")
    assert cdrm_cosim.run(experiment, out=tmp_path / "run", jobs=1).status == "complete"


# --------------------------------------------------------------------------- other tools' packages


@pytest.fixture(scope="module")
def omsimulator(tmp_path_factory):
    """A function packing one of OMSimulator's test-suite SSP directories
    (``testsuite/tests/resources/NAME``) from its git mirror into a .ssp; skips without the
    mirror (``fetch github:OpenModelica/OMSimulator``, or OMSIMULATOR_MIRROR=path of a bare clone)."""
    if not (OMSIMULATOR / "HEAD").is_file():
        pytest.skip(f"no OMSimulator git mirror at {OMSIMULATOR} (fetch github:OpenModelica/OMSimulator, or set "
                    "OMSIMULATOR_MIRROR)")
    directory = tmp_path_factory.mktemp("omsimulator")
    git = ["git", f"--git-dir={OMSIMULATOR}"]

    def pack(name: str) -> Path:
        prefix = f"testsuite/tests/resources/{name}/"
        files = subprocess.run(git + ["ls-tree", "-r", "--name-only", "HEAD", prefix], capture_output=True, text=True,
                               check=True).stdout.split()
        out = directory / f"{name}.ssp"
        with zipfile.ZipFile(out, "w") as archive:
            for file in files:
                data = subprocess.run(git + ["show", f"HEAD:{file}"], capture_output=True, check=True).stdout
                # a fixed date: the same package bytes each time (its FMUs are extracted once, by content)
                archive.writestr(zipfile.ZipInfo(file[len(prefix):], date_time=(1980, 1, 1, 0, 0, 0)), data)
        return out

    return pack


def test_the_export_validates_against_omsimulators_copy_of_the_schemas(two_plants, tmp_path):
    """A second copy of the SSP 1.0 schemas (OMSimulator's ``schema/ssp``, besides FMPy's that
    ``read_ssd`` uses) accepts the written ssd and SSV files."""
    if not (OMSIMULATOR / "HEAD").is_file():
        pytest.skip(f"no OMSimulator git mirror at {OMSIMULATOR} (fetch github:OpenModelica/OMSimulator)")
    from lxml import etree

    for name in ("Common", "Description", "ParameterValues", "ParameterMapping", "SignalDictionary"):
        (tmp_path / f"SystemStructure{name}.xsd").write_bytes(subprocess.run(
            ["git", f"--git-dir={OMSIMULATOR}", "show", f"HEAD:schema/ssp/SystemStructure{name}.xsd"],
            capture_output=True, check=True).stdout)
    with zipfile.ZipFile(two_plants[1]) as archive:
        for member, schema in (("SystemStructure.ssd", "Description"), ("resources/a.ssv", "ParameterValues"),
                               ("resources/b.ssv", "ParameterValues")):
            validator = etree.XMLSchema(file=str(tmp_path / f"SystemStructure{schema}.xsd"))
            assert validator.validate(etree.fromstring(archive.read(member))), (member, validator.error_log)


@pytest.mark.parametrize("name", ["toplevelparameter1", "toplevelparameter2"])
def test_omsimulator_packages_run_with_the_parameters_fmpy_reads(omsimulator, tmp_path, name):
    """The packages of OMSimulator's suite with linux64 FMUs that we run: one adder FMU
    (y = k1 u1 + k2 u2) with parameters bound at the system (an SSV file, or inline) and at
    the component; the system's binding wins (k1 = -200, not the component's 10). The values
    we run with are the system set's as FMPy reads it; the output is their arithmetic with the
    inputs' start values an experiment file gives. FMPy 0.3.32 cannot run these packages: its
    ``get_connections`` fails on a component input that nothing connects (u1, u2)."""
    ssp = omsimulator(name)
    ssd = read_ssd(str(ssp))
    binding = ssd.system.parameterBindings[0]
    system_set = read_ssv(str(ssp), binding.source).parameters if binding.source else binding.parameterValues[0].parameters
    k = {p.name.split(".", 1)[1]: float(p.value) for p in system_set if p.name.startswith("addP.")}
    assert k["k1"] == -200.0
    with pytest.raises(UnboundLocalError):
        simulate_ssp(str(ssp), stop_time=1.0, step_size=1e-3, parameter_set=ParameterSet(parameters=system_set))
    run = cdrm_cosim.run(ssp, out=tmp_path / "run", jobs=1)
    assert run.status == "complete" and len(run.results) == 1001  # stopTime 1 s, oms:FixedStepMaster 1 ms
    assert run.metadata["blocks"]["addP"]["start_values"] == k
    experiment = tmp_path / "inputs.toml"
    experiment.write_text(f'ssp = "{ssp}"\n\n[blocks.addP]\nstart = {{ u1 = 1.5, u2 = -0.25 }}\n')
    results = cdrm_cosim.run(experiment, out=tmp_path / "inputs", jobs=1).results
    assert (results["addP.y"] == k["k1"] * 1.5 + k["k2"] * -0.25).all()


def test_an_omsimulator_parameter_mapping_is_applied(omsimulator, tmp_path):
    """LinearTransformation3: an SSV bound at the system through an SSM mapping with linear
    transformations (Gain1.u = 2 v + 10 = 14, Gain1.k = 4 v + 5 = 13 for v = 2), no step size
    in the package (given by an experiment file). FMPy cannot read it (its ssd says version
    2.0, which FMPy's SSP 1.0 schema refuses), so the check is the arithmetic: Gain1.y = 182,
    and Add1.y = 1·Gain1.y + 1·0 from the first step on."""
    ssp = omsimulator("LinearTransformation3")
    with pytest.raises(Exception, match="Failed to validate"):
        read_ssd(str(ssp))
    experiment = tmp_path / "mapped.toml"
    experiment.write_text(f'ssp = "{ssp}"\n\n[blocks.Add1]\nperiod = 0.01\n\n[blocks.Gain1]\nperiod = 0.01\n')
    results = cdrm_cosim.run(experiment, out=tmp_path / "run", jobs=1).results
    assert (results["Gain1.y"] == 182.0).all()
    assert results["Add1.y"].iloc[0] == 0.0 and (results["Add1.y"].iloc[1:] == 182.0).all()


@pytest.mark.parametrize("name, fragments", [
    ("dcmotor", ("ssd:Component 'SuT.edrive_mass'", "implementation 'ModelExchange' is not supported")),
    ("embrace", ("blocks.ECS_SW.fmu", "Failed to validate modelDescription.xml")),
    ("replaceSubmodel4", ("blocks.B.fmu", "no binary for this platform")),
    ("LOC", ("ssd:Component 'System'", "is not in the package")),
])
def test_omsimulator_packages_we_refuse_say_why(omsimulator, tmp_path, name, fragments):
    ssp = omsimulator(name)
    _one_line_error(_cli("run", ssp, "--out", tmp_path / "r", "--no-figures"), f"{name}.ssp", *fragments)


def test_feedthrough_is_a_key_of_fmu_blocks_only(tmp_path):
    experiment = tmp_path / "wrong.toml"
    experiment.write_text('[experiment]\nname = "wrong"\nduration = 0.01\n'
                          '[blocks.gain]\ntype = "saturation"\nperiod = 0.001\nfeedthrough = true\n')
    with pytest.raises(ConfigError, match=r"blocks\.gain\.feedthrough: is for 'fmu' and 'plant' blocks"):
        load_experiment(experiment)
