"""The CDRM split plant (drive FMU + arm FMU) coupled by the orchestrator against the
monolithic motor-cable FMU on the same motor torques: the coupling error shrinks with the
communication step, for Jacobi and Gauss-Seidel."""

import numpy as np
import pandas as pd
import pytest

from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.running.runner import run_experiment

EXPERIMENT = """
connections = ["torque.q -> plant.motor_torque"]

[experiment]
name = "split_coupling"
duration = 0.3
coupling = "{coupling}"

[plant]
robot = "cdrm8"
fidelity = "{fidelity}"
period = {period}
start = {{ "gravity[3]" = 0.0 }}   # no gravity: the arm moves with the motors instead of collapsing

[blocks.torque]
type = "sinusoid"
period = {period}
# k_t·t_min holds the pretension; a 2 Hz ripple on every motor moves the arm
params = {{ offset = [0.02], amplitude = [0.004, -0.003, 0.002, 0.003, -0.004, 0.001, 0.002, 0.003, -0.002, 0.001, 0.004, -0.003], frequency = [2.0], phase = [0.0], size = 12 }}

[outputs]
signals = ["plant.q", "plant.cable_tension"]
"""


def _q(tmp_path, fidelity, coupling, period):
    path = tmp_path / f"{fidelity}_{coupling}_{period}.toml"
    path.write_text(EXPERIMENT.format(fidelity=fidelity, coupling=coupling, period=period))
    out = tmp_path / path.stem
    assert run_experiment(load_experiment(path), out, show_progress=False).status == "complete"
    table = pd.read_csv(out / "results.csv")
    return table[[f"plant.q[{i}]" for i in range(1, 9)]].to_numpy(), table


@pytest.mark.parametrize("coupling", ["jacobi", "gauss-seidel"])
def test_split_pair_converges_to_the_monolithic_plant(tmp_path, coupling):
    differences = []
    for period in (0.001, 0.0005, 0.00025):
        mono, _ = _q(tmp_path, "motor-cable", coupling, period)
        split, table = _q(tmp_path, "split", coupling, period)
        assert split.shape == mono.shape
        differences.append(np.abs(split - mono).max())
    motion = np.abs(mono).max()
    print(f"\n{coupling}: max |q_split - q_motor_cable| over 0.3 s for steps 1, 0.5, 0.25 ms: "
          + ", ".join(f"{d:.3e} rad" for d in differences) + f" (motion {motion:.3f} rad)")
    assert motion > 1e-3  # the arm did move
    assert differences[0] > differences[1] > differences[2]
    assert differences[2] < 0.05 * motion


def test_gauss_seidel_is_less_accurate_than_jacobi_here_because_the_split_pair_runs_ahead(tmp_path):
    """Why Gauss-Seidel has the larger error (docs/fmus.md, "Split coupling: why
    Gauss-Seidel is not more accurate here"): over the first 0.1 s the error is mostly a time
    shift, q_split(t) ≈ q_mono(t + lead). Jacobi's pair already runs ≈ 1.9 steps ahead; under
    Gauss-Seidel the arm (stepped after the drive) reads the payout at t + h instead of t,
    which moves it ≈ 1.3 steps further ahead, so the two effects add."""
    for period in (0.001, 0.0005):
        mono, table = _q(tmp_path, "motor-cable", "jacobi", period)
        time = table["time"].to_numpy()
        early = time <= 0.1 + 1e-12
        velocity = np.gradient(mono, time, axis=0)[early]
        worst, lead = {}, {}
        for coupling in ("jacobi", "gauss-seidel"):
            error = _q(tmp_path, "split", coupling, period)[0] - mono
            worst[coupling] = np.abs(error).max()
            shift = error[early]
            lead[coupling] = (shift * velocity).sum() / (velocity**2).sum() / period  # in steps
            assert np.abs(shift - lead[coupling] * period * velocity).max() < 0.4 * np.abs(shift).max()
        print(f"\nstep {period * 1e3:g} ms: max error jacobi {worst['jacobi']:.3e}, gauss-seidel "
              f"{worst['gauss-seidel']:.3e} rad; lead {lead['jacobi']:.2f}, {lead['gauss-seidel']:.2f} steps")
        assert worst["gauss-seidel"] > 1.1 * worst["jacobi"]
        assert 1.0 < lead["jacobi"] < 3.0
        assert 0.8 < lead["gauss-seidel"] - lead["jacobi"] < 2.0
