"""The generic CDPR split plant (the shared drive FMU, one drive per drive of the file, and
the platform FMU) coupled by the orchestrator, for the LCDR written as a generic file (three
drives carrying a parallel pair each), on open-loop motor torques: the same as the LCDR
family's own split pair, and the difference from the monolithic winch FMU shrinking with the
communication step. (At these drives — 1.25 kg reflected on a cable of ~1.7e5 N/m — the
Jacobi exchange at 1 ms is far from the monolithic plant for both families: 0.49 against a
motion of 5.4e-3; 0.15 at 0.5 ms, 0.024 at 0.25 ms.)"""

import numpy as np
import pandas as pd

from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.family import load_model
from cdrm_cosim.running.runner import run_experiment

EXPERIMENT = """
connections = ["torque.q -> plant.motor_torque"]

[experiment]
name = "cdpr_split_coupling"
duration = 0.3
coupling = "{coupling}"

[plant]
robot = "{robot}"
fidelity = "{fidelity}"
period = {period}

[blocks.torque]
type = "sinusoid"
period = {period}
# k_t times each drive's load holding home (the model's statics), and a 3 Hz ripple
params = {{ offset = {offset}, amplitude = [0.004, -0.003, 0.002, 0.003, -0.004, 0.002], frequency = [3.0], phase = [0.0], size = 6 }}

[outputs]
signals = ["plant.position", "plant.orientation"]
"""


def _holding_torques() -> list[float]:
    robot = load_model("lcdr_generic")
    q = robot.home_pose
    tension = robot.allocate(q, robot.gravity_force(q)).tension
    return [float(robot.drive.cable_per_motor_angle * tension[list(cables)].sum()) for cables in robot.drives]


def _pose(tmp_path, fidelity, coupling, period, robot="lcdr_generic"):
    path = tmp_path / f"{robot}_{fidelity}_{coupling}_{period}.toml"
    path.write_text(EXPERIMENT.format(robot=robot, fidelity=fidelity, coupling=coupling, period=period,
                                      offset=_holding_torques()))
    out = tmp_path / path.stem
    assert run_experiment(load_experiment(path), out, show_progress=False).status == "complete"
    table = pd.read_csv(out / "results.csv")
    return table[[f"plant.{name}[{i}]" for name in ("position", "orientation") for i in (1, 2, 3)]].to_numpy()


def test_split_pair_is_the_lcdr_split_pair(tmp_path):
    own = _pose(tmp_path, "split", "jacobi", 0.0005, robot="lcdr")
    generic = _pose(tmp_path, "split", "jacobi", 0.0005)
    assert np.abs(generic - own).max() < 1e-9 * np.abs(own).max()


def test_split_pair_converges_to_the_winch_plant(tmp_path):
    differences, moved = [], 0.0
    for period in (0.0005, 0.00025):
        mono = _pose(tmp_path, "winch", "jacobi", period)
        split = _pose(tmp_path, "split", "jacobi", period)
        differences.append(np.abs(mono - split).max())
        moved = max(moved, np.abs(mono - mono[0]).max())
    print(f"\nlcdr_generic split vs winch (Jacobi), steps 0.5 and 0.25 ms: {differences[0]:.2e}, {differences[1]:.2e} "
          f"(motion {moved:.2e})")
    assert moved > 1e-3
    assert differences[1] < 0.5 * differences[0]
