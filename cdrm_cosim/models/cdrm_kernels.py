"""Compiled (numba) kernels of the CDRM controller-side model, MODELS.md §1 and seed 000.

Conventions (all SI):
- universal joint i (1-based) = revolute 2i-1 about ŷ (pitch) then 2i about ẑ (yaw), both
  through the joint centre P_i; relative rotation R_i = Rot(ŷ, q_2i-1)·Rot(ẑ, q_2i);
- link 0 is the base, link i the body after joint i; link frames sit at the joint centre;
- cable c = 3(k-1) + (j-1) drives joint k; its holes sit at angle φ_c in every disc;
- ``slide_velocity`` is dL/dt of each cable (positive when the cable between base disc and
  anchor lengthens, i.e. slides towards the tip); the capstan factor at a hole with bend β is
  exp(μ β sat(v / v_s)) from the drum side to the tip side (paper Eq. 17-20, with the paper's
  velocity taken equal at every hole of a cable, as in its Eq. 19).
Kernels take plain arrays so they compile once and are shared by every robot size.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_CACHE = True


@njit(cache=_CACHE, inline="always")
def _rot_y(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array(((c, 0.0, s), (0.0, 1.0, 0.0), (-s, 0.0, c)))


@njit(cache=_CACHE, inline="always")
def _rot_z(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array(((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)))


@njit(cache=_CACHE, inline="always")
def _cross(a, b):
    return np.array(
        (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    )


@njit(cache=_CACHE, inline="always")
def _dot(a, b):
    total = 0.0
    for i in range(a.shape[0]):
        total += a[i] * b[i]
    return total


@njit(cache=_CACHE, inline="always")
def _mv(m, v):
    """3×3 matrix times 3-vector (explicit: BLAS calls cost more than the arithmetic)."""
    return np.array(
        (
            m[0, 0] * v[0] + m[0, 1] * v[1] + m[0, 2] * v[2],
            m[1, 0] * v[0] + m[1, 1] * v[1] + m[1, 2] * v[2],
            m[2, 0] * v[0] + m[2, 1] * v[1] + m[2, 2] * v[2],
        )
    )


@njit(cache=_CACHE, inline="always")
def _mtv(m, v):
    """Transpose of a 3×3 matrix times a 3-vector."""
    return np.array(
        (
            m[0, 0] * v[0] + m[1, 0] * v[1] + m[2, 0] * v[2],
            m[0, 1] * v[0] + m[1, 1] * v[1] + m[2, 1] * v[2],
            m[0, 2] * v[0] + m[1, 2] * v[1] + m[2, 2] * v[2],
        )
    )


@njit(cache=_CACHE, inline="always")
def _mm(a, b):
    """3×3 matrix product."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]
    return out


@njit(cache=_CACHE)
def link_frames(q, n_joints, link_pitch):
    """World orientation of each link (0..N) and cross (1..N), and joint centres P_i.

    Returns (link_rotation (N+1,3,3), cross_rotation (N+1,3,3), joint_centre (N+2,3));
    index i is joint/link i, joint_centre[N+1] is the tip (ℓ beyond P_N).
    """
    link_rotation = np.zeros((n_joints + 1, 3, 3))
    cross_rotation = np.zeros((n_joints + 1, 3, 3))
    joint_centre = np.zeros((n_joints + 2, 3))
    link_rotation[0] = np.eye(3)
    for i in range(1, n_joints + 1):
        cross_rotation[i] = _mm(link_rotation[i - 1], _rot_y(q[2 * i - 2]))
        link_rotation[i] = _mm(cross_rotation[i], _rot_z(q[2 * i - 1]))
        joint_centre[i + 1] = joint_centre[i] + link_pitch * link_rotation[i][:, 0]
    return link_rotation, cross_rotation, joint_centre


