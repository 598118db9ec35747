"""The generic blocks as generated C FMUs (``[blocks.X] fmu_form = true``, ``run --fmu-form``),
checked against the Python blocks themselves, the reference: the same closed loops run with
each block in Python and as its FMU give the same results.csv to 1e-12 (measured: bitwise), in
the compiled tick loop and in the Python one; every block FMU passes fmpy's validation.

The loops are small experiment files: the mass-spring-damper FMU under a PID with the block
under test in the forward or the feedback path, and a loop of generic blocks alone (circle →
PID → saturation → unit delay → PID), a pure FMU system in its FMU form.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from cdrm_cosim.blocks.fmu_block import FeedthroughFmuBlock, FmuBlock, FmuError
from cdrm_cosim.blocks.generic.fmu_forms import NoFmuForm, fmu_block, fmu_form
from cdrm_cosim.blocks.generic.pid import PID as PIDBlock
from cdrm_cosim.blocks.python_block import PythonBlock
from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.running.runner import run_experiment
from plant_models.catalog import FMU_DIR
from plant_models.datafiles import ConfigError
from plant_models.fmugen import DefinitionError, cached_fmu, generate

ROOT = Path(__file__).resolve().parents[1]

#: the largest difference accepted between a block and its FMU (the acceptance of issue 23)
TOLERANCE = 1e-12

PID = '[blocks.pid]\ntype = "pid"\nperiod = 0.001\nparams = { kp = [60.0], ki = [30.0], kd = [4.0], lower = [-15.0], upper = [15.0] }\n'
PLANT = '[blocks.plant]\nplant = "examples/mass_spring_damper"\nperiod = 0.001\nstart = { x0 = 0.05 }\n'
STEP = ('[blocks.ref]\ntype = "quintic"\nperiod = 0.001\n'
        'params = { start = [0.05], end = [-0.02], duration = 0.2, t_start = 0.05 }\n')


def forward(block: str) -> str:
    """PID → ``block`` (ports u, y) → plant."""
    return (f'connections = ["ref.q -> pid.reference", "plant.position -> pid.measurement", "pid.command -> x.u", '
            f'"x.y -> plant.force"]\n[experiment]\nname = "loop"\nduration = 0.4\n{STEP}{PID}{PLANT}{block}')


def feedback(block: str) -> str:
    """plant → ``block`` (ports u, y) → PID's measurement."""
    return (f'connections = ["ref.q -> pid.reference", "plant.position -> x.u", "x.y -> pid.measurement", '
            f'"pid.command -> plant.force"]\n[experiment]\nname = "loop"\nduration = 0.4\n{STEP}{PID}{PLANT}{block}')


def source(block: str) -> str:
    """``block`` (outputs q, qd, qdd) as the PID's set point."""
    return (f'connections = ["x.q -> pid.reference", "plant.position -> pid.measurement", '
            f'"pid.command -> plant.force"]\n[experiment]\nname = "loop"\nduration = 0.4\n{PID}{PLANT}{block}')


def x(kind: str, params: str, period: float = 0.001) -> str:
    return f'[blocks.x]\ntype = "{kind}"\nperiod = {period}\nparams = {{ {params} }}\n'


#: scenario events on a PID gain and a saturation limit (tunable FMI parameters of the FMUs)
EVENTS = ('[[events]]\ntime = 0.1\ntarget = "pid.kp"\nvalue = 20.0\n'
          '[[events]]\ntime = 0.15\ntarget = "x.upper"\nvalue = 2.0\n')

GENERIC_LOOP = '''connections = ["ref.q -> pid.reference", "delay.y -> pid.measurement", "pid.command -> sat.u", "sat.y -> delay.u"]
[experiment]
name = "generic"
duration = 0.4
[blocks.ref]
type = "circle"
period = 0.001
params = { centre = [0.1, 0.0, -0.1], radius = 0.2, rate = 6.0, t_start = 0.05, duration = 0.3 }
[blocks.pid]
type = "pid"
period = 0.001
params = { kp = [0.4], ki = [30.0], kd = [0.001], derivative_filter = [0.002], anti_windup = "back_calculation", tracking_time = 0.02, size = 3 }
[blocks.sat]
type = "saturation"
period = 0.001
params = { lower = [-0.15], upper = [0.15, 0.2, 0.25] }
[blocks.delay]
type = "unit_delay"
period = 0.001
params = { initial = [0.0, 0.01, -0.01] }
'''

