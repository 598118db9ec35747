"""Figures of a run: one PNG per block, one panel per recorded port, units on the axes."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402


def plot_run(run_dir: Path) -> list[Path]:
    run_dir = Path(run_dir)
    table = pd.read_csv(run_dir / "results.csv")
    units = json.loads((run_dir / "run.json").read_text()).get("units", {}) if (run_dir / "run.json").exists() else {}
    groups: dict[str, dict[str, list[str]]] = {}
    for column in table.columns[1:]:
        block, _, element = column.partition(".")
        port = element.split("[")[0]
        groups.setdefault(block, {}).setdefault(port, []).append(column)
    written = []
    for block, ports in groups.items():
        fig, axes = plt.subplots(len(ports), 1, figsize=(8, 2.4 * len(ports)), sharex=True, squeeze=False)
        for ax, (port, columns) in zip(axes[:, 0], ports.items()):
            for column in columns:
                ax.plot(table["time"], table[column], label=column.partition(".")[2], linewidth=1.0)
            unit = units.get(columns[0], "")
            ax.set_ylabel(f"{port}" + (f" [{unit}]" if unit else ""))
            ax.grid(True, alpha=0.3)
            if len(columns) > 1:
                ax.legend(fontsize=7, ncol=min(4, len(columns)), loc="best")
        axes[-1, 0].set_xlabel("time [s]")
        fig.suptitle(f"{run_dir.name}: {block}")
        fig.tight_layout()
        path = run_dir / f"{block}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
