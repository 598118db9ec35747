"""The KNTU family's blocks and the shared tension loop, each against a hand computation:
the adaptive law (Eq. 9-18), the internal forces (in the null space of Ĵᵀ, producing f), the
kinematic adaptation against finite differences of Ĵᵀ(b)Q in b, and the lag compensator
against its Tustin difference equation written out."""

import numpy as np
import pytest

from cdrm_cosim.cable.tension_loop import TensionLoop
from cdrm_cosim.families.kntu.adaptive import KntuAdaptiveController
from cdrm_cosim.families.kntu.internal_force import KntuInternalForce
from cdrm_cosim.families.kntu.kinematic_adaptation import KntuKinematicAdaptation
from cdrm_cosim.family import load_model

DT = 1e-3


def _block(cls, **params):
    block = cls("b", int(DT * 1e9), cls.Parameters(**params))
    block.initialize(0.0)
    return block


def _set(block, **inputs):
    for name, value in inputs.items():
        block.inputs[name][:] = value


@pytest.fixture(scope="module")
def kntu():
    return load_model("kntu")


def test_adaptive_law_by_hand(kntu, rng):
    lam, kd, gamma = np.array([4.0, 5.0, 6.0]), np.array([300.0, 400.0, 5.0]), np.array([2.0, 0.5])
    block = _block(KntuAdaptiveController, Lambda=tuple(lam), K_D=tuple(kd), Gamma=tuple(gamma))
    a = kntu.dynamic_parameters.copy()
    g = kntu.params.geometry.gravity
    for _ in range(3):
        x, xd, x_d, xd_d, xdd_d = (rng.normal(0.0, 0.1, 3) for _ in range(5))
        _set(block, x=x, xd=xd, x_desired=x_d, xd_desired=xd_d, xdd_desired=xdd_d)
        block.step(0.0, DT)
        sliding = (xd - xd_d) + lam * (x - x_d)
        xdd_r = xdd_d - lam * (xd - xd_d)
        wrench = np.diag([a[0], a[0], a[1]]) @ xdd_r + np.array([0.0, a[0] * g, 0.0]) - kd * sliding
        np.testing.assert_allclose(block.outputs["sliding"], sliding, atol=1e-12)
        np.testing.assert_allclose(block.outputs["wrench"], wrench, atol=1e-10)
        np.testing.assert_allclose(block.outputs["a_hat"], a, atol=1e-12)  # the estimate this step used
        y_d = np.array([[xdd_r[0], 0.0], [xdd_r[1] + g, 0.0], [0.0, xdd_r[2]]])
        a = a - DT * gamma * (y_d.T @ sliding)


def test_internal_forces_produce_the_wrench_and_lie_in_the_null_space(kntu, rng):
    block = _block(KntuInternalForce)
    for _ in range(5):
        x = np.array([rng.uniform(-0.05, 0.25), rng.uniform(-0.05, 0.05), rng.uniform(-0.35, 0.35)])
        lengths = kntu.cable_lengths(x) + rng.normal(0.0, 1e-3, 4)  # measured: the block's Ĵ uses them
        b_hat = kntu.kinematic_parameters + rng.normal(0.0, 2e-3, 5)
        wrench = kntu.inverse_dynamics(x, np.zeros(3), rng.normal(0.0, 0.3, 3))
        _set(block, wrench=wrench, x=x, cable_length=lengths, b_hat=b_hat)
        block.step(0.0, DT)
        jacobian_t = kntu.jacobian_transpose(x, lengths, b_hat)
        assert block.outputs["infeasible"][0] == 0
        np.testing.assert_allclose(-jacobian_t @ block.outputs["tension"], wrench, atol=1e-9)
        np.testing.assert_allclose(jacobian_t @ block.outputs["internal"], 0.0, atol=1e-9)
        assert block.outputs["tension"].min() >= kntu.t_min - 1e-9
        # the rest is the minimum-norm solution (Eq. 13)
        np.testing.assert_allclose(block.outputs["tension"] - block.outputs["internal"],
                                   np.linalg.pinv(-jacobian_t) @ wrench, atol=1e-9)
    _set(block, wrench=np.array([0.0, -5000.0, 0.0]), x=np.zeros(3), cable_length=kntu.cable_lengths(np.zeros(3)),
         b_hat=kntu.kinematic_parameters)
    block.step(0.0, DT)
    assert block.outputs["infeasible"][0] == 1 and block.outputs["infeasible_count"][0] == 1
    assert block.outputs["tension"].min() >= kntu.t_min  # best effort: clipped into the bounds


def test_kinematic_adaptation_follows_the_gradient_of_the_internal_wrench(kntu, rng):
    gamma = np.array([1e-3, 2e-3, 3e-3, 4e-3, 5e-3])
    block = _block(KntuKinematicAdaptation, Gamma=tuple(gamma))
    x = np.array([0.1, 0.02, 0.2])
    lengths, internal, sliding = kntu.cable_lengths(x), rng.uniform(5.0, 30.0, 4), rng.normal(0.0, 0.1, 3)
    b = kntu.kinematic_parameters
    step = 1e-6  # Y_K by central differences of Ĵᵀ(b)Q in each entry of b: an independent route
    y_k = np.column_stack([(kntu.jacobian_transpose(x, lengths, b + step * e) - kntu.jacobian_transpose(x, lengths, b - step * e))
                           @ internal / (2 * step) for e in np.eye(5)])
    _set(block, sliding=sliding, x=x, cable_length=lengths, internal=internal)
    assert np.array_equal(block.outputs["b_hat"], b)  # b̂(0) = the nominal b, published before the first step
    block.step(0.0, DT)
    np.testing.assert_allclose(block.outputs["b_hat"], b - DT * gamma * (y_k.T @ sliding), rtol=0, atol=1e-12)
    frozen = _block(KntuKinematicAdaptation, adapt=False)
    _set(frozen, sliding=sliding, x=x, cable_length=lengths, internal=internal)
    frozen.step(0.0, DT)
    assert np.array_equal(frozen.outputs["b_hat"], b)


def test_tension_loop_is_the_tustin_lag_plus_feed_forward_and_damping(rng):
    gain, time_constant, ratio, damping = 0.02, 0.05, 8.0, 3e-3
    block = _block(TensionLoop, robot="kntu", gain=gain, lag_time=time_constant, lag_ratio=ratio, damping=damping)
    k_t = load_model("kntu").drive.cable_per_motor_angle
    w = 2.0 / DT  # Tustin: s = w (z − 1)/(z + 1)
    b0, b1 = gain * (time_constant * w + 1.0), gain * (1.0 - time_constant * w)
    a0, a1 = ratio * time_constant * w + 1.0, 1.0 - ratio * time_constant * w
    lag, error_previous = 0.0, 0.0
    for _ in range(50):
        desired, measured, velocity = rng.uniform(20.0, 60.0, 4), rng.uniform(20.0, 60.0, 4), rng.normal(0.0, 10.0, 4)
        _set(block, tension_desired=desired, tension_measured=measured, motor_velocity=velocity)
        block.step(0.0, DT)
        error = desired - measured
        lag = (b0 * error + b1 * error_previous - a1 * lag) / a0
        error_previous = error
        expected = np.clip(k_t * desired + lag - damping * velocity, -3.0, 3.0)
        np.testing.assert_allclose(block.outputs["motor_torque"], expected, atol=1e-12)
