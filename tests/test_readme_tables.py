"""The README's results tables, reproduced by the command printed above each: the command is
read from the README and run as printed (its experiments, its ``--fidelity``), into a
temporary folder without figures, and every cell of the table is compared with the report's
metrics of those runs (:func:`cdrm_cosim.reporting.report.loop_metrics`, the numbers of
``report_metrics.json``) to the cell's printed digit: a cell ``1.66e-4`` holds for a metric
in [1.655e-4, 1.665e-4], a whole number ``0`` only for exactly 0, ``–`` only for no value.
Speeds (real-time factors) depend on the machine and are not compared. The CDRM, KNTU and LCDR
tables run by default (about 15 s warm; their loops are compiled for other tests too); the
generic robots' table, twelve runs at two levels whose loops a cold machine compiles for this
test alone (about 30 s cold, 8 s warm), is a slow case: ``pytest -m slow tests/test_readme_tables.py``."""

from __future__ import annotations

import itertools
import re
import shlex
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from cdrm_cosim import cli
from cdrm_cosim.reporting.report import LoopMetrics, loop_metrics

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


@dataclass(frozen=True)
class Table:
    """One results table of the README and the command printed above it."""

    command: str
    headings: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


def _cells(line: str) -> tuple[str, ...]:
    return tuple(cell.strip() for cell in line.strip().strip("|").split("|"))


def readme_tables(text: str) -> list[Table]:
    """The tables of the README's Results section, each with the ``cdrm-cosim run`` command
    (an indented code line) printed before it."""
    section = text.split("\n## Results", 1)[1].split("\n## ", 1)[0]
    tables, command, lines = [], None, section.splitlines()
    for number, line in enumerate(lines):
        if line.startswith("    cdrm-cosim run "):
            command = line.strip()
        elif line.startswith("|") and command and not lines[number - 1].startswith("|"):
            block = list(itertools.takewhile(lambda l: l.startswith("|"), lines[number:]))
            tables.append(Table(command, _cells(block[0]), tuple(_cells(l) for l in block[2:])))
            command = None
    return tables


def brace_expanded(word: str) -> list[str]:
    """``a_{x,y}_b`` → ``a_x_b``, ``a_y_b`` (one brace group, as a shell expands it)."""
    match = re.search(r"\{([^{}]*,[^{}]*)\}", word)
    if not match:
        return [word]
    return [word[:match.start()] + part + word[match.end():] for part in match.group(1).split(",")]


def run_printed(command: str, out: Path, fidelity: str | None = None) -> dict[str, list[LoopMetrics]]:
    """Run the README's ``command`` as printed (``--fidelity LEVEL`` given ``fidelity``) into
    ``out``, without figures or report; each run's loop metrics by run directory name."""
    words = [w for word in shlex.split(command)[1:] for w in brace_expanded(word)]
    argv, skip = [], False
    for word, following in zip(words, words[1:] + [""]):
        if skip:
            skip = False
        elif word in ("--out", "--report"):
            skip = True
        elif word == "--fidelity":
            argv += [word, fidelity if following == "LEVEL" else following]
            skip = True
        else:
            argv.append(str(ROOT / word) if word.endswith(".toml") else word)
    assert cli.main([*argv, "--out", str(out), "--no-figures"]) == 0
    experiments = [Path(w).stem for w in argv if w.endswith(".toml")]
    return {name: loop_metrics(out / name) for name in experiments}


def digit_holds(cell: str, value: float | None) -> bool:
    """Whether ``value`` prints as ``cell`` (its first number; '–' for None; a whole number exactly)."""
    if cell in ("–", "-"):
        return value is None
    match = re.match(r"^[−-]?\d+(\.(\d+))?(e([−+-]?\d+))?", cell)
    assert match, f"no number in the cell {cell!r}"
    if value is None:
        return False
    printed = float(match.group(0).replace("−", "-"))
    if match.group(1) is None and match.group(3) is None:
        return value == printed
    unit = 10.0 ** (-len(match.group(2) or "") + int((match.group(4) or "0").replace("−", "-")))
    return abs(value - printed) <= 0.5 * unit * (1 + 1e-9)


def _by_label(metrics: list[LoopMetrics], label: str) -> LoopMetrics:
    found = [m for m in metrics if m.label == label]
    assert len(found) == 1, f"no loop {label!r} among {[m.label for m in metrics]}"
    return found[0]


Column = Callable[[LoopMetrics], "float | None"]


@dataclass(frozen=True)
class Spec:
    """How a README table's cells name runs, loops and metrics."""

    runs: dict[str, str]  # the 'run' cell → the run directory (experiment name)
    loops: dict[str, str]  # the 'loop' cell → the loop's label in the experiment's [report]
    columns: dict[str, Column]  # a heading → the metric it shows


CDRM = Spec(
    runs={"no load": "cdrm8_adaptive_vs_pid", "0.5 kg": "cdrm8_payload"},
    loops={"adaptive": "adaptive", "PID": "PID"},
    columns={"RMS joint error [rad]": lambda m: m.rms_error, "max [rad]": lambda m: m.max_error,
             "θ̂ converged at [s]": lambda m: m.converged_at, "min tension [N]": lambda m: m.min_tension,
             "time below t_min − 0.5 N [s]": lambda m: m.time_below_t_min})
