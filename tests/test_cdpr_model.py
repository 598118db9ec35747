"""The generic CDPR family (``[robot] model = "cdpr"``), controller side and robot files:
bad robot files are one-line errors; the Jacobian against finite differences of the cable
lengths for every shipped generic robot (rotations and pulleys included); the Newton-Euler
inverse dynamics against point masses moved by finite differences (d'Alembert / Kane, with
no T(θ) and no Newton-Euler formula of the model); the KNTU and LCDR written as generic
files against their own families' models."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cdrm_cosim import cli
from cdrm_cosim.family import load_model
from plant_models.datafiles import ConfigError
from plant_models.families.cdpr import FAMILY
from plant_models.families.cdpr.parameters import rotation_matrix
from plant_models.robot_files import load_robot_file

GENERIC = FAMILY.robot_names()
RNG_SEED = 20
KNTU_TEXT = (FAMILY.robots_dir / "kntu_generic.toml").read_text()
LCDR_TEXT = (FAMILY.robots_dir / "lcdr_generic.toml").read_text()


def test_the_shipped_generic_robots():
    assert {"kntu_generic", "lcdr_generic", "cdpr_spatial8", "cdpr_planar4"} <= set(GENERIC)
    motions = {load_robot_file(name).params.platform.motion for name in GENERIC}
    assert motions == {"planar", "spatial", "translational"}
    assert any(load_robot_file(name).params.pulley_radii().any() for name in GENERIC)


# --------------------------------------------------------------------------- bad files

def _edited(tmp_path: Path, text: str, old: str, new: str) -> Path:
    assert old in text, old
    path = tmp_path / "robot.toml"
    path.write_text(text.replace(old, new, 1))
    return path


SPATIAL_TEXT = (FAMILY.robots_dir / "cdpr_spatial8.toml").read_text()
CASES = {
    "coincident exits": (KNTU_TEXT, "exit = [1.12, 1.05]", "exit = [-1.12, 1.05]", "cables[1].exit",
                         "coincides with the exit of cables[0]"),
    "too few cables": (KNTU_TEXT, ("[[cables]]                   # A_4, bottom right\nexit = [1.12, -1.05]\n"
                                   "attachment = [0.1060660171779821, -0.10606601717798216]\n"), "", "cables",
                       "needs at least 4 cables, got 3"),
    "inertia not positive definite": (SPATIAL_TEXT, "inertia = [0.08, 0.09, 0.07, 0.004, -0.002, 0.003]",
                                      "inertia = [0.08, 0.09, 0.07, 0.1, -0.002, 0.003]", "platform.inertia",
                                      "not positive definite"),
    "negative moment": (KNTU_TEXT, "inertia = [0.1]", "inertia = [-0.1]", "platform.inertia", "not positive definite"),
    "nan": (KNTU_TEXT, "mass = 5.0", "mass = nan", "platform.mass", "must be finite"),
    "inf in a point": (KNTU_TEXT, "exit = [1.12, 1.05]", "exit = [inf, 1.05]", "cables[1].exit[0]", "must be finite"),
    "pair that is no parallelogram": (LCDR_TEXT, "exit = [0.040000000000000036, 0.6, 0.0]", "exit = [0.05, 0.6, 0.0]",
                                      "cables[1].drive", "no parallel pair"),
    "drive of a pair on a pulley": (LCDR_TEXT, "attachment = [0.04000000000000001, 0.1, 0.0]\ndrive = 1",
                                    ("attachment = [0.04000000000000001, 0.1, 0.0]\ndrive = 1\n"
                                     "pulley = { axis = [0.0, 0.0, -1.0], radius = 0.01 }"), "cables[1].pulley",
                                    "must leave from an eyelet"),
    "drives half declared": (LCDR_TEXT, "drive = 6", "", "cables[8].drive", "either every cable names its drive"),
    "a drive with no cable": (LCDR_TEXT, "drive = 6", "drive = 7", "cables", "drive 6 winds no cable"),
    "3-D point on a planar robot": (KNTU_TEXT, "exit = [1.12, 1.05]", "exit = [1.12, 1.05, 0.0]", "cables[1].exit",
                                    "must have 2 entries for a planar robot"),
    "unknown motion": (KNTU_TEXT, 'motion = "planar"', 'motion = "rolling"', "platform.motion", "must be one of"),
    "home of the wrong size": (LCDR_TEXT, "home = [-0.1, 0.0, -0.4]", "home = [-0.1, 0.0]", "platform.home",
                               "must have 3 entries"),
    "attachment at its exit": (KNTU_TEXT, "[platform]", ("[platform]\nhome = [-1.2260660171779821, "
                                                         "0.9439339828220179, 0.0]"), "cables[0]",
                               "has no length at the home pose"),
    "suspended without gravity": (KNTU_TEXT, 'plane = "vertical"', 'plane = "horizontal"\nsuspended = true',
                                  "platform.suspended", "needs gravity"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_robot_file_is_one_line_error(tmp_path, case):
    text, old, new, key, reason = CASES[case]
    path = _edited(tmp_path, text, old, new)
    with pytest.raises(ConfigError) as caught:
        load_robot_file(path)
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{path}: ")
    assert caught.value.key == key, message
    assert reason in message


def test_suspended_robot_may_have_fewer_cables(tmp_path):
    text = KNTU_TEXT.replace('plane = "vertical"', 'plane = "vertical"\nsuspended = true')
    path = _edited(tmp_path, text, "[[cables]]                   # A_3", "[[cabl]]                   # A_3")
    path.write_text(path.read_text().replace("[[cabl]]                   # A_3, bottom left\nexit = [-1.12, -1.05]\n"
                                             "attachment = [-0.10606601717798216, -0.10606601717798211]\n", "")
                    .replace("[[cables]]                   # A_4, bottom right\nexit = [1.12, -1.05]\n"
                             "attachment = [0.1060660171779821, -0.10606601717798216]\n", ""))
    params = load_robot_file(path).params
    assert params.n_cables == 2 and params.platform.suspended


def test_bad_file_through_the_cli_exits_2(tmp_path, capsys):
    path = _edited(tmp_path, KNTU_TEXT, "exit = [1.12, 1.05]", "exit = [-1.12, 1.05]")
    assert cli.main(["draw", str(path), "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "cables[1].exit" in err


# --------------------------------------------------------------------------- kinematics

def random_poses(robot, n: int, rng) -> list[np.ndarray]:
    """Poses around home: ±5 cm, ±0.2 rad about every axis."""
    home = robot.home_pose
    span = {"planar": [0.05, 0.05, 0.2], "spatial": [0.05] * 3 + [0.2] * 3, "translational": [0.05] * 3}[robot.motion]
    return [home + rng.uniform(-1, 1, robot.n_dof) * span for _ in range(n)]


@pytest.mark.parametrize("name", GENERIC)
def test_jacobian_is_the_derivative_of_the_lengths(name):
    robot = load_model(name)
    rng = np.random.default_rng(RNG_SEED)
    h = 1e-6
    for q in random_poses(robot, 10, rng):
        numeric = np.column_stack([(robot.cable_lengths(q + h * e) - robot.cable_lengths(q - h * e)) / (2 * h)
                                   for e in np.eye(robot.n_dof)])
        jacobian = robot.cable_jacobian(q)
        assert np.abs(jacobian - numeric).max() < 1e-7
        assert np.allclose(robot.structure_matrix(q)[:robot.n_dof], -jacobian.T, rtol=0, atol=1e-15)


@pytest.mark.parametrize("name", GENERIC)
def test_geometry_held_for_one_pose_is_recomputed_for_any_other(name):
    """The model keeps the geometry of the last pose (the allocator and the motor loop ask for
    the same pose in one tick): after pose q, a pose that differs in any one coordinate, or only
    in a zero's sign, gives exactly what a fresh model computes there."""
    robot = load_model(name)
    robot_file = load_robot_file(name)
    rng = np.random.default_rng(RNG_SEED)
    for q in [robot.home_pose.astype(float), *random_poses(robot, 3, rng)]:
        for k in range(robot.n_dof):
            for other in (q + 1e-3 * np.eye(robot.n_dof)[k], np.where(np.arange(robot.n_dof) == k, 0.0, q)):
                signed = other.copy()
                signed[k] = -signed[k] if other[k] == 0.0 else signed[k]
                for second in (other, signed):
                    robot.cable_jacobian(q)
                    fresh = type(robot)(robot_file.params, robot_file.path)
                    assert robot.cable_jacobian(second).tobytes() == fresh.cable_jacobian(second).tobytes()
                    robot.structure_matrix(q)
                    assert robot.cable_lengths(second).tobytes() == fresh.cable_lengths(second).tobytes()


