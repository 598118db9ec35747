"""The generic CDPR's closed-form allocations against independent solvers written here: the
``polygon`` method (two redundant cables, :mod:`cdrm_cosim.cable.two_redundancy`) against
scipy's HiGHS on the same LP — the same verdict on every problem, the same optimal Σt, every
bound and A·t = w held, the vertex's two cables on their bounds; ``direct`` (no redundant
cable, NIST RoboCrane) against numpy's solve; a point-mass platform's ``null_space`` on its
force rows (stadium_camera4) against piqp's QP on all six rows."""

import numpy as np
import pytest
from scipy.optimize import linprog

from cdrm_cosim.cable.allocation import allocate_qp
from cdrm_cosim.cable.elimination import allocate_determined_into
from cdrm_cosim.cable.two_redundancy import allocate_two_redundancy_into
from cdrm_cosim.family import load_model


def _problems(name: str, count: int, rng, reach: float):
    """(A, w, t_min, t_max) at random poses near home, w the weight plus a wrench in a random
    direction of up to ``reach`` times the weight's largest entry (a mix of feasible and
    infeasible problems)."""
    robot = load_model(name)
    low, high = robot.tension_bounds()
    for _ in range(count):
        q = robot.home_pose + rng.normal(scale=0.05, size=robot.n_dof)
        weight = robot.gravity_force(q)
        direction = rng.normal(size=robot.n_wrench)
        force = weight + rng.uniform(0.0, reach) * np.abs(weight).max() * direction / np.linalg.norm(direction)
        yield robot.structure_matrix(q), force, low, high


@pytest.mark.parametrize("name, reach", [("cogiro", 2.0), ("ipanema_1", 0.3), ("caroca", 0.3), ("cdpr_spatial8", 3.0)])
def test_the_polygon_vertex_is_the_lp_optimum(name, reach):
    rng = np.random.default_rng(20)
    verdicts = {True: 0, False: 0}
    for structure, force, low, high in _problems(name, 400, rng, reach):
        tension = np.empty(structure.shape[1])
        status = allocate_two_redundancy_into(structure, force, low, high, tension)
        reference = linprog(np.ones(structure.shape[1]), A_eq=structure, b_eq=force, bounds=list(zip(low, high)),
                            method="highs")
        assert (status == 0) == (reference.status == 0), (name, reference.message)
        scale = max(1.0, np.abs(force).max())
        assert np.abs(structure @ tension - force).max() < 1e-9 * scale  # the force, feasible or not
        on_bounds = np.sum((tension == low) | (tension == high))
        assert on_bounds >= 2  # a vertex: two cables exactly on a bound
        verdicts[status == 0] += 1
        if status == 0:
            assert np.all(tension >= low) and np.all(tension <= high)
            assert abs(tension.sum() - reference.fun) < 1e-9 * max(1.0, reference.fun)
    assert min(verdicts.values()) > 20, verdicts  # both kinds were tried


def test_an_infeasible_problem_returns_its_least_violating_crossing():
    """A weight no tensions within the bounds hold: status 1, the force still met and the worst
    violation no larger than at any other crossing of two bound lines (computed here by
    brute force over pairs of cables at their bounds)."""
    robot = load_model("cogiro")
    low, high = robot.tension_bounds()
    q = robot.home_pose
    structure, force = robot.structure_matrix(q), 50.0 * robot.gravity_force(q)
    tension = np.empty(8)
    assert allocate_two_redundancy_into(structure, force, low, high, tension) == 1
    assert np.abs(structure @ tension - force).max() < 1e-9 * np.abs(force).max()

    def worst(t):
        return np.max(np.maximum(low - t, t - high))

    best = np.inf
    for i in range(8):
        for j in range(i + 1, 8):
            for bound_i in (low[i], high[i]):
                for bound_j in (low[j], high[j]):
                    free = [k for k in range(8) if k not in (i, j)]
                    rest = np.linalg.solve(structure[:, free], force - structure[:, i] * bound_i - structure[:, j] * bound_j)
                    t = np.empty(8)
                    t[i], t[j], t[free] = bound_i, bound_j, rest
                    best = min(best, worst(t))
    assert worst(tension) <= best * (1 + 1e-9)


def test_a_rank_deficient_structure_matrix_is_infeasible_at_t_min():
    structure = np.zeros((6, 8))
    structure[:, 0] = 1.0
    low, high = np.full(8, 10.0), np.full(8, 100.0)
    tension = np.empty(8)
    assert allocate_two_redundancy_into(structure, np.ones(6), low, high, tension) == 1
    assert np.array_equal(tension, low)


def test_direct_is_the_only_solution_and_feasible_within_the_bounds():
    robot = load_model("nist_robocrane")
    assert robot.allocation_methods[0] == "direct"
    rng = np.random.default_rng(21)
    verdicts = {True: 0, False: 0}
    for q in robot.home_pose + rng.normal(scale=0.05, size=(300, 6)):
        structure = robot.structure_matrix(q)
        force = robot.gravity_force(q) + rng.normal(scale=5.0, size=6)
        result = robot.allocate(q, force)
        expected = np.linalg.solve(structure, force)
        np.testing.assert_allclose(result.tension, expected, rtol=1e-10, atol=1e-10)
        low, high = robot.tension_bounds()
        assert result.ok == bool(np.all((low <= expected) & (expected <= high)))
        verdicts[result.ok] += 1
        tension, below_largest = np.empty(6), np.full(6, expected.max() - 0.01 * (1.0 + abs(expected.max())))  # binds
        assert allocate_determined_into(structure, force, np.full(6, -np.inf), below_largest, tension) == 1
    assert min(verdicts.values()) > 20, verdicts


def test_a_point_mass_allocates_on_its_force_rows():
    """stadium_camera4 (4 cables on one point): its moment rows are zero, so the closed-form
    min Σt² of its 3 force rows is the QP's optimum over all 6 (piqp); a moment asked of it
    makes the step infeasible."""
    robot = load_model("stadium_camera4")
    assert robot.loaded_rows == 3 and robot.allocation_methods[0] == "null_space"
    rng = np.random.default_rng(22)
    low, high = robot.tension_bounds()
    for q in robot.home_pose + rng.normal(scale=1.0, size=(100, 3)):
        force = robot.gravity_force(q)
        force[:3] += rng.normal(scale=20.0, size=3)
        ours = robot.allocate(q, force)
        reference = allocate_qp(robot.structure_matrix(q), force, low, high)
        assert ours.ok == reference.ok
        if ours.ok:
            np.testing.assert_allclose(ours.tension, reference.tension, rtol=1e-7, atol=1e-6)
    q = robot.home_pose
    force = robot.gravity_force(q)
    assert robot.allocate(q, force).ok
    force[4] = 1.0
    assert not robot.allocate(q, force).ok
