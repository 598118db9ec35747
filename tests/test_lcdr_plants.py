"""LCDR plant FMUs: validity, and the plant's C physics (a 6-DOF rigid platform pulled by nine
straight cables at their own attachment points) held against independent routes written here
in numpy/scipy from the robot file (``anchors()``/``attachments()``) and the FMU's own pose
outputs: cable geometry and wrench, conserved energy (constant tensions; the motor-cable level
without damping), exact free fall, conserved angular momentum, slack cables, the statics of a
held pose (scipy linprog / fsolve), the internal step against a fine reference, and the split
drive + platform pair against the monolithic motor-cable FMU."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from scipy.optimize import fsolve, linprog
from scipy.spatial.transform import Rotation

from plant_models.export import export_fmus
from plant_models.families.lcdr.definitions import LCDR_SPLIT_COUPLINGS
from plant_models.families.lcdr.parameters import SPOOLS
from plant_models.family import plant_families
from plant_models.robot_files import load_robot_file
from fmu_slave import Slave, fails_with, vec

ROBOT = "lcdr"
KINDS = ["ideal_cable", "motor_cable", "split_drive", "split_platform"]
PLATFORMS = ["ideal_cable", "motor_cable", "split_platform"]
NC, NDRV = 9, 6


@pytest.fixture(scope="session")
def params():
    return load_robot_file(ROBOT).params


@pytest.fixture(scope="session")
def fmus(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("lcdr_fmus")
    built = export_fmus(ROBOT, "all", out)
    assert set(built) == {"ideal-cable", "motor-cable", "split"}
    assert list(built["split"]) == ["drive", "arm"]
    paths = [path for roles in built.values() for path in roles.values()]
    return {p.stem.removeprefix(f"{ROBOT}_"): p for p in paths}


# --------------------------------------------------------------------------- numpy model


class Robot:
    """The robot file's numbers and the rigid-body kinematics, in numpy."""

    def __init__(self, params):
        self.A, self.C = params.anchors(), params.attachments()
        i = params.inertia
        self.m, self.rg, self.I = i.mass, np.array(i.centre_of_mass), np.array(i.inertia)
        self.g = params.geometry.gravity
        self.x0 = np.array(params.home.position)
        self.kt = params.drive.cable_per_motor_angle
        self.Jm = params.drive.motor_inertia
        self.EA, self.t_min = params.cable.axial_stiffness, params.tension.t_min
        self.drive = np.zeros(NC, int)
        for k, cables in enumerate(SPOOLS):
            self.drive[list(cables)] = k

    def frame(self, pos, rotvec):
        """B_i (world), R, u_i (unit, attachment → anchor), L_i at a pose (P_m, rotation vector)."""
        R = Rotation.from_rotvec(rotvec).as_matrix()
        B = np.asarray(pos) + self.C @ R.T
        d = self.A - B
        L = np.linalg.norm(d, axis=1)
        return B, R, d / L[:, None], L

    def lengths(self, pos, rotvec=np.zeros(3)):
        return self.frame(pos, rotvec)[3]

    def structure(self, pos, rotvec=np.zeros(3)):
        """6 × 9: column i = (u_i, (R c_i) × u_i), the wrench about P_m per newton of cable i."""
        _B, R, u, _L = self.frame(pos, rotvec)
        return np.vstack([u.T, np.cross(self.C @ R.T, u).T])

    def gravity_wrench(self, rotvec=np.zeros(3)):
        """The weight's wrench about P_m (world)."""
        f = np.array([0.0, 0.0, -self.m * self.g])
        return np.r_[f, np.cross(Rotation.from_rotvec(rotvec).apply(self.rg), f)]

    def loads(self, t):
        """Each drive's load: the sum of its cables' tensions."""
        out = np.zeros(NDRV)
        np.add.at(out, self.drive, t)
        return out

    def statics(self, pos=None, t_lo=5.0, t_hi=200.0):
        """Least total tension holding the level platform at pos: A t = −w_gravity, t_lo ≤ t ≤ t_hi (HiGHS)."""
        pos = self.x0 if pos is None else pos
        res = linprog(np.ones(NC), A_eq=self.structure(pos), b_eq=-self.gravity_wrench(), bounds=[(t_lo, t_hi)] * NC,
                      method="highs")
        assert res.status == 0, res.message
        return res.x

    def com_state(self, pos, vel, rotvec, omega):
        """Centre of mass r_c and v_c, body angular velocity, R from the FMU's outputs."""
        R = Rotation.from_rotvec(rotvec).as_matrix()
        rg = R @ self.rg
        return np.asarray(pos) + rg, np.asarray(vel) + np.cross(omega, rg), R.T @ omega, R

    def mechanical_energy(self, pos, vel, rotvec, omega):
        """Kinetic + gravity potential of the platform (J)."""
        rc, vc, wb, _R = self.com_state(pos, vel, rotvec, omega)
        return 0.5 * self.m * vc @ vc + 0.5 * wb @ (self.I * wb) + self.m * self.g * rc[2]


