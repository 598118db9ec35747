"""The workspace analysis (docs/workspace.md) against independent checks written here:
scipy's linprog (HiGHS) decides every verdict on its own LP, the capacity margin is recomputed
from facet normals found by an SVD and supports found by linprog (and, for the planar
robots, from scipy's convex hull of the available wrench set), at random poses of a robot of
every family; then the claims of the docs and experiments (the KNTU's closure range, the
LCDR circle under its 10 N disturbance, the CDRM's reference path with and without its
0.5 kg payload) and the command's bad input."""

from __future__ import annotations

import json
from itertools import combinations, product

import numpy as np
import pytest
from margins import hull_margin, lp_margin
from scipy.optimize import linprog

from cdrm_cosim.family import load_model
from cdrm_cosim.workspaces.analysis import WrenchSet, evaluate

#: robot, the sampling box of its coordinates (robot units), the wrench set's force half-width (N)
ROBOTS = {
    "kntu": ([-0.3, -0.3, -0.5], [0.3, 0.3, 0.5], 10.0),
    "lcdr": ([-0.3, -0.3, -0.7], [0.3, 0.3, -0.1], 10.0),
    "cdrm8": ([-1.0] * 8, [1.0] * 8, 0.0),
    "cdpr_spatial8": ([-1.5, -1.5, 0.3, -0.4, -0.4, -0.4], [1.5, 1.5, 2.7, 0.4, 0.4, 0.4], 20.0),
}
#: verdicts compared per robot in the default run (thousands in all) and in the slow one
DEFAULT_POSES, SLOW_POSES = 500, 10_000
TOL = 1e-9


def random_poses(name: str, count: int, seed: int = 21) -> np.ndarray:
    low, high, _force = ROBOTS[name]
    return np.random.default_rng(seed).uniform(low, high, (count, len(low)))


def lp_closure(A: np.ndarray) -> bool:
    """Closure by an LP: full row rank and max s with A t = 0, s ≤ t ≤ 1 positive."""
    m, n = A.shape
    if np.linalg.matrix_rank(A) < m:
        return False
    res = linprog(np.r_[np.zeros(n), -1.0], A_ub=np.hstack((-np.eye(n), np.ones((n, 1)))), b_ub=np.zeros(n),
                  A_eq=np.hstack((A, np.zeros((m, 1)))), b_eq=np.zeros(m), bounds=[(0, 1)] * n + [(None, 1)],
                  method="highs")
    return res.status == 0 and -res.fun > 0


def lp_feasible(A: np.ndarray, w: np.ndarray, t_min: float, t_max: float) -> bool:
    res = linprog(np.zeros(A.shape[1]), A_eq=A, b_eq=w, bounds=(t_min, t_max), method="highs")
    assert res.status in (0, 2), res.message
    return res.status == 0


def box_vertices(centre: np.ndarray, half: np.ndarray) -> np.ndarray:
    live = np.flatnonzero(half)
    out = []
    for signs in product((-1.0, 1.0), repeat=len(live)):
        w = centre.copy()
        w[live] += np.array(signs) * half[live]
        out.append(w)
    return np.array(out)


