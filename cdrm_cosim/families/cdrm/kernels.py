"""Compiled (numba) kernels of the CDRM controller-side model (docs/families/cdrm.md, Wang et al.).

Conventions (all SI):
- universal joint i (1-based) = revolute 2i-1 about ŷ (pitch) then 2i about ẑ (yaw), both
  through the joint centre P_i; relative rotation R_i = Rot(ŷ, q_2i-1)·Rot(ẑ, q_2i);
- link 0 is the base, link i the body after joint i; link frames sit at the joint centre;
- cable c = 3(k-1) + (j-1) drives joint k; its holes sit at angle φ_c in every disc;
- ``slide_velocity`` is dL/dt of each cable (positive when the cable between base disc and
  anchor lengthens, i.e. slides towards the tip); the capstan factor at a hole with bend β is
  exp(μ β sat(v / v_s)) from the drum side to the tip side (paper Eq. 17-20, with the paper's
  velocity taken equal at every hole of a cable, as in its Eq. 19).

Kernels take plain arrays so they compile once and serve every robot size. 3-vectors are
tuples (register values, no heap allocation in the inner loops); 3×3 matrices are array
slices. Compiled code is cached on disk (numba ``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cdrm_cosim.vec3 import INLINE as _INLINE
from cdrm_cosim.vec3 import JIT as _JIT
from cdrm_cosim.vec3 import add as _add
from cdrm_cosim.vec3 import cross as _cross
from cdrm_cosim.vec3 import dot as _dot
from cdrm_cosim.vec3 import scale as _scale
from cdrm_cosim.vec3 import sub as _sub


@njit(**_INLINE)
def _mv(m, v):
    """3×3 matrix (array) times 3-vector."""
    return (
        m[0, 0] * v[0] + m[0, 1] * v[1] + m[0, 2] * v[2],
        m[1, 0] * v[0] + m[1, 1] * v[1] + m[1, 2] * v[2],
        m[2, 0] * v[0] + m[2, 1] * v[1] + m[2, 2] * v[2],
    )


@njit(**_INLINE)
def _mtv(m, v):
    """Transposed 3×3 matrix (array) times 3-vector."""
    return (
        m[0, 0] * v[0] + m[1, 0] * v[1] + m[2, 0] * v[2],
        m[0, 1] * v[0] + m[1, 1] * v[1] + m[2, 1] * v[2],
        m[0, 2] * v[0] + m[1, 2] * v[1] + m[2, 2] * v[2],
    )


@njit(**_INLINE)
def _col(m, j):
    return (m[0, j], m[1, j], m[2, j])


@njit(**_INLINE)
def _set_rot_y(out, angle):
    c, s = math.cos(angle), math.sin(angle)
    out[0, 0], out[0, 1], out[0, 2] = c, 0.0, s
    out[1, 0], out[1, 1], out[1, 2] = 0.0, 1.0, 0.0
    out[2, 0], out[2, 1], out[2, 2] = -s, 0.0, c


@njit(**_INLINE)
def _set_rot_z(out, angle):
    c, s = math.cos(angle), math.sin(angle)
    out[0, 0], out[0, 1], out[0, 2] = c, -s, 0.0
    out[1, 0], out[1, 1], out[1, 2] = s, c, 0.0
    out[2, 0], out[2, 1], out[2, 2] = 0.0, 0.0, 1.0


@njit(**_INLINE)
def _set_product(out, a, b):
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]


@njit(**_INLINE)
def _relative_rotation(out, pitch, yaw):
    """R_i = Rot(ŷ, pitch)·Rot(ẑ, yaw) written into ``out``."""
    cy, sy, cz, sz = math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    out[0, 0], out[0, 1], out[0, 2] = cy * cz, -cy * sz, sy
    out[1, 0], out[1, 1], out[1, 2] = sz, cz, 0.0
    out[2, 0], out[2, 1], out[2, 2] = -sy * cz, sy * sz, cy


# --- kinematics ---------------------------------------------------------------------------------
@njit(**_JIT)
def link_frames(q, n_joints, link_pitch):
    """World orientation of each link (0..N) and cross (1..N), and joint centres P_i.

    Returns (link_rotation (N+1,3,3), cross_rotation (N+1,3,3), joint_centre (N+2,3));
    index i is joint/link i, joint_centre[N+1] is the tip (ℓ beyond P_N).
    """
    link_rotation = np.zeros((n_joints + 1, 3, 3))
    cross_rotation = np.zeros((n_joints + 1, 3, 3))
    joint_centre = np.zeros((n_joints + 2, 3))
    elementary = np.empty((3, 3))
    for d in range(3):
        link_rotation[0, d, d] = 1.0
    for i in range(1, n_joints + 1):
        _set_rot_y(elementary, q[2 * i - 2])
        _set_product(cross_rotation[i], link_rotation[i - 1], elementary)
        _set_rot_z(elementary, q[2 * i - 1])
        _set_product(link_rotation[i], cross_rotation[i], elementary)
        for d in range(3):
            joint_centre[i + 1, d] = joint_centre[i, d] + link_pitch * link_rotation[i, d, 0]
    return link_rotation, cross_rotation, joint_centre


@njit(**_JIT)
def _screws_of_frames(link_rotation, cross_rotation, joint_centre, n_joints):
    screws = np.zeros((6, 2 * n_joints))
    for i in range(1, n_joints + 1):
        centre = (joint_centre[i, 0], joint_centre[i, 1], joint_centre[i, 2])
        for col, axis in ((2 * i - 2, _col(link_rotation[i - 1], 1)), (2 * i - 1, _col(cross_rotation[i], 2))):
            moment = _cross(centre, axis)  # v = -ω × P
            for d in range(3):
                screws[d, col] = axis[d]
                screws[3 + d, col] = moment[d]
    return screws


@njit(**_JIT)
def space_screws(q, n_joints, link_pitch):
    """Current joint screws S_k = (ω_k, v_k = -ω_k × P) in {s}: the space Jacobian (6, 2N)."""
    link_rotation, cross_rotation, joint_centre = link_frames(q, n_joints, link_pitch)
    return _screws_of_frames(link_rotation, cross_rotation, joint_centre, n_joints)


@njit(**_JIT)
def crossing_geometry(q, n_joints, disc_offset, hole_y, hole_z):
    """Where each cable crosses each universal joint it passes (paper Eq. 4-8).

    Cable c crosses joint i ≤ k(c) from the distal hole h_d = (-a, y_c, z_c) of link i-1 to
    the proximal hole h_p = (a, y_c, z_c) of link i, in link i-1's frame at the joint centre:
    w = R_i h_p - h_d with R_i = Rot(ŷ, q_2i-1)·Rot(ẑ, q_2i). Returns an array (5, 3N, N):
    [0] crossing length d = |w| (m); [1], [2] ∂d/∂q_2i-1 and ∂d/∂q_2i (m/rad), analytic;
    [3] cosine of the cable's bend at the distal hole (from link i-1's axis x̂ to w/d);
    [4] cosine of its bend at the proximal hole (from w/d to link i's axis R_i x̂).
    Entries with i > k(c) are zero.
    """
    geometry = np.zeros((5, 3 * n_joints, n_joints))
    rel = np.empty((3, 3))
    d_pitch = np.empty((3, 3))
    d_yaw = np.empty((3, 3))
    for i in range(1, n_joints + 1):
        pitch, yaw = q[2 * i - 2], q[2 * i - 1]
        cy, sy, cz, sz = math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
        _relative_rotation(rel, pitch, yaw)
        # ∂R/∂pitch = Rot_y'(pitch) Rot_z(yaw), ∂R/∂yaw = Rot_y(pitch) Rot_z'(yaw)
        d_pitch[0, 0], d_pitch[0, 1], d_pitch[0, 2] = -sy * cz, sy * sz, cy
        d_pitch[1, 0], d_pitch[1, 1], d_pitch[1, 2] = 0.0, 0.0, 0.0
        d_pitch[2, 0], d_pitch[2, 1], d_pitch[2, 2] = -cy * cz, cy * sz, -sy
        d_yaw[0, 0], d_yaw[0, 1], d_yaw[0, 2] = -cy * sz, -cy * cz, 0.0
        d_yaw[1, 0], d_yaw[1, 1], d_yaw[1, 2] = cz, -sz, 0.0
        d_yaw[2, 0], d_yaw[2, 1], d_yaw[2, 2] = sy * sz, sy * cz, 0.0
        link_axis = _col(rel, 0)
        for c in range(3 * (i - 1), 3 * n_joints):
            h_p = (disc_offset, hole_y[c], hole_z[c])
            w = _sub(_mv(rel, h_p), (-disc_offset, hole_y[c], hole_z[c]))
            dist = math.sqrt(_dot(w, w))
            geometry[0, c, i - 1] = dist
            geometry[1, c, i - 1] = _dot(w, _mv(d_pitch, h_p)) / dist
            geometry[2, c, i - 1] = _dot(w, _mv(d_yaw, h_p)) / dist
            geometry[3, c, i - 1] = w[0] / dist
            geometry[4, c, i - 1] = _dot(w, link_axis) / dist
    return geometry


@njit(**_JIT)
def cable_lengths(q, n_joints, disc_offset, hole_y, hole_z, home_length):
    """L_c(q) = L_c,0 + Σ_{i≤k} (d_i,c - 2a) (paper Eq. 6-7)."""
    geometry = crossing_geometry(q, n_joints, disc_offset, hole_y, hole_z)
    lengths = home_length.copy()
    for c in range(3 * n_joints):
        for i in range(c // 3 + 1):
            lengths[c] += geometry[0, c, i] - 2.0 * disc_offset
    return lengths


@njit(**_JIT)
def cable_state_into(n_joints, disc_offset, cable_geometry, q, qd, out):
    """L(q) into ``out[0]`` and J_L(q) q̇ into ``out[1]`` (m, m/s) in one crossing-geometry pass;
    ``cable_geometry`` rows: hole y, hole z (m), home cable length (m)."""
    geometry = crossing_geometry(q, n_joints, disc_offset, cable_geometry[0], cable_geometry[1])
    for c in range(3 * n_joints):
        value = cable_geometry[2, c]
        velocity = 0.0
        for i in range(c // 3 + 1):
            value += geometry[0, c, i] - 2.0 * disc_offset
            velocity += geometry[1, c, i] * qd[2 * i] + geometry[2, c, i] * qd[2 * i + 1]
        out[0, c] = value
        out[1, c] = velocity


@njit(**_JIT)
def cable_state_step(q, qd, n_joints, disc_offset, cable_geometry, out):
    """:func:`cable_state_into` in the protocol's argument order (q, q̇, model…, out): the motor
    loop's compiled step."""
    cable_state_into(n_joints, disc_offset, cable_geometry, q, qd, out)


@njit(**_JIT)
def cable_jacobian(q, n_joints, disc_offset, hole_y, hole_z):
    """J_L = ∂L/∂q (3N, 2N), differentiated analytically from the length formula (Eq. 8)."""
    geometry = crossing_geometry(q, n_joints, disc_offset, hole_y, hole_z)
    jac = np.zeros((3 * n_joints, 2 * n_joints))
    for c in range(3 * n_joints):
        for i in range(c // 3 + 1):
            jac[c, 2 * i] = geometry[1, c, i]
            jac[c, 2 * i + 1] = geometry[2, c, i]
    return jac


@njit(**_INLINE)
def _bend_angle(cosine):
    """acos(cosine) (rad). Cable bends are mostly small: for 1 - cos ≤ 0.02 the series
    acos(1 - y) = √(2y) Σ a_n (y/2)^n, a_n = (2n)! / (4^n (n!)² (2n+1)), to n = 7 (relative
    error < 1e-16 there) costs a third of libm's acos."""
    y = 1.0 - cosine
    if y > 0.02:
        return math.acos(max(-1.0, cosine))
    if y <= 0.0:
        return 0.0
    z = 0.5 * y
    series = 1.0 + z * (1.0 / 6.0 + z * (3.0 / 40.0 + z * (5.0 / 112.0 + z * (35.0 / 1152.0 + z * (
        63.0 / 2816.0 + z * (231.0 / 13312.0 + z * (143.0 / 10240.0)))))))
    return math.sqrt(2.0 * y) * series


@njit(**_JIT)
def segment_torque_matrix(q, qd, friction, slip_speed, n_joints, disc_offset, hole_y, hole_z):
    """The wrench route reduced to one force per crossing, for the allocator (fast path).

    Summed over the links distal to joint i, the hole forces of a cable cancel pairwise
    (each straight segment pulls its two ends equally and oppositely along one line) except
    the pull of the segment crossing joint i on link i's proximal hole. Its moment about
    joint i's axes is -T_i ∂d_i/∂q, with T_i the segment tension after the capstan factors
    exp(μ β sat(L̇/v_s)) of the holes between the drum and that crossing, L̇ = J_L q̇ (the
    factors of the two holes between consecutive crossings are applied as one).
    Returns (2N, 3N) joint torque per unit drum tension; equal to ``cable_torque_matrix``.
    """
    geometry = crossing_geometry(q, n_joints, disc_offset, hole_y, hole_z)
    matrix = np.zeros((2 * n_joints, 3 * n_joints))
    for c in range(3 * n_joints):
        k = c // 3 + 1
        slide_sign = 0.0
        if friction != 0.0:
            velocity = 0.0
            for i in range(k):
                velocity += geometry[1, c, i] * qd[2 * i] + geometry[2, c, i] * qd[2 * i + 1]
            slide_sign = min(1.0, max(-1.0, velocity / slip_speed))
        rate = friction * slide_sign  # capstan exponent per radian of bend
        pending = 0.0  # bend at the proximal hole of the previous link, not yet applied
        segment_tension = 1.0
        for i in range(k):
            if rate != 0.0:
                segment_tension *= math.exp(rate * (pending + _bend_angle(geometry[3, c, i])))
                pending = _bend_angle(geometry[4, c, i])
            matrix[2 * i, c] = -segment_tension * geometry[1, c, i]
            matrix[2 * i + 1, c] = -segment_tension * geometry[2, c, i]
    return matrix


# --- statics: the wrench route ------------------------------------------------------------------
@njit(**_INLINE)
def _capstan(direction_in, direction_out, friction, slide_sign):
    """Tension ratio tip side / drum side where the cable turns from one direction to the
    other: exp(μ β sat(v/v_s)), β the bend angle (Eq. 18-19)."""
    if friction == 0.0:
        return 1.0
    cos_bend = min(1.0, max(-1.0, _dot(direction_in, direction_out)))
    return math.exp(friction * math.acos(cos_bend) * slide_sign)


@njit(**_JIT)
def _fill_cable_torque_matrix(
    matrix, link_rotation, screws, joint_centre, slide_velocity, friction, slip_speed,
    n_joints, disc_offset, hole_y, hole_z,
):
    """Joint torque per unit drum tension into ``matrix`` (2N, 3N), by wrenches (Eq. 12-24).

    Every straight cable segment pulls the two bodies it ends on; the forces at a hole (the
    contact force, friction included through the segment tensions) become spatial wrenches
    (p × f, f) in {s}; the torque at revolute m is S_m · (sum of wrenches on the bodies after
    it), by virtual work.
    """
    for c in range(3 * n_joints):
        k = c // 3 + 1
        h_d = (-disc_offset, hole_y[c], hole_z[c])
        h_p = (disc_offset, hole_y[c], hole_z[c])
        slide_sign = 0.0
        if friction != 0.0:
            slide_sign = min(1.0, max(-1.0, slide_velocity[c] / slip_speed))
        # walk from the drum to the anchor: segment i crosses joint i from the distal hole of
        # link i-1 to the proximal hole of link i; the in-link run i is along link i's axis
        tension = 1.0
        incoming = (1.0, 0.0, 0.0)  # the cable reaches the base disc along the base x axis
        # forces are found base to tip, torques need tip-to-base subtree sums: the per-link
        # wrenches wait in the scratch rows below the torque rows
        for i in range(1, k + 1):
            centre = (joint_centre[i, 0], joint_centre[i, 1], joint_centre[i, 2])
            distal = _add(centre, _mv(link_rotation[i - 1], h_d))
            proximal = _add(centre, _mv(link_rotation[i], h_p))
            seg = _sub(proximal, distal)
            direction = _scale(1.0 / math.sqrt(_dot(seg, seg)), seg)
            tension *= _capstan(incoming, direction, friction, slide_sign)
            segment_tension = tension
            # force of segment i on link i-1 at the distal hole (pull towards link i)
            pull = _scale(segment_tension, direction)
            if i > 1:
                _store_wrench(matrix, c, i - 1, _cross(distal, pull), pull, n_joints)
            # force of segment i on link i at the proximal hole (pull back towards link i-1)
            force = _scale(-segment_tension, direction)
            moment = _cross(proximal, force)
            if i < k:
                axis = _col(link_rotation[i], 0)
                tension *= _capstan(direction, axis, friction, slide_sign)
                # in-link run: pulls the proximal hole forward, the distal hole back
                run = _scale(tension, axis)
                distal_next = _add(
                    (joint_centre[i + 1, 0], joint_centre[i + 1, 1], joint_centre[i + 1, 2]),
                    _mv(link_rotation[i], h_d),
                )
                force = _add(force, run)
                moment = _add(moment, _cross(proximal, run))
                back = _scale(-1.0, run)
                force = _add(force, back)
                moment = _add(moment, _cross(distal_next, back))
                incoming = axis
            _store_wrench(matrix, c, i, moment, force, n_joints)
        # virtual work, tip to base: τ_m = S_m · (wrenches on links i..k), m ∈ joint i
        subtree_m = (0.0, 0.0, 0.0)
        subtree_f = (0.0, 0.0, 0.0)
        for i in range(k, 0, -1):
            wm, wf = _load_wrench(matrix, c, i, n_joints)
            subtree_m = _add(subtree_m, wm)
            subtree_f = _add(subtree_f, wf)
            for row in (2 * i - 2, 2 * i - 1):
                matrix[row, c] = (
                    screws[0, row] * subtree_m[0] + screws[1, row] * subtree_m[1] + screws[2, row] * subtree_m[2]
                    + screws[3, row] * subtree_f[0] + screws[4, row] * subtree_f[1] + screws[5, row] * subtree_f[2]
                )


@njit(**_INLINE)
def _store_wrench(matrix, c, link, moment, force, n_joints):
    """Accumulate a wrench on ``link`` for cable c in the scratch rows kept after the
    2N torque rows (the matrix is allocated with 6N extra rows)."""
    base = 2 * n_joints + 6 * (link - 1)
    for d in range(3):
        matrix[base + d, c] += moment[d]
        matrix[base + 3 + d, c] += force[d]


@njit(**_INLINE)
def _load_wrench(matrix, c, link, n_joints):
    base = 2 * n_joints + 6 * (link - 1)
    return (
        (matrix[base, c], matrix[base + 1, c], matrix[base + 2, c]),
        (matrix[base + 3, c], matrix[base + 4, c], matrix[base + 5, c]),
    )


@njit(**_JIT)
def cable_torque_matrix(q, slide_velocity, friction, slip_speed, n_joints, link_pitch, disc_offset, hole_y, hole_z):
    """Joint torques per unit drum tension (2N, 3N) by the paper's wrench route (Eq. 12-24)."""
    link_rotation, cross_rotation, joint_centre = link_frames(q, n_joints, link_pitch)
    screws = _screws_of_frames(link_rotation, cross_rotation, joint_centre, n_joints)
    work = np.zeros((8 * n_joints, 3 * n_joints))
    _fill_cable_torque_matrix(
        work, link_rotation, screws, joint_centre, slide_velocity, friction, slip_speed,
        n_joints, disc_offset, hole_y, hole_z,
    )
    return work[: 2 * n_joints]


# --- dynamics -----------------------------------------------------------------------------------
@njit(**_JIT)
def inverse_dynamics(q, qd, qdd, gravity, body_mass, body_com, body_inertia, link_pitch, viscous, payload):
    """Newton-Euler in screw form (Lynch & Park §8.3; paper Eq. 25-27).

    Bodies 2i-1 (cross i) and 2i (link i) have frames at joint centre i; body b has mass
    ``body_mass[b]``, CoM ``body_com[b]`` and inertia about the CoM ``body_inertia[b]`` in its
    frame. ``payload`` (kg) is a point mass at the tip of the last link. Twists V = (ω, v) and
    wrenches F = (m, f) in body frames:
        V_b = Ad_{T_b,b-1} V_b-1 + A_b q̇_b,  V̇_b = Ad V̇_b-1 + ad_{V_b} A_b q̇_b + A_b q̈_b,
        F_b = Ad^T_{T_b+1,b} F_b+1 + G_b V̇_b - ad^T_{V_b} (G_b V_b),  τ_b = A_bᵀ F_b + F_v q̇_b,
    with V̇_0 = (0, -g). Returns τ (N·m).
    """
    n_bodies = q.shape[0]
    mass = body_mass.copy()
    com = body_com.copy()
    inertia = body_inertia.copy()
    if payload != 0.0:
        last = n_bodies - 1
        total = mass[last] + payload
        new_com = np.empty(3)
        for d in range(3):
            new_com[d] = mass[last] * com[last, d] / total
        new_com[0] += payload * link_pitch / total
        for point_mass, px, py, pz in (
            (mass[last], com[last, 0], com[last, 1], com[last, 2]), (payload, link_pitch, 0.0, 0.0)
        ):
            r = (px - new_com[0], py - new_com[1], pz - new_com[2])
            rr = _dot(r, r)
            for i in range(3):
                for j in range(3):
                    inertia[last, i, j] += point_mass * ((rr if i == j else 0.0) - r[i] * r[j])
        mass[last] = total
        com[last] = new_com
    twists = np.empty((n_bodies, 12))  # ω, v, ω̇, v̇ per body
    rel_rot = np.empty((n_bodies, 3, 3))
    w_p = (0.0, 0.0, 0.0)
    v_p = (0.0, 0.0, 0.0)
    dw_p = (0.0, 0.0, 0.0)
    dv_p = (-gravity[0], -gravity[1], -gravity[2])
    for b in range(n_bodies):
        pitch_body = b % 2 == 0
        if pitch_body:
            _set_rot_y(rel_rot[b], q[b])
            axis = (0.0, 1.0, 0.0)
        else:
            _set_rot_z(rel_rot[b], q[b])
            axis = (0.0, 0.0, 1.0)
        offset = (link_pitch if (pitch_body and b > 0) else 0.0, 0.0, 0.0)
        rot = rel_rot[b]
        w = _add(_mtv(rot, w_p), _scale(qd[b], axis))
        v = _mtv(rot, _add(v_p, _cross(w_p, offset)))
        dw = _add(_add(_mtv(rot, dw_p), _scale(qd[b], _cross(w, axis))), _scale(qdd[b], axis))
        dv = _add(_mtv(rot, _add(dv_p, _cross(dw_p, offset))), _scale(qd[b], _cross(v, axis)))
        for d in range(3):
            twists[b, d], twists[b, 3 + d], twists[b, 6 + d], twists[b, 9 + d] = w[d], v[d], dw[d], dv[d]
        w_p, v_p, dw_p, dv_p = w, v, dw, dv
    tau = np.empty(n_bodies)
    moment_child = (0.0, 0.0, 0.0)
    force_child = (0.0, 0.0, 0.0)
    for b in range(n_bodies - 1, -1, -1):
        w = (twists[b, 0], twists[b, 1], twists[b, 2])
        v = (twists[b, 3], twists[b, 4], twists[b, 5])
        dw = (twists[b, 6], twists[b, 7], twists[b, 8])
        dv = (twists[b, 9], twists[b, 10], twists[b, 11])
        c = (com[b, 0], com[b, 1], com[b, 2])
        # G V = (I_c ω + c × h, h), h = m (v + ω × c); G V̇ likewise
        momentum = _scale(mass[b], _add(v, _cross(w, c)))
        ang_momentum = _add(_mv(inertia[b], w), _cross(c, momentum))
        lin_rate = _scale(mass[b], _add(dv, _cross(dw, c)))
        ang_rate = _add(_mv(inertia[b], dw), _cross(c, lin_rate))
        # - ad^T_V (P) = (ω × P_m + v × P_f, ω × P_f)
        moment = _add(_add(ang_rate, _cross(w, ang_momentum)), _add(_cross(v, momentum), moment_child))
        force = _add(_add(lin_rate, _cross(w, momentum)), force_child)
        tau[b] = (moment[1] if b % 2 == 0 else moment[2]) + viscous * qd[b]
        offset = (link_pitch if (b % 2 == 0 and b > 0) else 0.0, 0.0, 0.0)
        force_child = _mv(rel_rot[b], force)
        moment_child = _add(_mv(rel_rot[b], moment), _cross(offset, force_child))
    return tau


# --- tension allocation -------------------------------------------------------------------------
@njit(**_INLINE)
def _violation(t0, null, s, t_min, t_max):
    worst = 0.0
    for j in range(3):
        value = t0[j] + s * null[j]
        worst = max(worst, t_min - value, value - t_max)
    return worst


@njit(**_JIT)
def solve_joint_tensions(row1, row2, residual0, residual1, t_min, t_max):
    """Exact solution of min Σ t_j² s.t. [row1; row2]·t = residual, t_min ≤ t ≤ t_max (Eq. 29-31).

    The rows map the joint's own three tensions to torque at its two DOFs. The equality
    leaves a line t = t0 + s·n (t0 the minimum-norm solution, n = row1 × row2); the
    objective |t0|² + s²|n|² is minimised by the s of the bound interval nearest 0.
    Returns (tension tuple, feasible). When the interval is empty, s minimises the largest
    bound violation (the equality still holds) and feasible is False.
    """
    null = _cross(row1, row2)
    gram00, gram01, gram11 = _dot(row1, row1), _dot(row1, row2), _dot(row2, row2)
    det = gram00 * gram11 - gram01 * gram01
    if not det > 1e-300:
        return (np.nan, np.nan, np.nan), False
    y0 = (gram11 * residual0 - gram01 * residual1) / det
    y1 = (gram00 * residual1 - gram01 * residual0) / det
    t0 = _add(_scale(y0, row1), _scale(y1, row2))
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
        return _add(t0, _scale(min(max(0.0, s_low), s_high), null)), True
    # infeasible: minimise the worst violation max_j max(t_min − t_j(s), t_j(s) − t_max), a
    # convex piecewise-linear function of s: its minimum is where a violation line crosses
    # zero or another line (a lower and an upper one, or two of the same bound: t_j = t_l)
    best_s, best = 0.0, np.inf
    for j in range(3):
        for bound in (t_min, t_max):
            if null[j] != 0.0:
                s = (bound - t0[j]) / null[j]
                value = _violation(t0, null, s, t_min, t_max)
                if value < best:
                    best, best_s = value, s
        for l in range(3):
            denom = null[j] + null[l]  # t_min - t_j(s) = t_l(s) - t_max
            if denom != 0.0:
                s = (t_min + t_max - t0[j] - t0[l]) / denom
                value = _violation(t0, null, s, t_min, t_max)
                if value < best:
                    best, best_s = value, s
            slope = null[j] - null[l]  # t_j(s) = t_l(s): both break the same bound equally
            if l > j and slope != 0.0:
                s = (t0[l] - t0[j]) / slope
                value = _violation(t0, null, s, t_min, t_max)
                if value < best:
                    best, best_s = value, s
    return _add(t0, _scale(best_s, null)), False


@njit(**_JIT)
def allocate_recursive(torque_matrix, tau, t_min, t_max):
    """Algorithm 1: tensions joint by joint from the tip, each with its 3-cable QP.

    At joint k the torque of the already-solved cables of joints k+1..N (tension and hole
    contact forces, i.e. the columns of ``torque_matrix``) is removed from τ* at DOFs
    2k-1, 2k (Eq. 33-36) before joint k's own three tensions are solved (Eq. 37).
    Returns (tension, Σ t², first failed joint from the tip (1-based, 0 if none),
    needed_min, needed_max).
    """
    tension = np.zeros(torque_matrix.shape[1])
    objective, failed_joint, needed_min, needed_max = allocate_recursive_into(torque_matrix, tau, t_min, t_max, tension)
    return tension, objective, failed_joint, needed_min, needed_max


@njit(**_JIT)
def allocate_recursive_into(torque_matrix, tau, t_min, t_max, tension):
    """:func:`allocate_recursive` writing the tensions into ``tension`` (N); returns
    (Σ t², first failed joint or 0, needed_min, needed_max)."""
    n_joints = tau.shape[0] // 2
    failed_joint = 0
    needed_min, needed_max = 0.0, 0.0
    for k in range(n_joints, 0, -1):
        r0, r1, c0 = 2 * k - 2, 2 * k - 1, 3 * k - 3
        residual0, residual1 = tau[r0], tau[r1]
        for c in range(3 * k, 3 * n_joints):
            residual0 -= torque_matrix[r0, c] * tension[c]
            residual1 -= torque_matrix[r1, c] * tension[c]
        row1 = (torque_matrix[r0, c0], torque_matrix[r0, c0 + 1], torque_matrix[r0, c0 + 2])
        row2 = (torque_matrix[r1, c0], torque_matrix[r1, c0 + 1], torque_matrix[r1, c0 + 2])
        joint_tension, feasible = solve_joint_tensions(row1, row2, residual0, residual1, t_min, t_max)
        for j in range(3):
            tension[c0 + j] = joint_tension[j]
        if not feasible and failed_joint == 0:
            failed_joint = k
            needed_min = min(joint_tension[0], joint_tension[1], joint_tension[2])
            needed_max = max(joint_tension[0], joint_tension[1], joint_tension[2])
    objective = 0.0
    for c in range(3 * n_joints):
        objective += tension[c] * tension[c]
    return objective, failed_joint, needed_min, needed_max


@njit(**_JIT)
def allocate_tensions_into(q, qd, tau, scalars, hole_y, hole_z, with_friction, tension):
    """The friction-aware (``with_friction``) cable map at (q, q̇) and Algorithm 1 for τ, in
    one compiled call writing ``tension`` (N): the allocator block's per-tick work. ``scalars``
    as in :func:`required_tensions`. Returns (Σ t², first failed joint or 0, needed_min,
    needed_max)."""
    friction = scalars[2] if with_friction else 0.0
    matrix = segment_torque_matrix(q, qd, friction, scalars[3], q.shape[0] // 2, scalars[1], hole_y, hole_z)
    return allocate_recursive_into(matrix, tau, scalars[5], scalars[6], tension)


@njit(**_JIT)
def allocation_step(q, qd, tau, scalars, hole_y, hole_z, with_friction, tension, status):
    """:func:`allocate_tensions_into` in the protocol's form: the tensions (N) and ``status[0]``,
    the first failed universal joint (1-based) or 0: the allocator block's step."""
    status[0] = allocate_tensions_into(q, qd, tau, scalars, hole_y, hole_z, with_friction, tension)[1]


# --- the whole inverse-dynamics chain in one call ------------------------------------------------
#: layout of the ``scalars`` array of :func:`required_tensions`
SCALARS = ("link_pitch", "disc_offset", "hole_coefficient", "hole_slip_speed", "joint_viscous", "t_min", "t_max")


@njit(**_JIT)
def required_tensions(q, qd, qdd, payload, scalars, gravity, body_mass, body_com, body_inertia, hole_y, hole_z):
    """τ* = ID(q, q̇, q̈) with friction, the friction-aware cable map and Algorithm 1: what a
    controller needs per tick, in one compiled call.

    Returns (τ*, tension, Σ t², first failed joint or 0, needed_min, needed_max).
    """
    link_pitch, disc_offset, friction, slip_speed = scalars[0], scalars[1], scalars[2], scalars[3]
    viscous, t_min, t_max = scalars[4], scalars[5], scalars[6]
    tau = inverse_dynamics(q, qd, qdd, gravity, body_mass, body_com, body_inertia, link_pitch, viscous, payload)
    matrix = segment_torque_matrix(q, qd, friction, slip_speed, q.shape[0] // 2, disc_offset, hole_y, hole_z)
    tension, objective, failed, needed_min, needed_max = allocate_recursive(matrix, tau, t_min, t_max)
    return tau, tension, objective, failed, needed_min, needed_max
