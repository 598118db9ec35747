"""Run a sweep file: members of a base experiment with varied values (a grid, random draws,
or both) on Dask distributed — a local cluster by default, or an existing scheduler's
workers — each a normal run directory under OUT/members/, with OUT/sweep.csv (one row per
member: parameters, metrics, status, wall time), OUT/sweep.json and OUT/figures/. Exit code 0
when every member completed (some may have diverged), 1 when some failed, 2 bad input (a
sweep of more than --max-members members is refused before any member is made), 130
interrupted (``--resume`` then reruns what is not complete)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from cdrm_cosim.sweeps.spec import MAX_MEMBERS

NAME = "sweep"
HELP = "run a parameter sweep or Monte Carlo study on Dask"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("sweep", type=Path, metavar="SWEEP", help="sweep file (TOML)")
    parser.add_argument("--out", type=Path, help="output directory (default runs/sweeps/<sweep name>, beside runs' "
                                                 "default runs/<experiment name>)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override an experiment value of every member, e.g. --set experiment.duration=1.0 "
                             "(repeatable; before each member's varied values)")
    parser.add_argument("--workers", type=int, help="local cluster worker processes (default 2)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask scheduler, e.g. tcp://host:8786")
    parser.add_argument("--resume", action="store_true", help="skip members whose run.json says complete")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    parser.add_argument("--max-members", type=int, default=MAX_MEMBERS, metavar="N",
                        help=f"refuse a sweep of more than N members, before any is made (default {MAX_MEMBERS})")


def run(args: argparse.Namespace) -> int:
    from cdrm_cosim.running.dask_cluster import check_cluster_arguments
    from cdrm_cosim.sweeps.engine import DIVERGED, run_sweep
    from cdrm_cosim.sweeps.figures import plot_sweep
    from cdrm_cosim.sweeps.spec import default_out, load_sweep

    check_cluster_arguments(args.workers, args.scheduler)
    spec = load_sweep(args.sweep, args.overrides)
    count = spec.check_member_count(args.max_members)
    out = args.out or default_out(spec)
    print(f"sweep {spec.sweep.name}: {count} members of {spec.experiment_path.name}", flush=True)

    finished: list[float] = []  # when each member run by this command ended (perf_counter)

    def progress(result, done, total):
        finished.append(time.perf_counter())
        note = f" — {result.reason}" if result.reason else ""
        times = [f"{result.wall_time_s:.1f} s"] if result.wall_time_s is not None else []  # the member's own
        if len(finished) > 1 and done < total:  # at the pace of the members finished since the first
            times.append(f"~{(finished[-1] - finished[0]) / (len(finished) - 1) * (total - done):.0f} s left")
        timing = f" ({'; '.join(times)})" if times else ""
        print(f"[{done}/{total}] {result.member.name}: {result.status}{timing}{note}", flush=True)

    outcome = run_sweep(spec, out, args.workers, args.scheduler, args.resume, progress, args.max_members)
    if not args.no_figures:
        plot_sweep(outcome, bool(spec.random))
    counts = ", ".join(f"{n} {s}" for s, n in sorted(outcome.counts.items()))
    print(f"sweep {outcome.status}: {counts}; {out / 'sweep.csv'}", file=sys.stderr if outcome.status != "complete" else sys.stdout)
    if outcome.status == "interrupted":
        return 130
    return 0 if all(r.status in ("complete", DIVERGED) for r in outcome.results) else 1