@pytest.fixture(scope="session")
def robot(params) -> Robot:
    return Robot(params)


def pose(s: Slave):
    """(position, velocity, orientation, angular_velocity) outputs."""
    return s.get("position", 3), s.get("velocity", 3), s.get("orientation", 3), s.get("angular_velocity", 3)


def tilt(s: Slave) -> float:
    return s.s.getReal([s.vr["tilt"]])[0]


# --------------------------------------------------------------------------- family and validity


def test_family_levels_and_names(params):
    family = plant_families()["lcdr_translational"]
    assert list(family.levels) == ["ideal-cable", "motor-cable", "split"]
    assert family.level("split").couplings == LCDR_SPLIT_COUPLINGS
    assert "lcdr" in family.robot_names()
    names = {level: {role: d.name for role, d in family.level(level).definitions(params).items()}
             for level in family.levels}
    assert names == {"ideal-cable": {"plant": "lcdr_ideal_cable"}, "motor-cable": {"plant": "lcdr_motor_cable"},
                     "split": {"drive": "lcdr_split_drive", "arm": "lcdr_split_platform"}}
    # every coupling names a real port of the right size on both sides
    split = family.level("split").definitions(params)
    for src, out, dst, inp in LCDR_SPLIT_COUPLINGS:
        o = next(v for v in split[src].variables if v.name == out and v.causality == "output")
        i = next(v for v in split[dst].variables if v.name == inp and v.causality == "input")
        assert o.size == i.size == NDRV


def test_robot_file_geometry_is_three_parallelograms(robot):
    """Each upper pair leaves the base and reaches the platform at the same offset (a
    parallelogram), on its own spool; the lower cables are radial (no twist about P_m)."""
    A, C = robot.A, robot.C
    assert SPOOLS == ((0, 1), (2, 3), (4, 5), (6,), (7,), (8,))
    for a, b in SPOOLS[:3]:
        np.testing.assert_allclose(A[a] - A[b], C[a] - C[b], atol=1e-15)
        assert np.linalg.norm(A[a] - A[b]) > 0.01
    for j in (6, 7, 8):
        assert abs(A[j][0] * C[j][1] - A[j][1] * C[j][0]) < 1e-15
    assert np.all(C[:, 2] == 0.0) and np.all(A[:6, 2] == 0.0) and np.all(A[6:, 2] < robot.x0[2])


def held_inputs(robot, kind: str) -> dict[str, float]:
    t = robot.statics()
    return {"ideal_cable": vec("tension", t), "motor_cable": vec("motor_torque", robot.kt * robot.loads(t)),
            "split_drive": {**vec("motor_torque", robot.kt * robot.loads(t)), **vec("cable_tension", robot.loads(t))},
            "split_platform": {}}[kind]


@pytest.mark.parametrize("kind", KINDS)
def test_validates_and_simulates(fmus, robot, kind):
    path = fmus[kind]
    assert validate_fmu(str(path)) == []
    res = simulate_fmu(str(path), stop_time=0.2, step_size=1e-3, output_interval=1e-3,
                       start_values=held_inputs(robot, kind))
    assert len(res) == 201
    for name in res.dtype.names:
        assert np.all(np.isfinite(res[name])), name


COMMON_OUTPUTS = {"position": 3, "velocity": 3, "orientation": 3, "tilt": 1, "angular_velocity": 3, "cable_length": 9,
                  "cable_velocity": 9, "cable_tension": 9, "cable_wrench": 6}


