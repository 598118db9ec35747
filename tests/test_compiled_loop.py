"""The compiled tick loop changes nothing: every shipped experiment, at every level it declares
and with both couplings, writes the same results.csv byte for byte with ``compiled_loop`` on
and off (short runs). The default run covers each experiment at its default level with
Jacobi (but a generic robot's figure-eight experiment, whose rest-to-rest twin has the same
blocks); the other levels and Gauss-Seidel are marked slow."""

import json
from pathlib import Path

import pytest

from cdrm_cosim import cli
from cdrm_cosim.blocks.fmu_block import FmuBlock
from cdrm_cosim.errors import StopRequested
from cdrm_cosim.loading.experiment import load_experiment
from cdrm_cosim.orchestrator.simulation import Simulation
from plant_models.fmugen import PlantDefinition, State, Variable, build_fmu
from test_shipped_experiments import twin_in_default_run

EXPERIMENTS = sorted((Path(__file__).resolve().parents[1] / "experiments").glob("*.toml"))
COUPLINGS = ("jacobi", "gauss-seidel")


def _cases():
    cases = []
    for path in EXPERIMENTS:
        experiment = load_experiment(path)
        others = [level for level in experiment.levels if level != experiment.fidelity]
        for level in [None] + others:  # None: the default level
            for coupling in COUPLINGS:
                fast = level is None and coupling == "jacobi" and not twin_in_default_run(path)
                marks = () if fast else (pytest.mark.slow,)
                cases.append(pytest.param(path, level, coupling, marks=marks,
                                          id=f"{path.stem}-{level or 'default'}-{coupling}"))
    return cases


def run(out: Path, path: Path, level: str | None, coupling: str, compiled: bool, duration: float) -> Path:
    args = ["run", str(path), "--out", str(out), "--no-figures", "--jobs", "1",
            "--set", f"experiment.duration={duration}", "--set", f"experiment.coupling={coupling}",
            "--set", f"experiment.compiled_loop={'true' if compiled else 'false'}"]
    assert cli.main(args + (["--fidelity", level] if level else [])) == 0
    return out


@pytest.mark.parametrize("path, level, coupling", _cases())
def test_results_are_byte_identical_with_and_without_the_compiled_loop(tmp_path, path, level, coupling):
    duration = 0.2 if level is None and coupling == "jacobi" else 0.5
    python = run(tmp_path / "python", path, level, coupling, False, duration)
    compiled = run(tmp_path / "compiled", path, level, coupling, True, duration)
    assert json.loads((python / "run.json").read_text())["status"] == "complete"
    assert (compiled / "results.csv").read_bytes() == (python / "results.csv").read_bytes()


def test_the_compiled_loop_takes_the_ticks_it_can():
    """pid_mass_spring (quintic, pid, an FMU) in one call: every tick but the final one in the
    compiled loop, the first 64 with the PID's Python step called back (its first step sets its
    previous measurement; its kernel is offered from the second on); without the switch none."""
    path = next(p for p in EXPERIMENTS if p.stem == "pid_mass_spring")
    for switch, expected in (("true", 500), ("false", 0)):
        simulation = load_experiment(path, ["experiment.duration=0.5", f"experiment.compiled_loop={switch}"]).parts[0].simulation
        simulation.setup()
        try:
            simulation.run(500 * simulation.tick_ns)
        finally:
            simulation.terminate()
        assert simulation.compiled_ticks == expected


@pytest.mark.parametrize("name, level", [("kntu_generic_pd", "winch"), ("cdpr_cogiro_rest_to_rest", "winch"),
                                         ("cdpr_spatial8_adaptive", None), ("cdpr_spatial8_pd", "split"),
                                         ("cdpr_nist_robocrane_rest_to_rest", "sag"),
                                         ("cdpr_stadium_camera4_circle", "winch"), ("cdrm8_adaptive_vs_pid", None)])
def test_the_loops_run_compiled(name, level):
    """The generic controllers, the closed-form allocations (direct, null space, polygon), the
    motor and tension loops and the sources have compiled steps, and so have the CDRM's adaptive
    controller, recursive allocation and cable state: in every loop of the experiment every
    tick but the final one runs in the compiled loop, after at most the first 64 (a block whose
    first step prepares its kernel)."""
    path = next(p for p in EXPERIMENTS if p.stem == name)
    for part in load_experiment(path, ["experiment.duration=0.5"], level).parts:
        simulation = part.simulation
        simulation.setup()
        try:
            simulation.run(500 * simulation.tick_ns)
        finally:
            simulation.terminate()
        assert 500 - 64 <= simulation.compiled_ticks <= 500, part.name


