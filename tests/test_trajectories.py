"""The quintic rest-to-rest trajectory against finite differences and its boundary values."""

import numpy as np
import pytest

from cdrm_cosim.trajectories import QuinticTrajectory


def test_boundary_conditions_and_hold():
    trajectory = QuinticTrajectory(np.array([0.0, 1.0]), np.array([0.5, -1.0]), 4.0, t_start=1.0)
    for t, expected in ((0.0, [0.0, 1.0]), (1.0, [0.0, 1.0]), (5.0, [0.5, -1.0]), (9.0, [0.5, -1.0])):
        q, qd, qdd = trajectory.evaluate(t)
        np.testing.assert_allclose(q, expected, atol=1e-15)
        np.testing.assert_allclose(qd, 0.0, atol=1e-15)
        np.testing.assert_allclose(qdd, 0.0, atol=1e-15)
    q_mid, _, qdd_mid = trajectory.evaluate(3.0)
    np.testing.assert_allclose(q_mid, [0.25, 0.0], atol=1e-15)  # symmetric: halfway at mid-time
    np.testing.assert_allclose(qdd_mid, 0.0, atol=1e-12)  # inflection at mid-time


def test_derivatives_match_central_differences():
    trajectory = QuinticTrajectory(np.array([0.0, 0.3]), np.array([1.0, -0.2]), 2.0)
    h = 1e-6
    for t in np.linspace(0.05, 1.95, 17):
        q_plus, qd_plus, _ = trajectory.evaluate(t + h)
        q_minus, qd_minus, _ = trajectory.evaluate(t - h)
        _, qd, qdd = trajectory.evaluate(t)
        np.testing.assert_allclose(qd, (q_plus - q_minus) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(qdd, (qd_plus - qd_minus) / (2 * h), atol=1e-7)


def test_rejects_non_positive_duration():
    with pytest.raises(ValueError, match="duration"):
        QuinticTrajectory(np.zeros(1), np.ones(1), 0.0)