@pytest.mark.parametrize("kind", PLATFORMS)
def test_common_outputs(fmus, kind):
    md = read_model_description(str(fmus[kind]))
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    names = lambda n, size: {n} if size == 1 else {f"{n}[{i + 1}]" for i in range(size)}  # noqa: E731
    expected = set().union(*(names(n, size) for n, size in COMMON_OUTPUTS.items()))
    if kind != "ideal_cable":
        expected |= names("spool_tension", NDRV)
    if kind == "motor_cable":
        expected |= names("motor_angle", NDRV) | names("motor_velocity", NDRV)
    assert outputs == expected
    inputs = {v.name.split("[")[0] for v in md.modelVariables if v.causality == "input"}
    assert inputs == {"ideal_cable": {"tension", "disturbance"}, "motor_cable": {"motor_torque", "disturbance"},
                      "split_platform": {"spool_payout", "spool_payout_velocity", "disturbance"}}[kind]


# --------------------------------------------------------------------------- geometry and wrench


def _tumbled(fmus, rng, kind="ideal_cable", ms=150):
    """A slave after a free tumble from x0 (zero tensions, a random spin), so the pose is rotated."""
    omega0, v0 = rng.uniform(-3.0, 3.0, 3), rng.uniform(-0.3, 0.3, 3)
    s = Slave(fmus[kind], {**vec("omega0", omega0), **vec("v0", v0)})
    s.step(ms)
    return s


def test_cable_geometry_and_wrench_match_numpy(fmus, robot, rng):
    """At rotated poses reached by tumbling, cable_length = |A_i − (P + R c_i)|, cable_velocity
    = −u_i·(v_P + ω × R c_i), tilt = angle(R ẑ, ẑ), and cable_wrench = (Σ t_i u_i, Σ (R c_i) ×
    t_i u_i) with a random tension set (one negative: applied and reported as 0)."""
    worst = 0.0
    for _ in range(4):
        s = _tumbled(fmus, rng)
        t = rng.uniform(5.0, 60.0, NC)
        t[rng.integers(NC)] = -3.0
        s.set(vec("tension", t))
        p, v, rv, w = pose(s)
        assert np.linalg.norm(rv) > 0.1  # rotated
        B, R, u, L = robot.frame(p, rv)
        np.testing.assert_allclose(s.get("cable_length", NC), L, rtol=0, atol=1e-13)
        Bd = v + np.cross(w, B - p)
        np.testing.assert_allclose(s.get("cable_velocity", NC), -np.sum(u * Bd, axis=1), rtol=0, atol=1e-12)
        assert tilt(s) == pytest.approx(math.acos(R[2, 2]), abs=1e-12)
        applied = np.maximum(t, 0.0)
        np.testing.assert_array_equal(s.get("cable_tension", NC), applied)
        wrench = robot.structure(p, rv) @ applied
        got = s.get("cable_wrench", 6)
        np.testing.assert_allclose(got, wrench, rtol=0, atol=1e-12)
        worst = max(worst, np.abs(got - wrench).max())
        s.close()
    print(f"\ncable_wrench vs numpy: worst difference {worst:.1e}")


def test_wrench_accelerates_the_body(fmus, robot, rng):
    """From rest, level: after a 10-µs step ω̇ = I⁻¹ M_c and a_P = a_c − ω̇ × r_g, with
    M_c = M_P − r_g × F from the numpy wrench (disturbance at the centre of mass included)."""
    x0 = robot.x0 + np.array([0.03, -0.02, 0.05])
    for _ in range(3):
        t, d = rng.uniform(5.0, 60.0, NC), rng.uniform(-5.0, 5.0, 3)
        s = Slave(fmus["ideal_cable"], {**vec("x0", x0), **vec("tension", t), **vec("disturbance", d)})
        w = robot.structure(x0) @ t
        F, Mc = w[:3], w[3:] - np.cross(robot.rg, w[:3])
        alpha = Mc / robot.I
        a_c = (F + d) / robot.m - np.array([0.0, 0.0, robot.g])
        h = 1e-5
        s.step(1, h)
        _p, v, _rv, om = pose(s)
        np.testing.assert_allclose(om / h, alpha, rtol=1e-3, atol=1e-3)
        np.testing.assert_allclose(v / h, a_c - np.cross(alpha, robot.rg), rtol=1e-3, atol=1e-3)
        s.close()


# --------------------------------------------------------------------------- conservation


