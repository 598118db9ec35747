"""Coefficients of the fixed-step integrators that ``fmi2DoStep`` can use.

``rk4``
    Classical explicit Runge-Kutta, order 4, 4 derivative evaluations per substep.
    Stable for h*|lambda| < 2.78 on the negative real axis.

``ros34pw2``
    Rosenbrock-W method ROS34PW2 of Rang & Angermann (2005): 4 stages, order 3 for
    *any* matrix J used in place of the Jacobian (W-method), L-stable, stiffly accurate.
    Each substep needs one ``plant_jacobian`` call (which also returns the first stage's
    derivative), three more derivative evaluations and four solves with (I - h*gamma*J).
    Implemented in the transformed variables of Hairer & Wanner (Solving ODEs II, IV.7),
    which need only solves with (I - h*gamma*J), never products with J::

        (I - h*g*J) U_i = h*g * ( f(t + alpha_i h, x + sum_j A_ij U_j) + sum_j C_ij U_j / h )
        x_new = x + sum_i M_i U_i

    with A = alpha Gamma^-1, C = diag(1/gamma) - Gamma^-1, M = b Gamma^-1.  The time
    derivative df/dt is not used: the autonomised system's Jacobian approximation has a
    zero time column, which a W-method allows without loss of order.
"""

from __future__ import annotations

import numpy as np

# ROS34PW2 in the (alpha, gamma, b) form (Rang & Angermann, BIT 45 (2005) 761-787)
_GAMMA = 4.3586652150845900e-01
_ALPHA = [[0.0, 0.0, 0.0, 0.0],
          [8.7173304301691801e-01, 0.0, 0.0, 0.0],
          [8.4457060015369423e-01, -1.1299064236484185e-01, 0.0, 0.0],
          [0.0, 0.0, 1.0, 0.0]]
_GAMMAS = [[_GAMMA, 0.0, 0.0, 0.0],
           [-8.7173304301691801e-01, _GAMMA, 0.0, 0.0],
           [-9.0338057013044082e-01, 5.4180672388095326e-02, _GAMMA, 0.0],
           [2.4212380706095346e-01, -1.2232505839045147e+00, 5.4526025533510214e-01, _GAMMA]]
_B = [2.4212380706095346e-01, -1.2232505839045147e+00, 1.5452602553351020e+00, _GAMMA]


def ros34pw2() -> dict:
    """Transformed coefficients: gamma, A (4x4), C (4x4), M (4), alpha_i (stage times)."""
    alpha, gam, b = np.array(_ALPHA), np.array(_GAMMAS), np.array(_B)
    gi = np.linalg.inv(gam)
    return {
        "stages": 4,
        "gamma": _GAMMA,
        "A": alpha @ gi,
        "C": np.diag(1.0 / np.diag(gam)) - gi,
        "M": b @ gi,
        "alpha": alpha.sum(axis=1),
    }


def ros34pw2_c() -> str:
    """C declarations of the ROS34PW2 coefficients for ``fmugen_plant.h``."""
    co = ros34pw2()

    def arr(v) -> str:
        return "{" + ", ".join(repr(float(x)) for x in np.ravel(v)) + "}"

    return "\n".join([
        "/* ROS34PW2 (Rang & Angermann 2005), transformed coefficients (Hairer & Wanner IV.7) */",
        f"#define FMUGEN_ROSW_STAGES {co['stages']}",
        f"static const double fmugen_rw_gamma = {co['gamma']!r};",
        f"static const double fmugen_rw_a[16] = {arr(co['A'])};",
        f"static const double fmugen_rw_c[16] = {arr(co['C'])};",
        f"static const double fmugen_rw_m[4] = {arr(co['M'])};",
        f"static const double fmugen_rw_alpha[4] = {arr(co['alpha'])};",
    ])


__all__ = ["ros34pw2", "ros34pw2_c"]
