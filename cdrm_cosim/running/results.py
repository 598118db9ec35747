"""Result files written while a run goes: every row reaches the disk as it is produced, so a
failed or interrupted run keeps what it computed; and the one rule for output paths: a file
named after an experiment, block or run is only ever written inside the directory chosen for
it (:func:`inside`)."""

from __future__ import annotations

import contextlib
import json
import math
import os
import stat
import tempfile
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from cdrm_cosim.errors import UsageError


class OutputError(UsageError):
    """An output path that cannot be used (outside its directory, not a directory, not
    writable, a full disk): one line, exit code 2."""


def inside(root: Path, name: str, what: str) -> Path:
    """``root / name`` for a ``name`` made from an experiment, block or run name; an
    :class:`OutputError` unless it is one plain path component that resolves inside ``root``
    (no separator, no ``..``, no symbolic link leading out)."""
    text = str(name)
    if (not text or text in (".", "..") or "/" in text or "\\" in text or "\0" in text
            or any(ord(c) < 32 for c in text)):
        raise OutputError(f"{what} {text!r}: not usable as a file name inside {root} (refused: it could leave the directory)")
    path = Path(root) / text
    base = Path(root).resolve()
    resolved = path.resolve()
    if resolved.parent != base:
        raise OutputError(f"{what} {text!r}: {path} resolves to {resolved}, outside {base} (refused)")
    return path


def _describe(path: Path) -> str:
    mode = path.stat().st_mode
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a pipe"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a file"


def _probe(directory: Path) -> None:
    """Create and remove one temporary file in ``directory`` (a real write, as numba does;
    ``os.access`` says yes to root on a read-only file system)."""
    tempfile.TemporaryFile(dir=directory).close()


def check_directory(path: Path, flag: str) -> None:
    """``path`` can be used as an output directory: it is one, or can be created, and a file
    can be written in it. Creates nothing; an :class:`OutputError` otherwise."""
    path = Path(path)
    if path.exists():
        if not path.is_dir():
            raise OutputError(f"{flag}: {path} is {_describe(path)}, not a directory")
        existing = path
    else:
        existing = path.parent
        while not existing.exists() and existing != existing.parent:
            existing = existing.parent
        if not existing.is_dir():
            raise OutputError(f"{flag}: cannot create {path}: {existing} is {_describe(existing)}, not a directory")
    try:
        _probe(existing)
    except OSError as err:
        action = "write in" if existing == path else f"create {path} in"
        raise OutputError(f"{flag}: cannot {action} {existing}: {err.strerror or err}") from None


def check_file_target(path: Path, flag: str) -> None:
    """``path`` can be written as a regular file (it is one or does not exist yet, and its
    directory can be used)."""
    path = Path(path)
    if path.exists() and not path.is_file():
        raise OutputError(f"{flag}: {path} is {'a directory' if path.is_dir() else _describe(path)}, not a regular file")
    check_directory(path.parent if str(path.parent) else Path("."), flag)


#: the key that lists, in strict JSON output, the keys whose values were non-finite
NON_FINITE_KEY = "non_finite"


def _key(prefix: str, key: object) -> str:
    return f"{prefix}.{key}" if prefix else str(key)


def finite_json(data: Any) -> tuple[Any, list[str]]:
    """``data`` with every non-finite float (inf, -inf, NaN; numpy scalars and arrays too)
    replaced by None, and the dotted keys that held one (list positions left out, each key
    once, in order): what strict JSON can hold. Tuples and arrays become lists."""
    found: dict[str, None] = {}

    def clean(value: Any, where: str) -> Any:
        if isinstance(value, dict):
            return {k: clean(v, _key(where, k)) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v, where) for v in value]
        if isinstance(value, np.ndarray):
            return [clean(v, where) for v in value.tolist()]
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
        if isinstance(value, np.integer):
            return int(value)
        if isinstance(value, (float, np.floating)):
            if not math.isfinite(float(value)):
                found[where or "(top level)"] = None
                return None
            return float(value)
        return value

    return clean(data, ""), list(found)


