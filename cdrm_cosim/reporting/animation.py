"""A finished run's robot in motion: an animation (GIF, or MP4 where ffmpeg exists) and a
still strip of a few poses, both drawn by the robot's family sketch (``draw``).

What is drawn, read from the run directory alone:

- the plant's robot (its robot file from ``run.json``'s ``resolved_experiment``) at its
  recorded pose: the ``joint`` signal of the ``[report]`` loop on that plant, else the first
  signal the plant records with one position-like column (rad or m) per coordinate;
- its cables coloured by tension (``viridis`` over the plant's recorded range, with a colour
  bar in N and the report's t_min marked on it) where the run records the plant's cable
  tensions: the report loop's ``tension`` if it is the plant's, else the plant's
  ``cable_tension``;
- the report's ``reference`` signal as a faint dashed ghost of the moving body (the CDRM's
  desired joint angles as an arm, the KNTU's desired pose as the end-effector's outline,
  the LCDR's desired position as the platform's), where the run records one with one value
  per coordinate;
- the simulated time in the top-left corner.

An animation's frame is at least :data:`MIN_FRAME_PX` pixels, the family sketch's
proportions kept: a larger canvas at the same dpi, so the text keeps its size in pixels.

Frames: ``round(duration × fps)`` simulated times evenly spaced from the first to the last
row with a finite pose (a failed part: up to its end), each drawn at its nearest recorded
row; at most one frame per recorded row (with fewer rows the frame rate drops so that the
animation still lasts ``duration``). The playback lasts the recorded span (real time) up to
:data:`DEFAULT_MAX_DURATION` s by default; longer runs play faster.

The family sketches take two optional keywords for this: ``tensions`` (one per cable, N),
coloured by :func:`tension_colours`, and ``style`` (``cmap``, ``norm`` for the colours;
``{"ghost": True}`` for the faint reference). A family whose ``draw`` takes neither is drawn
plain (no colours, no ghost).
"""

from __future__ import annotations

import inspect
import io
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from cdrm_cosim.errors import UsageError
from cdrm_cosim.family import family_of, load_model
from cdrm_cosim.running.results import check_file_target, write_atomic
from cdrm_cosim.reporting.run_dir import load_run, read_run_json
from plant_models.robot_files import load_robot_file

#: frames per second of an animation unless told
DEFAULT_FPS = 15.0
#: the longest default playback (s): a longer run plays faster than real time
DEFAULT_MAX_DURATION = 20.0
#: the colour map of the cable tensions
TENSION_CMAP = "viridis"
#: colour of a cable whose tension was not recorded at that row (NaN)
NO_TENSION_COLOUR = (0.6, 0.6, 0.6, 1.0)
MAX_FPS = 60.0
MAX_DURATION = 600.0
#: the smallest frame (pixels, width × height) an animation is drawn at
MIN_FRAME_PX = (800, 600)
#: how many poses the fixed axis limits of an animation are measured on
_LIMIT_SAMPLES = 24


def tension_colours(tensions, n_cables: int, style: dict | None = None) -> list[tuple] | None:
    """The RGBA colour of each cable for ``tensions`` (N; None → None): ``style["cmap"]`` (a
    colour-map or its name, default :data:`TENSION_CMAP`) of ``style["norm"]`` (a matplotlib
    ``Normalize``, default the range of these tensions); a NaN tension is grey."""
    if tensions is None:
        return None
    from matplotlib import colormaps
    from matplotlib.colors import Normalize

    t = np.asarray(tensions, dtype=float).reshape(-1)
    if t.size != n_cables:
        raise ValueError(f"tensions: {t.size} values for {n_cables} cables")
    style = style or {}
    cmap = style.get("cmap") or TENSION_CMAP
    cmap = colormaps[cmap] if isinstance(cmap, str) else cmap
    norm = style.get("norm")
    if norm is None:
        finite = t[np.isfinite(t)]
        norm = Normalize(*(finite.min(), finite.max()) if finite.size else (0.0, 1.0))
    return [NO_TENSION_COLOUR if not np.isfinite(v) else tuple(float(c) for c in cmap(norm(v))) for v in t]


