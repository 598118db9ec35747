"""The generic blocks whose step is one numba kernel (saturation, linear, unit_delay, quantizer,
noise, latency, sample_hold; the sensor shares their delay and rounding): each block stepped through
its kernel gives bit for bit what numpy's own operations give for the same inputs (``np.clip``,
``u * factor + offset``, σ times numpy's normal draws plus u, ``resolution * floor(u / resolution + 0.5)``, a ring of past samples,
a sample every M steps), including the edge values where implementations part (±0.0 against a
bound of the other sign, NaN, ±inf, values equal to a bound); and a loop made of them runs in
the compiled tick loop with no step called back into Python, byte-identical to the Python loop."""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np
import pytest

import cdrm_cosim
import cdrm_cosim.blocks.generic  # noqa: F401  (registers the block types)
from cdrm_cosim.blocks.python_block import BLOCK_TYPES
from plant_models.datafiles import from_table

EDGES = np.array([0.0, -0.0, np.nan, np.inf, -np.inf, 1.0, -1.0, 0.5, -0.5, 2.5, -2.5, 1e300, -1e-300])


def _block(type_name: str, params: dict, period_ns: int = 1_000_000):
    """A block as the orchestrator makes one, set up (its ports allocated)."""
    cls = BLOCK_TYPES[type_name]
    block = cls("b", period_ns, from_table(cls.Parameters, params, Path("t.toml"), "blocks.b.params"))
    block.setup()
    return block


def _inputs(n: int, steps: int, seed: int = 0) -> np.ndarray:
    """``steps`` input vectors of n elements: random values with the edge values mixed in."""
    rng = np.random.default_rng(seed)
    values = rng.normal(scale=3.0, size=(steps, n))
    mask = rng.random((steps, n)) < 0.3
    values[mask] = rng.choice(EDGES, size=mask.sum())
    return values


def _stepped(block, inputs: np.ndarray) -> np.ndarray:
    block.initialize(0.0)
    out = []
    for k, u in enumerate(inputs):
        block.inputs["u"][:] = u
        block.step(k * 1e-3, 1e-3)
        out.append(block.outputs["y"].copy())
    return np.array(out)


