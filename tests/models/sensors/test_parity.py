"""The gyro-aided parity space: blind to the motion, and the bias it detects as stated."""

import numpy as np
import pytest

from aff.models.errors import GeometryError
from aff.models.sensors.accelerometers import config_matrix, omega_bar
from aff.models.sensors.parity import (detectable_noncentrality, detection_threshold,
                                       minimum_detectable_bias, motion_matrix, parity_matrix)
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
