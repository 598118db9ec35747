"""The master's own cost against other masters, and each shipped closed loop against its plant.

Part 1, a foreign FMU: the Modelica Reference-FMUs' VanDerPol and BouncingBall (FMI 2.0
co-simulation; built here with cmake from a source checkout, ``--source``, or given as
``--fmu`` paths), stepped at 1 ms with every step's outputs recorded in memory (a warm-up run first), by our
orchestrator (the compiled loop, in one call as a sweep member or a hardware loop would
step, and in the runner's turns of ``CHUNK_NS``; and the Python loop), by ``fmpy.simulate_fmu``, by
libcosim's ``simulate_until`` (``libcosimpy``, a time-series observer on every output) and by
a hand-written C loop (fmi2DoStep + fmi2GetReal into a preallocated array, compiled with
gcc), all in one run: µs per step, the best of ``--repeat``, and ratios to the C loop.

Part 2, the shipped closed loops (the CDRM flagship comparison, the KNTU x motion and the
LCDR circle, at their default levels; then loops the compiled loop runs: the CDRM PID joint
loop, the KNTU x motion at the wrench level, the PID mass-spring): the stepping time per tick of each loop (one part of
the experiment, stepped in the runner's turns with its recorded signals, no files) against
its plant FMU(s) alone stepped at the same rate (inputs held at their start values; by the
compiled loop, and by the Python loop), and the ratios.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description

from cdrm_cosim.blocks.fmu_block import FmuBlock
from cdrm_cosim.errors import UsageError
from cdrm_cosim.orchestrator.simulation import Simulation
from cdrm_cosim.running.stepping import CHUNK_NS, chunk_ends

TICK_NS = 1_000_000
REFERENCE_FMUS = ("VanDerPol", "BouncingBall")
EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"
#: (experiment, level): the shipped loops at their default levels, then loops the compiled loop runs
LOOPS = (("cdrm8_adaptive_vs_pid", None), ("kntu_x_motion", None), ("lcdr_circle", None),
         ("cdrm8_pid_joint_torque", None), ("kntu_x_motion", "wrench"), ("pid_mass_spring", None))

_C_LOOP = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef void *fmi2Component;
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *componentEnvironment;
} fmi2CallbackFunctions;

static void logger(void *env, const char *name, int status, const char *category, const char *message, ...) {}

int main(int argc, char **argv) {
    /* library guid resource-uri steps repeat output-references... */
    void *library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!library) { fprintf(stderr, "%s\n", dlerror()); return 1; }
    fmi2Component (*instantiate)(const char *, int, const char *, const char *, const fmi2CallbackFunctions *, int, int) =
        dlsym(library, "fmi2Instantiate");
    int (*setup)(fmi2Component, int, double, double, int, double) = dlsym(library, "fmi2SetupExperiment");
    int (*enter)(fmi2Component) = dlsym(library, "fmi2EnterInitializationMode");
    int (*leave)(fmi2Component) = dlsym(library, "fmi2ExitInitializationMode");
    int (*do_step)(fmi2Component, double, double, int) = dlsym(library, "fmi2DoStep");
    int (*get_real)(fmi2Component, const unsigned int *, size_t, double *) = dlsym(library, "fmi2GetReal");
    void (*release)(fmi2Component) = dlsym(library, "fmi2FreeInstance");
    long steps = atol(argv[4]), repeat = atol(argv[5]);
    size_t outputs = (size_t)(argc - 6);
    unsigned int *references = malloc(outputs * sizeof(unsigned int));
    for (size_t i = 0; i < outputs; i++) references[i] = (unsigned int)atol(argv[6 + i]);
    double *rows = malloc((size_t)steps * outputs * sizeof(double));
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    double best = 1e300, checksum = 0.0;
    for (long r = 0; r < repeat; r++) {
        fmi2Component c = instantiate("c_loop", 1, argv[2], argv[3], &callbacks, 0, 0);
        if (!c || setup(c, 0, 0.0, 0.0, 0, 0.0) > 1 || enter(c) > 1 || leave(c) > 1) { fprintf(stderr, "init failed\n"); return 1; }
        struct timespec start, end;
        clock_gettime(CLOCK_MONOTONIC, &start);
        for (long k = 0; k < steps; k++) {
            get_real(c, references, outputs, rows + (size_t)k * outputs);
            if (do_step(c, k * 1e-3, 1e-3, 1) > 1) { fprintf(stderr, "doStep failed\n"); return 1; }
        }
        clock_gettime(CLOCK_MONOTONIC, &end);
        double seconds = (double)(end.tv_sec - start.tv_sec) + 1e-9 * (double)(end.tv_nsec - start.tv_nsec);
        if (seconds < best) best = seconds;
        checksum += rows[(size_t)(steps - 1) * outputs];
        release(c);
    }
    printf("%.9f %.17g\n", best, checksum);
    return 0;
}
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--source", type=Path, help="a checkout of github.com/modelica/Reference-FMUs to build "
                                                    "VanDerPol and BouncingBall from (cmake, FMI 2.0)")
    parser.add_argument("--fmu", type=Path, action="append", default=[], help="a foreign FMI 2.0 CS FMU to time "
                                                                              "(repeatable; instead of --source)")
    parser.add_argument("--seconds", type=float, default=100.0, help="simulated seconds per foreign-FMU measurement (default 100: 100 000 steps, a few ms of the compiled loop, long enough to time)")
    parser.add_argument("--loop-seconds", type=float, default=2.0, help="simulated seconds per closed-loop measurement (default 2)")
    parser.add_argument("--repeat", type=int, default=5, help="repetitions; the best is reported (default 5)")
    parser.add_argument("--no-loops", action="store_true", help="only the foreign FMUs")
    parser.add_argument("--no-foreign", action="store_true", help="only the closed loops (no --source or --fmu needed)")
    parser.add_argument("--loop", action="append", default=[], metavar="EXPERIMENT[@LEVEL]",
                        help="a shipped experiment's loop to time, at its default level or LEVEL (repeatable; "
                             "instead of the default list)")


class _Memory:
    """An observer keeping every tick's values of some arrays in a preallocated array (the
    Python loop calls ``observe``, the compiled loop ``record_rows``)."""

    def __init__(self, arrays: list[np.ndarray], ticks: int):
        self._arrays = arrays
        self.rows = np.empty((ticks + 1, sum(a.size for a in arrays)))
        self.rows.fill(0.0)  # touched: a destination in memory, as the C loop's rows after its first repetition
        self._next = 0

    def observe(self, t_ns: int) -> None:
        self.rows[self._next] = np.concatenate(self._arrays)
        self._next += 1

    def recorded_arrays(self) -> list[np.ndarray]:
        return self._arrays

    def records_at(self, t_ns: np.ndarray) -> np.ndarray:
        return np.ones(t_ns.shape, dtype=bool)

    def record_rows(self, t_ns: np.ndarray, values: np.ndarray) -> None:
        self.rows[self._next: self._next + len(values)] = values
        self._next += len(values)


def _best(repeat: int, function) -> float:
    """The least of ``repeat`` measurements after one warm-up (kernels loaded, loops compiled)."""
    function()
    return min(function() for _ in range(repeat))


def _stepped(simulation: Simulation, end_ns: int, observers: list, turns: bool = True, warm_ns: int = 0) -> float:
    """Wall seconds of stepping ``simulation`` after its first tick (and after ``warm_ns``,
    stepped the same way untimed: the buffers a stretch fills are then warm, as the C loop's
    rows are after its first repetition), in the runner's turns (of ``CHUNK_NS``) or in one call."""
    simulation.setup()
    try:
        simulation.start(end_ns, observers)
        simulation.advance(simulation.tick_ns)  # the first tick: compiled code loaded
        if warm_ns:
            for chunk_end in chunk_ends(warm_ns) if turns else (warm_ns,):
                simulation.advance(chunk_end)
        start = time.perf_counter()
        for chunk_end in chunk_ends(end_ns) if turns else (end_ns + 1,):
            simulation.advance(chunk_end)  # (turns passed already return at once)
        return time.perf_counter() - start
    finally:
        simulation.terminate()


