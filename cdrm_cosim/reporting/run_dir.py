"""Reading a run directory back — ``results.csv`` and ``run.json`` — for ``report``, ``plot``
and ``animate`` (and the Python API behind them): the one loader they share.

A directory that is not a run, or whose files are damaged, is a :class:`RunDirectoryError`
(one line naming the file and what is wrong with it; the CLI prints it and ends with exit
code 2): no such directory, a file instead of one, ``run.json`` or ``results.csv`` missing,
empty, cut short, not JSON / not CSV, not an object, a key the commands read holding the
wrong type, ``results.csv`` with no row, or a header other than ``run.json``'s ``columns``.

Where enough is there, the run is read with notes instead (:attr:`RunDirectory.notes`, one
line each, which the commands print and the report repeats): a run that did not finish
(``run.json`` still says ``running``: the run was killed), a last row cut short mid-way (a
killed writer; the whole rows before it are used), fewer or more rows than ``run.json``
says. What cannot be drawn without the final ``run.json`` (the ``[report]`` table, the
robot plants, both in ``resolved_experiment``) is refused in one line naming the file.
"""

from __future__ import annotations

import csv
import io
import json
import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from cdrm_cosim.errors import RunDirectoryError

RESULTS, METADATA = "results.csv", "run.json"


def _kind(value: Any) -> str:
    """How a JSON value is named in a message."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


def check_run_directory(run_dir: Path | str) -> Path:
    """``run_dir`` as a Path, a :class:`RunDirectoryError` unless it is a directory."""
    run_dir = Path(run_dir)
    if not run_dir.exists():
        raise RunDirectoryError(f"{run_dir}: no such directory (not a run directory)")
    if not run_dir.is_dir():
        raise RunDirectoryError(f"{run_dir}: not a directory (a run directory holds {RESULTS} and {METADATA})")
    return run_dir


def _read_bytes(path: Path, what: str) -> bytes:
    if not path.exists() and not path.is_symlink():
        raise RunDirectoryError(f"{path}: missing (a run directory holds {RESULTS} and {METADATA}; {what})")
    try:
        return path.read_bytes()
    except IsADirectoryError:
        raise RunDirectoryError(f"{path}: a directory, not a file") from None
    except OSError as err:
        raise RunDirectoryError(f"{path}: cannot be read ({err.strerror or err})") from None


_PARTIAL_LITERAL = re.compile(r"(t(r(ue?)?)?|f(a(l(se?)?)?)?|n(u(ll?)?)?|-?\d*(\.\d*)?([eE][+-]?\d*)?)\s*")


def _cut_short(text: str, err: json.JSONDecodeError) -> bool:
    """Whether the JSON text ``text`` failed only because it ends too early (a prefix of a
    document: a truncated file), not because of something wrong inside it."""
    if err.msg.startswith("Unterminated string"):  # the string runs to the end of the text
        return True
    rest = text[err.pos:]
    return not rest.strip() or _PARTIAL_LITERAL.fullmatch(rest) is not None


def looks_like_run(directory: Path) -> bool:
    """Whether ``directory`` holds a run's files (results.csv or run.json, even dangling links)."""
    return any((directory / name).exists() or (directory / name).is_symlink() for name in (METADATA, RESULTS))