@pytest.mark.parametrize("name", GENERIC)
def test_free_spans_run_from_the_eyelet_or_the_pulley_tangent_to_the_attachment(name):
    """cable_segments (the interference test's spans): an eyelet's span starts at D_i; a
    pulley's at a point of its circle (centre C = D + r e, e ⊥ the swivel axis towards B) where
    the span is tangent to it, in the pulley's plane; every span ends at B_i = P + R b_i."""
    robot = load_model(name)
    poses = np.array(random_poses(robot, 6, np.random.default_rng(RNG_SEED)))
    starts, ends = robot.cable_segments(poses)
    for q, start, end in zip(poses, starts, ends):
        position, rotation = robot.frame(q)
        assert np.allclose(end, position + robot.attachments @ rotation.T, rtol=0, atol=1e-12)
        for i in range(robot.n_cables):
            exit_point, axis, radius = robot.exits[i], robot.axes[i], robot.radii[i]
            if radius == 0:
                assert (start[i] == exit_point).all()
                continue
            v = end[i] - exit_point
            e = v - (axis @ v) * axis
            centre = exit_point + radius * e / np.linalg.norm(e)
            spoke, span = start[i] - centre, end[i] - start[i]
            assert abs(np.linalg.norm(spoke) - radius) < 1e-12 and abs(spoke @ span) < 1e-12 * np.linalg.norm(span)
            normal = np.cross(e, axis)
            assert abs(normal @ (start[i] - exit_point)) < 1e-12 and abs(normal @ span) < 1e-12


