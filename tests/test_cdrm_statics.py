"""The tension-to-torque map: the paper's wrench route against virtual work on ∂L/∂q, and
the hole friction against the energy balance."""

import numpy as np
import pytest

from cdrm_cosim.families.cdrm import model as cdrm


def test_wrench_route_equals_virtual_work_without_friction(robot, rng):
    """τ = -J_L(q)ᵀ t: two independent implementations of one physics (docs/families/cdrm.md)."""
    for _ in range(10):
        q = rng.uniform(-0.9, 0.9, robot.n_dof)
        tension = rng.uniform(0.0, 400.0, robot.n_cables)
        by_wrenches = robot.cable_torques(q, tension)
        by_virtual_work = -robot.cable_jacobian(q).T @ tension
        assert np.linalg.norm(by_wrenches - by_virtual_work) <= 1e-10 * np.linalg.norm(by_virtual_work)


def test_zero_velocity_means_no_friction(cdrm8, rng):
    q = rng.uniform(-0.5, 0.5, cdrm8.n_dof)
    tension = rng.uniform(20.0, 100.0, cdrm8.n_cables)
    at_rest = cdrm8.cable_torques(q, tension, cable_velocity=np.zeros(cdrm8.n_cables))
    np.testing.assert_allclose(at_rest, cdrm8.cable_torques(q, tension), rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("joint", [0, 1, 2, 3])
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_hole_friction_dissipates(cdrm8, rng, joint, direction):
    """Moving one universal joint, the power the cables deliver to the arm (τ·q̇) is less than
    the power the drums put in (-Σ t L̇): friction only takes energy out."""
    q = rng.uniform(-0.5, 0.5, cdrm8.n_dof)
    qd = np.zeros(cdrm8.n_dof)
    qd[2 * joint : 2 * joint + 2] = direction * rng.uniform(0.2, 1.0, 2)
    cable_velocity = cdrm8.cable_velocities(q, qd)
    tension = rng.uniform(20.0, 200.0, cdrm8.n_cables)
    arm_power = cdrm8.cable_torques(q, tension, cable_velocity) @ qd
    drum_power = -tension @ cable_velocity
    assert arm_power < drum_power
    # and with μ = 0 the two powers balance exactly
    assert cdrm8.cable_torques(q, tension) @ qd == pytest.approx(drum_power, rel=1e-12)


def test_capstan_factor_of_a_single_bend(tmp_path, cdrm8):
    """One joint bent, tension on one cable of joint 1 sliding in: the torque it makes is the
    frictionless one times exp(-μ β) (the bend at the base hole only, the anchor is next)."""
    robot_file = tmp_path / "one_joint.toml"
    robot_file.write_text('extends = "cdrm8"\n[robot]\nname = "one"\nn_joints = 1\n'
                          "[reference_motion]\nq_start = [0.0, 0.0]\nq_end = [0.1, 0.1]\n")
    robot = cdrm.load_robot(robot_file)
    q = np.array([0.4, 0.0])
    tension = np.array([50.0, 0.0, 0.0])
    g, mu = robot.params.geometry, robot.params.friction.hole_coefficient
    phi = robot.hole_angle[0]
    base_hole = np.array([-g.disc_offset, g.disc_radius * np.cos(phi), g.disc_radius * np.sin(phi)])
    rot = robot.forward_kinematics(q)[:3, :3]
    link_hole = rot @ np.array([g.disc_offset, g.disc_radius * np.cos(phi), g.disc_radius * np.sin(phi)])
    direction = (link_hole - base_hole) / np.linalg.norm(link_hole - base_hole)
    bend = np.arccos(direction[0])
    reeling_in = -np.ones(3)  # dL/dt < 0, saturated
    ratio = robot.cable_torques(q, tension, reeling_in) / robot.cable_torques(q, tension)
    np.testing.assert_allclose(ratio, np.exp(-mu * bend), rtol=1e-12)


def test_allocator_map_equals_the_hole_by_hole_wrench_route(robot, rng):
    """The allocator's one-force-per-crossing map against the full sum of hole wrenches,
    hole friction included, in moving states."""
    from cdrm_cosim.families.cdrm import kernels as cdrm_kernels

    f, g = robot.params.friction, robot.params.geometry
    for _ in range(10):
        q = rng.uniform(-0.8, 0.8, robot.n_dof)
        qd = rng.normal(0.0, 1.0, robot.n_dof)
        by_holes = robot.cable_torque_matrix(q, robot.cable_velocities(q, qd))
        by_crossings = cdrm_kernels.segment_torque_matrix(
            q, qd, f.hole_coefficient, f.hole_slip_speed, robot.n_joints, g.disc_offset,
            g.disc_radius * np.cos(robot.hole_angle), g.disc_radius * np.sin(robot.hole_angle),
        )
        assert np.abs(by_holes - by_crossings).max() <= 1e-12 * np.abs(by_holes).max()
        assert not np.allclose(by_holes, robot.cable_torque_matrix(q))  # friction did act