def check_verdicts(name: str, count: int) -> dict:
    robot = load_model(name)
    poses = random_poses(name, count)
    force = ROBOTS[name][2]
    columns = evaluate(robot, poses, ("wrench-closure", "static"), WrenchSet())
    A_all = robot.structure_matrices(poses)
    G_all = robot.gravity_forces(poses)
    disagree = {"closure": 0, "static": 0}
    for k in range(count):
        A, G = A_all[k], G_all[k]
        if abs(columns["closure_margin"][k]) > TOL and lp_closure(A) != columns["wrench_closure"][k]:
            disagree["closure"] += 1
        if abs(columns["static_margin"][k]) > TOL and lp_feasible(A, G, robot.t_min, robot.t_max) != columns["static"][k]:
            disagree["static"] += 1
    feasible = evaluate(robot, poses[:count // 10], ("wrench-feasible",), WrenchSet(force, 0.0))
    half = WrenchSet(force, 0.0).half_widths(robot)
    disagree["wrench-feasible"] = 0
    for k in range(count // 10):
        if abs(feasible["capacity_margin"][k]) > TOL:
            lp = all(lp_feasible(A_all[k], w, robot.t_min, robot.t_max) for w in box_vertices(G_all[k], half))
            disagree["wrench-feasible"] += lp != feasible["wrench_feasible"][k]
    shares = {"closure": columns["wrench_closure"].mean(), "static": columns["static"].mean(),
              "wrench-feasible": feasible["wrench_feasible"].mean()}
    print(f"{name}: {count} poses, disagreements {disagree}, shares passing {shares}")
    return {"disagree": disagree, "shares": shares}


@pytest.mark.parametrize("name", list(ROBOTS))
def test_verdicts_agree_with_linprog(name):
    found = check_verdicts(name, DEFAULT_POSES)
    assert found["disagree"] == {"closure": 0, "static": 0, "wrench-feasible": 0}
    assert all(0.0 < share for share in found["shares"].values())  # the boxes meet the workspaces


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ROBOTS))
def test_verdicts_agree_with_linprog_10000(name):
    assert check_verdicts(name, SLOW_POSES)["disagree"] == {"closure": 0, "static": 0, "wrench-feasible": 0}


@pytest.mark.parametrize("name, count", [("kntu", 40), ("lcdr", 2), ("cdpr_spatial8", 3),
                                         pytest.param("cdrm8", 2, marks=pytest.mark.slow)])
def test_capacity_margin_equals_the_lp_margin(name, count):
    robot = load_model(name)
    poses = random_poses(name, count, seed=5)
    wrench_set = WrenchSet(ROBOTS[name][2], 0.5)
    margin = evaluate(robot, poses, ("wrench-feasible",), wrench_set)["capacity_margin"]
    A, G, half = robot.structure_matrices(poses), robot.gravity_forces(poses), wrench_set.half_widths(robot)
    expected = np.array([lp_margin(A[k], G[k], half, robot.t_min, robot.t_max) for k in range(count)])
    np.testing.assert_allclose(margin, expected, rtol=0, atol=1e-8)


@pytest.mark.parametrize("name", ["kntu", "cdpr_planar4"])
def test_capacity_margin_inside_is_the_distance_to_the_hull(name):
    """Inside the available wrench set the margin is the distance of the wrench box to its
    boundary, as the convex hull of its vertices gives it."""
    robot = load_model(name)
    poses = np.random.default_rng(3).uniform([-0.3, -0.3, -0.3], [0.3, 0.3, 0.3], (300, 3))
    wrench_set = WrenchSet(5.0, 0.2)
    margin = evaluate(robot, poses, ("wrench-feasible",), wrench_set)["capacity_margin"]
    A, G, half = robot.structure_matrices(poses), robot.gravity_forces(poses), wrench_set.half_widths(robot)
    inside = np.flatnonzero(margin > 0)
    assert len(inside) > 100
    expected = [hull_margin(A[k], G[k], half, robot.t_min, robot.t_max) for k in inside]
    np.testing.assert_allclose(margin[inside], expected, rtol=0, atol=1e-8)


def test_vectorised_structure_and_gravity_equal_the_per_pose_model():
    for name in ROBOTS:
        robot = load_model(name)
        poses = random_poses(name, 50)
        zeros = np.zeros(robot.n_dof)
        np.testing.assert_allclose(robot.structure_matrices(poses), [robot.structure_matrix(q) for q in poses],
                                   rtol=0, atol=1e-13)
        np.testing.assert_allclose(robot.gravity_forces(poses, 0.3),
                                   [robot.inverse_dynamics(q, zeros, zeros, 0.3) for q in poses], rtol=0, atol=1e-12)


def test_interference_distance_by_sampling_the_segments():
    """The least cable-cable distance against a dense sampling of every pair of spans."""
    robot = load_model("lcdr")
    poses = random_poses("lcdr", 5)
    distance = evaluate(robot, poses, ("interference",))["cable_distance"]
    starts, ends = robot.cable_segments(poses)
    s = np.linspace(0.0, 1.0, 201)
    for k in range(len(poses)):
        points = starts[k][:, None, :] + (ends[k] - starts[k])[:, None, :] * s[None, :, None]
        best = min(np.min(np.linalg.norm(points[i][:, None] - points[j][None], axis=2))
                   for i, j in combinations(range(robot.n_cables), 2))
        assert distance[k] <= best + 1e-12 and best - distance[k] < 4e-3


def test_kntu_closure_over_the_documented_range_and_the_share_lost_in_a_larger_box():
    """docs/families/kntu.md: the crossed layout keeps force closure over ±25° at the centre
    and up to x_G = 0.2 m (the internal-force solution needs it), so over the experiments'
    ±20° rotation and 0.2 m motion."""
    robot = load_model("kntu")
    poses = np.array(list(product(np.linspace(-0.2, 0.2, 41), [0.0], np.radians(np.linspace(-25, 25, 51)))))
    closure = evaluate(robot, poses, ("wrench-closure",))
    assert closure["wrench_closure"].all() and closure["closure_margin"].min() > 1e-3
    larger = np.array(list(product(np.linspace(-0.45, 0.45, 46), np.linspace(-0.45, 0.45, 46),
                                   np.radians(np.linspace(-45, 45, 19)))))
    lost = 1.0 - evaluate(robot, larger, ("wrench-closure",))["wrench_closure"].mean()
    print(f"kntu: share of the box |x|, |y| <= 0.45 m, |phi| <= 45 deg losing closure: {lost:.3f}")
    assert 0.0 < lost < 1.0


def test_lcdr_circle_is_wrench_feasible_under_its_disturbance():
    """experiments/lcdr_circle.toml: the circle of 0.1 m about (0, 0, −0.4) m under ±10 N per axis."""
    robot = load_model("lcdr")
    beta = np.linspace(0.0, 2 * np.pi, 721)
    circle = np.column_stack((0.1 * np.cos(beta), 0.1 * np.sin(beta), np.full_like(beta, -0.4)))
    result = evaluate(robot, circle, ("wrench-feasible",), WrenchSet(10.0))
    assert result["wrench_feasible"].all() and result["capacity_margin"].min() > 0.0


@pytest.mark.parametrize("payload", [0.0, 0.5])
def test_cdrm_reference_path_is_held_and_a_pose_beyond_is_not(payload):
    """experiments/cdrm8_adaptive_vs_pid.toml's reference (the robot file's [reference_motion]):
    every pose's gravity (with the 0.5 kg tip payload or none) is held within the bounds, by
    the recursive allocation too; three times its end pose is not."""
    robot = load_model("cdrm8")
    trajectory = robot.reference_trajectory()
    path = np.array([trajectory.evaluate(t)[0] for t in np.linspace(0.0, trajectory.duration, 201)])
    held = evaluate(robot, path, ("static",), WrenchSet(payload=payload))
    assert held["static"].all() and (held["allocation_code"] == 0).all() and held["static_margin"].min() > 0.1
    beyond = evaluate(robot, 3.0 * path[-1:], ("static",), WrenchSet(payload=payload))
    assert not beyond["static"][0] and beyond["allocation_code"][0] != 0


@pytest.mark.parametrize("arguments, message", [
    (["--range", "x_G=0.3:-0.3:11"], "empty box"),
    (["--range", "x_G=-0.3:0.3:0"], "resolution"),
    (["--range", "x_G=-0.3:0.3:1000", "--range", "y_G=-0.3:0.3:1000", "--orientation",
      "phi_G=" + ",".join(["0.1"] * 100)], "memory"),
    (["--range", "x_G=-0.3:0.3:11", "--criterion", "reach"], "unknown"),
    (["--range", "z=-0.3:0.3:11"], "no coordinate"),
])
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, arguments, message):
    from cdrm_cosim.cli import main

    assert main(["workspace", "kntu", "--out", str(tmp_path / "ws"), *arguments]) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1 and message in error, error
    assert not (tmp_path / "ws").exists()


