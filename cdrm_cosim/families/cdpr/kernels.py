"""Compiled (numba) kernels of the generic CDPR's controller side (``docs/families/cdpr.md``):
the platform frame of a pose, the cable geometry (pulleys included), the Jacobian, the
structure matrix and the cable state, written into preallocated arrays for the per-tick
blocks. The rotation and the pulley's tangent point are
:func:`plant_models.families.cdpr.parameters.rotation_matrix` and
:func:`~plant_models.families.cdpr.parameters.pulley_exit` themselves, compiled here."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cdrm_cosim.cable.elimination import allocate_determined_into
from cdrm_cosim.cable.one_redundancy import allocate_one_redundancy_into
from cdrm_cosim.cable.two_redundancy import allocate_two_redundancy_into
from plant_models.families.cdpr.parameters import (
    SMALL_ANGLE,
    pulley_exit,
    rotation_matrix,
)

_JIT = dict(cache=True, fastmath=False, error_model="numpy")

_pulley_exit = njit(**_JIT)(pulley_exit)
_rotation_matrix = njit(**_JIT)(rotation_matrix)

#: the motion patterns' codes in the kernels
PLANAR, SPATIAL, TRANSLATIONAL = 0, 1, 2


@njit(**_JIT)
def coefficients(angle):
    """a = (1 − cos θ)/θ², b = (θ − sin θ)/θ³ of T(θ) = I + a [θ]× + b [θ]×², and a'/θ, b'/θ
    (their derivatives by θ over θ); Taylor series below :data:`SMALL_ANGLE`."""
    if angle < SMALL_ANGLE:
        s = angle * angle
        return (0.5 - s / 24.0 + s * s / 720.0, 1.0 / 6.0 - s / 120.0 + s * s / 5040.0,
                -1.0 / 12.0 + s / 180.0 - s * s / 6720.0, -1.0 / 60.0 + s / 1260.0 - s * s / 60480.0)
    c, sn = math.cos(angle), math.sin(angle)
    a, b = (1.0 - c) / angle**2, (angle - sn) / angle**3
    return a, b, (angle * sn - 2.0 * (1.0 - c)) / angle**4, ((1.0 - c) / angle**3 - 3.0 * b / angle) / angle


@njit(**_JIT)
def velocity_jacobian_into(theta, out):
    """T(θ) (ω = T θ̇, world) into ``out`` (3 × 3): I + a [θ]× + b [θ]×², [θ]×² = θθᵀ − θ² I."""
    x, y, z = theta[0], theta[1], theta[2]
    s = x * x + y * y + z * z
    a, b, _da, _db = coefficients(math.sqrt(s))
    out[0, 0], out[0, 1], out[0, 2] = 1.0 + b * (x * x - s), -a * z + b * x * y, a * y + b * x * z
    out[1, 0], out[1, 1], out[1, 2] = a * z + b * x * y, 1.0 + b * (y * y - s), -a * x + b * y * z
    out[2, 0], out[2, 1], out[2, 2] = -a * y + b * x * z, a * x + b * y * z, 1.0 + b * (z * z - s)


@njit(**_JIT)
def frame_into(q, motion, position, rotation, tmat):
    """P, R of pose q into ``position`` and ``rotation``; for a spatial pose T(θ) into ``tmat``."""
    for a in range(3):
        for b in range(3):
            rotation[a, b] = 1.0 if a == b else 0.0
    if motion == PLANAR:
        position[0], position[1], position[2] = q[0], q[1], 0.0
        c, s = math.cos(q[2]), math.sin(q[2])
        rotation[0, 0], rotation[0, 1], rotation[1, 0], rotation[1, 1] = c, -s, s, c
    elif motion == SPATIAL:
        position[0], position[1], position[2] = q[0], q[1], q[2]
        rotation[:, :] = _rotation_matrix(q[3:])
        velocity_jacobian_into(q[3:], tmat)
    else:
        position[0], position[1], position[2] = q[0], q[1], q[2]


@njit(**_JIT)
def _span(position, rotation, exits, attachments, axes, radii, i):
    """Cable i's free span at the platform frame (P, R): (ρ_i = R b_i, B_i = P + ρ_i, its start
    E_i — D_i for an eyelet, the tangent point T_i for a pulley, NaN when none — and the wrap
    r_i β_i, m)."""
    b = attachments[i]
    r0 = rotation[0, 0] * b[0] + rotation[0, 1] * b[1] + rotation[0, 2] * b[2]
    r1 = rotation[1, 0] * b[0] + rotation[1, 1] * b[1] + rotation[1, 2] * b[2]
    r2 = rotation[2, 0] * b[0] + rotation[2, 1] * b[1] + rotation[2, 2] * b[2]
    point = (position[0] + r0, position[1] + r1, position[2] + r2)
    wrap = 0.0
    e0, e1, e2 = exits[i, 0], exits[i, 1], exits[i, 2]
    if radii[i] > 0.0:
        e0, e1, e2, beta, straight = _pulley_exit(exits[i], axes[i], radii[i], point)
        if straight < 0.0:
            e0 = math.nan
        wrap = radii[i] * beta
    return (r0, r1, r2), point, (e0, e1, e2), wrap


@njit(**_JIT)
def cable_segments_into(poses, motion, exits, attachments, axes, radii, starts, ends):
    """Every cable's free span E_i → B_i at every pose (``poses`` P × n_dof; ``starts``,
    ``ends``: P × n × 3, m, world)."""
    position, rotation, tmat = np.empty(3), np.empty((3, 3)), np.eye(3)
    for p in range(poses.shape[0]):
        frame_into(poses[p], motion, position, rotation, tmat)
        for i in range(exits.shape[0]):
            _arm, point, start, _wrap = _span(position, rotation, exits, attachments, axes, radii, i)
            for k in range(3):
                starts[p, i, k], ends[p, i, k] = start[k], point[k]


@njit(**_JIT)
def cable_geometry_into(position, rotation, exits, attachments, axes, radii, lengths, units, arms):
    """For each cable i at the platform frame (P = ``position``, R = ``rotation``):

    ρ_i = R b_i, B_i = P + ρ_i; the straight segment starts at E_i = D_i (eyelet) or at the
    pulley's tangent point T_i; ``lengths[i]`` = |B_i − E_i| (+ r_i β_i, the wrap, for a
    pulley; m, counted from D_i), ``units[i]`` = u_i = (B_i − E_i)/|B_i − E_i| = ∂L_i/∂B_i,
    ``arms[i]`` = ρ_i × u_i. A cable with no tangent or of zero length gets NaN."""
    for i in range(exits.shape[0]):
        (r0, r1, r2), point, (e0, e1, e2), wrap = _span(position, rotation, exits, attachments, axes, radii, i)
        d0, d1, d2 = point[0] - e0, point[1] - e1, point[2] - e2
        length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if not length > 0.0:
            length = math.nan
        u0, u1, u2 = d0 / length, d1 / length, d2 / length
        lengths[i] = length + wrap
        units[i, 0], units[i, 1], units[i, 2] = u0, u1, u2
        arms[i, 0], arms[i, 1], arms[i, 2] = r1 * u2 - r2 * u1, r2 * u0 - r0 * u2, r0 * u1 - r1 * u0


@njit(**_JIT)
def same_pose(q, pose_of):
    """Whether q equals ``pose_of`` in every coordinate (NaN is never the same; ±0 give the
    same geometry, as the model's test checks)."""
    for k in range(q.shape[0]):
        if q[k] != pose_of[k]:
            return False
    return True


@njit(**_JIT)
def jacobian_into(q, motion, exits, attachments, axes, radii, position, rotation, tmat, lengths, units, arms, jac,
                  pose_of):
    """Frame and geometry of pose q, and J = ∂L/∂q into ``jac`` (n_cables × n_dof): row i
    planar (u_x, u_y, (ρ × u)_z), spatial (u, (ρ × u)ᵀ T(θ)), translational u. ``pose_of``
    (n_dof) is the pose the work arrays hold: the same pose again (the allocator and the motor
    loop at the measured pose, in one tick) reuses them."""
    if same_pose(q, pose_of):
        return
    pose_of[0] = math.nan  # (while they change)
    frame_into(q, motion, position, rotation, tmat)
    cable_geometry_into(position, rotation, exits, attachments, axes, radii, lengths, units, arms)
    for i in range(exits.shape[0]):
        if motion == PLANAR:
            jac[i, 0], jac[i, 1], jac[i, 2] = units[i, 0], units[i, 1], arms[i, 2]
        else:
            jac[i, 0], jac[i, 1], jac[i, 2] = units[i, 0], units[i, 1], units[i, 2]
            if motion == SPATIAL:
                for k in range(3):
                    jac[i, 3 + k] = arms[i, 0] * tmat[0, k] + arms[i, 1] * tmat[1, k] + arms[i, 2] * tmat[2, k]
    for k in range(q.shape[0]):
        pose_of[k] = q[k]


@njit(**_JIT)
def structure_into(q, motion, exits, attachments, axes, radii, position, rotation, tmat, lengths, units, arms, jac,
                   pose_of, out):
    """A into ``out`` (n_wrench × n_cables): −Jᵀ; translational column i −(u_i, ρ_i × u_i)."""
    jacobian_into(q, motion, exits, attachments, axes, radii, position, rotation, tmat, lengths, units, arms, jac,
                  pose_of)
    for i in range(exits.shape[0]):
        if motion == TRANSLATIONAL:
            for k in range(3):
                out[k, i] = -units[i, k]
                out[3 + k, i] = -arms[i, k]
        else:
            for k in range(jac.shape[1]):
                out[k, i] = -jac[i, k]


@njit(**_JIT)
def state_into(q, qd, motion, exits, attachments, axes, radii, position, rotation, tmat, lengths, units, arms, jac,
               pose_of, out):
    """L(q) into ``out[0]`` and J q̇ into ``out[1]`` (m, m/s)."""
    jacobian_into(q, motion, exits, attachments, axes, radii, position, rotation, tmat, lengths, units, arms, jac,
                  pose_of)
    for i in range(exits.shape[0]):
        out[0, i] = lengths[i]
        rate = 0.0
        for k in range(jac.shape[1]):
            rate += jac[i, k] * qd[k]
        out[1, i] = rate


@njit(**_JIT)
def gravity_into(q, motion, mass, gravity, centre_of_mass, position, rotation, tmat, out):
    """G(q) into ``out`` (n_wrench): F = −m g, M_P = c × F with c = R r_g, in A's rows: planar
    (F_x, F_y, M_z), spatial (F, T(θ)ᵀ M_P), translational (F, M_P)."""
    frame_into(q, motion, position, rotation, tmat)
    c0 = rotation[0, 0] * centre_of_mass[0] + rotation[0, 1] * centre_of_mass[1] + rotation[0, 2] * centre_of_mass[2]
    c1 = rotation[1, 0] * centre_of_mass[0] + rotation[1, 1] * centre_of_mass[1] + rotation[1, 2] * centre_of_mass[2]
    c2 = rotation[2, 0] * centre_of_mass[0] + rotation[2, 1] * centre_of_mass[1] + rotation[2, 2] * centre_of_mass[2]
    f0, f1, f2 = -mass * gravity[0], -mass * gravity[1], -mass * gravity[2]
    m0, m1, m2 = c1 * f2 - c2 * f1, c2 * f0 - c0 * f2, c0 * f1 - c1 * f0
    if motion == PLANAR:
        out[0], out[1], out[2] = f0, f1, m2
        return
    out[0], out[1], out[2] = f0, f1, f2
    if motion == SPATIAL:
        for k in range(3):
            out[3 + k] = tmat[0, k] * m0 + tmat[1, k] * m1 + tmat[2, k] * m2
    else:
        out[3], out[4], out[5] = m0, m1, m2


@njit(**_JIT)
def _cross(a0, a1, a2, b0, b1, b2):
    """a × b of two 3-vectors given by their components."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(**_JIT)
def angular_acceleration(theta, theta_d, theta_dd, tmat):
    """α = T θ̈ + Ṫ θ̇ (world, rad/s²) with T = T(θ) given as ``tmat``: Ṫ θ̇ = ȧ θ×θ̇
    + ḃ θ×(θ×θ̇) + b θ̇×(θ×θ̇), ȧ = (a'/θ)(θ·θ̇), ḃ = (b'/θ)(θ·θ̇); a tuple of 3."""
    t0, t1, t2, r0, r1, r2 = theta[0], theta[1], theta[2], theta_d[0], theta_d[1], theta_d[2]
    _a, b, da, db = coefficients(math.sqrt(t0 * t0 + t1 * t1 + t2 * t2))
    rate = t0 * r0 + t1 * r1 + t2 * r2
    b0, b1, b2 = _cross(t0, t1, t2, r0, r1, r2)
    c0, c1, c2 = _cross(t0, t1, t2, b0, b1, b2)
    d0, d1, d2 = _cross(r0, r1, r2, b0, b1, b2)
    s0, s1, s2 = theta_dd[0], theta_dd[1], theta_dd[2]
    return ((tmat[0, 0] * s0 + tmat[0, 1] * s1 + tmat[0, 2] * s2) + da * rate * b0 + db * rate * c0 + b * d0,
            (tmat[1, 0] * s0 + tmat[1, 1] * s1 + tmat[1, 2] * s2) + da * rate * b1 + db * rate * c1 + b * d1,
            (tmat[2, 0] * s0 + tmat[2, 1] * s1 + tmat[2, 2] * s2) + da * rate * b2 + db * rate * c2 + b * d2)


@njit(**_JIT)
def platform_wrench_into(q, qd, qdd, motion, mass, gravity, centre_of_mass, inertia, position, rotation, tmat,
                         out):
    """Newton–Euler into ``out`` (6): the wrench (F, M_P) (N, N·m about P, world) the cables
    must apply for the motion, a_c = a_P + α × c + ω × (ω × c), F = m (a_c − g),
    M_P = I_w α + ω × I_w ω + c × F with c = R r_g, I_w = R I Rᵀ (``mass`` includes a payload
    at the centre of mass). Planar: a_P = (ẍ, ÿ, 0), ω = (0, 0, φ̇), α = (0, 0, φ̈); spatial:
    ω = T(θ) θ̇, α from :func:`angular_acceleration`; translational: ω = α = 0."""
    frame_into(q, motion, position, rotation, tmat)
    a2 = w0 = w1 = w2 = al0 = al1 = al2 = 0.0
    a0, a1 = qdd[0], qdd[1]
    if motion == PLANAR:
        w2, al2 = qd[2], qdd[2]
    else:
        a2 = qdd[2]
    if motion == SPATIAL:
        r0, r1, r2 = qd[3], qd[4], qd[5]
        w0 = tmat[0, 0] * r0 + tmat[0, 1] * r1 + tmat[0, 2] * r2
        w1 = tmat[1, 0] * r0 + tmat[1, 1] * r1 + tmat[1, 2] * r2
        w2 = tmat[2, 0] * r0 + tmat[2, 1] * r1 + tmat[2, 2] * r2
        al0, al1, al2 = angular_acceleration(q[3:], qd[3:], qdd[3:], tmat)
    r = rotation
    g0, g1, g2 = centre_of_mass[0], centre_of_mass[1], centre_of_mass[2]
    c0 = r[0, 0] * g0 + r[0, 1] * g1 + r[0, 2] * g2
    c1 = r[1, 0] * g0 + r[1, 1] * g1 + r[1, 2] * g2
    c2 = r[2, 0] * g0 + r[2, 1] * g1 + r[2, 2] * g2
    e0, e1, e2 = _cross(al0, al1, al2, c0, c1, c2)
    h0, h1, h2 = _cross(w0, w1, w2, c0, c1, c2)
    k0, k1, k2 = _cross(w0, w1, w2, h0, h1, h2)
    f0 = mass * (a0 + e0 + k0 - gravity[0])
    f1 = mass * (a1 + e1 + k1 - gravity[1])
    f2 = mass * (a2 + e2 + k2 - gravity[2])
    iw = np.empty((3, 3))  # I_w = R I Rᵀ
    for i in range(3):
        for j in range(3):
            total = 0.0
            for k in range(3):
                inner = 0.0
                for m in range(3):
                    inner += inertia[k, m] * r[j, m]
                total += r[i, k] * inner
            iw[i, j] = total
    ia0 = iw[0, 0] * al0 + iw[0, 1] * al1 + iw[0, 2] * al2
    ia1 = iw[1, 0] * al0 + iw[1, 1] * al1 + iw[1, 2] * al2
    ia2 = iw[2, 0] * al0 + iw[2, 1] * al1 + iw[2, 2] * al2
    iw0 = iw[0, 0] * w0 + iw[0, 1] * w1 + iw[0, 2] * w2
    iw1 = iw[1, 0] * w0 + iw[1, 1] * w1 + iw[1, 2] * w2
    iw2 = iw[2, 0] * w0 + iw[2, 1] * w1 + iw[2, 2] * w2
    x0, x1, x2 = _cross(w0, w1, w2, iw0, iw1, iw2)
    y0, y1, y2 = _cross(c0, c1, c2, f0, f1, f2)
    out[0], out[1], out[2] = f0, f1, f2
    out[3], out[4], out[5] = ia0 + x0 + y0, ia1 + x1 + y1, ia2 + x2 + y2


@njit(**_JIT)
def inverse_dynamics_into(q, qd, qdd, motion, mass, gravity, centre_of_mass, inertia, position, rotation, tmat,
                          wrench, out):
    """The generalised force A t must equal for the motion into ``out`` (n_wrench): the
    platform wrench (:func:`platform_wrench_into`, into ``wrench``, 6) in A's rows: planar
    (F_x, F_y, M_z), spatial (F, T(θ)ᵀ M_P), translational (F, M_P)."""
    platform_wrench_into(q, qd, qdd, motion, mass, gravity, centre_of_mass, inertia, position, rotation, tmat, wrench)
    if motion == PLANAR:
        out[0], out[1], out[2] = wrench[0], wrench[1], wrench[5]
        return
    out[0], out[1], out[2] = wrench[0], wrench[1], wrench[2]
    if motion == SPATIAL:
        for k in range(3):
            out[3 + k] = tmat[0, k] * wrench[3] + tmat[1, k] * wrench[4] + tmat[2, k] * wrench[5]
    else:
        out[3], out[4], out[5] = wrench[3], wrench[4], wrench[5]


@njit(**_JIT)
def pd_step(q, qd, q_desired, qd_desired, kp, kd, motion, mass, gravity, centre_of_mass, inertia, position, rotation,
            tmat, wrench, error):
    """``cdpr_pd``'s step (:mod:`~cdrm_cosim.families.cdpr.control`): e = q − q_d into
    ``error``, w = G(q) − K_p e − K_d ė on the first n rows into ``wrench``."""
    gravity_into(q, motion, mass, gravity, centre_of_mass, position, rotation, tmat, wrench)
    for i in range(q.shape[0]):
        e = q[i] - q_desired[i]
        error[i] = e
        wrench[i] -= kp[i] * e + kd[i] * (qd[i] - qd_desired[i])


@njit(**_JIT)
def computed_torque_step(q, qd, q_desired, qd_desired, qdd_desired, kp, kd, motion, mass, gravity, centre_of_mass,
                         inertia, position, rotation, tmat, acceleration, platform, wrench, error):
    """``cdpr_computed_torque``'s step: e = q − q_d into ``error``, w = ID(q, q̇, q̈_d − K_d ė
    − K_p e) into ``wrench`` (``acceleration``, ``platform``: work arrays of n and 6)."""
    for i in range(q.shape[0]):
        e = q[i] - q_desired[i]
        error[i] = e
        acceleration[i] = qdd_desired[i] - kd[i] * (qd[i] - qd_desired[i]) - kp[i] * e
    inverse_dynamics_into(q, qd, acceleration, motion, mass, gravity, centre_of_mass, inertia, position, rotation,
                          tmat, platform, wrench)


@njit(**_JIT)
def closed_form_allocation(q, qd, force, motion, exits, attachments, axes, radii, position, rotation, tmat, lengths,
                           units, arms, jac, pose_of, structure, rows, t_min, t_max, internal, tension, status):
    """The allocator's closed-form step: A(q) into ``structure``, then on its first ``rows``
    rows (the loaded ones) by the redundancy r = n_cables − rows: r = 0 the only tensions
    (:func:`~cdrm_cosim.cable.elimination.allocate_determined_into`), r = 1 the min Σt² on the
    one-dimensional null space (:func:`~cdrm_cosim.cable.one_redundancy.allocate_one_redundancy_into`,
    ``internal`` its work array), r = 2 the min Σt on the polygon of the two-dimensional one
    (:func:`~cdrm_cosim.cable.two_redundancy.allocate_two_redundancy_into`), into ``tension``
    and ``status[0]`` (0 feasible; also 1 when ``force`` asks for a load on the other rows;
    ``qd`` unused: no friction)."""
    structure_into(q, motion, exits, attachments, axes, radii, position, rotation, tmat, lengths, units, arms, jac,
                   pose_of, structure)
    loaded, demand = structure[:rows], force[:rows]
    redundancy = structure.shape[1] - rows
    if redundancy == 0:
        failed = allocate_determined_into(loaded, demand, t_min, t_max, tension)
    elif redundancy == 1:
        failed = allocate_one_redundancy_into(loaded, demand, t_min, t_max, tension, internal)
    else:
        failed = allocate_two_redundancy_into(loaded, demand, t_min, t_max, tension)
    for k in range(rows, force.shape[0]):
        if force[k] != 0.0:
            failed = 1
    status[0] = failed
