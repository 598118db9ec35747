"""Malformed experiment files: each is refused before anything runs, with one line naming
the file, the key and the reason, and exit code 2."""

import json
import subprocess
import sys

import pytest

from cdrm_cosim import cli

GOOD = """
connections = ["ref.q -> pid.reference", "plant.position -> pid.measurement", "pid.command -> plant.force"]

[experiment]
name = "good"
duration = 0.1

[blocks.ref]
type = "quintic"
period = 0.001
params = { start = [0.1], end = [0.0], duration = 0.05 }

[blocks.pid]
type = "pid"
period = 0.001
params = { kp = [50.0], ki = [1.0], kd = [1.0] }

[blocks.plant]
plant = "examples/mass_spring_damper"
period = 0.001
start = { x0 = 0.1 }
"""

# (name, text replaced, replacement, fragment of the expected message)
CASES = [
    ("unknown top-level key", "[experiment]", "colour = 3\n[experiment]", "colour: unknown key"),
    ("unknown experiment key", 'name = "good"', 'name = "good"\nspeed = 2', "experiment.speed: unknown key"),
    ("missing name", 'name = "good"\n', "", "experiment.name: missing required key"),
    ("negative duration", "duration = 0.1", "duration = -1.0", "experiment.duration: must be > 0"),
    ("duration as text", "duration = 0.1", 'duration = "long"', "experiment.duration: must be a number"),
    ("bad coupling", "duration = 0.1", 'duration = 0.1\ncoupling = "magic"', "experiment.coupling: must be one of"),
    ("unknown block type", 'type = "pid"', 'type = "pidd"', "blocks.pid.type: unknown block type 'pidd'"),
    ("block without kind", 'type = "quintic"\n', "", "blocks.ref: needs exactly one of"),
    ("block with two kinds", 'type = "pid"', 'type = "pid"\nfmu = "x.fmu"', "blocks.pid: needs exactly one of"),
    ("missing FMU file", 'plant = "examples/mass_spring_damper"', 'fmu = "nowhere.fmu"', "blocks.plant.fmu: file not found"),
    ("unknown plant", 'plant = "examples/mass_spring_damper"', 'plant = "examples/pendulum"', "blocks.plant.plant: unknown plant"),
    ("unknown FMU variable", "start = { x0 = 0.1 }", "start = { x9 = 0.1 }", "no variable named 'x9'"),
    ("bad block parameter", "kp = [50.0]", "kp = [50.0], kq = [1.0]", "blocks.pid.params.kq: unknown key"),
    ("parameter of wrong type", "kp = [50.0]", 'kp = "high"', "blocks.pid.params.kp: must be a list of numbers"),
    ("zero period", "period = 0.001\nparams = { kp", "period = 0.0\nparams = { kp", "blocks.pid.period: must be > 0"),
    ("period not in whole ns", "period = 0.001\nparams = { kp", "period = 1e-10\nparams = { kp", "not a whole number of nanoseconds"),
    ("rates not multiples", "period = 0.001\nparams = { kp", "period = 0.0015\nparams = { kp", "not integer multiples"),
    ("connection without arrow", '"ref.q -> pid.reference"', '"ref.q pid.reference"', "connections[0]: expected 'source.port -> target.port'"),
    ("connection to missing block", '"ref.q -> pid.reference"', '"ref.q -> pdi.reference"', "connections[0]: no block named 'pdi'"),
    ("connection to missing port", '"ref.q -> pid.reference"', '"ref.q -> pid.setpoint"', "block 'pid' has no input 'setpoint'"),
    ("connection from an input", '"ref.q -> pid.reference"', '"pid.reference -> pid.reference"', "block 'pid' has no output 'reference'"),
    ("input driven twice", '"ref.q -> pid.reference"', '"ref.q -> pid.reference", "ref.qd -> pid.reference"', "already driven by"),
    ("size mismatch", "start = [0.1], end = [0.0]", "start = [0.1, 0.0], end = [0.0, 0.0]", "size mismatch"),
    ("algebraic loop", '"pid.command -> plant.force"', '"pid.command -> plant.force", "pid.command -> sat.u", "sat.y -> pid.measurement"',
     "algebraic loop"),
    ("event for missing block", "[blocks.ref]", "[[events]]\ntime = 0.05\ntarget = \"ghost.k\"\nvalue = 1.0\n\n[blocks.ref]",
     "events[0].target: no block named 'ghost'"),
    ("event off the tick", "[blocks.ref]", "[[events]]\ntime = 0.0505\ntarget = \"plant.k\"\nvalue = 1.0\n\n[blocks.ref]",
     "not on the base tick"),
    ("event on a driven input", "[blocks.ref]", "[[events]]\ntime = 0.05\ntarget = \"plant.force\"\nvalue = 1.0\n\n[blocks.ref]",
     "events[0].target: input plant.force is driven by"),
    ("unknown output signal", "[blocks.ref]", '[outputs]\nsignals = ["plant.height"]\n\n[blocks.ref]', "outputs.signals[0]: no output 'plant.height'"),
    ("zero decimation", "[blocks.ref]", "[outputs]\ndecimation = 0\n\n[blocks.ref]", "outputs.decimation: must be > 0"),
    ("interval off the tick", "[blocks.ref]", "[outputs]\ninterval = 0.0015\n\n[blocks.ref]",
     "outputs.interval: must be a multiple of the base tick"),
    ("interval and decimation", "[blocks.ref]", "[outputs]\ninterval = 0.002\ndecimation = 2\n\n[blocks.ref]",
     "outputs.interval: give either interval or decimation"),
    ("bad TOML", "[blocks.pid]", "[blocks.pid", "invalid TOML"),
    ("renamed unknown output", "[blocks.ref]", '[outputs]\nsignals = ["plant.height as plant.h"]\n\n[blocks.ref]',
     "outputs.signals[0]: no output 'plant.height'"),
    ("renamed to nothing", "[blocks.ref]", '[outputs]\nsignals = ["pid.command as force"]\n\n[blocks.ref]',
     "outputs.signals[0]: expected 'block.port', got 'force'"),
    ("limit on the port's own name once renamed", "[blocks.ref]",
     '[outputs]\nsignals = ["pid.command as pid.force"]\n\n[limits]\n"pid.command" = [-1.0, 1.0]\n\n[blocks.ref]',
     "limits.pid.command: 'pid.command' is not a recorded output"),
]


