"""Per-cable tension bounds of the generic CDPR family (``[[cables]] t_min / t_max``,
``docs/families/cdpr.md``): robot files where one or two cables have bounds of their own.
Every check is against a computation of this file's own — scipy's ``linprog`` / ``minimize``
on the same structure matrix with each cable's bounds, the convex hull of the available
wrench set's corners, the winch FMU's tensions at its start — so a use of one pair of bounds
for every cable (the first cable's, or ``[tension]``'s) anywhere fails here."""

from __future__ import annotations

from itertools import product
from pathlib import Path

import numpy as np
import pytest
from fmu_slave import Slave
from margins import hull_margin, lp_margin
from scipy.linalg import null_space
from scipy.optimize import linprog, minimize

from cdrm_cosim import cli
from cdrm_cosim.cable.allocation import allocate_lp, allocate_one_redundancy, allocate_qp
from cdrm_cosim.cable.allocator import TensionAllocator
from cdrm_cosim.cable.motor_loop import MotorLoop
from cdrm_cosim.cable.warm_lp import OPTIMAL, WarmTensionLP
from cdrm_cosim.family import load_model
from cdrm_cosim.workspaces import kernels
from cdrm_cosim.workspaces.analysis import WrenchSet, capacity_margins, evaluate
from plant_models.export import export_fmus

#: the shipped robots the variants are written from
ROBOTS = "plant_models/families/cdpr/robots"
#: planar4 (4 cables, 3 DOF, horizontal): cable 3 (index 2) has [12, 60] N, the others [tension]'s [5, 200]
PLANAR_BOUNDS = ([5.0, 5.0, 12.0, 5.0], [200.0, 200.0, 60.0, 200.0])
#: spatial8: cable 2 t_max 120 N, cable 7 t_min 40 N (the others [tension]'s [20, 2000])
SPATIAL_LOW = np.array([20.0, 20, 20, 20, 20, 20, 40, 20])
SPATIAL_HIGH = np.array([2000.0, 120, 2000, 2000, 2000, 2000, 2000, 2000])


def _shipped(name: str) -> str:
    return (Path(__file__).resolve().parents[1] / ROBOTS / f"{name}.toml").read_text()


def _with_cable_keys(text: str, name: str, keys: dict[int, str]) -> str:
    """The robot file ``text`` renamed ``name``, with ``keys[i]`` (TOML lines) added to its i-th ``[[cables]]``."""
    parts = text.replace('name = "', f'name = "{name}"  # was "', 1).split("[[cables]]")
    for i, extra in keys.items():
        parts[i + 1] = "\n" + extra + parts[i + 1]
    return "[[cables]]".join(parts)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    out = tmp_path_factory.mktemp("per_cable")
    planar = out / "pcb_planar4.toml"
    planar.write_text(_with_cable_keys(_shipped("cdpr_planar4"), "pcb_planar4", {2: "t_min = 12.0\nt_max = 60.0"}))
    spatial = out / "pcb_spatial8.toml"
    spatial.write_text(_with_cable_keys(_shipped("cdpr_spatial8"), "pcb_spatial8",
                                        {1: "t_max = 120.0", 6: "t_min = 40.0"}))
    return {"planar": planar, "spatial": spatial, "dir": out}


@pytest.fixture(scope="module")
def planar(files):
    return load_model(str(files["planar"]))


@pytest.fixture(scope="module")
def spatial(files):
    return load_model(str(files["spatial"]))


def test_the_robot_holds_each_cables_bounds(planar, spatial):
    for robot, (low, high) in ((planar, PLANAR_BOUNDS), (spatial, (SPATIAL_LOW, SPATIAL_HIGH))):
        got_low, got_high = robot.tension_bounds()
        np.testing.assert_array_equal(got_low, low)
        np.testing.assert_array_equal(got_high, high)
    uniform = load_model("cdpr_planar4")  # no per-cable keys: one number, as every other family
    assert uniform.t_min == 5.0 and uniform.t_max == 200.0


