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

``ros2``
    Rosenbrock-W method ROS2 of Verwer, Spee, Blom & Hundsdorfer (SIAM J. Sci. Comput. 20
    (1999) 1456-1480), gamma = 1 + 1/sqrt(2): 2 stages, order 2 for any J, L-stable. Per
    substep one ``plant_jacobian`` call, one more derivative evaluation and two solves::

        (I - h*g*J) k1 = h f(x),   (I - h*g*J) k2 = h f(x + k1) - 2 k1,
        x_new = x + 3/2 k1 + 1/2 k2

    which is the transformed form above with U_i = g k_i.  About half the cost of a
    ROS34PW2 substep; the choice for short communication steps where order 3 buys little.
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


def ros2() -> dict:
    """Transformed coefficients of ROS2 (same keys as :func:`ros34pw2`)."""
    g = 1.0 + 1.0 / np.sqrt(2.0)
    return {
        "stages": 2,
        "gamma": g,
        "A": np.array([[0.0, 0.0], [1.0 / g, 0.0]]),
        "C": np.array([[0.0, 0.0], [-2.0 / g, 0.0]]),
        "M": np.array([1.5 / g, 0.5 / g]),
        "alpha": np.array([0.0, 1.0]),
    }


#: The Rosenbrock-W integrators by name: their transformed coefficients.
ROSENBROCK = {"ros34pw2": ros34pw2, "ros2": ros2}


def rosenbrock_c(name: str) -> str:
    """C declarations of a Rosenbrock-W method's coefficients for ``fmugen_plant.h``."""
    co = ROSENBROCK[name]()
    s = co["stages"]

    def arr(v) -> str:
        return "{" + ", ".join(repr(float(x)) for x in np.ravel(v)) + "}"

    return "\n".join([
        f"/* {name.upper()}, transformed coefficients (Hairer & Wanner IV.7) */",
        f"#define FMUGEN_ROSW_STAGES {s}",
        f"static const double fmugen_rw_gamma = {float(co['gamma'])!r};",
        f"static const double fmugen_rw_a[{s * s}] = {arr(co['A'])};",
        f"static const double fmugen_rw_c[{s * s}] = {arr(co['C'])};",
        f"static const double fmugen_rw_m[{s}] = {arr(co['M'])};",
        f"static const double fmugen_rw_alpha[{s}] = {arr(co['alpha'])};",
    ])


__all__ = ["ROSENBROCK", "ros2", "ros34pw2", "rosenbrock_c"]