def _write(tmp_path, name, old, new):
    assert old in GOOD, name
    text = GOOD.replace(old, new, 1)
    if name == "algebraic loop":
        text = text.replace('"plant.position -> pid.measurement", ', "")
        text += '\n[blocks.sat]\ntype = "saturation"\nperiod = 0.001\nparams = { lower = [-1.0], upper = [1.0] }\n'
    path = tmp_path / "exp.toml"
    path.write_text(text)
    return path


def test_the_good_file_validates(tmp_path, capsys):
    path = tmp_path / "exp.toml"
    path.write_text(GOOD)
    assert cli.main(["validate", str(path)]) == 0
    assert "ok" in capsys.readouterr().out


@pytest.mark.parametrize("name, old, new, fragment", CASES, ids=[c[0] for c in CASES])
def test_malformed_experiment_is_one_line_error(tmp_path, capsys, name, old, new, fragment):
    path = _write(tmp_path, name, old, new)
    assert cli.main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err
    assert str(path) in err
    assert fragment in err


def test_run_refuses_bad_file_with_exit_code_2_and_no_traceback(tmp_path):
    path = _write(tmp_path, "unknown block type", 'type = "pid"', 'type = "pidd"')
    done = subprocess.run([sys.executable, "-m", "cdrm_cosim.cli", "run", str(path), "--out", str(tmp_path / "r")],
                          capture_output=True, text=True)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr and done.stderr.strip().count("\n") == 0
    assert not (tmp_path / "r").exists()  # nothing ran


