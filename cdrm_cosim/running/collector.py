"""When Python's cyclic garbage collector runs in a command: paused while the command starts
up, frozen before it forks.

- **Start-up.** Importing numpy, numba, fmpy and matplotlib and building an experiment's
  blocks makes ~200 000 long-lived objects; the collector, triggered every 700 allocations,
  traverses them again and again while they pile up (loading the flagship's two experiments:
  472 young, 42 middle and 3 full collections, ~0.14 of 1.7 CPU s). :func:`paused` holds it
  for the start-up; the objects are collected once after it.
- **Forks.** :func:`freeze_for_forks` before a command forks (parallel parts, figures).
"""

from __future__ import annotations

import contextlib
import gc
from typing import Iterator


@contextlib.contextmanager
def paused() -> Iterator[None]:
    """No automatic collection inside the block (explicit ``gc.collect`` still works); the
    collector is as it was after it."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def freeze_for_forks() -> None:
    """Move every object of this process into the garbage collector's permanent generation
    (``gc.freeze``), for a command that is about to fork: a child's collections then scan
    only the objects it makes, instead of the ~200 000 it inherits (and writing to their
    headers, which copies the pages they share with this process). Measured on a run's block
    figures drawn in a forked child: about 10 % less CPU. For short-lived command processes
    only: the frozen objects are never collected as cyclic garbage (a notebook calling the API
    would keep every cycle made before the call). The garbage there is collected first."""
    gc.collect()
    gc.freeze()
