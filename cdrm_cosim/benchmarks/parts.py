"""Parallel parts: the comparison experiment (two loops) run by ``cdrm-cosim run`` serially
(``--jobs 1``) and with its parts in parallel processes (``--jobs 2``), alternated in one
session; the whole-run real-time factor of each (run.json ``real_time_factor_overall``:
simulated time over the run's wall time, setup and writing included), their ratio (target
≥ 1.8×) and whether every results.csv is the same, byte for byte."""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from cdrm_cosim.errors import UsageError
from cdrm_cosim.running.runner import TOOLCHAIN_ROOT

DEFAULT_EXPERIMENT = TOOLCHAIN_ROOT / "experiments" / "cdrm8_adaptive_vs_pid.toml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--experiment", type=Path, default=DEFAULT_EXPERIMENT,
                        help="an experiment with several parts (default the cdrm8 adaptive-vs-PID comparison)")
    parser.add_argument("--jobs", type=int, default=2, help="processes of the parallel runs (default 2)")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each, alternated (default 3); medians reported")


def _run(experiment: Path, out: Path, jobs: int) -> dict:
    """One ``cdrm-cosim run`` in a fresh process (as a user runs it: the part processes load
    their compiled code themselves); its run.json."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TOOLCHAIN_ROOT), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-m", "cdrm_cosim.cli", "run", str(experiment), "--out", str(out), "--force",
                           "--no-figures", "--jobs", str(jobs)], capture_output=True, text=True, env=env)
    if done.returncode != 0:
        raise UsageError(f"--experiment: the run failed (exit {done.returncode}): {done.stderr.strip()[-300:]}")
    return json.loads((out / "run.json").read_text())


_BURN = "import time\nt = time.perf_counter()\nfor i in range(3_000_000): pass\nprint(time.perf_counter() - t)"


def _capacity(processes: int) -> float:
    """How many processes' worth of CPU this machine gives now: ``processes`` copies of a
    pure-Python loop at once against one alone (2.0 on two idle cores; ~1 when other
    programs keep a core busy)."""
    def burn(n: int) -> float:
        started = [subprocess.Popen([sys.executable, "-c", _BURN], stdout=subprocess.PIPE, text=True) for _ in range(n)]
        return max(float(p.communicate()[0]) for p in started)

    alone = burn(1)
    return processes * alone / burn(processes)


def run(args: argparse.Namespace) -> list[dict]:
    if args.jobs < 2 or args.repeat < 1:
        raise UsageError("--jobs must be >= 2 and --repeat >= 1")
    capacity = _capacity(args.jobs)
    print(f"{args.experiment.name}: --jobs 1 against --jobs {args.jobs}, {args.repeat} runs each, alternated "
          f"(usable CPUs: {len(os.sched_getaffinity(0))}; load average {os.getloadavg()[0]:.2f} at the start; "
          f"{args.jobs} CPU-bound processes at once get {capacity:.2f}× the work of one done now)")
    rows: list[dict] = [{"cpu_capacity": capacity, "load_average_start": os.getloadavg()[0]}]
    with tempfile.TemporaryDirectory(prefix="bench-parts-") as tmp:
        _run(args.experiment, Path(tmp) / "warm-up", 1)  # FMUs built and kernels compiled once
        reference = None
        identical = True
        print("| run | jobs | wall time [s] | stepping of each part [s] | whole-run real-time factor |")
        print("|---:|---:|---:|---|---:|")
        for k in range(args.repeat):
            for jobs in (1, args.jobs):
                out = Path(tmp) / f"{k}-{jobs}"
                metadata = _run(args.experiment, out, jobs)
                csv = (out / "results.csv").read_bytes()
                reference = csv if reference is None else reference
                identical &= csv == reference
                stepping = {name: part["stepping_wall_time_s"] for name, part in metadata["parts"].items()}
                rows.append({"run": k, "jobs": metadata["jobs"], "wall_time_s": metadata["wall_time_s"],
                             "stepping_s": stepping, "real_time_factor_overall": metadata["real_time_factor_overall"]})
                print(f"| {k + 1} | {metadata['jobs']} | {metadata['wall_time_s']:.3f} | "
                      f"{', '.join(f'{n} {s:.3f}' for n, s in stepping.items())} | "
                      f"{metadata['real_time_factor_overall']:.1f}× |")
    serial = statistics.median(r["real_time_factor_overall"] for r in rows if r.get("jobs") == 1)
    parallel = statistics.median(r["real_time_factor_overall"] for r in rows if r.get("jobs", 1) > 1)
    ratio = parallel / serial
    rows.append({"serial_median": serial, "parallel_median": parallel, "ratio": ratio, "identical": identical,
                 "load_average_end": os.getloadavg()[0]})
    print(f"median whole-run real-time factor: serial {serial:.1f}×, parallel {parallel:.1f}×, ratio {ratio:.2f}  "
          f"[target ≥ 1.8: {'met' if ratio >= 1.8 else 'missed'}]; results.csv identical in every run: "
          f"{'yes' if identical else 'NO'}; load average {os.getloadavg()[0]:.2f} at the end (other processes on "
          f"the machine slow either mode)")
    return rows
