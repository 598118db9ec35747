"""On a terminal, a run whose loading takes long says what it is doing (a cold first run builds
FMUs and compiles kernels); a pipe or a log gets nothing extra."""

from __future__ import annotations

import os
import pty
import subprocess
import sys
from pathlib import Path

from cdrm_cosim.commands.run import PREPARING

EXPERIMENT = Path(__file__).resolve().parents[1] / "experiments" / "kntu_generic_pd.toml"


def _run(out: Path, terminal: bool) -> tuple[int, str]:
    """``cdrm-cosim run`` with the note due at once (delay 0), stderr on a pseudo-terminal or a
    pipe: (exit code, what stderr got)."""
    args = [sys.executable, "-m", "cdrm_cosim.cli", "run", str(EXPERIMENT), "--no-figures", "--out", str(out),
            "--set", "experiment.duration=0.01"]
    env = {**os.environ, "CDRM_COSIM_NOTE_DELAY": "0"}
    if not terminal:
        done = subprocess.run(args, capture_output=True, text=True, env=env)
        return done.returncode, done.stderr
    leader, follower = pty.openpty()
    process = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=follower, env=env)
    os.close(follower)
    received = []
    while True:  # until the child closes the terminal (EIO) or ends it
        try:
            data = os.read(leader, 4096)
        except OSError:
            break
        if not data:
            break
        received.append(data)
    os.close(leader)
    return process.wait(), b"".join(received).decode(errors="replace")


def test_the_note_shows_on_a_terminal_only(tmp_path):
    code, terminal = _run(tmp_path / "terminal", terminal=True)
    assert code == 0 and PREPARING in terminal.replace("\r\n", "\n").replace("\n", " ")
    code, piped = _run(tmp_path / "piped", terminal=False)
    assert code == 0 and "preparing" not in piped
