"""Tests of the generic FMI 2.0 CS FMU generator (plant_models.fmugen)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from plant_models.fmugen import (
    CompilerNotFoundError,
    DefinitionError,
    FMUBuildError,
    PlantDefinition,
    State,
    Variable,
    build_fmu,
    fmu_content_hash,
)
from plant_models.fmugen.examples import (
    first_order_lag,
    mass_spring_damper,
    stiff_mass_spring_damper,
    threshold_error_plant,
)
from cdrm_cosim.blocks.fmu_block import LogCapture

REPO = Path(__file__).resolve().parents[1]


def vector_lag_plant() -> PlantDefinition:
    """Array variables: y_i' = (u_i - y_i)/tau_i, i = 1..3; z = sum(y) + u[1]."""
    return PlantDefinition(
        name="VectorLag",
        variables=(
            Variable("tau", "parameter", "fixed", "s", (0.1, 0.2, 0.4), size=3),
            Variable("y0", "parameter", "fixed", "m", (1.0, -1.0, 0.5), size=3),
            Variable("u", "input", "continuous", "m", 0.0, size=3),
            Variable("w", "input", "continuous", "N", 0.0),
            Variable("y", "output", "continuous", "m", size=3),
            Variable("z", "output", "continuous", "m", feedthrough=("u",)),
            Variable("ysum", "local", "continuous", "m"),
        ),
        states=(State("q", size=3, unit="m"),),
        initialize_c="for (int i = 0; i < X_q_N; ++i) X_q(i) = P_y0(i);",
        derivatives_c="for (int i = 0; i < X_q_N; ++i) DX_q(i) = (U_u(i) - X_q(i)) / P_tau(i);",
        outputs_c=textwrap.dedent(
            """\
            double s = 0.0;
            for (int i = 0; i < Y_y_N; ++i) { Y_y(i) = X_q(i); s += X_q(i); }
            L_ysum = s;
            Y_z = s + U_u(0);"""
        ),
    )


def blowup_plant() -> PlantDefinition:
    """x' = x^2 from x(0) = 1: finite-time blow-up at t = 1 -> NaN/Inf detection."""
    return PlantDefinition(
        name="BlowUp",
        variables=(Variable("xo", "output", "continuous"),),
        states=(State("x", start=1.0),),
        derivatives_c="DX_x = X_x * X_x;",
        outputs_c="Y_xo = X_x;",
        internal_step=0.05,
    )


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("fmus")
    for defn in (mass_spring_damper(), first_order_lag(), threshold_error_plant(), vector_lag_plant(),
                 blowup_plant()):
        build_fmu(defn, d)
    return d


def open_slave(path: Path, start_values: dict[str, float] | None = None, log: LogCapture | None = None):
    """Instantiate + initialise a CS FMU with fmpy; returns (slave, name->vr)."""
    md = read_model_description(str(path))
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    unzip = path.parent / (path.stem + "_unzipped")
    if not unzip.exists():
        with zipfile.ZipFile(path) as zf:
            zf.extractall(unzip)
    s = FMU2Slave(guid=md.guid, unzipDirectory=str(unzip), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="inst")
    s.instantiate(callbacks=log.callbacks if log else None)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    for k, v in (start_values or {}).items():
        s.setReal([vrs[k]], [v])
    s.exitInitializationMode()
    return s, vrs


def close_slave(s: FMU2Slave) -> None:
    try:
        s.terminate()
    except FMICallException:
        pass
    s.freeInstance()


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize("name", ["MassSpringDamper", "FirstOrderLag", "ThresholdError", "VectorLag", "BlowUp"])
def test_validates_and_simulates(fmu_dir, name):
    path = fmu_dir / f"{name}.fmu"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.coSimulation.canGetAndSetFMUstate
    assert md.guid.strip("{}") and md.buildConfigurations[0].sourceFileSets[0].sourceFiles == ["fmugen_fmi2.c"]
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
    assert {"sources/fmi2Functions.h", "sources/fmugen_plant.h", "resources/content_hash.txt",
            f"binaries/linux64/{name}.so"} <= names
    if name in ("ThresholdError", "BlowUp"):
        return  # these are meant to fail later in time; short run only
    res = simulate_fmu(str(path), stop_time=0.2, output_interval=1e-3)
    assert len(res) == 201
    for field in res.dtype.names:
        assert np.all(np.isfinite(res[field]))


