"""Compiled (numba) regressor kernels of the CDRM chain (docs/families/cdrm.md, Wang et al. Eq. 38-45).

The chain is the one of :mod:`cdrm_cosim.families.cdrm.kernels`: 2N bodies, body b (0-based)
turns about ŷ (b even: cross of universal joint b//2 + 1) or ẑ (b odd: link b//2 + 1) of its
own frame, which sits at the joint centre; a pitch body b > 0 sits ``link_pitch`` along x of
its parent. Twists V = (ω, v) and wrenches F = (n, f) in body frames (Lynch & Park).

Dynamic parameters per body (Pinocchio's order, inertia about the body-frame origin):
θ_b = (m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz); then one viscous friction
coefficient per joint. A body's spatial momentum is linear in θ_b:
    G_b V = (Ī_o ω + h × v, m v + ω × h),  h = m c,   written G_b V = A(V) θ_b (6 × 10).

Slotine-Li regressor: with V_b = J_b q̇, V_r,b = J_b q̇_r and A_r,b = J_b q̈_r + J̇_b q̇_r
(J̇_b the time derivative of the body-frame Jacobian; recursively
A_r,b = X A_r,p + S q̈_r,b + V_r,b × S q̇_b, base A_r,0 = (0, -g) for gravity),
    F_b = G_b A_r,b + ½[V_b ×* (G_b V_r,b) + V_r,b ×* (G_b V_b) + G_b (V_b × V_r,b)],
    τ_j = S_jᵀ Σ_{b ≥ j} X*_{j←b} F_b + F_v,j q̇_r,j.
This is the body-level Coriolis factor B(V) = ½[(V×*)G + (G V)×̄* - G(V×)] of Echeandia &
Wensing (2021), stated there for world-frame J̇_s, moved to body coordinates
(X J̇_s q̇_r = J̇_b q̇_r + V_b × V_r,b flips the sign of the last term); its joint-space C is
the Christoffel factor, so Ṁ - 2C is skew-symmetric and C(q, q̇)q̇_r is symmetric in (q̇, q̇_r).
F_b is linear in θ_b, so its 6 × 10 regressor is propagated to every ancestor joint: an
O(n²) fill of the lower block-triangular regressor. With q̇_r = q̇ it is the standard
regressor Y₀(q, q̇, q̈) of M q̈ + C q̇ + G + F_v q̇ (the bracket becomes V ×* G V).

Kernels write into caller-owned arrays and allocate nothing: 3-vectors are tuples.
"""

from __future__ import annotations

import math

from numba import njit

from cdrm_cosim.vec3 import INLINE as _INLINE
from cdrm_cosim.vec3 import JIT as _JIT
from cdrm_cosim.vec3 import add as _add
from cdrm_cosim.vec3 import cross as _cross
from cdrm_cosim.vec3 import scale as _scale

#: dynamic parameters per body, in order (Pinocchio's ``Inertia.toDynamicParameters``)
BODY_PARAMETERS = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
N_BODY = len(BODY_PARAMETERS)
#: work array columns per body: twist V (6), reference twist V_r (6), reference accel A_r (6), cos, sin
WORK_COLUMNS = 20


@njit(**_INLINE)
def _rot_t(pitch, c, s, x):
    """Rᵀ x for R = Rot(ŷ) (pitch) or Rot(ẑ) (yaw) with cos c, sin s."""
    if pitch:
        return (c * x[0] - s * x[2], x[1], s * x[0] + c * x[2])
    return (c * x[0] + s * x[1], -s * x[0] + c * x[1], x[2])


@njit(**_INLINE)
def _rot(pitch, c, s, x):
    """R x for R = Rot(ŷ) (pitch) or Rot(ẑ) (yaw) with cos c, sin s."""
    if pitch:
        return (c * x[0] + s * x[2], x[1], -s * x[0] + c * x[2])
    return (c * x[0] - s * x[1], s * x[0] + c * x[1], x[2])


@njit(**_INLINE)
def _cross_offset(a, o):
    """a × (o, 0, 0)."""
    return (0.0, a[2] * o, -a[1] * o)


