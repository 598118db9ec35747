"""Running a sweep on Dask distributed (``docs/sweeps.md``): members dispatched as
(experiment file, overrides) to the workers of a local cluster or of a scheduler's, each a
normal run directory; ``sweep.csv`` (one row per member: its parameters, metrics, status and
wall time), ``sweep.json`` and figures beside them.

Before any member is dispatched the first member's experiment is loaded (which builds every
plant FMU into the cache) and run for one base tick (which compiles and caches every numba
kernel), and every worker loads it once (imports and caches warm), so the members only run. A member that fails, raises or whose worker
dies is recorded with its reason while the others complete; ``resume`` skips members whose
``run.json`` says ``complete`` and reruns the rest, so a sweep interrupted by Ctrl-C resumes to
the same ``sweep.csv`` (but for the wall times of the members run again).
"""

from __future__ import annotations

import csv
import json
import math
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from cdrm_cosim.running.dask_cluster import check_cluster_arguments, dask_client
from cdrm_cosim.running.results import strict_json
from cdrm_cosim.sweeps.spec import MAX_MEMBERS, Member, SweepSpec

#: the columns of sweep.csv after the parameters and metrics
TRAILING_COLUMNS = ("status", "wall_time_s")


#: a member whose run completed but whose metrics overflowed or are NaN
DIVERGED = "diverged"


@dataclass
class MemberResult:
    """What one member produced; ``status``: its run's (complete, stopped, failed,
    interrupted), ``diverged`` (complete, but a metric is not finite: the values grew without
    bound), or ``not run`` (docs/run_files.md)."""

    member: Member
    status: str
    reason: str | None = None
    wall_time_s: float | None = None
    metrics: dict[str, float | None] = field(default_factory=dict)