def _orchestrator(path: Path, ticks: int, compiled: bool, turns: bool) -> float:
    """Seconds of the second half of ``2 ticks`` steps (the first, the same way, untimed)."""
    block = FmuBlock("fmu", TICK_NS, path)
    simulation = Simulation([block], [], compiled_loop=compiled)
    return _stepped(simulation, 2 * ticks * TICK_NS, [_Memory([block.output_buffer], 2 * ticks)], turns,
                    warm_ns=ticks * TICK_NS)


def _outputs(path: Path) -> list:
    return [v for v in read_model_description(str(path)).modelVariables if v.causality == "output"]


def _fmpy(path: Path, ticks: int, unzipped: str) -> float:
    from fmpy import simulate_fmu

    md = read_model_description(str(path))
    start = time.perf_counter()
    simulate_fmu(unzipped, model_description=md, stop_time=ticks * 1e-3, step_size=1e-3, output_interval=1e-3,
                 fmi_type="CoSimulation", output=[v.name for v in _outputs(path)])
    return time.perf_counter() - start


def _libcosim(path: Path, ticks: int) -> float:
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_step_size(step_size=TICK_NS)
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name="fmu"))
    observer = CosimObserver.create_time_series(buffer_size=ticks + 1)
    execution.add_observer(observer)
    for variable in _outputs(path):
        observer.start_time_series(index, variable.valueReference, CosimVariableType.REAL)
    start = time.perf_counter()
    if not execution.simulate_until(target_time=ticks * TICK_NS):
        raise RuntimeError(f"libcosim could not simulate {path.name}")
    return time.perf_counter() - start


