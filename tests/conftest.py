"""Shared fixtures: robots are loaded once per session (loading compiles nothing; the
numba kernels are cached on disk after the first run)."""

import numpy as np
import pytest

from cdrm_cosim.families.cdrm import model as cdrm


@pytest.fixture(scope="session", params=["cdrm8", "cdrm16"])
def robot(request):
    """The default 8-DOF robot and a 16-DOF variant (N = 4 and 8 universal joints)."""
    return cdrm.load_robot(request.param)


@pytest.fixture(scope="session")
def cdrm8():
    return cdrm.load_robot("cdrm8")


@pytest.fixture
def rng():
    return np.random.default_rng(20261215)
