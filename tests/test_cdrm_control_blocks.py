"""The shared cable-robot blocks on the CDRM: the tension allocator ("tension_allocator") and
the driving-space motor loop ("motor_loop", paper Eq. 46-52), alone and closed around the
motor-cable plant FMU."""

import numpy as np
import pytest

import cdrm_cosim.cable  # noqa: F401  (registers the block types)
from cdrm_cosim.blocks.base import Block, Port
from cdrm_cosim.cable.allocator import TensionAllocator
from cdrm_cosim.cable.motor_loop import MotorLoop
from cdrm_cosim.blocks.fmu_block import FmuBlock
from cdrm_cosim.blocks.python_block import BLOCK_TYPES
from plant_models.datafiles import ConfigError, from_table
from cdrm_cosim.orchestrator.schedule import Connection
from cdrm_cosim.orchestrator.simulation import Event, Simulation
from plant_models.export import ensure_fmu

MOTOR_PERIOD_NS = 250_000  # 4 kHz motor loop; the FMU steps at the same period (see _closed_loop)


def _allocator(**params) -> TensionAllocator:
    block = TensionAllocator("alloc", 1_000_000, TensionAllocator.Parameters(robot="cdrm8", **params))
    block.initialize(0.0)
    return block


def _allocate(block, q, qd, tau):
    block.inputs["q"][:], block.inputs["qd"][:], block.inputs["tau"][:] = q, qd, tau
    block.step(0.0, 1e-3)
    return {name: value.copy() for name, value in block.outputs.items()}


# --- allocator ------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["recursive", "qp", "lp"])
def test_allocator_tensions_reproduce_torque_by_wrench_route(cdrm8, rng, method):
    """The block's tensions, mapped back by the paper's wrench route with the same cable motion
    (hole friction included), give the demanded τ; they stay within [t_min, t_max]."""
    block = _allocator(method=method)
    for _ in range(5):
        q = rng.uniform(-0.3, 0.3, 8)
        qd = rng.uniform(-0.5, 0.5, 8)
        tau = cdrm8.inverse_dynamics(q, qd, rng.uniform(-1.0, 1.0, 8))
        out = _allocate(block, q, qd, tau)
        assert out["infeasible"][0] == 0 and out["failed_cable"][0] == 0
        tension = out["tension"]
        torque = cdrm8.cable_torques(q, tension, cdrm8.cable_velocities(q, qd))
        np.testing.assert_allclose(torque, tau, rtol=0, atol=1e-9)
        assert tension.min() >= cdrm8.t_min - 1e-9 and tension.max() <= cdrm8.t_max + 1e-9
        # friction matters here, so the route check would fail with the frictionless map
        assert np.abs(cdrm8.cable_torques(q, tension) - tau).max() > 1e-6


def test_allocator_without_friction_uses_the_frictionless_map(cdrm8, rng):
    block = _allocator(friction=False)
    q, qd = rng.uniform(-0.3, 0.3, 8), rng.uniform(-0.5, 0.5, 8)
    tau = cdrm8.inverse_dynamics(q, qd, np.zeros(8))
    tension = _allocate(block, q, qd, tau)["tension"]
    np.testing.assert_allclose(cdrm8.cable_torques(q, tension), tau, rtol=0, atol=1e-9)


