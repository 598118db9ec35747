"""The Dask client of the commands that spread work over processes (``sweep``,
``workspace``): a local cluster of single-threaded worker processes, or an existing
scheduler's workers."""

from __future__ import annotations

import logging

from cdrm_cosim.errors import bad_argument


def check_cluster_arguments(workers: int | None, scheduler: str | None) -> None:
    """``workers`` a whole number ≥ 1 or None, and not both it and ``scheduler``: else a
    one-line UsageError about them."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise bad_argument("workers", f"must be a whole number >= 1, got {workers!r}")
    if workers is not None and scheduler:
        raise bad_argument(("workers", "scheduler"), "give one of them (a scheduler's cluster has its own workers)")


def dask_client(workers: int | None, scheduler: str | None):
    """(client, cluster): a client of the scheduler at ``scheduler`` (cluster None), else of a
    new local cluster of ``workers`` processes (default 2), one thread each; close both."""
    import dask
    from distributed import Client, LocalCluster

    check_cluster_arguments(workers, scheduler)
    if scheduler:
        try:
            return Client(scheduler, timeout="30s"), None
        except OSError as err:
            raise bad_argument("scheduler", f"cannot reach {scheduler}: {err}") from None
    with dask.config.set({"distributed.nanny.pre-spawn-environ": worker_environment()}):
        cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
    return Client(cluster), cluster


def worker_environment() -> dict:
    """The environment Dask's nanny sets before it starts a local worker, without its
    ``MALLOC_TRIM_THRESHOLD_`` (None: not set; one already in this process's environment,
    yours or a nanny's, is inherited as before). Setting it to anything turns off glibc's
    adaptive mmap threshold, so every large temporary array is mapped afresh and
    page-faulted: the workspace kernels ran about 1.4× slower for it (docs/workspace.md,
    "Speed")."""
    import dask

    return {**dask.config.get("distributed.nanny.pre-spawn-environ"), "MALLOC_TRIM_THRESHOLD_": None}
