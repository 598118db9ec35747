"""``cdrm-cosim import-caspr``: CASPR models as generic CDPR robot files (docs/families/cdpr.md,
section 8).

CASPR's own files are not here (no network in CI): ``tests/caspr_fixtures`` holds made-up
robots of our own written in CASPR's XML schema — a vertical 4-cable planar robot
(PLANAR_XZ: the axis map and φ = −θ, attachments from the centre of mass, inertia about the
joint, a parent offset) and a spatial 8-cable robot (Euler angles at home, centre of mass off
P, products of inertia, per-cable bounds, an eyelet set and a rotating-pulley set). The
converted files' cable lengths and structure matrices are checked against the same
quantities computed here from the fixtures' numbers with CASPR's conventions (R = R_x R_y R_z,
attachment references, CASPR's pulley construction), and the shipped converted robots
against finite differences of their own lengths.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cdrm_cosim.loading.caspr_import import STRAIN_AT_T_MAX
from cdrm_cosim.cli import main
from cdrm_cosim.family import load_model
from plant_models.cable.closure import force_closure, holds_static_wrench
from plant_models.robot_files import shipped_robots

FIXTURES = Path(__file__).resolve().parent / "caspr_fixtures"
PLANAR = (FIXTURES / "planar4_bodies.xml", FIXTURES / "planar4_cables.xml")
SPATIAL = (FIXTURES / "spatial8_bodies.xml", FIXTURES / "spatial8_cables.xml")
#: the robots converted from CASPR's models, and the camera robot of our own
CONVERTED = ("cogiro", "ipanema_1", "caroca", "nist_robocrane")
SHIPPED = CONVERTED + ("stadium_camera4",)


def _convert(tmp_path: Path, files, *extra: str) -> Path:
    out = tmp_path / "robot.toml"
    assert main(["import-caspr", str(files[0]), str(files[1]), "--out", str(out), "--force", *extra]) == 0
    return out


# --- the fixtures' numbers, read here independently of the converter -------------------------

def _vec(text: str) -> np.ndarray:
    return np.array([float(v) for v in text.split()])


def _fixture(files, cable_set: str):
    """(q_initial, parent location, com, cables as (base, body point from the joint, pulley or None))."""
    import xml.etree.ElementTree as ET

    link = ET.parse(files[0]).getroot().find("links/link_rigid")
    q0 = _vec(link.find("joint").get("q_initial"))
    com = _vec(link.find("physical/com_location").text)
    location = _vec(link.find("parent/location").text)
    cables = []
    for cable in ET.parse(files[1]).getroot().find(f"cable_set[@id='{cable_set}']"):
        com_ref = cable.get("attachment_reference") == "com"
        pulley = cable.find("attachments/base_rotating_pulley")
        body = _vec(cable.find("attachments/attachment[link='1']/location").text) + (com if com_ref else 0.0)
        if pulley is not None:
            base = _vec(pulley.find("fixed_location").text)
            extra = (float(pulley.find("pulley_radius").text), _vec(pulley.find("cable_entry_vector").text))
        else:
            base, extra = _vec(cable.find("attachments/attachment[link='0']/location").text), None
        cables.append((base, body, extra))
    return q0, location, com, cables


def _rx(a):
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])


def _ry(a):
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def _rz(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


def _caspr_pulley(r_f, v_f, r_b, radius):
    """The cable's leaving point and wrapped arc on a base rotating pulley, as CASPR constructs
    them (the plane of the entry direction and the attachment; the tangent from B)."""
    n_plane = np.cross(v_f, r_b - r_f)
    n_unit = n_plane / np.linalg.norm(n_plane)
    v_fc = np.cross(n_plane, v_f)
    r_c = r_f + radius * v_fc / np.linalg.norm(v_fc)
    rho = radius / np.linalg.norm(r_b - r_c)
    r_a = r_c + rho**2 * (r_b - r_c) - rho * math.sqrt(1 - rho**2) * np.cross(n_unit, r_b - r_c)
    n1, n2 = (r_f - r_c) / radius, (r_a - r_c) / np.linalg.norm(r_a - r_c)
    return r_a, radius * math.acos(float(np.clip(n1 @ n2, -1.0, 1.0)))


def _left_jacobian(theta):
    """T(θ), ω = T θ̇: I + (1 − cos θ)/θ² [θ]× + (θ − sin θ)/θ³ [θ]×²."""
    angle = float(np.linalg.norm(theta))
    if angle == 0.0:
        return np.eye(3)
    k = np.array([[0, -theta[2], theta[1]], [theta[2], 0, -theta[0]], [-theta[1], theta[0], 0]])
    return np.eye(3) + (1 - math.cos(angle)) / angle**2 * k + (angle - math.sin(angle)) / angle**3 * k @ k


def _spatial_expected(files, cable_set, q_caspr):
    """Our pose, the lengths and the structure matrix at CASPR's joint coordinates q_caspr."""
    _q0, location, _com, cables = _fixture(files, cable_set)
    p = location + q_caspr[:3]
    rotation = _rx(q_caspr[3]) @ _ry(q_caspr[4]) @ _rz(q_caspr[5])
    theta = Rotation.from_matrix(rotation).as_rotvec()
    lengths, columns = [], []
    for base, body, pulley in cables:
        rho = rotation @ body
        b = p + rho
        start, arc = (base, 0.0) if pulley is None else _caspr_pulley(base, pulley[1], b, pulley[0])
        u = (b - start) / np.linalg.norm(b - start)
        lengths.append(arc + np.linalg.norm(b - start))
        columns.append(-np.concatenate((u, _left_jacobian(theta).T @ np.cross(rho, u))))
    return np.concatenate((p, theta)), np.array(lengths), np.array(columns).T