def test_model_structure_and_units(fmu_dir):
    md = read_model_description(str(fmu_dir / "VectorLag.fmu"))
    names = [v.name for v in md.modelVariables]
    assert names[:6] == ["tau[1]", "tau[2]", "tau[3]", "y0[1]", "y0[2]", "y0[3]"]
    idx = {v.name: i + 1 for i, v in enumerate(md.modelVariables)}
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    assert deps == {"y[1]": [], "y[2]": [], "y[3]": [], "z": ["u[1]", "u[2]", "u[3]"]}
    assert [u.variable.name for u in md.initialUnknowns] == ["y[1]", "y[2]", "y[3]", "z"]
    assert idx["internal_step"] < idx["q[1]"]
    units = {u.name: u.baseUnit for u in md.unitDefinitions}
    assert set(units) == {"s", "m", "N"}
    assert (units["N"].kg, units["N"].m, units["N"].s) == (1, 1, -2)
    md2 = read_model_description(str(fmu_dir / "MassSpringDamper.fmu"))
    deps2 = {u.variable.name: [d.name for d in u.dependencies] for u in md2.outputs}
    assert deps2 == {"position": [], "velocity": [], "acceleration": ["force"]}
    with pytest.raises(DefinitionError):
        Variable("bad name", "parameter")
    with pytest.raises(DefinitionError):
        Variable("p", "parameter", "continuous")
    with pytest.raises(ValueError):
        Variable("p", "parameter", unit="furlong")


def test_array_plant_values(fmu_dir):
    s, vr = open_slave(fmu_dir / "VectorLag.fmu", {"u[1]": 2.0, "u[3]": -1.0})
    y0 = np.array([1.0, -1.0, 0.5])
    u = np.array([2.0, 0.0, -1.0])
    tau = np.array([0.1, 0.2, 0.4])
    t, H = 0.0, 1e-3
    for _ in range(300):
        s.doStep(t, H)
        t += H
    got = np.array(s.getReal([vr["y[1]"], vr["y[2]"], vr["y[3]"], vr["z"], vr["ysum"], vr["q[2]"]]))
    exact = u + (y0 - u) * np.exp(-t / tau)
    np.testing.assert_allclose(got[:3], exact, atol=1e-10, rtol=0)
    assert got[3] == pytest.approx(exact.sum() + 2.0, abs=1e-10)
    assert got[4] == pytest.approx(exact.sum(), abs=1e-10) and got[5] == got[1]
    s.setReal([vr["u[1]"]], [5.0])  # feed-through output follows the input without a step
    assert s.getReal([vr["z"]])[0] == pytest.approx(got[4] + 5.0, abs=1e-12)
    close_slave(s)


# --------------------------------------------------------------------------- accuracy


@pytest.mark.parametrize("H", [1e-3, 0.37e-3, 1e-2])
def test_msd_matches_reference(fmu_dir, H):
    m, k, c, x0, v0, F = 2.0, 50.0, 1.3, 0.1, -0.3, 1.5
    s, vr = open_slave(fmu_dir / "MassSpringDamper.fmu", {"m": m, "k": k, "c": c, "x0": x0, "v0": v0, "force": F})
    n = int(round(1.0 / H))
    ts = np.arange(1, n + 1) * H
    out = np.empty((n, 3))
    ids = [vr["position"], vr["velocity"], vr["acceleration"]]
    for i in range(n):
        s.doStep((i) * H, H)
        out[i] = s.getReal(ids)
    close_slave(s)
    ref = solve_ivp(lambda t, y: [y[1], (F - c * y[1] - k * y[0]) / m], (0, ts[-1]), [x0, v0],
                    method="DOP853", rtol=1e-10, atol=1e-13, t_eval=ts)
    acc = (F - c * ref.y[1] - k * ref.y[0]) / m
    assert np.max(np.abs(out[:, 0] - ref.y[0])) < 1e-8
    assert np.max(np.abs(out[:, 1] - ref.y[1])) < 1e-8
    assert np.max(np.abs(out[:, 2] - acc)) < 1e-7  # = k/m * position error


# --------------------------------------------------------------------------- Rosenbrock-W integrator


def _msd_exact(m, k, c, x0, v0, F, H, n):
    """Exact samples of m x'' + c x' + k x = F every H (matrix exponential of the augmented system)."""
    from scipy.linalg import expm

    aug = np.zeros((3, 3))
    aug[:2, :2] = [[0.0, 1.0], [-k / m, -c / m]]
    aug[1, 2] = F / m
    step = expm(aug * H)
    z, out = np.array([x0, v0, 1.0]), []
    for _ in range(n):
        z = step @ z
        out.append(z[:2])
    return np.array(out)