def read_run_json(run_dir: Path | str) -> dict:
    """``run_dir/run.json`` parsed and checked: a JSON object whose keys that the commands read
    have their types (:func:`check_run_json`); a :class:`RunDirectoryError` otherwise."""
    run_dir = check_run_directory(run_dir)
    path = run_dir / METADATA
    if not looks_like_run(run_dir):
        raise RunDirectoryError(f"{run_dir}: not a run directory (neither {RESULTS} nor {METADATA} in it)")
    data = _read_bytes(path, "a run writes it before its first row")
    if not data.strip():
        raise RunDirectoryError(f"{path}: empty ({len(data)} bytes; a run writes it whole, so it was cut or emptied)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise RunDirectoryError(f"{path}: not UTF-8 text (byte {data[err.start]:#04x} at offset {err.start})") from None
    try:
        metadata = json.loads(text)
    except json.JSONDecodeError as err:
        where = f"{err.msg.removesuffix(' at')} at line {err.lineno} column {err.colno}"
        if _cut_short(text, err):
            raise RunDirectoryError(f"{path}: cut short — the JSON ends after {len(data)} bytes, before it is complete "
                                    f"({where}): a truncated file") from None
        raise RunDirectoryError(f"{path}: not valid JSON ({where})") from None
    except RecursionError:
        raise RunDirectoryError(f"{path}: not a run description (nested too deeply)") from None
    if not isinstance(metadata, dict):
        raise RunDirectoryError(f"{path}: {_kind(metadata)}, not a JSON object (a run's description)")
    check_run_json(metadata, path)
    return metadata


# --- the types of the keys the commands read ------------------------------------------------

_NUMBER, _OPTIONAL_NUMBER = "a number", "a number or null"


def _is(value: Any, expected: str) -> bool:
    if expected.endswith(" or null"):
        if value is None:
            return True
        expected = expected[: -len(" or null")]
    if expected == "a number":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if expected == "an integer":
        return isinstance(value, int) and not isinstance(value, bool) and value >= 0
    if expected == "a string":
        return isinstance(value, str)
    if expected.startswith("an object"):
        return isinstance(value, dict)
    if expected.startswith("a list"):
        return isinstance(value, list)
    raise AssertionError(expected)


class _Checker:
    def __init__(self, path: Path):
        self.path = path

    def key(self, table: dict, key: str, expected: str, where: str = "") -> Any:
        """``table[key]`` when present with the expected type (or absent: None)."""
        if key not in table:
            return None
        value = table[key]
        if not _is(value, expected):
            raise RunDirectoryError(f"{self.path}: {where}{key}: {_kind(value)}, expected {expected}")
        return value

    def strings(self, values: list, where: str) -> None:
        for i, value in enumerate(values):
            if not isinstance(value, str):
                raise RunDirectoryError(f"{self.path}: {where}[{i}]: {_kind(value)}, expected a string")

    def objects(self, table: dict, key: str, where: str = "") -> dict:
        """``table[key]``: an object of objects (absent: {})."""
        value = self.key(table, key, "an object or null", where) or {}
        for name, item in value.items():
            if not isinstance(item, dict):
                raise RunDirectoryError(f"{self.path}: {where}{key}.{name}: {_kind(item)}, expected an object")
        return value


#: top-level numbers the report reads (s, or a factor); null where unknown
_NUMBERS = ("duration_s", "last_recorded_time_s", "wall_time_s", "real_time_factor", "real_time_factor_overall")


def check_run_json(metadata: dict, path: Path) -> None:
    """A :class:`RunDirectoryError` (naming ``path``, the key and the type found) for a key
    that ``report``, ``plot`` or ``animate`` read and that holds the wrong type; keys they do
    not read are left alone, and so is every key that is absent."""
    check = _Checker(path)
    if "status" not in metadata:
        raise RunDirectoryError(f"{path}: no 'status' key (not a run's run.json)")
    check.key(metadata, "status", "a string")
    check.key(metadata, "reason", "a string or null")
    check.key(metadata, "experiment_file", "a string or null")
    for key in _NUMBERS:
        check.key(metadata, key, _OPTIONAL_NUMBER)
    check.key(metadata, "rows", "an integer or null")
    columns = check.key(metadata, "columns", "a list of column names")
    if columns is not None:
        check.strings(columns, "columns")
    signals = check.key(metadata, "signals", "a list of objects (block, port, columns)")
    for i, signal in enumerate(signals or ()):
        where = f"signals[{i}]"
        if not isinstance(signal, dict):
            raise RunDirectoryError(f"{path}: {where}: {_kind(signal)}, expected an object (block, port, columns)")
        for key in ("block", "port"):
            if not isinstance(signal.get(key), str):
                raise RunDirectoryError(f"{path}: {where}.{key}: {_kind(signal.get(key))}, expected a string")
        check.strings(check.key(signal, "columns", "a list of column names", f"{where}.") or [], f"{where}.columns")
    units = check.key(metadata, "units", "an object (column: unit) or null") or {}
    for column, unit in units.items():
        if not isinstance(unit, str):
            raise RunDirectoryError(f"{path}: units.{column}: {_kind(unit)}, expected a string (a unit)")
    for name, part in check.objects(metadata, "parts").items():
        where = f"parts.{name}."
        check.key(part, "status", "a string or null", where)
        check.key(part, "reason", "a string or null", where)
        check.key(part, "real_time_factor", _OPTIONAL_NUMBER, where)
        check.key(part, "stepping_wall_time_s", _OPTIONAL_NUMBER, where)
        check.strings(check.key(part, "signals", "a list of signal names", where) or [], f"{where}signals")
    for name, block in check.objects(metadata, "blocks").items():
        where = f"blocks.{name}."
        check.key(block, "parameters", "an object or null", where)
        for port, layout in check.objects(block, "estimate_layout", where).items():
            lengths = set()
            for key in ("names", "kinds", "units"):
                values = check.key(layout, key, "a list of strings", f"{where}estimate_layout.{port}.")
                if values is None:
                    raise RunDirectoryError(f"{path}: {where}estimate_layout.{port}.{key}: missing")
                check.strings(values, f"{where}estimate_layout.{port}.{key}")
                lengths.add(len(values))
            if len(lengths) > 1:
                raise RunDirectoryError(f"{path}: {where}estimate_layout.{port}: names, kinds and units of different lengths")
    resolved = check.key(metadata, "resolved_experiment", "an object or null")
    if resolved:
        where = "resolved_experiment."
        for name, plant in check.objects(resolved, "plants", where).items():
            check.key(plant, "robot", "a string or null", f"{where}plants.{name}.")
        plant = check.key(resolved, "plant", "an object or null", where)
        if plant:
            check.key(plant, "robot", "a string or null", f"{where}plant.")
        check.strings(check.key(resolved, "connections", "a list of connections", where) or [], f"{where}connections")
        check.key(resolved, "report", "an object or null", where)


def _report_table(report: dict, path: Path) -> dict:
    """The ``[report]`` table of ``resolved_experiment`` checked as the experiment file's is
    (:class:`cdrm_cosim.loading.experiment.ReportSection`): keys this version does not know are
    ignored (a run written by another version), every other problem is one line."""
    from dataclasses import fields

    from cdrm_cosim.loading.experiment import ReportLoop, ReportSection
    from plant_models.datafiles import ConfigError, from_table

    where = "resolved_experiment.report"
    loops = report.get("loops")
    if not isinstance(loops, list) or not loops or not all(isinstance(loop, dict) for loop in loops):
        found = f"a list of {len(loops)} entries" if isinstance(loops, list) else _kind(loops)
        raise RunDirectoryError(f"{path}: {where}.loops: {found}, expected a non-empty list of objects (the loops)")
    known, known_loop = {f.name for f in fields(ReportSection)}, {f.name for f in fields(ReportLoop)}
    table = {key: value for key, value in report.items() if key in known}
    table["loops"] = [{key: value for key, value in loop.items() if key in known_loop} for loop in loops]
    try:
        from_table(ReportSection, table, path, where)
    except ConfigError as err:
        raise RunDirectoryError(str(err)) from None
    return report


def unfinished_text(metadata: dict, rows: int) -> str:
    """``the run did not finish: status running, N rows``."""
    return f"the run did not finish: status {metadata.get('status')}, {rows} row{'s' if rows != 1 else ''}"


def _resolved_refusal(run_dir: Path, metadata: dict, rows: int | None, needed: str) -> RunDirectoryError:
    path = run_dir / METADATA
    if metadata.get("status") == "running":
        counted = "" if rows is None else f", {rows} row{'s' if rows != 1 else ''} in {RESULTS}"
        return RunDirectoryError(f"{path}: the run did not finish (status running{counted}: killed before it wrote its "
                                 f"final run.json), so it holds no resolved_experiment and no {needed}")
    return RunDirectoryError(f"{path}: no resolved_experiment (status {metadata.get('status')}), so no {needed}")


def resolved_experiment(run_dir: Path | str, metadata: dict, needed: str, rows: int | None = None) -> dict:
    """run.json's ``resolved_experiment``; a one-line refusal naming ``needed`` (what it was
    wanted for) when it is absent — what a killed run leaves."""
    resolved = metadata.get("resolved_experiment")
    if not resolved:
        raise _resolved_refusal(Path(run_dir), metadata, rows, needed)
    return resolved


# --- results.csv --------------------------------------------------------------------------

def read_results(run_dir: Path | str, metadata: dict | None = None):
    """``run_dir/results.csv`` as a DataFrame, and the notes on what was left out: the whole
    rows (a last row cut short by a killed writer is left out, with a note); a
    :class:`RunDirectoryError` for a missing, empty or unreadable file, a header other than
    ``metadata``'s ``columns``, a row with another number of fields than the header, a value
    that is no number, or no row at all."""
    import pandas as pd

    run_dir = check_run_directory(run_dir)
    path = run_dir / RESULTS
    data = _read_bytes(path, "a run writes its header before the first row")
    notes: list[str] = []
    if not data:
        raise RunDirectoryError(f"{path}: empty (not even its header; the run wrote nothing)")
    end = data.rfind(b"\n")
    if end < 0:
        raise RunDirectoryError(f"{path}: its header line is cut short (no line end: the file was cut while its "
                                "header was written)")
    header_end = data.find(b"\n")
    if end + 1 < len(data):  # the last line has no line end: a row cut mid-way (a writer killed, a full disk)
        notes.append(f"{path}: its last row is cut mid-way ({len(data) - end - 1} bytes without a line end, as a "
                     "writer killed while writing leaves it); left out, the whole rows before it used")
    raw, data = data, memoryview(data)[: end + 1]  # the whole lines (no copy of a large file)
    try:
        header_text = bytes(data[:header_end]).decode("utf-8")
    except UnicodeDecodeError as err:
        raise RunDirectoryError(f"{path}: its header is not UTF-8 text (byte {data[err.start]:#04x} at offset "
                                f"{err.start})") from None
    try:
        header = next(csv.reader([header_text.rstrip("\r")]), [])
    except csv.Error as err:
        raise RunDirectoryError(f"{path}: its header is not a CSV line ({err})") from None
    if not header or header[0] != "time":
        raise RunDirectoryError(f"{path}: its header does not start with 'time' (first field {(header or [''])[0]!r}): not "
                                "a run's results")
    columns = (metadata or {}).get("columns")
    if columns is not None and header != columns:
        raise RunDirectoryError(f"{path}: its header does not match {run_dir / METADATA}'s columns "
                                f"({_first_difference(header, columns)}): not this run's results")
    if len(set(header)) != len(header):
        twice = next(c for c in header if header.count(c) > 1)
        raise RunDirectoryError(f"{path}: column {twice!r} appears twice in its header")
    body = data[header_end + 1:]
    rows = raw.count(b"\n", header_end + 1, end + 1)
    if raw.count(b",", header_end + 1, end + 1) != rows * (len(header) - 1):  # a row with other fields than the header
        _check_fields(path, body, len(header))
    if rows == 0:
        status = (metadata or {}).get("status")
        said = f"; run.json: status {status}" if status else ""
        reason = (metadata or {}).get("reason")
        said += f" ({reason})" if reason else ""
        raise RunDirectoryError(f"{path}: no rows, only its header (the run recorded nothing{said})")
    try:
        table = pd.read_csv(io.BytesIO(data))
    except (pd.errors.ParserError, UnicodeDecodeError, ValueError) as err:
        raise RunDirectoryError(f"{path}: not readable as CSV ({str(err).splitlines()[0]})") from None
    for column in table.columns:
        if table[column].dtype.kind not in "fiu":
            values = pd.to_numeric(table[column], errors="coerce")
            bad = int(values.isna().to_numpy().nonzero()[0][0]) if values.isna().any() else 0
            raise RunDirectoryError(f"{path}: line {bad + 2}, column {column!r}: {str(table[column].iloc[bad])!r} "
                                    "is not a number (a damaged file)")
    if len(table) != rows:  # pandas skips empty lines
        _check_fields(path, body, len(header))
    table.columns = header  # exactly the written names (pandas would rename a repeated one)
    recorded = (metadata or {}).get("rows")
    if recorded is not None and (metadata or {}).get("status") != "running" and recorded != rows:
        notes.append(f"{path}: {rows} whole row{'s' if rows != 1 else ''}, {'fewer' if rows < recorded else 'more'} "
                     f"than the {recorded} that run.json (status {metadata.get('status')}) counts: the file was changed "
                     "after the run; drawn from the rows there")
    return table, notes


def _check_fields(path: Path, body, fields: int) -> int:
    """The number of rows in ``body`` (whole lines after the header); a RunDirectoryError for
    an empty line or one with another number of fields than the header (rows hold numbers
    only: no quoted field, so every comma separates two)."""
    import numpy as np

    chars = np.frombuffer(body, dtype=np.uint8)
    ends = np.flatnonzero(chars == ord("\n"))
    if not ends.size:
        return 0
    starts = np.concatenate(([0], ends[:-1] + 1))
    before = np.searchsorted(np.flatnonzero(chars == ord(",")), ends)  # the commas before each line end
    commas = np.diff(before, prepend=0)
    commas[ends == starts] = -1  # an empty line
    bad = np.flatnonzero(commas != fields - 1)
    if bad.size:
        line, found = int(bad[0]) + 2, int(commas[bad[0]])
        if found < 0:
            raise RunDirectoryError(f"{path}: line {line} is empty (a damaged file)")
        raise RunDirectoryError(f"{path}: line {line} has {found + 1} fields, its header {fields} (a damaged file)")
    return int(ends.size)


def _first_difference(header: list[str], columns: list[str]) -> str:
    for i, (a, b) in enumerate(zip(header, columns)):
        if a != b:
            return f"column {i + 1} is {a!r} here, {b!r} in run.json"
    return f"{len(header)} columns here, {len(columns)} in run.json"


@dataclass
class RunDirectory:
    """A run directory read back: ``run.json`` (checked), ``results.csv`` (its whole rows)
    and the notes on what is missing or was left out (one line each)."""

    path: Path
    metadata: dict
    table: Any  # pandas.DataFrame
    notes: list[str] = field(default_factory=list)

    @property
    def rows(self) -> int:
        return len(self.table)

    @property
    def finished(self) -> bool:
        """Whether the run wrote its final run.json (a killed run leaves ``running``)."""
        return self.metadata.get("status") != "running"

    def resolved_experiment(self, needed: str) -> dict:
        return resolved_experiment(self.path, self.metadata, needed, self.rows)

    @cached_property
    def report(self) -> dict:
        """The ``[report]`` table, checked, with every signal it names present in results.csv;
        a one-line refusal naming the file otherwise."""
        report = self.resolved_experiment("[report] table to report on").get("report")
        if not report:
            raise RunDirectoryError(f"{self.path / METADATA}: its experiment has no [report] table (nothing to report "
                                    f"on; `cdrm-cosim plot {self.path}` draws its signals)")
        report = _report_table(report, self.path / METADATA)
        header = list(self.table.columns)
        named = [("reference", report["reference"]), ("torque_model", report.get("torque_model")),
                 ("torque_plant", report.get("torque_plant"))]
        for i, loop in enumerate(report["loops"]):
            named += [(f"loops[{i}].{key}", loop.get(key)) for key in
                      ("joint", "tension", "motor_torque", "theta", "infeasible", "tilt")]
            named += [(f"loops[{i}].estimates[{j}]", signal) for j, signal in enumerate(loop.get("estimates") or ())]
        for key, signal in named:
            if signal and not any(c == signal or c.startswith(f"{signal}[") for c in header):
                raise RunDirectoryError(f"{self.path / RESULTS}: no column of {signal!r}, which run.json's "
                                        f"resolved_experiment.report.{key} names")
        return report


def load_run(run_dir: Path | str) -> RunDirectory:
    """The run directory read and checked (see the module docstring): a
    :class:`RunDirectoryError` when it cannot be read as a run, else the run with its notes."""
    run_dir = check_run_directory(run_dir)
    metadata = read_run_json(run_dir)
    table, notes = read_results(run_dir, metadata)
    if metadata.get("status") == "running":
        notes.insert(0, f"{run_dir / METADATA}: {unfinished_text(metadata, len(table))} (killed before it wrote its "
                        "final run.json)")
    return RunDirectory(path=run_dir, metadata=metadata, table=table, notes=notes)
