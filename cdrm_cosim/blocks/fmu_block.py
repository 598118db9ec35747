"""FMI 2.0 and FMI 3.0 co-simulation FMUs as blocks, through fmpy's FMU2Slave / FMU3Slave.

Any FMI 2.0 CS FMU works (the generated plants or a third-party tool's), and FMI 3.0 CS FMUs,
as a non-feed-through block; an FMI 2.0 FMU whose outputs at t depend on its inputs at t (the
generic blocks' FMU forms) as a feed-through :class:`FeedthroughFmuBlock`.
Scalar variables named ``x[1]..x[n]`` form one array port ``x`` of size n; an FMI 3.0 array
variable (fixed ``<Dimension start=...>``) is one port of as many elements (row-major), set and
read with one value reference. Ports are float64 arrays whatever the FMI type:

* Real / Float64 variables are the port values; for an FMU whose inputs and outputs are all
  Real the value references and value buffers are preallocated ctypes arrays over the port
  buffers, so a step costs one fmi2SetReal, one fmi2DoStep and one fmi2GetReal (the fast path);
* Integer and Enumeration (FMI 3.0: Int32) inputs get the port value rounded half away from
  zero (2.5 → 3, -2.5 → -3; NaN, ±Inf or beyond the int32 range → FmuError); Boolean inputs
  are true when the value is nonzero (NaN → FmuError); Integer/Enumeration/Boolean outputs
  are recorded as numbers (false/true → 0.0/1.0). FMUs with such ports take one set/get call
  per FMI type and step.

Start values (``start = {name = value}``) use the variable's own FMI call (fmi2SetReal /
SetInteger / SetBoolean / SetString, FMI 3.0 fmi3SetFloat64 / Int32 / Boolean / String),
before initialisation mode; a start value on an input also becomes the input's value until a
connection writes it (an unconnected input keeps it; without one the modelDescription's
start). An FMU that asks to stop (fmi2DoStep → fmi2Discard with fmi2Terminated true, FMI 3.0
``terminateSimulation``) raises :class:`cdrm_cosim.errors.StopRequested`. String and Binary
inputs/outputs are not ports (``unported``), set by start values only; FMI 3.0 Float32,
Int8..UInt64 and Enumeration are ports like the others (range-checked). Start values are
checked against the variable's type, min/max and enumeration items (:class:`StartValueError`).
Everything else unsupported (scheduled execution, clocks, an unzipped folder, an FMU without a
binary for this platform, an archive with an absolute, ``..`` or backslash member) is refused
at load time with a one-line :class:`FmuLoadError`. FMU log messages are collected and
reported when a call fails.
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import re
import shutil
import tempfile
import weakref
import zipfile
from collections import OrderedDict
from ctypes import byref
from pathlib import Path

import numpy as np
from numba import njit
from fmpy import extract, platform, platform_tuple, read_model_description, sharedLibraryExtension
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    printLogMessage,
)

from cdrm_cosim.blocks.base import Block, Port
from cdrm_cosim.blocks.compiled import DT, Address, CompiledStep, T, fmi_do_step_call, fmi_values_call
from cdrm_cosim.errors import StopRequested

_ELEMENT = re.compile(r"^(?P<base>.+)\[(?P<index>\d+)\]$")

#: fmi2StatusKind values
_FMI2_LAST_SUCCESSFUL_TIME, _FMI2_TERMINATED = 2, 3


class FmuError(RuntimeError):
    """An FMU call failed; the message includes the FMU's own log lines."""


class FmuLoadError(ValueError):
    """The file is not a usable FMI 2.0 / 3.0 co-simulation FMU (one-line message)."""


class StartValueError(FmuLoadError):
    """A start value does not fit its variable (type, range, items): ``variable`` and the
    ``reason`` alone, for a message keyed by the start value."""

    def __init__(self, message: str, variable: str, reason: str):
        super().__init__(message)
        self.variable, self.reason = variable, reason


class _LogRouter:
    """The process's one fmi2 logger. fmpy's native proxy (which formats the variadic
    message) forwards to a single, process-wide target, so every FMU instance logs here and
    the router hands each message to the captures listening for that instance."""

    def __init__(self) -> None:
        from fmpy import calloc, free
        from fmpy.logging import addLoggerProxy

        self.captures: "weakref.WeakSet[LogCapture]" = weakref.WeakSet()
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self.callbacks))

    def _log(self, env, instance, status, category, message) -> None:
        name = instance.decode(errors="replace") if instance else ""
        text = message.decode(errors="replace")
        claimed = False
        for capture in list(self.captures):
            if capture.instance is None or capture.instance == name:
                capture.messages.append(text)
                claimed = True
        if not claimed:  # an FMU nobody listens to (e.g. a plain fmpy FMU2Slave): print, as fmpy does
            printLogMessage(env, instance, status, category, message)


_ROUTER: _LogRouter | None = None