def _bitwise(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def test_saturation_is_numpys_clip_bit_for_bit():
    lower, upper = [-1.0, 0.0, -0.0, -1e300], [1.0, 0.5, 0.0, 2.5]
    inputs = _inputs(4, 4000)
    expected = np.array([np.clip(u, lower, upper) for u in inputs])
    assert _bitwise(_stepped(_block("saturation", {"lower": lower, "upper": upper}), inputs), expected)


def test_linear_is_numpys_multiply_then_add():
    factor, offset = [2.0, -0.5, 1e-3], [0.5, -0.0, 3.0]
    inputs = _inputs(3, 4000, 1)
    expected = np.array([np.add(np.multiply(u, factor), offset) for u in inputs])
    assert _bitwise(_stepped(_block("linear", {"factor": factor, "offset": offset}), inputs), expected)


def test_quantizer_is_numpys_rounding():
    resolution = [0.1, 1e-4, 2.5]
    inputs = _inputs(3, 4000, 2)
    expected = np.array([np.floor(np.divide(u, resolution) + 0.5) * resolution for u in inputs])
    assert _bitwise(_stepped(_block("quantizer", {"resolution": resolution}), inputs), expected)


def test_noise_is_numpys_draws_times_std_plus_u():
    """The kernel draws from the block's own PCG64 generator as numpy's ``standard_normal``
    does (n per step, element order): y = σ w + u against a generator of the same seed."""
    std, seed = [0.5, 0.0, 2.0], 11
    inputs = _inputs(3, 3000, 6)
    rng, w = np.random.Generator(np.random.PCG64(seed)), np.zeros(3)
    expected = []
    for u in inputs:
        rng.standard_normal(out=w)
        expected.append(np.add(np.multiply(std, w), u))
    assert _bitwise(_stepped(_block("noise", {"std": std, "seed": seed}), inputs), np.array(expected))


@pytest.mark.parametrize("periods", [0, 1, 3])
def test_latency_returns_the_sample_from_n_steps_ago(periods):
    """The step at t outputs y(t + dt) = u(t − (N − 1) dt): after step k, u_(k−N+1)."""
    initial = [0.25, -1.0]
    inputs = _inputs(2, 500, 3)
    past = deque([np.array(initial)] * max(periods - 1, 0))
    expected = []
    for u in inputs:
        past.append(u.copy())
        expected.append(past.popleft())
    assert _bitwise(_stepped(_block("latency", {"periods": periods, "initial": initial}), inputs), np.array(expected))


def test_unit_delay_outputs_the_last_input():
    inputs = _inputs(3, 500, 4)
    assert _bitwise(_stepped(_block("unit_delay", {"initial": [0.0], "size": 3}), inputs), inputs)


@pytest.mark.parametrize("decimation", [1, 4])
def test_sample_hold_takes_every_mth_sample(decimation):
    inputs = _inputs(2, 400, 5)
    expected = np.array([inputs[k - k % decimation] for k in range(len(inputs))])
    assert _bitwise(_stepped(_block("sample_hold", {"decimation": decimation, "initial": [7.0], "size": 2}), inputs), expected)


def test_a_loop_of_these_blocks_runs_compiled_with_no_call_back(tmp_path):
    """A sinusoid through linear → noise → latency → sample_hold → quantizer → saturation → unit_delay:
    every step compiled (the compiled loop calls nothing back), and the results the Python
    loop's, byte for byte."""
    experiment = tmp_path / "chain.toml"
    experiment.write_text('''
connections = ["source.q -> gain.u", "gain.y -> noisy.u", "noisy.y -> late.u", "late.y -> hold.u", "hold.y -> steps.u",
               "steps.y -> clip.u", "clip.y -> delay.u"]
[experiment]
name = "chain"
duration = 0.5
[blocks.source]
type = "sinusoid"
period = 0.001
params = { amplitude = [1.0, 2.0], frequency = [3.0, 5.0] }
[blocks.gain]
type = "linear"
period = 0.001
params = { factor = [2.0, -1.5], offset = [0.1, 0.0] }
[blocks.noisy]
type = "noise"
period = 0.001
params = { std = [0.05, 0.1], seed = 3 }
[blocks.late]
type = "latency"
period = 0.001
params = { periods = 3, initial = [0.0], size = 2 }
[blocks.hold]
type = "sample_hold"
period = 0.001
params = { decimation = 2, initial = [0.0], size = 2 }
[blocks.steps]
type = "quantizer"
period = 0.001
params = { resolution = [0.25], size = 2 }
[blocks.clip]
type = "saturation"
period = 0.001
params = { lower = [-1.0], upper = [1.5], size = 2 }
[blocks.delay]
type = "unit_delay"
period = 0.001
params = { initial = [0.0], size = 2 }
[outputs]
signals = ["gain.y", "noisy.y", "late.y", "hold.y", "steps.y", "clip.y", "delay.y"]
''')
    from cdrm_cosim.loading.experiment import load_experiment

    simulation = load_experiment(experiment).parts[0].simulation
    simulation.setup()
    try:
        simulation.run(500 * simulation.tick_ns)
        assert [name for name, block in simulation.blocks.items() if block.compiled_step() is None] == []
    finally:
        simulation.terminate()
    assert simulation.compiled_ticks == 500
    compiled = cdrm_cosim.run(experiment, out=tmp_path / "compiled", jobs=1)
    python = cdrm_cosim.run(experiment, set={"experiment.compiled_loop": False}, out=tmp_path / "python", jobs=1)
    assert (tmp_path / "compiled/results.csv").read_bytes() == (tmp_path / "python/results.csv").read_bytes()
    assert np.abs(compiled.results["clip.y[2]"]).max() > 1.0  # the chain moves and the bounds bind
