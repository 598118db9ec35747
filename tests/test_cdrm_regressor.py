"""Dynamic-parameter regressors of the CDRM chain held against independent routes: the model's
screw Newton-Euler, Pinocchio's joint-torque regressor and RNEA, Pinocchio's CRBA and Coriolis
matrix, and the skew-symmetry of Ṁ - 2C by finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from cdrm_cosim.families.cdrm import regressor as reg
from cdrm_cosim.families.cdrm.pinocchio_model import build_model


def _states(rng, n, count=5):
    return [tuple(rng.uniform(-1.0, 1.0, n) * scale for scale in (1.0, 2.0, 5.0, 5.0)) for _ in range(count)]


def _full(m):
    return np.triu(m) + np.triu(m, 1).T


@pytest.mark.parametrize("payload", [0.0, 0.5])
def test_standard_regressor_times_theta_is_inverse_dynamics(robot, rng, payload):
    regressor = reg.Regressor(robot)
    theta = reg.theta_from_robot(robot, payload)
    for q, v, a, _ in _states(rng, robot.n_dof):
        expected = robot.inverse_dynamics(q, v, a, payload)
        got = regressor.standard(q, v, a) @ theta
        assert np.max(np.abs(got - expected)) <= 1e-10 * np.max(np.abs(expected))
    # the payload changes the answer (so the payload route is exercised)
    q, v, a, _ = _states(rng, robot.n_dof, 1)[0]
    assert not np.allclose(regressor.standard(q, v, a) @ reg.theta_from_robot(robot), robot.inverse_dynamics(q, v, a, payload + 0.3))


def test_standard_regressor_matches_pinocchio(robot, rng):
    """Same parameter order and frames as Pinocchio's dynamic parameters: the body columns are
    Pinocchio's joint-torque regressor, the friction columns diag(v)."""
    model = build_model(robot)
    data = model.createData()
    n = robot.n_dof
    for q, v, a, _ in _states(rng, n, 3):
        y0 = reg.standard_regressor(robot, q, v, a)
        y_pin = pin.computeJointTorqueRegressor(model, data, q, v, a)
        assert y_pin.shape == (n, 10 * n) and np.max(np.abs(y_pin)) > 1.0
        np.testing.assert_allclose(y0[:, : 10 * n], y_pin, rtol=0, atol=1e-11 * np.max(np.abs(y_pin)))
        np.testing.assert_array_equal(y0[:, 10 * n:], np.diag(v))


def test_standard_regressor_with_random_parameters_matches_pinocchio_rnea(cdrm8, rng):
    """Random physical inertias (not the robot file's) through Pinocchio's RNEA."""
    n = cdrm8.n_dof
    model = build_model(cdrm8)
    theta = np.zeros(reg.n_parameters(n))
    for j in range(n):
        mass = rng.uniform(0.01, 0.2)
        com = rng.uniform(-0.05, 0.1, 3)
        root = rng.normal(size=(3, 3)) * 1e-2
        inertia = pin.Inertia(mass, com, root @ root.T + 1e-5 * np.eye(3))
        model.inertias[j + 1] = inertia
        theta[10 * j: 10 * j + 10] = inertia.toDynamicParameters()
    friction = rng.uniform(0.0, 0.01, n)
    theta[10 * n:] = friction
    data = model.createData()
    for q, v, a, _ in _states(rng, n, 3):
        expected = pin.rnea(model, data, q, v, a) + friction * v
        got = reg.standard_regressor(cdrm8, q, v, a) @ theta
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * np.max(np.abs(expected)))


def test_theta_layout(cdrm8):
    n = cdrm8.n_dof
    names = reg.parameter_names(cdrm8)
    theta = reg.theta_from_robot(cdrm8, payload=0.5)
    assert len(names) == len(theta) == reg.n_parameters(n) == 88
    assert names[:2] == ["u1_cross.m", "u1_cross.mcx"] and names[10] == "link1.m" and names[-1] == "u4_yaw.fv"
    kinds = reg.parameter_kinds(n)
    inertia = cdrm8.params.inertia
    total = n // 2 * (inertia.link_mass + inertia.cross_mass) + 0.5
    assert theta[kinds == 0].sum() == pytest.approx(total)
    assert theta[names.index("link4.mcx")] == pytest.approx(inertia.link_mass * inertia.link_com_offset + 0.5 * 0.12)
    np.testing.assert_array_equal(theta[kinds == 3], inertia.link_mass * 0 + cdrm8.params.friction.joint_viscous)


def _pinocchio_terms(robot, q, qd):
    model = build_model(robot)
    data = model.createData()
    mass = _full(pin.crba(model, data, q))
    coriolis = pin.computeCoriolisMatrix(model, data, q, qd).copy()
    gravity = pin.computeGeneralizedGravity(model, data, q).copy()
    return mass, coriolis, gravity


