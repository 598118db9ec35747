"""KNTU planar plant FMUs: validity, and the plant's C physics (Newton–Euler from the forces at
the attachment points) held against independent routes written here in numpy: the cable
geometry, the virtual-work wrench −(∂L/∂x)ᵀt with ∂L/∂x by finite differences, conserved
energy, exact free fall, the statics of a held pose, and the split drive + platform pair
against the monolithic winch FMU."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from plant_models.cable.split_drive import SPLIT_COUPLINGS
from plant_models.export import export_fmus
from plant_models.family import plant_families
from plant_models.robot_files import load_robot_file
from fmu_slave import Slave, fails_with, vec

ROBOT = "kntu_true"
KINDS = ["wrench", "ideal_cable", "winch", "split_drive", "split_platform"]


@pytest.fixture(scope="session")
def params():
    return load_robot_file(ROBOT).params


@pytest.fixture(scope="session")
def fmus(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("kntu_fmus")
    built = export_fmus(ROBOT, "all", out)
    assert set(built) == {"wrench", "ideal-cable", "winch", "split"}
    assert list(built["split"]) == ["drive", "arm"]
    paths = [path for roles in built.values() for path in roles.values()]
    return {p.stem.removeprefix(f"{ROBOT}_"): p for p in paths}


# --------------------------------------------------------------------------- numpy geometry


class Geometry:
    """The robot's cable geometry, written from the robot file's numbers and the winch order of
    the parameters' docstring (A_1 top-left, A_2 top-right, A_3 bottom-left, A_4 bottom-right)."""

    def __init__(self, params):
        g = params.geometry
        w, h = g.frame_width / 2, g.frame_height / 2
        self.A = np.array([[-w, h], [w, h], [-w, -h], [w, -h]])
        assert np.array_equal(self.A, np.array(params.winch_positions()))
        self.R, self.theta = g.attachment_radius, np.array(g.attachment_angles)
        self.m, self.I, self.g = params.inertia.mass, params.inertia.inertia_z, g.gravity
        self.kt = params.drive.drum_radius / params.drive.gear_ratio
        self.t_min = params.tension.t_min

    def attachments(self, x) -> np.ndarray:
        phi = x[2] + self.theta
        return np.asarray(x[:2]) + self.R * np.stack([np.cos(phi), np.sin(phi)], axis=1)

    def lengths(self, x) -> np.ndarray:
        return np.linalg.norm(self.A - self.attachments(x), axis=1)

    def jacobian(self, x, h: float = 1e-6) -> np.ndarray:
        """∂L/∂x (4 × 3) by central differences."""
        x = np.asarray(x, float)
        cols = [(self.lengths(x + h * e) - self.lengths(x - h * e)) / (2 * h) for e in np.eye(3)]
        return np.stack(cols, axis=1)

    def statics(self, x) -> np.ndarray:
        """Tensions holding the pose against gravity: minimum norm, shifted along the null space
        until the smallest is t_min."""
        At = -self.jacobian(x).T  # structure matrix, 3 × 4
        t0 = np.linalg.pinv(At) @ np.array([0.0, self.m * self.g, 0.0])
        n = np.linalg.svd(At)[2][-1]
        n = n if n.sum() > 0 else -n
        assert np.all(n > 0), n  # fully constrained: the internal force tensions every cable
        t = t0 + max(0.0, np.max((self.t_min - t0) / n)) * n
        np.testing.assert_allclose(At @ t, [0.0, self.m * self.g, 0.0], atol=1e-9)
        return t


@pytest.fixture(scope="session")
def geo(params) -> Geometry:
    return Geometry(params)




# --------------------------------------------------------------------------- family and validity


def test_family_levels_and_names(params):
    family = plant_families()["kntu_planar"]
    assert list(family.levels) == ["wrench", "ideal-cable", "winch", "split"]
    assert family.level("split").couplings == SPLIT_COUPLINGS
    assert {"kntu", "kntu_true"} <= set(family.robot_names())
    names = {level: {role: d.name for role, d in family.level(level).definitions(params).items()}
             for level in family.levels}
    assert names == {"wrench": {"plant": "kntu_true_wrench"}, "ideal-cable": {"plant": "kntu_true_ideal_cable"},
                     "winch": {"plant": "kntu_true_winch"},
                     "split": {"drive": "kntu_true_split_drive", "arm": "kntu_true_split_platform"}}