@pytest.mark.parametrize("method", ["recursive", "qp", "lp"])
def test_allocator_infeasible_steps_are_flagged_counted_and_handled(cdrm8, method):
    q0 = np.zeros(8)
    gravity = cdrm8.inverse_dynamics(q0, q0, q0)
    feasible = cdrm8.allocate(q0, gravity, q0, method).tension
    huge = 100 * gravity  # far beyond what t_max = 400 N can hold
    raw = cdrm8.allocate(q0, huge, q0, method)
    assert raw.status == "infeasible"
    expected_cable = int(np.argmax(np.maximum(cdrm8.t_min - raw.tension, raw.tension - cdrm8.t_max))) + 1
    policies = {
        "best_effort": np.clip(raw.tension, cdrm8.t_min, cdrm8.t_max),
        "hold": feasible,
        "raw": raw.tension,
    }
    for policy, expected in policies.items():
        block = _allocator(method=method, policy=policy)
        out = _allocate(block, q0, q0, gravity)
        assert out["infeasible"][0] == 0 and out["infeasible_count"][0] == 0
        counts = []
        for _ in range(3):
            out = _allocate(block, q0, q0, huge)
            assert out["infeasible"][0] == 1, policy
            assert out["failed_cable"][0] == expected_cable >= 1, policy
            np.testing.assert_allclose(out["tension"], expected, rtol=0, atol=1e-9, err_msg=policy)
            counts.append(out["infeasible_count"][0])
        assert counts == [1, 2, 3], policy
        out = _allocate(block, q0, q0, gravity)  # feasible again: flag cleared, count kept
        assert out["infeasible"][0] == 0 and out["failed_cable"][0] == 0 and out["infeasible_count"][0] == 3
        np.testing.assert_allclose(out["tension"], feasible, rtol=0, atol=1e-9)
    # "hold" before any feasible step falls back to best effort (never leaves [t_min, t_max])
    block = _allocator(method=method, policy="hold")
    out = _allocate(block, q0, q0, huge)
    np.testing.assert_allclose(out["tension"], policies["best_effort"], rtol=0, atol=1e-9)


def test_control_blocks_registered_and_parameters_checked(tmp_path):
    assert BLOCK_TYPES["tension_allocator"] is TensionAllocator
    assert BLOCK_TYPES["motor_loop"] is MotorLoop
    file = tmp_path / "x.toml"
    for cls, table, key in [
        (TensionAllocator, {"policy": "zero"}, "policy"),
        (TensionAllocator, {"method": "greedy"}, "method"),
        (TensionAllocator, {"robot": "no_such_robot"}, "robot"),
        (TensionAllocator, {"robot": None}, "robot"),
        (MotorLoop, {"q0": [0.0, 0.1]}, "q0"),
        (MotorLoop, {"K_m": [0.01, 0.02]}, "K_m"),
        (MotorLoop, {"Lambda_m": [0.0]}, "Lambda_m"),
        (MotorLoop, {"tension_rate": "exact"}, "tension_rate"),
    ]:
        table = {"robot": "cdrm8", **table}
        if table["robot"] is None:
            del table["robot"]
        with pytest.raises(ConfigError) as err:
            from_table(cls.Parameters, table, file, "blocks.b.params")
        assert f"blocks.b.params.{key}:" in str(err.value)
    params = from_table(MotorLoop.Parameters, {"robot": "cdrm8", "K_m": [0.01] * 12, "q0": [0.1] * 8}, file)
    assert params.K_m == (0.01,) * 12


# --- motor loop alone -----------------------------------------------------------------------------
def test_motor_loop_steady_state_outputs_tension_feedforward(cdrm8, rng):
    """Motors exactly at θ_m,d, all velocities zero: τ_m = k_t t_d, bit for bit the feed-forward
    (for several steps, so the finite-difference θ̈_m,r is exercised too)."""
    q0 = rng.uniform(-0.1, 0.1, 8)
    block = MotorLoop("ml", MOTOR_PERIOD_NS, MotorLoop.Parameters(robot="cdrm8", q0=tuple(q0), Lambda_m=(150.0,), K_m=(0.02,)))
    block.initialize(0.0)
    k_t = cdrm8.params.drive.drum_radius / cdrm8.params.drive.gear_ratio
    q_d = q0 + rng.uniform(-0.2, 0.2, 8)
    t_d = rng.uniform(20.0, 150.0, 12)
    block.inputs["tension_desired"][:] = t_d
    block.inputs["q_desired"][:] = q_d
    block.inputs["motor_angle"][:] = block.desired_motor_angle(t_d, q_d)
    for k in range(3):
        block.step(k * 2.5e-4, 2.5e-4)
        np.testing.assert_array_equal(block.outputs["motor_torque"], k_t * t_d)
        np.testing.assert_array_equal(block.outputs["motor_angle_error"], 0.0)
    # independent check of θ_m,d: the plant's cable law t = K (L − λ), λ = λ0 − k_t θ, K = EA/λ
    ea, t_min = cdrm8.params.cable.axial_stiffness, cdrm8.t_min
    lambda0 = ea * cdrm8.cable_lengths(q0) / (ea + t_min)
    free = lambda0 - k_t * block.inputs["motor_angle"]
    np.testing.assert_allclose(ea / free * (cdrm8.cable_lengths(q_d) - free), t_d, rtol=1e-9)
    # a motor one milliradian behind (wound out) is pushed forward (wound in): τ_m > k_t t_d
    block.inputs["motor_angle"][0] -= 1e-3
    block.step(1e-3, 2.5e-4)
    assert block.outputs["motor_torque"][0] > k_t * t_d[0]
    np.testing.assert_allclose(block.outputs["motor_torque"][1:], k_t * t_d[1:], rtol=1e-12)