KNTU = Spec(
    runs={"x motion": "kntu_x_motion", "rotation": "kntu_rotation", "elasticity": "kntu_elasticity"},
    loops={"(a) dynamic adaptation": "dynamic adaptation only (a)",
           "(b) dynamic + kinematic": "dynamic + kinematic adaptation (b)",
           "(c) PD, nominal model": "non-adaptive PD with the nominal model (c)",
           "(b) rigid cables": "(b) on rigid cables (ideal-cable)",
           "(b) elastic cables (winch)": "(b) on elastic cables (winch)"},
    columns={"RMS x": lambda m: m.rms_per_coordinate[0], "RMS y": lambda m: m.rms_per_coordinate[1],
             "RMS φ": lambda m: m.rms_per_coordinate[2], "min tension [N]": lambda m: m.min_tension})
LCDR = Spec(
    runs={"10 N disturbance": "lcdr_circle", "no disturbance": "lcdr_circle_quiet", "20 % mass error": "lcdr_mass_error"},
    loops={"SMC (PIID surface)": "sliding mode, PIID surface", "PID computed torque": "PID computed torque"},
    columns={"RMS error": lambda m: m.rms_error, "steady-state RMS": lambda m: m.steady_rms_error,
             "max tilt [°]": lambda m: m.max_tilt_deg, "min tension [N]": lambda m: m.min_tension})
#: the generic family's table: a row per robot, a column per level
GENERIC_RUNS = {"CoGiRo": "cdpr_cogiro_rest_to_rest", "IPAnema 1": "cdpr_ipanema_1_rest_to_rest",
                "CAROCA": "cdpr_caroca_rest_to_rest", "NIST RoboCrane": "cdpr_nist_robocrane_rest_to_rest",
                "cdpr_spatial8": "cdpr_spatial8_pd", "stadium_camera4": "cdpr_stadium_camera4_rest_to_rest"}
SPECS = {"CDRM": CDRM, "KNTU": KNTU, "LCDR": LCDR}


def mismatches(table: Table, spec: Spec, metrics: dict[str, list[LoopMetrics]]) -> list[str]:
    """The cells of a run/loop table that the metrics do not print as."""
    wrong = []
    for row in table.rows:
        cells = dict(zip(table.headings, row))
        loop = _by_label(metrics[spec.runs[cells["run"]]], spec.loops[cells["loop"]])
        for heading, metric in spec.columns.items():
            if not digit_holds(cells[heading], metric(loop)):
                wrong.append(f"{cells['run']} / {cells['loop']} / {heading}: README {cells[heading]}, "
                             f"measured {metric(loop)!r}")
    return wrong


def _table(heading_start: str) -> Table:
    found = [t for t in readme_tables(README.read_text(encoding="utf-8")) if t.headings[0] == heading_start]
    assert len(found) == 1, f"one README results table starting with {heading_start!r}"
    return found[0]


def _table_of(spec: Spec) -> Table:
    found = [t for t in readme_tables(README.read_text(encoding="utf-8"))
             if t.headings[:2] == ("run", "loop") and {r[0] for r in t.rows} <= set(spec.runs)]
    assert len(found) == 1
    return found[0]


@pytest.mark.parametrize("family", ["CDRM", "KNTU", "LCDR"])
def test_readme_results_table_is_what_its_command_gives(family, tmp_path):
    table = _table_of(SPECS[family])
    assert set(SPECS[family].columns) <= set(table.headings), "a README column the test does not know"
    assert mismatches(table, SPECS[family], run_printed(table.command, tmp_path)) == []


@pytest.mark.slow
def test_readme_generic_table_is_what_its_command_gives(tmp_path):
    table = _table("robot")
    levels = {"ideal-cable": run_printed(table.command, tmp_path / "ideal-cable", "ideal-cable"),
              "winch": run_printed(table.command, tmp_path / "winch", "winch")}
    wrong = []
    for row in table.rows:
        cells = dict(zip(table.headings, row))
        robot = next(name for name in GENERIC_RUNS if cells["robot"].startswith(name))
        at = {level: runs[GENERIC_RUNS[robot]][0] for level, runs in levels.items()}
        tensions = cells["min tension [N], ideal-cable / winch"].split(" / ")
        checks = [(cells["RMS error, ideal-cable"], at["ideal-cable"].rms_error),
                  (cells["RMS error, winch"], at["winch"].rms_error),
                  (tensions[0], at["ideal-cable"].min_tension), (tensions[1], at["winch"].min_tension)]
        wrong += [f"{robot}: README {cell}, measured {value!r}" for cell, value in checks if not digit_holds(cell, value)]
    assert wrong == []


def test_the_comparison_catches_a_changed_cell():
    """The parsing and the digit rule on their own: the tables are found with their commands,
    and a cell one printed digit off, a whole number off by a little, or a value where '–'
    stands fail."""
    tables = readme_tables(README.read_text(encoding="utf-8"))
    assert [t.headings[0] for t in tables][:4] == ["run", "run", "run", "robot"]
    assert all(t.command.startswith("cdrm-cosim run ") for t in tables)
    assert digit_holds("1.66e-4", 1.6649e-4) and not digit_holds("1.66e-4", 1.6651e-4)
    assert digit_holds("19.95", 19.9478) and not digit_holds("19.95", 19.9449)
    assert digit_holds("0", 0.0) and not digit_holds("0", 0.01)
    assert digit_holds("0.00 (slack)", 0.0) and digit_holds("–", None) and not digit_holds("–", 3.9)
    assert brace_expanded("e/cdpr_{a,b}_x.toml") == ["e/cdpr_a_x.toml", "e/cdpr_b_x.toml"]
