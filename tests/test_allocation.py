"""Tension allocation: the recursive Algorithm 1 against the monolithic piqp QP and against
the physics of the torque map."""

import numpy as np
import pytest

from cdrm_cosim.families.cdrm import kernels as cdrm_kernels


def _gravity_torque(robot, q, payload=0.0):
    zero = np.zeros(robot.n_dof)
    return robot.inverse_dynamics(q, zero, zero, payload=payload)


def _check_allocation(robot, q, tau, result, qd=None):
    velocity = None if qd is None else robot.cable_velocities(q, qd)
    produced = robot.cable_torques(q, result.tension, velocity)
    assert np.linalg.norm(produced - tau) <= 1e-9 * np.linalg.norm(tau)
    assert result.tension.min() >= robot.t_min - 1e-9
    assert result.tension.max() <= robot.t_max + 1e-9
    assert result.objective == pytest.approx(result.tension @ result.tension, rel=1e-12)


def test_recursive_meets_torque_and_bounds_in_moving_states(robot, rng):
    for _ in range(10):
        q = rng.uniform(-0.4, 0.4, robot.n_dof)
        qd = rng.normal(0.0, 0.5, robot.n_dof)
        qdd = rng.normal(0.0, 1.0, robot.n_dof)
        tau = robot.inverse_dynamics(q, qd, qdd)
        result = robot.allocate(q, tau, qd)
        assert result.status == "ok"
        _check_allocation(robot, q, tau, result, qd)


def test_frictionless_allocation_meets_virtual_work(cdrm8, rng):
    """Checked through -J_Lᵀ t, a route that shares no code with the allocator's map."""
    q = rng.uniform(-0.4, 0.4, cdrm8.n_dof)
    tau = _gravity_torque(cdrm8, q)
    result = cdrm8.allocate(q, tau)
    produced = -cdrm8.cable_jacobian(q).T @ result.tension
    assert np.linalg.norm(produced - tau) <= 1e-9 * np.linalg.norm(tau)


@pytest.mark.parametrize("payload", [0.0, 0.5])
def test_recursive_equals_monolithic_at_home(robot, payload):
    q = np.zeros(robot.n_dof)
    tau = _gravity_torque(robot, q, payload)
    recursive = robot.allocate(q, tau, method="recursive")
    monolithic = robot.allocate(q, tau, method="qp")
    assert recursive.status == monolithic.status == "ok"
    assert recursive.objective == pytest.approx(monolithic.objective, rel=1e-9)
    np.testing.assert_allclose(recursive.tension, monolithic.tension, atol=1e-6)


def test_recursive_is_feasible_never_better_in_bent_poses(robot, rng):
    for _ in range(10):
        q = rng.uniform(-0.5, 0.5, robot.n_dof)
        tau = _gravity_torque(robot, q) + rng.normal(0.0, 0.05, robot.n_dof)
        recursive = robot.allocate(q, tau, method="recursive")
        monolithic = robot.allocate(q, tau, method="qp")
        assert recursive.status == monolithic.status == "ok"
        _check_allocation(robot, q, tau, monolithic)
        assert recursive.objective >= monolithic.objective * (1 - 1e-9)


def test_one_cable_per_joint_at_t_min_along_the_quintic_motion(cdrm8):
    """Paper Fig. 9: minimising Σt² leaves the cable working against the motion at t_min."""
    trajectory = cdrm8.reference_trajectory()
    for t in np.linspace(0.0, trajectory.duration, 81):
        q, qd, qdd = trajectory.evaluate(t)
        result = cdrm8.required_tensions(q, qd, qdd)
        assert result.status == "ok"
        per_joint_minimum = result.tension.reshape(cdrm8.n_joints, 3).min(axis=1)
        np.testing.assert_allclose(per_joint_minimum, cdrm8.t_min, atol=1e-9)


def test_fused_call_equals_the_separate_steps(robot, rng):
    q = rng.uniform(-0.4, 0.4, robot.n_dof)
    qd = rng.normal(0.0, 0.5, robot.n_dof)
    qdd = rng.normal(0.0, 1.0, robot.n_dof)
    fused = robot.required_tensions(q, qd, qdd, payload=0.3)
    tau = robot.inverse_dynamics(q, qd, qdd, payload=0.3)
    separate = robot.allocate(q, tau, qd)
    np.testing.assert_array_equal(fused.torque, tau)
    np.testing.assert_allclose(fused.tension, separate.tension, rtol=1e-14, atol=1e-12)


def test_infeasible_torque_names_the_joint_and_the_range(cdrm8):
    q = np.zeros(cdrm8.n_dof)
    tau = _gravity_torque(cdrm8, q)
    tau[4] += 50.0  # far beyond what joint 3's cables can hold within t_max
    result = cdrm8.allocate(q, tau)
    assert result.status == "infeasible"
    assert result.failed_joint == 3
    low, high = result.needed_range
    assert high > cdrm8.t_max
    # the policy keeps the torque equality and minimises the worst bound violation
    produced = cdrm8.cable_torques(q, result.tension)
    assert np.linalg.norm(produced - tau) <= 1e-9 * np.linalg.norm(tau)
    monolithic = cdrm8.allocate(q, tau, method="qp")
    assert monolithic.status == "infeasible"


def test_joint_qp_is_the_exact_optimum(rng):
    """The closed-form 3-cable solution against a dense scan of the feasible line."""
    for _ in range(20):
        row1, row2 = tuple(rng.normal(0, 0.01, 3)), tuple(rng.normal(0, 0.01, 3))
        residual = rng.normal(0, 0.5, 2)
        tension, feasible = cdrm_kernels.solve_joint_tensions(row1, row2, residual[0], residual[1], 20.0, 400.0)
        block = np.array([row1, row2])
        if not feasible:
            continue
        tension = np.array(tension)
        null = np.cross(row1, row2)
        candidates = tension[None, :] + np.linspace(-1e4, 1e4, 200001)[:, None] * null[None, :] / np.linalg.norm(null)
        inside = np.all((candidates >= 20.0 - 1e-12) & (candidates <= 400.0 + 1e-12), axis=1)
        best = (candidates[inside] ** 2).sum(axis=1).min()
        np.testing.assert_allclose(block @ tension, residual, atol=1e-12)
        assert tension @ tension <= best * (1 + 1e-12)