def test_set_overrides_a_value(tmp_path):
    path = tmp_path / "exp.toml"
    path.write_text(GOOD)
    done = subprocess.run([sys.executable, "-m", "cdrm_cosim.cli", "run", str(path), "--out", str(tmp_path / "r"),
                           "--set", "experiment.duration=0.05", "--no-figures"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert len((tmp_path / "r" / "results.csv").read_text().splitlines()) == 1 + 51


CDRM = """
connections = ["controller.command -> plant.tau", "plant.q -> controller.measurement"]
[experiment]
name = "cdrm"
duration = 0.01
[plant]
robot = "cdrm8"
fidelity = "joint-torque"
period = 0.001
[blocks.controller]
type = "pid"
period = 0.001
params = { kp = [1.0], size = 8 }
"""


@pytest.mark.parametrize("variants, level, fragment", [
    ("", "ideal-cable", "--fidelity: level 'ideal-cable' is not declared by this experiment (declared: joint-torque)"),
    ("[variants.joint-torque]\n[variants.ideal-cable]\n", "ideal-cable",
     "connections[0]: block 'plant' has no input 'tau' (inputs: tension)"),
    ("[variants.joint-torque]\n[variants.split]\n", "split", "plant 'plant' at this fidelity has no input 'tau'"),
    ("[variants.joint-torque]\n[variants.rigid]\n", "rigid", "plant.fidelity: unknown fidelity 'rigid' for a cdrm robot"),
    ("[variants.ideal-cable]\n", None, "plant.fidelity: level 'joint-torque' has no [variants] table"),
    ("[variants.joint-torque]\ndrop = ['nothing']\n", None, "variants.joint-torque.drop[0]: no block named 'nothing'"),
    ("[variants.joint-torque]\nlike = 'split'\n", None, "variants.joint-torque.like: no variant 'split'"),
    ("[variants.joint-torque]\nlike = 'x'\n[variants.x]\nlike = 'joint-torque'\n", None,
     "variants.joint-torque.like: a cycle"),
])
def test_fidelity_levels_are_declared_and_each_is_checked(tmp_path, capsys, variants, level, fragment):
    path = tmp_path / "cdrm.toml"
    path.write_text(CDRM + variants)
    args = ["validate", str(path)] + (["--fidelity", level] if level else [])
    assert cli.main(args) == 2
    error = capsys.readouterr().err
    assert fragment in error and error.count("\n") == 1


def test_fidelity_flag_on_an_experiment_without_robot_plant(tmp_path, capsys):
    path = tmp_path / "no_plant.toml"
    path.write_text(CDRM.replace('[plant]\nrobot = "cdrm8"\nfidelity = "joint-torque"\nperiod = 0.001\n', "")
                    .replace('connections = ["controller.command -> plant.tau", "plant.q -> controller.measurement"]', ""))
    assert cli.main(["validate", str(path), "--fidelity", "split"]) == 2
    assert "--fidelity: the experiment has no robot plant" in capsys.readouterr().err


def test_variant_drops_blocks_with_their_connections_signals_and_report(tmp_path):
    """A variant's ``drop`` removes the block and everything naming it; ``blocks`` and
    ``connections`` add to the file; the file's plants run at the chosen level."""
    from cdrm_cosim.loading.experiment import load_experiment

    path = tmp_path / "v.toml"
    path.write_text((CDRM + """
[blocks.extra]
type = "saturation"
period = 0.001
params = { lower = [-1.0], upper = [1.0], size = 8 }
[outputs]
signals = ["plant.q", "extra.y"]
[[events]]
time = 0.005
target = "extra.lower"
value = -0.5
[variants.joint-torque]
connections = ["controller.command -> plant.tau"]
[variants.ideal-cable]
drop = ["extra"]
connections = ["allocator.tension -> plant.tension", "controller.command -> allocator.tau",
               "plant.q -> allocator.q", "plant.qd -> allocator.qd"]
blocks.allocator = { type = "tension_allocator", period = 0.001, params = { robot = "cdrm8" } }
""").replace('connections = ["controller.command -> plant.tau", ', 'connections = ["plant.q -> extra.u", '))
    base = load_experiment(path)
    assert base.fidelity == "joint-torque" and base.levels == ("joint-torque", "ideal-cable")
    wired = load_experiment(path, fidelity="ideal-cable")
    blocks = {name for part in wired.parts for name in part.simulation.blocks}
    assert blocks == {"plant", "controller", "allocator"}
    assert [s.label for s in wired.signals] == ["plant"]
    assert wired.table["plant"]["fidelity"] == "ideal-cable" and "variants" not in wired.table
    assert not wired.table["events"]
    # --set wins over what the level's variant sets
    changed = load_experiment(path, ['blocks.allocator.params.method="qp"'], fidelity="ideal-cable")
    assert changed.block("allocator").params.method == "qp"


def test_two_named_plants_in_one_experiment(tmp_path):
    path = tmp_path / "two.toml"
    path.write_text(CDRM.replace("[plant]", "[plants.left]").replace("plant.", "left.")
                    + '\n[plants.right]\nrobot = "cdrm8"\nfidelity = "split"\nperiod = 0.001\n')
    from cdrm_cosim.loading.experiment import load_experiment

    experiment = load_experiment(path)
    blocks = {name for part in experiment.parts for name in part.simulation.blocks}
    assert {"left", "right_drive", "right_arm", "controller"} == blocks
    assert {("right_arm", "q", "right"), ("right_arm", "q", "right_arm")} & {s[:3] for s in experiment.signals}


def test_a_recorded_output_takes_the_name_it_is_given(tmp_path):
    """``"block.port as label.name"`` names the columns (a disturbance source's ``q`` as its
    force); the unit, [limits] and run.json's signals follow the new name."""
    path = tmp_path / "renamed.toml"
    path.write_text(GOOD.replace("[blocks.ref]", '[outputs]\nsignals = ["ref.q", "pid.command as push.force"]\n\n'
                                 '[limits]\n"push.force" = [-1.0, 1.0]\n\n[blocks.ref]', 1))
    out = tmp_path / "run"
    assert cli.main(["run", str(path), "--out", str(out), "--no-figures"]) == 1  # the PID pushes harder than 1 N
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert header == ["time", "ref.q", "push.force"]
    metadata = json.loads((out / "run.json").read_text())
    assert metadata["units"]["push.force"] == "N"  # the unit of plant.force, which it drives
    assert {"block": "push", "port": "force", "columns": ["push.force"], "elements": ["force"]} in metadata["signals"]
    assert (metadata["violation"]["block"], metadata["violation"]["port"]) == ("push", "force")