def test_free_fall_and_disturbance(fmus, robot):
    """Zero tensions: the centre of mass falls along the exact parabola (RK4 integrates it
    exactly) and the platform does not rotate; a constant disturbance force at the centre of
    mass adds d/m and still no rotation; the cables exert nothing."""
    v0 = np.array([0.2, -0.1, 0.4])
    for d in (np.zeros(3), np.array([3.0, -2.0, 25.0])):
        s = Slave(fmus["ideal_cable"], {**vec("v0", v0), **vec("disturbance", d)})
        acc = d / robot.m - np.array([0.0, 0.0, robot.g])
        for k in range(1, 5):
            s.step(100)
            tk = 0.1 * k
            np.testing.assert_allclose(s.get("position", 3), robot.x0 + v0 * tk + 0.5 * acc * tk**2, rtol=0, atol=1e-12)
            np.testing.assert_allclose(s.get("velocity", 3), v0 + acc * tk, rtol=0, atol=1e-12)
            np.testing.assert_array_equal(s.get("orientation", 3), 0.0)
            np.testing.assert_array_equal(s.get("angular_velocity", 3), 0.0)
        np.testing.assert_array_equal(s.get("cable_wrench", 6), 0.0)
        np.testing.assert_array_equal(s.get("cable_tension", NC), 0.0)
        s.close()


def test_torque_free_rotation_conserves_angular_momentum(fmus, robot):
    """No cable force: the world angular momentum R I ω_b and the rotational energy are
    constant while ω tumbles (distinct moments: the spin about the intermediate axis is
    unstable, a demanding case); the centre of mass moves on the parabola."""
    inertia = np.array([0.006, 0.008, 0.011])
    omega0 = np.array([0.5, 12.0, -0.3])  # near the unstable intermediate axis
    s = Slave(fmus["ideal_cable"], {**vec("omega0", omega0), **vec("inertia", inertia)})
    H0, E0 = inertia * omega0, 0.5 * omega0 @ (inertia * omega0)
    dH, dE, spread = 0.0, 0.0, 0.0
    for k in range(1, 201):
        s.step(5)
        p, v, rv, w = pose(s)
        rc, _vc, wb, R = robot.com_state(p, v, rv, w)
        dH = max(dH, np.abs(R @ (inertia * wb) - H0).max())
        dE = max(dE, abs(0.5 * wb @ (inertia * wb) - E0))
        spread = max(spread, np.abs(wb - omega0).max())
        tk = 5e-3 * k
        np.testing.assert_allclose(rc, robot.x0 + robot.rg - 0.5 * robot.g * tk**2 * np.array([0, 0, 1.0])
                                   + np.cross(omega0, robot.rg) * tk, rtol=0, atol=1e-11)
    s.close()
    print(f"\ntorque-free tumble 1 s: |dH| {dH:.1e} N.m.s of |H| {np.linalg.norm(H0):.3f}, dE {dE:.1e} J of {E0:.3f}")
    assert spread > 6.0  # it tumbles (the body rate changes by more than half)
    assert dH < 1e-9 * np.linalg.norm(H0) and dE < 1e-9 * E0


def test_ideal_cable_conserves_energy(fmus, robot):
    """Constant tensions are conservative (potential Σ t_i L_i): kinetic + m g z_c + Σ t_i L_i,
    computed here from the FMU's pose outputs and numpy lengths, is constant over 2 s."""
    t = robot.statics()
    s = Slave(fmus["ideal_cable"], {**vec("x0", robot.x0 + np.array([0.02, -0.015, 0.01])),
                                    **vec("v0", [0.05, 0.08, -0.04]), **vec("omega0", [0.6, -0.4, 0.8]),
                                    **vec("tension", t)})
    energies, kinetic, rotation = [], [], []
    for _ in range(201):
        p, v, rv, w = pose(s)
        mech = robot.mechanical_energy(p, v, rv, w)
        energies.append(mech + t @ robot.lengths(p, rv))
        kinetic.append(mech - robot.m * robot.g * robot.com_state(p, v, rv, w)[0][2])
        rotation.append(np.linalg.norm(rv))
        s.step(10)
    s.close()
    energies = np.array(energies)
    scale = max(kinetic)
    drift = np.abs(energies - energies[0]).max() / scale
    print(f"\nideal-cable energy drift over 2 s: {drift:.1e} of the peak kinetic energy {scale:.4f} J "
          f"(max rotation {max(rotation):.3f} rad)")
    assert max(rotation) > 0.05
    assert drift < 1e-8, drift


