"""The workspace analysis on an existing Dask scheduler's workers (``--scheduler ADDRESS``)
gives the table computed in this process, chunk for chunk in pose order."""

from __future__ import annotations

import logging

import pandas as pd
from distributed import LocalCluster

import cdrm_cosim
from cdrm_cosim.workspaces.engine import CHUNK

RANGES = {"x_G": (-0.5, 0.5, 260), "y_G": (-0.5, 0.5, 260)}  # 67 600 poses: two chunks


def test_a_scheduler_s_workers_give_the_table_computed_here():
    assert RANGES["x_G"][2] * RANGES["y_G"][2] > CHUNK
    criteria = ["wrench-closure", "wrench-feasible"]
    here = cdrm_cosim.workspace("kntu", criterion=criteria, ranges=RANGES, force=2.0)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster:
        there = cdrm_cosim.workspace("kntu", criterion=criteria, ranges=RANGES, force=2.0,
                                     scheduler=cluster.scheduler_address)
    pd.testing.assert_frame_equal(here, there, check_exact=True)
    assert 0.0 < here["wrench_feasible"].mean() < 1.0  # the box holds both verdicts
