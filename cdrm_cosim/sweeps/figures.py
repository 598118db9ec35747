"""A sweep's figures: each metric against each varied parameter (one marker colour per loop)
and, for random draws, each metric's histogram per loop."""

from __future__ import annotations

from pathlib import Path

from cdrm_cosim.sweeps.engine import SweepOutcome


def pretty_unit(unit: str) -> str:
    """:func:`cdrm_cosim.reporting.figures.pretty_unit` (imported when drawing: matplotlib with it)."""
    from cdrm_cosim.reporting.figures import pretty_unit as pretty

    return pretty(unit)


def plot_sweep(outcome: SweepOutcome, random: bool) -> list[Path]:
    """Write the figures into ``outcome.out_dir / "figures"``; return their paths."""
    done = [r for r in outcome.results if r.status == "complete"]
    if not done:
        return []
    figure_dir = outcome.out_dir / "figures"
    figure_dir.mkdir(exist_ok=True)
    coordinate_units = _coordinate_units(outcome)
    axes = parameter_axes(done)
    titles = {label: axis_title(label, _parameter_unit(outcome, key)) for label, key, _v in axes
              for key in [_parameter_key(done, label)]}
    metrics = sorted({column.split(".", 1)[1] for r in done for column in r.metrics})
    loops = sorted({column.split(".", 1)[0] for r in done for column in r.metrics})
    paths = []
    for metric in metrics:
        for label, file_key, values in axes:
            fig, ax = _axes(6, 4)
            for loop in loops:
                points = [(x, r.metrics.get(f"{loop}.{metric}")) for x, r in zip(values, done)]
                points = [(x, y) for x, y in points if y is not None]
                ax.plot([x for x, _ in points], [y for _, y in points], "o", markersize=4, label=loop)
            ax.set_xlabel(titles[label], fontsize=8)
            ax.set_ylabel(f"{metric} [{pretty_unit(_unit(metric, coordinate_units))}]")
            if min(values) > 0 and max(values) >= 10 * min(values):  # a gain grid spanning decades
                ax.set_xscale("log")
            if _base(metric) in ERROR_METRICS:
                ax.set_yscale("log")
            ax.grid(True, alpha=0.3)
            paths.append(_finish(fig, ax, f"{metric} against {titles[label].split(' [')[0]}",
                                 figure_dir / f"{_file_name(metric)}_vs_{file_key}.png"))
        if len(axes) == 2:
            paths += _grid_figures(metric, [(titles[label], key, values) for label, key, values in axes], done,
                                   loops, pretty_unit(_unit(metric, coordinate_units)), figure_dir)
        if random:
            fig, ax = _axes(6, 4)
            for loop in loops:
                values = [r.metrics[f"{loop}.{metric}"] for r in done if r.metrics.get(f"{loop}.{metric}") is not None]
                if values:
                    ax.hist(values, bins=min(20, max(5, len(values) // 3)), range=_histogram_range(values), alpha=0.6,
                            label=loop)
            ax.set_xlabel(f"{metric} [{pretty_unit(_unit(metric, coordinate_units))}]")
            ax.set_ylabel("members")
            paths.append(_finish(fig, ax, f"{metric}: distribution over {len(done)} members",
                                 figure_dir / f"{_file_name(metric)}_histogram.png"))
    return paths


def parameter_axes(done: list) -> list[tuple[str, str, list[float]]]:
    """Each varied parameter as numbers to plot the metrics against, one per member of
    ``done``: (axis label, file-name key, values). A number is taken as it is; a list of
    numbers (a gain vector, e.g. Γ = s·(1, 0.1, 0.001, 0.001)) by its first element that
    differs between members, labelled ``name[k]`` (1-based); other values are not drawn."""
    axes = []
    for parameter in done[0].member.parameters:
        values = [r.member.parameters[parameter] for r in done]
        name = parameter.split(",")[0]
        if all(_number(v) for v in values):
            axes.append((name, _safe(parameter), [float(v) for v in values]))
        elif all(isinstance(v, list) and v and len(v) == len(values[0]) and all(map(_number, v)) for v in values):
            varying = [k for k in range(len(values[0])) if len({float(v[k]) for v in values}) > 1]
            k = varying[0] if varying else 0
            axes.append((f"{name}[{k + 1}]", f"{_safe(parameter)}_{k + 1}", [float(v[k]) for v in values]))
    return axes


def axis_title(label: str, unit: str) -> str:
    """A parameter's axis label: its short name (the key's last part, ``Lambda[1]`` of
    ``blocks.c.params.Lambda[1]``) and its unit, ``frame_width [m]``."""
    return f"{label.rsplit('.', 1)[-1]} [{pretty_unit(unit)}]"


def _parameter_key(done: list, label: str) -> str:
    """The first sweep key (before any comma) whose axis ``label`` is."""
    for parameter in done[0].member.parameters:
        name = parameter.split(",")[0].strip()
        if label == name or label.startswith(name + "["):
            return name
    return label


def _parameter_unit(outcome: SweepOutcome, key: str) -> str:
    """The unit of a varied key, where one is known: a plant's start value
    (``plants.P.start.NAME``) by its FMU's model description, read from a member's run.json;
    else "–" (a block parameter declares none)."""
    import json

    parts = key.split(".")
    if len(parts) != 4 or parts[0] != "plants" or parts[2] != "start":
        return ""
    for result in outcome.results:
        try:
            metadata = json.loads((outcome.out_dir / "members" / result.member.name / "run.json").read_text())
            fmu = metadata["blocks"][parts[1]]["fmu"]
            from fmpy import read_model_description

            variables = read_model_description(fmu).modelVariables
            unit = next((v.unit or getattr(v.declaredType, "unit", None) for v in variables if v.name == parts[3]), None)
            return unit or ""
        except Exception:  # noqa: BLE001 - a label's unit is not worth failing the sweep's figures for
            continue
    return ""


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _grid_figures(metric: str, axes: list[tuple[str, str, list[float]]], done: list, loops: list[str], unit: str,
                  figure_dir: Path) -> list[Path]:
    """For a full grid over two parameters (a gain grid): per loop whose metric varies, the
    metric over the grid as coloured cells with their values (log colours for the errors)."""
    import numpy as np
    from matplotlib.colors import LogNorm

    (x_label, _xk, x_values), (y_label, _yk, y_values) = axes
    paths = []
    for loop in loops:
        cells = grid_cells(x_values, y_values, [r.metrics.get(f"{loop}.{metric}") for r in done])
        if cells is None:
            return []
        xs, ys, grid = cells
        if np.isnan(grid).all() or np.nanmin(grid) == np.nanmax(grid):  # nothing to show (a loop the grid leaves alone)
            continue
        fig, ax = _axes(6, 4.5)
        norm = LogNorm() if _base(metric) in ERROR_METRICS and np.nanmin(grid) > 0 else None
        image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", norm=norm)
        for (row, column), value in np.ndenumerate(grid):
            if np.isfinite(value):
                ax.text(column, row, f"{value:.2g}", ha="center", va="center", fontsize=7,
                        color="black" if image.norm(value) > 0.6 else "white")
        ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
        ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
        ax.set_xlabel(x_label, fontsize=8)
        ax.set_ylabel(y_label, fontsize=8)
        fig.colorbar(image, ax=ax, label=f"{metric} [{unit}]")
        paths.append(_finish(fig, ax, f"{loop}: {metric} over the grid", figure_dir / f"{_file_name(metric)}_grid_{loop}.png",
                             legend=False))
    return paths


def _axes(width: float, height: float):
    """A figure outside pyplot (:func:`cdrm_cosim.reporting.figures.new_figure`) and its one axes."""
    from cdrm_cosim.reporting.figures import new_figure

    fig = new_figure(width, height)
    return fig, fig.add_subplot()


def grid_cells(x_values: list[float], y_values: list[float], metric_values: list[float | None]):
    """The members' metric on their full grid: (sorted x values, sorted y values, array
    [y index, x index], NaN where a member has no value), or None when the members are not
    each cell of a grid once."""
    import numpy as np

    xs, ys = sorted(set(x_values)), sorted(set(y_values))
    if len(xs) * len(ys) != len(metric_values) or len(set(zip(x_values, y_values))) != len(metric_values):
        return None
    grid = np.full((len(ys), len(xs)), np.nan)
    for x, y, value in zip(x_values, y_values, metric_values):
        grid[ys.index(y), xs.index(x)] = np.nan if value is None else value
    return xs, ys, grid


def _finish(fig, ax, title: str, path: Path, legend: bool = True) -> Path:
    """Legend, title, layout; saved to ``path`` (written whole, :func:`cdrm_cosim.reporting.figures.save`)
    and closed."""
    from cdrm_cosim.reporting.figures import save

    if legend and ax.get_legend_handles_labels()[0]:  # a loop without values draws nothing to name
        ax.legend(fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    save(fig, path)
    return path


#: units of the metrics that have a fixed one (the errors are in the tracked coordinates' units)
_UNITS = {"min_tension": "N", "time_below_t_min": "s", "converged_at": "s", "max_tilt_deg": "deg",
          "infeasible_steps": "-", "real_time_factor": "-"}
#: the metrics in the tracked coordinates' units, drawn on a log scale
ERROR_METRICS = ("rms_error", "max_error", "steady_rms_error", "rms_per_coordinate")


def _histogram_range(values: list[float]) -> tuple[float, float]:
    """The values' range, widened when they (nearly) coincide — every loop holding t_min
    exactly, say — so that the bins have a width (numpy refuses bins narrower than the
    values' rounding)."""
    low, high = min(values), max(values)
    pad = 1e-3 * max(abs(low), abs(high), 1e-12)
    return (low - pad, high + pad) if high - low < pad else (low, high)


def _file_name(metric: str) -> str:
    """``rms_per_coordinate[2]`` → ``rms_per_coordinate_2`` (no brackets in file names)."""
    return metric.replace("[", "_").replace("]", "")


def _base(metric: str) -> str:
    """``rms_per_coordinate[2]`` → ``rms_per_coordinate``."""
    return metric.split("[", 1)[0]


def _unit(metric: str, coordinate_units: list[str]) -> str:
    if "[" in metric:  # one coordinate's: its own unit
        k = int(metric.split("[", 1)[1].rstrip("]"))
        return coordinate_units[k - 1] if k <= len(coordinate_units) else "-"
    if metric in ERROR_METRICS:
        return ",".join(sorted(set(coordinate_units))) or "-"
    return _UNITS.get(metric, "-")


def _coordinate_units(outcome: SweepOutcome) -> list[str]:
    """The units of the first loop's tracked coordinates, in order, from a member's run.json."""
    import json

    for result in outcome.results:
        try:
            metadata = json.loads((outcome.out_dir / "members" / result.member.name / "run.json").read_text())
            joint = metadata["resolved_experiment"]["report"]["loops"][0]["joint"]
            return [u or "-" for column, u in metadata["units"].items() if column.startswith(joint + "[")]
        except (OSError, ValueError, KeyError, IndexError):
            continue
    return []


def _safe(key: str) -> str:
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in key.split(",")[0])[-60:]