@njit(**_INLINE)
def _momentum_column(k, w, v):
    """Column k of A(V): the spatial momentum (n, f) per unit of parameter k, V = (w, v)."""
    z = (0.0, 0.0, 0.0)
    if k == 0:  # m
        return z, v
    if k == 1:  # h_x: n = e_x × v, f = ω × e_x
        return (0.0, -v[2], v[1]), (0.0, w[2], -w[1])
    if k == 2:  # h_y
        return (v[2], 0.0, -v[0]), (-w[2], 0.0, w[0])
    if k == 3:  # h_z
        return (-v[1], v[0], 0.0), (w[1], -w[0], 0.0)
    if k == 4:  # I_xx
        return (w[0], 0.0, 0.0), z
    if k == 5:  # I_xy
        return (w[1], w[0], 0.0), z
    if k == 6:  # I_yy
        return (0.0, w[1], 0.0), z
    if k == 7:  # I_xz
        return (w[2], 0.0, w[0]), z
    if k == 8:  # I_yz
        return (0.0, w[2], w[1]), z
    return (0.0, 0.0, w[2]), z  # I_zz


@njit(**_JIT)
def slotine_li_regressor_into(out, work, q, qd, qd_r, qdd_r, gravity, link_pitch):
    """Write Y(q, q̇, q̇_r, q̈_r) (n × 11n, n = len(q)) into ``out``; ``work`` is (n, 20) scratch.

    Y θ = M(q) q̈_r + C(q, q̇) q̇_r + G(q) + F_v q̇_r with C the Christoffel factor (see the
    module docstring). Every entry of ``out`` is written.
    """
    n = q.shape[0]
    n_cols = out.shape[1]
    for j in range(n):
        for k in range(n_cols):
            out[j, k] = 0.0
    # forward recursion: V, V_r, A_r in body frames
    w_p = (0.0, 0.0, 0.0)
    v_p = (0.0, 0.0, 0.0)
    wr_p = (0.0, 0.0, 0.0)
    vr_p = (0.0, 0.0, 0.0)
    dwr_p = (0.0, 0.0, 0.0)
    dvr_p = (-gravity[0], -gravity[1], -gravity[2])
    for b in range(n):
        pitch = b % 2 == 0
        c, s = math.cos(q[b]), math.sin(q[b])
        axis = (0.0, 1.0, 0.0) if pitch else (0.0, 0.0, 1.0)
        off = link_pitch if (pitch and b > 0) else 0.0
        w = _add(_rot_t(pitch, c, s, w_p), _scale(qd[b], axis))
        v = _rot_t(pitch, c, s, _add(v_p, _cross_offset(w_p, off)))
        wr = _add(_rot_t(pitch, c, s, wr_p), _scale(qd_r[b], axis))
        vr = _rot_t(pitch, c, s, _add(vr_p, _cross_offset(wr_p, off)))
        dwr = _add(_add(_rot_t(pitch, c, s, dwr_p), _scale(qd[b], _cross(wr, axis))), _scale(qdd_r[b], axis))
        dvr = _add(_rot_t(pitch, c, s, _add(dvr_p, _cross_offset(dwr_p, off))), _scale(qd[b], _cross(vr, axis)))
        for d in range(3):
            work[b, d] = w[d]
            work[b, 3 + d] = v[d]
            work[b, 6 + d] = wr[d]
            work[b, 9 + d] = vr[d]
            work[b, 12 + d] = dwr[d]
            work[b, 15 + d] = dvr[d]
        work[b, 18] = c
        work[b, 19] = s
        w_p, v_p, wr_p, vr_p, dwr_p, dvr_p = w, v, wr, vr, dwr, dvr
    # per body: wrench regressor columns, projected on every ancestor joint
    for b in range(n):
        w = (work[b, 0], work[b, 1], work[b, 2])
        v = (work[b, 3], work[b, 4], work[b, 5])
        wr = (work[b, 6], work[b, 7], work[b, 8])
        vr = (work[b, 9], work[b, 10], work[b, 11])
        # A_r + ½ V × V_r (motion cross product), the argument of the G-linear part
        xw = _add((work[b, 12], work[b, 13], work[b, 14]), _scale(0.5, _cross(w, wr)))
        xv = _add((work[b, 15], work[b, 16], work[b, 17]), _scale(0.5, _add(_cross(w, vr), _cross(v, wr))))
        for k in range(10):
            n0, f0 = _momentum_column(k, xw, xv)
            nr, fr = _momentum_column(k, wr, vr)  # G V_r
            na, fa = _momentum_column(k, w, v)  # G V
            # ½[V ×* (G V_r) + V_r ×* (G V)],  (w, v) ×* (n, f) = (w × n + v × f, w × f)
            nn = _add(n0, _scale(0.5, _add(_add(_cross(w, nr), _cross(v, fr)), _add(_cross(wr, na), _cross(vr, fa)))))
            ff = _add(f0, _scale(0.5, _add(_cross(w, fr), _cross(wr, fa))))
            col = 10 * b + k
            for j in range(b, -1, -1):
                out[j, col] = nn[1] if j % 2 == 0 else nn[2]
                if j == 0:
                    break
                pitch = j % 2 == 0
                c, s = work[j, 18], work[j, 19]
                ff = _rot(pitch, c, s, ff)
                nn = _rot(pitch, c, s, nn)
                if pitch:  # offset (ℓ, 0, 0) × f
                    nn = (nn[0], nn[1] - link_pitch * ff[2], nn[2] + link_pitch * ff[1])
    for j in range(n):
        out[j, 10 * n + j] = qd_r[j]


