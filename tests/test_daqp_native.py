"""The warm LP's compiled step (``cdrm_cosim/cable/daqp_native.py``: DAQP's C functions called
from a numba kernel) against DAQP's own Python interface, ``daqp.Model``, driven as its
documentation says (settings, ``setup``, then ``update`` and ``solve`` per step; a fresh model
after a failed solve, from the last optimal active set): the same tensions and statuses, bit
for bit, along the LCDR circle with a disturbance that makes stretches of it infeasible."""

import numpy as np
import pytest

import daqp
from cdrm_cosim.cable.warm_lp import INFEASIBLE, OPTIMAL, SOLVER_FAILURE, WarmTensionLP
from cdrm_cosim.families.lcdr.bench_tensions import trajectory


class ModelLP:
    """min Σt s.t. A t = w, t_min ≤ t ≤ t_max through ``daqp.Model``, warm-started; after a
    failed solve the bounded least-squares fit (a fresh model on AᵀA) and, at the next step, a
    new model from the last optimal active set."""

    def __init__(self, t_min, t_max, rows, cables):
        self.t_min, self.t_max, self.n = np.full(cables, t_min), np.full(cables, t_max), cables
        self.structure = np.zeros((rows, self.n))
        self.upper = np.concatenate((self.t_max, np.zeros(rows)))
        self.lower = np.concatenate((self.t_min, np.zeros(rows)))
        self.sense = np.concatenate((np.zeros(self.n, dtype=np.intc), np.full(rows, 5, dtype=np.intc)))
        self.model, self.multipliers = None, None

    def solve_into(self, structure, force, out):
        n = self.n
        self.structure[:] = structure
        self.upper[n:] = force
        self.lower[n:] = force
        if self.model is None:
            self.model = daqp.Model()
            self.model.settings = {"eps_prox": 1.0, "iter_limit": 1000}
            self.model.setup(np.zeros((n, n)), np.ones(n), self.structure, self.upper, self.lower, self.sense.copy())
        else:
            self.model.update(A=self.structure, bupper=self.upper, blower=self.lower)
        x, _, flag, info = self.model.solve()
        if flag == 1:
            out[:] = x
            self.multipliers = info["lam"]
            return OPTIMAL
        if self.multipliers is not None:
            bounds = self.multipliers[:n]
            self.sense[:n] = np.where(bounds < 0.0, 3, np.where(bounds > 0.0, 1, 0))
            self.multipliers = None
        self.model = None
        hessian = self.structure.T @ self.structure
        fit = daqp.Model()
        fit.settings = {"eps_prox": 1e-3 * max(1.0, float(np.trace(hessian)) / n), "iter_limit": 10000}
        fit.setup(hessian, -(self.structure.T @ force), np.zeros((0, n)), self.t_max.copy(), self.t_min.copy())
        out[:] = fit.solve()[0]
        return INFEASIBLE if flag == -1 else SOLVER_FAILURE


@pytest.mark.parametrize("disturbance", [10.0, 150.0])
def test_the_compiled_step_gives_daqp_model_s_numbers_bit_for_bit(disturbance):
    structures, forces, t_min, t_max = trajectory(disturbance)
    structures, forces = structures[::10][:400], forces[::10][:400]
    native, reference = WarmTensionLP(6, 9, t_min, t_max), ModelLP(t_min, t_max, 6, 9)
    ours, theirs = np.empty(9), np.empty(9)
    statuses = []
    for structure, force in zip(structures, forces):
        status = native.solve_into(structure, force, ours)
        assert status == reference.solve_into(structure, force, theirs)
        assert ours.tobytes() == theirs.tobytes()
        statuses.append(status)
    if disturbance > 100.0:  # the case crosses into infeasibility and back, more than once
        assert statuses.count(INFEASIBLE) >= 20 and statuses[-1] == OPTIMAL


def test_another_daqp_release_is_refused_with_the_version_to_install(monkeypatch):
    from cdrm_cosim.cable import daqp_native

    monkeypatch.setattr(daqp_native, "LAYOUT_VERSION", "0.0.1")
    with pytest.raises(RuntimeError, match=r"daqp 0\.11\.0 is installed.*pip install daqp==0\.0\.1"):
        WarmTensionLP(6, 9, 5.0, 200.0)


@pytest.mark.parametrize("robot, poses", [("lcdr", ([-0.2, -0.2, -0.5], [0.2, 0.2, -0.3])),
                                          ("cdpr_planar4", ([-0.1, -0.1, -0.2], [0.1, 0.1, 0.2]))])
def test_the_allocator_block_runs_the_lp_compiled_as_the_robot_s_python_step(robot, poses, rng):
    """The tension allocator with ``method = "lp"``: its compiled steps (the robot's structure
    kernel, the warm LP's kernel) give the robot's Python allocation step's tensions (the model's
    ``structure_matrix`` and a WarmTensionLP of its own), bit for bit, step after step."""
    from cdrm_cosim.cable.allocator import TensionAllocator
    from cdrm_cosim.family import load_model

    model = load_model(robot)
    block = TensionAllocator("allocator", 1_000_000, TensionAllocator.Parameters(robot=robot, method="lp"))
    block.initialize(0.0)
    assert block.compiled_step() is not None
    python_step, expected = model.allocation_step("lp"), np.empty(model.n_cables)
    low, high = (np.array(bound) for bound in poses)
    for _ in range(40):
        q = rng.uniform(low, high)
        wrench = model.structure_matrix(q) @ rng.uniform(*model.tension_bounds())  # feasible by construction
        block.inputs["q"][:], block.inputs["tau"][:] = q, wrench
        block.step(0.0, 1e-3)
        status = python_step(q, np.zeros_like(q), wrench, True, expected)
        assert status == 0 and block.outputs["infeasible"][0] == 0
        assert block.outputs["tension"].tobytes() == expected.tobytes()
