"""FMI 2.0 co-simulation FMUs as blocks, through fmpy's FMU2Slave.

Any FMI 2.0 CS FMU works (the generated plants or a third-party tool's). Scalar variables
named ``x[1]..x[n]`` form one array port ``x`` of size n. Value references and value
buffers are preallocated ctypes arrays, so a step costs one fmi2SetReal, one fmi2DoStep
and one fmi2GetReal. FMU log messages are collected and reported when a call fails.
"""

from __future__ import annotations

import ctypes
import hashlib
import re
import shutil
import tempfile
import weakref
from collections import OrderedDict
from ctypes import byref
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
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

_ELEMENT = re.compile(r"^(?P<base>.+)\[(?P<index>\d+)\]$")


class FmuError(RuntimeError):
    """An FMU call failed; the message includes the FMU's own log lines."""


class FmuLoadError(ValueError):
    """The file is not a usable FMI 2.0 co-simulation FMU."""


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


def _group_ports(variables) -> "OrderedDict[str, list]":
    """Map port name → variables in element order (``x[1]..x[n]`` → port ``x``)."""
    groups: "OrderedDict[str, dict[int, object]]" = OrderedDict()
    for variable in variables:
        match = _ELEMENT.match(variable.name)
        base, index = (match["base"], int(match["index"])) if match else (variable.name, 1)
        groups.setdefault(base, {})[index] = variable
    ports = OrderedDict()
    for base, elements in groups.items():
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


class FmuBlock(Block):
    """An FMU as a non-feed-through block: after ``step(t, dt)`` the outputs are at t + dt."""

    feedthrough = False

    def __init__(self, name: str, period_ns: int, path: Path, start_values: dict[str, float] | None = None):
        super().__init__(name, period_ns)
        self.path = Path(path)
        try:
            self.model_description = read_model_description(str(self.path))
        except Exception as err:  # fmpy raises several kinds for a bad archive or XML
            raise FmuLoadError(f"cannot read FMU {self.path}: {err}") from None
        md = self.model_description
        if md.fmiVersion != "2.0" or md.coSimulation is None:
            raise FmuLoadError(f"{self.path}: not an FMI 2.0 co-simulation FMU (version {md.fmiVersion})")
        self.variables = {v.name: v for v in md.modelVariables}
        real = [v for v in md.modelVariables if v.type == "Real"]
        inputs = _group_ports(v for v in real if v.causality == "input")
        outputs = _group_ports(v for v in real if v.causality == "output")
        self.allocate_ports(
            tuple(Port(n, len(vs), _port_unit(vs), vs[0].description or "") for n, vs in inputs.items()),
            tuple(Port(n, len(vs), _port_unit(vs), vs[0].description or "") for n, vs in outputs.items()),
        )
        # the port buffers are the FMI value arrays: no copies around the FMI calls
        self._in = _References([v.valueReference for vs in inputs.values() for v in vs], self.input_buffer)
        self._out = _References([v.valueReference for vs in outputs.values() for v in vs], self.output_buffer)
        self.start_values = dict(start_values or {})
        for key in self.start_values:
            if key not in self.variables:
                raise FmuLoadError(f"{self.path}: no variable named {key!r}")
        self._slave: FMU2Slave | None = None
        self._unzip_dir: str | None = None
        self._log = LogCapture(name)

    # -- lifecycle ------------------------------------------------------------------------
    def setup(self) -> None:
        md = self.model_description
        self._unzip_dir = extract(str(self.path), tempfile.mkdtemp(prefix=f"cdrm-cosim-{self.name}-"))
        self._slave = FMU2Slave(
            guid=md.guid, unzipDirectory=self._unzip_dir, modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        self._call("instantiate", lambda: self._slave.instantiate(callbacks=self._log.callbacks, loggingOn=True))
        # the raw ctypes entry points: per-step calls skip fmpy's Python wrappers
        functions = self._slave._functions
        self._set_real_raw = functions["fmi2SetReal"]
        self._get_real_raw = functions["fmi2GetReal"]
        self._do_step_raw = functions["fmi2DoStep"]
        component = self._slave.component
        self._set_inputs_args = (component, self._in.references, self._in.size, self._in.pointer)
        self._get_outputs_args = (component, self._out.references, self._out.size, self._out.pointer)

    def initialize(self, t0: float) -> None:
        slave = self._slave
        self._call("setupExperiment", lambda: slave.setupExperiment(startTime=t0))
        self._call("enterInitializationMode", slave.enterInitializationMode)
        for key, value in self.start_values.items():
            self._set_real(key, value)
        self._call("exitInitializationMode", slave.exitInitializationMode)
        self._read_outputs()

    def step(self, t: float, dt: float) -> None:
        # the per-tick path: three raw calls on preallocated arguments, statuses checked once
        set_status = self._set_real_raw(*self._set_inputs_args) if self._in.size else 0
        step_status = self._do_step_raw(self._set_inputs_args[0], t, dt, 1) if set_status <= 1 else 0
        get_status = self._get_real_raw(*self._get_outputs_args) if self._out.size and step_status <= 1 else 0
        if set_status > 1 or step_status > 1 or get_status > 1:
            self._check(set_status, "fmi2SetReal", t)
            self._check(step_status, "fmi2DoStep", t)
            self._check(get_status, "fmi2GetReal", t + dt)

    def _read_outputs(self, t: float | None = None) -> None:
        if self._out.size:
            self._check(self._get_real_raw(*self._get_outputs_args), "fmi2GetReal", t)

    def _check(self, status: int, what: str, t: float | None) -> None:
        if status > 1:  # fmi2Discard, fmi2Error, fmi2Fatal
            at = "" if t is None else f" at t = {t:.9g} s"
            kind = {2: "discard", 3: "error", 4: "fatal"}.get(status, str(status))
            log = self._log.last()
            raise FmuError(f"FMU {self.name!r} ({self.path.name}): {what} returned {kind}{at}" + (f": {log}" if log else ""))

    def set_parameter(self, name: str, value) -> None:
        """Set a tunable parameter or an input by FMU variable name (``x`` or ``x[2]``)."""
        if name in self.inputs:
            self.inputs[name][:] = value
            return
        self._set_real(name, value)

    def _set_real(self, name: str, value) -> None:
        variable = self.variables.get(name)
        if variable is None:
            raise KeyError(f"FMU {self.path.name} has no variable {name!r}")
        slave = self._slave
        self._call(f"setReal({name})", lambda: slave.setReal([variable.valueReference], [float(value)]))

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
