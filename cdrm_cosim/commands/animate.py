"""Animate a finished run: the plant's robot drawn by its family at its recorded poses, the
cables coloured by their recorded tensions (colour bar in N), the report's reference as a
faint ghost, the simulated time in the corner. A GIF (matplotlib's PillowWriter) or, with
ffmpeg (on PATH, or the one the ``video`` extra's imageio-ffmpeg ships), an MP4. Frames:
--fps per second of playback, --duration seconds long (default the run's recorded span, at
most 20 s: a longer run plays faster), each at the recorded row nearest its evenly spaced
simulated time (at most one frame per row)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cdrm_cosim.reporting.animation import DEFAULT_FPS, DEFAULT_MAX_DURATION, animate

NAME = "animate"
HELP = "animate a run's robot (GIF, or MP4 with ffmpeg)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", type=Path, help="a run directory (holding results.csv and run.json)")
    parser.add_argument("--plant", help="the plant to draw (default: the plant of the report's first loop)")
    parser.add_argument("--out", type=Path, help="FILE.gif or FILE.mp4 (MP4 needs ffmpeg; default RUN_DIR/animation.gif)")
    parser.add_argument("--fps", default=str(DEFAULT_FPS), help=f"frames per second (default {DEFAULT_FPS:g}, at most 60)")
    parser.add_argument("--duration", help=f"length of the animation in seconds (default the recorded span, at most "
                                           f"{DEFAULT_MAX_DURATION:g})")


def run(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    done = animate(args.run_dir, plant=args.plant, out=args.out, fps=args.fps, duration=args.duration)
    for note in done.notes:  # a damaged run drawn from what is there
        print(f"note: {note}", file=sys.stderr)
    print(f"{done.path}: {done.frames} frames at {done.fps:.3g} fps, {done.plant} from t = {done.start:g} to "
          f"{done.end:g} s")
    return 0
