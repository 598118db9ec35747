"""Newton-Euler inverse dynamics against Pinocchio (a reference library) and against the
Lagrangian identity τ(q, 0, q̈) - τ(q, 0, 0) = M(q) q̈ with M from Pinocchio's CRBA."""

import numpy as np
import pinocchio as pin
import pytest

from cdrm_cosim.families.cdrm.pinocchio_model import build_model


@pytest.mark.parametrize("payload", [0.0, 0.5])
def test_inverse_dynamics_matches_pinocchio_rnea(robot, rng, payload):
    model = build_model(robot, payload)
    data = model.createData()
    viscous = robot.params.friction.joint_viscous
    for _ in range(10):
        q = rng.uniform(-1.2, 1.2, robot.n_dof)
        qd = rng.normal(0.0, 1.5, robot.n_dof)
        qdd = rng.normal(0.0, 3.0, robot.n_dof)
        ours = robot.inverse_dynamics(q, qd, qdd, payload=payload)
        reference = pin.rnea(model, data, q, qd, qdd) + viscous * qd
        assert np.abs(ours - reference).max() <= 1e-10 * max(1.0, np.abs(reference).max())


def test_mass_matrix_columns_match_crba(robot, rng):
    model = build_model(robot)
    data = model.createData()
    q = rng.uniform(-1.0, 1.0, robot.n_dof)
    zero = np.zeros(robot.n_dof)
    gravity_only = robot.inverse_dynamics(q, zero, zero)
    mass_matrix = pin.crba(model, data, q)
    mass_matrix = np.triu(mass_matrix) + np.triu(mass_matrix, 1).T
    for k in range(robot.n_dof):
        unit = np.zeros(robot.n_dof)
        unit[k] = 1.0
        column = robot.inverse_dynamics(q, zero, unit) - gravity_only
        np.testing.assert_allclose(column, mass_matrix[:, k], atol=1e-13)


def test_static_gravity_torque_by_hand(cdrm8):
    """Arm straight and horizontal: the pitch torque at joint 1 holds every mass's moment."""
    p = cdrm8.params
    n, pitch = cdrm8.n_joints, p.geometry.link_pitch
    moment = sum(
        p.inertia.cross_mass * i * pitch + p.inertia.link_mass * (i * pitch + p.inertia.link_com_offset)
        for i in range(n)
    )
    zero = np.zeros(cdrm8.n_dof)
    tau = cdrm8.inverse_dynamics(zero, zero, zero)
    # gravity -z on a mass at +x pulls it round +y: holding it needs τ about ŷ = -(x × m g)_y
    assert tau[0] == pytest.approx(-moment * 9.81, rel=1e-12)
    np.testing.assert_allclose(tau[1::2], 0.0, atol=1e-15)