def _planar_expected(files, q_caspr):
    """PLANAR_XZ: CASPR's (x, z, θ) about +y → our (X, Y, φ) = (x, z, −θ); lengths in 3-D."""
    _q0, location, _com, cables = _fixture(files, "crossed")
    p = location + np.array([q_caspr[0], 0.0, q_caspr[1]])
    rotation = _ry(q_caspr[2])
    lengths, columns = [], []
    for base, body, _pulley in cables:
        rho = rotation @ body
        d = p + rho - base
        u = d / np.linalg.norm(d)
        lengths.append(np.linalg.norm(d))
        columns.append(-np.array([u[0], u[2], -np.cross(rho, u)[1]]))
    return np.array([p[0], p[2], -q_caspr[2]]), np.array(lengths), np.array(columns).T


SPATIAL_POSES = ([0.2, -0.1, 1.4, 0.05, -0.08, 0.1], [0.0, 0.0, 1.5, 0.0, 0.0, 0.0],
                 [-0.6, 0.4, 1.1, 0.2, 0.1, -0.3], [0.5, 0.3, 1.8, -0.15, 0.25, 0.4])
PLANAR_POSES = ([0.05, -0.1, 0.2], [0.0, 0.0, 0.0], [-0.3, 0.25, -0.35], [0.4, 0.1, 0.5])


# --- conversion against the fixtures' numbers -----------------------------------------------------

@pytest.mark.parametrize("cable_set", ["eyelets", "pulleys"])
def test_spatial_fixture_lengths_and_structure_matrix(tmp_path, cable_set):
    path = _convert(tmp_path, SPATIAL, "--cable-set", cable_set)
    robot = load_model(str(path))
    q0 = _fixture(SPATIAL, cable_set)[0]
    assert np.allclose(robot.home_pose, _spatial_expected(SPATIAL, cable_set, q0)[0], atol=1e-15, rtol=0)
    for q_caspr in SPATIAL_POSES:
        q, lengths, structure = _spatial_expected(SPATIAL, cable_set, np.array(q_caspr))
        assert np.abs(robot.cable_lengths(q) - lengths).max() < 1e-12
        assert np.abs(robot.structure_matrix(q) - structure).max() < 1e-12


def test_planar_fixture_lengths_and_structure_matrix(tmp_path):
    path = _convert(tmp_path, PLANAR)
    robot = load_model(str(path))
    q0 = _fixture(PLANAR, "crossed")[0]
    assert np.allclose(robot.home_pose, _planar_expected(PLANAR, q0)[0], atol=1e-15, rtol=0)
    for q_caspr in PLANAR_POSES:
        q, lengths, structure = _planar_expected(PLANAR, np.array(q_caspr))
        assert np.abs(robot.cable_lengths(q) - lengths).max() < 1e-12
        assert np.abs(robot.structure_matrix(q) - structure).max() < 1e-12


