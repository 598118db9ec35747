"""A note on a terminal when a command's preparation takes long: a cold first run builds its
plant FMUs (gcc) and compiles the numba kernels (up to a minute on a busy machine) before
anything else shows, and a silent wait looks like a hang.

    with note_if_slow("preparing ..."):
        plan = load_everything()

prints the note on stderr once ``CDRM_COSIM_NOTE_DELAY`` seconds (default 2) have passed
inside the block, only when stderr is a terminal (a log or a pipe gets nothing extra)."""

from __future__ import annotations

import contextlib
import os
import sys
import threading

#: seconds inside the block before the note is printed (``CDRM_COSIM_NOTE_DELAY`` overrides)
DELAY_S = 2.0


@contextlib.contextmanager
def note_if_slow(text: str):
    if not sys.stderr.isatty():
        yield
        return
    try:
        delay = float(os.environ.get("CDRM_COSIM_NOTE_DELAY", DELAY_S))
    except ValueError:
        delay = DELAY_S
    timer = threading.Timer(delay, lambda: print(text, file=sys.stderr, flush=True))
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
