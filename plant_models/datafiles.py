"""Typed, validated loading of TOML data files (robot files and experiment files).

A file section maps onto a frozen dataclass. Each field's type is checked (``float`` accepts
integers, ``int`` refuses booleans and floats, ``tuple[float, ...]`` is a list of numbers) and
its ``metadata`` may carry a ``check`` — a function returning an error reason or ``None``.
Every failure raises :class:`ConfigError`, whose message is one line:
``FILE: KEY: reason`` (KEY dotted, e.g. ``inertia.link_mass``), at most
:data:`MAX_MESSAGE` characters (long keys and values are cut, line breaks escaped).

Every number must be finite: a ``float`` field (also inside lists and tables) refuses
``inf`` and ``nan`` by default (:func:`finite`). Ranges are declared per field, e.g.
``checked(positive, at_most(1e3))``. Files are read only when they are regular files of at
most :data:`MAX_FILE_BYTES`, UTF-8 text and nested at most :data:`MAX_DEPTH` levels deep.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import stat
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, Callable


#: the longest ConfigError message (characters); ``error: `` in front still fits 300
MAX_MESSAGE = 290
#: the largest data file read (bytes)
MAX_FILE_BYTES = 1_000_000
#: the deepest nesting of tables and lists in a data file
MAX_DEPTH = 32
#: names of experiments, blocks, plants and robots: they become paths and CSV column names
NAME_PATTERN = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]{0,63}$")

_LINE_BREAKS = re.compile(r"[\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029]")


def _one_line(text: str) -> str:
    """``text`` with every line break escaped (``\\n``), so a message stays one line."""
    return _LINE_BREAKS.sub(lambda m: repr(m.group())[1:-1], text)


def _cut(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[: max(limit - 1, 0)] + "…"


def shown(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters, for error messages."""
    return _cut(_one_line(repr(value)), limit)


class ConfigError(ValueError):
    """A user-caused error in a data file: one line naming file, key and reason, at most
    :data:`MAX_MESSAGE` characters (``file``, ``key`` and ``reason`` keep the full texts)."""

    def __init__(self, file: str | Path, key: str, reason: str):
        self.file = str(file)
        self.key = key
        self.reason = reason
        file_text = _one_line(self.file)
        if len(file_text) > 120:
            file_text = "…" + file_text[-119:]
        key_text = _cut(_one_line(str(key)), 80)
        where = f"{file_text}: {key_text}: " if key else f"{file_text}: "
        super().__init__(where + _cut(_one_line(str(reason)), MAX_MESSAGE - len(where)))


class ParameterError(ValueError):
    """A cross-field error raised by a parameter dataclass's ``__post_init__``: ``key``
    (relative to the table being read) and ``reason``; :func:`from_table` turns it into a
    :class:`ConfigError` naming the file."""

    def __init__(self, key: str, reason: str):
        self.key = key
        self.reason = reason
        super().__init__(f"{key}: {reason}")


Check = Callable[[Any], str | None]


def _values(value: Any) -> tuple:
    return value if isinstance(value, tuple) else (value,)


def finite(value: Any) -> str | None:
    """Reject inf and NaN (element-wise for sequences); every ``float`` field has this check."""
    return None if all(math.isfinite(v) for v in _values(value)) else f"must be finite, got {shown(value)}"


def positive(value: Any) -> str | None:
    """Reject values that are not strictly positive (element-wise for sequences)."""
    return None if all(v > 0 for v in _values(value)) else f"must be > 0, got {shown(value)}"


def non_negative(value: Any) -> str | None:
    """Reject negative values (element-wise for sequences)."""
    return None if all(v >= 0 for v in _values(value)) else f"must be >= 0, got {shown(value)}"


def at_most(limit: float, unit: str = "") -> Check:
    """A check that every value is <= ``limit`` (``unit`` only for the message)."""

    def check(value: Any) -> str | None:
        return None if all(v <= limit for v in _values(value)) else f"must be <= {limit:g}{unit}, got {shown(value)}"

    return check


def at_least(limit: float, unit: str = "") -> Check:
    """A check that every value is >= ``limit``."""

    def check(value: Any) -> str | None:
        return None if all(v >= limit for v in _values(value)) else f"must be >= {limit:g}{unit}, got {shown(value)}"

    return check


def magnitude(limit: float, unit: str = "") -> Check:
    """A check that every value lies within ±``limit``."""

    def check(value: Any) -> str | None:
        ok = all(-limit <= v <= limit for v in _values(value))
        return None if ok else f"must be within ±{limit:g}{unit}, got {shown(value)}"

    return check