def held_inputs(geo, kind: str) -> dict[str, float]:
    hold = geo.statics(np.zeros(3))
    return {"wrench": vec("wrench", [0.0, geo.m * geo.g, 0.0]), "ideal_cable": vec("tension", hold),
            "winch": vec("motor_torque", geo.kt * hold),
            "split_drive": {**vec("motor_torque", geo.kt * hold), **vec("cable_tension", hold)},
            "split_platform": {}}[kind]


@pytest.mark.parametrize("kind", KINDS)
def test_validates_and_simulates(fmus, geo, kind):
    path = fmus[kind]
    assert validate_fmu(str(path)) == []
    res = simulate_fmu(str(path), stop_time=0.2, step_size=1e-3, output_interval=1e-3,
                       start_values=held_inputs(geo, kind))
    assert len(res) == 201
    for name in res.dtype.names:
        assert np.all(np.isfinite(res[name])), name


COMMON_OUTPUTS = {"pose": 3, "velocity": 3, "cable_length": 4, "cable_velocity": 4, "cable_tension": 4, "cable_wrench": 3}


@pytest.mark.parametrize("kind", ["wrench", "ideal_cable", "winch", "split_platform"])
def test_common_outputs(fmus, kind):
    md = read_model_description(str(fmus[kind]))
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    expected = {f"{n}[{i + 1}]" for n, size in COMMON_OUTPUTS.items() for i in range(size)}
    if kind == "winch":
        expected |= {f"{n}[{i + 1}]" for n in ("motor_angle", "motor_velocity") for i in range(4)}
    assert outputs == expected


# --------------------------------------------------------------------------- physics


POSES = [np.array(x) for x in ([0.0, 0.0, 0.0], [0.21, -0.13, 0.12], [-0.35, 0.28, -0.2], [0.4, 0.4, 0.3],
                               [-0.3, -0.45, 0.05])]


def test_cable_geometry_matches_numpy(fmus, geo, rng):
    """cable_length against |A_i − B_i| in numpy; cable_velocity against (∂L/∂x)·ẋ (FD ∂L/∂x)."""
    for kind in ("wrench", "ideal_cable", "winch", "split_platform"):
        for x in POSES:
            xd = rng.uniform(-0.5, 0.5, 3)
            s = Slave(fmus[kind], {**vec("x0", x), **vec("xd0", xd)})
            np.testing.assert_allclose(s.get("cable_length", 4), geo.lengths(x), rtol=0, atol=1e-13)
            np.testing.assert_allclose(s.get("cable_velocity", 4), geo.jacobian(x) @ xd, rtol=0, atol=1e-9)
            np.testing.assert_array_equal(s.get("pose", 3), x)
            np.testing.assert_array_equal(s.get("velocity", 3), xd)
            s.close()


def test_cable_wrench_is_virtual_work(fmus, geo, rng):
    """The plant's Σ F_i and Σ r_i × F_i equal the virtual-work wrench −(∂L/∂x)ᵀ t (FD ∂L/∂x);
    a negative tension input is applied (and reported) as 0."""
    worst = 0.0
    for x in POSES:
        t = rng.uniform(5.0, 120.0, 4)
        t[rng.integers(4)] = -7.0
        s = Slave(fmus["ideal_cable"], {**vec("x0", x), **vec("tension", t)})
        applied = np.maximum(t, 0.0)
        np.testing.assert_array_equal(s.get("cable_tension", 4), applied)
        w_fd = -geo.jacobian(x).T @ applied
        w = s.get("cable_wrench", 3)
        np.testing.assert_allclose(w, w_fd, rtol=1e-6, atol=1e-7)  # per component (N, N, N·m)
        worst = max(worst, (np.abs(w - w_fd) / np.abs(w_fd)).max())
        s.step(1, 1e-4)  # and it accelerates the body accordingly: m a = F + m g, I α = M
        acc = s.get("velocity", 3) / 1e-4  # from rest
        expect = np.array([w_fd[0] / geo.m, w_fd[1] / geo.m - geo.g, w_fd[2] / geo.I])
        np.testing.assert_allclose(acc, expect, rtol=0, atol=1e-3 * np.abs(expect).max())
        s.close()
    print(f"\nwrench vs -(dL/dx)^T t (central FD): worst per-component relative difference {worst:.2e}")