def _c_loop(program: Path, path: Path, unzipped: str, ticks: int, repeat: int) -> float:
    md = read_model_description(str(path))
    library = Path(unzipped) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    resources = Path(unzipped, "resources").as_uri()
    command = [str(program), str(library), md.guid, resources, str(ticks), str(repeat),
               *(str(v.valueReference) for v in _outputs(path))]
    # the best of three processes: one process's placement can make every repetition in it slower (up to 2x seen)
    return min(float(subprocess.run(command, check=True, capture_output=True, text=True).stdout.split()[0])
               for _ in range(3))


def _build_reference_fmus(source: Path, directory: Path) -> list[Path]:
    if not (source / "CMakeLists.txt").is_file():
        raise UsageError(f"--source: {source} is not a Reference-FMUs checkout (no CMakeLists.txt)")
    build = directory / "build"
    for command in (["cmake", "-S", str(source), "-B", str(build), "-DFMI_VERSION=2", "-DCMAKE_BUILD_TYPE=Release"],
                    ["cmake", "--build", str(build), "--config", "Release", "--target", *REFERENCE_FMUS, "-j2"]):
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode:
            raise UsageError(f"--source: {' '.join(command[:2])} failed: {(done.stderr or done.stdout).strip().splitlines()[-1:]}")
    return [build / "fmus" / f"{name}.fmu" for name in REFERENCE_FMUS]


def _foreign(paths: list[Path], args: argparse.Namespace, directory: Path) -> list[dict]:
    ticks = int(round(args.seconds * 1000))
    program = directory / "c_loop"
    (directory / "c_loop.c").write_text(_C_LOOP)
    subprocess.run(["gcc", "-O2", "-o", str(program), str(directory / "c_loop.c"), "-ldl"], check=True)
    rows = []
    print(f"foreign FMUs: {ticks} steps of 1 ms, every step's outputs recorded, best of {args.repeat}")
    print("| FMU | master | µs per step | × C loop |")
    print("|---|---|---:|---:|")
    for path in paths:
        unzipped = extract(str(path), tempfile.mkdtemp(prefix="bench-master-", dir=directory))
        measured = {
            "C loop": _c_loop(program, path, unzipped, ticks, args.repeat),
            "cdrm-cosim, compiled loop, one call": _best(args.repeat, lambda: _orchestrator(path, ticks, True, False)),
            f"cdrm-cosim, compiled loop, {CHUNK_NS // 1_000_000}-ms turns": _best(args.repeat, lambda: _orchestrator(path, ticks, True, True)),
            "cdrm-cosim, Python loop": _best(args.repeat, lambda: _orchestrator(path, ticks, False, True)),
            "libcosim simulate_until": _best(args.repeat, lambda: _libcosim(path, ticks)),
            "fmpy.simulate_fmu": _best(args.repeat, lambda: _fmpy(path, ticks, unzipped)),
        }
        c_loop = measured["C loop"]
        for master, seconds in measured.items():
            rows.append({"fmu": path.name, "master": master, "us_per_step": 1e6 * seconds / ticks,
                         "ratio_to_c_loop": seconds / c_loop})
            print(f"| {path.stem} | {master} | {1e6 * seconds / ticks:.3f} | {seconds / c_loop:.2f} |")
    return rows


