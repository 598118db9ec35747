"""Figures of a run: one PNG per block, one panel per recorded port (or per group of its
elements), units on every axis. Each PNG is ``RUN_DIR/<block>.png``, refused (one-line error)
when a block name would put it outside the run directory.

Also the drawing toolkit the report (:mod:`cdrm_cosim.reporting.report`) and ``cdrm-cosim
inverse-dynamics`` share:

- **Element names.** A line is named by its element's name in the robot's own terms
  (:mod:`cdrm_cosim.loading.signal_names`, as run.json's ``signals`` give them: coordinates,
  cables, motors, θ̂ parameters). Cables named ``cable{k}_{j}`` (the CDRM's cables of joint k)
  are grouped per joint k; θ̂ is grouped per parameter kind (mass, first moments, inertia,
  friction), coloured per body.
- **Units.** From run.json's ``units`` (which give a generic block, a reference or a PID, the
  unit of what it feeds: :mod:`cdrm_cosim.loading.signal_units`) and, for a ``cdrm_adaptive`` block's
  θ̂, its parameters' units. An axis whose unit is not known says ``[–]``.
- **Names.** A unit is written as a reader writes it (run.json's ``N.m``, ``kg.m2`` as N·m,
  kg·m²: :func:`pretty_unit`), a coordinate with its Greek letter (``phi_G`` as φ_G), a motor's
  signal by motor (``motor1_1``, the motor of ``cable1_1``).
- **Layout.** A figure's title sits at its top left, wrapped to its width, and a figure-wide
  legend in rows under it, never over it (:func:`header`); panels side by side that do not share
  their y axis get room for their own labels; estimates of very different sizes get a panel each
  or a symmetric log axis (:func:`show_small_changes`), so that each one's change shows.
- **Speed.** Agg, fixed margins (no ``tight_layout``), legends at a fixed place with a bounded
  number of entries, and lines decimated to a min/max envelope when a run has many more rows
  than the figure has pixels (:func:`decimate`), so every peak is still drawn.
"""

from __future__ import annotations

import io
import json
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from cdrm_cosim.loading.signal_names import GREEK, element_names, theta_layout  # noqa: E402
from cdrm_cosim.running.results import inside, write_atomic  # noqa: E402

#: lines of one panel drawn with one legend entry each at most; beyond, a legend per group
MAX_LEGEND_ENTRIES = 16
#: decimate a line to a min/max envelope when it has more than this many points per pixel column
_POINTS_PER_PIXEL = 4
DPI = 100
#: PNG without the matplotlib version (deterministic bytes across versions of the same data)
PNG_METADATA = {"Software": None}
UNKNOWN_UNIT = "–"
_KIND_TITLES = {"mass": "mass m", "first_moment": "first moment m·c", "inertia": "inertia I_o",
                "friction": "friction F_v"}
_STYLES = ("-", "--", ":", "-.", (0, (5, 1, 1, 1)), (0, (1, 2)))
_STYLE_NAMES = ("solid", "dashed", "dotted", "dash-dot", "long dash-dot", "sparse dots")
_CABLE_GROUP = re.compile(r"^(?P<group>.*?\d+)_(?P<member>\d+)$")


def new_figure(width: float, height: float) -> Figure:
    """A figure outside pyplot (no interactive hooks on every change: markedly faster)."""
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    return fig


def save(fig, path: Path) -> None:
    """``fig`` as a PNG at :data:`DPI`, compressed fast (zlib level 1: the same pixels as the
    default level 6; the block figures of a flagship run 8 % larger in all, 5-10 % less drawing
    time). Encoded in memory, then written by :func:`~cdrm_cosim.running.results.write_atomic`: a
    drawing process killed midway (Ctrl-C) leaves no partial PNG under ``path``."""
    encoded = io.BytesIO()
    fig.savefig(encoded, format="png", dpi=DPI, metadata=PNG_METADATA, pil_kwargs={"compress_level": 1})
    write_atomic(path, encoded.getvalue())
    if plt.fignum_exists(fig.number if hasattr(fig, "number") else -1):
        plt.close(fig)