def _run_msd(path, H, n, start):
    s, vr = open_slave(path, start)
    out = []
    for i in range(n):
        s.doStep(i * H, H)
        out.append(s.getReal([vr["position"], vr["velocity"]]))
    close_slave(s)
    return np.array(out)


@pytest.mark.parametrize("integrator, order", [("ros34pw2", 3), ("ros2", 2)])
@pytest.mark.parametrize("jacobian", ["exact", "damping"])
def test_rosw_order_holds_for_any_jacobian(tmp_path, jacobian, integrator, order):
    """ROS34PW2 and ROS2 are W-methods: their order (3, 2) holds with the exact J and with an
    approximate one (here only the damping entry), measured against the exact solution at
    three internal steps."""
    errors = []
    for h in (1e-2, 5e-3, 2.5e-3):
        defn = stiff_mass_spring_damper(c=2.0, jacobian=jacobian, internal_step=h, integrator=integrator,
                                        name=f"Msd{integrator}{int(h * 1e4)}")
        out = _run_msd(build_fmu(defn, tmp_path), 1e-2, 100, {"force": 1.0})
        errors.append(np.abs(out - _msd_exact(1.0, 100.0, 2.0, 0.1, 0.0, 1.0, 1e-2, 100)).max())
    ratios = np.array([errors[0] / errors[1], errors[1] / errors[2]])
    assert np.all(np.abs(np.log2(ratios) - order) < 0.2), (errors, ratios)


@pytest.mark.parametrize("integrator", ["ros34pw2", "ros2"])
def test_rosw_stiff_plant_where_rk4_fails(tmp_path, integrator):
    """Damping eigenvalue -1e4 1/s at h = 1 ms (h*|lambda| = 10): RK4 blows up (fmi2Error,
    NaN state), ROS34PW2 and ROS2 (L-stable) follow the slow solution."""
    start = {"force": 1.0}
    ref = _msd_exact(1.0, 100.0, 1e4, 0.1, 0.0, 1.0, 1e-3, 1000)
    exact = stiff_mass_spring_damper(jacobian="exact", integrator=integrator, name=f"StiffMSD_{integrator}")
    exact_j = _run_msd(build_fmu(exact, tmp_path), 1e-3, 1000, start)
    assert np.abs(exact_j - ref)[10:].max() < 1e-12  # after the unresolved 0.1-ms transient
    damping = stiff_mass_spring_damper(jacobian="damping", integrator=integrator, name=f"StiffMSD_d{integrator}")
    damping_j = _run_msd(build_fmu(damping, tmp_path), 1e-3, 1000, start)
    assert np.abs(damping_j - ref)[10:].max() < 1e-6
    log = LogCapture()
    s, _ = open_slave(build_fmu(stiff_mass_spring_damper(integrator="rk4", name="StiffRK4"), tmp_path), start, log=log)
    with pytest.raises(FMICallException):
        for i in range(1000):
            s.doStep(i * 1e-3, 1e-3)
    close_slave(s)
    assert any("NaN/Inf" in m for m in log.messages), log.messages


def test_rosw_definition_errors():
    base = mass_spring_damper()
    with pytest.raises(DefinitionError, match="needs jacobian_c and solve_c"):
        replace(base, integrator="ros34pw2")
    with pytest.raises(DefinitionError, match="only apply to the Rosenbrock-W integrators"):
        replace(base, jacobian_c="DX_x = 0.0;", solve_c="(void)v;")
    with pytest.raises(DefinitionError, match="integrator must be one of"):
        replace(base, integrator="euler")


def test_step_length_is_canonical(fmu_dir):
    """libcosim passes H = t_{k+1} - t_k of double time points (e.g. 0.0010000000000000009 for
    1 ms); the FMU integrates exactly as for H = 1e-3, a genuinely different H still counts."""
    def states(hs):
        s, vr = open_slave(fmu_dir / "MassSpringDamper.fmu", {"force": 1.0})
        t = 0.0
        for h in hs:
            s.doStep(t, h)
            t += h
        y = s.getReal([vr["position"], vr["velocity"]])
        close_slave(s)
        return y

    jitter = [float(np.float64(k + 1) * 1e-3 - np.float64(k) * 1e-3) for k in range(200)]
    assert len(set(jitter)) > 1 and set(jitter) != {1e-3}
    assert states([1e-3] * 200) == states(jitter)
    assert states([1e-3] * 200) != states([1e-3 * (1 + 1e-9)] * 200)