# --- allocation --------------------------------------------------------------------------------
def _scipy_lp(A, w, low, high):
    result = linprog(np.ones(A.shape[1]), A_eq=A, b_eq=w, bounds=list(zip(low, high)), method="highs")
    return result.x if result.status == 0 else None


def _brute_qp(A, w, low, high):
    """min Σt² s.t. A t = w, low ≤ t ≤ high by trying every active set: each cable at its lower
    bound, its upper one or free, the free ones the minimum-norm solution of the rest of the
    force; the least objective of the candidates within the bounds (the optimum is one of them,
    every other is feasible, so no better). None when none fits."""
    best, best_t = np.inf, None
    n = A.shape[1]
    for states in product((0, 1, 2), repeat=n):
        t = np.where(np.array(states) == 0, low, high).astype(float)
        free = [i for i in range(n) if states[i] == 2]
        rest = w - A[:, [i for i in range(n) if states[i] != 2]] @ t[[i for i in range(n) if states[i] != 2]]
        if free:
            t[free] = np.linalg.lstsq(A[:, free], rest, rcond=None)[0]
        if np.abs(A @ t - w).max() > 1e-8 * max(1.0, np.abs(w).max()):
            continue
        if np.all(t >= low - 1e-9) and np.all(t <= high + 1e-9) and t @ t < best:
            best, best_t = t @ t, t
    return best_t


def _planar_demands(rng, count):
    """Forces on planar4 at home and nearby poses: pulls towards every side, so that cable 3
    wants to be below 12 N in some and above 60 N in others."""
    return [(np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.2, 0.2)]),
             np.concatenate((rng.uniform(-60.0, 60.0, 2), rng.uniform(-1.0, 1.0, 1)))) for _ in range(count)]


def test_planar_allocations_respect_each_cables_bounds_and_match_scipy(planar):
    """The closed form, the QP and the LP on the one-redundancy planar robot against scipy with
    cable 3's [12, 60]; cable 3 sits on its own bound where the others are outside it."""
    low, high = np.array(PLANAR_BOUNDS[0]), np.array(PLANAR_BOUNDS[1])
    rng = np.random.default_rng(3)
    checked, own_bound_active = 0, 0
    for q, w in _planar_demands(rng, 60):
        A = planar.structure_matrix(q)
        lp = _scipy_lp(A, w, low, high)
        if lp is None:
            for method in ("null_space", "qp", "lp"):
                assert not planar.allocate(q, w, method=method).ok
            continue
        qp = _brute_qp(A, w, low, high)
        for method, expected, tol in (("null_space", qp, 1e-9), ("qp", qp, 1e-7), ("lp", lp, 1e-7)):
            result = planar.allocate(q, w, method=method)
            assert result.ok, method
            t = result.tension
            assert np.all(t >= low - 1e-9) and np.all(t <= high + 1e-9), (method, t)
            np.testing.assert_allclose(A @ t, w, atol=1e-8)
            np.testing.assert_allclose(t, expected, atol=tol * max(1.0, np.abs(expected).max()), err_msg=method)
        if min(abs(qp[2] - 12.0), abs(qp[2] - 60.0)) < 1e-6 and (qp[[0, 1, 3]].min() < 11.0 or qp[[0, 1, 3]].max() > 61.0):
            own_bound_active += 1
        checked += 1
    assert checked >= 30 and own_bound_active >= 5, (checked, own_bound_active)