def test_ideal_cable_conserves_energy(fmus, geo):
    """Constant tensions are conservative (potential Σ t_i L_i): kinetic + gravity + cable
    potential, computed here from the FMU's pose and velocity, is constant over 2 s."""
    t = geo.statics(np.zeros(3))  # the centre is the equilibrium: a bounded oscillation about it
    x0, xd0 = np.array([0.06, -0.04, 0.05]), np.array([0.15, -0.1, 0.3])
    s = Slave(fmus["ideal_cable"], {**vec("x0", x0), **vec("xd0", xd0), **vec("tension", t)})
    energies, kinetic, poses = [], [], []
    for _ in range(201):  # 2 s in 10 ms chunks
        x, v = s.get("pose", 3), s.get("velocity", 3)
        ke = 0.5 * geo.m * (v[0] ** 2 + v[1] ** 2) + 0.5 * geo.I * v[2] ** 2
        energies.append(ke + geo.m * geo.g * x[1] + t @ geo.lengths(x))
        kinetic.append(ke)
        poses.append(x)
        s.step(10)
    s.close()
    energies, poses = np.array(energies), np.array(poses)
    assert np.abs(poses - poses[0]).max() > 0.03 and np.abs(poses).max() < 0.4  # it moves, bounded
    scale = max(kinetic)
    drift = np.abs(energies - energies[0]).max() / scale
    print(f"\nideal-cable energy drift over 2 s: {drift:.2e} of the peak kinetic energy {scale:.3f} J "
          f"({np.abs(energies - energies[0]).max() / abs(energies[0]):.2e} of |E|)")
    assert drift <= 1e-6, drift
    # without the cable potential the sum is not conserved: the check can fail
    plain = np.array(energies) - np.array([t @ geo.lengths(x) for x in poses])
    assert np.abs(plain - plain[0]).max() / scale > 1e-2