def _loops(args: argparse.Namespace) -> list[dict]:
    from cdrm_cosim.loading.experiment import load_experiment

    rows = []
    print(f"\nclosed loops: {args.loop_seconds:g} s each, stepping time per tick, best of {args.repeat}")
    print("| experiment | loop | level | tick (ms) | loop µs/tick | loop compiled | plant alone µs/tick, compiled / Python loop | ratios |")
    print("|---|---|---|---|---:|---:|---|---:|---:|")
    overrides = [f"experiment.duration={args.loop_seconds}"]
    chosen = [tuple(given.split("@", 1)) if "@" in given else (given, None) for given in args.loop]
    for name, level in chosen or LOOPS:
        path = EXPERIMENTS / f"{name}.toml"
        if not path.is_file():
            raise UsageError(f"--loop {name}: no shipped experiment of that name (see cdrm-cosim list experiments)")
        first = load_experiment(path, overrides, level)
        for index, part in enumerate(first.parts):
            def loop_seconds() -> float:
                simulation = load_experiment(path, overrides, level).parts[index].simulation
                arrays = [simulation.signal(s.block, s.port) for s in part.signals]
                recorder = _Memory(arrays, first.duration_ns // simulation.tick_ns)
                seconds = _stepped(simulation, first.duration_ns, [recorder])
                compiled[0] = simulation.compiled_ticks > 0
                return seconds

            compiled = [False]

            def plant_seconds(compiled: bool) -> float:
                simulation = load_experiment(path, overrides, level).parts[index].simulation
                plants = [b for b in simulation.blocks.values() if isinstance(b, FmuBlock)]
                inside = [c for c in simulation.connections if c.source in {b.name for b in plants}
                          and c.target in {b.name for b in plants}]
                alone = Simulation(plants, inside, coupling=simulation.coupling, compiled_loop=compiled)
                return _stepped(alone, first.duration_ns, [])

            loop = _best(args.repeat, loop_seconds)
            plant, plant_python = (_best(args.repeat, lambda: plant_seconds(c)) for c in (True, False))
            ticks = first.duration_ns // part.simulation.tick_ns
            rows.append({"experiment": name, "loop": part.name, "level": first.fidelity, "tick_ms": part.simulation.tick_ns / 1e6,
                         "loop_us_per_tick": 1e6 * loop / ticks, "plant_us_per_tick": 1e6 * plant / ticks,
                         "plant_python_loop_us_per_tick": 1e6 * plant_python / ticks, "ratio": loop / plant,
                         "ratio_to_python_loop_plant": loop / plant_python, "compiled": compiled[0]})
            print(f"| {name} | {part.name} | {first.fidelity} | {part.simulation.tick_ns / 1e6:g} | {1e6 * loop / ticks:.2f} | "
                  f"{'yes' if compiled[0] else 'no'} | "
                  f"{1e6 * plant / ticks:.2f} / {1e6 * plant_python / ticks:.2f} | {loop / plant:.2f} / {loop / plant_python:.2f} |")
    return rows


def run(args: argparse.Namespace) -> list[dict]:
    if not args.fmu and args.source is None and not args.no_foreign:
        raise UsageError("give --source (a Reference-FMUs checkout: git clone https://github.com/modelica/Reference-FMUs) "
                         "or --fmu PATH")
    load = os.getloadavg()
    print(f"machine: {os.cpu_count()} CPUs, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the start")
    directory = Path(tempfile.mkdtemp(prefix="bench-master-"))
    try:
        rows = []
        if not args.no_foreign:
            paths = list(args.fmu) or _build_reference_fmus(args.source.resolve(), directory)
            rows += _foreign(paths, args, directory)
        if not args.no_loops:
            rows += _loops(args)
    finally:
        shutil.rmtree(directory, ignore_errors=True)
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the end")
    return rows