def valid_name(value: Any) -> str | None:
    """A name that may become a file name or a CSV column: ``^[A-Za-z_][A-Za-z0-9_-]{0,63}$``."""
    if isinstance(value, str) and NAME_PATTERN.fullmatch(value):
        return None
    return f"must be a name of 1-64 characters: a letter or '_', then letters, digits, '_' or '-'; got {shown(value, 40)}"


def length(n: int) -> Check:
    """A check that a sequence has exactly ``n`` entries."""

    def check(value: Any) -> str | None:
        return None if len(value) == n else f"must have {n} entries, got {len(value)}"

    return check


def _all_of(checks: tuple[Check, ...]) -> Check:
    def check(value: Any) -> str | None:
        for one in checks:
            reason = one(value)
            if reason:
                return reason
        return None

    return check


def checked(*checks: Check, keys: Check | None = None, **kwargs: Any) -> Any:
    """A dataclass field carrying value checks, applied in order (the first failing one is
    the error); ``keys`` checks every key of a table field before its values are read;
    ``kwargs`` go to :func:`dataclasses.field`."""
    metadata: dict[str, Any] = {}
    if checks:
        metadata["check"] = checks[0] if len(checks) == 1 else _all_of(checks)
    if keys is not None:
        metadata["keys"] = keys
    return dataclasses.field(metadata=metadata, **kwargs)


def read_text_file(path: Path, what: str = "file") -> str:
    """The text of a regular UTF-8 file of at most :data:`MAX_FILE_BYTES`; anything else (a
    directory, a device, a FIFO, an unreadable, oversized, binary or UTF-16 file) is a
    :class:`ConfigError`."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise ConfigError(path, "", f"{what} not found") from None
    except OSError as err:
        raise ConfigError(path, "", f"cannot read: {err.strerror or err}") from None
    if stat.S_ISDIR(info.st_mode):
        raise ConfigError(path, "", f"is a directory, not a {what}")
    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(path, "", f"not a regular file (a device, FIFO or socket), not a {what}")
    if info.st_size > MAX_FILE_BYTES:
        raise ConfigError(path, "", f"{info.st_size} bytes; a {what} may have at most {MAX_FILE_BYTES} bytes")
    try:
        with open(path, "rb") as handle:
            data = handle.read(MAX_FILE_BYTES + 1)
    except OSError as err:
        raise ConfigError(path, "", f"cannot read: {err.strerror or err}") from None
    if len(data) > MAX_FILE_BYTES:
        raise ConfigError(path, "", f"a {what} may have at most {MAX_FILE_BYTES} bytes")
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ConfigError(path, "", "UTF-16 text; save the file as UTF-8")
    if b"\x00" in data:
        raise ConfigError(path, "", "a binary file (it has NUL bytes), not UTF-8 text")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(path, "", f"not UTF-8 text (byte 0x{data[err.start]:02x} at offset {err.start})") from None
    return text.removeprefix("\ufeff")


def _depth(value: Any) -> int:
    """How deeply tables and lists nest in ``value`` (iteratively: no recursion limit)."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        item, level = stack.pop()
        if isinstance(item, dict):
            children = item.values()
        elif isinstance(item, list):
            children = item
        else:
            continue
        deepest = max(deepest, level + 1)
        if deepest > MAX_DEPTH:
            return deepest
        stack.extend((child, level + 1) for child in children)
    return deepest