def test_wrench_level_free_fall_and_constant_wrench(fmus, geo):
    """Zero wrench: ÿ = −g exactly (RK4 integrates the parabola exactly); a constant wrench:
    ẍ = F/m, φ̈ = M/I_z; the cables pull nothing at this level."""
    x0, xd0 = np.array([0.1, 0.2, 0.3]), np.array([0.3, 0.5, -0.2])
    for w in (np.zeros(3), np.array([2.0, 90.0, -0.4])):
        s = Slave(fmus["wrench"], {**vec("x0", x0), **vec("xd0", xd0), **vec("wrench", w)})
        acc = np.array([w[0] / geo.m, w[1] / geo.m - geo.g, w[2] / geo.I])
        for k in range(1, 5):
            s.step(100)
            tk = 0.1 * k
            np.testing.assert_allclose(s.get("pose", 3), x0 + xd0 * tk + 0.5 * acc * tk**2, rtol=0, atol=1e-12)
            np.testing.assert_allclose(s.get("velocity", 3), xd0 + acc * tk, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(s.get("cable_wrench", 3), w)
        np.testing.assert_array_equal(s.get("cable_tension", 4), 0.0)
        np.testing.assert_allclose(s.get("cable_length", 4), geo.lengths(s.get("pose", 3)), rtol=0, atol=1e-13)
        s.close()


def test_winch_pretension_at_x0(fmus, geo):
    for x in POSES:
        s = Slave(fmus["winch"], vec("x0", x))
        t = s.get("cable_tension", 4)
        np.testing.assert_allclose(t, geo.t_min, rtol=1e-2)
        np.testing.assert_allclose(t, geo.t_min, rtol=1e-10)  # (exactly, up to the rounding of L - lambda0)
        s.close()


def test_winch_holds_static_pose(fmus, geo):
    """Holding torques k_t·t_eq, t_eq from the numpy statics of the pose, keep it (within mm and
    mrad) once the cables have stretched from t_min to t_eq; 10 % less torque does not (the check
    can fail)."""
    worst = {}
    for x in (np.zeros(3), np.array([0.25, -0.15, 0.1])):
        t_eq = geo.statics(x)
        for scale in (1.0, 0.9):
            s = Slave(fmus["winch"], {**vec("x0", x), **vec("motor_torque", scale * geo.kt * t_eq)})
            drift = np.zeros(3)
            for _ in range(100):
                s.step(10)
                drift = np.maximum(drift, np.abs(s.get("pose", 3) - x))
            worst[(tuple(x), scale)] = drift
            if scale == 1.0:
                np.testing.assert_allclose(s.get("cable_tension", 4), t_eq, rtol=2e-2)
                assert drift[:2].max() < 3e-3 and drift[2] < 3e-3, drift
            else:
                assert drift[:2].max() > 1e-2, drift
            s.close()
    print("\nwinch hold-pose drift over 1 s (x m, y m, phi rad):",
          {k: np.array2string(v, precision=2) for k, v in worst.items()})


def test_winch_slack_cable_reads_zero(fmus, geo):
    """Motor 1 paying out fast makes cable 1 slack: its tension is exactly 0, stepping goes on."""
    t_eq = geo.statics(np.zeros(3))
    tau = geo.kt * t_eq
    tau[0] = -0.5
    s = Slave(fmus["winch"], vec("motor_torque", tau))
    s.step(100)
    t = s.get("cable_tension", 4)
    assert t[0] == 0.0 and np.all(t[1:] >= 0.0)
    assert s.get("motor_velocity", 4)[0] < -100.0
    s.step(100)
    assert s.get("cable_tension", 4)[0] == 0.0
    assert np.all(np.isfinite(s.get("pose", 3)))
    s.close()


def _torque_profile(geo, n_ms: int) -> np.ndarray:
    """Motor torques held over each 1-ms interval: the hold torques of the centre plus a 3 Hz
    ripple faded in over the first 50 ms."""
    t_eq = geo.statics(np.zeros(3))
    k = np.arange(n_ms)[:, None] * 1e-3
    fade = np.sin(np.pi * np.minimum(k / 0.1, 0.5)) ** 2
    ripple = np.array([0.012, -0.008, 0.006, 0.01]) * np.sin(2 * np.pi * 3.0 * k + np.array([0.0, 1.0, 2.0, 3.0]))
    return geo.kt * t_eq + fade * ripple


def _winch_run(path, torques, x0) -> np.ndarray:
    s = Slave(path, vec("x0", x0))
    poses = [s.get("pose", 3)]
    for tau in torques:
        s.set(vec("motor_torque", tau))
        s.step(1, 1e-3)
        poses.append(s.get("pose", 3))
    s.close()
    return np.array(poses)


def test_winch_internal_step_is_accurate(fmus, geo):
    """RK4 at the default 1-ms substep against the same FMU at 1e-5 s over the rippled torques:
    bounds are 3x the errors measured when the step was chosen (pose 8.4e-9 m, tension 2.2 mN
    over these 0.3 s); halving the substep cuts them >= 10x (order 4)."""
    torques = _torque_profile(geo, 300)

    def run(h):
        s = Slave(fmus["winch"], {"internal_step": h} if h else None)
        rows = []
        for tau in torques:
            s.set(vec("motor_torque", tau))
            s.step(1, 1e-3)
            rows.append(np.r_[s.get("pose", 3), s.get("cable_tension", 4)])
        s.close()
        return np.array(rows)

    ref, default, half = run(1e-5), run(None), run(5e-4)
    err, err_half = np.abs(default - ref), np.abs(half - ref)
    print(f"\nwinch RK4 1 ms vs 1e-5 s: pose {err[:, :3].max():.2e} m, tension {err[:, 3:].max():.2e} N; "
          f"0.5 ms: {err_half[:, :3].max():.2e} m, {err_half[:, 3:].max():.2e} N")
    assert err[:, :3].max() < 3 * 8.4e-9 and err[:, 3:].max() < 3 * 2.2e-3
    assert err_half[:, :3].max() < err[:, :3].max() / 10 and err_half[:, 3:].max() < err[:, 3:].max() / 10


def _split_run(drive_path, arm_path, torques, x0, dt: float) -> np.ndarray:
    """Jacobi by hand: at each communication time both FMUs get the other's outputs at that time
    (the drive's are state-only; the platform's tension is computed from the payout just set),
    then both step by dt."""
    drive, arm = Slave(drive_path), Slave(arm_path, vec("x0", x0))
    per_ms = round(1e-3 / dt)
    poses = [arm.get("pose", 3)]
    for tau in torques:
        for _ in range(per_ms):
            arm.set({**vec("cable_payout", drive.get("cable_payout", 4)),
                     **vec("cable_payout_velocity", drive.get("cable_payout_velocity", 4))})
            drive.set({**vec("cable_tension", arm.get("cable_tension", 4)), **vec("motor_torque", tau)})
            drive.step(1, dt)
            arm.step(1, dt)
        poses.append(arm.get("pose", 3))
    drive.close()
    arm.close()
    return np.array(poses)


def test_split_pair_converges_to_winch(fmus, geo):
    """Jacobi-coupled drive + platform against the winch FMU on the same torques: first order in
    the communication step. (The error is large next to the motion: the platform holds the free
    length over a step while the drum moves, so it sees about K·L̇·dt/2 more tension than the
    drive balances — a numerical damping K·dt/2 per cable on a lightly damped, force-driven body;
    holding the payout at mid-step instead cuts the error ~35x.)"""
    x0 = np.zeros(3)
    torques = _torque_profile(geo, 300)
    mono = _winch_run(fmus["winch"], torques, x0)
    errors = []
    for dt in (5e-4, 2.5e-4):
        split = _split_run(fmus["split_drive"], fmus["split_platform"], torques, x0, dt)
        errors.append(np.abs(split - mono).max())
    motion = np.abs(mono - x0).max()
    ratio = errors[0] / errors[1]
    print(f"\nsplit vs winch, max |pose difference| over 0.3 s (motion {motion:.2e}): "
          f"{errors[0]:.2e} at 0.5 ms, {errors[1]:.2e} at 0.25 ms (ratio {ratio:.2f})")
    assert motion > 3e-3  # it moves
    assert errors[0] > errors[1] and errors[1] < 0.5 * motion
    assert 1.5 < ratio < 2.5  # first order in the communication step (1.82 from 0.25 to 0.125 ms)


# --------------------------------------------------------------------------- errors


def test_errors_are_reported(fmus, geo, capfd):
    # non-positive mass / inertia
    fails_with(capfd, "mass must be > 0", lambda: Slave(fmus["ideal_cable"], {"mass": 0.0}))
    fails_with(capfd, "inertia_z must be > 0", lambda: Slave(fmus["winch"], {"inertia_z": -1.0}))
    s = Slave(fmus["wrench"])
    s.set({"mass": -2.0})  # tunable: refused at the next step
    fails_with(capfd, "mass must be > 0", lambda: s.step())
    s.close()
    # a cable of zero length: attachment 1 on winch 1
    x0 = np.array([*(geo.A[0] - geo.R * np.array([math.cos(geo.theta[0]), math.sin(geo.theta[0])])), 0.0])
    assert geo.lengths(x0)[0] < 1e-12
    for kind in ("wrench", "ideal_cable", "winch", "split_platform"):
        fails_with(capfd, "cable 1 has zero length", lambda: Slave(fmus[kind], vec("x0", x0)))
    # non-finite inputs
    for kind, name in (("wrench", "wrench[2]"), ("ideal_cable", "tension[3]"), ("winch", "motor_torque[4]"),
                       ("split_platform", "cable_payout[1]")):
        s = Slave(fmus[kind])
        s.set({name: math.nan})
        fails_with(capfd, "not finite", lambda: s.step())
        s.close()
    # a free length <= 0: the drum winds in more than the whole cable
    s = Slave(fmus["split_platform"])
    s.set(vec("cable_payout", [0.0, -5.0, 0.0, 0.0]))
    fails_with(capfd, "cable 2: free length", lambda: s.step())
    s.close()
