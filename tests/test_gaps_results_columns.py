"""results.csv columns matched to their data by name: multi-element signals whose every
element has a known value (a sinusoid source with per-element parameters, and a joint-torque
plant FMU resting at a start pose whose elements all differ), read back column by column."""

import numpy as np
import pandas as pd
import pytest

from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.families.cdrm import model as cdrm
from cdrm_cosim.running.runner import run_experiment

Q0 = [0.11, -0.12, 0.13, -0.14, 0.15, -0.16, 0.17, -0.18]

EXPERIMENT = """
[experiment]
name = "columns"
duration = 0.01

[blocks.wave]
type = "sinusoid"
period = 0.001
params = {{ amplitude = [0.1, 0.2, 0.3, 0.4], frequency = [1.0, 2.0, 3.0, 4.0], offset = [10.0, 20.0, 30.0, 40.0] }}

[plant]
robot = "cdrm8"
fidelity = "joint-torque"
period = 0.001
start = {{ "gravity[3]" = 0.0, {q0} }}  # no gravity, no torque: the arm rests at q0

[outputs]
signals = ["wave.q", "wave.qd", "plant.q", "plant.cable_length"]
"""


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    directory = tmp_path_factory.mktemp("columns")
    path = directory / "columns.toml"
    path.write_text(EXPERIMENT.format(q0=", ".join(f'"q0[{i + 1}]" = {v}' for i, v in enumerate(Q0))))
    assert run_experiment(load_experiment(path), directory / "run", show_progress=False).status == "complete"
    return pd.read_csv(directory / "run" / "results.csv")


def test_every_element_of_a_source_is_in_its_named_column(table):
    time = table["time"].to_numpy()
    np.testing.assert_allclose(time, np.arange(11) * 1e-3, atol=1e-15)
    for i, (amplitude, frequency, offset) in enumerate(zip((0.1, 0.2, 0.3, 0.4), (1.0, 2.0, 3.0, 4.0),
                                                           (10.0, 20.0, 30.0, 40.0)), start=1):
        omega = 2 * np.pi * frequency
        np.testing.assert_allclose(table[f"wave.q[{i}]"], offset + amplitude * np.sin(omega * time), rtol=1e-14)
        np.testing.assert_allclose(table[f"wave.qd[{i}]"], omega * amplitude * np.cos(omega * time), rtol=1e-12)


def test_every_element_of_an_fmu_output_is_in_its_named_column(table):
    """q[i] equals the start value q0[i] for each i, and cable_length[c] equals the
    controller-side model's length of cable c at q0 (an independent computation)."""
    robot = cdrm.load_robot("cdrm8")
    lengths = robot.cable_lengths(np.array(Q0))
    assert len(set(np.round(lengths, 6))) == robot.n_cables  # every element distinct
    for i, value in enumerate(Q0, start=1):
        np.testing.assert_allclose(table[f"plant.q[{i}]"], value, atol=1e-12)
    for c, length in enumerate(lengths, start=1):
        np.testing.assert_allclose(table[f"plant.cable_length[{c}]"], length, rtol=1e-9)
    # the header names exactly these columns, in port order
    assert list(table.columns) == (["time"] + [f"wave.q[{i}]" for i in range(1, 5)] + [f"wave.qd[{i}]" for i in range(1, 5)]
                                   + [f"plant.q[{i}]" for i in range(1, 9)]
                                   + [f"plant.cable_length[{c}]" for c in range(1, 13)])
