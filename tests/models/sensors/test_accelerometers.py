"""The accelerometer array, eqs. (22)-(29)."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from aff.design.sensing.geometry import assess_suite, enclosed_volume
from aff.models.errors import GeometryError
from aff.models.kinematics import rotation_zyx
from aff.models.sensors.accelerometers import (GRAVITY, AccelerometerArray, config_matrix,
                                               estimation_matrix, omega_bar, sensor_matrix,
                                               specific_force)
from aff.models.sensors.suites import load_suite

finite = st.floats(-20.0, 20.0, allow_nan=False)
vector = st.lists(finite, min_size=3, max_size=3).map(np.array)


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


@given(vector, vector, vector, vector)
def test_W_z_is_the_rigid_body_acceleration_eq23_eq24(l, a_co, alpha, omega):
    z = np.concatenate([a_co, alpha, np.asarray(omega_bar(omega)).ravel()])
    expected = a_co + np.cross(alpha, l) + np.cross(omega, np.cross(omega, l))
    scale = 1.0 + np.abs(expected).max()
    assert_allclose(np.asarray(sensor_matrix(l)) @ z, expected, rtol=1e-12, atol=1e-12 * scale)


@pytest.mark.parametrize("preset", ["gunnerus", "ads"])
def test_paper_suites_are_nonsingular(preset):
    levers = load_suite(preset).levers
    matrix = config_matrix(levers)
    assert matrix.shape == (12, 12)
    assert np.linalg.matrix_rank(matrix) == 12
    assert_allclose(estimation_matrix(levers) @ matrix, np.eye(12), atol=1e-10)


def test_gunnerus_eigenvalues_of_G_inverse_below_one_section_III_B():
    inverse = np.linalg.inv(config_matrix(load_suite("gunnerus").levers))
    assert np.max(np.abs(np.linalg.eigvals(inverse))) < 1.0


def test_coplanar_and_too_few_sensors_are_detected():
    rng = np.random.default_rng(2)
    basis = random_rotation(rng)[:, :2]
    coplanar = rng.normal(size=(6, 2)) @ basis.T + rng.normal(size=3)  # six points, one plane
    for levers in (coplanar[:4], coplanar):
        assessment = assess_suite(levers)
        assert assessment.singular and "coplanar" in assessment.reason
        assert assessment.rank < 12 and assessment.noise_gain is None
        with pytest.raises(GeometryError):
            estimation_matrix(levers)
    three = assess_suite(rng.normal(size=(3, 3)))
    assert three.singular and "at least 4" in three.reason
    # lifting one point off the plane makes it usable again
    lifted = coplanar[:4].copy()
    lifted[0] += 0.5 * np.cross(basis[:, 0], basis[:, 1])
    assert not assess_suite(lifted).singular


@pytest.mark.parametrize("count", [4, 5])
def test_rigid_rotation_keeps_rank_and_volume_not_singular_values(count):
    """Tetrahedron (N = 4) and hull (N = 5) volumes; the omega_bar basis is not invariant."""
    rng = np.random.default_rng(3)
    levers = rng.uniform(-5.0, 5.0, (count, 3))
    rotated = levers @ random_rotation(rng).T
    before, after = assess_suite(levers), assess_suite(rotated)
    assert before.rank == after.rank == 12
    assert np.isclose(before.enclosed_volume, after.enclosed_volume, rtol=1e-12)
    assert not np.allclose(before.singular_values, after.singular_values, rtol=1e-3)


@settings(max_examples=50)
@given(st.integers(0, 2 ** 32 - 1))
def test_a_co_noise_gain_is_norm_of_barycentric_weights(seed):
    """For N = 4, a_co = sum_i w_i a_i with w the barycentric weights of CO."""
    rng = np.random.default_rng(seed)
    levers = rng.uniform(-5.0, 5.0, (4, 3))
    assume(enclosed_volume(levers) > 1.0)  # nearly flat draws are ill-conditioned
    weights = np.linalg.solve(np.vstack([levers.T, np.ones(4)]), [0.0, 0.0, 0.0, 1.0])
    gains = assess_suite(levers).noise_gain
    for axis in "xyz":
        assert np.isclose(gains[f"a_co_{axis}"], np.linalg.norm(weights), rtol=1e-8)


def test_tetrahedron_volume_of_the_ads_suite():
    # bow/stern at z = 0.3 m, 6 m apart; port/starboard at z = 0, 1.2 m apart
    assert np.isclose(enclosed_volume(load_suite("ads").levers), 6.0 * 1.2 * 0.3 / 6.0)


def test_noise_gain_is_the_empirical_std_per_unit_noise():
    rng = np.random.default_rng(4)
    levers = load_suite("ads").levers
    pseudo_inverse = estimation_matrix(levers)
    noise = rng.normal(0.0, 0.01, (20000, 12))
    empirical = (noise @ pseudo_inverse.T).std(axis=0) / 0.01
    gains = np.array(list(assess_suite(levers).noise_gain.values()))
    assert_allclose(empirical, gains, rtol=0.03)


def test_least_squares_for_more_than_four_sensors():
    rng = np.random.default_rng(5)
    levers = rng.uniform(-3.0, 3.0, (7, 3))
    matrix = config_matrix(levers)
    assert matrix.shape == (21, 12)
    z = rng.normal(size=12)
    assert_allclose(estimation_matrix(levers) @ (matrix @ z), z, atol=1e-10)
    assert assess_suite(levers).max_abs_eig_G_inv is None


def test_level_vessel_at_rest_reads_minus_g_plus_bias():
    levers = load_suite("ads").levers
    bias = np.arange(12.0).reshape(4, 3) * 1e-3
    sensors = AccelerometerArray(levers, bias=bias)
    reading = sensors.read(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    assert_allclose(reading.reshape(4, 3), np.array([0.0, 0.0, -GRAVITY]) + bias)


@pytest.mark.parametrize("attitude, expected", [
    ([np.pi / 2, 0.0, 0.3], [0.0, -GRAVITY, 0.0]),   # rolled 90 deg to starboard
    ([0.0, np.pi / 2, -1.0], [GRAVITY, 0.0, 0.0]),   # bow pitched up 90 deg
    ([0.0, 0.0, 2.0], [0.0, 0.0, -GRAVITY]),         # heading does not matter
])
def test_gravity_reading_at_rest_in_fixed_attitudes(attitude, expected):
    sensors = AccelerometerArray(load_suite("ads").levers, bias=np.full((4, 3), 0.01))
    reading = sensors.read(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), attitude)
    assert_allclose(reading.reshape(4, 3), np.tile(expected, (4, 1)) + 0.01, atol=1e-12)


def test_estimate_separates_z_from_the_common_terms_eq29():
    rng = np.random.default_rng(6)
    levers = load_suite("gunnerus").levers
    a_co, alpha, omega, velocity = (rng.normal(size=3) for _ in range(4))
    attitude = rng.uniform(-0.3, 0.3, 3)
    bias = rng.normal(0.0, 0.05, (4, 3))
    reading = AccelerometerArray(levers, bias=bias).read(a_co, alpha, omega, velocity, attitude)
    z = np.concatenate([a_co, alpha, np.asarray(omega_bar(omega)).ravel()])
    gravity = -np.asarray(rotation_zyx(attitude)).T @ [0.0, 0.0, GRAVITY]
    common = np.concatenate([np.cross(omega, velocity) + gravity + b for b in bias])
    inverse = np.linalg.inv(config_matrix(levers))
    assert_allclose(inverse @ reading, z + inverse @ common, atol=1e-10)


def test_output_delay_is_whole_samples():
    levers = load_suite("ads").levers
    delayed = AccelerometerArray(levers, delay_samples=3)
    exact = specific_force(4)
    rng = np.random.default_rng(7)
    inputs = [tuple(rng.normal(size=3) for _ in range(5)) for _ in range(8)]
    outputs = [delayed.read(*motion) for motion in inputs]
    for k in range(3):
        assert np.all(np.isnan(outputs[k]))
    for k in range(3, 8):
        assert_allclose(outputs[k], np.asarray(exact(levers, *inputs[k - 3])).ravel())


def test_noise_has_the_requested_std():
    sensors = AccelerometerArray(load_suite("ads").levers, noise_std=0.02, seed=8)
    clean = AccelerometerArray(load_suite("ads").levers)
    zero = np.zeros(3)
    samples = np.array([sensors.read(zero, zero, zero, zero, zero) for _ in range(4000)])
    noise = samples - clean.read(zero, zero, zero, zero, zero)
    assert abs(noise.std() / 0.02 - 1.0) < 0.03
    assert abs(noise.mean()) < 0.002
