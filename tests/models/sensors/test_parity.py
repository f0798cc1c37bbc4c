"""The gyro-aided parity space: blind to the motion, the bias it detects as stated, and the
reduced suites that take over from a faulty sensor."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aff.models.errors import GeometryError
from aff.models.sensors.accelerometers import config_matrix, estimation_matrix, omega_bar
from aff.models.sensors.parity import (detectable_noncentrality, detection_threshold,
                                       excluded_estimation, minimum_detectable_bias, motion_matrix,
                                       parity_matrix, suite_redundancy)
from aff.models.sensors.suites import load_suite

H = 0.02


@pytest.mark.parametrize("count", [4, 5, 6])
def test_the_parity_basis_is_orthonormal_and_no_rigid_motion_moves_the_residual(count):
    rng = np.random.default_rng(count)
    levers = rng.normal(0.0, 2.0, (count, 3))
    parity = parity_matrix(levers)
    assert parity.shape == (3 * count - 6, 3 * count)
    np.testing.assert_allclose(parity @ parity.T, np.eye(3 * count - 6), atol=1e-12)
    np.testing.assert_allclose(parity @ motion_matrix(levers), 0.0, atol=1e-12)
    for _ in range(5):               # a_c = G z for any (a_co, alpha, omega), less the omega terms
        omega = rng.normal(0.0, 0.3, 3)
        z = np.concatenate([rng.normal(0.0, 1.0, 6), np.asarray(omega_bar(omega)).ravel()])
        readings = config_matrix(levers) @ z
        known = config_matrix(levers)[:, 6:] @ z[6:]
        np.testing.assert_allclose(parity @ (readings - known), 0.0, atol=1e-11)


def test_the_stated_bias_is_detected_with_the_stated_probability():
    """Monte Carlo of the per-sample test at a 1 % false-alarm probability per sample."""
    levers = load_suite("ads").levers
    noise, detection, per_sample = 0.01, 0.9, 0.01
    rate = per_sample * 3600.0 / H                     # false alarms per hour
    parity = parity_matrix(levers)
    threshold = detection_threshold(parity.shape[0], rate, H)
    bias = minimum_detectable_bias(levers, noise, H, rate, detection)
    rng = np.random.default_rng(0)
    samples = 40000
    errors = rng.normal(0.0, noise, (samples, parity.shape[1]))
    assert abs(np.mean(np.sum((errors @ parity.T) ** 2, axis=1) / noise ** 2 > threshold)
               - per_sample) < 0.003
    for sensor in range(len(levers)):
        block = parity[:, 3 * sensor:3 * sensor + 3]
        worst = np.linalg.svd(block)[2][-1]           # the direction V_i shrinks most
        shifted = errors.copy()
        shifted[:, 3 * sensor:3 * sensor + 3] += bias[sensor] * worst
        detected = np.mean(np.sum((shifted @ parity.T) ** 2, axis=1) / noise ** 2 > threshold)
        assert abs(detected - detection) < 0.01, sensor


def test_a_bias_that_looks_like_a_rotation_is_undetectable():
    """The other three sensors on a line: one direction of the fourth's bias is unseen."""
    levers = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.5, 1.0, 0.3]])
    bias = minimum_detectable_bias(levers, 0.01, H)
    assert np.isinf(bias[3]) and np.all(np.isfinite(bias[:3]))
    with pytest.raises(GeometryError, match="collinear"):
        parity_matrix(levers[:3])
    noncentrality = detectable_noncentrality(6, detection_threshold(6, 0.01, H), 0.9)
    assert noncentrality > detection_threshold(6, 0.01, H) - 6      # above the mean shift alone