def decimate(time: np.ndarray, values: np.ndarray, pixels: int = 1000) -> tuple[np.ndarray, np.ndarray]:
    """``time`` (rows) and ``values`` (rows × lines) cut to a min/max envelope of ``pixels``
    buckets when rows > ``_POINTS_PER_PIXEL`` · pixels (each bucket keeps its first sample's
    time for its minimum and its last's for its maximum); unchanged otherwise. NaN rows stay
    NaN (a failed part's empty columns)."""
    values = np.asarray(values, dtype=float)
    one = values.ndim == 1
    values = values[:, None] if one else values
    rows = len(time)
    if rows <= _POINTS_PER_PIXEL * pixels:
        return time, values[:, 0] if one else values
    size = -(-rows // pixels)
    buckets = -(-rows // size)
    pad = buckets * size - rows
    padded = np.concatenate([values, np.full((pad, values.shape[1]), np.nan)]) if pad else values
    padded = padded.reshape(buckets, size, values.shape[1])
    with np.errstate(all="ignore"), _quiet():
        low, high = np.nanmin(padded, axis=1), np.nanmax(padded, axis=1)
    t = np.asarray(time, dtype=float)
    first = t[::size][:buckets]
    last = t[np.minimum(np.arange(buckets) * size + size - 1, rows - 1)]
    out_t = np.empty(2 * buckets)
    out_t[0::2], out_t[1::2] = first, last
    out_v = np.empty((2 * buckets, values.shape[1]))
    out_v[0::2], out_v[1::2] = low, high
    return out_t, out_v[:, 0] if one else out_v


class _quiet:
    """Silence numpy's all-NaN-slice warnings."""

    def __enter__(self):
        import warnings

        self._catch = warnings.catch_warnings()
        self._catch.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        self._catch.__exit__(*exc)


# --- units ---------------------------------------------------------------------------------

class Units:
    """The unit of each column: run.json's, else (θ̂) its parameter's (see the module
    docstring)."""

    def __init__(self, metadata: dict):
        self.metadata = metadata
        self.units = metadata.get("units") or {}

    def column(self, column: str) -> str:
        """The column's unit, or ``UNKNOWN_UNIT``."""
        if column == "time":
            return "s"
        unit = self.units.get(column)
        if unit:
            return unit
        layout = theta_layout(self.metadata, [column])
        return layout["units"][0] if layout is not None else UNKNOWN_UNIT


def group_elements(names: list[str]) -> list[tuple[str, list[int]]]:
    """Elements in groups: ``cable{k}_{j}`` (and ``u{k}_pitch/yaw``) by k, in first-seen
    order; one group of all when the names do not split so."""
    groups: dict[str, list[int]] = {}
    for i, name in enumerate(names):
        match = _CABLE_GROUP.match(name) or re.match(r"^(?P<group>[a-z]+\d+)_(?P<member>[a-z]+)$", name)
        if not match:
            return [("", list(range(len(names))))]
        groups.setdefault(match["group"], []).append(i)
    if len(groups) < 2:
        return [("", list(range(len(names))))]
    return list(groups.items())


_SUPERSCRIPTS = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")


def pretty_unit(unit: str) -> str:
    """A unit as a reader writes it: run.json's ``N.m`` as N·m, ``kg.m2`` as kg·m², ``m/s2`` as m/s²."""
    if not unit:
        return UNKNOWN_UNIT
    unit = re.sub(r"(?<=[A-Za-z])(-?\d+)", lambda m: m.group(1).translate(_SUPERSCRIPTS), unit)
    return re.sub(r"(?<=[^\s\d])\.(?=[A-Za-z])", "·", unit)


def pretty_units(units: str) -> str:
    """A comma-separated unit list (a model's ``N,N,N.m``) as its distinct units, pretty:
    ``N, N·m``."""
    return ", ".join(dict.fromkeys(pretty_unit(unit.strip()) for unit in units.split(",")))


def axis_label(quantity: str, unit: str) -> str:
    return f"{quantity} [{pretty_unit(unit)}]"


def wrap(text: str, width_in: float, fontsize: float) -> str:
    """``text`` broken into lines that fit ``width_in`` inches at ``fontsize`` points (an
    average glyph of 0.55 em)."""
    import textwrap

    chars = max(20, int(width_in * 72 / (0.55 * fontsize)))
    return "\n".join(textwrap.wrap(text, chars)) or text


def header(fig, title: str, handles=(), labels=(), fontsize: float = 10, legend_fontsize: float = 8,
           gap_in: float = 0.3) -> None:
    """The figure's title at its top left, wrapped to its width, and a legend of ``handles``
    in rows *under* the title (never over it); the figure grows by the room they take, its
    axes keep their size and place from the bottom."""
    width, height = fig.get_size_inches()
    pars = fig.subplotpars
    bottom_in, axes_top_in = pars.bottom * height, pars.top * height
    text = wrap(title, width - 0.4, fontsize)
    title_in = (text.count("\n") + 1) * fontsize * 1.3 / 72
    legend_in, columns = 0.0, 0
    if handles:
        widths = [0.45 + 0.6 * legend_fontsize * len(str(label)) / 72 for label in labels]
        columns = max(1, min(len(widths), int((width - 0.3) // max(widths))))
        rows = -(-len(widths) // columns)
        legend_in = rows * legend_fontsize * 1.55 / 72 + 0.08
    new_height = axes_top_in + gap_in + title_in + legend_in + 0.12
    new_height = max(new_height, height)
    fig.set_size_inches(width, new_height)
    fig.subplots_adjust(bottom=bottom_in / new_height, top=axes_top_in / new_height)
    fig.suptitle(text, x=0.1 / width, y=1 - 0.08 / new_height, ha="left", va="top", fontsize=fontsize)
    if handles:
        fig.legend(list(handles), list(labels), loc="upper left", fontsize=legend_fontsize, ncol=columns,
                   frameon=False, bbox_to_anchor=(0.1 / width, 1 - (0.1 + title_in) / new_height),
                   borderaxespad=0.0, handlelength=2.6)


def legend_outside(ax, handles=None, labels=None, **kwargs) -> None:
    """A legend right of the axes (fixed place: no 'best' search), at most
    ``MAX_LEGEND_ENTRIES`` entries."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return
    handles, labels = list(handles)[:MAX_LEGEND_ENTRIES], list(labels)[:MAX_LEGEND_ENTRIES]
    ax.legend(handles, labels, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
              ncol=1 if len(handles) <= 8 else 2, **kwargs)


def draw_lines(ax, time, values, names: list[str], groups: list[tuple[str, list[int]]] | None = None,
               legend: bool = True, linewidth: float = 0.9) -> None:
    """Lines of one panel: a colour per group and a line style per member when grouped, a
    legend entry per line up to ``MAX_LEGEND_ENTRIES`` lines, else one per group and style."""
    t, v = decimate(np.asarray(time), np.asarray(values))
    groups = groups or [("", list(range(len(names))))]
    grouped = len(groups) > 1
    for g, (_group, members) in enumerate(groups):
        for m, i in enumerate(members):
            colour = f"C{g % 10}" if grouped else f"C{m % 10}"
            style = _STYLES[m % len(_STYLES)] if grouped else _STYLES[(m // 10) % len(_STYLES)]
            ax.plot(t, v[:, i], color=colour, linestyle=style, linewidth=linewidth, label=names[i])
    if not legend:
        return
    if len(names) <= MAX_LEGEND_ENTRIES:
        legend_outside(ax)
    elif grouped:
        handles = [Line2D([], [], color=f"C{g % 10}") for g in range(len(groups))]
        labels = [group for group, _ in groups]
        longest = max(len(members) for _, members in groups)
        handles += [Line2D([], [], color="0.3", linestyle=_STYLES[m % len(_STYLES)]) for m in range(longest)]
        labels += [f"element {m + 1} of each" for m in range(longest)]
        legend_outside(ax, handles, labels)
    else:
        ax.text(0.99, 0.98, f"{len(names)} elements ({names[0]} … {names[-1]}), colours cycle",
                transform=ax.transAxes, ha="right", va="top", fontsize=7)


def figure(rows: int, cols: int = 1, width: float = 9.0, row_height: float = 2.2, legend_room: float = 1.6,
           sharex=True, sharey=False):
    """A figure with fixed margins (room for a title and a legend column on the right)."""
    height = 0.9 + row_height * rows
    fig = new_figure(width + legend_room, height)
    axes = fig.subplots(rows, cols, sharex=sharex, sharey=sharey, squeeze=False)
    # panels side by side that do not share their y axis get room for their own y labels
    fig.subplots_adjust(left=0.95 / (width + legend_room), right=1 - (legend_room + 0.1) / (width + legend_room),
                        top=1 - 0.55 / height, bottom=0.45 / height, hspace=0.45,
                        wspace=0.18 if sharey in (True, "all", "row") or cols == 1 else 0.38)
    for ax in axes.flat:  # short tick labels: a common factor goes to the axis' offset text
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useMathText=True)
    return fig, axes


# --- per-block figures --------------------------------------------------------------------------

def _groups(table: pd.DataFrame, metadata: dict) -> dict[str, dict[str, list[str]]]:
    """block -> port -> columns: from run.json's signal list, else from the column names."""
    groups: dict[str, dict[str, list[str]]] = {}
    signals = metadata.get("signals")
    if isinstance(signals, list) and all(isinstance(s, dict) for s in signals):
        present = set(table.columns)
        for s in signals:
            columns = [c for c in s.get("columns", []) if c in present]
            if columns:
                groups.setdefault(str(s["block"]), {}).setdefault(str(s["port"]), []).extend(columns)
        return groups
    for column in table.columns[1:]:
        block, _, element = column.partition(".")
        port = element.split("[")[0]
        groups.setdefault(block, {}).setdefault(port, []).append(column)
    return groups


def _panels(metadata: dict, units: Units, port: str, columns: list[str]) -> list[dict]:
    """The panels of one port: θ̂ per parameter kind; else one per unit (a port with
    per-element units), elements named and grouped."""
    layout = theta_layout(metadata, columns)
    if layout is not None:
        panels = []
        for kind in dict.fromkeys(layout["kinds"]):
            members = [i for i, k in enumerate(layout["kinds"]) if k == kind]
            names = [f"{layout['groups'][i]}.{layout['members'][i]}" for i in members]
            bodies = {}
            for i in members:
                bodies.setdefault(layout["groups"][i], []).append(len(bodies.get(layout["groups"][i], [])))
            groups, at = [], 0
            for body, ids in bodies.items():
                groups.append((body, list(range(at, at + len(ids)))))
                at += len(ids)
            panels.append({"columns": [columns[i] for i in members], "names": names, "groups": groups,
                           "ylabel": axis_label(f"θ̂ {_KIND_TITLES.get(kind, kind)}", layout["units"][members[0]]),
                           "styles": [layout["members"][i] for i in members]})
        return panels
    names = element_names(metadata, columns)
    if is_estimate(port) and 1 < len(columns) <= MAX_ESTIMATE_PANELS:
        # estimates of different sizes: a panel each, so that each one's change shows
        return [{"columns": [column], "names": [name], "groups": [("", [0])],
                 "ylabel": axis_label(estimate_symbol(port, name), units.column(column))}
                for column, name in zip(columns, names)]
    by_unit: dict[str, list[int]] = {}
    for i, column in enumerate(columns):
        by_unit.setdefault(units.column(column), []).append(i)
    panels = []
    for unit, members in by_unit.items():
        sub = [names[i] for i in members]
        panels.append({"columns": [columns[i] for i in members], "names": sub, "groups": group_elements(sub),
                       "ylabel": axis_label(port, unit)})
    return panels


#: an estimate port with at most this many elements gets a panel per element
MAX_ESTIMATE_PANELS = 8


def is_estimate(port: str) -> bool:
    """Whether a port holds parameter estimates (``theta_hat``, ``a_hat``, ``b_hat``)."""
    return port.endswith("_hat")


def estimate_symbol(port: str, name: str) -> str:
    """An estimate's axis name: ``a_hat[2]`` as â[2], ``theta_hat[3]`` as θ̂[3]."""
    base = port[: -len("_hat")]
    symbol = (GREEK.get(base, base) + "\u0302") if base else port
    index = name[len(port):] if name.startswith(port) else f" {name}"
    return symbol + index


def plot_run(run_dir: Path, table: pd.DataFrame | None = None, metadata: dict | None = None) -> list[Path]:
    """Draw ``RUN_DIR/<block>.png`` for every recorded block (``table`` and ``metadata``:
    results.csv and run.json when already loaded; else read by :func:`cdrm_cosim.reporting.run_dir.load_run`,
    a damaged run directory being a one-line :class:`~cdrm_cosim.errors.RunDirectoryError`).
    A run that did not finish (run.json still ``running``) says so in every title."""
    run_dir = Path(run_dir)
    if table is None or metadata is None:
        from cdrm_cosim.reporting.run_dir import load_run

        loaded = load_run(run_dir)
        table = loaded.table if table is None else table
        metadata = loaded.metadata if metadata is None else metadata
    unfinished = ""
    if metadata.get("status") == "running":
        from cdrm_cosim.reporting.run_dir import unfinished_text

        unfinished = f" ({unfinished_text(metadata, len(table))})"
    units = Units(metadata)
    groups = _groups(table, metadata)
    paths = {block: inside(run_dir, f"{block}.png", "block name") for block in groups}  # all checked first
    time = table["time"].to_numpy()
    written = []
    for block, ports in groups.items():
        panels = [(port, panel) for port, columns in ports.items() for panel in _panels(metadata, units, port, columns)]
        fig, axes = figure(len(panels), 1, row_height=2.0 if len(panels) < 4 else 1.7, legend_room=2.6)
        for ax, (port, panel) in zip(axes[:, 0], panels):
            values = table[panel["columns"]].to_numpy()
            if "styles" in panel:  # θ̂: colour per body, a style per component, legend: bodies and components
                _draw_theta(ax, time, values, panel)
            else:
                draw_lines(ax, time, values, panel["names"], panel["groups"])
            ax.set_ylabel(panel["ylabel"], fontsize=8)
            mark_symlog(ax)
            ax.set_ylabel(wrap(ax.get_ylabel(), 1.6 if len(panels) >= 4 else 1.9, 8), fontsize=8)
            ax.grid(True, alpha=0.3)
        axes[-1, 0].set_xlabel(axis_label("time", "s"))
        header(fig, f"{run_dir.name}: {block}{unfinished}")
        save(fig, paths[block])
        written.append(paths[block])
    return written


def _draw_theta(ax, time, values, panel: dict, legend: bool = True) -> None:
    """θ̂ entries of one kind: a colour per body, a line style per component (mcx, Ixx, …)."""
    t, v = decimate(np.asarray(time), np.asarray(values))
    components = list(dict.fromkeys(panel["styles"]))
    for g, (body, members) in enumerate(panel["groups"]):
        for i in members:
            style = _STYLES[components.index(panel["styles"][i]) % len(_STYLES)]
            ax.plot(t, v[:, i], color=f"C{g % 10}", linestyle=style, linewidth=0.9)
    show_small_changes(ax, v)
    if legend:
        handles = [Line2D([], [], color=f"C{g % 10}") for g in range(len(panel["groups"]))]
        labels = [body for body, _ in panel["groups"]]
        if len(components) > 1:
            handles += [Line2D([], [], color="0.3", linestyle=_STYLES[c % len(_STYLES)]) for c in range(len(components))]
            labels += components
        legend_outside(ax, handles, labels)


def show_small_changes(ax, values: np.ndarray) -> bool:
    """Estimates of very different sizes on one axes (the CDRM's θ̂ of one kind, 88 of them):
    when some estimate's change is under 5 % of the panel's range, a symmetric log axis whose
    linear part is that smallest change, so that every estimate's change shows. True if so."""
    values = np.asarray(values, dtype=float)
    with np.errstate(all="ignore"), _quiet():
        moved = np.nanmax(values, axis=0) - np.nanmin(values, axis=0)
        scale = float(np.nanmax(np.abs(values))) if np.isfinite(values).any() else 0.0
        span = float(np.nanmax(values) - np.nanmin(values)) if np.isfinite(values).any() else 0.0
    moving = moved[np.isfinite(moved) & (moved > 1e-9 * scale)]
    if not moving.size or moving.min() >= 0.05 * span:
        return False
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    linthresh = max(float(moving.min()), 1e-6 * scale)
    ax.set_yscale("symlog", linthresh=linthresh, linscale=1.0)
    with np.errstate(all="ignore"), _quiet():
        low, high = float(np.nanmin(values)), float(np.nanmax(values))
    sides = [sign for sign, edge in ((1, high), (-1, low)) if sign * edge > linthresh]
    first, last = int(np.ceil(np.log10(linthresh))) + 1, int(np.floor(np.log10(scale)))
    step = max(1, int(np.ceil(len(sides) * max(last - first + 1, 1) / 5)))  # about five labelled decades
    decades = list(range(last, first - 1, -step)) or [last]
    ax.yaxis.set_major_locator(FixedLocator(sorted([0.0] + [sign * 10.0**k for sign in sides for k in decades])))
    ax.yaxis.set_minor_locator(NullLocator())
    ax.yaxis.set_major_formatter(FuncFormatter(
        lambda v, _pos: "0" if v == 0 else f"{'−' if v < 0 else ''}$10^{{{int(round(np.log10(abs(v))))}}}$"))
    return True


def mark_symlog(ax) -> None:
    """Say a symmetric log axis in its label (before the unit)."""
    if ax.get_yscale() == "symlog":
        label = ax.get_ylabel()
        ax.set_ylabel(label.replace(" [", ", symlog [", 1) if " [" in label else label + " (symlog)", fontsize=8)


# --- the inverse-dynamics figure (the CDRM paper's Fig. 9) -------------------------------------------

def plot_inverse_dynamics(out_dir: Path) -> Path:
    """``OUT/tensions.png`` from ``OUT/tensions.csv`` and ``tensions.json``: the cable
    tensions along the reference motion, one panel per joint's cables, with the t_min line."""
    out_dir = Path(out_dir)
    table = pd.read_csv(out_dir / "tensions.csv")
    metadata = json.loads((out_dir / "tensions.json").read_text())
    units = metadata.get("units") or {}
    tensions = next(signal for signal in metadata["signals"] if signal["port"] == "cable_tension")
    columns, cables = tensions["columns"], tensions["elements"]
    groups = group_elements(cables)
    fig, axes = figure(len(groups), 1, row_height=1.8 if len(groups) > 2 else 2.6, legend_room=1.8, sharey=True)
    time = table["time"].to_numpy()
    t_min, t_max = metadata.get("t_min_N"), metadata.get("t_max_N")
    everything = table[columns].to_numpy()
    low, high = float(np.nanmin(everything)), float(np.nanmax(everything))
    span = high - low
    for ax, (group, members) in zip(axes[:, 0], groups):
        names = [cables[i] for i in members]
        draw_lines(ax, time, table[[columns[i] for i in members]].to_numpy(), names, legend=False)
        # the bounds black, dashed as no cable is; one far off the tensions named, not scaled to
        for value, label, dashes in ((t_min, "t_min", (0, (6, 2))), (t_max, "t_max", (0, (1, 1.5)))):
            if value is None or not np.isfinite(value):
                continue
            text = f"{label} = {value:g} N"
            if low - 0.5 * span <= value <= high + 0.5 * span:
                ax.axhline(value, color="black", linestyle=dashes, linewidth=1.4, label=text)
            else:
                ax.plot([], [], color="black", linestyle=dashes, linewidth=1.4,
                        label=f"{text} (off scale: {'above' if value > high else 'below'} all)")
        ax.set_ylabel(axis_label(f"tension{' ' + group if group else ''}", units.get(columns[members[0]], "N")),
                      fontsize=8)
        ax.grid(True, alpha=0.3)
        legend_outside(ax)
    axes[-1, 0].set_xlabel(axis_label("time", units.get("time", "s")))
    payload = metadata.get("payload_kg") or 0.0
    header(fig, f"{metadata.get('robot')}: cable tensions along the reference motion ({metadata.get('method')} "
           f"allocation{f', {payload:g} kg payload' if payload else ''}; {metadata.get('infeasible_samples', 0)} "
           "infeasible samples)", fontsize=9)
    path = out_dir / "tensions.png"
    save(fig, path)
    return path
