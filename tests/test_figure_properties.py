"""Properties of every drawn figure, read from its artists after a real render: the run
figures (``<block>.png``) and the report's figures of short runs of each family, the sweep
figures, ``draw`` and the animation's frame.

- no title (a figure's or a panel's) over a legend, no panel's labels over a neighbouring panel,
  no two panel titles over each other, no legend or title cut at the figure's edge (window
  extents from the renderer);
- every visible panel holds data;
- no two lines of a panel look alike (colour and style), and a bound line (t_min, t_max,
  ±τ_m,max) looks like no data line;
- the y range is set by the data: a bound far off it is marked in the legend, not scaled to;
- estimates on axes that show their change;
- names in the coordinates' own terms: no "q" for a pose, no spelt-out Greek (phi, theta_x);
  motor torques named by motor; units written N·m, kg·m² (no "N.m", "kg.m2");
- sweep axes labelled ``short name [unit]``;
- ``draw`` and the animation colour the cables by tension with a colour bar; an animation frame
  is at least 640 × 480 pixels.

The runs are made once per module, short; every figure is captured where it is saved."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.colors import to_rgba  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

import cdrm_cosim.reporting.animation as A  # noqa: E402
import cdrm_cosim.reporting.figures as F  # noqa: E402
import cdrm_cosim.reporting.report as R  # noqa: E402
from cdrm_cosim import api  # noqa: E402

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
#: family: (experiment, duration s) — past each report's transient where it has one
RUNS = {"cdrm": ("cdrm8_adaptive_vs_pid", 1.5), "kntu": ("kntu_x_motion", 1.5), "lcdr": ("lcdr_circle", 0.5),
        "cdpr": ("cdpr_spatial8_pd", 0.5)}
#: colours closer than this (RGB distance) with the same style look alike (tab10's closest two are 0.265 apart)
ALIKE = 0.2
#: a bound line must be at least this far (RGB distance) from every data line of its style
BOUND_APART = 0.45
#: pixels² of overlap that count (anti-aliasing aside)
OVERLAP_PX2 = 4.0


class Captured:
    """Every figure saved while drawing, by file name, kept open for inspection."""

    def __init__(self):
        self.figures: dict[str, object] = {}

    def add(self, fig, path) -> None:
        self.figures[Path(str(path)).name] = fig


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    """The block figures and the report of each family's short run, captured as saved."""
    root = tmp_path_factory.mktemp("figure_properties")
    runs = {}
    for family, (name, duration) in RUNS.items():
        run = api.run(EXPERIMENTS / f"{name}.toml", set={"experiment.duration": duration}, out=root / name,
                      figures=False)
        assert run.status == "complete"
        runs[family] = run.path
    captured = Captured()
    patch = pytest.MonkeyPatch()
    original_save, original_tight = F.save, A.save_tight

    def save(fig, path):
        captured.add(fig, path)
        original_save(fig, path)

    def save_tight(fig, file):
        captured.add(fig, f"pose_strip_{len(captured.figures)}.png")
        original_tight(fig, file)

    patch.setattr(F, "save", save)
    patch.setattr(A, "save_tight", save_tight)
    try:
        for path in runs.values():
            for written in F.plot_run(path):
                captured.figures[f"{path.name}/{written.name}"] = captured.figures.pop(written.name)
        R.write_report(list(runs.values()), root / "report" / "r.md")
    finally:
        patch.undo()
    return runs, captured.figures


# --- helpers read from the artists ----------------------------------------------------------

_RENDERED: dict[int, object] = {}


def _renderer(fig):
    """The figure drawn once (the figures are not changed after they are saved)."""
    if id(fig) not in _RENDERED:
        fig.canvas.draw()
        _RENDERED[id(fig)] = (fig, fig.canvas.get_renderer())
    return _RENDERED[id(fig)][1]


def _overlap(a, b) -> float:
    width = min(a.x1, b.x1) - max(a.x0, b.x0)
    height = min(a.y1, b.y1) - max(a.y0, b.y0)
    return width * height if width > 0 and height > 0 else 0.0


def _panels(fig):
    """The visible 2-D data axes (colour bars left out)."""
    return [ax for ax in fig.axes if ax.get_visible() and ax.name != "3d" and not _is_colorbar(ax)]


def _is_colorbar(ax) -> bool:
    return getattr(ax, "_colorbar", None) is not None or ax.get_label() == "<colorbar>"


def _titles(fig):
    titles = [fig._suptitle] if fig._suptitle is not None else []
    for ax in fig.axes:
        if ax.get_visible():
            titles += [ax.title, ax._left_title, ax._right_title]
    return [t for t in titles if t.get_visible() and t.get_text().strip()]


def _legends(fig):
    return list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_visible() and ax.get_legend()]