def test_fixture_platform_numbers(tmp_path):
    """Mass, centre of mass, inertia (about the centre of mass), gravity, bounds, as CASPR means them."""
    spatial = tomllib.loads(_convert(tmp_path, SPATIAL).read_text())
    assert spatial["platform"]["motion"] == "spatial" and "suspended" not in spatial["platform"]
    assert spatial["platform"]["mass"] == 12.5
    assert spatial["platform"]["centre_of_mass"] == [0.02, -0.01, 0.05]
    assert spatial["platform"]["inertia"] == [0.31, 0.27, 0.22, 0.011, -0.007, 0.004]  # ref = "com": as written
    # the pair most cables have, and cable 4's own force_max 1500 N as its bound
    assert spatial["tension"] == {"t_min": 10.0, "t_max": 2000.0}
    assert [c.get("t_max") for c in spatial["cables"]] == [None, None, None, 1500.0, None, None, None, None]
    assert not any("t_min" in c for c in spatial["cables"])
    assert spatial["cable"]["axial_stiffness"] == 1500.0 / STRAIN_AT_T_MAX  # scaled by the smallest force_max
    low, high = load_model(str(_convert(tmp_path, SPATIAL))).tension_bounds()
    assert list(low) == [10.0] * 8 and list(high) == [2000.0] * 3 + [1500.0] + [2000.0] * 4
    planar = tomllib.loads(_convert(tmp_path, PLANAR).read_text())
    assert planar["platform"]["motion"] == "planar" and planar["platform"]["plane"] == "vertical"
    assert planar["platform"]["centre_of_mass"] == [0.01, -0.02]  # (x, z)
    # ref = "joint": I_yy about the centre of mass = 0.07 − m (c_x² + c_z²) = 0.07 − 4 × 5e-4
    assert planar["platform"]["inertia"] == [pytest.approx(0.068, abs=1e-15)]
    assert planar["platform"]["gravity"] == 9.81


def test_gravity_load_matches_the_fixture(tmp_path):
    """The planar robot's static load at home (the weight along −z of CASPR = −Y here, its
    moment about P) computed from the fixture's numbers."""
    robot = load_model(str(_convert(tmp_path, PLANAR)))
    q0, _location, com, _cables = _fixture(PLANAR, "crossed")
    q = robot.home_pose
    c = _ry(q0[2]) @ com
    weight = np.array([0.0, 0.0, -4.0 * 9.81])
    expected = -np.array([weight[0], weight[2], -np.cross(c, weight)[1]])  # what the cables must apply
    assert np.abs(robot.inverse_dynamics(q, np.zeros(3), np.zeros(3)) - expected).max() < 1e-12


def test_converted_file_names_its_source_and_runs_the_cli(tmp_path, capsys):
    out = tmp_path / "r.toml"
    assert main(["import-caspr", *map(str, SPATIAL), "--out", str(out), "--name", "fixture8",
                 "--source", "tests/caspr_fixtures (made up)"]) == 0
    text = out.read_text()
    assert "spatial8_bodies.xml" in text and "spatial8_cables.xml" in text and "Source: tests/caspr_fixtures" in text
    table = tomllib.loads(text)
    assert table["robot"]["name"] == "fixture8" and "from CASPR" in table["robot"]["description"]
    assert "fixture8, 8 cables, spatial" in capsys.readouterr().out
    assert main(["import-caspr", *map(str, SPATIAL), "--out", str(out)]) == 2  # exists: --force replaces it
    assert "exists" in capsys.readouterr().err


def test_coincident_exits_are_spread(tmp_path):
    """Two cables from one point (as NIST RoboCrane's) get exits 1 mm apart, centred on it,
    along the direction between their attachments at home."""
    from cdrm_cosim.loading.caspr_import import convert, read_model

    text = SPATIAL[1].read_text().replace("<location>3.0 -2.0 3.0</location>", "<location>-3.0 -2.0 3.0</location>")
    cables = tmp_path / "c.xml"
    cables.write_text(text)
    converted = convert(read_model(SPATIAL[0], cables), "split")
    a, b = (np.array(converted.cables[i]["exit"]) for i in (0, 1))
    assert np.linalg.norm(a - b) == pytest.approx(1e-3, rel=1e-12)
    assert np.allclose((a + b) / 2, [-3.0, -2.0, 3.0], atol=1e-15)
    _q, _location, _com, fixture = _fixture(SPATIAL, "eyelets")
    rotation = _rx(0.05) @ _ry(-0.08) @ _rz(0.1)
    spread = rotation @ (fixture[1][1] - fixture[0][1])
    assert np.allclose((b - a) / 1e-3, spread / np.linalg.norm(spread), atol=1e-12)
    assert any("leave from one point" in note for note in converted.notes)
    assert all(np.array_equal(converted.cables[i]["exit"], fixture[i][0]) for i in range(2, 8))


# --- the shipped converted robots -----------------------------------------------------------------