def test_pulley_lengths_include_the_wrap_and_differ_from_an_eyelet():
    """Independently: the straight segment from the tangent point is tangent to the pulley
    circle, and the length is r β plus that segment."""
    robot = load_model("cdpr_spatial8")
    q = robot.home_pose + np.array([0.1, -0.05, 0.2, 0.1, -0.1, 0.05])
    position, rotation = robot.frame(q)
    points = position + robot.attachments @ rotation.T
    lengths = robot.cable_lengths(q)
    for i, (d, a, r, b) in enumerate(zip(robot.exits, robot.axes, robot.radii, points)):
        v = b - d
        e = v - (a @ v) * a
        e /= np.linalg.norm(e)
        centre = d + r * e
        # the tangent point T: on the circle in the plane (e, a), with (B - T) ⟂ (T - C)
        angles = np.linspace(0, 2 * np.pi, 200001)
        circle = centre + r * (-np.cos(angles)[:, None] * e + np.sin(angles)[:, None] * a)
        tangency = np.abs(np.einsum("ij,ij->i", b - circle, circle - centre))
        candidates = np.flatnonzero(tangency < 1e-4 * r)
        # of the two tangents, the one the cable takes leaves the circle moving towards B
        best = min(candidates, key=lambda k: angles[k] if np.dot(b - circle[k], np.cos(angles[k]) * a
                                                                + np.sin(angles[k]) * e) > 0 else 99)
        expected = r * angles[best] + np.linalg.norm(b - circle[best])
        assert abs(lengths[i] - expected) < 1e-4 * r
        assert lengths[i] != pytest.approx(np.linalg.norm(b - d), abs=1e-6)


# --------------------------------------------------------------------------- dynamics

def point_masses(robot) -> tuple[np.ndarray, np.ndarray]:
    """Masses and platform-frame positions (from P) of a set of points with the platform's
    mass, centre of mass and inertia tensor (planar: I_zz only)."""
    m, c = robot.mass, robot.centre_of_mass
    if robot.motion == "planar":
        s = np.sqrt(robot.inertia[2, 2] / m)
        offsets = s * np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]], float)
    else:
        second = 0.5 * np.trace(robot.inertia) * np.eye(3) - robot.inertia  # Σ m s sᵀ
        values, vectors = np.linalg.eigh(second)
        assert values.min() > 0
        offsets = np.vstack([sign * np.sqrt(3 * v / m) * vectors[:, k] for k, v in enumerate(values) for sign in (1, -1)])
    return np.full(len(offsets), m / len(offsets)), c + offsets


def particle_route(robot, q, qd, qdd):
    """(F, M_P) and the generalised force from the points' accelerations by finite differences
    of their positions along q(t) = q + q̇ t + q̈ t²/2: Σ m_k (a_k − g), Σ ρ_k × m_k (a_k − g),
    Q_j = Σ m_k (a_k − g)·∂r_k/∂q_j."""
    masses, offsets = point_masses(robot)

    def points(pose):
        position, rotation = robot.frame(pose)
        return position + offsets @ rotation.T

    h = 1e-4
    path = lambda t: q + qd * t + 0.5 * qdd * t * t
    acc = (points(path(h)) - 2 * points(path(0.0)) + points(path(-h))) / h**2
    inertial = masses[:, None] * (acc - robot.gravity)
    position, _rotation = robot.frame(q)
    wrench = np.concatenate((inertial.sum(axis=0), np.cross(points(q) - position, inertial).sum(axis=0)))
    d = 1e-6
    generalised = np.array([np.sum(inertial * (points(q + d * e) - points(q - d * e)) / (2 * d))
                            for e in np.eye(robot.n_dof)])
    return wrench, generalised


@pytest.mark.parametrize("name", GENERIC)
def test_inverse_dynamics_against_point_masses(name):
    robot = load_model(name)
    rng = np.random.default_rng(RNG_SEED + 1)
    for q in random_poses(robot, 5, rng):
        qd, qdd = rng.uniform(-1, 1, robot.n_dof), rng.uniform(-3, 3, robot.n_dof)
        wrench, generalised = particle_route(robot, q, qd, qdd)
        scale = robot.mass * 10.0
        assert np.abs(robot.platform_wrench(q, qd, qdd) - wrench).max() < 1e-6 * scale
        ours = robot.inverse_dynamics(q, qd, qdd)
        assert np.abs(ours[:robot.n_dof] - generalised).max() < 1e-6 * scale


