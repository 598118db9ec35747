"""Markdown reports comparing controlled loops across run directories.

Each run's experiment declares a ``[report]`` table (see :class:`cdrm_cosim.loading.experiment.
ReportSection`): the reference signal and, per loop, the joint, tension, motor-torque,
parameter-estimate and infeasible-count signals. The report draws, per run: the tracking
errors per coordinate, their norm on a log scale, the tracked coordinates against the
reference (q against q_d for joints; x, y, φ against the reference for a pose: coordinates
named by the robot model's ``dof_names``), the cable tensions per joint's cables with the
t_min line (a bound far off every tension named in the legend, not scaled to), θ̂ per
parameter kind (or a row per estimate), the motor torques by motor with ±motor_torque_max
(loops side by side, y shared along a row), and the robot at five times of the run (the pose strip of
:func:`cdrm_cosim.reporting.animation.pose_strip`). It tabulates RMS / max error after the transient,
θ̂'s convergence time by the norm and by every estimate, the minimum tension and the time any
cable spends below t_min from each loop's own tension metrics' start (its θ̂'s norm time,
or ``converged``; a loop without θ̂ from the start), infeasible steps and each loop's real-time factor.

A run with a failed (or stopped) part is reported too: each loop's metrics cover the rows
where its columns hold values (up to its part's end), and the section says which part ended
and why. Figures go to ``<report stem>_figures/`` beside the report, named after each run
directory; the report's earlier figures of those runs there are removed first. Every run is
read and checked before anything is written; a report that fails while drawing removes the
figures it drew and a figure folder it created. With ``parallel``, each run's figures are drawn
in a forked process of its own, all at once (the same files).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D
import pandas as pd

from cdrm_cosim.loading.signal_names import element_names, model_near, theta_layout
from cdrm_cosim.reporting import figures as F
from cdrm_cosim.reporting.animation import pose_strip
from cdrm_cosim.errors import UsageError
from cdrm_cosim.running.results import check_file_target, inside, strict_json, write_atomic
from cdrm_cosim.reporting.run_dir import RunDirectory, load_run, read_run_json


@dataclass(frozen=True)
class LoopMetrics:
    """Metrics of one loop of one run (SI units)."""

    run: str
    label: str
    #: s, this loop's own θ̂ convergence by the norm (or the experiment's ``converged``): its tension
    #: metrics count from here; None for a loop without θ̂ and no given time (its tensions count from the start)
    converged_at: float | None
    #: RMS over the samples after the transient *and over the coordinates* of each component e_i
    #: (their units): sqrt(mean_t mean_i e_i²) = RMS of ‖e‖ / sqrt(n) — per component, not of the norm
    rms_error: float
    max_error: float  # the largest |e_i| over the samples after the transient and the coordinates
    rms_per_coordinate: tuple[float, ...]  # each coordinate's RMS error after the transient
    min_tension: float | None  # N, from tension_from on
    time_below_t_min: float | None  # s, any cable below t_min - 0.5 N, from tension_from on
    infeasible_steps: int | None
    real_time_factor: float | None
    has_estimate: bool = True  # the loop records θ̂ (else it has no convergence time of its own)
    steady_rms_error: float | None = None  # from the report's steady_from on
    max_tilt_deg: float | None = None  # degrees, the platform's largest tilt from level
    time_above_t_max: float | None = None  # s, any cable above t_max + 0.5 N, after converging
    part_status: str = "complete"  # the status of the loop's independent part (failed: metrics up to its end)
    part_reason: str | None = None
    #: s, this loop's own θ̂ convergence by the norm: ‖θ̂(t) − θ̂_final‖ ≤ band·‖θ̂_final‖ from here on
    theta_converged_norm_at: float | None = None
    #: s, by every estimate: |θ̂_i(t) − θ̂_i,final| ≤ band·|θ̂_i,final| for every i from here on
    theta_converged_every_at: float | None = None
    #: s, where this loop's tension metrics start: its converged_at, else the start of the run
    tension_from: float = 0.0
    #: the smallest capacity margin along the loop's recorded path (a report's, not a sweep's:
    #: :mod:`cdrm_cosim.workspaces.path_margin`), in ``capacity_margin_unit``, and its time (s)
    min_capacity_margin: float | None = None
    capacity_margin_at: float | None = None
    capacity_margin_unit: str | None = None


def _columns(table: pd.DataFrame, signal: str) -> list[str]:
    prefix = f"{signal}["
    columns = [c for c in table.columns if c == signal or c.startswith(prefix)]
    if not columns:
        raise UsageError(f"signal {signal!r} not found in results.csv")
    return columns


_LOADED: dict[Path, tuple[tuple[int, int], RunDirectory]] = {}


def _loaded_run(run_dir: Path) -> RunDirectory:
    """The run directory read and checked (:func:`cdrm_cosim.reporting.run_dir.load_run`, once per file
    version: the report reuses what its checks loaded), its [report] table checked too."""
    key = Path(os.path.abspath(run_dir))
    try:
        stamp = ((run_dir / "results.csv").stat().st_mtime_ns, (run_dir / "run.json").stat().st_mtime_ns)
    except OSError:
        stamp = None
    cached = _LOADED.get(key)
    if stamp is not None and cached is not None and cached[0] == stamp:
        return cached[1]
    loaded = load_run(run_dir)
    loaded.report  # noqa: B018 - checked now: a run without a usable [report] table is refused here
    if stamp is not None:
        _LOADED.clear()  # one report's runs at a time
        _LOADED[key] = (stamp, loaded)
    return loaded


def _load(run_dir: Path) -> tuple[pd.DataFrame, dict, dict]:
    """results.csv, run.json and its [report] table."""
    loaded = _loaded_run(run_dir)
    return loaded.table, loaded.metadata, loaded.report


def theta_convergence(time: np.ndarray, theta: np.ndarray, band: float = 0.02) -> tuple[float, float] | None:
    """When θ̂ (rows × entries) settles, up to its last finite row (a failed part's end), as
    (by the norm, by every estimate): the first time from which on
    ‖θ̂(t) − θ̂_final‖ ≤ band·‖θ̂_final‖, and the first from which on every entry satisfies
    |θ̂_i(t) − θ̂_i,final| ≤ band·|θ̂_i,final|. An entry whose final value is (near) zero
    meets its band only once it stops moving at all, so the second time can be much later.
    None without a finite row."""
    finite = np.flatnonzero(np.isfinite(theta).all(axis=1))
    if not finite.size:
        return None
    theta, time = theta[: finite[-1] + 1], time[: finite[-1] + 1]
    final = theta[-1]

    def settled(outside: np.ndarray) -> float:
        if not outside.any():
            return float(time[0]) if len(time) else 0.0
        return float(time[min(np.nonzero(outside)[0][-1] + 1, len(time) - 1)])

    norm = settled(np.linalg.norm(theta - final, axis=1) > band * np.linalg.norm(final))
    every = settled(np.any(np.abs(theta - final) > band * np.abs(final), axis=1))
    return norm, every


def _loop_convergence(table: pd.DataFrame, report: dict, loop: dict) -> tuple[float, float] | None:
    if not loop.get("theta"):
        return None
    return theta_convergence(table["time"].to_numpy(), table[_columns(table, loop["theta"])].to_numpy(),
                             report.get("convergence_band", 0.02))


def convergence_time(table: pd.DataFrame, report: dict, loop: dict) -> float | None:
    """When ``loop``'s tension metrics start, from that loop alone: the report's ``converged``
    time, else the time the loop's own θ̂ settles **by the norm** (‖θ̂ − θ̂_final‖ within
    ``convergence_band`` of ‖θ̂_final‖, see :func:`theta_convergence`); None for a loop without
    θ̂ (its tensions count from the start)."""
    if report.get("converged") is not None:
        return float(report["converged"])
    times = _loop_convergence(table, report, loop)
    return None if times is None else times[0]


def torque_agreement(run_dir: Path) -> float | None:  # noqa: D401
    """Max over the samples after t = 0 of ‖τ_plant − τ_model‖ / ‖τ_model‖ for the report's
    torque pair."""
    table, _metadata, report = _load(run_dir)
    if not report.get("torque_model") or not report.get("torque_plant"):
        return None
    later = table["time"].to_numpy() > 0.0  # at t = 0 the plant has applied no input yet
    model = table[_columns(table, report["torque_model"])].to_numpy()[later]
    plant = table[_columns(table, report["torque_plant"])].to_numpy()[later]
    ratio = np.linalg.norm(plant - model, axis=1) / np.linalg.norm(model, axis=1)
    return float(np.nanmax(ratio)) if np.isfinite(ratio).any() else None


@np.errstate(over="ignore", invalid="ignore")  # a diverged run's errors square to inf: its metric says so
def loop_metrics(run_dir: Path) -> list[LoopMetrics]:
    """The metrics of every loop of one run (inf or NaN where the values overflowed)."""
    table, metadata, report = _load(run_dir)
    time = table["time"].to_numpy()
    after_transient = time >= report.get("transient", 1.0)
    t_min = report.get("t_min")
    reference = table[_columns(table, report["reference"])].to_numpy()
    step = float(np.median(np.diff(time))) if len(time) > 1 else 0.0
    metrics = []
    for loop in report["loops"]:
        own = _loop_convergence(table, report, loop)
        converged_at = convergence_time(table, report, loop)
        tension_from = 0.0 if converged_at is None else converged_at
        # tensions from this loop's θ̂ convergence; without θ̂ from the first sample after the
        # start, which a plant records before any command has reached it
        converged = (time >= tension_from) & (time > time[0]) if len(time) > 1 else time >= tension_from
        error = table[_columns(table, loop["joint"])].to_numpy() - reference
        valid = np.isfinite(error).all(axis=1)  # rows after a part's failure hold no values
        late = error[after_transient & valid]
        min_tension = time_below = time_above = None
        if loop.get("tension"):
            tension = table[_columns(table, loop["tension"])].to_numpy()
            tension = tension[converged & np.isfinite(tension).all(axis=1)]
            if len(tension):
                min_tension = float(tension.min())
                if t_min is not None:
                    time_below = float(np.any(tension < t_min - 0.5, axis=1).sum() * step)
                if report.get("t_max") is not None:
                    time_above = float(np.any(tension > report["t_max"] + 0.5, axis=1).sum() * step)
        steady = None
        if report.get("steady_from") is not None:
            tail = error[(time >= report["steady_from"]) & valid]
            steady = float(np.sqrt(np.mean(tail**2))) if tail.size else None
        tilt = None
        if loop.get("tilt"):
            tilts = np.abs(table[_columns(table, loop["tilt"])].to_numpy())
            tilt = float(np.degrees(np.nanmax(tilts))) if np.isfinite(tilts).any() else None
        infeasible = None
        if loop.get("infeasible"):
            counts = table[_columns(table, loop["infeasible"])[0]].to_numpy()
            counts = counts[np.isfinite(counts)]
            infeasible = int(counts[-1]) if counts.size else None  # the last count its part recorded
        metrics.append(LoopMetrics(
            run=_run_name(run_dir), label=loop["label"], converged_at=converged_at,
            rms_error=float(np.sqrt(np.mean(late**2))) if late.size else float("nan"),
            max_error=float(np.abs(late).max()) if late.size else float("nan"),
            rms_per_coordinate=tuple(float(v) for v in np.sqrt(np.mean(late**2, axis=0))) if late.size else (),
            min_tension=min_tension, time_below_t_min=time_below, infeasible_steps=infeasible,
            real_time_factor=_loop_real_time_factor(metadata, loop["joint"]),
            has_estimate=bool(loop.get("theta")), steady_rms_error=steady, max_tilt_deg=tilt,
            time_above_t_max=time_above, **_part_of(metadata, loop["joint"]),
            theta_converged_norm_at=None if own is None else own[0],
            theta_converged_every_at=None if own is None else own[1], tension_from=tension_from,
        ))
    return metrics


def _part_of(metadata: dict, joint_signal: str) -> dict:
    """The status and reason of the independent part that records the loop's joint signal."""
    for part in (metadata.get("parts") or {}).values():
        if joint_signal in part.get("signals", ()):
            return {"part_status": part.get("status") or "complete", "part_reason": part.get("reason")}
    status = metadata.get("status")
    ended = status in ("failed", "stopped", "interrupted", "running")  # running: a run killed before its final run.json
    return {"part_status": status if ended else "complete",
            "part_reason": metadata.get("reason") if ended else None}