def test_shipped_robots_are_listed():
    assert set(SHIPPED) <= set(shipped_robots())


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_robot_loads_holds_its_load_and_its_jacobian_is_the_lengths_derivative(name):
    robot = load_model(name)
    text = shipped_robots()[name].read_text()
    if name in CONVERTED:
        assert re.search(r"github\.com/darwinlau/CASPR commit [0-9a-f]{40}", text)
        assert "data/model_config/models/SCDM/" in text and "from CASPR" in robot.params.robot.description
    q0 = robot.home_pose
    structure = robot.structure_matrix(q0)
    load = robot.inverse_dynamics(q0, np.zeros(q0.size), np.zeros(q0.size))
    assert holds_static_wrench(structure, load, robot.t_min, robot.t_max) is None
    if not robot.params.platform.suspended:
        assert force_closure(structure) is None
    rng = np.random.default_rng(20)
    h = 1e-6
    worst = 0.0
    for k in range(6):
        scale = np.where(np.arange(q0.size) < 3, 0.2, 0.3) if k else np.zeros(q0.size)
        q = q0 + rng.uniform(-1.0, 1.0, q0.size) * scale
        jacobian = robot.cable_jacobian(q)
        numeric = np.column_stack([(robot.cable_lengths(q + h * e) - robot.cable_lengths(q - h * e)) / (2 * h)
                                   for e in np.eye(q0.size)])
        worst = max(worst, float(np.abs(jacobian - numeric).max()))
    assert worst < 1e-7


# --- bad input: one line, exit code 2, the file and the element named ----------------------------

def _bad(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _swap(path: Path, old: str, new: str, tmp_path: Path) -> Path:
    text = path.read_text()
    assert old in text, old
    return _bad(tmp_path, path.name, text.replace(old, new, 1))


BAD = {
    "not XML": (lambda t: (_bad(t, "b.xml", "this is no XML <"), SPATIAL[1]), "b.xml: ", "not an XML file"),
    "wrong root": (lambda t: (SPATIAL[1], SPATIAL[1]), "spatial8_cables.xml: <cables>: ",
                   "the root element must be <bodies_system>"),
    "cables file of the wrong kind": (lambda t: (SPATIAL[0], SPATIAL[0]), "spatial8_bodies.xml: <bodies_system>: ",
                                      "the root element must be <cables>"),
    "multi-link": (lambda t: (_swap(SPATIAL[0], "  </links>", re.search(r"(?s)    <link_rigid.*?</link_rigid>\n",
                                                                       SPATIAL[0].read_text()).group(0) + "  </links>", t),
                              SPATIAL[1]), "spatial8_bodies.xml: links: ", "a single-link model is needed"),
    "unknown joint type": (lambda t: (_swap(SPATIAL[0], "SPATIAL_EULER_XYZ", "S_EULER_XYZ", t), SPATIAL[1]),
                           "link_rigid[name='Test spatial 8']/joint: ", "joint type 'S_EULER_XYZ' has no cdpr motion"),
    "NaN mass": (lambda t: (_swap(SPATIAL[0], "<mass>12.5</mass>", "<mass>nan</mass>", t), SPATIAL[1]),
                 "physical/mass: ", "must be finite"),
    "missing default cable set": (lambda t: (SPATIAL[0], _swap(SPATIAL[1], ' default_cable_set="eyelets"', "", t)),
                                  "cables@default_cable_set: ", "missing (name a set with --cable-set"),
    "passive spring": (lambda t: (SPATIAL[0], _bad(t, "c.xml", SPATIAL[1].read_text().replace(
                           "cable_ideal", "cable_passive_linear_spring"))),
                       "cable_passive_linear_spring[name='cable 1']: ", "a passive spring is no driven cable"),
    "three attachments": (lambda t: (SPATIAL[0], _swap(SPATIAL[1], "      </attachments>",
                                                       "        <attachment><link>1</link><location>0 0 0</location>"
                                                       "</attachment>\n      </attachments>", t)),
                          "cable_ideal[name='cable 1']/attachments: ", "got 3 (multi-segment"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, case):
    make, where, reason = BAD[case]
    bodies, cables = make(tmp_path)
    code = main(["import-caspr", str(bodies), str(cables), "--out", str(tmp_path / "out.toml")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert where in err and reason in err, err
    assert not (tmp_path / "out.toml").exists()


def test_missing_cable_set_names_the_sets(tmp_path, capsys):
    assert main(["import-caspr", *map(str, SPATIAL), "--out", str(tmp_path / "o.toml"), "--cable-set", "nope"]) == 2
    err = capsys.readouterr().err
    assert "spatial8_cables.xml: cable_set[id='nope']: no such cable set (the file has: eyelets, pulleys)" in err


def test_bad_input_through_the_console_has_no_traceback(tmp_path):
    done = subprocess.run([sys.executable, "-m", "cdrm_cosim.cli", "import-caspr", str(SPATIAL[1]), str(SPATIAL[1]),
                           "--out", str(tmp_path / "o.toml")], capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "Traceback" not in done.stderr
    assert "the root element must be <bodies_system>" in done.stderr
