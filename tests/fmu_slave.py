"""Test helper: an initialised fmpy FMU2Slave with name-based access to array variables, for
the plant FMU tests of every family."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave


def fails_with(capfd, message: str, make) -> None:
    """``make()`` raises fmpy's FMICallException and the FMU logged ``message`` (its logger
    prints to stdout)."""
    import pytest

    with pytest.raises(FMICallException):
        make()
    assert message in capfd.readouterr().out


def vec(name: str, values) -> dict[str, float]:
    """``{name[1]: v1, name[2]: v2, …}``."""
    return {f"{name}[{i + 1}]": float(v) for i, v in enumerate(values)}


class Slave:
    """An initialised fmpy FMU2Slave with name-based access to array variables."""

    def __init__(self, path: Path, start: dict[str, float] | None = None):
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output"]
        unzip = path.parent / (path.stem + "_unzipped")
        if not unzip.exists():
            with zipfile.ZipFile(path) as zf:
                zf.extractall(unzip)
        self.s = FMU2Slave(guid=md.guid, unzipDirectory=str(unzip), modelIdentifier=md.coSimulation.modelIdentifier,
                           instanceName="test")
        self.s.instantiate()
        self.s.setupExperiment(startTime=0.0)
        self.s.enterInitializationMode()
        self.set(start or {})
        self.s.exitInitializationMode()
        self.t = 0.0

    def get(self, name: str, n: int) -> np.ndarray:
        return np.array(self.s.getReal([self.vr[f"{name}[{i + 1}]"] for i in range(n)]))

    def set(self, values: dict[str, float]) -> None:
        for k, v in values.items():
            self.s.setReal([self.vr[k]], [float(v)])

    def step(self, n: int = 1, h: float = 1e-3) -> None:
        for _ in range(n):
            self.s.doStep(self.t, h)
            self.t += h

    def close(self) -> None:
        try:
            self.s.terminate()
        except FMICallException:
            pass
        self.s.freeInstance()