@njit(cache=_CACHE)
def _screws_of_frames(link_rotation, cross_rotation, joint_centre, n_joints):
    screws = np.zeros((6, 2 * n_joints))
    for i in range(1, n_joints + 1):
        for col, axis in ((2 * i - 2, link_rotation[i - 1][:, 1]), (2 * i - 1, cross_rotation[i][:, 2])):
            screws[0:3, col] = axis
            screws[3:6, col] = -_cross(axis, joint_centre[i])
    return screws


@njit(cache=_CACHE)
def space_screws(q, n_joints, link_pitch):
    """Current joint screws S_k = (ω_k, v_k = -ω_k × P) in {s}: the space Jacobian (6, 2N)."""
    link_rotation, cross_rotation, joint_centre = link_frames(q, n_joints, link_pitch)
    return _screws_of_frames(link_rotation, cross_rotation, joint_centre, n_joints)


@njit(cache=_CACHE)
def cable_lengths(q, n_joints, disc_offset, disc_radius, hole_angle, home_length):
    """L_c(q) = L_c,0 + Σ_{i≤k} (d_i,c - 2a), d_i,c = ||R_i h_p - h_d|| (paper Eq. 4-7)."""
    lengths = home_length.copy()
    for i in range(1, n_joints + 1):
        rel = _mm(_rot_y(q[2 * i - 2]), _rot_z(q[2 * i - 1]))
        for c in range(3 * (i - 1), 3 * n_joints):
            ry, rz = disc_radius * math.cos(hole_angle[c]), disc_radius * math.sin(hole_angle[c])
            w = _mv(rel, np.array((disc_offset, ry, rz))) - np.array((-disc_offset, ry, rz))
            lengths[c] += math.sqrt(_dot(w, w)) - 2.0 * disc_offset
    return lengths


@njit(cache=_CACHE)
def cable_jacobian(q, n_joints, disc_offset, disc_radius, hole_angle):
    """J_L = ∂L/∂q (3N, 2N), differentiated analytically from the length formula (Eq. 8)."""
    jac = np.zeros((3 * n_joints, 2 * n_joints))
    for i in range(1, n_joints + 1):
        ry_mat, rz_mat = _rot_y(q[2 * i - 2]), _rot_z(q[2 * i - 1])
        cy, sy = math.cos(q[2 * i - 2]), math.sin(q[2 * i - 2])
        cz, sz = math.cos(q[2 * i - 1]), math.sin(q[2 * i - 1])
        d_ry = np.array(((-sy, 0.0, cy), (0.0, 0.0, 0.0), (-cy, 0.0, -sy)))
        d_rz = np.array(((-sz, -cz, 0.0), (cz, -sz, 0.0), (0.0, 0.0, 0.0)))
        rel = _mm(ry_mat, rz_mat)
        d_rel_pitch = _mm(d_ry, rz_mat)
        d_rel_yaw = _mm(ry_mat, d_rz)
        for c in range(3 * (i - 1), 3 * n_joints):
            ry, rz = disc_radius * math.cos(hole_angle[c]), disc_radius * math.sin(hole_angle[c])
            h_p = np.array((disc_offset, ry, rz))
            w = _mv(rel, h_p) - np.array((-disc_offset, ry, rz))
            dist = math.sqrt(_dot(w, w))
            jac[c, 2 * i - 2] = _dot(w, _mv(d_rel_pitch, h_p)) / dist
            jac[c, 2 * i - 1] = _dot(w, _mv(d_rel_yaw, h_p)) / dist
    return jac


@njit(cache=_CACHE, inline="always")
def _capstan(direction_in, direction_out, friction, slide_sign):
    """Tension ratio tip side / drum side at a hole where the cable turns from one direction
    to the other: exp(μ β sat(v/v_s)), β the bend angle (Eq. 18-19)."""
    if friction == 0.0:
        return 1.0
    cos_bend = min(1.0, max(-1.0, _dot(direction_in, direction_out)))
    return math.exp(friction * math.acos(cos_bend) * slide_sign)