def test_statics_tensions_hold_the_weight():
    for name in GENERIC:
        robot = load_model(name)
        q = robot.home_pose
        result = robot.allocate(q, robot.gravity_force(q))
        assert result.ok, name
        assert np.allclose(robot.structure_matrix(q) @ result.tension, robot.gravity_force(q), atol=1e-6)


def _world_rate(path, t: float, h: float = 1e-5) -> np.ndarray:
    """ω at t of the rotation path θ(t), from R's central differences: [ω]× = Ṙ Rᵀ."""
    spin = (rotation_matrix(path(t + h)) - rotation_matrix(path(t - h))) / (2 * h) @ rotation_matrix(path(t)).T
    return np.array([spin[2, 1], spin[0, 2], spin[1, 0]])


def test_small_and_large_rotation_coefficients_agree():
    """T(θ) and α on both sides of the series' threshold, against R's finite differences."""
    from cdrm_cosim.families.cdpr.model import angular_acceleration, angular_velocity_jacobian
    from plant_models.families.cdpr.parameters import SMALL_ANGLE

    rng = np.random.default_rng(3)
    for angle in (1e-9, 0.5 * SMALL_ANGLE, SMALL_ANGLE * (1 + 1e-12), 1.0, 2.5):
        axis = rng.normal(size=3)
        theta = angle * axis / np.linalg.norm(axis)
        rate, acc = rng.normal(size=3), rng.normal(size=3)

        def path(t, theta=theta, rate=rate, acc=acc):
            return theta + rate * t + 0.5 * acc * t * t

        assert np.abs(angular_velocity_jacobian(theta) @ rate - _world_rate(path, 0.0)).max() < 1e-8
        alpha = (_world_rate(path, 1e-3) - _world_rate(path, -1e-3)) / 2e-3
        assert np.abs(angular_acceleration(theta, rate, acc) - alpha).max() < 1e-5


# --------------------------------------------------------------------------- KNTU and LCDR

def test_kntu_generic_is_the_kntu():
    generic, own = load_model("kntu_generic"), load_model("kntu")
    rng = np.random.default_rng(RNG_SEED + 2)
    for _ in range(20):
        q = rng.uniform([-0.4, -0.4, -0.5], [0.4, 0.4, 0.5])
        assert np.abs(generic.cable_lengths(q) - own.cable_lengths(q)).max() < 1e-10
        assert np.abs(generic.structure_matrix(q) - own.structure_matrix(q)).max() < 1e-10
        qd, qdd = rng.normal(size=3), rng.normal(size=3)
        assert np.abs(generic.inverse_dynamics(q, qd, qdd) - own.inverse_dynamics(q, qd, qdd)).max() < 1e-10
    assert generic.drives == own.drives


def test_lcdr_generic_is_the_lcdr():
    generic, own = load_model("lcdr_generic"), load_model("lcdr")
    rng = np.random.default_rng(RNG_SEED + 3)
    for _ in range(20):
        q = own.home_pose + rng.uniform(-0.15, 0.15, 3)
        assert np.abs(generic.cable_lengths(q) - own.cable_lengths(q)).max() < 1e-10
        assert np.abs(generic.structure_matrix(q) - own.structure_matrix(q)).max() < 1e-10
        assert np.abs(generic.gravity_force(q) - own.inverse_dynamics(q, np.zeros(3), np.zeros(3))).max() < 1e-10
    assert generic.drives == own.drives
    assert np.array_equal(generic.home_pose, own.home_pose)


@pytest.mark.parametrize("name", ["cdpr_planar4", "cdpr_spatial8"])
def test_draw_has_every_cable_ending_on_its_attachment(name):
    import matplotlib

    matplotlib.use("Agg")
    from cdrm_cosim.family import families

    robot = load_model(name)
    q = robot.home_pose + 0.02
    ax = families()["cdpr"].draw(robot, q)
    lines = {line.get_gid(): line for line in ax.get_lines() if (line.get_gid() or "").startswith("cable")}
    assert len(lines) == robot.n_cables
    position, rotation = robot.frame(q)
    for i, b in enumerate(position + robot.attachments @ rotation.T):
        data = np.array(lines[f"cable {i + 1}"].get_data_3d() if robot.motion != "planar"
                        else lines[f"cable {i + 1}"].get_data())
        assert np.allclose(data[:, -1], b[:data.shape[0]])
        assert np.allclose(data[:, 0], robot.exits[i][:data.shape[0]])
        assert data.shape[1] > 2  # over the pulley's wrap