def _is_level(ax, line) -> bool:
    """A horizontal or vertical reference line (axhline / axvline), not data."""
    return line.get_transform() != ax.transData


def _data_lines(ax):
    return [line for line in ax.get_lines() if line.get_visible() and not _is_level(ax, line)
            and np.isfinite(np.asarray(line.get_ydata(), dtype=float)).sum() >= 1]


def _style(line) -> tuple:
    """(solid / dashed / …, its dash pattern in line widths, marker): matplotlib scales a dash
    pattern by the line's width, so two dashed lines of different widths look alike."""
    offset, dashes = line._dash_pattern
    width = max(line.get_linewidth(), 1e-9)
    pattern = tuple(np.round(np.asarray(dashes) / width, 1)) if dashes else None
    return (line.get_linestyle(), pattern, line.get_marker() if line.get_marker() not in (None, "None", "") else None)


def _rgb(line) -> np.ndarray:
    return np.array(to_rgba(line.get_color())[:3])


def _is_bound(line) -> bool:
    return bool(re.match(r"(t_min|t_max|±τ)", line.get_label()))


def _all_texts(fig) -> list[str]:
    texts = [t.get_text() for t in fig.texts] + [t.get_text() for t in _titles(fig)]
    for ax in fig.axes:
        texts += [ax.get_xlabel(), ax.get_ylabel()]
        if ax.name == "3d":
            texts.append(ax.get_zlabel())
        texts += [t.get_text() for t in ax.texts]
    for legend in _legends(fig):
        texts += [t.get_text() for t in legend.get_texts()]
    return [t for t in texts if t]


def _figures(drawn, *, kinds=None):
    _runs, figures = drawn
    return {name: fig for name, fig in figures.items() if kinds is None or any(k in name for k in kinds)}


# --- the properties -------------------------------------------------------------------------

def test_no_title_over_a_legend(drawn):
    bad = []
    for name, fig in _figures(drawn).items():
        renderer = _renderer(fig)
        for title in _titles(fig):
            for legend in _legends(fig):
                if _overlap(title.get_window_extent(renderer), legend.get_window_extent(renderer)) > OVERLAP_PX2:
                    bad.append((name, title.get_text()[:50]))
    assert not bad, bad


def test_every_legend_and_title_lies_inside_its_figure(drawn):
    """Nothing cut at the figure's edge: each legend and title within the canvas."""
    bad = []
    for name, fig in _figures(drawn).items():
        renderer = _renderer(fig)
        width, height = fig.canvas.get_width_height()
        for artist in _legends(fig) + _titles(fig):
            box = artist.get_window_extent(renderer)
            if box.x0 < -1 or box.y0 < -1 or box.x1 > width + 1 or box.y1 > height + 1:
                bad.append((name, type(artist).__name__, round(box.x1), width))
    assert not bad, bad


def test_no_label_over_a_neighbouring_panel(drawn):
    """A panel's y label, tick labels, offset text and title stay off every other panel, and
    no two titles overlap."""
    bad = []
    for name, fig in _figures(drawn).items():
        renderer = _renderer(fig)
        panels = _panels(fig)
        for ax in panels:
            own = [ax.yaxis.label, ax.xaxis.label, ax.title, ax.yaxis.get_offset_text()]
            own += [t for t in ax.get_yticklabels() if t.get_visible() and t.get_text()]
            for other in panels:
                if other is ax:
                    continue
                box = other.get_window_extent(renderer)
                for text in own:
                    if text.get_visible() and text.get_text() and _overlap(text.get_window_extent(renderer), box) > OVERLAP_PX2:
                        bad.append((name, text.get_text()[:40], other.get_ylabel()[:30]))
        titles = _titles(fig)
        for i, a in enumerate(titles):
            for b in titles[i + 1:]:
                if _overlap(a.get_window_extent(renderer), b.get_window_extent(renderer)) > OVERLAP_PX2:
                    bad.append((name, a.get_text()[:40], b.get_text()[:40]))
    assert not bad, bad


def test_every_panel_holds_data(drawn):
    bad = []
    for name, fig in _figures(drawn).items():
        for ax in _panels(fig):
            if not (_data_lines(ax) or ax.images or ax.collections or ax.patches):
                bad.append((name, ax.get_ylabel(), ax.get_title()))
    assert not bad, bad


def test_no_two_lines_of_a_panel_look_alike(drawn):
    bad = []
    for name, fig in _figures(drawn).items():
        for ax in _panels(fig):
            # (a sketch's cables are coloured by their tension: two equal tensions are alike on purpose)
            lines = [line for line in _data_lines(ax) if not str(line.get_gid() or "").startswith("cable ")]
            lines += [line for line in ax.get_lines() if _is_level(ax, line)]
            for i, a in enumerate(lines):
                for b in lines[i + 1:]:
                    if _is_level(ax, a) and _is_level(ax, b):
                        continue  # one bound drawn twice (±τ_m,max), or one marker per loop
                    if _style(a) == _style(b) and np.linalg.norm(_rgb(a) - _rgb(b)) < ALIKE:
                        bad.append((name, ax.get_title() or ax.get_ylabel(), a.get_label(), b.get_label()))
    assert not bad, bad[:10]


