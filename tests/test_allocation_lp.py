"""The shared LP allocation (min Σt by HiGHS) against an exhaustive search of the vertices of
the feasible polytope — an independent route to the same optimum — and against the QP."""

from itertools import combinations, product

import numpy as np
import pytest

from cdrm_cosim.cable.allocation import allocate_lp, allocate_qp


def _vertex_optimum(structure, force, t_min, t_max):
    """min Σt over every basic solution: n_dof free tensions, the others at a bound."""
    n_dof, n_cables = structure.shape
    best = np.inf
    for free in combinations(range(n_cables), n_dof):
        fixed = [c for c in range(n_cables) if c not in free]
        block = structure[:, list(free)]
        if abs(np.linalg.det(block)) < 1e-12:
            continue
        for bounds in product((t_min, t_max), repeat=len(fixed)):
            tension = np.empty(n_cables)
            tension[fixed] = bounds
            tension[list(free)] = np.linalg.solve(block, force - structure[:, fixed] @ np.array(bounds))
            if tension.min() >= t_min - 1e-9 and tension.max() <= t_max + 1e-9:
                best = min(best, tension.sum())
    return best


def test_lp_reaches_the_vertex_optimum_and_beats_the_qp_on_its_objective(rng):
    """A random 3-DOF, 6-cable structure (a platform's size) with a feasible demand."""
    for _ in range(5):
        structure = rng.normal(size=(3, 6))
        force = structure @ rng.uniform(30.0, 80.0, 6)  # a known feasible tension set
        lp = allocate_lp(structure, force, 20.0, 200.0)
        assert lp.ok and lp.method == "lp"
        np.testing.assert_allclose(structure @ lp.tension, force, atol=1e-7)
        assert lp.tension.min() >= 20.0 - 1e-9 and lp.tension.max() <= 200.0 + 1e-9
        assert lp.objective == pytest.approx(_vertex_optimum(structure, force, 20.0, 200.0), rel=1e-9)
        qp = allocate_qp(structure, force, 20.0, 200.0)
        assert qp.ok and lp.objective <= qp.tension.sum() + 1e-9  # the QP's tensions are feasible for the LP


def test_lp_on_the_cdrm_meets_the_torque_by_the_wrench_route(cdrm8, rng):
    q, qd = rng.uniform(-0.3, 0.3, 8), rng.uniform(-0.3, 0.3, 8)
    tau = cdrm8.inverse_dynamics(q, qd, np.zeros(8))
    result = cdrm8.allocate(q, tau, qd, method="lp")
    assert result.ok
    produced = cdrm8.cable_torques(q, result.tension, cdrm8.cable_velocities(q, qd))
    np.testing.assert_allclose(produced, tau, atol=1e-8)
    assert result.objective <= cdrm8.allocate(q, tau, qd, method="recursive").tension.sum() + 1e-9


def test_infeasible_lp_is_flagged_with_the_closest_tensions_in_bounds():
    structure = np.array([[1.0, 1.0]])
    result = allocate_lp(structure, np.array([500.0]), 0.0, 100.0)  # at most 200 N in all
    assert result.status == "infeasible"
    np.testing.assert_allclose(result.tension, [100.0, 100.0], atol=1e-9)
