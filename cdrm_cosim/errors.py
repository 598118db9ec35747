"""Errors a user causes with a command-line value or an API argument (data-file errors are
:class:`plant_models.datafiles.ConfigError`).

An error about named arguments carries their names as the API calls them (``options``:
``fidelity``, ``ranges``) and begins its message with them; the command line shows its own
flags in their place (:func:`on_command_line`: ``ranges: …`` from ``cdrm_cosim.workspace``
is ``--range: …`` from ``cdrm-cosim workspace``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from plant_models.datafiles import ConfigError


class UsageError(ValueError):
    """A bad command-line value or API argument; the message is the one line shown to the
    user. ``options``: the arguments the message begins with (see :func:`bad_argument`)."""

    def __init__(self, message: str, options: Sequence[str] = ()):
        super().__init__(message)
        self.options = tuple(options)


class ArgumentConfigError(ConfigError):
    """A file that does not fit an argument given with it (an experiment that declares no
    level ``fidelity``): ``FILE: fidelity: reason``, on the command line ``FILE: --fidelity: reason``."""

    def __init__(self, file, option: str, reason: str):
        super().__init__(file, option, reason)
        self.options = (option,)


def bad_argument(options: str | Sequence[str], reason: str) -> UsageError:
    """The error ``OPTION[/OPTION…]: reason`` about the arguments ``options`` (API names)."""
    names = (options,) if isinstance(options, str) else tuple(options)
    return UsageError(f"{'/'.join(names)}: {reason}", names)


def flag_of(option: str, flags: Mapping[str, str]) -> str:
    """The command line's flag of the API argument ``option``: ``flags``' entry, else ``--option``."""
    return flags.get(option) or "--" + option.replace("_", "-")


def on_command_line(err: Exception, flags: Mapping[str, str]) -> str:
    """``err``'s one line with its arguments named by their flags (``flags``: argument name →
    flag, the command's parser's)."""
    options = getattr(err, "options", ())
    if not options:
        return str(err)
    shown = "/".join(flag_of(o, flags) for o in options)
    if isinstance(err, ConfigError):
        return str(ConfigError(err.file, shown, err.reason))
    return shown + str(err)[len("/".join(options)):]


class StopRequested(Exception):
    """A block asks to end the run early, not as a failure (an FMU returning ``fmi2Discard``
    with ``terminateSimulation`` set, an FMI 3.0 ``terminateSimulation``): the message is the
    reason; the runner records the rows up to that time and the status ``stopped``."""

    def __init__(self, block: str, time_s: float, reason: str):
        self.block, self.time_s, self.reason = block, time_s, reason
        super().__init__(f"stopped by {block!r} at t = {time_s:.9g} s: {reason}")


class RunDirectoryError(UsageError):
    """A run directory that ``report``, ``plot`` or ``animate`` cannot read as a run (missing,
    damaged or unfinished files, :mod:`cdrm_cosim.reporting.run_dir`): one line naming the file and what
    is wrong with it, exit code 2."""