def _layout_and_motion(seed, count):
    """A random layout of ``count`` sensors within 5 m, and a rigid motion z with its omega."""
    rng = np.random.default_rng(seed)
    levers = rng.uniform(-5.0, 5.0, (count, 3))
    omega = rng.normal(0.0, 0.3, 3)
    z = np.concatenate([rng.normal(0.0, 2.0, 6), np.asarray(omega_bar(omega)).ravel()])
    return rng, levers, omega, z


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2 ** 32 - 1), st.integers(4, 6))
def test_a_fault_shows_in_its_sensor_s_directions_and_the_rest_stay_consistent(seed, count):
    """r of a rigid motion with one sensor's bias b is V_i b: P_i keeps it whole, I - P_i
    (the suite without sensor i) sees nothing, and the GLR names sensor i."""
    rng, levers, omega, z = _layout_and_motion(seed, count)
    redundancy = suite_redundancy(levers)
    readings = config_matrix(levers) @ z
    sensor, bias = int(rng.integers(count)), rng.normal(0.0, 1.0, 3)
    readings[3 * sensor:3 * sensor + 3] += bias
    rate = np.asarray(omega_bar(omega)).ravel()
    residual = redundancy.parity @ (readings - redundancy.rate @ rate)
    np.testing.assert_allclose(residual, redundancy.parity[:, 3 * sensor:3 * sensor + 3] @ bias,
                               atol=1e-9)
    projector = redundancy.projectors[sensor]
    np.testing.assert_allclose(projector @ residual, residual, atol=1e-9)
    # the rest is the parity space of the other sensors: blind to sensor i's reading
    others = np.delete(np.arange(count), sensor)
    reduced = parity_matrix(levers[others])
    rest = np.eye(len(residual)) - projector
    assert np.linalg.matrix_rank(rest, tol=1e-9) == reduced.shape[0] == 3 * count - 9
    np.testing.assert_allclose(rest @ residual, 0.0, atol=1e-9)
    explained = [residual @ p @ residual for p in redundancy.projectors]
    assert int(np.argmax(explained)) == sensor or np.isclose(max(explained),
                                                             explained[sensor], rtol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2 ** 32 - 1), st.integers(4, 6))
def test_the_reduced_suites_give_the_full_suite_s_estimate_bumplessly(seed, count):
    """Readings G z + b with a constant bias b on every sensor: each reduced estimate
    E_-i (a - G_w omega_bar) + K_i V b equals eq. (29)'s (B_1; B_2) G^+ a, though E_-i uses
    no reading of sensor i, and so does E a' - K_i (r' - V b) for readings a' with sensor i's
    replaced by anything."""
    rng, levers, omega, z = _layout_and_motion(seed, count)
    redundancy = suite_redundancy(levers)
    bias = rng.normal(0.0, 0.05, 3 * count)
    readings = config_matrix(levers) @ z + bias
    full = estimation_matrix(levers)[:6] @ readings
    np.testing.assert_allclose(full, z[:6] + estimation_matrix(levers)[:6] @ bias, atol=1e-9)
    np.testing.assert_allclose(redundancy.estimation @ readings, full, atol=1e-9)
    rate = np.asarray(omega_bar(omega)).ravel()
    mean = redundancy.parity @ bias
    for i in range(count):
        reduced = excluded_estimation(levers, i)
        assert not reduced[:, 3 * i:3 * i + 3].any()
        transfer = redundancy.bias_transfer[1 + i]
        np.testing.assert_allclose(
            reduced @ (readings - redundancy.rate @ rate) + transfer @ mean, full, atol=1e-8)
        other = readings.copy()
        other[3 * i:3 * i + 3] = rng.normal(0.0, 100.0, 3)
        residual = redundancy.parity @ (other - redundancy.rate @ rate)
        np.testing.assert_allclose(redundancy.estimation @ other - transfer @ (residual - mean),
                                   full, atol=1e-8)
    assert not redundancy.bias_transfer[0].any()


def test_a_reduced_suite_on_a_line_is_refused():
    """Sensors 1-3 on a line: without sensor 4 nothing determines alpha about that line."""
    levers = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.5, 1.0, 0.3]])
    with pytest.raises(GeometryError, match="without sensor 4 the accelerometers are collinear"):
        excluded_estimation(levers, 3)
    assert not excluded_estimation(levers, 0)[:, :3].any()        # sensor 1's reading unused