def test_a_bound_line_looks_like_no_cable(drawn):
    bad = []
    for name, fig in _figures(drawn).items():
        for ax in _panels(fig):
            bounds = [line for line in ax.get_lines() if _is_bound(line)]
            for bound in bounds:
                for line in _data_lines(ax):
                    if line is bound or _is_bound(line):
                        continue
                    if _style(line)[:2] == _style(bound)[:2] and np.linalg.norm(_rgb(line) - _rgb(bound)) < BOUND_APART:
                        bad.append((name, bound.get_label(), line.get_label()))
    assert not bad, bad[:10]


def test_the_y_range_is_set_by_the_data(drawn):
    """On every panel with a bound: the y limits hold the data and the bounds near it, not a
    bound far off (which the legend names instead)."""
    bad = []
    for name, fig in _figures(drawn).items():
        for ax in _panels(fig):
            bounds = [line for line in ax.get_lines() if _is_bound(line) and _is_level(ax, line)]
            lines = [line for line in _data_lines(ax) if not _is_bound(line)]
            if not bounds or not lines:
                continue
            values = np.concatenate([np.asarray(line.get_ydata(), float) for line in lines])
            low, high = np.nanmin(values), np.nanmax(values)
            span = max(high - low, 1e-9 * max(abs(high), 1.0))
            near = [float(b.get_ydata()[0]) for b in bounds if low - span <= float(b.get_ydata()[0]) <= high + span]
            low, high = min([low, *near]), max([high, *near])
            y0, y1 = ax.get_ylim()
            if (y1 - y0) > 1.5 * (high - low) + 1e-12:
                bad.append((name, ax.get_title(), (y0, y1), (low, high)))
    assert not bad, bad
    runs, figures = drawn
    lcdr = figures["lcdr_circle_tension.png"]  # t_max = 200 N, the tensions below 30 N: named, not drawn
    assert any("t_max" in text and "off scale" in text for text in _all_texts(lcdr))


def _estimate_figures(drawn):
    runs, figures = drawn
    names = {}
    for name, fig in figures.items():
        if name.endswith(("_theta.png", "_estimates.png")) or re.search(r"/(\w+_controller|\w+_kinematics)\.png$", name):
            names[name] = fig
    return names


def test_estimates_are_drawn_on_axes_that_show_their_change(drawn):
    """Every estimate that moves spans at least 5 % of its panel's height as drawn (in pixels,
    whatever the axis' scale: a panel per estimate, or a scale that shows small changes beside
    large ones, not a flat line beside much larger values)."""
    bad = []
    figures = _estimate_figures(drawn)
    assert any("kntu" in name for name in figures) and any("cdrm" in name for name in figures)
    for name, fig in figures.items():
        _renderer(fig)
        for ax in _panels(fig):
            if not re.search(r"θ̂|â|b̂|hat|estimate", ax.get_ylabel() + ax.get_title()):
                continue
            height = ax.get_window_extent().height
            largest = max((np.nanmax(np.abs(np.asarray(line.get_ydata(), float))) for line in _data_lines(ax)
                           if np.isfinite(np.asarray(line.get_ydata(), float)).any()), default=0.0)
            for line in _data_lines(ax):
                x, y = (np.asarray(d, float) for d in line.get_data())
                keep = np.isfinite(x) & np.isfinite(y)
                if not keep.any():
                    continue
                moved = np.ptp(y[keep])
                if moved <= 1e-6 * largest:
                    continue  # an estimate that does not move (a loop that does not adapt it), or by
                    # less than a millionth of the panel's largest value: nothing a reader can see
                pixels = ax.transData.transform(np.column_stack((x[keep], y[keep])))[:, 1]
                if np.ptp(pixels) < 0.05 * height:
                    bad.append((name, ax.get_ylabel(), line.get_label(), round(float(np.ptp(pixels)), 1), height))
    assert not bad, bad[:10]


def test_names_are_the_coordinates_own(drawn):
    """A pose is x, y, φ (no "q" and no "q_d" for it); no spelt-out Greek; units with "·" and
    superscripts."""
    runs, figures = drawn
    bad = []
    for name, fig in figures.items():
        for text in _all_texts(fig):
            if re.search(r"\bphi|theta_[xyz]|\bN\.m\b|kg\.m|\bm2\b|s2\b|\.m\.s", text):
                bad.append((name, text))
    for family in ("kntu", "lcdr", "cdpr"):  # poses and positions, not joints
        run = runs[family].name
        for kind in ("tracking", "joint_errors", "error_norm"):
            for text in _all_texts(figures[f"{run}_{kind}.png"]):
                if re.search(r"\bq\b|q_d|\bq −", text):
                    bad.append((f"{run}_{kind}", text))
    # the joints of the CDRM are q
    assert any("q_d" in text for text in _all_texts(figures["cdrm8_adaptive_vs_pid_tracking.png"]))
    assert not bad, bad[:12]


