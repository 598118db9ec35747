"""The CDRM's static workspace per universal joint: the margin of each joint's three cables
for what its rows need once the distal joints' tensions are chosen (its recursive
allocation, Wang et al. Algorithm 1), against an independent route — the convex hull of what
the three cables give within their bounds (scipy's Qhull), from the model's structure matrix
and the allocation's tensions — and against the allocation's own verdict."""

from itertools import product

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from cdrm_cosim.family import load_model
from cdrm_cosim.workspaces import analyse_robot
from cdrm_cosim.workspaces.analysis import WrenchSet, evaluate


@pytest.mark.parametrize("span, payload", [(1.2, 0.0), (0.8, 2.0)])
def test_each_joint_s_margin_is_the_distance_to_its_cables_hull_and_decides_the_allocation(span, payload):
    robot = load_model("cdrm8")
    poses = np.random.default_rng(21).uniform(-span, span, (200, robot.n_dof))
    out = evaluate(robot, poses, ("static",), WrenchSet(payload=payload))
    joints = robot.n_dof // 2
    corners = np.array(list(product([robot.t_min, robot.t_max], repeat=3)))  # the three cables' bound box
    step = robot.allocation_step("recursive")
    codes = []
    for p, q in enumerate(poses):
        A, G = robot.structure_matrix(q), robot.gravity_forces(q[None, :], payload)[0]
        tension = np.empty(robot.n_cables)
        codes.append(step(q, np.zeros(robot.n_dof), G, False, tension))
        first_failed = 0
        for k in range(joints, 0, -1):  # tip to base, as the allocation goes
            rows, cables, distal = [2 * k - 2, 2 * k - 1], [3 * k - 3, 3 * k - 2, 3 * k - 1], range(3 * k, robot.n_cables)
            needed = G[rows] - A[np.ix_(rows, list(distal))] @ tension[list(distal)]
            hull = ConvexHull(corners @ A[np.ix_(rows, cables)].T)  # facets n·x + b ≤ 0, |n| = 1
            margin = -np.max(hull.equations[:, :2] @ needed + hull.equations[:, 2])
            assert out[f"part_margin[{k}]"][p] == pytest.approx(margin, abs=1e-9)
            if first_failed == 0 and margin < 0:
                first_failed = k
        assert first_failed == codes[-1]  # the first joint that cannot hold is the allocation's code
    assert len(set(codes)) >= 3  # held, and failing at different joints


def test_workspace_json_counts_each_joint_s_poses():
    from cdrm_cosim.workspaces.poses import PoseGrid

    grid = PoseGrid({"u1_pitch": (-1.2, 1.2, 7), "u2_pitch": (-1.2, 1.2, 7)})
    table, summary = analyse_robot("cdrm8", "static", grid)
    parts = summary["criteria"]["static"]["parts"]
    assert list(parts) == [f"part_margin[{k}]" for k in range(1, 5)]
    for name, entry in parts.items():
        assert entry["poses_passing"] == int((table[name] >= 0).sum()) and summary["units"][name] == "N.m"


def _inside_depth(hull_points: np.ndarray, samples: np.ndarray) -> np.ndarray:
    """How deep each sample lies inside the convex hull of ``hull_points`` (Qhull's facets;
    ≤ 0 outside), in the hull's own dimension."""
    equations = ConvexHull(hull_points).equations
    return -np.max(samples @ equations[:, :-1].T + equations[:, -1], axis=1)


@pytest.mark.parametrize("name, spans", [("caroca", (0.3, 1.2)), ("cdpr_spatial8", (0.3, 1.2)), ("cogiro", (0.3, 1.2)),
                                         ("kntu", (0.1, 3.0))])
def test_a_cable_runs_into_the_platform_exactly_where_its_margin_is_negative(name, spans):
    """The platform margin against points sampled along every span, tested for lying inside
    the convex hull of the attachments (Qhull), pose by pose; the planar KNTU in its plane."""
    robot = load_model(name)
    rng = np.random.default_rng(22)
    move, turn = spans
    home = np.asarray(robot.home_pose, dtype=float)
    scale = np.where([n.startswith(("theta", "phi")) for n in robot.dof_names], turn, move)
    poses = home + rng.uniform(-1.0, 1.0, (400, robot.n_dof)) * scale
    out = evaluate(robot, poses, ("interference",))
    starts, ends = robot.cable_segments(poses)
    fractions = np.linspace(0.002, 1.0, 500)[:, None]
    planar = robot.n_dof == 3
    decided = 0
    for p in range(len(poses)):
        margin = out["platform_margin"][p]
        if abs(margin) < 0.05:  # near tangency the sampling decides nothing
            continue
        dims = slice(0, 2) if planar else slice(0, 3)
        hull = ends[p][:, dims]
        size = np.abs(hull - hull.mean(axis=0)).max()
        deepest = max(_inside_depth(hull, ends[p, i, dims] + fractions * (starts[p, i, dims] - ends[p, i, dims])).max()
                      for i in range(robot.n_cables))
        assert (deepest > 1e-6 * size) == (margin < 0), (p, margin, deepest)
        decided += 1
    runs_in = (out["platform_margin"] < -0.05).sum()
    assert decided > 300 and 10 < runs_in < decided  # both outcomes are checked
    assert (out["interference_free"] <= (out["platform_margin"] >= 0)).all()