@pytest.mark.parametrize("tension_rate", ["neglect", "difference"])
def test_motor_loop_desired_motor_rate_matches_numerical_derivative(cdrm8, rng, tension_rate):
    """Motors exactly on a moving desired trajectory (θ_m = θ_m,d(t), θ̇_m = dθ_m,d/dt by central
    differences of the block's θ_m,d): the block's analytic θ̇_m,d (−J_L(q_d)q̇_d/k_t, plus the
    t_d-ramp term when tension_rate = "difference") gives s_m ≈ 0, so τ_m is the feed-forward
    k_t t_d + Ĵ_m θ̈_m,r + B̂_m θ̇_m; a stiff K_m = 0.03 makes any rate error visible."""
    dt = 2.5e-4
    block = MotorLoop("ml", MOTOR_PERIOD_NS, MotorLoop.Parameters(robot="cdrm8", K_m=(0.03,), tension_rate=tension_rate))
    block.initialize(0.0)
    drive = cdrm8.params.drive
    k_t = drive.drum_radius / drive.gear_ratio
    amplitude, omega = rng.uniform(-0.3, 0.3, 8), 2 * np.pi * rng.uniform(0.5, 2.0, 8)
    base, slope = rng.uniform(30.0, 60.0, 12), rng.uniform(-100.0, 100.0, 12)  # N, N/s
    ramp = tension_rate == "difference"

    def desired(t):
        return amplitude * np.sin(omega * t), amplitude * omega * np.cos(omega * t), base + (slope * t if ramp else 0.0)

    def angle(t):
        q, _, tension = desired(t)
        return block.desired_motor_angle(tension, q)

    h = 1e-6
    previous_velocity = None
    for k in range(6):
        t = 0.01 + k * dt
        q, qd, tension = desired(t)
        velocity = (angle(t + h) - angle(t - h)) / (2 * h)
        block.inputs["tension_desired"][:] = tension
        block.inputs["q_desired"][:], block.inputs["qd_desired"][:] = q, qd
        block.inputs["motor_angle"][:], block.inputs["motor_velocity"][:] = angle(t), velocity
        block.step(t, dt)
        np.testing.assert_allclose(block.outputs["motor_angle_error"], 0.0, atol=1e-12)
        if k >= 2:  # θ̈_m,r = 0 at the first step; the t_d rate starts at the second
            acceleration = (velocity - previous_velocity) / dt
            expected = k_t * tension + drive.motor_inertia * acceleration + drive.motor_damping * velocity
            np.testing.assert_allclose(block.outputs["motor_torque"], expected, rtol=0, atol=1e-6)
        previous_velocity = velocity
    assert np.abs(velocity).max() > 1.0  # the motion is not trivial (rad/s)


