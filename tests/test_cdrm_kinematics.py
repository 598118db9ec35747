"""Kinematics: POE forward kinematics, space Jacobian and cable lengths against independent
routes (finite differences, the home geometry worked out by hand)."""

import numpy as np
import pytest
from scipy.linalg import logm

from cdrm_cosim.families.cdrm import kernels as cdrm_kernels


def _central_difference(function, q, step=1e-6):
    columns = []
    for k in range(q.size):
        dq = np.zeros_like(q)
        dq[k] = step
        columns.append((function(q + dq) - function(q - dq)) / (2 * step))
    return np.stack(columns, axis=-1)


def test_home_pose_is_straight_along_x(robot):
    pose = robot.forward_kinematics(np.zeros(robot.n_dof))
    expected = np.eye(4)
    expected[0, 3] = robot.n_joints * robot.params.geometry.link_pitch
    np.testing.assert_allclose(pose, expected, atol=1e-15)


def test_poe_matches_link_by_link_frames(robot, rng):
    """The product of exponentials equals the chain of relative rotations Ry·Rz and pitches."""
    pitch = robot.params.geometry.link_pitch
    for _ in range(5):
        q = rng.uniform(-1.0, 1.0, robot.n_dof)
        link_rotation, _cross, joint_centre = cdrm_kernels.link_frames(q, robot.n_joints, pitch)
        pose = robot.forward_kinematics(q)
        np.testing.assert_allclose(pose[:3, :3], link_rotation[-1], atol=1e-12)
        np.testing.assert_allclose(pose[:3, 3], joint_centre[-1], atol=1e-12)


def test_space_jacobian_is_the_twist_of_finite_differences(robot, rng):
    """[V_s] = Ṫ T⁻¹: column k of J_s from the matrix log of T(q + h e_k) T(q)⁻¹ / h."""
    q = rng.uniform(-0.8, 0.8, robot.n_dof)
    jac = robot.space_jacobian(q)
    pose_inv = np.linalg.inv(robot.forward_kinematics(q))
    h = 1e-7
    for k in range(robot.n_dof):
        dq = np.zeros(robot.n_dof)
        dq[k] = h
        twist_matrix = np.real(logm(robot.forward_kinematics(q + dq) @ pose_inv)) / h
        omega = np.array([twist_matrix[2, 1], twist_matrix[0, 2], twist_matrix[1, 0]])
        np.testing.assert_allclose(jac[:, k], np.concatenate([omega, twist_matrix[:3, 3]]), atol=2e-6)


def test_cable_lengths_at_home(robot):
    """At home every crossing is 2a long: L = L_drum + k·2a + (k-1)(ℓ - 2a) for joint k."""
    g = robot.params.geometry
    k = np.repeat(np.arange(1, robot.n_joints + 1), 3)
    expected = g.drum_to_base_length + k * 2 * g.disc_offset + (k - 1) * (g.link_pitch - 2 * g.disc_offset)
    np.testing.assert_allclose(robot.cable_lengths(np.zeros(robot.n_dof)), expected, rtol=1e-14)


def test_crossing_length_from_world_hole_positions(cdrm8, rng):
    """Cable length change across joint 1 equals the distance of the two holes in {s}."""
    q = rng.uniform(-0.6, 0.6, cdrm8.n_dof)
    g = cdrm8.params.geometry
    a, r = g.disc_offset, g.disc_radius
    pose_link1 = cdrm8.forward_kinematics(np.concatenate([q[:2], np.zeros(cdrm8.n_dof - 2)]))
    for c in range(3):  # the cables of joint 1 cross joint 1 only
        phi = cdrm8.hole_angle[c]
        base_hole = np.array([-a, r * np.cos(phi), r * np.sin(phi)])
        link_hole = pose_link1[:3, :3] @ np.array([a, r * np.cos(phi), r * np.sin(phi)])
        crossing = np.linalg.norm(link_hole - base_hole)
        q1 = np.concatenate([q[:2], np.zeros(cdrm8.n_dof - 2)])
        change = cdrm8.cable_lengths(q1)[c] - cdrm8.cable_lengths(np.zeros(cdrm8.n_dof))[c]
        assert change == pytest.approx(crossing - 2 * a, abs=1e-15)


def test_cable_jacobian_equals_central_differences(robot, rng):
    for _ in range(5):
        q = rng.uniform(-0.8, 0.8, robot.n_dof)
        analytic = robot.cable_jacobian(q)
        numeric = _central_difference(robot.cable_lengths, q)
        scale = np.abs(analytic).max()
        assert np.abs(analytic - numeric).max() <= 1e-7 * scale


def test_cable_jacobian_is_block_lower_triangular(robot, rng):
    """A cable of joint k depends on joints 1..k only."""
    jac = robot.cable_jacobian(rng.uniform(-0.8, 0.8, robot.n_dof))
    for c in range(robot.n_cables):
        k = c // 3 + 1
        assert np.all(jac[c, 2 * k :] == 0.0)
        assert np.all(np.abs(jac[c, : 2 * k]) > 0.0)