def test_spatial_lp_and_qp_match_scipy_with_per_cable_bounds(spatial):
    rng = np.random.default_rng(5)
    home, checked, active = spatial.home_pose, 0, 0
    for _ in range(8):
        q = home + np.concatenate((rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.05, 0.05, 3)))
        A = spatial.structure_matrix(q)
        w = spatial.gravity_forces(q[None])[0] + np.concatenate((rng.uniform(-60, 60, 3), rng.uniform(-3, 3, 3)))
        lp = _scipy_lp(A, w, SPATIAL_LOW, SPATIAL_HIGH)
        if lp is None:
            continue
        got = allocate_lp(A, w, SPATIAL_LOW, SPATIAL_HIGH)
        assert got.ok
        np.testing.assert_allclose(got.tension.sum(), lp.sum(), rtol=1e-9)  # the LP optimum (a vertex may tie)
        assert np.all(got.tension >= SPATIAL_LOW - 1e-7) and np.all(got.tension <= SPATIAL_HIGH + 1e-7)
        np.testing.assert_allclose(spatial.allocate(q, w, method="lp").tension, got.tension, atol=1e-9)
        if checked < 2:  # the QP too (3⁸ active sets to try: a few)
            qp = _brute_qp(A, w, SPATIAL_LOW, SPATIAL_HIGH)
            np.testing.assert_allclose(allocate_qp(A, w, SPATIAL_LOW, SPATIAL_HIGH).tension, qp, atol=1e-6)
        active += abs(lp[6] - 40.0) < 1e-6 or abs(lp[1] - 120.0) < 1e-6
        checked += 1
    assert checked >= 5 and active >= 3, (checked, active)


def test_warm_lp_keeps_each_bound_feasible_and_infeasible():
    """The warm-started DAQP LP along a stream of random problems with random per-cable
    bounds: the optimum of linprog when feasible, the bounded least-squares fit within each
    cable's own bounds when not."""
    rng = np.random.default_rng(4)
    low, high = rng.uniform(0.0, 30.0, 9), rng.uniform(80.0, 400.0, 9)
    solver, tension = WarmTensionLP(6, 9, low, high), np.empty(9)
    base = rng.normal(size=(6, 9))
    feasible = infeasible = 0
    for k in range(40):
        A = base + 0.05 * rng.normal(size=(6, 9))
        w = A @ rng.uniform(low, high) * (1.0 if k % 4 else 3.0)
        status = solver.solve_into(A, w, tension)
        assert np.all(tension >= low - 1e-9) and np.all(tension <= high + 1e-9)
        reference = _scipy_lp(A, w, low, high)
        if reference is None:
            assert status != OPTIMAL
            fit = minimize(lambda t: np.sum((A @ t - w) ** 2), np.clip(tension, low, high), method="L-BFGS-B",
                           bounds=list(zip(low, high)), options={"ftol": 1e-15, "gtol": 1e-12}).fun
            assert np.sum((A @ tension - w) ** 2) <= fit * (1 + 1e-6) + 1e-9
            infeasible += 1
        else:
            assert status == OPTIMAL
            np.testing.assert_allclose(tension.sum(), reference.sum(), rtol=1e-9)
            feasible += 1
    assert feasible >= 10 and infeasible >= 3, (feasible, infeasible)


def test_closed_form_infeasible_step_minimises_the_worst_own_bound_violation(planar):
    """No α fits: the closed form's α gives the least worst violation of each cable's own
    bounds along the null line (a fine scan of α here)."""
    low, high = np.array(PLANAR_BOUNDS[0]), np.array(PLANAR_BOUNDS[1])
    q = np.zeros(3)
    A = planar.structure_matrix(q)
    null = null_space(A)[:, 0]
    for w in (np.array([100.0, -100.0, 0.0]), np.array([60.0, -90.0, 0.3]), np.array([40.0, -40.0, 0.0])):
        result = allocate_one_redundancy(A, w, low, high)
        assert not result.ok
        base = np.linalg.lstsq(A, w, rcond=None)[0]
        alphas = np.linspace(-600, 600, 240001)
        line = base[None, :] + alphas[:, None] * null[None, :]
        best = np.max(np.maximum(low - line, line - high), axis=1).min()
        worst = np.max(np.maximum(low - result.tension, result.tension - high))
        assert worst <= best + 1e-2
        np.testing.assert_allclose(A @ result.tension, w, atol=1e-8)