# --------------------------------------------------------------------------- FMU state


def test_rollback_bit_identical(fmu_dir):
    s, vr = open_slave(fmu_dir / "MassSpringDamper.fmu", {"force": 0.7})
    ids = [vr["position"], vr["velocity"], vr["acceleration"]]
    H, t = 1e-3, 0.0
    for _ in range(100):
        s.doStep(t, H)
        t += H
    state = s.getFMUstate()
    t_saved = t

    def run(force_change=False):
        tt, rows = t_saved, []
        for i in range(200):
            if i == 50:
                s.setReal([vr["force"]], [-2.0 if force_change else 0.7])
            s.doStep(tt, H)
            tt += H
            rows.append(s.getReal(ids))
        return np.array(rows)

    a = run()
    s.setFMUstate(state)
    s.setReal([vr["k"]], [10.0])  # a parameter sweep variant ...
    b = run(force_change=True)
    s.setFMUstate(state)  # ... is undone by the rollback (parameters and inputs are in the state)
    c = run()
    assert not np.array_equal(a, b)
    assert np.array_equal(a, c)
    # serialised round trip
    s.setFMUstate(state)
    blob = s.serializeFMUstate(state)
    state2 = s.deSerializeFMUstate(blob)
    s.setFMUstate(state2)
    d = run()
    assert np.array_equal(a, d)
    s.freeFMUstate(state)
    s.freeFMUstate(state2)
    close_slave(s)


# --------------------------------------------------------------------------- errors


def test_derivative_error_is_reported(fmu_dir):
    log = LogCapture()
    s, vr = open_slave(fmu_dir / "ThresholdError.fmu", {"threshold": 0.5}, log)
    H, t = 0.01, 0.0
    state = s.getFMUstate()
    with pytest.raises(FMICallException):
        for _ in range(100):
            s.doStep(t, H)
            t += H
    assert 0.49 < t < 0.52
    assert "exceeded threshold 0.5" in log.text()
    with pytest.raises(FMICallException):  # stays in the error state
        s.doStep(t, H)
    assert "error state" in log.messages[-1]
    s.setFMUstate(state)  # recoverable by rollback
    s.setReal([vr["threshold"]], [10.0])
    s.doStep(0.0, H)
    assert s.getReal([vr["pos"]])[0] == pytest.approx(0.01, abs=1e-14)
    s.freeFMUstate(state)
    close_slave(s)


def test_nan_states_are_detected(fmu_dir):
    log = LogCapture()
    s, vr = open_slave(fmu_dir / "BlowUp.fmu", log=log)
    t = 0.0
    with pytest.raises(FMICallException):
        for _ in range(100):
            s.doStep(t, 0.1)
            t += 0.1
    assert "state x became NaN/Inf" in log.text()
    assert 0.9 < t < 2.0
    close_slave(s)


def test_fixed_parameter_not_settable_after_init(fmu_dir):
    log = LogCapture()
    s, vr = open_slave(fmu_dir / "MassSpringDamper.fmu", log=log)
    with pytest.raises(FMICallException):
        s.setReal([vr["x0"]], [1.0])
    with pytest.raises(FMICallException):
        s.setReal([vr["position"]], [1.0])
    s.setReal([vr["m"]], [3.0])  # tunable: fine
    s.doStep(0.0, 1e-3)
    assert "fixed parameter x0" in log.text()
    s.reset()  # back to start values; fixed parameters settable again before initialisation
    s.setReal([vr["x0"]], [0.25])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    assert s.getReal([vr["position"]]) == [0.25]  # initial outputs visible during initialisation
    s.exitInitializationMode()
    assert s.getReal([vr["position"], vr["m"]]) == [0.25, 1.0]
    close_slave(s)


def test_compiler_errors(tmp_path, monkeypatch):
    bad = PlantDefinition(name="Broken", states=(State("x"),), derivatives_c="DX_x = undefined_symbol;")
    with pytest.raises(FMUBuildError) as e:
        build_fmu(bad, tmp_path)
    assert "derivatives_c:1" in str(e.value) and "undefined_symbol" in str(e.value)
    assert not (tmp_path / "Broken.fmu").exists()
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(CompilerNotFoundError, match="not found on PATH"):
        build_fmu(first_order_lag(), tmp_path)


# --------------------------------------------------------------------------- caching