def test_motor_loop_saturates_at_motor_torque_max(cdrm8):
    block = MotorLoop("ml", MOTOR_PERIOD_NS, MotorLoop.Parameters(robot="cdrm8"))
    block.initialize(0.0)
    block.inputs["tension_desired"][:] = 30.0
    block.inputs["motor_angle"][:6] = 50.0  # far wound in → full unwinding torque
    block.inputs["motor_angle"][6:] = -50.0
    block.step(0.0, 2.5e-4)
    tau_max = cdrm8.params.drive.motor_torque_max
    np.testing.assert_array_equal(block.outputs["motor_torque"], [-tau_max] * 6 + [tau_max] * 6)


# --- closed around the motor-cable plant FMU ------------------------------------------------------
class _Hold(Block):
    """Constant outputs (changed by events through set_parameter)."""

    def __init__(self, name, period_ns, values):
        super().__init__(name, period_ns)
        self.allocate_ports((), tuple(Port(k, len(v)) for k, v in values.items()))
        for k, v in values.items():
            self.outputs[k][:] = v

    def step(self, t, dt):
        pass

    def set_parameter(self, name, value):
        self.outputs[name][:] = value


@pytest.fixture(scope="module")
def motor_cable_fmu(tmp_path_factory):
    return ensure_fmu("cdrm8", "motor-cable", tmp_path_factory.mktemp("fmus"))["plant"]


def _closed_loop(fmu, t_d, end_s, events=(), **params):
    """Held t_d and q_d = q0 = 0 → motor loop (4 kHz) → motor-cable FMU (0.25 ms steps: the
    torque changes every motor-loop step, and 0.25 ms < the FMU's 0.5 ms internal step, so one
    RK4 substep per doStep). Returns time, q, cable tension, motor torque."""
    source = _Hold("ref", MOTOR_PERIOD_NS, {"tension": t_d, "q": np.zeros(8), "qd": np.zeros(8)})
    loop = MotorLoop("ml", MOTOR_PERIOD_NS, MotorLoop.Parameters(robot="cdrm8", **params))
    plant = FmuBlock("plant", MOTOR_PERIOD_NS, fmu)
    wires = [("ref", "tension", "ml", "tension_desired"), ("ref", "q", "ml", "q_desired"),
             ("ref", "qd", "ml", "qd_desired"), ("plant", "motor_angle", "ml", "motor_angle"),
             ("plant", "motor_velocity", "ml", "motor_velocity"), ("ml", "motor_torque", "plant", "motor_torque")]
    sim = Simulation([source, loop, plant], [Connection(*w) for w in wires], list(events))
    log = []

    class Recorder:
        def observe(self, t_ns):
            log.append((t_ns * 1e-9, sim.signal("plant", "q").copy(), sim.signal("plant", "cable_tension").copy(),
                        sim.signal("ml", "motor_torque").copy()))

    sim.setup(0.0)
    try:
        sim.run(int(round(end_s * 1e9)), [Recorder()])
    finally:
        sim.terminate()
    return tuple(np.array([entry[i] for entry in log]) for i in range(4))


def _gravity_tensions(robot):
    q0 = np.zeros(8)
    result = robot.allocate(q0, robot.inverse_dynamics(q0, q0, q0))
    assert result.ok
    return result.tension