def test_allocator_block_clips_each_cable_to_its_own_bounds(files, planar):
    block = TensionAllocator("alloc", 1_000_000, TensionAllocator.Parameters(robot=str(files["planar"])))
    block.initialize(0.0)
    np.testing.assert_array_equal(block.outputs["tension"], PLANAR_BOUNDS[0])  # the start: each cable's t_min
    low, high = np.array(PLANAR_BOUNDS[0]), np.array(PLANAR_BOUNDS[1])
    q = np.zeros(3)
    A = planar.structure_matrix(q)
    flagged = []
    for w in (np.array([0.0, 150.0, 0.0]), np.array([40.0, -40.0, 0.0]), np.array([10.0, -5.0, 0.1]),
              np.array([100.0, -100.0, 0.0])):
        block.inputs["q"][:], block.inputs["qd"][:], block.inputs["tau"][:] = q, 0.0, w
        block.step(0.0, 1e-3)
        tension = block.outputs["tension"].copy()
        assert np.all(tension >= low - 1e-12) and np.all(tension <= high + 1e-12), tension
        raw = allocate_one_redundancy(A, w, low, high)
        if raw.ok:
            assert block.outputs["infeasible"][0] == 0
            np.testing.assert_allclose(tension, raw.tension, atol=1e-12)
        else:
            assert block.outputs["infeasible"][0] == 1
            np.testing.assert_allclose(tension, np.clip(raw.tension, low, high), atol=1e-12)
            violation = np.maximum(low - raw.tension, raw.tension - high)
            assert block.outputs["failed_cable"][0] == int(np.argmax(violation)) + 1
            flagged.append(w)
    # (40, −40) N needs 61.1 N of cable 3: infeasible by its own t_max = 60 N alone
    assert len(flagged) == 2 and flagged[0][0] == 40.0
    assert allocate_one_redundancy(A, flagged[0], 5.0, 200.0).ok


# --- workspace ---------------------------------------------------------------------------------
def test_planar_capacity_margin_is_the_hull_margin_of_each_cables_range(planar):
    rng = np.random.default_rng(8)
    poses = np.column_stack((rng.uniform(-0.25, 0.25, 12), rng.uniform(-0.25, 0.25, 12), rng.uniform(-0.3, 0.3, 12)))
    columns = evaluate(planar, poses, ("wrench-feasible", "static"), WrenchSet(force=3.0, moment=0.1))
    A_all, G_all = planar.structure_matrices(poses), planar.gravity_forces(poses)
    half = WrenchSet(force=3.0, moment=0.1).half_widths(planar)
    other, _ = capacity_margins(planar, A_all, G_all, half, kernel=kernels.hyperplane_margins)
    for k in range(len(poses)):
        expected = hull_margin(A_all[k], G_all[k], half, *PLANAR_BOUNDS)
        assert columns["capacity_margin"][k] == pytest.approx(expected, abs=1e-8)
        assert other[k] == pytest.approx(expected, abs=1e-8)
        assert columns["static_margin"][k] == pytest.approx(hull_margin(A_all[k], G_all[k], 0 * half, *PLANAR_BOUNDS),
                                                           abs=1e-8)
    # with the uniform [5, 200] the margins differ: cable 3's range is what is measured
    uniform = [hull_margin(A_all[k], G_all[k], half, [5.0] * 4, [200.0] * 4) for k in range(len(poses))]
    assert np.abs(np.array(uniform) - columns["capacity_margin"]).min() > 1.0


def test_spatial_capacity_margin_is_the_lp_margin_of_each_cables_range(spatial):
    rng = np.random.default_rng(9)
    poses = spatial.home_pose + np.column_stack((rng.uniform(-0.2, 0.2, (3, 3)), rng.uniform(-0.05, 0.05, (3, 3))))
    wrench_set = WrenchSet(force=20.0, moment=2.0)
    columns = evaluate(spatial, poses, ("wrench-feasible",), wrench_set)
    A_all, G_all = spatial.structure_matrices(poses), spatial.gravity_forces(poses)
    half = wrench_set.half_widths(spatial)
    for k in range(len(poses)):
        expected = lp_margin(A_all[k], G_all[k], half, SPATIAL_LOW, SPATIAL_HIGH)
        assert columns["capacity_margin"][k] == pytest.approx(expected, rel=1e-7, abs=1e-6)