def _free_lengths0(robot, pos):
    return robot.EA * robot.lengths(pos) / (robot.EA + robot.t_min)


def test_motor_cable_conserves_energy_without_damping(fmus, robot):
    """No gravity, pretension 20 N, torques holding a balanced internal-force set (linprog,
    t ≥ 20 N) for 0.3 s; then B_m = 0, damping_time = 0 and constant torques off that set (every
    cable stays taut): platform kinetic + motor kinetic − Σ τ_k θ_k + elastic Σ EA δ_i²/(2λ_i) is
    conserved, less the work W of the cable law's non-conservative part (K = EA/λ varies with
    λ: dE/dt = Σ_i k_t θ̇_k t_i δ_i/(2λ_i), integrated here by the trapezoidal rule; W is checked
    to matter). λ_i = λ0_i − k_t θ_k(i) with λ0_i = EA L_i(x0)/(EA + t_min) from numpy lengths."""
    t_min = 20.0
    balanced = linprog(np.ones(NC), A_eq=robot.structure(robot.x0), b_eq=np.zeros(6), bounds=[(t_min, 200.0)] * NC).x
    tau = robot.kt * robot.loads(balanced)
    s = Slave(fmus["motor_cable"], {**vec("motor_torque", tau), "gravity": 0.0, "t_min": t_min})
    s.step(300)  # settle near the balanced set with the default damping, then switch damping off
    tau = tau + np.array([0.008, -0.008, 0.004, 0.012, -0.004, 0.008])
    s.set({**vec("motor_torque", tau), "motor_damping": 0.0, "damping_time": 0.0, "internal_step": 2.5e-5})
    lam0 = robot.EA * robot.lengths(robot.x0) / (robot.EA + t_min)

    def sample():
        p, v, rv, w = pose(s)
        th, thd = s.get("motor_angle", NDRV), s.get("motor_velocity", NDRV)
        t, L = s.get("cable_tension", NC), s.get("cable_length", NC)
        lam = lam0 - robot.kt * th[robot.drive]
        delta = np.maximum(L - lam, 0.0)
        np.testing.assert_allclose(t, robot.EA * delta / lam, rtol=1e-9, atol=1e-9)  # the cable law
        rc, vc, wb, _R = robot.com_state(p, v, rv, w)
        e = (0.5 * robot.m * vc @ vc + 0.5 * wb @ (robot.I * wb) + 0.5 * robot.Jm * thd @ thd - tau @ th
             + np.sum(robot.EA * delta**2 / (2 * lam)))
        power_nc = np.sum(robot.kt * thd[robot.drive] * t * delta / (2 * lam))
        exchanged = np.abs(robot.kt * thd[robot.drive] * t).sum()
        return e, power_nc, exchanged, t.min()

    h = 1e-4
    rows = [sample()]
    for _ in range(3000):  # 0.3 s
        s.step(1, h)
        rows.append(sample())
    s.close()
    e, pnc, exch, tmin = map(np.array, zip(*rows))
    work = np.r_[0.0, np.cumsum(0.5 * (pnc[1:] + pnc[:-1]) * h)]
    exchanged = np.sum(0.5 * (exch[1:] + exch[:-1]) * h)
    drift = np.abs((e - work) - (e[0] - work[0])).max()
    print(f"\nmotor-cable without damping, 0.3 s: energy drift {drift:.1e} J; non-conservative work "
          f"{np.abs(work).max():.1e} J; energy exchanged cable<->motor {exchanged:.3f} J; min tension {tmin.min():.2f} N")
    assert exchanged > 0.01 and tmin.min() > 0.0  # the drives move the taut cables
    assert drift < 1e-5 * np.abs(work).max()
    assert np.abs(e - e[0]).max() > 10 * drift  # without W the sum is not conserved: the check can fail


# --------------------------------------------------------------------------- pretension, statics, slack


@pytest.mark.parametrize("kind", ["motor_cable", "split_platform"])
def test_pretension_at_x0(fmus, robot, kind):
    for dx in (np.zeros(3), np.array([0.1, -0.05, -0.2])):
        s = Slave(fmus[kind], vec("x0", robot.x0 + dx))
        t = s.get("cable_tension", NC)
        np.testing.assert_allclose(t, robot.t_min, rtol=1e-9)
        np.testing.assert_allclose(s.get("spool_tension", NDRV), robot.loads(t), rtol=1e-14)
        s.close()