@njit(cache=_CACHE)
def cable_torque_matrix(
    q, slide_velocity, friction, slip_speed, n_joints, link_pitch, disc_offset, disc_radius, hole_angle
):
    """Joint torques per unit drum tension, (2N, 3N), by the paper's wrench route (Eq. 12-24).

    Every straight cable segment pulls the two bodies it ends on; the forces at a hole (the
    contact force, friction included through the segment tensions) become spatial wrenches
    (p × f, f) in {s}; the torque at revolute m is S_m · (sum of wrenches on the bodies after
    it), by virtual work.
    """
    link_rotation, cross_rotation, joint_centre = link_frames(q, n_joints, link_pitch)
    screws = _screws_of_frames(link_rotation, cross_rotation, joint_centre, n_joints)
    matrix = np.zeros((2 * n_joints, 3 * n_joints))
    link_wrench = np.zeros((n_joints + 1, 6))
    segment_dir = np.zeros((n_joints + 1, 3))
    segment_tension = np.zeros(n_joints + 1)
    inlink_tension = np.zeros(n_joints + 1)
    distal_hole = np.zeros((n_joints + 1, 3))
    proximal_hole = np.zeros((n_joints + 1, 3))
    for c in range(3 * n_joints):
        k = c // 3 + 1
        ry, rz = disc_radius * math.cos(hole_angle[c]), disc_radius * math.sin(hole_angle[c])
        h_d = np.array((-disc_offset, ry, rz))
        h_p = np.array((disc_offset, ry, rz))
        slide_sign = 0.0
        if friction != 0.0:
            slide_sign = min(1.0, max(-1.0, slide_velocity[c] / slip_speed))
        # hole positions and segment directions across joints 1..k
        for i in range(1, k + 1):
            distal_hole[i] = joint_centre[i] + _mv(link_rotation[i - 1], h_d)
            proximal_hole[i] = joint_centre[i] + _mv(link_rotation[i], h_p)
            seg = proximal_hole[i] - distal_hole[i]
            segment_dir[i] = seg / math.sqrt(_dot(seg, seg))
        # tensions from the drum (unit tension) towards the anchor, through the capstan factors
        tension = _capstan(link_rotation[0][:, 0], segment_dir[1], friction, slide_sign)
        for i in range(1, k + 1):
            segment_tension[i] = tension
            if i < k:
                axis = link_rotation[i][:, 0]
                tension *= _capstan(segment_dir[i], axis, friction, slide_sign)
                inlink_tension[i] = tension
                tension *= _capstan(axis, segment_dir[i + 1], friction, slide_sign)
        # hole forces on each link as spatial wrenches
        for i in range(1, k + 1):
            force_p = -segment_tension[i] * segment_dir[i]
            if i < k:
                axis = link_rotation[i][:, 0]
                force_p = force_p + inlink_tension[i] * axis
                force_d = segment_tension[i + 1] * segment_dir[i + 1] - inlink_tension[i] * axis
                link_wrench[i, 0:3] = _cross(proximal_hole[i], force_p) + _cross(distal_hole[i + 1], force_d)
                link_wrench[i, 3:6] = force_p + force_d
            else:
                link_wrench[i, 0:3] = _cross(proximal_hole[i], force_p)
                link_wrench[i, 3:6] = force_p
        # virtual work: torque at revolute m = S_m · (wrenches on links distal to it)
        subtree = np.zeros(6)
        for i in range(k, 0, -1):
            subtree += link_wrench[i]
            matrix[2 * i - 2, c] = _dot(screws[:, 2 * i - 2], subtree)
            matrix[2 * i - 1, c] = _dot(screws[:, 2 * i - 1], subtree)
    return matrix