def test_motor_loop_holds_home_pose_on_motor_cable_plant(cdrm8, motor_cable_fmu):
    """t_d = gravity tensions at q0, q_d = q0: the plant starts with every cable at t_min
    (θ_m = 0), the motors wind to θ_m,d and hold the pose.

    Bound on q: if the motors did not move, the arm would sag to the static deflection
    K_q⁻¹ G(q0) with K_q = J_Lᵀ diag(K) J_L (0.0132 rad at joint 1); the loop (Λ_m = 200 1/s)
    winds the motors in within ≈ 4/Λ_m = 20 ms, so the sag stays well under half of that:
    |q − q0| < 6.6e-3 rad over the second (measured 1.8e-3). The remaining lightly damped arm
    oscillation on the stiff cables decays (cable damping, hole friction): |q| < 1e-3 rad and
    tensions within 3 % of t_d from 0.5 s on (measured 4.5e-4 rad, 2.2 %), 1 % at 1 s (0.5 %)."""
    t_d = _gravity_tensions(cdrm8)
    t, q, tension, torque = _closed_loop(motor_cable_fmu, t_d, 1.0)
    q0 = np.zeros(8)
    length0 = cdrm8.cable_lengths(q0)
    ea = cdrm8.params.cable.axial_stiffness
    stiffness = ea / (ea * length0 / (ea + cdrm8.t_min))
    jac = cdrm8.cable_jacobian(q0)
    sag = np.abs(np.linalg.solve(jac.T @ (stiffness[:, None] * jac), cdrm8.inverse_dynamics(q0, q0, q0))).max()
    assert 0.01 < sag < 0.02
    np.testing.assert_allclose(tension[0], cdrm8.t_min, rtol=1e-9)  # the plant's pretension
    assert np.abs(q).max() < sag / 2
    late = t >= 0.5
    assert np.abs(q[late]).max() < 1e-3
    assert np.abs(tension[late] / t_d - 1).max() < 0.03
    assert np.abs(tension[-1] / t_d - 1).max() < 0.01
    assert np.abs(torque).max() < cdrm8.params.drive.motor_torque_max  # never saturated


def test_motor_loop_tension_step_on_motor_cable_plant(cdrm8, motor_cable_fmu):
    """+10 N on t_d at t = 0.2 s, compared with the same run without the step (the difference
    removes the start-up transient of the pretensioned plant).

    (a) +10 N on all three cables of joint 4 (at home a torque-free, internal-force change): the
        plant tensions follow, settling time (to ±0.3 N) 4/Λ_m = 20 ms, measured ≈ 22 ms with
        Λ_m = 200 1/s, K_m = 0.01 N·m·s/rad; other cables unchanged; the arm does not move.
    (b) +10 N on cable 4_1 alone: that is not torque-free, the arm deflects (≈ 0.01 rad) until
        the cables balance again; with stiff motors the quasi-static outcome at home is the
        null-space part, +10/3 N on each of joint 4's cables (linearised K_q; geometric
        stiffness splits it 3.1 / 3.4 / 3.4 N in the plant, with a decaying arm oscillation of
        ±0.3 N): the mean over the last 50 ms checked to 0.5 N, the sum (10 N) to 0.3 N.
    """
    t_d = _gravity_tensions(cdrm8)
    end = 0.35
    t, q_base, tension_base, _ = _closed_loop(motor_cable_fmu, t_d, end)
    joint4 = [9, 10, 11]
    for cables in (joint4, [9]):
        stepped = t_d.copy()
        stepped[cables] += 10.0
        _, q, tension, torque = _closed_loop(
            motor_cable_fmu, t_d, end, [Event(200_000_000, "ref", "tension", tuple(stepped))]
        )
        change = tension - tension_base
        before, settled = t < 0.2, t >= 0.2 + 0.03
        assert np.abs(change[before]).max() < 1e-9
        if cables == joint4:
            np.testing.assert_allclose(change[settled][:, joint4], 10.0, atol=0.3)
            assert np.abs(np.delete(change, joint4, axis=1)).max() < 0.05
            assert np.abs(q - q_base).max() < 1e-4
            i = np.searchsorted(t, 0.2 + 0.005)  # first order with rate Λ_m: 63 % after 5 ms
            assert 5.0 < change[i, 9] < 9.0
        else:
            window = change[t >= end - 0.05][:, joint4]  # the arm's oscillation averaged out
            np.testing.assert_allclose(window.mean(axis=0), 10.0 / 3.0, atol=0.5)
            np.testing.assert_allclose(window.sum(axis=1), 10.0, atol=0.3)
            assert 0.005 < np.abs(q - q_base).max() < 0.02
        assert np.abs(torque).max() < cdrm8.params.drive.motor_torque_max
