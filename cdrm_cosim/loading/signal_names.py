"""The name of every element of a recorded signal, from the robot model nearest its block.

A column ``block.port[k]`` (k from 1) is named after the robot model nearest the block (its
own ``robot``, a plant's robot file, or that of a block it is connected to): the model's
``dof_names`` when the port has n_dof elements, its ``cable_names`` when it has one per cable,
its motors' names (``motor1_1``, the motor of ``cable1_1``) for a motor's or drive's signal, the
parameter names of an estimate whose block records its ``estimate_layout`` (the CDRM's θ̂);
otherwise the column's own element (``q[3]``). run.json's ``signals`` give these names
(``elements``), the figures and the report label their lines with them.

The names are read from ``metadata``, shaped as run.json: ``resolved_experiment`` (plants,
connections), ``blocks`` (each block's ``parameters`` and ``estimate_layout``) and
``experiment_file`` (robot files relative to it).
"""

from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path


@lru_cache(maxsize=32)
def _load_model_cached(robot: str):
    from cdrm_cosim.family import load_model

    return load_model(robot)


def load_model_quietly(robot: str | None):
    """The model of robot file or name ``robot``; None when there is none or it does not load."""
    if not robot:
        return None
    try:
        return _load_model_cached(robot)
    except Exception:  # noqa: BLE001 - a name is not worth failing a run for
        return None


def _robot_of(metadata: dict, block: str) -> str | None:
    """The robot file a block names itself (a plant's ``robot``, a block's ``robot`` parameter)."""
    resolved = metadata.get("resolved_experiment") or {}
    plants = resolved.get("plants") or {}
    robot = None
    if isinstance(plants.get(block), dict):
        robot = plants[block].get("robot")
    elif block == "plant" and isinstance(resolved.get("plant"), dict):
        robot = resolved["plant"].get("robot")
    else:
        parameters = ((metadata.get("blocks") or {}).get(block) or {}).get("parameters") or {}
        robot = parameters.get("robot") if isinstance(parameters, dict) else None
    if not isinstance(robot, str):
        return None
    if robot.endswith(".toml") and not Path(robot).is_absolute():
        robot = str(Path(metadata.get("experiment_file") or ".").parent / robot)
    return robot


def _connections(metadata: dict) -> list[tuple[str, str, str, str]]:
    """(source block, source port, target block, target port) of every connection."""
    pairs = []
    for text in (metadata.get("resolved_experiment") or {}).get("connections") or ():
        source, _, target = str(text).partition("->")
        (sb, _, sp), (tb, _, tp) = source.strip().partition("."), target.strip().partition(".")
        if sp and tp:
            pairs.append((sb, sp, tb, tp))
    return pairs


def model_near(metadata: dict, block: str):
    """The robot model of ``block``, else of the first block connected to it that has one."""
    model = load_model_quietly(_robot_of(metadata, block))
    if model is not None:
        return model
    for sb, _sp, tb, _tp in _connections(metadata):
        other = tb if sb == block else sb if tb == block else None
        if other is not None:
            model = load_model_quietly(_robot_of(metadata, other))
            if model is not None:
                return model
    return None


def _port_of(column: str) -> tuple[str, str]:
    block, _, element = column.partition(".")
    return block, element.split("[")[0]


def _index_of(column: str) -> int | None:
    match = re.search(r"\[(\d+)\]$", column)
    return int(match.group(1)) - 1 if match else None


def element_names(metadata: dict, columns: list[str], model=None, pretty: bool = True) -> list[str]:
    """A name per column of one signal: the model's dof / cable / motor / θ̂ names where the
    element count matches, else the column's element name (``q[3]``); ``pretty``: a
    coordinate as a figure labels it (``phi_G`` as φ_G, :func:`pretty_name`)."""
    if not columns:
        return []
    block, port = _port_of(columns[0])
    fallback = [c.partition(".")[2] for c in columns]
    layout = theta_layout(metadata, columns)
    if layout is not None:
        return layout["names"]
    model = model if model is not None else model_near(metadata, block)
    indices = [_index_of(c) for c in columns]
    if model is None or None in indices:
        return fallback
    n = max(indices) + 1
    cables = list(getattr(model, "cable_names", []) or [])
    dofs = list(getattr(model, "dof_names", []) or [])
    drives = getattr(model, "drives", None) or ()
    motors = [motor_name(k, [cables[c] for c in drive]) for k, drive in enumerate(drives)] if cables else []
    if any(word in port for word in ("motor", "drive")):
        # a motor's signal, one per motor: named by motor (the motor of cable1_1: motor1_1)
        if not motors and cables:
            motors = [motor_name(k, [cable]) for k, cable in enumerate(cables)]
        candidates = [motors, dofs]
    elif any(word in port for word in ("tension", "cable")):
        candidates = [cables, motors, dofs]
    else:
        candidates = [[pretty_name(d) if pretty else d for d in dofs], cables, motors]
    for names in candidates:
        if names and len(names) == n:
            return [names[i] for i in indices]
    return fallback


def motor_name(k: int, cables: list[str]) -> str:
    """The name of motor ``k`` (0-based) driving ``cables``: ``motor1_1`` for the one motor of
    ``cable1_1``, ``motor3`` for ``cable3``'s, ``motor2 (cable3+cable4)`` for a motor of two."""
    if len(cables) == 1 and cables[0].startswith("cable"):
        return "motor" + cables[0][len("cable"):]
    return f"motor{k + 1}" + (f" ({'+'.join(cables)})" if cables else "")


def theta_layout(metadata: dict, columns: list[str]) -> dict | None:
    """The layout of an estimate's columns — names (``link1.mcx``), kinds, bodies and units per
    entry — from the block's ``estimate_layout`` in run.json (the CDRM's ``cdrm_adaptive``
    records its θ̂ there); None for a signal without one."""
    if not columns:
        return None
    block, port = _port_of(columns[0])
    spec = (metadata.get("blocks") or {}).get(block) or {}
    layout = (spec.get("estimate_layout") or {}).get(port)
    if not layout:
        return None
    indices = [_index_of(c) for c in columns]
    if None in indices or max(indices) >= len(layout["names"]):
        return None
    names = layout["names"]
    full = {"names": names, "kinds": layout["kinds"], "units": layout["units"],
            "groups": [name.split(".")[0] for name in names],  # body (or joint, for friction)
            "members": [name.split(".", 1)[1] for name in names]}
    return {key: [values[i] for i in indices] for key, values in full.items()}


#: spelt-out Greek letters and their symbols
GREEK = {"alpha": "α", "beta": "β", "gamma": "γ", "delta": "δ", "theta": "θ", "phi": "φ", "psi": "ψ",
          "omega": "ω", "lambda": "λ", "tau": "τ"}


def pretty_name(name: str) -> str:
    """A coordinate's name in its own terms: ``phi_G`` as φ_G, ``theta_x`` as θ_x (spelt-out Greek
    letters at the start of a name or after an underscore)."""
    return re.sub(r"(?<![A-Za-z])(" + "|".join(GREEK) + r")(?![a-z])", lambda m: GREEK[m.group(1)], name)