@dataclass
class Motion:
    """A plant's recorded motion in a run, ready to draw (rows with a finite pose only)."""

    run_dir: Path
    plant: str
    robot: str  # the robot file (name or path) the plant was built from
    model: Any
    draw: Callable[..., Any]
    time: np.ndarray  # s, (rows,)
    poses: np.ndarray  # (rows, n_dof), the pose signal's units
    pose_signal: str
    tensions: np.ndarray | None = None  # N, (rows, n_cables)
    tension_signal: str | None = None
    reference: np.ndarray | None = None  # (rows, n_dof)
    reference_signal: str | None = None
    t_min: float | None = None  # N, the report's lower tension bound
    draw_keywords: frozenset = frozenset()  # which of tensions, style the family's draw takes
    #: what the run directory lacks or what was left out (an unfinished run, a row cut short)
    notes: tuple[str, ...] = ()

    @property
    def tension_range(self) -> tuple[float, float] | None:
        """(min, max) of the recorded tensions (N) over these rows, None without any."""
        if self.tensions is None:
            return None
        finite = self.tensions[np.isfinite(self.tensions)]
        if not finite.size:
            return None
        low, high = float(finite.min()), float(finite.max())
        return (low, high) if high > low else (low - 1.0, high + 1.0)

    def row_at(self, t: float) -> int:
        """The row nearest simulated time ``t``."""
        i = int(np.searchsorted(self.time, t))
        if i <= 0:
            return 0
        if i >= len(self.time):
            return len(self.time) - 1
        return i if self.time[i] - t < t - self.time[i - 1] else i - 1


def _columns(header: Sequence[str], signal: str) -> list[str]:
    prefix = f"{signal}["
    return [c for c in header if c == signal or c.startswith(prefix)]


def _signals_of(metadata: dict, plant: str) -> list[dict]:
    """The recorded signals of block ``plant`` (run.json's ``signals``: block, port, columns)."""
    return [s for s in metadata.get("signals") or () if isinstance(s, dict) and s.get("block") == plant]


def _read_run(run_dir: Path) -> dict:
    """run.json, checked (:func:`cdrm_cosim.reporting.run_dir.read_run_json`: a damaged one is one line)."""
    return read_run_json(run_dir)