def test_ideal_cable_static_tensions_hold(fmus, robot):
    """The least-total-tension set with t ≥ 5 N that balances gravity (scipy linprog on the
    6 × 9 equality) holds the level platform still; 10 % less on one cable does not."""
    t = robot.statics()
    assert np.all(t >= 5.0 - 1e-9)
    for scale, holds in ((1.0, True), (0.9, False)):
        tt = t.copy()
        tt[1] *= scale
        s = Slave(fmus["ideal_cable"], vec("tension", tt))
        s.step(500)
        drift = np.abs(s.get("position", 3) - robot.x0).max()
        tl = tilt(s)
        s.close()
        if holds:
            assert drift < 1e-12 and tl < 1e-12, (drift, tl)
        else:
            assert drift > 1e-3, drift


def _elastic_equilibrium(robot, tau):
    """Numpy statics of the motor-cable plant: the platform pose and motor angles where the
    elastic cable forces balance gravity and each motor's torque balances k_t × its load."""
    lam0 = _free_lengths0(robot, robot.x0)

    def tensions(z):
        p, rv, th = z[:3], z[3:6], z[6:]
        L = robot.lengths(p, rv)
        lam = lam0 - robot.kt * th[robot.drive]
        return robot.EA * np.maximum(L - lam, 0.0) / lam

    def residual(z):
        t = tensions(z)
        w = robot.structure(z[:3], z[3:6]) @ t + robot.gravity_wrench(z[3:6])
        return np.r_[w, tau - robot.kt * robot.loads(t)]

    z0 = np.r_[robot.x0, np.zeros(3), np.zeros(NDRV)]
    z, info, ier, msg = fsolve(residual, z0, full_output=True, xtol=1e-13)
    assert ier == 1 and np.abs(residual(z)).max() < 1e-7, msg
    return z[:3], z[3:6], tensions(z)


def test_motor_cable_holds_with_a_small_tilt(fmus, robot):
    """Torques k_t × (each drive's load) of the linprog tensions hold the platform: it settles
    (6 s) at the numpy elastic equilibrium (scipy fsolve on the 6 wrench and 6 motor equations), with a small tilt — a shared spool cannot give its two cables the different
    tensions of the rigid solution, so the platform turns until the pair's stretches differ."""
    t = robot.statics()
    tau = robot.kt * robot.loads(t)
    p_eq, rv_eq, t_eq = _elastic_equilibrium(robot, tau)
    s = Slave(fmus["motor_cable"], vec("motor_torque", tau))
    drift = 0.0
    for _ in range(60):
        s.step(100)
        drift = max(drift, np.abs(s.get("position", 3) - robot.x0).max())
    p, _v, rv, _w = pose(s)
    tl = tilt(s)
    got_t = s.get("cable_tension", NC)
    s.close()
    R = Rotation.from_rotvec(rv_eq).as_matrix()
    print(f"\nmotor-cable hold: tilt {tl:.2e} rad ({math.degrees(tl):.3f} deg; numpy equilibrium "
          f"{math.acos(R[2, 2]):.2e}), position offset {np.linalg.norm(p - robot.x0) * 1e3:.3f} mm, max drift "
          f"{drift * 1e3:.2f} mm; tensions {np.array2string(got_t, precision=2)} (rigid {np.array2string(t, precision=2)})")
    np.testing.assert_allclose(p, p_eq, rtol=0, atol=1e-6)
    np.testing.assert_allclose(rv, rv_eq, rtol=0, atol=1e-7)
    np.testing.assert_allclose(got_t, t_eq, rtol=0, atol=1e-3)
    assert 1e-4 < tl < 1e-2 and drift < 2e-3