def test_slotine_li_regressor_matches_pinocchio_M_C_G(robot, rng):
    regressor = reg.Regressor(robot)
    theta = reg.theta_from_robot(robot)
    fv = robot.params.friction.joint_viscous
    for q, qd, qdd_r, qd_r in _states(rng, robot.n_dof, 4):
        mass, coriolis, gravity = _pinocchio_terms(robot, q, qd)
        expected = mass @ qdd_r + coriolis @ qd_r + gravity + fv * qd_r
        got = regressor.slotine_li(q, qd, qd_r, qdd_r) @ theta
        assert np.max(np.abs(got - expected)) <= 1e-10 * np.max(np.abs(expected))
        # with q̇_r = q̇ it is the standard regressor; with q̇_r ≠ q̇ it is not the plain one
        np.testing.assert_allclose(regressor.slotine_li(q, qd, qd, qdd_r), regressor.standard(q, qd, qdd_r), rtol=0, atol=1e-13)
        assert not np.allclose(got, regressor.standard(q, qd_r, qdd_r) @ theta, rtol=1e-6)


def test_slotine_li_regressor_is_the_polarisation_of_the_standard_one(cdrm8, rng):
    """Polarisation (docs/families/cdrm.md): Y = Y0(q, 0, q̈_r) + ¼[Y0(q, q̇ + q̇_r, 0) - Y0(q, q̇ - q̇_r, 0)] (body columns)."""
    regressor = reg.Regressor(cdrm8)
    n = cdrm8.n_dof
    zero = np.zeros(n)
    for q, qd, qdd_r, qd_r in _states(rng, n, 3):
        y = regressor.slotine_li(q, qd, qd_r, qdd_r)
        polar = regressor.standard(q, zero, qdd_r) + 0.25 * (
            regressor.standard(q, qd + qd_r, zero) - regressor.standard(q, qd - qd_r, zero)
        )
        np.testing.assert_allclose(y[:, : 10 * n], polar[:, : 10 * n], rtol=0, atol=1e-12 * np.max(np.abs(y)))


def _implied_terms(regressor, theta, q, qd):
    """M(q), C(q, q̇), G(q) implied by Y (friction columns removed)."""
    n = len(q)
    zero = np.zeros(n)
    body = theta.copy()
    body[10 * n:] = 0.0
    gravity = regressor.slotine_li(q, qd, zero, zero) @ body
    eye = np.eye(n)
    coriolis = np.column_stack([regressor.slotine_li(q, qd, eye[k], zero) @ body - gravity for k in range(n)])
    mass = np.column_stack([regressor.slotine_li(q, zero, zero, eye[k]) @ body - gravity for k in range(n)])
    return mass, coriolis, gravity


def test_skew_symmetry_of_mdot_minus_two_c(robot, rng):
    """sᵀ(Ṁ - 2C)s = 0 for the C implied by Y, Ṁ by central differences of the M implied by Y."""
    regressor = reg.Regressor(robot)
    theta = reg.theta_from_robot(robot, payload=0.5)
    h = 1e-6
    for q, qd, s, _ in _states(rng, robot.n_dof, 4):
        mass, coriolis, _ = _implied_terms(regressor, theta, q, qd)
        np.testing.assert_allclose(mass, mass.T, atol=1e-14)
        m_plus = _implied_terms(regressor, theta, q + h * qd, qd)[0]
        m_minus = _implied_terms(regressor, theta, q - h * qd, qd)[0]
        m_dot = (m_plus - m_minus) / (2 * h)
        n_matrix = m_dot - 2 * coriolis
        scale = np.max(np.abs(m_dot))
        assert scale > 1e-4
        assert abs(s @ n_matrix @ s) <= 1e-7 * scale * (s @ s)
        np.testing.assert_allclose(n_matrix + n_matrix.T, 0.0, atol=1e-7 * scale)
        # the plain factor C0 (from Y0 columns at q̇_r = q̇) would not be skew in general:
        # the property is specific to the Christoffel factor, which is symmetric in (q̇, q̇_r)
        _, coriolis_s, _ = _implied_terms(regressor, theta, q, s)
        np.testing.assert_allclose(coriolis @ s, coriolis_s @ qd, atol=1e-12 * scale)


def test_regressor_checks_shapes(cdrm8):
    regressor = reg.Regressor(cdrm8)
    with pytest.raises(ValueError, match="expected 8 joint values"):
        regressor.standard(np.zeros(7), np.zeros(8), np.zeros(8))
    with pytest.raises(ValueError, match="out must be"):
        regressor.standard(np.zeros(8), np.zeros(8), np.zeros(8), out=np.zeros((8, 80)))
