"""The gyro vote: its gate against the chi-square quantile, outvoting, exclusion and return."""

import numpy as np
import pytest
from scipy.stats import chi2

from aff.design.sensing.gyro_vote import GyroVote
from aff.design.sensing.measurement_gate import RETURN_TIME
from aff.models.sensors.parity import FALSE_ALARMS_PER_HOUR

H, SIGMA = 0.02, 0.001


def _readings(rng, count, rate=(0.0, 0.0, 0.01)):
    return (np.asarray(rate) + rng.normal(0.0, SIGMA, (count, 3))).ravel()


def test_the_gate_is_twice_the_noise_variance_times_the_three_dof_quantile():
    """Independently: the chi-square tail with 3 dof at the stated false alarms per sample."""
    tail = FALSE_ALARMS_PER_HOUR * H / 3600.0
    assert GyroVote(3, H, SIGMA, 1.0).gate == pytest.approx(
        2.0 * SIGMA ** 2 * chi2.isf(tail, 3), rel=1e-6)


def test_one_gyro_is_its_own_vote_and_a_frozen_one_is_lost():
    vote, rng = GyroVote(1, H, SIGMA, 1.0), np.random.default_rng(0)
    for _ in range(50):
        reading = _readings(rng, 1)
        rate, used = vote.vote(reading)
        assert np.array_equal(rate, reading) and used.tolist() == [True]
    rate, used = vote.vote(reading)                                   # repeated exactly
    assert np.isnan(rate).all() and not used.any()
    rate, used = vote.vote(np.array([0.0, 0.0, 60.0]))               # beyond |omega| h <= 1
    assert np.isnan(rate).all() and not used.any()


def test_three_gyros_outvote_one_that_drifts_on_the_roll_axis():
    """A roll drift of sigma per second on the second gyro: the vote stays within the healthy
    readings on every axis while it grows, and once past the gate the gyro is rejected,
    excluded after four in a row, and comes back RETURN_TIME after the drift ends."""
    vote, rng = GyroVote(3, H, SIGMA, 1.0), np.random.default_rng(1)
    used_second, excluded = [], []
    for k in range(2500):
        readings = _readings(rng, 3).reshape(3, 3)
        if 100 <= k < 1100:
            readings[1, 0] += SIGMA * (k - 100) * H
        rate, used = vote.vote(readings.ravel())
        healthy = readings[[0, 2]]
        assert np.all(rate >= healthy.min(axis=0) - 1e-15), k
        assert np.all(rate <= healthy.max(axis=0) + 1e-15), k
        used_second.append(bool(used[1]))
        excluded.append(vote.gates[1].excluded)
    rejected = np.flatnonzero(~np.array(used_second))
    # 2 sigma^2 times the quantile is (8.1 sigma)^2: the drift crosses it after about 8 s
    first = 100 + np.sqrt(vote.gate) / SIGMA / H
    assert first - 150 <= rejected[0] <= first + 150
    out = np.flatnonzero(excluded)
    assert out[0] - rejected[0] < round(3.0 / H) and all(excluded[out[0]:1100])
    back = 1100 + round(RETURN_TIME / H)
    assert not any(excluded[back + 1:]) and all(used_second[back + 1:])


def test_two_gyros_that_disagree_are_both_left_out():
    """With two gyros the vote is their mean; 20 sigma apart, nothing says which is right."""
    vote, rng = GyroVote(2, H, SIGMA, 1.0), np.random.default_rng(2)
    readings = _readings(rng, 2)
    rate, used = vote.vote(readings)
    assert used.all() and np.allclose(rate, readings.reshape(2, 3).mean(axis=0), atol=0.0)
    readings = _readings(rng, 2)
    readings[3] += 20 * SIGMA
    rate, used = vote.vote(readings)
    assert not used.any() and np.isnan(rate).all()


def test_healthy_gyros_pass_the_gate_more_often_than_its_chi_square_tail_promises():
    """The distance of a gyro from the median of three is smaller than from another gyro: at
    a gate whose tail is 1e-3, three healthy gyros (noise on every axis) are rejected less
    often than 1e-3 per reading (a Monte Carlo measured 1.1e-5; with sigma^2 instead of
    2 sigma^2 the rate would be 2.5e-3)."""
    vote, rng = GyroVote(3, H, SIGMA, 1.0), np.random.default_rng(4)
    vote.gate = 2.0 * SIGMA ** 2 * chi2.isf(1e-3, 3)
    samples, rejected = 10000, 0
    for _ in range(samples):
        _, used = vote.vote(_readings(rng, 3))
        rejected += int((~used).sum())
    assert rejected <= 1e-3 * 3 * samples
