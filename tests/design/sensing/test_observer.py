"""The LTV Kalman observer of eqs. (30)-(32) on simulated accelerometer data."""

import numpy as np
import pytest
from scipy.linalg import expm

from aff.design.sensing.observer import STATES, AccelerationObserver, input_matrix, system_matrix
from aff.models.kinematics import rotation_zyx
from aff.models.sensors.accelerometers import GRAVITY, AccelerometerArray, estimation_matrix
from aff.models.sensors.rigid_motion import RigidMotion
from aff.models.sensors.suites import load_suite

H = 0.02
LEVERS = load_suite("ads").levers


def _block(name):
    index = STATES.index(name)
    return slice(3 * index, 3 * index + 3)


def run(motion, duration, state=None, delay=0, seed=0):
    """Feed the observer the sensor model's readings of ``motion``; return truths and estimates."""
    t = np.arange(0.0, duration, H)
    truth = motion.sample(t)
    rng = np.random.default_rng(seed)
    bias = rng.normal(0.0, 0.02, (len(LEVERS), 3))
    sensors = AccelerometerArray(LEVERS, bias=bias, noise_std=0.01, delay_samples=delay,
                                 seed=seed + 1)
    observer = AccelerationObserver(LEVERS, H, state=state)
    estimates, gravity = [], []
    previous = None
    for k in range(len(t)):
        reading = sensors.read(truth["v_dot"][k], truth["alpha"][k], truth["omega"][k],
                               truth["v"][k], truth["Theta"][k])
        if np.any(np.isnan(reading)):
            reading = previous if previous is not None else np.zeros(3 * len(LEVERS))
        previous = reading
        rotation = np.asarray(rotation_zyx(truth["Theta"][k]))
        position = rotation.T @ truth["p"][k] + rng.normal(0.0, 0.002, 3)
        omega = truth["omega"][k] + rng.normal(0.0, 0.001, 3)
        estimates.append(observer.step(reading, position, omega))
        gravity.append(-rotation.T @ np.array([0.0, 0.0, GRAVITY]))
    collective = (estimation_matrix(LEVERS) @ bias.ravel())[:3] + np.array(gravity)
    return truth, estimates, collective, observer


def test_system_matrix_rotates_a_constant_ned_vector_like_gravity():
    """g' = -S(omega) g of (30c): A's g block is the kinematics of a body-frame NED vector."""
    omega = np.array([0.02, -0.05, 0.3])
    block = system_matrix(omega)[_block("g"), _block("g")]
    g = np.array([0.1, -0.2, -9.8])
    assert np.allclose(block @ g, -np.cross(omega, g))


@pytest.mark.parametrize("rate", [0.0, 0.05, 3.0, 49.0])
def test_the_closed_form_transition_is_the_exponential_of_the_augmented_matrix(rate):
    """(Phi, Gamma) against scipy's expm of [[A(omega) h, B h, gyro input h], [0, 0, 0]].

    Up to |omega| h ~ 1 rad (49 rad/s at 50 Hz), the gyro range of the DP computer.
    """
    rng = np.random.default_rng(int(rate * 10))
    h = 0.02
    observer = AccelerationObserver(LEVERS, h, state=rng.normal(0.0, 1.0, 18))
    direction = rng.normal(0.0, 1.0, 3)
    omega = rate * direction / np.linalg.norm(direction)
    augmented = np.zeros((27, 27))
    augmented[:18, :18], augmented[:18, 18:24] = system_matrix(omega), input_matrix()
    for name in ("p_v", "v", "g"):
        x = observer.x[_block(name)]
        augmented[_block(name), 24:27] = [[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]],
                                          [-x[1], x[0], 0.0]]
    exponential = expm(augmented * h)
    phi, gamma = observer.discretise(omega)
    np.testing.assert_allclose(phi, exponential[:18, :18], rtol=0.0, atol=1e-13)
    np.testing.assert_allclose(gamma, exponential[:18, 18:], rtol=0.0, atol=1e-14)


@pytest.fixture(scope="module")
def rolling():
    return run(RigidMotion(), 120.0)


def test_errors_settle_to_what_the_noise_explains(rolling):
    truth, estimates, collective, observer = rolling
    settled = slice(2500, None)                       # after 50 s
    v_error = np.array([e.v for e in estimates]) - truth["v"]
    v_dot_error = np.array([e.v_dot for e in estimates]) - truth["v_dot"]
    alpha_error = np.array([e.alpha for e in estimates]) - truth["alpha"]
    covariance = observer.input_covariance          # of (a_co, alpha) from the readings
    # v'_hat = u_a - (b_l + g)_hat - S(omega) v_hat: reading noise plus collective-bias error
    p, b_l, g = estimates[-1].covariance, _block("b_l"), _block("g")
    bias_variance = np.diag(p[b_l, b_l] + p[g, g] + 2.0 * p[b_l, g])
    predicted = np.sqrt(np.diag(covariance)[:3] + bias_variance)
    rms = np.sqrt(np.mean(v_dot_error[settled] ** 2, axis=0))
    assert np.all((0.6 * predicted[:2] <= rms[:2]) & (rms[:2] <= 1.6 * predicted[:2]))
    rms_alpha = np.sqrt(np.mean(alpha_error[settled] ** 2, axis=0))
    predicted_alpha = np.sqrt(np.diag(covariance)[3:])
    assert np.all((0.6 * predicted_alpha <= rms_alpha) & (rms_alpha <= 1.6 * predicted_alpha))
    velocity_std = np.sqrt(np.diag(estimates[-1].covariance[_block("v"), _block("v")]))
    rms_v = np.sqrt(np.mean(v_error[settled] ** 2, axis=0))
    assert np.all(rms_v <= 3.0 * velocity_std)
    assert np.all(rms < 0.02) and np.all(rms_v < 0.01)


def test_the_collective_bias_converges_without_rotational_excitation():
    still = RigidMotion(attitude=(((0.0, 0.0, 0.0), 0.5, (0.0, 0.0, 0.0)),))
    truth, estimates, collective, _ = run(still, 100.0, seed=3)
    assert np.allclose(truth["omega"], 0.0, atol=1e-12)
    error = np.array([e.collective_bias for e in estimates]) - collective
    assert np.all(np.abs(error[-500:]).max(axis=0) < 0.01)
    start = np.abs(error[:5]).max(axis=0)
    assert np.all(start > 0.01)                       # it did have something to learn


def test_a_filter_started_far_off_converges():
    state = np.zeros(18)
    state[_block("v")] = (1.0, -0.8, 0.2)             # m/s, against about 0.1 truth
    state[_block("g")] = (0.5, -0.5, -9.0)            # as if tilted
    state[_block("p_v")] = (2.0, 2.0, 0.0)
    truth, estimates, _, _ = run(RigidMotion(), 60.0, state=state, seed=5)
    v_error = np.array([e.v for e in estimates]) - truth["v"]
    assert np.abs(v_error[0]).max() > 0.5
    assert np.abs(v_error[-500:]).max() < 0.02


def test_a_one_sample_delay_costs_little_at_slow_motion():
    truth, estimates, _, _ = run(RigidMotion(), 60.0, delay=1, seed=7)
    v_dot_error = np.array([e.v_dot for e in estimates]) - truth["v_dot"]
    assert np.sqrt(np.mean(v_dot_error[1500:, :2] ** 2)) < 0.02