@njit(cache=_CACHE)
def inverse_dynamics(q, qd, qdd, gravity, body_mass, body_com, body_inertia, link_pitch, viscous, payload):
    """Newton-Euler in screw form (Lynch & Park §8.3; paper Eq. 25-27).

    Bodies 2i-1 (cross i) and 2i (link i) have frames at joint centre i; body b has mass
    ``body_mass[b]``, CoM ``body_com[b]`` and inertia about the CoM ``body_inertia[b]`` in its
    frame. ``payload`` (kg) is a point mass at the tip of the last link. Returns
    τ = M q̈ + C q̇ + G + F_v q̇ (N·m).
    """
    n_bodies = q.shape[0]
    mass = body_mass.copy()
    com = body_com.copy()
    inertia = body_inertia.copy()
    if payload != 0.0:
        last = n_bodies - 1
        tip = np.array((link_pitch, 0.0, 0.0))
        total = mass[last] + payload
        new_com = (mass[last] * com[last] + payload * tip) / total
        for point_mass, position in ((mass[last], com[last]), (payload, tip)):
            r = position - new_com
            inertia[last] += point_mass * (_dot(r, r) * np.eye(3) - np.outer(r, r))
        mass[last] = total
        com[last] = new_com
    twist_w = np.zeros((n_bodies, 3))
    twist_v = np.zeros((n_bodies, 3))
    accel_w = np.zeros((n_bodies, 3))
    accel_v = np.zeros((n_bodies, 3))
    rel_rot = np.zeros((n_bodies, 3, 3))
    rel_pos = np.zeros((n_bodies, 3))
    axis = np.zeros((n_bodies, 3))
    w_parent = np.zeros(3)
    v_parent = np.zeros(3)
    dw_parent = np.zeros(3)
    dv_parent = -gravity
    for b in range(n_bodies):
        if b % 2 == 0:
            rel_rot[b] = _rot_y(q[b])
            axis[b, 1] = 1.0
            if b > 0:
                rel_pos[b, 0] = link_pitch
        else:
            rel_rot[b] = _rot_z(q[b])
            axis[b, 2] = 1.0
        rot = rel_rot[b]
        p = rel_pos[b]
        # V_b = Ad_{T_b,b-1} V_b-1 + A_b q̇_b
        w = _mtv(rot, w_parent) + axis[b] * qd[b]
        v = _mtv(rot, v_parent + _cross(w_parent, p))
        # V̇_b = Ad V̇_b-1 + ad_{V_b} A_b q̇_b + A_b q̈_b
        dw = _mtv(rot, dw_parent) + _cross(w, axis[b]) * qd[b] + axis[b] * qdd[b]
        dv = _mtv(rot, dv_parent + _cross(dw_parent, p)) + _cross(v, axis[b]) * qd[b]
        twist_w[b], twist_v[b], accel_w[b], accel_v[b] = w, v, dw, dv
        w_parent, v_parent, dw_parent, dv_parent = w, v, dw, dv
    tau = np.zeros(n_bodies)
    moment_child = np.zeros(3)
    force_child = np.zeros(3)
    for b in range(n_bodies - 1, -1, -1):
        w, v, dw, dv = twist_w[b], twist_v[b], accel_w[b], accel_v[b]
        c = com[b]
        # G V and G V̇ for a body with CoM c: (I_c ω + c × h, h), h = m (v + ω × c)
        momentum = mass[b] * (v + _cross(w, c))
        ang_momentum = _mv(inertia[b], w) + _cross(c, momentum)
        lin_rate = mass[b] * (dv + _cross(dw, c))
        ang_rate = _mv(inertia[b], dw) + _cross(c, lin_rate)
        # F_b = Ad^T F_b+1 + G V̇ - ad^T_V (G V)
        moment = ang_rate + _cross(w, ang_momentum) + _cross(v, momentum) + moment_child
        force = lin_rate + _cross(w, momentum) + force_child
        tau[b] = _dot(axis[b], moment) + viscous * qd[b]
        r, p = rel_rot[b], rel_pos[b]
        force_child = _mv(r, force)
        moment_child = _mv(r, moment) + _cross(p, force_child)
    return tau


@njit(cache=_CACHE, inline="always")
def _violation(t0, null, s, t_min, t_max):
    worst = 0.0
    for j in range(3):
        value = t0[j] + s * null[j]
        worst = max(worst, t_min - value, value - t_max)
    return worst