class LogCapture:
    """The messages of one FMU instance (or of all, with ``instance=None``); pass
    ``callbacks`` to fmi2Instantiate."""

    def __init__(self, instance: str | None = None) -> None:
        global _ROUTER
        if _ROUTER is None:
            _ROUTER = _LogRouter()
        self.instance = instance
        self.messages: list[str] = []
        self.callbacks = _ROUTER.callbacks
        _ROUTER.captures.add(self)

    def last(self, n: int = 3) -> str:
        """The last ``n`` messages on one line."""
        return "; ".join(self.messages[-n:])

    def text(self) -> str:
        """Every message, one per line."""
        return "\n".join(self.messages)


def _port_unit(variables) -> str:
    """A port's unit: its scalars' common unit, or one per element separated by commas."""
    units = [v.unit or "" for v in variables]
    return units[0] if len(set(units)) == 1 else ",".join(units)


def _array_size(variable) -> int:
    """Number of elements of a variable: 1 for a scalar, the product of an FMI 3.0 array's
    dimensions: fixed ones, or a structural parameter's start value (configuration mode is
    never entered, so the parameter keeps it); FmuLoadError for a size it does not give."""
    size = 1
    for dimension in variable.dimensions or ():
        start = dimension.start
        if start is None and dimension.variable is not None:
            start = dimension.variable.start
        try:
            size *= int(start)
        except (TypeError, ValueError):
            raise FmuLoadError(f"array variable {variable.name!r} is sized by a structural parameter without a "
                               "start value, not supported") from None
    return size


def group_ports(variables) -> "OrderedDict[str, list]":
    """Map port name → variables in element order, ports in declaration order (``x[1]..x[n]``
    → port ``x``; an FMI 3.0 array variable of n elements → a port of its name holding the
    variable n times)."""
    groups: "OrderedDict[str, dict[int, object] | list]" = OrderedDict()
    for variable in variables:
        if getattr(variable, "dimensions", None):
            if variable.name in groups:
                raise FmuLoadError(f"variables {variable.name}[...] clash with the array variable {variable.name!r}")
            groups[variable.name] = [variable] * _array_size(variable)
            continue
        match = _ELEMENT.match(variable.name)
        base, index = (match["base"], int(match["index"])) if match else (variable.name, 1)
        elements = groups.setdefault(base, {})
        if isinstance(elements, list):
            raise FmuLoadError(f"variables {base}[...] clash with the array variable {base!r}")
        elements[index] = variable
    ports = OrderedDict()
    for base, elements in groups.items():
        if isinstance(elements, list):
            ports[base] = elements
            continue
        if sorted(elements) != list(range(1, len(elements) + 1)):
            raise FmuLoadError(f"variables {base}[...] are not numbered 1..{len(elements)}")
        ports[base] = [elements[i] for i in range(1, len(elements) + 1)]
    return ports


class _References:
    """Preallocated value references of Real variables and a pointer to their values."""

    def __init__(self, references: list[int], values: np.ndarray):
        self.size = len(references)
        self.references = (ctypes.c_uint * self.size)(*references)
        self.values = values
        self.pointer = values.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


#: FMI type -> (kind of port value, setter, getter, ctypes type of the values)
_FMI2_TYPES = {
    "Real": ("real", "fmi2SetReal", "fmi2GetReal", ctypes.c_double),
    "Integer": ("integer", "fmi2SetInteger", "fmi2GetInteger", ctypes.c_int),
    "Enumeration": ("integer", "fmi2SetInteger", "fmi2GetInteger", ctypes.c_int),
    "Boolean": ("boolean", "fmi2SetBoolean", "fmi2GetBoolean", ctypes.c_int),
    "String": ("string", "fmi2SetString", "fmi2GetString", ctypes.c_char_p),
}
_FMI3_TYPES = {
    "Float64": ("real", "fmi3SetFloat64", "fmi3GetFloat64", ctypes.c_double),
    "Float32": ("real", "fmi3SetFloat32", "fmi3GetFloat32", ctypes.c_float),
    **{f"{sign}Int{bits}": ("integer", f"fmi3Set{sign}Int{bits}", f"fmi3Get{sign}Int{bits}",
                            getattr(ctypes, f"c_{sign.lower()}int{bits}"))
       for sign in ("", "U") for bits in (8, 16, 32, 64)},
    "Enumeration": ("integer", "fmi3SetInt64", "fmi3GetInt64", ctypes.c_int64),  # FMI 3.0: Int64 calls
    "Boolean": ("boolean", "fmi3SetBoolean", "fmi3GetBoolean", ctypes.c_bool),
    "String": ("string", "fmi3SetString", "fmi3GetString", ctypes.c_char_p),
    "Binary": ("binary", "fmi3SetBinary", "fmi3GetBinary", None),
}
_NUMPY = {ctypes.c_double: np.float64, ctypes.c_float: np.float32, ctypes.c_bool: np.bool_,
          **{getattr(ctypes, f"c_{s}int{b}"): np.dtype(f"{s}int{b}").type for s in ("", "u") for b in (8, 16, 32, 64)}}
#: kinds that are start values only, never ports (not numbers: a String or Binary port is left
#: unconnected and unrecorded, never the reason to refuse the FMU)
_NOT_PORTS = ("string", "binary")
#: the range of each integer type (FMI 2.0 Integer and Enumeration: int32)
_INT_RANGES = {**{f"{s}Int{b}": ((-(2 ** (b - 1)), 2 ** (b - 1) - 1) if not s else (0, 2**b - 1))
                  for s in ("", "U") for b in (8, 16, 32, 64)},
               "Integer": (-(2**31), 2**31 - 1), "Enumeration": (-(2**31), 2**31 - 1)}