def parse_toml(text: str, path: Path) -> dict[str, Any]:
    """Parse TOML text; a syntax error or too deep nesting becomes a :class:`ConfigError`."""
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(path, "", f"invalid TOML: {err}") from None
    except RecursionError:
        raise ConfigError(path, "", f"invalid TOML: nested deeper than {MAX_DEPTH} levels") from None
    if _depth(table) > MAX_DEPTH:
        raise ConfigError(path, "", f"tables and lists nested deeper than {MAX_DEPTH} levels")
    return table


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file (see :func:`read_text_file`); any problem is a :class:`ConfigError`."""
    return parse_toml(read_text_file(path, "TOML file"), path)


def _type_name(tp: Any) -> str:
    if typing.get_origin(tp) is tuple:
        return "a list of numbers"
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false"}.get(
        tp, getattr(tp, "__name__", str(tp))
    )


def _convert(value: Any, tp: Any, file: Path, key: str) -> Any:
    """Check ``value`` against the annotation ``tp`` and return it in canonical form."""
    if tp is Any:
        return value
    origin = typing.get_origin(tp)
    if origin is typing.Union or origin is types.UnionType:
        options = [t for t in typing.get_args(tp) if t is not type(None)]
        if value is None and len(options) < len(typing.get_args(tp)):
            return None
        return _convert(value, options[0], file, key)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(file, key, f"must be a table, got {type(value).__name__}")
        return from_table(tp, value, file, key)
    if tp is dict:
        if not isinstance(value, dict):
            raise ConfigError(file, key, f"must be a table, got {type(value).__name__}")
        return value
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(file, key, f"must be a table, got {type(value).__name__}")
        _key_type, item_type = typing.get_args(tp)
        return {name: _convert(item, item_type, file, f"{key}.{name}") for name, item in value.items()}
    if origin is tuple:
        if isinstance(value, (int, float)) and not isinstance(value, bool):  # K_p = 150 for K_p = [150]
            raise ConfigError(file, key, f"must be {_type_name(tp)}, got the number {shown(value)}: write "
                                         f"[{shown(value)}] (a list of one; where a block broadcasts, for every element)")
        if not isinstance(value, list):
            raise ConfigError(file, key, f"must be {_type_name(tp)}, got {type(value).__name__}")
        item_type = typing.get_args(tp)[0]
        return tuple(_convert(v, item_type, file, f"{key}[{i}]") for i, v in enumerate(value))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(file, key, f"must be a number, got {type(value).__name__} {shown(value)}")
        if not math.isfinite(value):
            raise ConfigError(file, key, finite(value))
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(file, key, f"must be an integer, got {type(value).__name__} {shown(value)}")
        return value
    if tp is str or tp is bool:
        if not isinstance(value, tp):
            raise ConfigError(file, key, f"must be {_type_name(tp)}, got {type(value).__name__}")
        return value
    raise TypeError(f"unsupported field type {tp!r} for {key}")  # programming error


def from_table(cls: type, table: dict[str, Any], file: Path, prefix: str = "") -> Any:
    """Build dataclass ``cls`` from a TOML table, raising :class:`ConfigError` on any problem."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    dotted = (lambda name: f"{prefix}.{name}") if prefix else (lambda name: name)
    for name in table:
        if name not in fields:
            known = ", ".join(sorted(fields))
            raise ConfigError(file, dotted(name), f"unknown key (known: {known})")
    values: dict[str, Any] = {}
    for name, field in fields.items():
        key = dotted(name)
        if name not in table:
            if field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
                raise ConfigError(file, key, "missing required key")
            continue
        key_check = field.metadata.get("keys")
        if key_check is not None and isinstance(table[name], dict):
            for item in table[name]:
                reason = key_check(item)
                if reason:
                    raise ConfigError(file, f"{key}.{item}", reason)
        value = _convert(table[name], hints[name], file, key)
        check = field.metadata.get("check")
        if check is not None and value is not None:
            reason = check(value)
            if reason:
                raise ConfigError(file, key, reason)
        values[name] = value
    try:
        return cls(**values)
    except ParameterError as err:
        raise ConfigError(file, dotted(err.key), err.reason) from None


def read_toml_extending(path: Path, resolve: Callable[[str, Path], Path], chain: tuple[Path, ...] = ()) -> dict[str, Any]:
    """Read a TOML file whose top-level ``extends = "NAME"`` takes every value from the file
    ``resolve(NAME, directory of path)`` and overrides what this file sets (recursively)."""
    table = read_toml(path)
    base_name = table.pop("extends", None)
    if base_name is None:
        return table
    if not isinstance(base_name, str):
        raise ConfigError(path, "extends", "must be a name or path (a string)")
    if len(chain) >= MAX_DEPTH:
        raise ConfigError(path, "extends", f"more than {MAX_DEPTH} files extend one another")
    try:
        base_path = resolve(base_name, path.parent)
        resolved = base_path.resolve()
        exists = base_path.exists()
    except (OSError, ValueError) as err:  # a name with a NUL byte, a too long path
        raise ConfigError(path, "extends", f"cannot use {shown(base_name)}: {err}") from None
    if resolved in chain or resolved == path.resolve():
        raise ConfigError(path, "extends", f"cycle through {shown(base_name)}")
    if not exists:
        raise ConfigError(path, "extends", f"{shown(base_name)} not found")
    if not base_path.is_file():
        raise ConfigError(path, "extends", f"{shown(base_name)} is not a regular file")
    return deep_merge(read_toml_extending(base_path, resolve, chain + (path.resolve(),)), table)


def deep_merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """Return ``base`` updated by ``override``, merging nested tables key by key."""
    merged = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = deep_merge(merged[key], value)
        else:
            merged[key] = value
    return merged