def test_slack_cables_read_zero_and_pull_nothing(fmus, robot):
    """A lower winch and an upper spool paying out fast: the lower cable and both cables of the
    pair go slack, read exactly 0 (their drive loads too), and the wrench is the numpy wrench
    of the remaining tensions; stepping goes on."""
    t = robot.statics()
    tau = robot.kt * robot.loads(t)
    tau[1], tau[4] = -0.3, -0.3  # spool of cables 2-3, winch of cable 7 (0-based 2, 3, 7)
    s = Slave(fmus["motor_cable"], vec("motor_torque", tau))
    for _ in range(2):
        s.step(100)
        tt = s.get("cable_tension", NC)
        assert tt[2] == tt[3] == tt[7] == 0.0 and np.all(tt >= 0.0)
        assert np.count_nonzero(tt) >= 3
        np.testing.assert_array_equal(s.get("spool_tension", NDRV)[[1, 4]], 0.0)
        p, _v, rv, _w = pose(s)
        np.testing.assert_allclose(s.get("cable_wrench", 6), robot.structure(p, rv) @ tt, rtol=0, atol=1e-10)
        assert np.all(np.isfinite(p))
    assert s.get("motor_velocity", NDRV)[1] < -100.0
    s.close()


# --------------------------------------------------------------------------- integration and split


def _settled_ripple(fmus, robot, n_ms=500):
    """A motor-cable slave near its hold (1 s at 1e-5 s from x0) and rippled torques: every
    cable stays taut (≥ 6 N), so the comparison is smooth."""
    t = robot.statics(t_lo=20.0)
    tau = robot.kt * robot.loads(t)
    s = Slave(fmus["motor_cable"], {**vec("motor_torque", tau), "internal_step": 1e-5, "motor_damping": 5e-3})
    s.step(1000)
    s.set({"motor_damping": 1e-4})
    k = np.arange(n_ms)[:, None] * 1e-3
    fade = np.sin(np.pi * np.minimum(k / 0.1, 0.5)) ** 2
    ripple = 0.02 * np.sin(2 * np.pi * np.array([3.0, 4.0, 5.0, 3.5, 4.5, 2.5]) * k + np.arange(NDRV))
    return s, tau + fade * ripple


def test_motor_cable_internal_step_is_accurate(fmus, robot):
    """RK4 at the default 1-ms substep against the same FMU (same start state) at 1e-5 s over
    0.5 s of rippled torques: bounds are 3x the errors measured when the step was chosen
    (position 1.15e-9 m, orientation 1.64e-8 rad, tension 2.42e-4 N, motor angle 2.65e-7 rad);
    halving the substep cuts them >= 10x (order 4)."""
    s, torques = _settled_ripple(fmus, robot)
    start, t_start = s.s.getFMUstate(), s.t

    def run(h):
        s.s.setFMUstate(start)
        s.t = t_start
        s.set({"internal_step": h})
        rows = []
        for tau in torques:
            s.set(vec("motor_torque", tau))
            s.step(1, 1e-3)
            rows.append(np.r_[s.get("position", 3), s.get("orientation", 3), s.get("cable_tension", NC),
                              s.get("motor_angle", NDRV)])
        return np.array(rows)

    ref, default, half = run(1e-5), run(1e-3), run(5e-4)
    s.s.freeFMUstate(start)
    s.close()
    err = [np.abs(r - ref) for r in (default, half)]
    parts = [slice(0, 3), slice(3, 6), slice(6, 15), slice(15, 21)]
    e1, e2 = ([e[:, sl].max() for sl in parts] for e in err)
    print(f"\nmotor-cable RK4 1 ms vs 1e-5 s over 0.5 s: position {e1[0]:.2e} m, orientation {e1[1]:.2e} rad, "
          f"tension {e1[2]:.2e} N, motor angle {e1[3]:.2e} rad; 0.5 ms: {e2[0]:.2e}, {e2[1]:.2e}, {e2[2]:.2e}, "
          f"{e2[3]:.2e}; motion {np.abs(ref[:, :3] - ref[0, :3]).max():.1e} m, tensions "
          f"{ref[:, 6:15].min():.1f}-{ref[:, 6:15].max():.1f} N")
    assert ref[:, 6:15].min() > 1.0 and np.abs(ref[:, :3] - ref[0, :3]).max() > 3e-3
    for a, b, bound in zip(e1, e2, (1.15e-9, 1.64e-8, 2.42e-4, 2.65e-7)):
        assert a < 3 * bound and b < a / 10


