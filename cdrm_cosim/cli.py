"""The ``cdrm-cosim`` command line. Each sub-command lives in ``cdrm_cosim.commands``.

Exit codes: 0 success, 1 the run itself failed, 2 bad input (flags, robot or experiment
files) or an output that cannot be written — reported as one line on stderr, without a
traceback; 130 interrupted by SIGINT (Ctrl-C), 143 by SIGTERM; 141 when the output pipe was
closed (``cdrm-cosim list | head -1``), quietly.

The sub-commands (and numba, matplotlib, fmpy behind them) are imported inside :func:`main`,
so ``--version`` is immediate and a Ctrl-C while they load is a one-line message.
"""

from __future__ import annotations

import os
import signal
import sys
import tempfile
import threading
from pathlib import Path
from typing import Sequence

from cdrm_cosim import __version__
from cdrm_cosim.running.collector import paused
from cdrm_cosim.errors import UsageError, on_command_line

#: exit codes of the signals (128 + the signal number, as a shell reports them)
EXIT_SIGINT, EXIT_SIGTERM, EXIT_SIGPIPE = 130, 143, 141


class _Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM outside a run's stepping loop (which handles both itself).

    A subclass, not ``KeyboardInterrupt`` itself: CPython remembers an exact
    ``KeyboardInterrupt`` that left code it ran for an extension through its C API as
    unhandled (``PyRun_String``), and then ends the process by SIGINT at exit (-2) although
    we caught it."""

    def __init__(self, signal_number: int):
        super().__init__(signal_number)
        self.signal_number = signal_number


def _interrupt_behind(err: BaseException) -> _Interrupted | None:
    """The interrupt that ``err`` was raised while handling, if any: a signal landing inside
    a class body being created comes back as ``RuntimeError: Error calling __set_name__``."""
    seen: set[int] = set()
    while err is not None and id(err) not in seen:
        if isinstance(err, _Interrupted):
            return err
        seen.add(id(err))
        err = err.__cause__ or err.__context__
    return None


def build_parser(argv: Sequence[str] = ()):
    """The argument parser. Only the command named in ``argv`` (if any) is imported and gets
    its arguments; the others are listed by name and help (:mod:`cdrm_cosim.commands`)."""
    import argparse

    from cdrm_cosim.commands import load, summaries

    class _Parser(argparse.ArgumentParser):
        """argparse with one-line errors (exit code 2) instead of usage dumps."""

        def error(self, message: str):  # type: ignore[override]
            raise UsageError(f"{self.prog}: {message} (see --help)")

    parser = _Parser(
        prog="cdrm-cosim",
        description="FMU co-simulation toolchain for cable-driven robots.",
    )
    parser.add_argument("--version", action="version", version=f"cdrm-cosim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    chosen = next((token for token in argv if not token.startswith("-")), None)
    for name, help_text, module_name in summaries():
        if name != chosen:
            sub.add_parser(name, help=help_text)
            continue
        module = load(module_name)
        command = sub.add_parser(name, help=help_text, description=module.__doc__)
        module.add_arguments(command)
        command.set_defaults(run=module.run)
        #: the command's flags by argument name, to show an error about an argument
        #: (named as the API names it) in the command line's words
        parser.flags = {action.dest: max(action.option_strings, key=len)
                        for action in command._actions if action.option_strings}
    return parser


def _writable(directory: Path) -> bool:
    try:
        directory.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=directory).close()  # as numba checks a cache directory
        return True
    except OSError:
        return False


def _numba_cache_fallback() -> None:
    """numba compiles the kernels with ``cache=True`` and refuses (at import) when it has no
    writable cache directory: not ``NUMBA_CACHE_DIR``, not the package's ``__pycache__``, not
    the user cache. Then point ``NUMBA_CACHE_DIR`` at a private temporary directory (the
    kernels compile again in each run: slower, never a crash)."""
    if "numba" in sys.modules:
        return
    candidates = []
    if os.environ.get("NUMBA_CACHE_DIR"):
        candidates.append(Path(os.environ["NUMBA_CACHE_DIR"]))
    candidates.append(Path(__file__).resolve().parent / "__pycache__")
    cache_home = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    candidates.append(Path(cache_home) / "numba")
    if any(_writable(c) for c in candidates):
        return
    try:
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="cdrm-cosim-numba-")
    except OSError:
        pass  # nowhere to write at all: numba reports it


def _print_error(message: str) -> None:
    try:
        print(message, file=sys.stderr)
    except (OSError, ValueError):  # stderr closed as well
        pass


def _quiet_stdout() -> None:
    """After a closed pipe: send what is left of stdout to /dev/null, so that the flush at
    exit raises nothing."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def _interrupt(signum, _frame) -> None:
    raise _Interrupted(signum)


def _interrupted(interrupt: _Interrupted) -> int:
    """The one line and the exit code of an interrupt outside a run."""
    if interrupt.signal_number == signal.SIGTERM:
        _print_error("terminated (SIGTERM)")
        return EXIT_SIGTERM
    _print_error("interrupted")
    return EXIT_SIGINT


def main(argv: Sequence[str] | None = None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    previous = {}
    if threading.current_thread() is threading.main_thread():
        previous = {number: signal.signal(number, _interrupt) for number in (signal.SIGINT, signal.SIGTERM)}
    parser = None
    try:
        if args_list == ["--version"]:
            print(f"cdrm-cosim {__version__}")
            sys.stdout.flush()
            return 0
        from plant_models.datafiles import ConfigError

        try:
            _numba_cache_fallback()
            with paused():  # importing the command: no collections while its modules pile up
                parser = build_parser(args_list)
                try:
                    args = parser.parse_args(args_list)
                except SystemExit as done:  # --help, --version: printed; a closed pipe shows at the flush
                    sys.stdout.flush()
                    return done.code if isinstance(done.code, int) else 0
            if not getattr(args, "command", None):
                parser.print_help()
                return 2
            if argv is not None:  # called in-process: sys.argv is not this command line (run.json records it)
                args.argv = ["cdrm-cosim", *args_list]
            code = int(args.run(args) or 0)
            sys.stdout.flush()
            return code
        except (UsageError, ConfigError) as err:
            _print_error(f"error: {on_command_line(err, getattr(parser, 'flags', {}))}")
            return 2
    except BrokenPipeError:
        _quiet_stdout()
        return EXIT_SIGPIPE
    except _Interrupted as interrupt:
        return _interrupted(interrupt)
    except KeyboardInterrupt:  # a block or library raising it itself
        _print_error("interrupted")
        return EXIT_SIGINT
    except OSError as err:  # an output that cannot be written: a full disk, a read-only place
        where = f"{err.filename}: " if getattr(err, "filename", None) else ""
        _print_error(f"error: {where}{err.strerror or err}")
        return 2
    except Exception as err:
        interrupt = _interrupt_behind(err)
        if interrupt is None:
            raise
        return _interrupted(interrupt)
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


if __name__ == "__main__":
    sys.exit(main())