#: every block type with an FMU form, in a closed loop: (label, experiment text)
LOOPS = [
    ("pid_mass_spring", (ROOT / "experiments" / "pid_mass_spring.toml").read_text()),
    ("saturation", forward(x("saturation", "lower = [-4.0], upper = [6.0]"))),
    ("events_on_tunable_parameters", forward(x("saturation", "lower = [-4.0], upper = [6.0]")) + EVENTS),
    ("transfer_function_lead", forward(x("transfer_function", 'numerator = [0.02, 1.0], denominator = [0.005, 1.0], '
                                                               'method = "tustin"'))),
    ("transfer_function_filter", feedback(x("transfer_function", "numerator = [1.0], denominator = [1e-4, 0.02, 1.0]"))),
    ("unit_delay", forward(x("unit_delay", "initial = [0.5]"))),
    ("exponential", source(x("exponential", "amplitude = [0.04], rate = [8.0], t_start = 0.02, hold_time = 0.2"))),
    ("sinusoid", source(x("sinusoid", "amplitude = [0.03], frequency = [4.0], phase = [0.3], ramp = 0.05, t_end = 0.35"))),
    ("quantizer", feedback(x("quantizer", "resolution = [0.002]"))),
    ("latency", feedback(x("latency", "periods = 2, initial = [0.05]"))),
    ("latency_0", feedback(x("latency", "periods = 0"))),
    ("sample_hold", feedback(x("sample_hold", "decimation = 3, initial = [0.05]"))),
    ("sensor", feedback(x("sensor", "latency = 1, resolution = [0.001], initial = [0.05]"))),
    ("generic_blocks_alone", GENERIC_LOOP),
]


def results(path: Path, out: Path, fmu_forms: bool, overrides: list[str] = ()) -> tuple[list[str], np.ndarray, object]:
    """results.csv of the experiment ``path`` (header with run.json's unit of each column,
    values) and the experiment run."""
    experiment = load_experiment(path, list(overrides), None, fmu_forms)
    outcome = run_experiment(experiment, out, show_progress=False)
    assert outcome.status == "complete", outcome.reason
    with open(out / "results.csv") as f:
        header = f.readline().strip().split(",")
    units = json.loads((out / "run.json").read_text())["units"]
    header = [f"{column} [{units[column]}]" for column in header]
    return header, np.loadtxt(out / "results.csv", delimiter=",", skiprows=1, ndmin=2), experiment


#: loops run in the slow suite only: their blocks' equations are of the kinds the default loops
#: cover (sources, element-wise updates, a ring buffer), and each loop costs seconds cold
SLOW_LOOPS = {"unit_delay", "exponential", "sinusoid", "quantizer", "latency_0", "sample_hold"}


@pytest.mark.parametrize("label, text", [pytest.param(label, text, marks=(pytest.mark.slow,) if label in SLOW_LOOPS
                                                      else (), id=label) for label, text in LOOPS])
def test_each_block_fmu_equals_its_python_block_in_a_closed_loop(tmp_path, label, text):
    path = tmp_path / f"{label}.toml"
    path.write_text(text)
    header, python, _ = results(path, tmp_path / "python", fmu_forms=False)
    header_fmu, fmu, experiment = results(path, tmp_path / "fmu", fmu_forms=True)
    assert header_fmu == header and fmu.shape == python.shape  # the same columns in the same units
    difference = np.max(np.abs(fmu - python))
    assert difference <= TOLERANCE, f"{label}: max |FMU - Python| = {difference:.3g}"
    assert np.ptp(python[:, 1:], axis=0).max() > 0.0  # the loop moves: the comparison says something
    simulation = experiment.parts[0].simulation
    generic = [b for b in simulation.blocks.values() if b.name != "plant"]
    assert generic and all(isinstance(b, FmuBlock) for b in generic), "every generic block runs as its FMU"
    assert simulation.compiled_ticks > 0, "the compiled tick loop stepped the FMU blocks"