def _split_run(fmus, torques, dt: float) -> np.ndarray:
    """Jacobi by hand: at each communication time both FMUs get the other's outputs at that
    time, then both step by dt."""
    drive, arm = Slave(fmus["split_drive"]), Slave(fmus["split_platform"])
    per_ms = round(1e-3 / dt)
    rows = [np.r_[arm.get("position", 3), arm.get("orientation", 3)]]
    for tau in torques:
        for _ in range(per_ms):
            arm.set({**vec("spool_payout", drive.get("cable_payout", NDRV)),
                     **vec("spool_payout_velocity", drive.get("cable_payout_velocity", NDRV))})
            drive.set({**vec("cable_tension", arm.get("spool_tension", NDRV)), **vec("motor_torque", tau)})
            drive.step(1, dt)
            arm.step(1, dt)
        rows.append(np.r_[arm.get("position", 3), arm.get("orientation", 3)])
    drive.close()
    arm.close()
    return np.array(rows)


def test_split_pair_converges_to_motor_cable(fmus, robot):
    """The Jacobi-coupled drive + platform (LCDR couplings: one payout per drive, the drive's
    load the pair sum) against the motor-cable FMU on the same torques: first order in the
    communication step."""
    t = robot.statics(t_lo=20.0)
    k = np.arange(200)[:, None] * 1e-3
    torques = robot.kt * robot.loads(t) * np.minimum(1.0, 0.4 + 6.0 * k) + 0.01 * np.sin(2 * np.pi * 4.0 * k
                                                                                           + np.arange(NDRV))
    s = Slave(fmus["motor_cable"])
    mono = [np.r_[s.get("position", 3), s.get("orientation", 3)]]
    for tau in torques:
        s.set(vec("motor_torque", tau))
        s.step(1, 1e-3)
        mono.append(np.r_[s.get("position", 3), s.get("orientation", 3)])
    s.close()
    mono = np.array(mono)
    errors = [np.abs(_split_run(fmus, torques, dt) - mono).max(axis=0) for dt in (2.5e-4, 1.25e-4)]
    motion = np.abs(mono - mono[0]).max(axis=0)
    e = [err[:3].max() for err in errors]
    ratio = e[0] / e[1]
    print(f"\nsplit vs motor-cable over 0.2 s, max |position difference| (motion {motion[:3].max():.1e} m): "
          f"{e[0]:.2e} at 0.25 ms, {e[1]:.2e} at 0.125 ms (ratio {ratio:.2f}); orientation "
          f"{errors[0][3:].max():.1e}, {errors[1][3:].max():.1e} rad (motion {motion[3:].max():.1e})")
    assert motion[:3].max() > 3e-3
    assert e[1] < 0.5 * motion[:3].max() and errors[1][3:].max() < 0.2 * motion[3:].max()
    assert 1.5 < ratio < 2.6


# --------------------------------------------------------------------------- errors


def test_errors_are_reported(fmus, robot, capfd):
    fails_with(capfd, "mass must be > 0", lambda: Slave(fmus["ideal_cable"], {"mass": 0.0}))
    fails_with(capfd, "inertia must be > 0", lambda: Slave(fmus["motor_cable"], {"inertia[2]": -1.0}))
    s = Slave(fmus["split_platform"])
    s.set({"mass": -2.0})  # tunable: refused at the next step
    fails_with(capfd, "mass must be > 0", lambda: s.step())
    s.close()
    # a cable of zero length: attachment 8 on its anchor
    x0 = robot.A[7] - robot.C[7]
    assert np.linalg.norm(robot.A - (x0 + robot.C), axis=1)[7] < 1e-12
    for kind in PLATFORMS:
        fails_with(capfd, "cable 8 has zero length", lambda: Slave(fmus[kind], vec("x0", x0)))
    for kind, name in (("ideal_cable", "tension[3]"), ("ideal_cable", "disturbance[2]"),
                       ("motor_cable", "motor_torque[4]"), ("motor_cable", "disturbance[3]"),
                       ("split_platform", "spool_payout[1]"), ("split_platform", "disturbance[1]")):
        s = Slave(fmus[kind])
        s.set({name: math.nan})
        fails_with(capfd, "not finite", lambda: s.step())
        s.close()
    # a free length <= 0: drive 2 winds in more than the whole cable (both of its cables)
    s = Slave(fmus["split_platform"])
    s.set(vec("spool_payout", [0.0, -5.0, 0.0, 0.0, 0.0, 0.0]))
    fails_with(capfd, "cable 3: free length", lambda: s.step())
    s.close()