def load_motion(run_dir: Path | str, plant: str | None = None) -> Motion:
    """The recorded motion of ``plant`` (default: the plant of the report's first loop, else
    the run's first plant) in ``run_dir``; a UsageError (one line) when the directory holds
    no run, the plant is not the run's or has no robot file, or its pose was not recorded."""
    run_dir = Path(run_dir)
    loaded = load_run(run_dir)  # a damaged run directory: one line naming the file
    metadata, table = loaded.metadata, loaded.table
    resolved = loaded.resolved_experiment("robot plant to draw")
    plants = dict(resolved.get("plants") or {})
    if isinstance(resolved.get("plant"), dict):
        plants.setdefault("plant", resolved["plant"])
    report = resolved.get("report") or {}
    loops = [loop for loop in report.get("loops") or () if isinstance(loop, dict) and loop.get("joint")]
    if not plants:
        raise UsageError(f"{run_dir}: its experiment has no robot plant to draw")
    if plant is None:
        plant = next((loop["joint"].split(".", 1)[0] for loop in loops if loop["joint"].split(".", 1)[0] in plants),
                     next(iter(plants)))
    elif plant not in plants:
        raise UsageError(f"--plant {plant!r}: not a plant of {run_dir} (its plants: {', '.join(plants)})")
    spec = plants[plant]
    robot = spec.get("robot") if isinstance(spec, dict) else None
    if not robot:
        raise UsageError(f"{run_dir}: plant {plant!r} has no robot file (nothing to draw)")
    robot = str(robot)
    if robot.endswith(".toml") and not Path(robot).is_absolute():
        robot = str(Path(metadata.get("experiment_file", ".")).parent / robot)
    model = load_model(robot)
    draw = family_of(load_robot_file(robot).family).draw
    n_dof, n_cables = int(model.n_dof), int(getattr(model, "n_cables", 0) or 0)
    header = list(table.columns)
    units = metadata.get("units") or {}
    mine = [loop for loop in loops if loop["joint"].split(".", 1)[0] == plant]

    # the pose: the report loop's joint signal, else a position-like signal of the plant
    pose_signal = next((loop["joint"] for loop in mine if len(_columns(header, loop["joint"])) == n_dof), None)
    if pose_signal is None:
        for signal in _signals_of(metadata, plant):
            columns = [c for c in signal.get("columns") or () if c in header]
            if len(columns) == n_dof and all(units.get(c) in ("rad", "m") for c in columns):
                pose_signal = f"{plant}.{signal.get('port')}"
                break
    if pose_signal is None:
        raise UsageError(f"{run_dir}: no pose columns of plant {plant!r} in results.csv (no [report] loop on it, "
                         f"no recorded signal of it with {n_dof} position values)")
    pose_columns = _columns(header, pose_signal)
    poses = table[pose_columns].to_numpy(dtype=float)
    finite = np.isfinite(poses).all(axis=1)
    if not finite.any():
        raise UsageError(f"{run_dir}: plant {plant!r} recorded no pose ({pose_signal} holds no finite row)")
    time = table["time"].to_numpy(dtype=float)[finite]

    # the plant's cable tensions: the report loop's, if the plant's, else its cable_tension
    candidates = [loop["tension"] for loop in mine if isinstance(loop.get("tension"), str)
                  and loop["tension"].split(".", 1)[0] == plant] + [f"{plant}.cable_tension"]
    tension_signal = next((s for s in candidates if n_cables and len(_columns(header, s)) == n_cables), None)
    tensions = table[_columns(header, tension_signal)].to_numpy(dtype=float)[finite] if tension_signal else None
    if tensions is not None and not np.isfinite(tensions).any():
        tensions = tension_signal = None

    reference_signal = report.get("reference") if isinstance(report.get("reference"), str) else None
    reference = None
    if reference_signal and len(_columns(header, reference_signal)) == n_dof:
        reference = table[_columns(header, reference_signal)].to_numpy(dtype=float)[finite]
    else:
        reference_signal = None
    t_min = report.get("t_min")
    try:
        keywords = frozenset(inspect.signature(draw).parameters) & {"tensions", "style"}
    except (TypeError, ValueError):
        keywords = frozenset()
    return Motion(run_dir=run_dir, plant=plant, robot=robot, model=model, draw=draw, time=time,
                  poses=poses[finite], pose_signal=pose_signal, tensions=tensions, tension_signal=tension_signal,
                  reference=reference, reference_signal=reference_signal,
                  t_min=float(t_min) if isinstance(t_min, (int, float)) else None, draw_keywords=keywords,
                  notes=tuple(loaded.notes))


def frame_rows(motion: Motion, fps: float, duration: float | None = None) -> tuple[np.ndarray, float]:
    """The recorded rows of the frames and the frame rate: ``round(duration × fps)`` times
    evenly spaced over the recorded span, each at its nearest row, at most one frame per
    row (then the rate drops so that the animation lasts ``duration``)."""
    span = float(motion.time[-1] - motion.time[0])
    if duration is None:
        duration = min(span, DEFAULT_MAX_DURATION) if span > 0 else 1.0 / fps
    n = max(1, int(round(duration * fps)))
    targets = np.linspace(motion.time[0], motion.time[-1], n)
    rows = np.array([motion.row_at(t) for t in targets], dtype=int)
    rows = rows[np.r_[True, np.diff(rows) != 0]] if rows.size else rows  # one frame per row
    return rows, (fps if rows.size == n else rows.size / duration)


