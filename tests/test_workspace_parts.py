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