@dataclass
class SweepOutcome:
    out_dir: Path
    status: str  # complete (every member ran: some may have failed) | interrupted
    results: list[MemberResult]

    @property
    def counts(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for result in self.results:
            counts[result.status] = counts.get(result.status, 0) + 1
        return counts


def member_metrics(run_dir: Path, metrics: tuple[str, ...]) -> tuple[dict[str, float | None], list[str]]:
    """The report's metrics of a run directory, ``PLANT.metric`` per loop (the loop's tracked
    signal's block names it; empty if its experiment has no ``[report]``), as sweep.csv holds
    them (a float, or None when missing or not finite), and the names of those not finite."""
    from cdrm_cosim.reporting.report import loop_metrics

    metadata = json.loads((run_dir / "run.json").read_text())
    report = (metadata.get("resolved_experiment") or {}).get("report")
    if not report:
        return {}, []
    raw: dict[str, float | None] = {}
    for loop, measured in zip(report["loops"], loop_metrics(run_dir)):
        prefix = loop["joint"].split(".", 1)[0]
        for metric in metrics:
            value = getattr(measured, metric, None)
            if isinstance(value, tuple):  # one per tracked coordinate: PLANT.metric[1], [2], ...
                raw.update({f"{prefix}.{metric}[{k}]": v for k, v in enumerate(value, 1)})
            else:
                raw[f"{prefix}.{metric}"] = value
    not_finite = [name for name, value in raw.items() if value is not None and not math.isfinite(value)]
    return {name: None if value is None or name in not_finite else float(value) for name, value in raw.items()}, not_finite


def _member_status(status: str, reason: str | None, not_finite: list[str]) -> tuple[str, str | None]:
    """A complete run whose metrics are not all finite is ``diverged``, saying which."""
    if status == "complete" and not_finite:
        return DIVERGED, f"not finite (the run's values grew without bound): {', '.join(not_finite)}"
    return status, reason


def run_member(experiment: str, overrides: tuple[str, ...], fidelity: str | None, out_dir: str,
               metrics: tuple[str, ...]) -> dict[str, Any]:
    """One member, in a worker: load, run into ``out_dir``, collect the metrics. Never raises
    for the member's own failures: they come back as ``status`` and ``reason``."""
    from plant_models.datafiles import ConfigError

    from cdrm_cosim.loading.experiment import load_experiment
    from cdrm_cosim.running.runner import run_experiment

    start = time.perf_counter()
    try:
        loaded = load_experiment(experiment, list(overrides), fidelity)
        outcome = run_experiment(loaded, Path(out_dir), show_progress=False)
        values, not_finite = member_metrics(Path(out_dir), metrics) if outcome.rows else ({}, [])
        status, reason = _member_status(outcome.status, outcome.reason, not_finite)
    except ConfigError as err:
        status, reason, values = "failed", f"bad input: {err}", {}
    except Exception as err:  # noqa: BLE001 — a member's crash is recorded, never raised
        status, reason, values = "failed", f"{type(err).__name__}: {err}".splitlines()[0][:300], {}
    return {"status": status, "reason": reason, "wall_time_s": time.perf_counter() - start, "metrics": values}


def _recorded(run_dir: Path, member: Member, metrics: tuple[str, ...]) -> MemberResult | None:
    """The member's result as its run directory records it: None unless its run.json is a
    finished run's (for resume, and for the members that ended while a sweep was stopped)."""
    try:
        metadata = json.loads((run_dir / "run.json").read_text())
        if not isinstance(metadata, dict) or metadata.get("status") not in ("complete", "stopped", "failed", "interrupted"):
            return None
        values, not_finite = member_metrics(run_dir, metrics) if metadata.get("rows") else ({}, [])
    except (OSError, ValueError):  # a damaged run directory (a RunDirectoryError): the member runs again
        return None
    status, reason = _member_status(metadata["status"], metadata.get("reason"), not_finite)
    return MemberResult(member, status, reason, metadata.get("wall_time_s"), values)


def prepare(spec: SweepSpec, first: Member) -> None:
    """Build every FMU and compile every kernel once, before dispatch: the first member's
    experiment loaded and run for one base tick into a scratch directory."""
    from cdrm_cosim.loading.experiment import load_experiment
    from cdrm_cosim.running.runner import run_experiment

    overrides = list(first.overrides)
    probe = load_experiment(spec.experiment_path, overrides, spec.sweep.fidelity)
    tick = probe.tick_ns / 1e9
    with tempfile.TemporaryDirectory(prefix="cdrm-cosim-sweep-") as scratch:
        run_experiment(load_experiment(spec.experiment_path, overrides + [f"experiment.duration={tick!r}"],
                                       spec.sweep.fidelity), Path(scratch), show_progress=False)


def _warm_up(experiment: str, overrides: tuple[str, ...], fidelity: str | None) -> None:
    """On every worker before dispatch: load the first member's experiment once, which imports
    the toolchain and loads every compiled kernel and FMU from the caches."""
    from cdrm_cosim.loading.experiment import load_experiment

    load_experiment(experiment, list(overrides), fidelity)


def run_sweep(spec: SweepSpec, out_dir: Path, workers: int | None = None, scheduler: str | None = None,
              resume: bool = False, progress: Callable[[MemberResult, int, int], None] | None = None,
              max_members: int = MAX_MEMBERS) -> SweepOutcome:
    """Run every member (see the module docstring); ``progress(result, done, total)`` after
    each. A sweep of more than ``max_members`` members is refused (ConfigError) before any
    member is made."""
    check_cluster_arguments(workers, scheduler)
    spec.check_member_count(max_members)
    members = spec.members()
    out_dir.mkdir(parents=True, exist_ok=True)
    members_dir = out_dir / "members"
    results: dict[int, MemberResult] = {}
    if resume:
        for member in members:
            earlier = _recorded(members_dir / member.name, member, spec.sweep.metrics)
            if earlier is not None and earlier.status in ("complete", DIVERGED):
                results[member.index] = earlier
    pending = [m for m in members if m.index not in results]
    status = "complete"
    dispatch = {"members": len(pending), "wall_time_s": 0.0}
    if pending:
        prepare(spec, members[0])
        from distributed import as_completed

        connecting = time.perf_counter()
        client, cluster = dask_client(workers, scheduler)
        warming = time.perf_counter()
        client.run(_warm_up, str(spec.experiment_path), pending[0].overrides, spec.sweep.fidelity)
        started = time.perf_counter()
        dispatch["cluster_start_s"] = warming - connecting
        dispatch["worker_warm_up_s"] = started - warming
        try:
            futures = {client.submit(run_member, str(spec.experiment_path), member.overrides, spec.sweep.fidelity,
                                     str(members_dir / member.name), spec.sweep.metrics, key=f"{spec.sweep.name}-{member.name}",
                                     pure=False): member for member in pending}
            for future in as_completed(futures):
                member = futures[future]
                try:
                    value = future.result()
                    result = MemberResult(member, value["status"], value["reason"], value["wall_time_s"], value["metrics"])
                except Exception as err:  # noqa: BLE001 — a worker that died, a lost connection
                    result = MemberResult(member, "failed", f"{type(err).__name__}: {err}".splitlines()[0][:300])
                results[member.index] = result
                if progress is not None:
                    progress(result, len(results), len(members))
        except KeyboardInterrupt:
            status = "interrupted"
            for future in futures:
                future.cancel()
        finally:
            dispatch["wall_time_s"] = time.perf_counter() - started
            client.close()
            if cluster is not None:
                cluster.close()
    if status == "interrupted":  # the members that ended meanwhile, as their run directories say
        for member in members:
            if member.index not in results:
                ended = _recorded(members_dir / member.name, member, spec.sweep.metrics)
                if ended is None and (members_dir / member.name / "run.json").exists():  # it was running
                    ended = MemberResult(member, "interrupted", "the sweep was interrupted while it ran")
                if ended is not None:
                    results[member.index] = ended
    ordered = [results.get(m.index) or MemberResult(m, "not run", "the sweep was interrupted") for m in members]
    outcome = SweepOutcome(out_dir, status, ordered)
    write_tables(spec, outcome, dispatch)
    return outcome


def write_tables(spec: SweepSpec, outcome: SweepOutcome, dispatch: dict[str, Any]) -> None:
    """``sweep.csv`` and ``sweep.json`` of an outcome (rows in member order)."""
    results = outcome.results
    parameters = list(results[0].member.parameters) if results else []
    metric_columns: list[str] = []
    for result in results:
        metric_columns += [c for c in result.metrics if c not in metric_columns]
    widths = {p: _list_width([r.member.parameters[p] for r in results]) for p in parameters}
    headers = [column for p in parameters for column in ([p] if widths[p] is None else
                                                          [f"{p}[{k}]" for k in range(1, widths[p] + 1)])]
    with open(outcome.out_dir / "sweep.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["member", *headers, *metric_columns, *TRAILING_COLUMNS])
        for result in results:
            values = [v for p in parameters for v in ([result.member.parameters[p]] if widths[p] is None else
                                                      result.member.parameters[p])]
            metrics = [result.metrics.get(c) for c in metric_columns]
            writer.writerow([result.member.index, *map(_cell, values), *map(_cell, metrics), result.status,
                             _cell(result.wall_time_s)])
    summary = {
        "sweep": spec.sweep.name,
        "sweep_file": str(spec.path),
        "experiment": str(spec.experiment_path),
        "fidelity": spec.sweep.fidelity,
        "status": outcome.status,
        "counts": outcome.counts,
        "dispatch": dispatch,
        "members": [{"index": r.member.index, "run_dir": f"members/{r.member.name}", "parameters": r.member.parameters,
                     "overrides": list(r.member.overrides), "status": r.status, "reason": r.reason,
                     "wall_time_s": r.wall_time_s, "metrics": r.metrics} for r in results],
    }
    # strict JSON: a non-finite value (a parameter of inf) is null, named in "non_finite"
    (outcome.out_dir / "sweep.json").write_text(strict_json(summary) + "\n")


def _list_width(values: list) -> int | None:
    """n when every value of a parameter is a list of n numbers (a gain vector: sweep.csv
    gives it n numeric columns ``KEY[1]``…``KEY[n]``), else None (one column)."""
    lengths = {len(v) if isinstance(v, list) and v and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                          for x in v) else None for v in values}
    return lengths.pop() if len(lengths) == 1 else None


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return json.dumps(value)
    return value
