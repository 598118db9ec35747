"""The Python API for notebooks and scripts: run an experiment or a sweep and get its results.

    import cdrm_cosim
    run = cdrm_cosim.run("experiments/lcdr_circle.toml", set={"experiment.duration": 2.0},
                         fidelity="ideal-cable", out="runs/try", jobs="auto")
    run.status, run.reason          # "complete", None
    run.results                     # pandas DataFrame: time and every recorded column
    run.units["smc.position[1]"]    # "m"
    run.metadata                    # run.json (provenance, parameters, real-time factors)
    run.metrics                     # the report's metrics per loop (if the file has a [report])

    sweep = cdrm_cosim.sweep("sweeps/cdrm8_payload_robustness.toml", workers=2)
    sweep.table                     # sweep.csv as a DataFrame: parameters, metrics, status

``set`` takes the same keys as ``--set`` with Python values; errors in the files raise
:class:`plant_models.datafiles.ConfigError` (one line naming file, key and reason).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import pandas as pd


@dataclass
class Run:
    """A run directory: its status, results and metadata (read lazily from its files)."""

    path: Path

    @cached_property
    def metadata(self) -> dict[str, Any]:
        return json.loads((self.path / "run.json").read_text())

    @property
    def status(self) -> str:
        return self.metadata["status"]

    @property
    def reason(self) -> str | None:
        return self.metadata.get("reason")

    @cached_property
    def results(self) -> pd.DataFrame:
        """``results.csv``: ``time`` (s) and one column per recorded signal element."""
        return pd.read_csv(self.path / "results.csv")

    @property
    def units(self) -> dict[str, str]:
        """The unit of every column (SI)."""
        return dict(self.metadata.get("units", {}))

    @cached_property
    def metrics(self) -> list[dict[str, Any]]:
        """The report's metrics of every loop (``cdrm_cosim.reporting.report.LoopMetrics`` as dicts)."""
        if not (self.metadata.get("resolved_experiment") or {}).get("report"):
            return []
        from cdrm_cosim.reporting.report import loop_metrics

        return [m.__dict__ for m in loop_metrics(self.path)]


@dataclass
class Sweep:
    """A sweep directory: ``sweep.csv`` as a table, ``sweep.json``, each member's run."""

    path: Path

    @cached_property
    def summary(self) -> dict[str, Any]:
        return json.loads((self.path / "sweep.json").read_text())

    @property
    def status(self) -> str:
        return self.summary["status"]

    @cached_property
    def table(self) -> pd.DataFrame:
        return pd.read_csv(self.path / "sweep.csv")

    def member(self, index: int) -> Run:
        return Run(self.path / self.summary["members"][index]["run_dir"])


def _overrides(values: dict[str, Any] | None) -> list[str]:
    from cdrm_cosim.sweeps.spec import toml_value

    return [f"{key}={toml_value(value)}" for key, value in (values or {}).items()]


def run(experiment: str | Path, set: dict[str, Any] | None = None, fidelity: str | None = None,  # noqa: A002
        out: str | Path | None = None, figures: bool = False, progress: bool = False,
        jobs: int | str = "auto") -> Run:
    """Run an experiment file into ``out`` (default ``runs/<experiment name>``) and return the
    run. ``jobs``: as ``--jobs`` — the processes that step the experiment's independent parts
    ("auto": one per part, at most one per usable CPU, serial while other threads run in
    this process; 1: serially); the files are the same either way. A bad value raises
    :class:`cdrm_cosim.errors.UsageError`."""
    from cdrm_cosim.loading.experiment import load_experiment
    from cdrm_cosim.running.parallel_parts import parse_jobs
    from cdrm_cosim.running.runner import run_experiment

    processes = parse_jobs(jobs)
    loaded = load_experiment(experiment, _overrides(set), fidelity)
    out_dir = Path(out) if out is not None else Path("runs") / loaded.spec.experiment.name
    outcome = run_experiment(loaded, out_dir, show_progress=progress, jobs=processes)
    if figures and outcome.rows:
        from cdrm_cosim.reporting.figures import plot_run

        plot_run(out_dir)
    return Run(out_dir)


def sweep(sweep_file: str | Path, out: str | Path | None = None, workers: int | None = None,
          scheduler: str | None = None, resume: bool = False, figures: bool = True,
          max_members: int | None = None, set: dict[str, Any] | None = None) -> Sweep:  # noqa: A002
    """Run a sweep file (default output ``runs/sweeps/<sweep name>``) and return the sweep; a
    sweep of more than ``max_members`` members (default
    :data:`~cdrm_cosim.sweeps.spec.MAX_MEMBERS`) is refused before any member is made. ``set``
    overrides experiment values of every member, as ``run()``'s does."""
    from cdrm_cosim.sweeps.engine import run_sweep
    from cdrm_cosim.sweeps.spec import MAX_MEMBERS, default_out, load_sweep

    spec = load_sweep(sweep_file, _overrides(set))
    out_dir = Path(out) if out is not None else default_out(spec)
    outcome = run_sweep(spec, out_dir, workers, scheduler, resume, max_members=MAX_MEMBERS if max_members is None else max_members)
    if figures:
        from cdrm_cosim.sweeps.figures import plot_sweep

        plot_sweep(outcome, bool(spec.random))
    return Sweep(out_dir)
