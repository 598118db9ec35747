"""run.json's units: a generic block's outputs take the unit of what they feed, checked
against the units the FMU's own model description (read with fmpy) gives its variables."""

import json
from pathlib import Path

import fmpy

from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.running.runner import column_names, run_experiment

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def _fmu_units(experiment, block: str) -> dict[str, str]:
    description = fmpy.read_model_description(str(experiment.block(block).path))
    return {v.name: v.unit or "" for v in description.modelVariables}


def test_a_pid_loop_records_the_units_of_its_plant(tmp_path):
    experiment = load_experiment(EXPERIMENTS / "pid_mass_spring.toml", ["experiment.duration=0.01"])
    plant = _fmu_units(experiment, "plant")
    run_experiment(experiment, tmp_path / "run", show_progress=False)
    units = json.loads((tmp_path / "run" / "run.json").read_text())["units"]
    assert plant["force"] and units["controller.command"] == plant["force"]  # what the PID drives
    assert plant["position"] and units["reference.q"] == plant["position"]  # what the PID compares it with


def test_a_unit_that_nothing_gives_stays_empty(tmp_path):
    exp = tmp_path / "alone.toml"
    exp.write_text('[experiment]\nname = "alone"\nduration = 0.01\n'
                   '[blocks.wave]\ntype = "sinusoid"\nperiod = 0.001\n'
                   'params = { amplitude = [1.0], frequency = [5.0] }\n')
    _header, units, _first = column_names(load_experiment(exp))
    assert len(units) > 1 and all(u == "" for c, u in units.items() if c != "time")


def test_a_reference_gets_the_units_of_the_joints_it_drives():
    experiment = load_experiment(EXPERIMENTS / "cdrm8_adaptive_vs_pid.toml", ["experiment.duration=0.01"])
    _header, units, _first = column_names(experiment)
    plant = _fmu_units(experiment, "adaptive")
    assert all(units[f"reference.q[{k}]"] == plant[f"q[{k}]"] == "rad" for k in range(1, 9))


def _signals(experiment_file: Path, tmp_path: Path) -> dict[str, list[str]]:
    experiment = load_experiment(experiment_file, ["experiment.duration=0.002"])
    run_experiment(experiment, tmp_path / experiment_file.stem, show_progress=False)
    metadata = json.loads((tmp_path / experiment_file.stem / "run.json").read_text())
    return {f"{s['block']}.{s['port']}": s["elements"] for s in metadata["signals"]}


def test_run_json_names_each_element_in_the_robot_s_terms(tmp_path):
    """``signals[].elements``: a column ``block.port[k]``'s element by the robot's coordinate,
    cable or motor name (the robot of the block, or of the block it feeds); a generic signal
    with nothing to name it keeps its own element names."""
    from cdrm_cosim.family import load_model

    kntu, lcdr, cdrm, caroca = (load_model(name) for name in ("kntu", "lcdr", "cdrm8", "caroca"))
    named = _signals(EXPERIMENTS / "kntu_x_motion.toml", tmp_path)
    assert named["dynamic.pose"] == named["reference.q"] == kntu.dof_names == ["x_G", "y_G", "phi_G"]
    assert named["dynamic.cable_tension"] == kntu.cable_names
    named = _signals(EXPERIMENTS / "lcdr_circle.toml", tmp_path)
    assert named["disturbance.force"] == named["smc.position"] == lcdr.dof_names  # a source, by what it feeds
    named = _signals(EXPERIMENTS / "cdrm8_adaptive_vs_pid.toml", tmp_path)
    assert named["adaptive.q"] == cdrm.dof_names and named["adaptive.cable_tension"] == cdrm.cable_names
    assert named["adaptive_motor.motor_torque"] == [c.replace("cable", "motor") for c in cdrm.cable_names]
    named = _signals(EXPERIMENTS / "cdpr_caroca_figure_eight.toml", tmp_path)
    assert named["plant.pose"] == caroca.dof_names and named["plant.cable_tension"] == caroca.cable_names
    exp = tmp_path / "alone.toml"
    exp.write_text('[experiment]\nname = "alone"\nduration = 0.01\n'
                   '[blocks.wave]\ntype = "sinusoid"\nperiod = 0.001\n'
                   'params = { amplitude = [1.0, 2.0], frequency = [5.0] }\n')
    assert _signals(exp, tmp_path)["wave.q"] == ["q[1]", "q[2]"]
