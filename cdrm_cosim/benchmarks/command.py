"""The flagship command end to end: ``cdrm-cosim run`` of the CDRM comparison and payload
experiments with figures and the report, in a fresh process, as a user runs it.

Printed per mode (``forked``: as the command draws, figures beside the stepping;
``in-place``: every figure drawn in the command's own process, one after the other, as
before): the command's wall time; its start-up (interpreter, imports, loading and checking
the experiments, up to the first run's start), of which the first loading of the block types
(the numba kernels from their cache); the runs' wall time (run_experiment) and their
stepping time (the parts' ``stepping_wall_time_s`` from run.json); the CPU time of drawing
the runs' figures and the report's (summed over the drawing jobs); the report's wall time
(drawing included, as the command waits for it); what remains after the last run (figures,
report, exit); and the ratios wall / stepping and wall / runs. A warm-up command first
(FMUs built, kernels cached) unless ``--no-warm-up``. Timings inside the command come from
wrapping its functions in the measured process; nothing in the command changes.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"
FLAGSHIP = (EXPERIMENTS / "cdrm8_adaptive_vs_pid.toml", EXPERIMENTS / "cdrm8_payload.toml")
MODES = ("forked", "in-place")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--experiments", type=Path, nargs="+", default=list(FLAGSHIP), metavar="EXP.toml",
                        help="the experiment files of the command (default: the flagship comparison and payload runs)")
    parser.add_argument("--modes", default=",".join(MODES),
                        help=f"comma-separated, of {', '.join(MODES)} (default both)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                        help="passed on to the command (e.g. experiment.duration=2 for a shorter run)")
    parser.add_argument("--no-warm-up", action="store_true", help="skip the warm-up command")


def _timed(record: dict, key: str, function):
    """``function`` that appends (start, end) wall-clock times (s since the epoch) to record[key]."""
    def timed(*args, **kwargs):
        start = time.time()
        try:
            return function(*args, **kwargs)
        finally:
            record.setdefault(key, []).append((start, time.time()))
    return timed


def drive(timings: str, mode: str, *argv: str) -> None:
    """In the measured process: run ``cdrm-cosim ARGV`` with its phases timed into ``timings``
    (JSON); ``mode`` in-place: no forked drawing."""
    record: dict = {"entered": time.time()}
    import cdrm_cosim.blocks as blocks

    blocks.registered_block_types = _timed(record, "block_types", blocks.registered_block_types)
    import cdrm_cosim.running.background as background
    import cdrm_cosim.commands.run as run_command
    import cdrm_cosim.reporting.report as report_module  # the command imports it before its runs, too
    from cdrm_cosim import cli

    record["imported"] = time.time()
    if mode == "in-place":
        constructor = background.Background.__init__

        def in_place(self, **options):
            constructor(self, **{**options, "fork": False})

        background.Background.__init__ = in_place
    original_wait = background.Background.wait
    in_report = []

    def wait(self):
        outcomes = original_wait(self)
        key = "report_jobs_s" if in_report else "figure_jobs_s"
        record[key] = record.get(key, 0.0) + sum(outcome.cpu_seconds for outcome in outcomes)
        return outcomes

    def write_report(*args, **kwargs):
        in_report.append(True)
        try:
            return report_function(*args, **kwargs)
        finally:
            in_report.clear()

    background.Background.wait = wait
    report_function = report_module.write_report
    report_module.write_report = _timed(record, "report", write_report)
    run_command.run_experiment = _timed(record, "runs", run_command.run_experiment)
    record["exit_code"] = cli.main(list(argv))
    record["left"] = time.time()
    Path(timings).write_text(json.dumps(record))


_DRIVER = "import sys; from cdrm_cosim.benchmarks.command import drive; drive(*sys.argv[1:])"


def _measure(experiments: list[Path], overrides: list[str], mode: str, tmp: Path) -> dict:
    out, timings = tmp / mode, tmp / f"{mode}.json"
    argv = ["run", *map(str, experiments), "--out", str(out), "--report", str(out / "report.md"), "--force"]
    argv += [a for override in overrides for a in ("--set", override)]
    start = time.time()
    done = subprocess.run([sys.executable, "-c", _DRIVER, str(timings), mode, *argv], capture_output=True, text=True)
    end = time.time()
    if done.returncode != 0 or not timings.is_file():
        raise RuntimeError(f"the command failed ({done.returncode}): {done.stderr.strip().splitlines()[-1:]}")
    record = json.loads(timings.read_text())
    runs = record["runs"]
    stepping = 0.0
    for experiment in sorted(out.iterdir()):
        if (experiment / "run.json").is_file():
            parts = json.loads((experiment / "run.json").read_text()).get("parts") or {}
            stepping += sum(part.get("stepping_wall_time_s") or 0.0 for part in parts.values())
    report = record.get("report", [(end, end)])[0]
    block_types = record.get("block_types", [(0.0, 0.0)])[0]
    row = {"mode": mode, "wall_time_s": end - start, "start_up_s": runs[0][0] - start,
           "block_types_s": block_types[1] - block_types[0],
           "runs_s": sum(b - a for a, b in runs), "stepping_s": stepping,
           "figure_drawing_cpu_s": record.get("figure_jobs_s", 0.0), "report_drawing_cpu_s": record.get("report_jobs_s", 0.0),
           "report_s": report[1] - report[0], "after_last_run_s": end - runs[-1][1]}
    row["wall_over_stepping"] = row["wall_time_s"] / stepping if stepping else None
    row["wall_over_runs"] = row["wall_time_s"] / row["runs_s"]
    return row


def run(args: argparse.Namespace) -> list[dict]:
    from cdrm_cosim.errors import UsageError

    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    unknown = [m for m in modes if m not in MODES]
    if unknown or not modes:
        raise UsageError(f"--modes: expected some of {', '.join(MODES)}, got {args.modes!r}")
    missing = [str(p) for p in args.experiments if not Path(p).is_file()]
    if missing:
        raise UsageError(f"--experiments: no such file {missing[0]}")
    rows = []
    with tempfile.TemporaryDirectory(prefix="cdrm-cosim-bench-command-") as tmp:
        if not args.no_warm_up:
            _measure(args.experiments, args.overrides, modes[0], Path(tmp))
            print("warm-up command done")
        rows = [_measure(args.experiments, args.overrides, mode, Path(tmp)) for mode in modes]
    print(f"cdrm-cosim run {' '.join(Path(p).name for p in args.experiments)} --report (figures and report included)")
    print("| mode | wall [s] | start-up [s] | of which block types [s] | runs [s] | stepping [s] | figures drawing [CPU s] "
          "| report drawing [CPU s] | report [s] | after the last run [s] | wall / stepping | wall / runs |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['mode']} | {r['wall_time_s']:.2f} | {r['start_up_s']:.2f} | {r['block_types_s']:.2f} | {r['runs_s']:.2f} | "
              f"{r['stepping_s']:.2f} | {r['figure_drawing_cpu_s']:.2f} | {r['report_drawing_cpu_s']:.2f} | {r['report_s']:.2f} | "
              f"{r['after_last_run_s']:.2f} | {r['wall_over_stepping']:.2f} | {r['wall_over_runs']:.2f} |")
    print("target: wall ≤ 2 × stepping")
    return rows
