"""Compiled (numba) kernels of the KNTU planar robot's controller side
(``docs/families/kntu.md``): the Jacobian in Babaghasabha et al.'s form (linear in the kinematic
parameters b, with measured cable lengths), the kinematic regressor Y_K, and one step of the
task-space adaptive law. They write into preallocated arrays, for the per-tick blocks."""

from __future__ import annotations

import math

from numba import njit

from cdrm_cosim.cable.one_redundancy import allocate_one_redundancy_into, gram_entry, solve3_scalars

_JIT = dict(cache=True, fastmath=False, error_model="numpy")


@njit(**_JIT)
def jacobian_transpose_into(x, lengths, b, geometry, out):
    """Jᵀ (3 × 4) into ``out``: S_ix = (x_G − s_x x_A/2 + R_B cos φ_i)/l_i,
    S_iy = (y_G − s_y y_A/2 + R_B sin φ_i)/l_i,
    S_iz = (R_B(y_G cos φ_i − x_G sin φ_i) + s_x (x_A R_B)/2 sin φ_i − s_y (y_A R_B)/2 cos φ_i)/l_i;
    ``geometry`` rows: the attachment angles θ_Bi, the winch signs s_x and s_y (``KntuRobot.geometry_rows``)."""
    angles, signs_x, signs_y = geometry[0], geometry[1], geometry[2]
    for i in range(4):
        phi = x[2] + angles[i]
        c, s = math.cos(phi), math.sin(phi)
        out[0, i] = (x[0] - signs_x[i] * b[0] / 2 + b[2] * c) / lengths[i]
        out[1, i] = (x[1] - signs_y[i] * b[1] / 2 + b[2] * s) / lengths[i]
        out[2, i] = (b[2] * (x[1] * c - x[0] * s) + signs_x[i] * b[3] / 2 * s - signs_y[i] * b[4] / 2 * c) / lengths[i]


@njit(**_JIT)
def kinematic_regressor_into(x, lengths, internal, geometry, out):
    """Y_K(x, L, Q) (3 × 5) of the paper's Eq. 22 into ``out`` (``geometry`` as above)."""
    angles, signs_x, signs_y = geometry[0], geometry[1], geometry[2]
    for r in range(3):
        for k in range(5):
            out[r, k] = 0.0
    for i in range(4):
        phi = x[2] + angles[i]
        c, s = math.cos(phi), math.sin(phi)
        q_l = internal[i] / lengths[i]
        out[0, 0] -= 0.5 * signs_x[i] * q_l
        out[0, 2] += c * q_l
        out[1, 1] -= 0.5 * signs_y[i] * q_l
        out[1, 2] += s * q_l
        out[2, 2] += (x[1] * c - x[0] * s) * q_l
        out[2, 3] += 0.5 * signs_x[i] * s * q_l
        out[2, 4] -= 0.5 * signs_y[i] * c * q_l


@njit(**_JIT)
def adaptive_step(x, xd, x_d, xd_d, xdd_d, gains, gravity, a_hat, dt, out, a_used):
    """One step of the paper's Eq. 9-18 (C = 0): x̃ = x − x_d, S = x̃̇ + Λx̃, ẍ_r = ẍ_d − Λx̃̇,
    f = Y_D(ẍ_r) â − K_D S, then â ← â − dt Γ Y_Dᵀ S (Γ = Γ_D⁻¹). ``gains`` rows: Λ, K_D (3
    each) and Γ (2, in row 2); ``out`` rows: f, S, x̃; ``a_used`` gets the â of this step's f."""
    a_used[0], a_used[1] = a_hat[0], a_hat[1]
    for k in range(3):
        error = x[k] - x_d[k]
        rate_error = xd[k] - xd_d[k]
        out[1, k] = rate_error + gains[0, k] * error
        out[2, k] = error
    xdd_r0 = xdd_d[0] - gains[0, 0] * (xd[0] - xd_d[0])
    xdd_r1 = xdd_d[1] - gains[0, 1] * (xd[1] - xd_d[1])
    xdd_r2 = xdd_d[2] - gains[0, 2] * (xd[2] - xd_d[2])
    out[0, 0] = xdd_r0 * a_hat[0] - gains[1, 0] * out[1, 0]
    out[0, 1] = (xdd_r1 + gravity) * a_hat[0] - gains[1, 1] * out[1, 1]
    out[0, 2] = xdd_r2 * a_hat[1] - gains[1, 2] * out[1, 2]
    a_hat[0] -= dt * gains[2, 0] * (xdd_r0 * out[1, 0] + (xdd_r1 + gravity) * out[1, 1])
    a_hat[1] -= dt * gains[2, 1] * xdd_r2 * out[1, 2]


@njit(**_JIT)
def pose_rate_into(x, lengths, rates, b, geometry, jacobian_t, out):
    """ẋ = J⁺ L̇ = (JᵀJ)⁻¹ Jᵀ L̇ (least squares over the 4 cables) into ``out``; J from the pose,
    the measured lengths and b; ``jacobian_t`` is scratch (3 × 4); nothing is allocated."""
    jacobian_transpose_into(x, lengths, b, geometry, jacobian_t)
    out[0], out[1], out[2] = solve3_scalars(
        gram_entry(jacobian_t, 0, 0), gram_entry(jacobian_t, 0, 1), gram_entry(jacobian_t, 0, 2),
        gram_entry(jacobian_t, 1, 0), gram_entry(jacobian_t, 1, 1), gram_entry(jacobian_t, 1, 2),
        gram_entry(jacobian_t, 2, 0), gram_entry(jacobian_t, 2, 1), gram_entry(jacobian_t, 2, 2),
        _projected(jacobian_t, rates, 0), _projected(jacobian_t, rates, 1), _projected(jacobian_t, rates, 2))


@njit(**_JIT)
def _projected(jacobian_t, rates, r):
    """(Jᵀ L̇)[r], summed over the cables in order."""
    value = 0.0
    for i in range(4):
        value += jacobian_t[r, i] * rates[i]
    return value


@njit(**_JIT)
def kinematic_adaptation_step(sliding, x, lengths, internal, geometry, gamma, dt, regressor, b_hat):
    """b̂ ← b̂ − dt Γ Y_K(x, L, Q)ᵀ S in place (Eq. 25); ``regressor`` is scratch (3 × 5)."""
    kinematic_regressor_into(x, lengths, internal, geometry, regressor)
    for k in range(5):
        b_hat[k] -= dt * gamma[k] * (regressor[0, k] * sliding[0] + regressor[1, k] * sliding[1]
                                     + regressor[2, k] * sliding[2])


@njit(**_JIT)
def internal_force_into(wrench, x, lengths, b, geometry, t_min, t_max, structure, tension, internal, status):
    """The internal-force block's allocation in one call: Ĵᵀ from the measured pose and lengths
    and b̂, then τ = t̄ + Q with −Ĵᵀτ = f (``structure`` scratch, 3 × 4); ``status[0]`` 0 when
    feasible, else 1."""
    jacobian_transpose_into(x, lengths, b, geometry, structure)
    for r in range(3):
        for c in range(4):
            structure[r, c] = -structure[r, c]
    status[0] = allocate_one_redundancy_into(structure, wrench, t_min, t_max, tension, internal)
