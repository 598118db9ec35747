"""Result files written while a run goes: every row reaches the disk as it is produced, so a
failed or interrupted run keeps what it computed."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Sequence

import numpy as np


class CsvStream:
    """A CSV file with a header line, flushed after every row. Values are written as the
    shortest text that round-trips each float exactly, so equal runs give identical bytes."""

    def __init__(self, path: Path, header: Sequence[str]):
        self.path = Path(path)
        self.header = list(header)
        self._file = None

    def __enter__(self) -> "CsvStream":
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", encoding="utf-8", newline="\n")
        self._file.write(",".join(self.header) + "\n")
        return self

    def write_row(self, values: Iterable[float]) -> None:
        """Write one row (floats, or a numpy array) and flush it to the file."""
        if isinstance(values, np.ndarray):
            values = values.tolist()
        self._file.write(",".join(map(repr, map(float, values))) + "\n")
        self._file.flush()

    def __exit__(self, *exc) -> None:
        self._file.close()