def _ended_parts_text(metadata: dict) -> list[str]:
    """One line per part that did not run to the end."""
    return [f"- Part `{name}` {part.get('status')}: {part.get('reason')} — its loops' metrics and figures cover "
            "the rows up to then." for name, part in (metadata.get("parts") or {}).items()
            if part.get("status") not in (None, "complete")]


def _parts_text(metadata: dict) -> str:
    parts = metadata.get("parts") or {}
    if len(parts) < 2:
        return ""
    each = ", ".join(f"{name} {_fmt(part.get('real_time_factor'), '.1f')}" for name, part in parts.items())
    return f"; its {len(parts)} independent parts, each stepped on its own: {each}"


def _loop_real_time_factor(metadata: dict, joint_signal: str) -> float | None:
    """The real-time factor of the independent part that records the loop's joint signal
    (the loop on its own), else the run's."""
    for part in (metadata.get("parts") or {}).values():
        if joint_signal in part.get("signals", ()):
            return part.get("real_time_factor")
    return metadata.get("real_time_factor")


def _plant_of(signal: str) -> str:
    return signal.split(".", 1)[0]


class _Run:
    """What the figures of one run share: the table, run.json, the report table, units and
    each loop's robot model (looked up once)."""

    def __init__(self, table: pd.DataFrame, metadata: dict, report: dict, path: Path):
        self.table, self.metadata, self.report, self.path = table, metadata, report, path
        self.time = table["time"].to_numpy()
        self.units = F.Units(metadata)
        self._models: dict[str, object] = {}
        self.notes: list[str] = []  # what the run directory lacks or what was left out (cdrm_cosim.reporting.run_dir)

    def model(self, signal: str):
        block = _plant_of(signal)
        if block not in self._models:
            self._models[block] = model_near(self.metadata, block)
        return self._models[block]

    def names(self, signal: str, model_signal: str | None = None) -> list[str]:
        columns = _columns(self.table, signal)
        return element_names(self.metadata, columns, self.model(model_signal or signal))

    def unit(self, column: str) -> str:
        return self.units.column(column)

    def coordinates(self) -> list[tuple[str, str]]:
        """(name, unit) of each coordinate: the first loop's tracked signal, named after its
        robot model (dof_names), in run.json's units."""
        joint = self.report["loops"][0]["joint"]
        columns = _columns(self.table, joint)
        reference = _columns(self.table, self.report["reference"])
        units = [self.unit(c) for c in columns]
        units = [u if u != F.UNKNOWN_UNIT else self.unit(r) for u, r in zip(units, reference)]
        return list(zip(self.names(joint), units))