def test_command_writes_table_summary_figures_and_path(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    beta = np.linspace(0.0, 2 * np.pi, 50)
    rows = ["time,smc.position[1],smc.position[2],smc.position[3]"] + [
        f"{t:.17g},{0.1 * np.cos(b):.17g},{0.1 * np.sin(b):.17g},-0.4" for t, b in zip(np.linspace(0, 5, 50), beta)]
    (run / "results.csv").write_text("\n".join(rows) + "\n")
    from cdrm_cosim.cli import main

    assert main(["workspace", "lcdr", "--range", "x=-0.2:0.2:9", "--range", "y=-0.2:0.2:9", "--at", "z=-0.4",
                 "--force", "10", "--path", str(run), "--threshold", "5", "--out", str(tmp_path / "ws")]) == 0
    out = tmp_path / "ws"
    info = json.loads((out / "workspace.json").read_text())
    assert set(info["criteria"]) == {"wrench-closure", "wrench-feasible", "static", "interference"}
    assert info["units"]["capacity_margin"] == "N,N,N,N.m,N.m,N.m" and info["files"]["robots"][0]["sha256"]
    assert 0 < info["criteria"]["wrench-feasible"]["fraction_of_box"] <= 1
    assert info["path"]["signal"] == "smc.position" and info["path"]["capacity_margin"]["min"] > 0
    assert (out / "path.csv").is_file() and (out / "workspace_wrench-feasible.png").stat().st_size > 10_000


def test_a_robot_with_fewer_cables_than_wrench_rows_has_no_capacity_margin(tmp_path, capsys):
    from cdrm_cosim.cli import main

    assert main(["workspace", "stadium_camera4", "--range", "x=-1:1:5", "--out", str(tmp_path / "ws")]) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1 and "no capacity margin" in error