def strict_json(data: Any, indent: int | None = 2) -> str:
    """``data`` as strict JSON text (RFC 8259: no NaN or Infinity, which ``json.dumps`` would
    write and Node's ``JSON.parse`` refuses): a non-finite number is written as null, and a
    ``non_finite`` list names the keys that held one — in the top-level object, or, for a
    top-level list, in each object of it that held one. Other objects are written as text."""
    if isinstance(data, list):
        cleaned = []
        for item in data:
            item, keys = finite_json(item)
            if keys and isinstance(item, dict):
                item = {**item, NON_FINITE_KEY: keys}
            cleaned.append(item)
    else:
        cleaned, keys = finite_json(data)
        if keys and isinstance(cleaned, dict):
            cleaned = {**cleaned, NON_FINITE_KEY: keys}
    return json.dumps(cleaned, indent=indent, allow_nan=False, default=str)


def write_atomic(path: Path, content: bytes | str) -> None:
    """Write ``content`` beside ``path`` (``NAME.tmp``) and rename it over ``path``: a reader
    never sees a half-written file, and a process killed while writing leaves none under
    ``path`` (text: UTF-8). A ``path`` that is a symbolic link, or exists and is no regular
    file (a device, a pipe), is written through, never replaced."""
    path = Path(path)
    data = content.encode("utf-8") if isinstance(content, str) else content
    if path.is_symlink() or (path.exists() and not path.is_file()):
        path.write_bytes(data)
        return
    temporary = path.with_name(path.name + ".tmp")
    try:
        with open(temporary, "wb") as file:
            file.write(data)
        os.replace(temporary, path)
    except OSError as err:  # named after the file asked for (a full disk, a read-only folder)
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise OSError(err.errno, err.strerror, str(path)) from None


def write_json_atomic(path: Path, data: dict) -> None:
    """``data`` as strict JSON (:func:`strict_json`) written by :func:`write_atomic`."""
    write_atomic(path, strict_json(data) + "\n")


def csv_line(fields: Sequence[str]) -> str:
    """One CSV line without its line end: a field is quoted (RFC 4180, quotes doubled) when it
    holds a comma, a quote, a line break or leading/trailing space; plain names stay bare."""
    def field(text: str) -> str:
        if any(c in text for c in ',"\r\n') or text != text.strip():
            return '"' + text.replace('"', '""') + '"'
        return text

    return ",".join(field(str(f)) for f in fields)


class CsvStream:
    """A CSV file with a header line, flushed after every row. Values are written as the
    shortest text that round-trips each float exactly, so equal runs give identical bytes.
    When a write fails (a full disk), the file is cut back to its last whole row."""

    def __init__(self, path: Path, header: Sequence[str]):
        self.path = Path(path)
        self.header = list(header)
        self._file = None
        self._size = 0  #: bytes of the whole rows written so far (the text is ASCII)

    def __enter__(self) -> "CsvStream":
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", encoding="utf-8", newline="\n")
        line = csv_line(self.header) + "\n"
        self._file.write(line)
        self._file.flush()
        self._size = len(line.encode("utf-8"))
        return self

    def write_row(self, values: Iterable[float]) -> None:
        """Write one row (floats, or a numpy array) and flush it to the file."""
        # an array of float64 lists as Python floats already (a fifth of the time saved)
        floats = values.astype(float, copy=False).tolist() if isinstance(values, np.ndarray) else map(float, values)
        line = ",".join(map(repr, floats)) + "\n"
        self._file.write(line)
        self._file.flush()
        self._size += len(line)

    def __exit__(self, exc_type, exc, _tb) -> None:
        try:
            self._file.close()
        except OSError:
            if exc_type is None:
                raise
        finally:
            if exc_type is not None and issubclass(exc_type, OSError):
                try:  # a failed write may have left part of a row: keep the whole rows only
                    os.truncate(self.path, self._size)
                except OSError:
                    pass