def _coordinate_labels(run: _Run) -> list[str]:
    """``name [unit]`` of each coordinate."""
    return [F.axis_label(name, unit) for name, unit in run.coordinates()]


def _joint_symbol(run: _Run) -> str | None:
    """``q`` when the loops track joints (their tracked port is ``q``), else None: a pose or a
    position is named by its own coordinates (x, y, φ), not q."""
    port = run.report["loops"][0]["joint"].split(".", 1)[-1]
    return "q" if port == "q" else None


def _coordinates_text(run: _Run) -> str:
    names = [name for name, _ in run.coordinates()]
    return ", ".join(names) if len(names) <= 6 else f"{names[0]} … {names[-1]}"


def _tracking_caption(run: _Run) -> str:
    q = _joint_symbol(run)
    return f"{q} against {q}_d" if q else f"{_coordinates_text(run)} against the reference"


def _loop_handles(loops: list[str], extra: list[tuple] = ()) -> tuple[list, list]:
    handles = [Line2D([], [], color=f"C{i % 10}") for i in range(len(loops))] + [h for h, _ in extra]
    return handles, list(loops) + [label for _, label in extra]


def _figure_errors(run: _Run, path: Path) -> None:
    """The tracking error of every loop per coordinate."""
    table, report = run.table, run.report
    reference = table[_columns(table, report["reference"])].to_numpy()
    coordinates = run.coordinates()
    n, cols = len(coordinates), 2 if len(coordinates) > 1 else 1
    rows = -(-n // cols)
    fig, axes = F.figure(rows, cols, width=10.5, row_height=1.7, legend_room=0.1)
    for i, loop in enumerate(report["loops"]):
        error = table[_columns(table, loop["joint"])].to_numpy() - reference
        t, e = F.decimate(run.time, error)
        for j in range(n):
            axes[j // cols, j % cols].plot(t, e[:, j], color=f"C{i % 10}", linewidth=0.9, label=loop["label"])
    for j, (name, unit) in enumerate(coordinates):
        ax = axes[j // cols, j % cols]
        ax.set_ylabel(F.axis_label(f"e {name}", unit), fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.axvline(report.get("transient", 1.0), color="black", linewidth=0.6, linestyle=":")
    for j in range(n, rows * cols):
        axes[j // cols, j % cols].set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel(F.axis_label("time", "s"))
    for j in range(n, rows * cols):  # the panel above an empty place shows the time axis
        axes[j // cols - 1, j % cols].xaxis.set_tick_params(labelbottom=True)
        axes[j // cols - 1, j % cols].set_xlabel(F.axis_label("time", "s"))
    q = _joint_symbol(run)
    what = f"e = {q} − {q}_d" if q else f"e = actual − reference, per coordinate ({_coordinates_text(run)})"
    F.header(fig, f"{report['title']}: tracking errors {what}",
             *_loop_handles([loop["label"] for loop in report["loops"]],
                            [(Line2D([], [], color="black", linestyle=":", linewidth=0.6), "end of transient")]))
    F.save(fig, path)


def _figure_error_norm(run: _Run, path: Path) -> None:
    """‖e‖ of every loop on a log scale, one panel per unit (coordinates of one unit only)."""
    table, report = run.table, run.report
    reference = table[_columns(table, report["reference"])].to_numpy()
    coordinates = run.coordinates()
    by_unit: dict[str, list[int]] = {}
    for j, (_name, unit) in enumerate(coordinates):
        by_unit.setdefault(unit, []).append(j)
    fig, axes = F.figure(len(by_unit), 1, width=10.5, row_height=2.6, legend_room=0.1)
    for ax, (unit, members) in zip(axes[:, 0], by_unit.items()):
        for i, loop in enumerate(report["loops"]):
            error = table[_columns(table, loop["joint"])].to_numpy()[:, members] - reference[:, members]
            norm = np.linalg.norm(error, axis=1)
            norm[~(norm > 0)] = np.nan  # log axis: exact zeros (the first sample) are not drawn
            t, v = F.decimate(run.time, norm)
            ax.semilogy(t, v, color=f"C{i % 10}", linewidth=0.9, label=loop["label"])
        ax.axvline(report.get("transient", 1.0), color="black", linewidth=0.6, linestyle=":")
        names = [coordinates[j][0] for j in members]
        over = names[0] if len(names) == 1 else f"{names[0]} … {names[-1]}"
        ax.set_ylabel(F.axis_label(f"‖e‖ ({over})", unit), fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    axes[-1, 0].set_xlabel(F.axis_label("time", "s"))
    F.header(fig, f"{report['title']}: tracking error norm (log scale)",
             *_loop_handles([loop["label"] for loop in report["loops"]]))
    F.save(fig, path)


def _figure_tracking(run: _Run, path: Path) -> None:
    """Each loop's tracked coordinates against the reference: a panel per group of coordinates
    (a CDRM joint's pitch and yaw: line style per coordinate), a colour per loop, the
    reference black."""
    table, report = run.table, run.report
    t, reference = F.decimate(run.time, table[_columns(table, report["reference"])].to_numpy())
    coordinates = run.coordinates()
    groups = F.group_elements([name for name, _ in coordinates])
    if len(groups) == 1:  # no grouping: a panel per coordinate
        groups = [(name, [j]) for j, (name, _) in enumerate(coordinates)]
    n, cols = len(groups), 2 if len(groups) > 1 else 1
    rows = -(-n // cols)
    fig, axes = F.figure(rows, cols, width=10.5, row_height=1.9, legend_room=0.1)
    loops = [(loop, F.decimate(run.time, table[_columns(table, loop["joint"])].to_numpy())[1])
             for loop in report["loops"]]
    for g, (group, members) in enumerate(groups):
        ax = axes[g // cols, g % cols]
        for m, j in enumerate(members):
            style = F._STYLES[m % len(F._STYLES)]
            for i, (loop, q) in enumerate(loops):
                ax.plot(t, q[:, j], color=f"C{i % 10}", linestyle=style, linewidth=0.9, label=loop["label"])
            ax.plot(t, reference[:, j], color="black", linestyle=style, linewidth=0.6, alpha=0.8, label="reference")
        units = {coordinates[j][1] for j in members}
        label = " / ".join(f"{coordinates[j][0]} ({F._STYLE_NAMES[m % len(F._STYLE_NAMES)]})" if len(members) > 1
                           else coordinates[j][0] for m, j in enumerate(members))
        ax.set_ylabel(F.axis_label(label, ", ".join(sorted(units))), fontsize=7)
        ax.grid(True, alpha=0.3)
    for j in range(n, rows * cols):
        axes[j // cols, j % cols].set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel(F.axis_label("time", "s"))
    for j in range(n, rows * cols):
        axes[j // cols - 1, j % cols].xaxis.set_tick_params(labelbottom=True)
        axes[j // cols - 1, j % cols].set_xlabel(F.axis_label("time", "s"))
    q = _joint_symbol(run)
    F.header(fig, f"{report['title']}: {_tracking_caption(run)}",
             *_loop_handles([loop["label"] for loop in report["loops"]],
                            [(Line2D([], [], color="black", linewidth=0.6), f"{q}_d (reference)" if q else "reference")]))
    F.save(fig, path)


#: how a bound is drawn: black (no data line is), a dash pattern of its own, thicker than the data
_LEVEL = {"color": "black", "linewidth": 1.4}
_LEVEL_STYLES = {"t_min": (0, (6, 2)), "t_max": (0, (1, 1.5)), "τ": (0, (6, 2, 1, 2))}


def _level_style(label: str):
    return next((style for key, style in _LEVEL_STYLES.items() if key in label), (0, (6, 2)))


def _converged_marker(ax, loop: dict, converged_at: float | None, fixed: bool) -> None:
    """The loop's own θ̂-converged line (its tension metrics' start), only on a loop that has θ̂."""
    if converged_at and loop.get("theta"):
        what = "given converged time" if fixed else "θ̂ converged (norm)"
        ax.axvline(converged_at, color="black", linewidth=0.8, linestyle=":", label=f"{what}: {converged_at:.2f} s")


def _figure_grouped(run: _Run, key: str, quantity: str, title: str, path: Path,
                    levels: list[tuple[float, str, str, str]] = (), converged_at: dict | None = None) -> bool:
    """One panel per loop that records ``key``, side by side with the y axis shared; the
    elements grouped (the CDRM's cables of one joint: a colour per joint, a line style per
    cable) and named in one legend; ``levels`` (value, label, colour, style) drawn as black
    horizontal lines of their own dash pattern where they lie near the data (else named in the
    legend as off scale, so that the data set the y range); each loop's own θ̂-converged line
    only on loops with θ̂."""
    loops, columns, names = _loops_recording(run, key)
    if not loops:
        return False
    table = run.table
    fixed = run.report.get("converged") is not None
    fig, axes = F.figure(1, len(loops), width=5.0 * len(loops) + 0.6, row_height=3.6, legend_room=2.6,
                         sharey=True)
    everything = np.concatenate([table[c].to_numpy().ravel() for c in columns])
    everything = everything[np.isfinite(everything)]
    low, high = (float(everything.min()), float(everything.max())) if everything.size else (0.0, 0.0)
    span = high - low
    handles: dict[str, object] = {}
    for c, loop in enumerate(loops):
        ax = axes[0, c]
        F.draw_lines(ax, run.time, table[columns[c]].to_numpy(), names[c], F.group_elements(names[c]), legend=False)
        for value, label, _colour, _style in levels:
            if low - 0.5 * span <= value <= high + 0.5 * span:
                ax.axhline(value, linestyle=_level_style(label or "τ"), label=label, **_LEVEL)
            elif label:  # a bound far off the data would squash it: named, not drawn
                where = "above" if value > high else "below"
                ax.plot([], [], linestyle=_level_style(label), label=f"{label} (off scale: {where} all)",
                        **_LEVEL)
        _converged_marker(ax, loop, (converged_at or {}).get(loop["label"]), fixed)
        ax.grid(True, alpha=0.3)
        ax.set_title(F.wrap(loop["label"], 4.6, 9), fontsize=9)
        ax.set_xlabel(F.axis_label("time", "s"))
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab and not lab.startswith("_"):
                handles.setdefault(lab, h)
    axes[0, 0].set_ylabel(F.axis_label(quantity, run.unit(columns[0][0])), fontsize=8)
    labels = list(handles)
    if len(labels) > F.MAX_LEGEND_ENTRIES + 4:  # many elements: the groups and the levels only
        groups = F.group_elements(names[0])
        keep = [lab for lab in labels if lab not in names[0]]
        labels = keep
        handles = {lab: handles[lab] for lab in keep}
        fig.text(0.99, 0.02, f"{len(names[0])} elements, {len(groups)} groups", ha="right", fontsize=7)
    axes[0, -1].legend(list(handles.values()), labels, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                       borderaxespad=0.0, ncol=1 if len(labels) <= 16 else 2)
    F.header(fig, f"{run.report['title']}: {title}")
    F.save(fig, path)
    return True


def _loops_recording(run: _Run, key: str) -> tuple[list[dict], list[list[str]], list[list[str]]]:
    """The loops of the report that record ``key``, each one's columns of it and their names."""
    loops = [loop for loop in run.report["loops"] if loop.get(key)]
    signals = [loop[key] if isinstance(loop[key], list) else [loop[key]] for loop in loops]
    columns = [[c for s in sigs for c in _columns(run.table, s)] for sigs in signals]
    names = [[n for s in sigs for n in run.names(s, loop["joint"])] for sigs, loop in zip(signals, loops)]
    return loops, columns, names


def _figure_estimate_rows(run: _Run, key: str, title: str, path: Path, converged: dict) -> bool:
    """Estimates without a layout (the KNTU's â, b̂): a row per estimate, a column per loop that
    records ``key``, each panel's y range its own, so that every estimate's change shows; each
    loop's θ̂-converged times marked."""
    loops, columns, names = _loops_recording(run, key)
    if not loops:
        return False
    table = run.table
    rows = max(len(c) for c in columns)
    width = 4.6 * len(loops) + 0.8
    fig, axes = F.figure(rows, len(loops), width=width, row_height=1.25, legend_room=0.3)
    fig.subplots_adjust(wspace=0.45)
    title_lines = 1
    for c, loop in enumerate(loops):
        for r in range(rows):
            ax = axes[r, c]
            if r >= len(columns[c]):
                ax.set_visible(False)
                continue
            column = columns[c][r]
            t, v = F.decimate(run.time, table[column].to_numpy())
            ax.plot(t, v, color="C0", linewidth=0.9, label=names[c][r])
            port = column.split(".", 1)[1].split("[")[0]
            ax.set_ylabel(F.axis_label(F.estimate_symbol(port, names[c][r]), run.unit(column)), fontsize=7)
            ax.grid(True, alpha=0.3)
            _mark_convergence(ax, converged.get(loop["label"]))
        text = F.wrap(loop["label"], 4.0, 8)
        title_lines = max(title_lines, text.count("\n") + 1)
        axes[0, c].set_title(text, fontsize=8)
    return _finish_estimates(run, fig, axes, title, title_lines, path)


def _mark_convergence(ax, times: tuple[float, float] | None) -> None:
    """The θ̂-converged times (by the norm, by every estimate) as vertical lines, if any."""
    if times is not None:
        ax.axvline(times[0], color="black", linewidth=0.8, linestyle=":")
        ax.axvline(times[1], color="black", linewidth=0.8, linestyle="-.")


def _finish_estimates(run: _Run, fig, axes, title: str, title_lines: int, path: Path) -> bool:
    """An estimate figure's time axes, its header with the convergence lines' legend (below
    ``title_lines`` of panel titles), saved."""
    for ax in axes[-1]:
        ax.set_xlabel(F.axis_label("time", "s"))
    extra = [(Line2D([], [], color="black", linestyle=":", linewidth=0.8), "θ̂ converged (norm)"),
             (Line2D([], [], color="black", linestyle="-.", linewidth=0.8), "θ̂ converged (every estimate)")]
    F.header(fig, f"{run.report['title']}: {title}", [h for h, _ in extra], [lab for _, lab in extra],
             gap_in=0.15 + title_lines * 8 * 1.3 / 72)
    F.save(fig, path)
    return True


def _figure_theta(run: _Run, path: Path, converged: dict[str, tuple[float, float] | None]) -> bool:
    """θ̂ of every loop that has one: per parameter kind (a row each) where the block's layout
    is known, coloured per body, else a row per estimate; the two convergence times marked."""
    loops = [loop for loop in run.report["loops"] if loop.get("theta")]
    if not loops:
        return False
    table = run.table
    layouts = [theta_layout(run.metadata, _columns(table, loop["theta"])) for loop in loops]
    if not all(layouts):
        return _figure_estimate_rows(run, "theta", "parameter estimates θ̂", path, converged)
    kinds = list(dict.fromkeys(layouts[0]["kinds"]))
    fig, axes = F.figure(len(kinds), len(loops), width=4.6 * len(loops) + 0.8,
                         row_height=1.9 if len(kinds) > 1 else 2.8, legend_room=2.0, sharey="row")
    title_lines = 1
    for c, (loop, layout) in enumerate(zip(loops, layouts)):
        columns = _columns(table, loop["theta"])
        for r, kind in enumerate(kinds):
            panel = F._panels(run.metadata, run.units, "theta_hat", columns)[r]
            F._draw_theta(axes[r, c], run.time, table[panel["columns"]].to_numpy(), panel,
                          legend=c == len(loops) - 1)
            if c == 0:
                axes[r, c].set_ylabel(panel["ylabel"], fontsize=8)
                F.mark_symlog(axes[r, c])
        times = converged.get(loop["label"])
        for r in range(len(kinds)):
            ax = axes[r, c]
            ax.grid(True, alpha=0.3)
            _mark_convergence(ax, times)
        text = F.wrap(loop["label"] + ("" if times is None else
                      f" — θ̂ converged: {times[0]:.2f} s (norm), {times[1]:.2f} s (every estimate)"), 4.2, 8)
        title_lines = max(title_lines, text.count("\n") + 1)
        axes[0, c].set_title(text, fontsize=8)
    return _finish_estimates(run, fig, axes, "parameter estimates θ̂", title_lines, path)


def _figure_path(run: _Run, path: Path) -> Path | None:
    """The report's two ``path`` coordinates of every loop against the reference's (the
    LCDR's X-Y circle, Alikhani & Vali Fig. 3-4), one panel per loop."""
    table, report = run.table, run.report
    if not report.get("path"):
        return None
    i, j = report["path"]
    reference = table[_columns(table, report["reference"])].to_numpy()
    loops = report["loops"]
    coordinates = run.coordinates()
    fig = F.new_figure(4.2 * len(loops), 4.6)
    axes = fig.subplots(1, len(loops), squeeze=False)
    fig.subplots_adjust(left=0.9 / (4.2 * len(loops)), right=0.98, top=0.86, bottom=0.12, wspace=0.3)
    for ax, loop in zip(axes[0], loops):
        columns = _columns(table, loop["joint"])
        ax.plot(reference[:, i], reference[:, j], color="0.5", linestyle="--", linewidth=1.0, label="desired")
        ax.plot(table[columns[i]], table[columns[j]], linewidth=1.0, label="actual")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(F.axis_label(*coordinates[i]), fontsize=8)
        ax.set_ylabel(F.axis_label(*coordinates[j]), fontsize=8)
        ax.set_title(loop["label"], fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    F.header(fig, f"{report['title']}: path", fontsize=9)
    F.save(fig, path)
    return path


def _figure_tilt(run: _Run, path: Path) -> Path | None:
    """Every loop's platform tilt from level (degrees) on one axes."""
    table, report = run.table, run.report
    loops = [loop for loop in report["loops"] if loop.get("tilt")]
    if not loops:
        return None
    fig, axes = F.figure(1, 1, width=10.0, row_height=2.8, legend_room=3.0)
    ax = axes[0, 0]
    for loop in loops:
        t, v = F.decimate(run.time, np.degrees(table[_columns(table, loop["tilt"])[0]].to_numpy()))
        ax.plot(t, v, linewidth=1.0, label=loop["label"])
    ax.set_xlabel(F.axis_label("time", "s"))
    ax.set_ylabel(F.axis_label("tilt", "deg"))
    ax.grid(True, alpha=0.3)
    F.legend_outside(ax)
    F.header(fig, f"{report['title']}: platform tilt from level")
    F.save(fig, path)
    return path


def _fmt(value, spec: str) -> str:
    return "–" if value is None else format(value, spec)


_FIGURE_KEYS = ("joint_errors", "error_norm", "tracking", "tension", "theta", "estimates", "motor_torque", "path",
                "tilt", "pose_strip")


def figure_directory(out: Path) -> Path:
    """The report's figure folder, beside the report file."""
    out = Path(out)
    return inside(out.parent, out.stem + "_figures", "report name")


def _run_name(run_dir: Path) -> str:
    """The name a run directory's figures and table rows go by (``.`` is the current directory's)."""
    return Path(os.path.abspath(run_dir)).name


def check_report_target(out: Path, flag: str = "--out") -> None:
    """``out`` can be written as the report (a regular file or a new one, in a usable
    directory, its figure folder a directory there): an OutputError (one line) otherwise."""
    out = Path(out)
    check_file_target(out, flag)
    figures = figure_directory(out)
    if figures.exists() and not figures.is_dir():
        raise UsageError(f"{flag}: {figures} exists and is not a directory (the report's figure folder)")


def _own_figures(figure_dir: Path, name: str) -> list[Path]:
    """The files in ``figure_dir`` named as this module names run ``name``'s figures (with the
    ``.png.tmp`` a drawing killed while writing may leave, and the robot sketches
    ``<name>_robot_<row>.png`` that reports before the pose strip drew)."""
    if not figure_dir.is_dir():
        return []
    own = {f"{name}_{key}.png{tmp}" for key in _FIGURE_KEYS for tmp in ("", ".tmp")}
    robot = re.compile(re.escape(name) + r"_robot_\d+\.png")
    return [path for path in figure_dir.iterdir()
            if (path.name in own or robot.fullmatch(path.name)) and (path.is_file() or path.is_symlink())]


def _remove_stale_figures(figure_dir: Path, name: str) -> None:
    """Remove the figures an earlier report drew for run ``name``."""
    for path in _own_figures(figure_dir, name):
        path.unlink()


def _timing_text(metadata: dict) -> str:
    """Simulated time, the stepping wall time and the whole run's wall time, said apart; whether
    the independent parts were stepped in parallel (run.json ``jobs`` > 1) or one after the
    other. With parallel parts the run's real-time factor is ``real_time_factor_overall`` (the
    simulated time over the run's wall time): the parts' summed stepping times are what stepping
    costs, not how long the run took."""
    parts = metadata.get("parts") or {}
    duration = metadata.get("last_recorded_time_s") or metadata.get("duration_s")
    jobs = metadata.get("jobs")
    parallel = len(parts) > 1 and isinstance(jobs, int) and not isinstance(jobs, bool) and jobs > 1
    stepping = None
    if parts and all(part.get("stepping_wall_time_s") is not None for part in parts.values()):
        stepping = sum(part["stepping_wall_time_s"] for part in parts.values())
    elif metadata.get("real_time_factor") and duration:
        stepping = duration / metadata["real_time_factor"]
    text = f"{_fmt(duration, 'g')} s simulated"
    each = ""
    if len(parts) > 1 and stepping is not None:
        each = ", ".join(f"{name} {part['stepping_wall_time_s']:.2f} s ({_fmt(part.get('real_time_factor'), '.1f')}×)"
                         for name, part in parts.items())
    if parallel:
        text += (f"; its {len(parts)} independent parts were stepped in parallel, in {min(jobs, len(parts))} "
                 f"processes (run.json `jobs` = {jobs})")
        if each:
            text += f", each taking: {each}"
        if metadata.get("wall_time_s") is not None:
            text += (f"; the run as a whole took {metadata['wall_time_s']:.2f} s of wall time: real-time factor "
                     f"**{_fmt(metadata.get('real_time_factor_overall'), '.1f')}** (simulated time over the run's "
                     "wall time, with setup, the first tick, forking the part processes and writing results; "
                     "without loading the experiment, building FMUs and drawing figures)")
        if stepping is not None:
            text += (f"; the parts' stepping summed to {stepping:.2f} s (what stepping costs, factor "
                     f"{_fmt(metadata.get('real_time_factor'), '.1f')}, not the run's duration)")
        return text
    if stepping is not None:
        text += (f"; stepping took {stepping:.2f} s of wall time (real-time factor "
                 f"{_fmt(metadata.get('real_time_factor'), '.1f')}")
        if each:
            text += f"; its {len(parts)} independent parts, stepped one after the other in one process: {each}"
        text += ")"
    if metadata.get("wall_time_s") is not None:
        text += (f"; the run as a whole took {metadata['wall_time_s']:.2f} s of wall time (with setup, the first tick "
                 f"and writing results; without loading the experiment, building FMUs and drawing figures: "
                 f"overall factor {_fmt(metadata.get('real_time_factor_overall'), '.1f')})")
    return text


def _figures_of_run(run: _Run, name: str, figure_dir: Path, out: Path, metrics: list[LoopMetrics],
                    written: list[Path]) -> list[str]:
    """Draw one run's figures (each path appended to ``written`` before it is drawn); the
    Markdown lines that show them."""
    report = run.report
    lines: list[str] = []

    def target(key: str) -> Path:
        path = inside(figure_dir, f"{name}_{key}.png", "run directory name")
        written.append(path)
        return path

    def show(title: str, path: Path) -> None:
        lines.append(f"![{title}]({path.relative_to(out.parent)})")

    errors = target("joint_errors")
    _figure_errors(run, errors)
    show("tracking errors", errors)
    norm = target("error_norm")
    _figure_error_norm(run, norm)
    show("tracking error norm, log scale", norm)
    tracking = target("tracking")
    _figure_tracking(run, tracking)
    show(_tracking_caption(run), tracking)
    labels = _coordinate_labels(run)
    lines += ["", "RMS tracking error of each coordinate after the transient:", "",
              "| loop | " + " | ".join(labels) + " |", "|---|" + "---:|" * len(labels)]
    lines += [f"| {m.label} | " + " | ".join(f"{v:.3e}" for v in m.rms_per_coordinate) + " |" for m in metrics]
    lines.append("")
    converged_at = {m.label: m.converged_at for m in metrics}  # each loop's own
    t_min, t_max = report.get("t_min"), report.get("t_max")
    levels = [(t_min, f"t_min = {t_min:g} N", "red", "--")] if t_min is not None else []
    if t_max is not None:
        levels.append((t_max, f"t_max = {t_max:g} N", "darkred", "-."))
    figure = target("tension")
    if _figure_grouped(run, "tension", "t", "cable tensions", figure, levels, converged_at):
        show("cable tensions", figure)
    converged = {m.label: (m.theta_converged_norm_at, m.theta_converged_every_at) for m in metrics
                 if m.theta_converged_norm_at is not None}
    figure = target("theta")
    if _figure_theta(run, figure, converged):
        show("parameter estimates θ̂", figure)
    figure = target("estimates")
    if _figure_estimate_rows(run, "estimates", "further parameter estimates", figure, converged):
        show("further parameter estimates", figure)
    torque_loops = [loop for loop in report["loops"] if loop.get("motor_torque")]
    drive = getattr(run.model(torque_loops[0]["joint"]), "drive", None) if torque_loops else None
    limit = getattr(drive, "motor_torque_max", None)
    limits = [(limit, f"±τ_m,max = {limit:g} N·m", "red", "--"), (-limit, "", "red", "--")] if limit else []
    figure = target("motor_torque")
    if _figure_grouped(run, "motor_torque", "τ_m", "motor torques", figure, limits, converged_at):
        show("motor torques", figure)
    for key, draw in (("path", _figure_path), ("tilt", _figure_tilt)):
        figure = draw(run, target(key))
        if figure is not None:
            show(key, figure)
    try:  # five poses side by side, cables coloured by tension, the reference ghosted
        strip = pose_strip(run.path, None, None, target("pose_strip"))
    except UsageError:  # the run records no pose to draw
        written.pop()
    else:
        show("the robot at five times of the run", strip)
    return lines


def write_report(run_dirs: list[Path], out: Path, parallel: bool = False, notes: list[str] | None = None) -> Path:
    """Write the Markdown report ``out`` (figures beside it) for the given run directories;
    ``parallel``: each run's figures drawn in a process of its own, all at once (forked, see
    :mod:`cdrm_cosim.running.background`; the same files). Everything is read and checked first; a
    report that fails while drawing leaves neither its new figures nor a figure folder it
    created. A damaged or unfinished run that can still be reported (:mod:`cdrm_cosim.reporting.run_dir`)
    gets its notes in its section, and appended to ``notes``."""
    out = Path(out)
    run_dirs = [Path(d) for d in run_dirs]
    check_report_target(out)
    names: dict[str, Path] = {}
    for run_dir in run_dirs:
        name = _run_name(run_dir)
        if name in names:
            raise UsageError(f"run directories {names[name]} and {run_dir} have the same name {name!r}: "
                             "their report figures would overwrite each other")
        names[name] = run_dir
        inside(out.parent, f"{name}_joint_errors.png", "run directory name")
    loaded = []
    skipped = []
    for run_dir in run_dirs:  # every run directory checked, its metrics computed, before anything is written
        if len(run_dirs) > 1 and not _has_report_table(run_dir):
            skipped.append(f"{run_dir}: its experiment has no [report] table, skipped (`cdrm-cosim plot {run_dir}` "
                           "draws its signals)")
            continue
        table, metadata, report = _load(run_dir)
        run = _Run(table, metadata, report, run_dir)
        run.notes = list(_loaded_run(run_dir).notes)
        if notes is not None:
            notes.extend(run.notes)
        loaded.append((run_dir, run, _with_path_margins(run, loop_metrics(run_dir)), torque_agreement(run_dir)))
    if not loaded:  # every run lacks a [report] table: refused as a single one is
        _load(run_dirs[0])
    if notes is not None:
        notes.extend(skipped)
    figure_dir = figure_directory(out)
    created = not figure_dir.exists()
    written: list[Path] = []
    try:
        figure_dir.mkdir(parents=True, exist_ok=True)
        text = _report_text(loaded, figure_dir, out, written, parallel, skipped)
        write_atomic(out, text)
        write_atomic(out.parent / (out.stem + "_metrics.json"),
                     strict_json([m.__dict__ for _d, _r, metrics, _a in loaded for m in metrics]) + "\n")
    except BaseException:
        for path in written:
            if path.is_file() or path.is_symlink():
                path.unlink()
        if created and figure_dir.is_dir() and not any(figure_dir.iterdir()):
            figure_dir.rmdir()
        raise
    return out


def _with_path_margins(run: _Run, metrics: list[LoopMetrics]) -> list[LoopMetrics]:
    """Each loop's metrics with the smallest capacity margin along its recorded path, where its
    pose signal is a robot plant's (:func:`~cdrm_cosim.workspaces.path_margin.path_margin`)."""
    from cdrm_cosim.workspaces.path_margin import path_margin

    out = []
    for loop, m in zip(run.report["loops"], metrics):
        found = path_margin(run.table, run.metadata, loop["joint"])
        out.append(m if found is None else replace(m, min_capacity_margin=found.minimum,
                                                   capacity_margin_at=found.time_s, capacity_margin_unit=found.unit))
    return out


def _figures_and_paths(run: _Run, name: str, figure_dir: Path, out: Path,
                       metrics: list[LoopMetrics]) -> tuple[list[str], list[Path]]:
    """:func:`_figures_of_run`'s lines and the paths it wrote (what a drawing process sends back)."""
    written: list[Path] = []
    return _figures_of_run(run, name, figure_dir, out, metrics, written), written


def _draw_runs(loaded, figure_dir: Path, out: Path, written: list[Path], parallel: bool) -> list[list[str]]:
    """Each run's figures and the Markdown lines that show them: one run after the other, or
    (``parallel``, several runs) every run in a forked process at once. A failed drawing
    process is raised as one line (a UsageError for bad input, else a RuntimeError), the
    files of every run's figures counted as written (for the caller to remove)."""
    if not parallel or len(loaded) < 2:
        return [_figures_of_run(run, _run_name(run_dir), figure_dir, out, metrics, written)
                for run_dir, run, metrics, _agreement in loaded]
    from cdrm_cosim.running.background import Background

    with Background() as jobs:
        for run_dir, run, metrics, _agreement in loaded:
            jobs.submit(_run_name(run_dir), _figures_and_paths, run, _run_name(run_dir), figure_dir, out, metrics)
        outcomes = jobs.wait()
    for outcome in outcomes:
        written.extend(outcome.value[1] if outcome.error is None else _own_figures(figure_dir, outcome.label))
    failed = next((outcome for outcome in outcomes if outcome.error is not None), None)
    if failed is not None:
        raise (UsageError if failed.usage else RuntimeError)(f"report figures of {failed.label}: {failed.error}")
    return [outcome.value[0] for outcome in outcomes]


def _has_report_table(run_dir: Path) -> bool:
    """Whether the run's experiment declares a ``[report]`` table (a run directory that cannot be
    read, or a killed run without its resolved experiment, counts as having one: it is refused
    as before, by :func:`_load`)."""
    try:
        resolved = read_run_json(Path(run_dir)).get("resolved_experiment")
    except UsageError:
        return True
    return not isinstance(resolved, dict) or bool(resolved.get("report"))


def _report_text(loaded, figure_dir: Path, out: Path, written: list[Path], parallel: bool,
                 skipped: list[str] = ()) -> str:
    lines = ["# cdrm-cosim report", ""]
    if skipped:
        lines += [f"> **Skipped:** {note}." for note in skipped] + [""]
    all_metrics: list[LoopMetrics] = []
    sections = []
    for run_dir, *_rest in loaded:
        _remove_stale_figures(figure_dir, _run_name(run_dir))
    drawn = _draw_runs(loaded, figure_dir, out, written, parallel)
    for (run_dir, run, metrics, agreement), figure_lines in zip(loaded, drawn):
        metadata, report = run.metadata, run.report
        all_metrics.extend(metrics)
        name = _run_name(run_dir)
        section = [f"## {report['title']} (`{name}`)", "",
                   f"Experiment `{metadata.get('experiment_file')}`, status **{metadata.get('status')}**"
                   + (f" ({metadata.get('reason')})" if metadata.get("reason") else "")
                   + f": {_timing_text(metadata)}.", ""]
        if run.notes:
            section += [f"> **Note:** {note}." for note in run.notes] + [""]
        ended = _ended_parts_text(metadata)
        if ended:
            section += ended + [""]
        if agreement is not None:
            section += [f"Model against plant: the plant's joint torques from the model's tensions differ from the "
                        f"model's inverse-dynamics torques by at most **{100 * agreement:.4f} %** (relative norm over "
                        f"the joints, every recorded sample).", ""]
        section += figure_lines
        section.append("")
        sections.append(section)
    bands = sorted({f"{100 * r.report.get('convergence_band', 0.02):g} %" for _d, r, _m, _a in loaded})
    lines += [
        "## Metrics",
        "",
        "RMS error: the root mean square of the tracking error's components e_i = q_i − q_d,i, pooled over "
        "the samples after each run's transient and over the coordinates (in their units: rad for joints) — "
        "per component, not of the norm (it is the RMS of ‖e‖ divided by √n); each run's section has it per "
        "coordinate. Max error: the largest |e_i| over those samples and coordinates. θ̂ convergence, per loop "
        f"with θ̂, two ways (band {', '.join(bands)}): **norm** — the first time from which on "
        "‖θ̂ − θ̂_final‖ ≤ band·‖θ̂_final‖; **every estimate** — the first time from which on every entry is "
        "within the band of its own final value (entries whose final value is near zero hold this one late). "
        "The tension metrics (minimum tension, time with any cable below t_min − 0.5 N) of each loop count from "
        "its column *tension metrics from*: that loop's own **norm** time (or the experiment's `converged`); a "
        "loop without θ̂ (a PID loop) from the start of the run. Real-time factor of each loop: simulated time "
        "over the wall time of its own stepping (the loops of a run share no signal and are stepped as "
        "separate parts).",
        "",
        "| run | loop | RMS error, per component [coordinates' units] | max error | θ̂ converged (norm) [s] | "
        "θ̂ converged (every estimate) [s] | tension metrics from [s] | min tension [N] | time below t_min [s] | "
        "infeasible steps | real-time factor (loop) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for m in all_metrics:
        label = m.label if m.part_status == "complete" else f"{m.label} ({m.part_status})"
        lines.append(f"| {m.run} | {label} | {m.rms_error:.3e} | {m.max_error:.3e} | "
                     f"{_fmt(m.theta_converged_norm_at, '.2f')} | {_fmt(m.theta_converged_every_at, '.2f')} | "
                     f"{m.tension_from:.2f} | {_fmt(m.min_tension, '.2f')} | "
                     f"{_fmt(m.time_below_t_min, '.3f')} | {_fmt(m.infeasible_steps, 'd')} | {_fmt(m.real_time_factor, '.1f')} |")
    lines.append("")
    platform = [m for m in all_metrics if (m.steady_rms_error, m.max_tilt_deg, m.time_above_t_max) != (None, None, None)]
    if platform:
        lines += ["Where the experiments declare them: steady-state RMS error (from the report's `steady_from` on), "
                  "the platform's largest tilt from level, and the time any cable spends above t_max + 0.5 N.", "",
                  "| run | loop | steady-state RMS error | max tilt [deg] | time above t_max [s] |", "|---|---|---:|---:|---:|"]
        lines += [f"| {m.run} | {m.label} | {_fmt(m.steady_rms_error, '.3e')} | {_fmt(m.max_tilt_deg, '.4f')} | "
                  f"{_fmt(m.time_above_t_max, '.3f')} |" for m in platform]
        lines.append("")
    margins = [m for m in all_metrics if m.min_capacity_margin is not None]
    if margins:
        lines += ["Capacity margin along each loop's path: at the recorded poses (about 200 evenly spaced, "
                  "then every one around the smallest), the signed distance of the robot's gravity wrench to the boundary of its "
                  "available wrench set {A(q) t : t_min ≤ t ≤ t_max} (the workspace analysis' wrench-feasible "
                  "margin, docs/workspace.md); its smallest value and when. Negative: the path passed a pose where "
                  "the cables cannot hold the robot at rest within their bounds.", "",
                  "| run | loop | min capacity margin | at [s] |", "|---|---|---:|---:|"]
        lines += [f"| {m.run} | {m.label} | {m.min_capacity_margin:.4g} {m.capacity_margin_unit} | "
                  f"{m.capacity_margin_at:.3f} |" for m in margins]
        lines.append("")
    for section in sections:
        lines += section
    return "\n".join(lines) + "\n"
