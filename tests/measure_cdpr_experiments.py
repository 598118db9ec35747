"""The table of ``docs/families/cdpr.md`` section 7.2, measured: every generic workspace
experiment at ``ideal-cable``, ``winch`` and ``sag`` run by ``cdrm-cosim run`` (not a test:
``python tests/measure_cdpr_experiments.py [--runs DIR]``, a few minutes), one markdown row per
run: RMS position error pooled over x, y, z (m), RMS rotation error over the rotation vector
(rad), the largest position error (m), the range of the plant's cable tensions (N), the largest
tilt (deg), the allocator's infeasible steps, and at ``winch`` the run's real-time factor
(simulated over stepping time, the best of ``--repeat`` runs); a ``sag`` row equal to the ``winch`` row (weightless cables)
is merged into it. ``--runs DIR`` tabulates runs made before (DIR/EXP-LEVEL/)."""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
NAMES = [f"cdpr_{robot}_{motion}" for robot in ("cogiro", "ipanema_1", "caroca", "nist_robocrane")
         for motion in ("rest_to_rest", "figure_eight")] + [
    "cdpr_spatial8_figure_eight", "cdpr_stadium_camera4_rest_to_rest", "cdpr_stadium_camera4_circle"]
LEVELS = ("ideal-cable", "winch", "sag")


def _columns(data: pd.DataFrame, prefix: str) -> np.ndarray:
    return data[[c for c in data.columns if c.startswith(prefix)]].to_numpy()


def _newtons(value: float) -> str:
    return f"{value:.0f}" if abs(value) >= 10 or value == 0 else f"{value:.1f}"


def row(run: Path) -> list[str]:
    data = pd.read_csv(run / "results.csv")
    error = _columns(data, "controller.pose_error")
    tension = _columns(data, "plant.cable_tension")[1:]  # after the first step (t = 0 holds no tension yet)
    tilt = _columns(data, "plant.tilt")
    infeasible = _columns(data, "allocator.infeasible_count")
    factor = json.loads((run / "run.json").read_text()).get("real_time_factor")
    rotation = f"{np.sqrt((error[:, 3:6] ** 2).mean()):.1e}" if error.shape[1] >= 6 else "–"
    return [f"{np.sqrt((error[:, :3] ** 2).mean()):.1e}", rotation, f"{np.abs(error[:, :3]).max():.1e}",
            f"{_newtons(tension.min())}–{_newtons(tension.max())}", f"{np.degrees(np.abs(tilt).max()):.2f}" if tilt.size else "0",
            f"{int(infeasible[-1, 0])}" if infeasible.size else "–", f"{factor:.1f}" if factor else "–"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, help="tabulate the runs in this folder instead of running them")
    parser.add_argument("--repeat", type=int, default=3, help="runs at winch; the best real-time factor is shown (default 3)")
    args = parser.parse_args()
    folder = args.runs or Path(tempfile.mkdtemp(prefix="cdpr-experiments-"))
    print("| experiment | level | RMS position [m] | RMS rotation [rad] | max position error [m] | tensions [N] | "
          "max tilt [deg] | infeasible steps | real-time factor (winch) |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for name in NAMES:
        rows = {}
        for level in LEVELS:
            run = folder / f"{name}-{level}"
            factors = []
            for repeat in range(args.repeat if level == "winch" else 1):
                if args.runs is None:
                    if run.exists():
                        shutil.rmtree(run)
                    subprocess.run([sys.executable, "-m", "cdrm_cosim.cli", "run", str(EXPERIMENTS / f"{name}.toml"),
                                    "--fidelity", level, "--no-figures", "--out", str(run)], check=True,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                rows[level] = row(run)
                factors.append(rows[level][-1])
            rows[level][-1] = max(factors, key=lambda f: -1.0 if f == "–" else float(f)) if level == "winch" else "–"
        if rows["sag"][:-1] == rows["winch"][:-1]:
            rows = {"ideal-cable": rows["ideal-cable"], "winch, sag": rows["winch"]}
        for k, (level, cells) in enumerate(rows.items()):
            print(f"| {f'`{name}`' if k == 0 else ''} | {level} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