def test_motor_torques_are_named_by_motor(drawn):
    runs, figures = drawn
    fig = figures["cdrm8_adaptive_vs_pid_motor_torque.png"]
    entries = [t.get_text() for legend in _legends(fig) for t in legend.get_texts()]
    motors = [e for e in entries if not _is_bound(Line2D([], [], label=e)) and "converged" not in e]
    assert motors and all(e.startswith("motor") for e in motors), motors
    assert not any(re.fullmatch(r"cable\d+_\d+", e) for e in entries)


# --- sweep figures --------------------------------------------------------------------------

def test_sweep_axes_are_the_parameters_short_name_and_unit(tmp_path, monkeypatch):
    from cdrm_cosim.sweeps.engine import MemberResult, SweepOutcome, member_metrics
    from cdrm_cosim.sweeps.figures import plot_sweep
    from cdrm_cosim.sweeps.spec import Member

    captured = Captured()
    original = F.save
    monkeypatch.setattr(F, "save", lambda fig, path: (captured.add(fig, path), original(fig, path)))
    results = []
    for index, (width, gain) in enumerate(((2.24, [5.0]), (2.25, [5.0]), (2.24, [10.0]), (2.25, [10.0]))):
        parameters = {"plants.kinematic.start.frame_width": width, "blocks.kinematic_controller.params.Lambda": gain}
        member = Member(index, parameters, ())
        run = api.run(EXPERIMENTS / "kntu_x_motion.toml", out=tmp_path / "sweep" / "members" / member.name,
                      set={"experiment.duration": 0.2, **parameters}, figures=False)
        metrics, _ = member_metrics(run.path, ("rms_error", "min_tension"))
        results.append(MemberResult(member, "complete", None, 1.0, metrics))
    plot_sweep(SweepOutcome(tmp_path / "sweep", "complete", results), random=True)
    assert captured.figures
    labels = set()
    for name, fig in captured.figures.items():
        renderer = _renderer(fig)
        for ax in _panels(fig):
            if "histogram" not in name:
                labels.add(ax.get_xlabel())
            for title in _titles(fig):
                for legend in _legends(fig):
                    assert _overlap(title.get_window_extent(renderer), legend.get_window_extent(renderer)) <= OVERLAP_PX2, name
    assert "frame_width [m]" in labels, labels
    assert all(re.fullmatch(r"[^.\s]+ \[[^\]]+\]", label) for label in labels), labels


# --- draw and animate -----------------------------------------------------------------------

def _cable_lines(ax):
    return [line for line in ax.get_lines() if str(line.get_gid() or "").startswith("cable ")]


@pytest.mark.parametrize("robot", ["cdrm8", "kntu_true", "lcdr"])
def test_draw_colours_the_cables_by_tension_with_a_colour_bar(robot):
    from cdrm_cosim.commands.draw import draw_figure
    from cdrm_cosim.family import load_model

    model = load_model(robot)
    fig, tensions = draw_figure(robot, model.home_pose)
    bars = [ax for ax in fig.axes if _is_colorbar(ax)]
    assert len(bars) == 1 and "tension" in bars[0].get_ylabel()
    (ax,) = [ax for ax in fig.axes if not _is_colorbar(ax)]
    cables = _cable_lines(ax)
    assert len(cables) == model.n_cables == len(tensions)
    norm, cmap = bars[0]._colorbar.norm, bars[0]._colorbar.cmap
    for line, t in zip(cables, tensions):
        np.testing.assert_allclose(to_rgba(line.get_color()), cmap(norm(t)), atol=1e-9)
    _renderer(fig)


def test_an_animation_frame_is_readable_with_a_colour_bar(drawn):
    runs, _figures = drawn
    for family in ("cdrm", "kntu", "lcdr"):
        motion = A.load_motion(runs[family])
        sketch = A.Sketcher(motion)
        width, height = sketch.figure.canvas.get_width_height()
        assert width >= 640 and height >= 480, (family, width, height)
        assert sketch.colorbar is not None and "tension" in sketch.colorbar.ax.get_ylabel()
        sketch.frame(0)
        renderer = _renderer(sketch.figure)
        for title in _titles(sketch.figure):
            assert _overlap(title.get_window_extent(renderer), sketch.colorbar.ax.get_window_extent(renderer)) <= OVERLAP_PX2