def _check_archive(path: Path) -> None:
    """Refuse what cannot be an FMU archive, before fmpy touches it."""
    if path.is_dir():
        raise FmuLoadError(f"{path}: is a directory (an unzipped FMU?); give the .fmu archive")
    if not path.is_file():
        raise FmuLoadError(f"{path}: file not found")
    try:
        with zipfile.ZipFile(path) as zf:
            names = zf.namelist()
    except (zipfile.BadZipFile, OSError) as err:
        raise FmuLoadError(f"{path}: not an FMU (not a zip archive: {err})") from None
    for name in names:
        parts = name.split("/")
        if name.startswith("/") or "\\" in name or ".." in parts or re.match(r"^[A-Za-z]:", name):
            raise FmuLoadError(f"{path}: unsafe archive member {name!r} (absolute, '..' or backslash path); refusing to unpack it")
    if "modelDescription.xml" not in names:
        raise FmuLoadError(f"{path}: not an FMU (no modelDescription.xml)")


def _check_binary(path: Path, fmi3: bool, model_identifier: str) -> None:
    plat = platform_tuple if fmi3 else platform
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
    wanted = f"binaries/{plat}/{model_identifier}{sharedLibraryExtension}"
    if wanted not in names:
        have = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2 and n.split("/")[1]})
        hint = " (it ships sources: build a binary with `python -m fmpy compile`)" if any(n.startswith("sources/") for n in names) else ""
        raise FmuLoadError(f"{path}: no binary for this platform ({wanted} missing; has: {', '.join(have) or 'none'}){hint}")


def _parse_start(variable, kind: str, element: int = 0):
    """A variable's modelDescription start as a port number (None if it has none); of an FMI
    3.0 array, element ``element`` of its space-separated start values (one value: all)."""
    start = variable.start
    if start is None:
        return None
    if getattr(variable, "dimensions", None):
        values = str(start).split()
        if not values:
            return None
        start = values[element] if element < len(values) else values[-1] if len(values) == 1 else None
        if start is None:
            return None
    if kind == "boolean":
        return 1.0 if str(start).strip().lower() in ("true", "1") else 0.0
    try:
        return float(start)
    except (TypeError, ValueError):
        return None


def _bound(variable, name: str):
    """The variable's ``min`` / ``max`` (its own, else its declared type's) as a number, or None."""
    for source in (variable, getattr(variable, "declaredType", None)):
        value = getattr(source, name, None) if source is not None else None
        if value not in (None, ""):
            try:
                return float(value)
            except (TypeError, ValueError):
                return None
    return None


def _convert_value(variable, kind: str, value, where: str):
    """One start value checked against the variable's type, its range (min, max, the integer
    type's), an Enumeration's items, and converted for its FMI call."""
    if kind == "string":
        if not isinstance(value, str):
            raise FmuLoadError(f"{where}: a String variable needs a string, got {value!r}")
        return value
    if kind == "binary":
        if isinstance(value, str):
            try:
                return bytes.fromhex(value)
            except ValueError:
                pass
        raise FmuLoadError(f"{where}: a Binary variable needs its bytes as a hex string (\"0a1b\"), got {value!r}")
    if kind == "boolean":
        if isinstance(value, str) or value not in (0, 1):
            raise FmuLoadError(f"{where}: a Boolean variable needs true/false (or 0/1), got {value!r}")
        return bool(value)
    if isinstance(value, (str, bool)) or not isinstance(value, (int, float, np.number)):
        raise FmuLoadError(f"{where}: must be a number (a {variable.type} variable), got {value!r}")
    if not math.isfinite(value):
        raise FmuLoadError(f"{where}: must be finite, got {value!r}")
    if kind == "integer":
        low, high = _INT_RANGES.get(variable.type, _INT_RANGES["Integer"])
        if not (value == int(value) and low <= value <= high):
            width = variable.type.lower() if variable.type[:1] in "IU" and variable.type != "Integer" else "int32"
            raise FmuLoadError(f"{where}: an {variable.type} variable needs a whole number in the {width} range "
                               f"[{low}, {high}], got {value!r}")
        value = int(value)
    lo, hi = _bound(variable, "min"), _bound(variable, "max")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise FmuLoadError(f"{where}: {value!r} is outside the variable's range [{'' if lo is None else f'{lo:g}'}, "
                           f"{'' if hi is None else f'{hi:g}'}] (min, max)")
    items = getattr(getattr(variable, "declaredType", None), "items", None)
    if variable.type == "Enumeration" and items:
        values = {int(i.value) for i in items if i.value is not None}
        if values and value not in values:
            names = ", ".join(f"{i.name} = {i.value}" for i in items)
            raise FmuLoadError(f"{where}: {value!r} is not one of the enumeration's items ({names})")
    return float(value) if kind == "real" else value