@njit(**_JIT)
def adaptive_step(
    tau, theta_hat, err, q, qd, q_d, qd_d, qdd_d, lam, kd, gamma, lower, upper, dt,
    y, work, qd_r, qdd_r, s, gravity, link_pitch,
):
    """One step of the Slotine-Li law (paper Eq. 39-45) in place; returns ‖s‖.

    e = q - q_d, q̇_r = q̇_d - Λe, q̈_r = q̈_d - Λė, s = q̇ - q̇_r; τ = Y θ̂ - K_D s with the θ̂
    of this step; then θ̂ ← clip(θ̂ - dt Γ Yᵀ s, lower, upper) (forward Euler, projection).
    """
    n = q.shape[0]
    s_sq = 0.0
    for j in range(n):
        e = q[j] - q_d[j]
        de = qd[j] - qd_d[j]
        err[j] = e
        qd_r[j] = qd_d[j] - lam[j] * e
        qdd_r[j] = qdd_d[j] - lam[j] * de
        s[j] = qd[j] - qd_r[j]
        s_sq += s[j] * s[j]
    slotine_li_regressor_into(y, work, q, qd, qd_r, qdd_r, gravity, link_pitch)
    p = y.shape[1]
    for j in range(n):
        acc = 0.0
        for k in range(p):
            acc += y[j, k] * theta_hat[k]
        tau[j] = acc - kd[j] * s[j]
    for k in range(p):
        g = 0.0
        for j in range(n):
            g += y[j, k] * s[j]
        value = theta_hat[k] - dt * gamma[k] * g
        if value < lower[k]:
            value = lower[k]
        elif value > upper[k]:
            value = upper[k]
        theta_hat[k] = value
    return math.sqrt(s_sq)


@njit(**_JIT)
def adaptive_block_step(
    theta_used, s_norm, tau, theta_hat, err, q, qd, q_d, qd_d, qdd_d, lam, kd, gamma, lower, upper, dt,
    y, work, qd_r, qdd_r, s, gravity, link_pitch,
):
    """The ``cdrm_adaptive`` block's step: the estimate this step's τ uses into ``theta_used``,
    :func:`adaptive_step` and ‖s‖ (rad/s) into ``s_norm[0]``."""
    for k in range(theta_hat.shape[0]):
        theta_used[k] = theta_hat[k]
    s_norm[0] = adaptive_step(tau, theta_hat, err, q, qd, q_d, qd_d, qdd_d, lam, kd, gamma, lower, upper, dt,
                              y, work, qd_r, qdd_r, s, gravity, link_pitch)