# --- the plant and the motor loop ----------------------------------------------------------------
def test_winch_plant_starts_each_cable_at_its_own_t_min_and_the_motor_loop_agrees(files, planar, tmp_path_factory):
    path = files["planar"]
    fmu = export_fmus(path, "winch", tmp_path_factory.mktemp("pcb_fmus"))["winch"]["plant"]
    k_t = planar.drive.cable_per_motor_angle
    slave = Slave(fmu)
    np.testing.assert_allclose(slave.get("cable_tension", 4), PLANAR_BOUNDS[0], rtol=1e-12)
    np.testing.assert_array_equal(slave.get("t_min", 4), PLANAR_BOUNDS[0])
    # 0.1 ms with every drive holding its cable's t_min: the unbalanced pretension (7 N net)
    # has barely moved the 1.5 kg platform, each cable is still near its own t_min
    slave.set({f"motor_torque[{i + 1}]": k_t * t for i, t in enumerate(PLANAR_BOUNDS[0])})
    slave.step(1, 1e-4)
    np.testing.assert_allclose(slave.get("cable_tension", 4), PLANAR_BOUNDS[0], rtol=0.05)
    # the motor loop's free lengths are the plant's: the pretension at q0 needs no motor angle
    loop = MotorLoop("motors", 1_000_000, MotorLoop.Parameters(robot=str(path), q0=tuple(planar.home_pose)))
    np.testing.assert_allclose(loop.desired_motor_angle(np.array(PLANAR_BOUNDS[0]), planar.home_pose), 0.0,
                               atol=1e-12)
    assert np.abs(loop.desired_motor_angle(np.full(4, 5.0), planar.home_pose)[2]) > 1e-6


# --- load-time checks ----------------------------------------------------------------------------
def test_the_static_check_at_load_uses_each_cables_bounds(files, tmp_path):
    """spatial8 holds its weight at home only with cable 2 at ≥ 80.2 N: its own t_max = 70 N is
    refused although [tension]'s 2000 N would do; cable 6's t_max = 60 N (it can sit at 20 N) is not."""
    text = _shipped("cdpr_spatial8")
    bad = tmp_path / "tight.toml"
    bad.write_text(_with_cable_keys(text, "tight", {1: "t_max = 70.0"}))
    with pytest.raises(Exception) as err:
        load_model(str(bad))
    assert "platform.mass, tension.t_max" in str(err.value) and "cannot hold the weight" in str(err.value)
    good = tmp_path / "fine.toml"
    good.write_text(_with_cable_keys(text, "fine", {5: "t_max = 60.0"}))
    assert load_model(str(good)).tension_bounds()[1][5] == 60.0


@pytest.mark.parametrize("keys, message", [
    ("t_min = nan", "cables[1].t_min: must be finite"),
    ("t_max = inf", "cables[1].t_max: must be finite"),
    ("t_min = -1.0", "cables[1].t_min: must be >= 0"),
    ("t_min = 70.0\nt_max = 60.0", "cables[1].t_min: t_min = 70 N exceeds t_max = 60 N"),
    ("t_max = 3.0", "cables[1].t_max: t_min = 5 N exceeds t_max = 3 N (t_min from [tension])"),
    ("t_min = 300.0", "cables[1].t_min: t_min = 300 N exceeds t_max = 200 N (t_max from [tension])"),
])
def test_bad_bounds_are_one_line_errors_with_exit_2(tmp_path, capsys, keys, message):
    path = tmp_path / "bad.toml"
    path.write_text(_with_cable_keys(_shipped("cdpr_planar4"), "bad", {1: keys}))
    assert cli.main(["draw", str(path), "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{path}: {message}" in err, err