def _unconverted(function):
    """The same C entry point called without ctypes' per-argument conversion: for the
    per-step fmi2SetReal / fmi2GetReal on arguments that are ctypes objects already (the
    instance as c_void_p, the reference array, c_size_t, the value pointer), which halves
    the cost of each call (0.66 → 0.29 µs measured)."""
    return ctypes.CFUNCTYPE(ctypes.c_int)(ctypes.cast(function, ctypes.c_void_p).value)


class _Channel:
    """The variables of one FMI type in one direction: preallocated value references, values
    (ctypes-compatible numpy array) and their positions in the port buffer."""

    def __init__(self, kind: str, ctype, references: list[int], positions: list[int]):
        self.kind, self.size = kind, len(references)
        self.n_values = len(positions)  # more than size when FMI 3.0 arrays are among them
        self.references = (ctypes.c_uint * self.size)(*references)
        self.positions = np.array(positions, dtype=np.intp)
        self.values = np.zeros(self.n_values, dtype=_NUMPY[ctype])
        self.pointer = self.values.ctypes.data_as(ctypes.POINTER(ctype))


class FmuBlock(Block):
    """An FMU as a non-feed-through block: after ``step(t, dt)`` the outputs are at t + dt."""

    feedthrough = False

    def __init__(self, name: str, period_ns: int, path: Path, start_values: dict[str, float] | None = None):
        super().__init__(name, period_ns)
        self.path = Path(path)
        _check_archive(self.path)
        try:
            self.model_description = read_model_description(str(self.path))
        except Exception as err:  # fmpy raises several kinds for a bad archive or XML
            message = " ".join(str(err).split())
            raise FmuLoadError(f"cannot read FMU {self.path}: {message}") from None
        md = self.model_description
        self.fmi3 = md.fmiVersion.startswith("3.")
        #: for messages: "2.0" or "3.0"
        self.fmi_version = "3.0" if self.fmi3 else "2.0"
        if md.fmiVersion != "2.0" and not self.fmi3:
            raise FmuLoadError(f"{self.path}: FMI version {md.fmiVersion} is not supported (FMI 2.0 or 3.0 co-simulation)")
        if md.coSimulation is None:
            if getattr(md, "scheduledExecution", None) is not None:
                raise FmuLoadError(f"{self.path}: an FMI 3.0 scheduled-execution FMU (no co-simulation interface); "
                                   "scheduled execution is not supported")
            raise FmuLoadError(f"{self.path}: not a co-simulation FMU (FMI {md.fmiVersion} model exchange only)")
        self._types = _FMI3_TYPES if self.fmi3 else _FMI2_TYPES
        self.variables = {v.name: v for v in md.modelVariables}
        if self.fmi3:
            self._check_fmi3(md)
        _check_binary(self.path, self.fmi3, md.coSimulation.modelIdentifier)
        ports_in, ports_out = [], []
        #: String / Binary inputs and outputs: not ports (start values only)
        self.unported: list[str] = []
        for v in md.modelVariables:
            if v.causality not in ("input", "output"):
                continue
            if self.fmi3 and v.type == "Float64" and v.variability == "discrete" and v.clocks:
                raise FmuLoadError(f"{self.path}: clocked variable {v.name!r} is not supported")
            kind = self._types.get(v.type, (None,))[0]
            if kind is None:
                supported = ", ".join(t for t, k in self._types.items() if k[0] not in _NOT_PORTS)
                raise FmuLoadError(f"{self.path}: {v.causality} {v.name!r} has type {v.type}, not supported as a port "
                                   f"(supported: {supported})")
            if kind in _NOT_PORTS:
                self.unported.append(v.name)  # settable by a start value (an input), not a port
                continue
            (ports_in if v.causality == "input" else ports_out).append(v)
        inputs, outputs = group_ports(ports_in), group_ports(ports_out)
        self.allocate_ports(
            tuple(Port(n, len(vs), _port_unit(vs), vs[0].description or "") for n, vs in inputs.items()),
            tuple(Port(n, len(vs), _port_unit(vs), vs[0].description or "") for n, vs in outputs.items()),
        )
        in_vars = [v for vs in inputs.values() for v in vs]
        out_vars = [v for vs in outputs.values() for v in vs]
        self._in_channels = self._channels(in_vars, "set")
        self._out_channels = self._channels(out_vars, "get")
        #: the fast path: every port is Real (FMI 2.0) -- the port buffers are the FMI value arrays
        self._all_real = (not self.fmi3 and all(v.type == "Real" for v in in_vars + out_vars))
        if self._all_real:
            self._in = _References([v.valueReference for v in in_vars], self.input_buffer)
            self._out = _References([v.valueReference for v in out_vars], self.output_buffer)
        else:
            self.step = self._step_general  # the per-type path (decided before anyone binds block.step)
        # the value of each input before a connection writes it: its start (experiment, else modelDescription)
        self._input_starts = np.array([_parse_start(v, self._types[v.type][0], i - in_vars.index(v)) or 0.0
                                       for i, v in enumerate(in_vars)], dtype=float)
        #: first port-buffer position of each input variable, and its number of elements
        self._input_positions = {v.name: (in_vars.index(v), _array_size(v)) for v in in_vars}
        #: start values by FMU variable name; may be changed until initialize (checked again there)
        self.start_values = dict(start_values or {})
        self._typed_starts()
        self._slave = None
        self._unzip_dir: str | None = None
        self._log = LogCapture(name)

    # -- loading helpers ------------------------------------------------------------------
    def _check_fmi3(self, md) -> None:
        for v in md.modelVariables:
            if v.dimensions and v.causality in ("input", "output"):
                try:
                    _array_size(v)
                except FmuLoadError as err:
                    raise FmuLoadError(f"{self.path}: FMI 3.0 {err}") from None
            if v.type == "Clock" or getattr(v, "clocks", None):
                raise FmuLoadError(f"{self.path}: FMI 3.0 clocks ({v.name!r}) are not supported")
        if md.coSimulation.needsExecutionTool:
            raise FmuLoadError(f"{self.path}: the FMU needs its execution tool (needsExecutionTool), not supported")

    def _channels(self, variables, direction: str) -> list[_Channel]:
        groups: "OrderedDict[str, tuple]" = OrderedDict()
        for position, v in enumerate(variables):
            kind, setter, getter, ctype = self._types[v.type]
            function = setter if direction == "set" else getter
            entry = groups.setdefault(function, (kind, ctype, [], []))
            if not (position and variables[position - 1] is v):  # an FMI 3.0 array: one reference
                entry[2].append(v.valueReference)
            entry[3].append(position)
        channels = []
        for function, (kind, ctype, refs, positions) in groups.items():
            channel = _Channel(kind, ctype, refs, positions)
            channel.function = function
            channel.low, channel.high = _INT_RANGES.get(variables[positions[0]].type, _INT_RANGES["Integer"])
            channels.append(channel)
        return channels

    def _typed_starts(self) -> tuple[list, np.ndarray]:
        """The start values checked and converted: [(variable, kind, value)] and the inputs'
        values before the first connection writes them."""
        typed, input_values = [], self._input_starts.copy()
        for key, value in self.start_values.items():
            variable = self.variables.get(key)
            if variable is None:
                raise FmuLoadError(f"{self.path}: no variable named {key!r}")
            try:
                kind, converted = self._convert_start(variable, value)
            except FmuLoadError as err:
                prefix = f"{self.path.name}: start value of {key!r}: "
                reason = str(err)[len(prefix):] if str(err).startswith(prefix) else str(err)
                raise StartValueError(str(err), key, reason) from None
            typed.append((variable, kind, converted))
            if key in self._input_positions:
                first, size = self._input_positions[key]
                input_values[first:first + size] = converted
        return typed, input_values

    def start_target(self, key: str):
        """(variable, element) a start-value key names: the variable ``key`` with element None,
        or, for an FMI 3.0 array, the array and the 0-based element that ``name[i]`` (1-based,
        the FMI 2.0 scalar's name) names; None when the FMU has no such variable."""
        if key in self.variables:
            return self.variables[key], None
        base, bracket, rest = key.partition("[")
        variable = self.variables.get(base)
        if not (bracket and rest.endswith("]") and rest[:-1].isdigit()) or variable is None:
            return None
        if not getattr(variable, "dimensions", None) or len(variable.dimensions) != 1:
            return None
        element = int(rest[:-1]) - 1
        return (variable, element) if 0 <= element < _array_size(variable) else None

    def set_start(self, key: str, value) -> None:
        """Record a start value for the variable or array element ``key`` names
        (:meth:`start_target`); an element's array keeps its other elements' values."""
        variable, element = self.start_target(key)
        if element is None:
            self.start_values[key] = value
            return
        values = self.start_values.get(variable.name)
        if not isinstance(values, list):
            size = _array_size(variable)
            values = ([values] * size if values is not None else
                      [float(text) for text in str(variable.start).split()] if variable.start is not None else [0.0] * size)
        values[element] = value
        self.start_values[variable.name] = values

    def check_start_values(self) -> None:
        """Raise :class:`StartValueError` (or FmuLoadError for an unknown name) unless every
        start value fits its variable."""
        self._typed_starts()

    def _convert_start(self, variable, value):
        """Check a start value against the variable's type; return (kind, value to send)."""
        where = f"{self.path.name}: start value of {variable.name!r}"
        entry = self._types.get(variable.type)
        if entry is None:
            raise FmuLoadError(f"{where}: type {variable.type} is not supported for start values")
        if variable.variability == "constant" or variable.causality == "independent" or variable.initial == "calculated":
            raise FmuLoadError(f"{where}: the variable is {variable.variability if variable.variability == 'constant' else 'calculated'} "
                               f"and cannot be set")
        if self.fmi3 and variable.causality == "structuralParameter":
            raise FmuLoadError(f"{where}: FMI 3.0 structural parameters (configuration mode) are not supported")
        kind = entry[0]
        if getattr(variable, "dimensions", None):  # an FMI 3.0 array: one value per element (or one for all)
            size = _array_size(variable)
            values = list(value) if isinstance(value, (list, tuple, np.ndarray)) else [value] * size
            if len(values) != size:
                raise FmuLoadError(f"{where}: the array has {size} elements, got {len(values)} values")
            return kind, [_convert_value(variable, kind, v, where) for v in values]
        return kind, _convert_value(variable, kind, value, where)

    # -- lifecycle ------------------------------------------------------------------------
    def setup(self) -> None:
        md = self.model_description
        self._unzip_dir = extract(str(self.path), tempfile.mkdtemp(prefix=f"cdrm-cosim-{self.name}-"))
        if self.fmi3:
            self._setup_fmi3(md)
        else:
            self._setup_fmi2(md)
        functions = self._slave._functions
        for channel in self._in_channels + self._out_channels:
            channel.raw = functions[channel.function]

    def _setup_fmi2(self, md) -> None:
        self._slave = FMU2Slave(
            guid=md.guid, unzipDirectory=self._unzip_dir, modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        self._call("instantiate", lambda: self._slave.instantiate(callbacks=self._log.callbacks, loggingOn=True))
        # the raw ctypes entry points: per-step calls skip fmpy's Python wrappers
        functions = self._slave._functions
        self._set_real_raw = _unconverted(functions["fmi2SetReal"])
        self._get_real_raw = _unconverted(functions["fmi2GetReal"])
        self._do_step_raw = functions["fmi2DoStep"]
        self._get_boolean_status_raw = functions["fmi2GetBooleanStatus"]
        self._get_real_status_raw = functions["fmi2GetRealStatus"]
        component = ctypes.c_void_p(self._slave.component)
        if self._all_real:
            self._set_inputs_args = (component, self._in.references, ctypes.c_size_t(self._in.size), self._in.pointer)
            self._get_outputs_args = (component, self._out.references, ctypes.c_size_t(self._out.size), self._out.pointer)
            address = lambda function: Address(ctypes.cast(function, ctypes.c_void_p).value)  # noqa: E731
            kernel = _fmi2_feedthrough_step if self.feedthrough else _fmi2_step
            self._compiled = CompiledStep(kernel, (
                T, DT, address(functions["fmi2SetReal"]), address(functions["fmi2DoStep"]),
                address(functions["fmi2GetReal"]), Address(component.value),
                Address(ctypes.addressof(self._in.references)), self._in.size, Address(self.input_buffer.ctypes.data),
                Address(ctypes.addressof(self._out.references)), self._out.size, Address(self.output_buffer.ctypes.data),
            ), status=True, failed=self._compiled_failed)
        else:
            self._set_inputs_args = (component,)

    def _setup_fmi3(self, md) -> None:
        from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64

        self._slave = FMU3Slave(
            guid=md.guid, unzipDirectory=self._unzip_dir, modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        messages = self._log.messages

        def log_message(env, status, category, message, _messages=messages):
            _messages.append(message.decode(errors="replace") if message else "")

        self._call("instantiate", lambda: self._slave.instantiate(loggingOn=True, logMessage=log_message))
        functions = self._slave._functions
        self._do_step_raw = functions["fmi3DoStep"]
        self._fmi3_flags = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
        self._fmi3_flag_refs = tuple(byref(f) for f in self._fmi3_flags)
        self._set_inputs_args = (self._slave.component,)

    def initialize(self, t0: float) -> None:
        slave = self._slave
        try:
            typed, input_values = self._typed_starts()
        except FmuLoadError as err:
            raise FmuError(str(err)) from None
        if self.fmi3:
            self._apply_start_values(typed)
            self._call("enterInitializationMode", lambda: slave.enterInitializationMode(startTime=t0))
        else:
            self._call("setupExperiment", lambda: slave.setupExperiment(startTime=t0))
            self._apply_start_values(typed)
            self._call("enterInitializationMode", slave.enterInitializationMode)
        self._call("exitInitializationMode", slave.exitInitializationMode)
        # an input keeps its start value until a connection writes it (fmpy does the same)
        self.input_buffer[:] = input_values
        self._read_outputs()

    def _apply_start_values(self, typed) -> None:
        for variable, kind, value in typed:
            self._set_typed(variable, kind, value)

    def _set_typed(self, variable, kind: str, value) -> None:
        slave, vr, name = self._slave, [variable.valueReference], variable.name
        if self.fmi3:  # fmpy's setFloat64 / setInt8 / ... / setBinary (Enumeration: setInt64)
            setter = getattr(slave, "set" + ("Int64" if variable.type == "Enumeration" else variable.type))
        else:
            setter = {"real": slave.setReal, "integer": slave.setInteger, "boolean": slave.setBoolean,
                      "string": slave.setString}[kind]
        values = value if isinstance(value, list) else [value]
        self._call(f"set {variable.type} {name}", lambda: setter(vr, values))

    def step(self, t: float, dt: float) -> None:
        # the per-tick path: three raw calls on preallocated arguments, statuses checked once
        set_status = self._set_real_raw(*self._set_inputs_args) if self._in.size else 0
        step_status = self._do_step_raw(self._set_inputs_args[0], t, dt, 1) if set_status <= 1 else 0
        get_status = self._get_real_raw(*self._get_outputs_args) if self._out.size and step_status <= 1 else 0
        if set_status > 1 or step_status > 1 or get_status > 1:
            self._step_statuses(set_status, step_status, get_status, t, dt)

    def compiled_step(self) -> CompiledStep | None:
        """The same three FMI calls through their C function pointers (the fast path only)."""
        return self._compiled if self._all_real and self._slave is not None else None

    def _compiled_failed(self, status: int, t: float, dt: float) -> None:
        """:func:`_fmi2_step`'s packed statuses raised as :meth:`step` raises them."""
        self._step_statuses(status % 8, status // 8 % 8, status // 64, t, dt)

    def _step_statuses(self, set_status: int, step_status: int, get_status: int, t: float, dt: float) -> None:
        """Raise for the failed call of a step (set inputs, doStep, get outputs; the calls after
        a failed one are not made, so at most one failed)."""
        self._check(set_status, "fmi2SetReal", t)
        self._step_failed(step_status, t, dt)
        self._check(get_status, "fmi2GetReal", t if self.feedthrough else t + dt)

    def _step_general(self, t: float, dt: float) -> None:
        """One set call per FMI type of the inputs, doStep, one get call per type of the outputs."""
        component = self._set_inputs_args[0]
        buffer = self.input_buffer
        for ch in self._in_channels:
            x = buffer[ch.positions]
            if ch.kind == "real":
                ch.values[:] = x
            elif ch.kind == "boolean":
                if np.isnan(x).any():
                    self._bad_input(ch, x, np.isnan(x), t, "Boolean")
                ch.values[:] = x != 0.0
            else:
                r = np.where(x >= 0.0, np.floor(x + 0.5), -np.floor(0.5 - x))  # round half away from zero
                ok = np.isfinite(r) & (r >= ch.low) & (r <= ch.high)
                if not ok.all():
                    self._bad_input(ch, x, ~ok, t, "Integer")
                ch.values[:] = r
            args = (component, ch.references, ch.size, ch.pointer) + ((ch.n_values,) if self.fmi3 else ())
            self._check(ch.raw(*args), ch.function, t)
        if self.fmi3:
            status = self._do_step_raw(component, t, dt, True, *self._fmi3_flag_refs)
            if status > 1:
                self._check(status, "fmi3DoStep", t)
            if self._fmi3_flags[1].value:
                last = self._fmi3_flags[3].value
                raise StopRequested(self.name, last if math.isfinite(last) and last >= t else t + dt,
                                    self._stop_reason("terminateSimulation"))
        else:
            status = self._do_step_raw(component, t, dt, 1)
            if status > 1:
                self._step_failed(status, t, dt)
        self._get_general(t + dt)

    def _get_general(self, t: float | None) -> None:
        component, out = self._set_inputs_args[0], self.output_buffer
        for ch in self._out_channels:
            args = (component, ch.references, ch.size, ch.pointer) + ((ch.n_values,) if self.fmi3 else ())
            self._check(ch.raw(*args), ch.function, t)
            out[ch.positions] = ch.values

    def _bad_input(self, ch: _Channel, x: np.ndarray, bad_mask: np.ndarray, t: float, what: str) -> None:
        names = [p_name for port in self.input_ports for p_name in port.element_names()]
        bad = int(np.flatnonzero(bad_mask)[0])
        raise FmuError(f"FMU {self.name!r} ({self.path.name}): input {names[ch.positions[bad]]!r} = {float(x[bad])!r} at "
                       f"t = {t:.9g} s cannot be sent as {what}")

    def _step_failed(self, status: int, t: float, dt: float) -> None:
        """fmi2DoStep returned discard or worse: a termination request raises StopRequested."""
        if status == 2:  # fmi2Discard: did the FMU ask to terminate?
            flag = ctypes.c_int(0)
            if self._get_boolean_status_raw(self._set_inputs_args[0], _FMI2_TERMINATED, byref(flag)) == 0 and flag.value:
                last = ctypes.c_double(float("nan"))
                ok = self._get_real_status_raw(self._set_inputs_args[0], _FMI2_LAST_SUCCESSFUL_TIME, byref(last)) == 0
                when = last.value if ok and math.isfinite(last.value) else t
                raise StopRequested(self.name, when, self._stop_reason("fmi2Terminated"))
        self._check(status, "fmi2DoStep", t)

    def _stop_reason(self, flag: str) -> str:
        log = self._log.last(1)
        return log or f"the FMU requested termination ({flag})"

    def _read_outputs(self, t: float | None = None) -> None:
        if self._all_real:
            if self._out.size:
                self._check(self._get_real_raw(*self._get_outputs_args), "fmi2GetReal", t)
        else:
            self._get_general(t)

    def _check(self, status: int, what: str, t: float | None) -> None:
        if status > 1:  # fmi2Discard, fmi2Error, fmi2Fatal
            at = "" if t is None else f" at t = {t:.9g} s"
            kind = {2: "discard", 3: "error", 4: "fatal"}.get(status, str(status))
            log = self._log.last()
            raise FmuError(f"FMU {self.name!r} ({self.path.name}): {what} returned {kind}{at}" + (f": {log}" if log else ""))

    def set_parameter(self, name: str, value) -> None:
        """Set a tunable parameter or an input by FMU variable name (``x`` or ``x[2]``), with the
        variable's own FMI call."""
        if name in self.inputs:
            self.inputs[name][:] = value
            return
        variable = self.variables.get(name)
        if variable is None:
            raise KeyError(f"FMU {self.path.name} has no variable {name!r}")
        try:
            kind, converted = self._convert_start(variable, value)
        except FmuLoadError as err:
            raise FmuError(str(err)) from None
        self._set_typed(variable, kind, converted)

    def _set_real(self, name: str, value) -> None:
        self.set_parameter(name, value)

    def terminate(self) -> None:
        if self._slave is not None:
            try:
                self._slave.terminate()
            except Exception:
                pass  # a failed FMU may refuse terminate; freeing it is what matters
            try:
                self._slave.freeInstance()
            except Exception:
                pass
            self._slave = None
        if self._unzip_dir:
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            self._unzip_dir = None

    def _call(self, what: str, function, t: float | None = None):
        try:
            return function()
        except FMICallException as err:
            at = "" if t is None else f" at t = {t:.9g} s"
            log = self._log.last()
            raise FmuError(f"FMU {self.name!r} ({self.path.name}): {what} failed{at}: {err}" + (f" — {log}" if log else "")) from None
        except Exception as err:  # fmpy raises a bare Exception when instantiation returns NULL
            if what != "instantiate":
                raise
            log = self._log.last()
            raise FmuError(f"FMU {self.name!r} ({self.path.name}): {what} failed: {err}" + (f" — {log}" if log else "")) from None

    def describe(self) -> dict:
        md = self.model_description
        return {
            **super().describe(),
            "fmu": str(self.path),
            "sha256": hashlib.sha256(self.path.read_bytes()).hexdigest(),
            "model_name": md.modelName,
            "guid": md.guid,
            "generation_tool": md.generationTool,
            "start_values": self.start_values,
        }


class FeedthroughFmuBlock(FmuBlock):
    """An FMI 2.0 FMU whose outputs at a communication point depend on its inputs at that point
    (declared in ``<ModelStructure><Outputs>`` dependencies), as a feed-through block: its step
    at t sets the inputs at t, reads the outputs at t (the FMI 2.0 co-simulation state machine
    allows fmi2SetReal and fmi2GetReal in step mode before fmi2DoStep) and then calls
    fmi2DoStep(t, dt), which advances its state to t + dt. It runs in feed-through order within
    a tick, like a Python block. Real ports only (the fast path)."""

    feedthrough = True

    def __init__(self, name: str, period_ns: int, path: Path, start_values: dict[str, float] | None = None):
        super().__init__(name, period_ns, path, start_values)
        if not self._all_real:
            raise FmuLoadError(f"{self.path}: a feed-through FMU block needs an FMI 2.0 FMU with Real inputs and "
                               f"outputs only")

    def step(self, t: float, dt: float) -> None:
        set_status = self._set_real_raw(*self._set_inputs_args) if self._in.size else 0
        get_status = self._get_real_raw(*self._get_outputs_args) if self._out.size and set_status <= 1 else 0
        step_status = self._do_step_raw(self._set_inputs_args[0], t, dt, 1) if set_status <= 1 and get_status <= 1 else 0
        if set_status > 1 or step_status > 1 or get_status > 1:
            self._step_statuses(set_status, step_status, get_status, t, dt)


@njit(cache=True)
def _fmi2_step(t, dt, set_real, do_step, get_real, component, in_references, n_in, inputs, out_references, n_out,
               outputs):
    """:meth:`FmuBlock.step` through the C function pointers (addresses), with its calls:
    fmi2SetReal, fmi2DoStep unless that failed, fmi2GetReal unless fmi2DoStep failed; 0, or
    the three statuses packed as set + 8 step + 64 get (each < 8) when one of them failed (> 1).
    ``inputs`` and ``outputs`` are the addresses of the value buffers (an array's ``.ctypes``
    here would cost ~7 ns per step, a third of a small FMU's step)."""
    set_status = fmi_values_call(set_real, component, in_references, n_in, inputs) if n_in else 0
    step_status = fmi_do_step_call(do_step, component, t, dt, 1) if set_status <= 1 else 0
    get_status = 0
    if n_out and step_status <= 1:
        get_status = fmi_values_call(get_real, component, out_references, n_out, outputs)
    if set_status > 1 or step_status > 1 or get_status > 1:
        return set_status + 8 * step_status + 64 * get_status
    return 0


@njit(cache=True)
def _fmi2_feedthrough_step(t, dt, set_real, do_step, get_real, component, in_references, n_in, inputs, out_references,
                           n_out, outputs):
    """:meth:`FeedthroughFmuBlock.step` through the C function pointers: fmi2SetReal, fmi2GetReal
    (the outputs at t) unless that failed, fmi2DoStep unless either failed; 0, or the statuses
    packed as :func:`_fmi2_step` packs them (``inputs``, ``outputs``: addresses, as there)."""
    set_status = fmi_values_call(set_real, component, in_references, n_in, inputs) if n_in else 0
    get_status = 0
    if n_out and set_status <= 1:
        get_status = fmi_values_call(get_real, component, out_references, n_out, outputs)
    step_status = fmi_do_step_call(do_step, component, t, dt, 1) if set_status <= 1 and get_status <= 1 else 0
    if set_status > 1 or step_status > 1 or get_status > 1:
        return set_status + 8 * step_status + 64 * get_status
    return 0
