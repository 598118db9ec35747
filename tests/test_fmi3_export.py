"""FMI 3.0 export of the plant FMUs (``export-fmus --fmi 3``, ``[plant] fmi = 3``): the same
definitions, integrators and C wrapper as FMI 2.0, so the same outputs bit for bit.

For the default level of each shipped family (cdrm8 joint-torque, kntu wrench, lcdr
ideal-cable, cdpr_planar4 wrench; a level of one FMU each):

* fmpy's validation (``fmpy.validation.validate_fmu``, what ``fmpy validate`` runs) reports
  nothing on the FMI 3.0 FMU;
* its vector ports are native arrays (one variable with ``<Dimension>``) of the FMI 2.0
  ports' sizes and units;
* our FMU block steps the FMI 2.0 and the FMI 3.0 FMU with the same varying inputs: every
  output equal bit for bit (``np.array_equal``) at every step;
* ``fmpy.simulate_fmu`` (an independent importer) gives equal results for both.

The FMI 2.0 form stays what it was: its generated text is unchanged by the FMI 3.0 option
(checked through the content hash of one level before and after generating the FMI 3.0 one),
and an experiment run with ``--set plant.fmi=3`` writes a results.csv byte-identical to the
FMI 2.0 run's. Planted bugs checked: an array variable's first FMI 2.0 value reference off by
one in ``fmugen_fmi3_vars.h`` fails the block and fmpy comparisons; a wrong ``Dimension``
fails the port-size check.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from cdrm_cosim import cli
from cdrm_cosim.blocks.fmu_block import FmuBlock
from plant_models.catalog import FMU_DIR
from plant_models.export import ensure_fmu
from plant_models.fmugen import generate
from plant_models.robot_files import load_robot_file

LEVELS = [("cdrm8", "joint-torque"), ("kntu", "wrench"), ("lcdr", "ideal-cable"), ("cdpr_planar4", "wrench")]
PERIOD_NS = 1_000_000
STEPS = 40


@pytest.fixture(scope="module", params=LEVELS, ids=lambda p: f"{p[0]}-{p[1]}")
def pair(request):
    robot, level = request.param
    fmu2 = ensure_fmu(robot, level, FMU_DIR)["plant"]
    fmu3 = ensure_fmu(robot, level, FMU_DIR, fmi_version=3)["plant"]
    return robot, level, fmu2, fmu3


def test_fmpy_validation_reports_nothing(pair):
    _robot, _level, _fmu2, fmu3 = pair
    assert validate_fmu(str(fmu3)) == []


def test_vector_ports_are_native_arrays(pair):
    _robot, _level, fmu2, fmu3 = pair
    b2, b3 = FmuBlock("p2", PERIOD_NS, fmu2), FmuBlock("p3", PERIOD_NS, fmu3)
    md3 = read_model_description(str(fmu3))
    arrays = {v.name: int(v.dimensions[0].start) for v in md3.modelVariables if v.dimensions}
    for p2, p3 in zip(b2.input_ports + b2.output_ports, b3.input_ports + b3.output_ports, strict=True):
        assert (p3.name, p3.size) == (p2.name, p2.size)
        if p2.size > 1:
            assert arrays[p2.name] == p2.size
            if "," not in p2.unit:  # an array of one unit keeps it (mixed units: in the description)
                assert p3.unit == p2.unit


def test_block_outputs_bitwise_equal(pair):
    _robot, _level, fmu2, fmu3 = pair
    blocks = [FmuBlock("p2", PERIOD_NS, fmu2), FmuBlock("p3", PERIOD_NS, fmu3)]
    rng = np.random.default_rng(23)
    try:
        for b in blocks:
            b.setup()
            b.initialize(0.0)
        assert np.array_equal(blocks[0].output_buffer, blocks[1].output_buffer)
        dt = PERIOD_NS * 1e-9
        for k in range(STEPS):
            u = rng.normal(scale=0.5, size=blocks[0].input_buffer.size)
            for b in blocks:
                b.input_buffer[:] = u
                b.step(k * dt, dt)
            assert np.array_equal(blocks[0].output_buffer, blocks[1].output_buffer), f"step {k}"
        assert np.any(blocks[0].output_buffer != 0.0)
    finally:
        for b in blocks:
            b.terminate()


def test_fmpy_simulate_equal(pair):
    _robot, _level, fmu2, fmu3 = pair
    r2 = simulate_fmu(str(fmu2), stop_time=0.02, step_size=1e-3, output_interval=1e-3)
    r3 = simulate_fmu(str(fmu3), stop_time=0.02, step_size=1e-3, output_interval=1e-3)
    assert np.array_equal(r2["time"], r3["time"])
    for name in r3.dtype.names[1:]:
        columns = [n for n in r2.dtype.names if n == name or n.startswith(name + "[")]
        expected = np.column_stack([r2[n] for n in columns]) if r3.dtype[name].shape else r2[name]
        assert np.array_equal(expected, r3[name]), name


def test_fmi2_text_unchanged_by_fmi3():
    robot = load_robot_file("kntu")
    defn = robot.family.level("wrench").definitions(robot.params)["plant"]
    before = generate(defn).content_hash
    fmi3 = generate(defn, fmi_version=3)
    assert generate(defn).content_hash == before != fmi3.content_hash
    assert fmi3.model_description.count('fmiVersion="3.0"') == 1


def test_experiment_fmi3_plant_results_identical(tmp_path):
    out2, out3 = tmp_path / "fmi2", tmp_path / "fmi3"
    common = ["run", "experiments/cdrm8_pid_joint_torque.toml", "--no-figures", "--set", "experiment.duration=0.1"]
    assert cli.main(common + ["--out", str(out2)]) == 0
    assert cli.main(common + ["--set", "plant.fmi=3", "--out", str(out3)]) == 0
    assert (out2 / "results.csv").read_bytes() == (out3 / "results.csv").read_bytes()


def test_experiment_fmi_version_refused(tmp_path, capsys):
    code = cli.main(["run", "experiments/cdrm8_pid_joint_torque.toml", "--no-figures", "--set", "plant.fmi=4",
                     "--out", str(tmp_path / "x")])
    assert code == 2
    assert "must be 2 or 3" in capsys.readouterr().err


def _experiment_cases():
    import tomllib
    from pathlib import Path

    from cdrm_cosim.loading.experiment import load_experiment

    cases = []
    for path in sorted((Path(__file__).resolve().parents[1] / "experiments").glob("*.toml")):
        table = tomllib.loads(path.read_text())
        keys = (["plant"] if "plant" in table else []) + [f"plants.{n}" for n in table.get("plants", {})]
        if not keys:
            continue
        experiment = load_experiment(path)
        plants = [table["plant"]] if "plant" in table else list(table.get("plants", {}).values())
        sets_an_element = any("[" in name for plant in plants for name in plant.get("start", {}))
        for index, level in enumerate(experiment.levels or [None]):
            # in the default run: the first level of an experiment that starts an array's element
            # (``centre_of_mass[1]``), which names one element of an FMI 3.0 array variable
            default = sets_an_element and index == 0
            cases.append(pytest.param(path, level, keys, marks=() if default else pytest.mark.slow,
                                      id=f"{path.stem}-{level}"))
    return cases


@pytest.mark.parametrize("path, level, keys", _experiment_cases())
def test_every_experiment_level_identical_with_fmi3_plants(tmp_path, path, level, keys):
    """Slow: every shipped experiment with robot plants, at every level it declares, all its
    plants at fmi = 3 (the FMU block's per-type path) against FMI 2.0 (the compiled loop)."""
    common = ["run", str(path), "--no-figures", "--set", "experiment.duration=0.05"]
    common += ["--fidelity", level] if level else []
    assert cli.main(common + ["--out", str(tmp_path / "fmi2")]) == 0
    fmi3 = [a for key in keys for a in ("--set", f"{key}.fmi=3")]
    assert cli.main(common + fmi3 + ["--out", str(tmp_path / "fmi3")]) == 0
    assert (tmp_path / "fmi2" / "results.csv").read_bytes() == (tmp_path / "fmi3" / "results.csv").read_bytes()