def test_content_hash_reuse_and_rebuild(tmp_path):
    p1 = build_fmu(first_order_lag(), tmp_path)
    h1, m1 = fmu_content_hash(p1), p1.stat().st_mtime_ns
    p2 = build_fmu(first_order_lag(), tmp_path)
    assert p2 == p1 and p2.stat().st_mtime_ns == m1 and fmu_content_hash(p2) == h1
    p3 = build_fmu(first_order_lag().with_parameter_start("T", 0.25), tmp_path)
    h3 = fmu_content_hash(p3)
    assert p3 == p1 and h3 != h1 and p3.stat().st_mtime_ns != m1
    md = read_model_description(str(p3))
    assert {v.name: v.start for v in md.modelVariables}["T"] == "0.25"
    assert md.guid == "{" + str(__import__("uuid").UUID(h3[:32])) + "}"
    m3 = p3.stat().st_mtime_ns
    build_fmu(first_order_lag().with_parameter_start("T", 0.25), tmp_path, force=True)
    assert p3.stat().st_mtime_ns != m3


# --------------------------------------------------------------------------- other importers / rebuild

_LIBCOSIM_SCRIPT = """
import json, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimSlave import CosimLocalSlave
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
log_output_level(CosimLogLevel.ERROR)
fmu, vrs, force = sys.argv[1], json.loads(sys.argv[2]), float(sys.argv[3])
ex = CosimExecution.from_step_size(step_size=1_000_000)  # 1 ms in ns
slave = CosimLocalSlave(fmu_path=fmu, instance_name="msd")
idx = ex.add_local_slave(slave)
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
man = CosimManipulator.create_override()
ex.add_manipulator(man)
assert ex.real_initial_value(idx, vrs["force"], force)
assert ex.step(1000)
print(json.dumps({"t": ex.status().current_time,
                  "y": obs.last_real_values(idx, [vrs["position"], vrs["velocity"], vrs["acceleration"]])}))
"""


def test_libcosimpy_matches_fmpy(fmu_dir, tmp_path):
    path = fmu_dir / "MassSpringDamper.fmu"
    s, vr = open_slave(path, {"force": 1.5})
    ids = [vr["position"], vr["velocity"], vr["acceleration"]]
    for i in range(1000):
        s.doStep(i * 1e-3, 1e-3)
    ref = np.array(s.getReal(ids))
    close_slave(s)
    script = tmp_path / "run_libcosim.py"
    script.write_text(_LIBCOSIM_SCRIPT)
    proc = subprocess.run([sys.executable, str(script), str(path), json.dumps(vr), "1.5"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    assert res["t"] == 1_000_000_000
    np.testing.assert_allclose(res["y"], ref, rtol=0, atol=1e-9)


def test_fmpy_compile_rebuilds_binary(fmu_dir, tmp_path):
    if shutil.which("cmake") is None:
        pytest.fail("cmake is required by `python -m fmpy compile` but is not on PATH")
    src = fmu_dir / "MassSpringDamper.fmu"
    dst = tmp_path / "MassSpringDamper.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:  # copy without the binary
        for item in zin.infolist():
            if not item.filename.startswith("binaries/"):
                zout.writestr(item, zin.read(item))
    proc = subprocess.run([sys.executable, "-m", "fmpy", "compile", str(dst)], capture_output=True, text=True,
                          timeout=120, cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    with zipfile.ZipFile(dst) as zf:
        assert "binaries/linux64/MassSpringDamper.so" in zf.namelist()
    a = simulate_fmu(str(src), stop_time=0.5, output_interval=1e-3)
    b = simulate_fmu(str(dst), stop_time=0.5, output_interval=1e-3)
    np.testing.assert_allclose(b["position"], a["position"], rtol=0, atol=1e-12)


def test_initialize_error_fails_exit_initialization(tmp_path):
    defn = PlantDefinition(
        name="InitCheck",
        variables=(Variable("a", "parameter", "fixed", "m", 1.0), Variable("ya", "output", "continuous", "m")),
        states=(State("x", unit="m"),),
        initialize_c='if (P_a < 0.0) PLANT_ERROR("a must be >= 0, got %g", P_a);\nX_x = sqrt(P_a);',
        derivatives_c="DX_x = 0.0;",
        outputs_c="Y_ya = X_x;",
    )
    path = build_fmu(defn, tmp_path)
    s, vr = open_slave(path, {"a": 4.0})
    assert s.getReal([vr["ya"], vr["x"]]) == [2.0, 2.0]
    close_slave(s)
    log = LogCapture()
    with pytest.raises(FMICallException):
        open_slave(path, {"a": -1.0}, log)
    assert "a must be >= 0, got -1" in log.text()
