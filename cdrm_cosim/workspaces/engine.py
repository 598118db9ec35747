"""Running a workspace analysis (``docs/workspace.md``): the poses in chunks, in this process
or on Dask (the sweep engine's cluster: a local one of ``workers`` processes, or a
scheduler's), each chunk evaluated by :func:`~cdrm_cosim.workspaces.analysis.evaluate`."""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from cdrm_cosim.workspaces.analysis import CLEARANCE, WrenchSet, evaluate

#: poses per chunk in this process (the unit of progress)
CHUNK = 50_000
#: poses per chunk on Dask (the unit of progress and of dispatch): each task costs the client
#: about 4 ms of CPU, which on a small machine it takes from the workers, so a task carries
#: twice as many poses (docs/workspace.md, "Speed")
DASK_CHUNK = 100_000


def evaluate_chunk(robot: str, poses: np.ndarray, criteria: tuple[str, ...], wrench_set: WrenchSet,
                   clearance: float) -> dict[str, np.ndarray]:
    """One chunk, in a worker or here: the robot's model (loaded once per process) evaluated."""
    from cdrm_cosim.family import load_model

    return evaluate(load_model(robot), poses, criteria, wrench_set, clearance)


def analyse(robot: str, poses: np.ndarray, criteria: tuple[str, ...], wrench_set: WrenchSet = WrenchSet(),
            clearance: float = CLEARANCE, workers: int | None = None, scheduler: str | None = None,
            progress: Callable[[int, int], None] | None = None) -> tuple[dict[str, np.ndarray], dict]:
    """(columns of every pose, dispatch facts) for the robot named or at ``robot``; serial
    here unless ``workers`` or ``scheduler`` is given; ``progress(done, total)`` after each chunk."""
    chunk = CHUNK if workers is None and scheduler is None else DASK_CHUNK
    starts = list(range(0, len(poses), chunk))
    parts: dict[int, dict[str, np.ndarray]] = {}
    started = time.perf_counter()
    dispatch: dict = {"poses": len(poses), "chunks": len(starts)}
    if workers is None and scheduler is None:
        evaluate_chunk(robot, poses[:1], criteria, wrench_set, clearance)  # compiled kernels loaded
        started = time.perf_counter()
        done = 0
        for start in starts:
            parts[start] = evaluate_chunk(robot, poses[start:start + chunk], criteria, wrench_set, clearance)
            done += len(parts[start][next(iter(parts[start]))])
            if progress is not None:
                progress(done, len(poses))
    else:
        from distributed import as_completed

        from cdrm_cosim.running.dask_cluster import dask_client

        client, cluster = dask_client(workers, scheduler)
        try:
            client.run(evaluate_chunk, robot, poses[:1], criteria, wrench_set, clearance)  # warm every worker
            dispatch["workers"] = len(client.scheduler_info()["workers"])
            started = time.perf_counter()
            futures = {client.submit(evaluate_chunk, robot, poses[start:start + chunk], criteria, wrench_set, clearance,
                                     pure=False): start for start in starts}
            done = 0
            for future in as_completed(futures):
                start = futures[future]
                parts[start] = future.result()
                done += min(chunk, len(poses) - start)
                if progress is not None:
                    progress(done, len(poses))
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    dispatch["wall_time_s"] = time.perf_counter() - started
    dispatch["poses_per_s"] = len(poses) / dispatch["wall_time_s"] if dispatch["wall_time_s"] > 0 else None
    columns = {name: np.concatenate([parts[s][name] for s in starts]) for name in parts[starts[0]]}
    return columns, dispatch
