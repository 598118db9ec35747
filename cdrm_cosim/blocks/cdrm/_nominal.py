"""The controllers' nominal robot model, shared by the CDRM blocks."""

from __future__ import annotations

from functools import lru_cache

from cdrm_cosim.config import ConfigError, ParameterError
from cdrm_cosim.models.cdrm import CdrmRobot, load_robot


@lru_cache(maxsize=16)
def nominal_robot(name: str) -> CdrmRobot:
    """The controller's nominal robot model (loaded once per name; read-only use)."""
    return load_robot(name)


def check_robot(name: str) -> CdrmRobot:
    """Load ``name`` for a ``Parameters.__post_init__``: a bad file is a ParameterError."""
    try:
        return nominal_robot(name)
    except ConfigError as err:
        raise ParameterError("robot", str(err)) from None