@pytest.mark.parametrize("label, text", [LOOPS[0], LOOPS[-1]], ids=["pid_mass_spring", "generic_blocks_alone"])
def test_the_python_tick_loop_steps_feedthrough_fmus_as_the_compiled_one(tmp_path, label, text):
    path = tmp_path / f"{label}.toml"
    path.write_text(text)
    _, compiled, _ = results(path, tmp_path / "compiled", fmu_forms=True)
    _, python_loop, experiment = results(path, tmp_path / "python", True, ["experiment.compiled_loop=false"])
    assert experiment.parts[0].simulation.compiled_ticks == 0
    assert np.array_equal(compiled, python_loop)


def test_feedthrough_blocks_become_feedthrough_fmus(tmp_path):
    path = tmp_path / "loop.toml"
    path.write_text(GENERIC_LOOP)
    blocks = load_experiment(path, [], None, True).parts[0].simulation.blocks
    assert {name for name, b in blocks.items() if isinstance(b, FeedthroughFmuBlock)} == {"ref", "pid", "sat"}
    assert type(blocks["delay"]) is FmuBlock  # a unit delay is no feed-through block: outputs at t + dt


@pytest.mark.parametrize("label, text", LOOPS[1:], ids=[label for label, _ in LOOPS[1:]])
def test_every_block_fmu_passes_fmpys_validation(tmp_path, label, text):
    path = tmp_path / f"{label}.toml"
    path.write_text(text)
    for block in load_experiment(path).parts[0].simulation.blocks.values():
        if isinstance(block, PythonBlock):
            fmu = cached_fmu(fmu_form(block), FMU_DIR)
            assert validate_fmu(str(fmu)) == [], f"{label}: {block.name}"


def test_a_block_without_an_fmu_form_is_a_one_line_error(tmp_path):
    path = tmp_path / "noise.toml"
    path.write_text(forward(x("noise", "std = [0.1]")).replace('type = "noise"', 'type = "noise"\nfmu_form = true'))
    with pytest.raises(ConfigError) as caught:
        load_experiment(path)
    assert str(caught.value) == (f"{path}: blocks.x.fmu_form: block type 'noise' has no FMU form: its noise is numpy's "
                                 "PCG64 + ziggurat standard normals, not reproduced in C")
    # --fmu-form leaves a block without a form in Python, and fmu_form = false keeps one there
    blocks = load_experiment(path, ["blocks.x.fmu_form=false", "blocks.pid.fmu_form=false"], None, True)
    kinds = {name: type(b).__name__ for name, b in blocks.parts[0].simulation.blocks.items()}
    assert kinds == {"ref": "FeedthroughFmuBlock", "pid": "PID", "plant": "FmuBlock", "x": "Noise"}
    with pytest.raises(NoFmuForm, match="std > 0"):
        path.write_text(feedback(x("sensor", "std = [0.01]")))
        fmu_form(load_experiment(path).parts[0].simulation.blocks["x"])
    path.write_text(forward(x("unit_delay", "")).replace('plant = "examples/mass_spring_damper"',
                                                         'plant = "examples/mass_spring_damper"\nfmu_form = true'))
    with pytest.raises(ConfigError, match="blocks.plant.fmu_form: only built-in blocks"):
        load_experiment(path)


def test_discrete_definitions_are_checked():
    definition = fmu_form(PIDBlock("c", 1_000_000, PIDBlock.Parameters(kp=(1.0,))))
    names = {v.name for v in definition.variables}
    assert "internal_step" not in generate(definition).model_description and {"kp", "period", "anti_windup"} <= names
    with pytest.raises(DefinitionError, match="needs update_c and no derivatives_c"):
        replace(definition, derivatives_c="DX_integral = 0.0;")
    with pytest.raises(DefinitionError, match="update_c only applies"):
        replace(definition, integrator="rk4")
    with pytest.raises(DefinitionError, match="FMI 2.0 form only"):
        generate(definition, fmi_version=3)


def test_a_step_other_than_the_period_fails_with_the_fmus_reason():
    block = fmu_block(PIDBlock("c", 1_000_000, PIDBlock.Parameters(kp=(2.0,), ki=(1.0,))), FMU_DIR)
    block.setup()
    try:
        block.initialize(0.0)
        block.step(0.0, 1e-3)
        with pytest.raises(FmuError, match=r"fmi2DoStep returned error at t = 0.001 s: .*step 0.002.* differs from "
                                           r"the block's period 0.001"):
            block.step(1e-3, 2e-3)
    finally:
        block.terminate()
