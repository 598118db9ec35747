"""Sub-commands of ``cdrm-cosim``: each module has NAME, HELP, add_arguments(parser), run(args).

A module is imported only when its command is chosen (:func:`load`); the command list reads
each module's NAME and HELP from its source (:func:`summaries`), so ``cdrm-cosim --help``
imports none of them, nor numba, matplotlib or fmpy behind them.
"""

from __future__ import annotations

import ast
import importlib
from functools import lru_cache
from pathlib import Path
from types import ModuleType

#: the command modules, in the order ``--help`` lists them
MODULES = ("run", "validate", "sweep", "list_", "plot", "report", "draw", "animate", "inverse_dynamics", "export_fmus",
           "export_ssp", "bench", "import_caspr", "workspace")


@lru_cache(maxsize=1)
def summaries() -> tuple[tuple[str, str, str], ...]:
    """(NAME, HELP, module) of every command, read from the modules' source without importing them."""
    found = []
    for module in MODULES:
        tree = ast.parse((Path(__file__).parent / f"{module}.py").read_text(encoding="utf-8"))
        constants = {target.id: node.value.value for node in tree.body if isinstance(node, ast.Assign)
                     for target in node.targets if isinstance(target, ast.Name) and target.id in ("NAME", "HELP")
                     and isinstance(node.value, ast.Constant)}
        found.append((constants["NAME"], constants["HELP"], module))
    return tuple(found)


def load(module: str) -> ModuleType:
    """The command module ``module`` (one of :data:`MODULES`), imported now."""
    return importlib.import_module(f"cdrm_cosim.commands.{module}")
