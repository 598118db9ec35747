"""Typed, validated loading of TOML data files (robot files and experiment files).

A file section maps onto a frozen dataclass. Each field's type is checked (``float`` accepts
integers, ``int`` refuses booleans and floats, ``tuple[float, ...]`` is a list of numbers) and
its ``metadata`` may carry a ``check`` — a function returning an error reason or ``None``.
Every failure raises :class:`ConfigError`, whose message is one line:
``FILE: KEY: reason`` (KEY dotted, e.g. ``inertia.link_mass``).
"""

from __future__ import annotations

import dataclasses
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, Callable


class ConfigError(ValueError):
    """A user-caused error in a data file: one line naming file, key and reason."""

    def __init__(self, file: str | Path, key: str, reason: str):
        self.file = str(file)
        self.key = key
        self.reason = reason
        where = f"{self.file}: {key}: " if key else f"{self.file}: "
        super().__init__(where + reason)


class ParameterError(ValueError):
    """A cross-field error raised by a parameter dataclass's ``__post_init__``: ``key``
    (relative to the table being read) and ``reason``; :func:`from_table` turns it into a
    :class:`ConfigError` naming the file."""

    def __init__(self, key: str, reason: str):
        self.key = key
        self.reason = reason
        super().__init__(f"{key}: {reason}")


Check = Callable[[Any], str | None]


def positive(value: Any) -> str | None:
    """Reject values that are not strictly positive (element-wise for sequences)."""
    values = value if isinstance(value, tuple) else (value,)
    return None if all(v > 0 for v in values) else f"must be > 0, got {value!r}"


def non_negative(value: Any) -> str | None:
    """Reject negative values (element-wise for sequences)."""
    values = value if isinstance(value, tuple) else (value,)
    return None if all(v >= 0 for v in values) else f"must be >= 0, got {value!r}"


def length(n: int) -> Check:
    """A check that a sequence has exactly ``n`` entries."""

    def check(value: Any) -> str | None:
        return None if len(value) == n else f"must have {n} entries, got {len(value)}"

    return check


def checked(check: Check, **kwargs: Any) -> Any:
    """A dataclass field carrying a value check (``kwargs`` go to :func:`dataclasses.field`)."""
    return dataclasses.field(metadata={"check": check}, **kwargs)


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file; a missing file or a syntax error becomes a :class:`ConfigError`."""
    try:
        with open(path, "rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError:
        raise ConfigError(path, "", "file not found") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(path, "", f"invalid TOML: {err}") from None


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
        if not isinstance(value, list):
            raise ConfigError(file, key, f"must be {_type_name(tp)}, got {type(value).__name__}")
        item_type = typing.get_args(tp)[0]
        return tuple(_convert(v, item_type, file, f"{key}[{i}]") for i, v in enumerate(value))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(file, key, f"must be a number, got {type(value).__name__} {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(file, key, f"must be an integer, got {type(value).__name__} {value!r}")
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
    base_path = resolve(base_name, path.parent)
    if base_path.resolve() in chain or base_path.resolve() == path.resolve():
        raise ConfigError(path, "extends", f"cycle through {base_name!r}")
    if not base_path.exists():
        raise ConfigError(path, "extends", f"{base_name!r} not found")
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