def test_a_stop_inside_a_compiled_stretch_ends_as_in_python(tmp_path):
    """An all-Real FMU asking to stop at 0.1 s (fmi2DoStep: discard, terminated): the compiled
    loop raises the same StopRequested at the same tick, after the same ticks recorded."""
    stopping = PlantDefinition(
        name="Stopping", variables=(Variable("stop_at", "parameter", "fixed", "s", 0.1), Variable("y", "output")),
        states=(State("x"),), derivatives_c="DX_x = 1.0;", outputs_c="Y_y = X_x;", internal_step=1e-3,
        terminate_when_c='if (t >= P_stop_at - 1e-9) {\n    snprintf(msg, FMUGEN_MSG_LEN, "stop_at reached"); return 1;\n}')
    path = build_fmu(stopping, tmp_path)
    ends = []
    for compiled in (True, False):
        block = FmuBlock("plant", 1_000_000, path)
        simulation = Simulation([block], [], compiled_loop=compiled)
        seen = []

        class Times:
            def observe(self, t_ns):
                seen.append((t_ns, float(block.outputs["y"][0])))

            def recorded_arrays(self):
                return [block.output_buffer]

            def records_at(self, t_ns):
                return t_ns == t_ns

            def record_rows(self, t_ns, values):
                seen.extend(zip(t_ns.tolist(), values[:, 0].tolist()))

        simulation.setup()
        try:
            with pytest.raises(StopRequested) as stop:
                simulation.run(500_000_000, [Times()])
        finally:
            simulation.terminate()
        ends.append((stop.value.time_s, stop.value.reason, simulation.t_ns, seen, simulation.compiled_ticks > 0))
    assert ends[0][:4] == ends[1][:4] and ends[0][0] == pytest.approx(0.1)
    assert ends[0][4] and not ends[1][4]


class _Failure(Exception):
    pass


def test_a_python_step_is_called_back_and_its_exception_ends_the_stretch_as_in_python():
    """pid_mass_spring with its controller's step wrapped in Python (no kernel: the compiled
    loop calls it back through a ctypes pointer) and raising at 0.3 s: both loops raise the same
    exception at the same tick, after the same recorded rows and the same controller calls; the
    compiled one ran the ticks before it compiled."""
    path = next(p for p in EXPERIMENTS if p.stem == "pid_mass_spring")
    ends = []
    for compiled in (True, False):
        simulation = load_experiment(path, ["experiment.duration=0.5",
                                            f"experiment.compiled_loop={'true' if compiled else 'false'}"]).parts[0].simulation
        controller, plant = simulation.blocks["controller"], simulation.blocks["plant"]
        calls = []
        python_step = controller.step

        def wrapped(t, dt, python_step=python_step, calls=calls, controller=controller):
            if t >= 0.3:
                raise _Failure(f"stopped at {t!r}")
            python_step(t, dt)
            calls.append((t, controller.output_buffer.tobytes()))

        controller.step = wrapped
        rows = []

        class Rows:
            def observe(self, t_ns):
                rows.append((t_ns, plant.output_buffer.tobytes()))

            def recorded_arrays(self):
                return [plant.output_buffer]

            def records_at(self, t_ns):
                return t_ns == t_ns

            def record_rows(self, t_ns, values):
                rows.extend((t, row.tobytes()) for t, row in zip(t_ns.tolist(), values))

        simulation.setup()
        try:
            with pytest.raises(_Failure, match="stopped at 0.3") as failure:
                simulation.run(500 * simulation.tick_ns, [Rows()])
        finally:
            simulation.terminate()
        ends.append((str(failure.value), simulation.t_ns, rows, calls, simulation.compiled_ticks))
    assert ends[0][:4] == ends[1][:4] and len(ends[0][3]) == 300
    assert ends[0][4] > 200 and ends[1][4] == 0


def test_the_phases_operations_merge_into_one_order_that_keeps_each_phase_s():
    """A multi-rate loop writes each operation once, guarded by the phases it is due in: the
    merged order keeps every phase's order (so each phase runs what the Python loop runs, in
    its order), and phases that disagree, or repeat an operation, get one branch each."""
    from cdrm_cosim.orchestrator.compiled import _common_order

    phases = [["publish", "fast", "record", "plant"], ["publish", "fast", "slow", "record", "plant"],
              ["fast", "record", "slow_state", "plant"]]
    order = _common_order(phases)
    assert sorted(order) == sorted({key for phase in phases for key in phase})
    for phase in phases:
        assert [key for key in order if key in phase] == phase
    assert order == ["publish", "fast", "slow", "record", "slow_state", "plant"]  # earliest first where free
    assert _common_order([["a", "b"], ["b", "a"]]) is None
    assert _common_order([["a", "b", "a"]]) is None
