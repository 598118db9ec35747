"""cdrm-cosim: FMU co-simulation toolchain for cable-driven robots."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("cdrm-cosim")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+source"
