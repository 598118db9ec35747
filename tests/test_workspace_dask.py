"""The workspace analysis on an existing Dask scheduler's workers (``--scheduler ADDRESS``)
gives the table computed in this process, chunk for chunk in pose order."""

from __future__ import annotations

import logging

import pandas as pd
from distributed import LocalCluster

import cdrm_cosim
from cdrm_cosim.workspaces.engine import DASK_CHUNK

RANGES = {"x_G": (-0.5, 0.5, 330), "y_G": (-0.5, 0.5, 330)}  # 108 900 poses: two chunks


def test_a_scheduler_s_workers_give_the_table_computed_here():
    assert RANGES["x_G"][2] * RANGES["y_G"][2] > DASK_CHUNK
    criteria = ["wrench-closure", "wrench-feasible"]
    here = cdrm_cosim.workspace("kntu", criterion=criteria, ranges=RANGES, force=2.0)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster:
        there = cdrm_cosim.workspace("kntu", criterion=criteria, ranges=RANGES, force=2.0,
                                     scheduler=cluster.scheduler_address)
    pd.testing.assert_frame_equal(here, there, check_exact=True)
    assert 0.0 < here["wrench_feasible"].mean() < 1.0  # the box holds both verdicts


def test_local_workers_start_without_dask_s_malloc_trim_threshold(monkeypatch):
    """Dask's nanny would set MALLOC_TRIM_THRESHOLD_, which turns off glibc's adaptive mmap
    threshold (docs/workspace.md, "Speed"); local workers start without it (a value in this
    process's environment, here left by the cluster of the test above, would be inherited),
    with the rest of Dask's worker environment."""
    import os

    from cdrm_cosim.running.dask_cluster import dask_client

    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    client, cluster = dask_client(1, None)
    try:
        seen = client.run(lambda: [os.environ.get(name) for name in ("MALLOC_TRIM_THRESHOLD_", "OMP_NUM_THREADS")])
    finally:
        client.close()
        cluster.close()
    assert list(seen.values()) == [[None, "1"]]