@njit(cache=_CACHE)
def solve_joint_tensions(block, residual, t_min, t_max):
    """Exact solution of min Σ t_j² s.t. block·t = residual, t_min ≤ t ≤ t_max (Eq. 29-31).

    ``block`` is 2×3: the torque of the joint's own three cables at its two DOFs. The
    equality leaves a line t = t0 + s·n (t0 the minimum-norm solution, n = row1 × row2);
    the objective |t0|² + s²|n|² is minimised by the s in the bound interval nearest 0.
    Returns (tension, feasible). When the interval is empty, s minimises the largest bound
    violation (the equality still holds) and feasible is False.
    """
    row1, row2 = block[0], block[1]
    null = _cross(row1, row2)
    gram00, gram01, gram11 = _dot(row1, row1), _dot(row1, row2), _dot(row2, row2)
    det = gram00 * gram11 - gram01 * gram01
    if det <= 1e-300:
        return np.full(3, np.nan), False
    y0 = (gram11 * residual[0] - gram01 * residual[1]) / det
    y1 = (gram00 * residual[1] - gram01 * residual[0]) / det
    t0 = y0 * row1 + y1 * row2
    s_low, s_high = -np.inf, np.inf
    for j in range(3):
        if null[j] > 0.0:
            s_low = max(s_low, (t_min - t0[j]) / null[j])
            s_high = min(s_high, (t_max - t0[j]) / null[j])
        elif null[j] < 0.0:
            s_low = max(s_low, (t_max - t0[j]) / null[j])
            s_high = min(s_high, (t_min - t0[j]) / null[j])
        elif t0[j] < t_min or t0[j] > t_max:
            s_low, s_high = np.inf, -np.inf
    if s_low <= s_high:
        return t0 + min(max(0.0, s_low), s_high) * null, True
    # infeasible: minimise the worst violation; candidates are crossings of the 6 lines
    best_s, best = 0.0, np.inf
    for j in range(3):
        for bound in (t_min, t_max):
            if null[j] != 0.0:
                s = (bound - t0[j]) / null[j]
                value = _violation(t0, null, s, t_min, t_max)
                if value < best:
                    best, best_s = value, s
        for l in range(3):
            # t_min - t_j(s) = t_l(s) - t_max
            denom = null[j] + null[l]
            if denom != 0.0:
                s = (t_min + t_max - t0[j] - t0[l]) / denom
                value = _violation(t0, null, s, t_min, t_max)
                if value < best:
                    best, best_s = value, s
    return t0 + best_s * null, False


@njit(cache=_CACHE)
def allocate_recursive(torque_matrix, tau, t_min, t_max):
    """Algorithm 1: tensions joint by joint from the tip, each with its 3-cable QP.

    At joint k the torque of the already-solved cables of joints k+1..N (tension and hole
    contact forces, i.e. the columns of ``torque_matrix``) is removed from τ* at DOFs
    2k-1, 2k (Eq. 33-36) before joint k's own three tensions are solved (Eq. 37).
    Returns (tension, first_failed_joint (1-based, 0 if none), needed_min, needed_max).
    """
    n_joints = tau.shape[0] // 2
    tension = np.zeros(3 * n_joints)
    failed_joint = 0
    needed_min, needed_max = 0.0, 0.0
    for k in range(n_joints, 0, -1):
        residual = tau[2 * k - 2 : 2 * k].copy()
        for row in range(2):
            for c in range(3 * k, 3 * n_joints):
                residual[row] -= torque_matrix[2 * k - 2 + row, c] * tension[c]
        block = np.ascontiguousarray(torque_matrix[2 * k - 2 : 2 * k, 3 * k - 3 : 3 * k])
        joint_tension, feasible = solve_joint_tensions(block, residual, t_min, t_max)
        tension[3 * k - 3 : 3 * k] = joint_tension
        if not feasible and failed_joint == 0:
            failed_joint = k
            needed_min, needed_max = joint_tension.min(), joint_tension.max()
    return tension, failed_joint, needed_min, needed_max
