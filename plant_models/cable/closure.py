"""Can a robot's cables hold its platform? The load-time check of every cable robot's file
(``docs/families/*.md``, "Degenerate robots").

A structure matrix ``A`` (m × n: m wrench components, n cables) maps tensions to the wrench
the cables apply, ``wrench = A t``; cables only pull, t ≥ 0.

- :func:`force_closure`: the cables can balance *any* wrench (a fully constrained robot):
  ``A`` has full row rank m and a strictly positive vector in its null space (then the
  columns positively span R^m). The null space comes from the SVD; with one redundant cable
  (n = m + 1) the test is the sign of its one null vector; with more, a candidate (the
  projection of (1, …, 1) on the null space) is checked first and only when it fails does an
  LP decide (scipy's ``linprog``, HiGHS): max s subject to N y ≥ s, N y ≤ 1 (N the null-space
  basis), force closure iff s > 0.
- :func:`holds_static_wrench`: some t with t_min ≤ t ≤ t_max gives ``A t = w`` (gravity at the
  home pose, for a robot relying on it, or for a force-closed robot whose bounds may still
  be too tight). A candidate (the least-squares solution lifted along the positive null
  vector until every cable reaches t_min) is checked first; when it exceeds t_max an LP
  (``linprog``, HiGHS, min Σt) decides; only an LP that reports infeasible refuses.

Both return ``None`` when the property holds, else the reason (one short line). The LP is
only imported when a candidate fails, so a good robot file costs no scipy import.

:func:`refuse_or_warn` turns a reason into the loader's behaviour: a one-line
:class:`~plant_models.datafiles.ConfigError`, or — when the file declares
``[robot] allow_degenerate = true`` — a one-line warning on stderr (once per process and
file) that :func:`robot_warnings` hands to the run (run.json's ``warnings``).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Iterable

import numpy as np

from plant_models.datafiles import ConfigError

#: singular values below this fraction of the largest count as zero (rank)
RANK_RTOL = 1e-9
#: a tension vector is strictly positive when its smallest entry exceeds this fraction of its largest
POSITIVE_RTOL = 1e-9
#: the robot-file key that accepts a degenerate robot on purpose
ALLOW_KEY = "robot.allow_degenerate"


def _null_space(A: np.ndarray) -> tuple[int, np.ndarray]:
    """(rank, orthonormal null-space basis n × (n − rank)) of ``A`` by the SVD."""
    _u, s, vt = np.linalg.svd(A, full_matrices=True)
    rank = int(np.sum(s > RANK_RTOL * s[0])) if s.size and s[0] > 0 else 0
    return rank, vt[rank:].T


def _strictly_positive(t: np.ndarray) -> bool:
    return t.size > 0 and float(t.min()) > POSITIVE_RTOL * float(np.abs(t).max())


def positive_null_vector(A: np.ndarray) -> np.ndarray | None:
    """A strictly positive t with A t = 0 (largest entry 1), or None when there is none or
    ``A`` has not full row rank."""
    A = np.asarray(A, dtype=float)
    m, n = A.shape
    if not np.all(np.isfinite(A)):
        return None
    rank, N = _null_space(A)
    if rank < m or N.shape[1] == 0:
        return None
    if N.shape[1] == 1:  # one redundant cable: the sign test of its null vector
        t = N[:, 0] * (1.0 if N[:, 0].sum() >= 0 else -1.0)
        return t / np.abs(t).max() if _strictly_positive(t) else None
    t = N @ (N.T @ np.ones(n))  # a candidate: (1, …, 1) projected on the null space
    if _strictly_positive(t):
        return t / np.abs(t).max()
    from scipy.optimize import linprog  # only for a robot the candidate cannot prove

    k = N.shape[1]
    result = linprog(np.r_[np.zeros(k), -1.0],
                     A_ub=np.block([[-N, np.ones((n, 1))], [N, np.zeros((n, 1))]]),
                     b_ub=np.r_[np.zeros(n), np.ones(n)],
                     bounds=[(None, None)] * k + [(None, 1.0)], method="highs")
    if result.status != 0 or -result.fun <= POSITIVE_RTOL:
        return None
    t = N @ result.x[:k]
    return t / np.abs(t).max() if _strictly_positive(t) else None


def _never_refused_on_doubt(check):
    """A check whose numerics fail (an SVD that does not converge, an LP refusing its input)
    refuses nothing: only a decided failure refuses a robot file."""
    def guarded(*args):
        try:
            return check(*args)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError):
            return None
    guarded.__doc__, guarded.__name__, guarded.__wrapped__ = check.__doc__, check.__name__, check
    return guarded


@_never_refused_on_doubt
def force_closure(A) -> str | None:
    """None when the cables of ``A`` (m × n, wrench = A t) can balance any wrench with
    positive tensions (full row rank and a strictly positive null vector), else the reason."""
    A = np.asarray(A, dtype=float)
    m, n = A.shape
    if not np.all(np.isfinite(A)):
        return "the structure matrix is not finite (a cable of zero length?)"
    rank, N = _null_space(A)
    if rank < m:
        return f"the structure matrix has rank {rank} < {m}"
    if N.shape[1] == 0:
        return f"{n} cables for {m} wrench components leave no strictly positive tension vector in its null space"
    if positive_null_vector(A) is None:
        return "no strictly positive tension vector in its null space"
    return None


@_never_refused_on_doubt
def holds_static_wrench(A, w, t_min, t_max) -> str | None:
    """None when some t with t_min ≤ t ≤ t_max gives ``A t = w``, else the reason; each bound
    one value for every cable or one per cable (n)."""
    A = np.asarray(A, dtype=float)
    w = np.asarray(w, dtype=float)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(w))):
        return "the structure matrix or the wrench is not finite"
    low = np.broadcast_to(np.asarray(t_min, dtype=float), (A.shape[1],))
    high = np.broadcast_to(np.asarray(t_max, dtype=float), (A.shape[1],))
    scale = max(float(np.abs(w).max(initial=0.0)), 1.0)
    t, *_ = np.linalg.lstsq(A, w, rcond=None)
    direction = positive_null_vector(A)
    if direction is not None:  # the candidate: lift along the positive null vector to t_min
        t = t + np.max((low - t) / direction) * direction
        if (np.abs(A @ t - w).max() <= 1e-9 * scale and np.all(t >= low * (1 - 1e-12))
                and np.all(t <= high * (1 + 1e-12))):
            return None
    from scipy.optimize import linprog  # only when the candidate does not prove it

    result = linprog(np.ones(A.shape[1]), A_eq=A, b_eq=w, bounds=np.column_stack((low, high)), method="highs")
    if result.status == 2:
        uniform = np.all(low == low[0]) and np.all(high == high[0])
        within = f"[{low[0]:g}, {high[0]:g}] N" if uniform else "each cable's [t_min, t_max]"
        return f"no tensions within {within} hold it"
    return None  # feasible (or HiGHS undecided: not refused on a doubt)


_WARNINGS: dict[str, list[str]] = {}


def _key(path: str | Path) -> str:
    try:
        return str(Path(path).resolve())
    except (OSError, ValueError, RuntimeError):
        return str(path)


def refuse_or_warn(path: str | Path, key: str, reason: str | None, allowed: bool) -> None:
    """Nothing when ``reason`` is None; else a one-line ConfigError naming ``path``, ``key``
    and the reason, or — when the file ``allowed`` it (``[robot] allow_degenerate = true``) — a
    one-line warning on stderr, once per process and file, kept for :func:`robot_warnings`."""
    if reason is None:
        return
    if not allowed:
        raise ConfigError(path, key, f"{reason} ([robot] allow_degenerate = true accepts it)")
    message = str(ConfigError(path, key, f"{reason} (accepted: {ALLOW_KEY} = true)"))
    kept = _WARNINGS.setdefault(_key(path), [])
    if message not in kept:
        kept.append(message)
        try:
            print(f"warning: {message}", file=sys.stderr, flush=True)
        except (OSError, ValueError):  # stderr closed
            pass


def robot_warnings(paths: Iterable[str | Path]) -> list[str]:
    """The warnings of the robot files at ``paths`` that were accepted with
    ``allow_degenerate`` in this process (each once, in the order of ``paths``)."""
    found: list[str] = []
    for path in paths:
        for message in _WARNINGS.get(_key(path), ()):
            if message not in found:
                found.append(message)
    return found
