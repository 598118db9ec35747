"""The README's cheap numbers, reproduced by the commands it prints beside them: each workspace
map's share of its box, from the `cdrm-cosim workspace` command of
docs/figures/make_workspace_figures.sh that drew it."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest

from cdrm_cosim import cli

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "docs" / "figures" / "make_workspace_figures.sh"
#: the README's caption of each map (robot, its name there)
CAPTIONS = {"kntu": "KNTU:", "lcdr": "LCDR:", "cdrm8": "CDRM (cdrm8):", "cogiro": "CoGiRo:"}


def _commands() -> dict[str, list[str]]:
    """The script's workspace commands by robot (continuation lines joined)."""
    text = SCRIPT.read_text().replace("\\\n", " ")
    commands = {}
    for line in text.splitlines():
        if line.startswith("cdrm-cosim workspace "):
            words = shlex.split(line)
            commands[words[2]] = words[1:]
    return commands


def _readme_share(caption: str) -> float:
    """The share (%) the README's caption of a map gives: the number before "%" in its cell."""
    cell = next(c for c in (ROOT / "README.md").read_text().split("|") if c.strip().strip("*").startswith(caption))
    return float(re.findall(r"([\d.]+) %", cell)[-1])


@pytest.mark.parametrize("robot", sorted(CAPTIONS))
def test_a_workspace_share_is_what_its_command_gives(tmp_path, robot):
    words = _commands()[robot]
    out = words.index("--out")
    words[out + 1] = str(tmp_path / robot)
    assert cli.main([*words, "--no-figures"]) == 0
    summary = json.loads((tmp_path / robot / "workspace.json").read_text())
    (criterion,) = summary["criteria"]
    assert 100.0 * summary["criteria"][criterion]["fraction_of_box"] == pytest.approx(_readme_share(CAPTIONS[robot]),
                                                                                      abs=0.05)
