"""Workspace analysis (docs/workspace.md): poses/s of the KNTU's wrench closure (closed-form null vector, hyperplane test, one linprog per pose), of the LCDR's wrench-feasible test with the capacity margin (hyperplane shifting with null-space or column normals, against one linprog per pose), and a grid on 1 and 2 Dask workers; ratios in one run.

Every rate is poses per second of one process (one core) but the Dask rows; the structure
matrices' evaluation is included. The linprog rows run on a sample (``--lp-poses``) and are
scaled to poses/s.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

KNTU_BOX = ([-0.3, -0.3, -0.5], [0.3, 0.3, 0.5])
LCDR_BOX = ([-0.3, -0.3, -0.7], [0.3, 0.3, -0.1])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--poses", type=int, default=200_000, help="KNTU closure poses (default 200000)")
    parser.add_argument("--feasible-poses", type=int, default=20_000, help="LCDR wrench-feasible poses (default 20000)")
    parser.add_argument("--lp-poses", type=int, default=300, help="poses of each linprog baseline (default 300)")
    parser.add_argument("--grid", type=int, default=100, help="points per axis of the KNTU Dask grid (default 100: 10^6 poses)")
    parser.add_argument("--workers", default="1,2", help="Dask worker counts (default 1,2)")
    parser.add_argument("--repeats", type=int, default=5, help="Dask grid analyses per worker count, best kept (default 5)")


def _rate(count: int, call) -> float:
    start = time.perf_counter()
    call()
    return count / (time.perf_counter() - start)


def run(args: argparse.Namespace) -> list[dict]:
    from scipy.optimize import linprog

    from cdrm_cosim.family import load_model
    from cdrm_cosim.running.dask_cluster import dask_client
    from cdrm_cosim.workspaces import kernels
    from cdrm_cosim.workspaces.analysis import WrenchSet, capacity_margins, evaluate
    from cdrm_cosim.workspaces.engine import analyse
    from cdrm_cosim.workspaces.poses import PoseGrid

    rng = np.random.default_rng(1)
    rows: list[dict] = []

    def row(case: str, rate: float, **extra) -> None:
        rows.append({"case": case, "poses_per_s": rate, **extra})
        print(f"{case:<62} {rate:>12.4g} poses/s" + "".join(f"  {k} {v:.3g}" for k, v in extra.items()), flush=True)

    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs", flush=True)
    kntu = load_model("kntu")
    poses = rng.uniform(*KNTU_BOX, (args.poses, 3))
    evaluate(kntu, poses[:10], ("wrench-closure",))
    closed = _rate(len(poses), lambda: evaluate(kntu, poses, ("wrench-closure",)))
    row("kntu wrench-closure, closed-form null vector (default)", closed)
    zero_centres = np.zeros((len(poses), 3))
    capacity_margins(kntu, kntu.structure_matrices(poses[:10]), zero_centres[:10], np.zeros(3), closure=True)
    hyperplane = _rate(len(poses), lambda: capacity_margins(kntu, kntu.structure_matrices(poses), zero_centres,
                                                            np.zeros(3), closure=True))
    row("kntu wrench-closure, hyperplane test", hyperplane, speedup_of_default=closed / hyperplane)
    sample = poses[:args.lp_poses]

    def lp_closure():
        for q in sample:
            A = kntu.structure_matrix(q)
            linprog(np.r_[np.zeros(4), -1.0], A_ub=np.hstack((-np.eye(4), np.ones((4, 1)))), b_ub=np.zeros(4),
                    A_eq=np.hstack((A, np.zeros((3, 1)))), b_eq=np.zeros(3), bounds=[(0, 1)] * 4 + [(None, 1)],
                    method="highs")

    lp = _rate(len(sample), lp_closure)
    row("kntu wrench-closure, one linprog per pose", lp, speedup_of_default=closed / lp)

    lcdr = load_model("lcdr")
    wrench_set = WrenchSet(10.0)
    poses = rng.uniform(*LCDR_BOX, (args.feasible_poses, 3))
    evaluate(lcdr, poses[:10], ("wrench-feasible",), wrench_set)
    feasible = _rate(len(poses), lambda: evaluate(lcdr, poses, ("wrench-feasible",), wrench_set))
    row("lcdr wrench-feasible + capacity margin, null-space normals (default)", feasible)
    half, centres = wrench_set.half_widths(lcdr), lcdr.gravity_forces(poses)
    capacity_margins(lcdr, lcdr.structure_matrices(poses[:10]), centres[:10], half, kernel=kernels.hyperplane_margins)
    direct = _rate(len(poses), lambda: capacity_margins(lcdr, lcdr.structure_matrices(poses), centres, half,
                                                         kernel=kernels.hyperplane_margins))
    row("lcdr wrench-feasible + capacity margin, normals from the columns", direct, speedup_of_default=feasible / direct)
    sample = poses[:args.lp_poses]
    G = lcdr.gravity_wrench()
    corners = np.array([[sx, sy, sz] for sx in (-10, 10) for sy in (-10, 10) for sz in (-10, 10)], dtype=float)

    def lp_point():
        for q in sample:
            linprog(np.zeros(9), A_eq=lcdr.structure_matrix(q), b_eq=G, bounds=(lcdr.t_min, lcdr.t_max), method="highs")

    def lp_box():  # the box's 8 corners, one block each, in one LP per pose (no margin)
        for q in sample:
            A = lcdr.structure_matrix(q)
            linprog(np.zeros(72), A_eq=np.kron(np.eye(8), A), b_eq=np.concatenate([G + np.r_[c, 0, 0, 0] for c in corners]),
                    bounds=(lcdr.t_min, lcdr.t_max), method="highs")

    point = _rate(len(sample), lp_point)
    row("lcdr gravity alone, one linprog per pose (verdict only)", point, speedup_of_default=feasible / point)
    box = _rate(len(sample), lp_box)
    row("lcdr 10 N box, one linprog per pose (8 corners, verdict only)", box, speedup_of_default=feasible / box)

    grid = PoseGrid({"x_G": (-0.3, 0.3, args.grid), "y_G": (-0.3, 0.3, args.grid), "phi_G": (-0.5, 0.5, args.grid)})
    grid_poses, _points = grid.poses(kntu)
    criteria = ("wrench-closure", "wrench-feasible")
    rates = {}
    for workers in (int(w) for w in args.workers.split(",")):
        client, cluster = dask_client(workers, None)
        try:  # the best of --repeats analyses on one cluster (its start-up not counted)
            rates[workers] = max(analyse(str(kntu.source), grid_poses, criteria, WrenchSet(5.0, 0.5),
                                         scheduler=cluster.scheduler_address)[1]["poses_per_s"]
                                 for _ in range(args.repeats))
        finally:
            client.close()
            cluster.close()
        first = rates[min(rates)]
        row(f"kntu {len(grid_poses)}-pose grid, closure + feasible, {workers} Dask worker(s)", rates[workers],
            ratio_to_fewest=rates[workers] / first)
    return rows
