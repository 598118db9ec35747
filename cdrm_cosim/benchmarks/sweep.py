"""Sweep throughput: one sweep of short CDRM comparison runs on 1 and on 2 local workers.

Members are the flagship comparison (experiments/cdrm8_adaptive_vs_pid.toml, two loops) cut to
``--duration`` s with the payload on a grid, so every member is the same work. Printed per
worker count: the sweep's wall time, members per second, the throughput ratio to one worker,
and the dispatch overhead per member (from the first dispatch to the last result, minus the
members' own run time shared among the workers, spread over the members: scheduling, the
result transfer). The cluster's start, the workers' warm-up (each loads the experiment once)
and the preparation before dispatch (FMUs, kernels) are timed apart; throughput counts from
the first dispatch.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

EXPERIMENT = Path(__file__).resolve().parents[2] / "experiments" / "cdrm8_adaptive_vs_pid.toml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--members", type=int, default=16, help="members per sweep (default 16)")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated s per member (default 2)")
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts (default 1,2)")


def run(args: argparse.Namespace) -> list[dict]:
    from cdrm_cosim.sweeps.engine import prepare, run_sweep
    from cdrm_cosim.sweeps.spec import load_sweep

    rows = []
    with tempfile.TemporaryDirectory(prefix="cdrm-cosim-bench-sweep-") as tmp:
        path = Path(tmp) / "bench.toml"
        payloads = ", ".join(repr(round(0.5 * k / max(args.members - 1, 1), 6)) for k in range(args.members))
        path.write_text(f'[sweep]\nname = "bench"\nexperiment = "{EXPERIMENT}"\n'
                        f'set = ["experiment.duration={args.duration!r}"]\n'
                        f'[grid]\n"plants.adaptive.start.payload_mass, plants.pid.start.payload_mass" = [{payloads}]\n')
        spec = load_sweep(path)
        start = time.perf_counter()
        prepare(spec)
        print(f"preparation (FMUs, kernels): {time.perf_counter() - start:.2f} s")
        for workers in (int(w) for w in args.workers.split(",")):
            start = time.perf_counter()
            outcome = run_sweep(spec, Path(tmp) / f"w{workers}", workers=workers)
            wall = time.perf_counter() - start
            dispatch = json.loads((Path(tmp) / f"w{workers}" / "sweep.json").read_text())["dispatch"]
            own = sum(r.wall_time_s or 0.0 for r in outcome.results)
            members = len(outcome.results)
            rows.append({"workers": workers, "members": members, "complete": outcome.counts.get("complete", 0),
                         "wall_time_s": wall, "cluster_start_s": dispatch["cluster_start_s"] + dispatch["worker_warm_up_s"],
                         "dispatch_wall_time_s": dispatch["wall_time_s"],
                         "members_per_s": members / dispatch["wall_time_s"], "member_time_s": own / members,
                         "dispatch_overhead_ms": 1000 * (dispatch["wall_time_s"] - own / workers) / members})
    base = rows[0]["members_per_s"]
    print("| workers | members | whole sweep [s] | cluster start + warm-up [s] | dispatch → last result [s] | members/s | × 1 worker "
          "| member run [s] | dispatch overhead per member [ms] |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for row in rows:
        row["throughput_ratio"] = row["members_per_s"] / base
        print(f"| {row['workers']} | {row['members']} | {row['wall_time_s']:.2f} | {row['cluster_start_s']:.2f} | "
              f"{row['dispatch_wall_time_s']:.2f} | {row['members_per_s']:.2f} | {row['throughput_ratio']:.2f} | "
              f"{row['member_time_s']:.2f} | {row['dispatch_overhead_ms']:.0f} |")
    return rows