class Sketcher:
    """Draws a motion's poses into the axes of one figure (a single panel for animations,
    several for a strip): the same colours, ghost and fixed limits in every frame."""

    def __init__(self, motion: Motion, panels: int = 1, dpi: float = 80, cmap: str = TENSION_CMAP,
                 rows_for_limits: Sequence[int] = ()):
        import matplotlib.pyplot as plt
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize
        from matplotlib.figure import Figure

        self.motion, self.cmap = motion, cmap
        # the family's own axes (projection, size): one plain draw, then thrown away
        probe = motion.draw(motion.model, motion.poses[0])
        projection, (width, height) = probe.name, probe.figure.get_size_inches()
        plt.close(probe.figure)
        has_bar = motion.tension_range is not None and "tensions" in motion.draw_keywords
        width_in = width * panels + (1.1 if has_bar else 0.0)
        # an animation's frame readable: at least MIN_FRAME_PX, the family's proportions kept, text
        # at its point size (a strip of several panels is wide enough as it is)
        scale = max(1.0, MIN_FRAME_PX[0] / (width_in * dpi), MIN_FRAME_PX[1] / (height * dpi)) if panels == 1 else 1.0
        width_px = 2 * math.ceil(width_in * scale * dpi / 2)  # even sizes for video
        height_px = 2 * math.ceil(height * scale * dpi / 2)
        self.figure = Figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
        FigureCanvasAgg(self.figure)
        self.axes = [self.figure.add_subplot(1, panels, i + 1, projection=projection) for i in range(panels)]
        if panels > 1:  # room between the panels for each one's y label and ticks
            self.figure.subplots_adjust(wspace=0.4)
        self.norm = Normalize(*motion.tension_range) if has_bar else None
        self.colorbar = None
        if has_bar:
            self.colorbar = self.figure.colorbar(ScalarMappable(norm=self.norm, cmap=cmap), ax=self.axes,
                                                 shrink=0.75, pad=0.1 if projection == "3d" else 0.04)
            label = "cable tension [N]"
            if motion.t_min is not None and self.norm.vmin <= motion.t_min <= self.norm.vmax:
                self.colorbar.ax.axhline(motion.t_min, color="red", linewidth=1.5)
                label += f" (red: t_min = {motion.t_min:g} N)"
            self.colorbar.set_label(label, fontsize=8)
        self.stamp = self.figure.text(0.01, 0.99, "", ha="left", va="top", fontsize=10, family="monospace",
                                      gid="time stamp")
        ghost = "; dashed: reference" if motion.reference is not None and "style" in motion.draw_keywords else ""
        self.figure.text(0.01, 0.01, f"{motion.plant} ({Path(motion.robot).stem}){ghost}", ha="left", va="bottom",
                         fontsize=7, color="0.3")
        self._background = None
        self.limits = self._fixed_limits(rows_for_limits if len(rows_for_limits) else range(len(motion.time)))

    def _draw(self, ax, row: int) -> None:
        """The robot (and its reference) at ``row``, on ``ax`` cleared of the previous pose."""
        m = self.motion
        for artist in [*ax.lines, *ax.collections, *ax.patches, *ax.texts]:
            artist.remove()
        kwargs = {}
        if self.norm is not None:
            kwargs = {"tensions": m.tensions[row], "style": {"cmap": self.cmap, "norm": self.norm}}
        m.draw(m.model, m.poses[row], ax=ax, **kwargs)
        if m.reference is not None and "style" in m.draw_keywords and np.isfinite(m.reference[row]).all():
            m.draw(m.model, m.reference[row], ax=ax, style={"ghost": True})

    def _fixed_limits(self, rows: Sequence[int]) -> np.ndarray:
        """Axis limits holding every sampled pose and its ghost (3-D views the family draws
        as a cube stay a cube)."""
        ax = self.axes[0]
        rows = np.asarray(list(rows), dtype=int)
        rows = rows[np.unique(np.linspace(0, len(rows) - 1, min(len(rows), _LIMIT_SAMPLES)).round().astype(int))]
        names = "xyz" if ax.name == "3d" else "xy"
        union, cubic = None, False
        for k, row in enumerate(rows):
            self._draw(ax, int(row))
            limits = np.array([getattr(ax, f"get_{n}lim")() for n in names], dtype=float)
            if k == 0 and len(names) == 3:
                spans = np.ptp(limits, axis=1)
                cubic = bool(np.allclose(spans, spans[0], rtol=1e-6))
            for line in ax.lines:
                data = np.array(line.get_data_3d() if len(names) == 3 else line.get_data(), dtype=float)
                if data.size and np.isfinite(data).all():
                    limits[:, 0] = np.minimum(limits[:, 0], data.min(axis=1))
                    limits[:, 1] = np.maximum(limits[:, 1], data.max(axis=1))
            union = limits if union is None else np.column_stack((np.minimum(union[:, 0], limits[:, 0]),
                                                                  np.maximum(union[:, 1], limits[:, 1])))
            ax.set_autoscale_on(True)  # a family that sets its limits turns autoscaling off: each sample afresh
        if cubic:
            middle, half = union.mean(axis=1), np.ptp(union, axis=1).max() / 2
            union = np.column_stack((middle - half, middle + half))
        return union

    def draw(self, row: int, panel: int = 0, title: str | None = None) -> Any:
        """Draw ``row`` into panel ``panel`` at the fixed limits; the axes."""
        ax = self.axes[panel]
        self._draw(ax, row)
        for name, (low, high) in zip("xyz", self.limits):
            getattr(ax, f"set_{name}lim")(low, high)
        if title is not None:
            ax.set_title(title, fontsize=9)
        return ax

    def frame(self, row: int) -> Any:
        """One animation frame: the pose of ``row`` and its time stamp; the axes."""
        self.stamp.set_text(f"t = {self.motion.time[row]:.3f} s")
        return self.draw(row)

    def _dynamic(self) -> list:
        """The artists that change from frame to frame: what the family drew, the titles,
        the time stamp."""
        artists = [self.stamp]
        for ax in self.axes:
            artists += [*ax.lines, *ax.collections, *ax.patches, *ax.texts, ax.title]
        return artists

    def render(self) -> None:
        """Bring the canvas up to the current frame as a full draw would, drawing only what
        changes: the axes, ticks and colour bar (fixed limits) are drawn once, kept, and the
        frame's artists drawn over them (in a 3-D view in the depth order the axes would give
        them)."""
        import matplotlib.collections as mcoll
        import matplotlib.patches as mpatches

        canvas, dynamic = self.figure.canvas, self._dynamic()
        if self._background is None:
            titles = {ax.title: ax.title.get_text() for ax in self.axes}
            shown = [a for a in dynamic if a.get_visible() and a not in titles]
            for artist in shown:
                artist.set_visible(False)
            for title in titles:  # drawn blank: the full draw places the titles (above the ticks; not if empty)
                title.set_text(" ")
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.figure.bbox)
            for artist in shown:
                artist.set_visible(True)
            for title, text in titles.items():
                title.set_text(text)
            self._title_positions = {title: title.get_position() for title in titles}
        for title, position in self._title_positions.items():  # a family's set_title puts it back at y = 1
            title.set_position(position)
        canvas.restore_region(self._background)
        renderer = canvas.get_renderer()
        for ax in self.axes:
            mine = [a for a in dynamic if a.axes is ax and a.get_visible()]
            if ax.name == "3d":  # as Axes3D.draw: project, and order collections and patches by depth
                depth = [a for a in mine if isinstance(a, (mcoll.Collection, mpatches.Patch))]
                if ax.computed_zorder:
                    offset = max(axis.get_zorder() for axis in ax._axis_map.values()) + 1
                    counters = {mcoll.Collection: offset, mpatches.Patch: offset}
                    for artist in sorted(depth, key=lambda a: a.do_3d_projection(), reverse=True):
                        kind = mcoll.Collection if isinstance(artist, mcoll.Collection) else mpatches.Patch
                        artist.zorder, counters[kind] = counters[kind], counters[kind] + 1
                else:
                    for artist in depth:
                        artist.do_3d_projection()
            for artist in sorted(mine, key=lambda a: a.get_zorder()):
                artist.draw(renderer)
        self.stamp.draw(renderer)


def _gif_writer(fps: float):
    from matplotlib.animation import PillowWriter

    class _GifWriter(PillowWriter):
        """matplotlib's PillowWriter, each frame kept as a 256-colour palette image (a third
        of the memory of RGB; the GIF holds no more colours anyway)."""

        def grab_frame(self, **savefig_kwargs):
            """The canvas as :meth:`Sketcher.render` left it (not drawn again)."""
            from PIL import Image

            width, height = self.fig.canvas.get_width_height(physical=True)
            image = Image.frombuffer("RGBA", (width, height), self.fig.canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
            self._frames.append(image.convert("RGB").quantize(256, method=Image.Quantize.FASTOCTREE))

    return _GifWriter(fps=fps)


@dataclass(frozen=True)
class Animation:
    """What :func:`animate` wrote."""

    path: Path
    frames: int
    fps: float
    start: float  # s, simulated time of the first frame
    end: float  # s, of the last
    plant: str
    notes: tuple[str, ...] = ()  # the run directory's notes (:attr:`Motion.notes`)


def _in_range(value, flag: str, expected: str, limit: float, unit: str = ""):
    """``value`` as a number in (0, ``limit``]; a one-line UsageError naming ``flag`` otherwise."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"{flag}: expected {expected}, got {value!r}") from None
    if not math.isfinite(number) or not 0 < number <= limit:
        raise UsageError(f"{flag}: must be > 0 and at most {limit:g}{unit}, got {value!r}")
    return number


def check_fps(fps) -> float:
    """``fps`` as a frame rate in (0, 60]; a UsageError otherwise."""
    return _in_range(fps, "--fps", "a number of frames per second", MAX_FPS)


def check_duration(duration) -> float | None:
    """``duration`` (s of playback) in (0, 600], or None; a UsageError otherwise."""
    return None if duration is None else _in_range(duration, "--duration", "seconds", MAX_DURATION, " s")


def ffmpeg_available() -> bool:
    """Whether matplotlib can write an MP4: ffmpeg on PATH, else the one the imageio-ffmpeg
    package ships (``pip install 'cdrm-cosim[video]'``), which is then given to matplotlib."""
    import matplotlib
    from matplotlib.animation import writers

    if writers.is_available("ffmpeg"):
        return True
    try:
        import imageio_ffmpeg

        matplotlib.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):  # not installed, or no binary for this platform
        return False
    return writers.is_available("ffmpeg")


def animate(run_dir: Path | str, plant: str | None = None, out: Path | str | None = None, fps: float = DEFAULT_FPS,
            duration: float | None = None, dpi: float = 80) -> Animation:
    """Write the animation of ``plant``'s recorded motion in ``run_dir`` (see the module
    docstring) to ``out`` (default ``RUN_DIR/animation.gif``; ``.gif`` by Pillow, ``.mp4`` by
    ffmpeg). Bad input is a UsageError (one line)."""
    run_dir = Path(run_dir)
    fps, duration = check_fps(fps), check_duration(duration)
    out = Path(out) if out is not None else run_dir / "animation.gif"
    kind = out.suffix.lower()
    if kind not in (".gif", ".mp4"):
        raise UsageError(f"--out: {out}: expected a .gif or .mp4 file")
    if kind == ".mp4" and not ffmpeg_available():
        raise UsageError(f"--out: {out}: an MP4 needs ffmpeg, which is not installed (not on PATH, no imageio-ffmpeg: "
                         "pip install 'cdrm-cosim[video]'); write a .gif instead")
    _read_run(run_dir)
    check_file_target(out, "--out")
    motion = load_motion(run_dir, plant)
    rows, rate = frame_rows(motion, fps, duration)
    sketch = Sketcher(motion, dpi=dpi, rows_for_limits=rows)
    if kind == ".gif":
        writer = _gif_writer(rate)
    else:
        from matplotlib.animation import FFMpegWriter

        writer = FFMpegWriter(fps=rate, codec="h264", extra_args=["-pix_fmt", "yuv420p"])
    partial = out.with_name(f".{out.stem}.partial{out.suffix}")  # the right suffix: the writers go by it
    try:
        with writer.saving(sketch.figure, str(partial), dpi):
            for row in rows:
                sketch.frame(int(row))
                if kind == ".gif":
                    sketch.render()  # the writer takes the canvas as it is
                writer.grab_frame()
        os.replace(partial, out)
    finally:
        if partial.exists():
            partial.unlink()
    return Animation(path=out, frames=int(rows.size), fps=rate, start=float(motion.time[rows[0]]),
                     end=float(motion.time[rows[-1]]), plant=motion.plant, notes=motion.notes)


def pose_strip(run_dir: Path | str, plant: str | None = None, times: Sequence[float] | None = None,
               out_png: Path | str | None = None, dpi: float = 100) -> Path:
    """A PNG of ``plant``'s robot at a few ``times`` (s of simulated time; default the start,
    ¼, ½, ¾ and end of its recorded span), side by side with the animation's tension colours,
    reference ghost and shared axis limits, each panel titled with the time of the recorded
    row it shows (the nearest). ``out_png`` defaults to ``RUN_DIR/pose_strip.png``; returns
    the path. Bad input (no run, unknown plant, no pose, a time outside the recorded span) is
    a UsageError (one line)."""
    run_dir = Path(run_dir)
    out = Path(out_png) if out_png is not None else run_dir / "pose_strip.png"
    _read_run(run_dir)
    check_file_target(out, "out_png")
    motion = load_motion(run_dir, plant)
    t0, t1 = float(motion.time[0]), float(motion.time[-1])
    if times is None:
        times = list(np.linspace(t0, t1, 5))
    times = [float(t) for t in times]
    if not times or len(times) > 12:
        raise UsageError(f"times: 1 to 12 times needed, got {len(times)}")
    step = float(np.median(np.diff(motion.time))) if len(motion.time) > 1 else 0.0
    outside = [t for t in times if not math.isfinite(t) or t < t0 - step or t > t1 + step]
    if outside:
        raise UsageError(f"times: {outside[0]!r} s is outside the recorded span of {motion.plant!r} ({t0:g}-{t1:g} s)")
    rows = [motion.row_at(t) for t in times]
    sketch = Sketcher(motion, panels=len(rows), dpi=dpi, rows_for_limits=rows)
    for panel, row in enumerate(rows):
        sketch.draw(row, panel, title=f"t = {motion.time[row]:.2f} s")
    encoded = io.BytesIO()
    save_tight(sketch.figure, encoded)
    write_atomic(out, encoded.getvalue())  # no partial PNG if killed; a failed write is an OSError
    return out


def save_tight(figure, file) -> None:
    """``figure`` (at its dpi) as a PNG cut to its tight bounding box padded by ``savefig.pad_inches``, as
    ``savefig(bbox_inches="tight")`` writes it, from one draw instead of two (that measures in a
    drawing pass, then draws the cut-out again): the figure drawn once and cropped, padding
    beyond its edge in its face colour. The same image, but for anti-aliasing a fraction of a
    pixel apart. Content reaching beyond the figure's edge, which a crop would cut, is left to
    savefig."""
    import matplotlib
    from matplotlib.colors import to_rgba
    from PIL import Image

    dpi, canvas = figure.dpi, figure.canvas
    canvas.draw()
    box = figure.get_tightbbox(canvas.get_renderer())
    width, height = canvas.get_width_height()
    if box.x0 < 0 or box.y0 < 0 or box.x1 * dpi > width or box.y1 * dpi > height:
        figure.savefig(file, format="png", dpi=dpi, bbox_inches="tight")
        return
    box = box.padded(matplotlib.rcParams["savefig.pad_inches"])
    x0, x1 = round(box.x0 * dpi), round(box.x1 * dpi)
    top, bottom = round(height - box.y1 * dpi), round(height - box.y0 * dpi)
    image = np.empty((bottom - top, x1 - x0, 4), dtype=np.uint8)
    image[...] = np.round(255 * np.array(to_rgba(figure.get_facecolor()))).astype(np.uint8)
    rows, columns = slice(max(top, 0), min(bottom, height)), slice(max(x0, 0), min(x1, width))
    image[rows.start - top:rows.stop - top, columns.start - x0:columns.stop - x0] = \
        np.asarray(canvas.buffer_rgba())[rows, columns]
    Image.fromarray(image).save(file, format="png", dpi=(dpi, dpi), compress_level=1)
