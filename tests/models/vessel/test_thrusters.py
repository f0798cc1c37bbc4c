"""Thrust allocation and thruster dynamics."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from aff.models.vessel.presets import ads, supply
from aff.models.vessel.thrusters import (ThrusterBank, ThrusterDynamics, allocate_pseudo_inverse,
                                         allocate_qp, configuration_matrix, generalized_force)

ADS = ads().thrusters


@pytest.mark.parametrize("vessel", [ads, supply])
def test_unsaturated_allocation_meets_tau(vessel):
    thrusters = vessel().thrusters
    scale = min(t.max_thrust for t in thrusters)
    rng = np.random.default_rng(31)
    for _ in range(20):
        tau = rng.uniform(-1.0, 1.0, 3) * np.array([scale, scale, 2.0 * scale])
        thrust, angle = allocate_pseudo_inverse(thrusters, tau)
        assert np.all(np.abs(thrust) <= [t.max_thrust for t in thrusters])
        assert_allclose(generalized_force(thrusters, thrust, angle), tau, atol=1e-9 * scale)


def test_pseudo_inverse_is_the_qp_optimum_when_nothing_saturates():
    tau = np.array([20.0, -10.0, 15.0])
    pinv = allocate_pseudo_inverse(ADS, tau)
    qp = allocate_qp(ADS, tau)
    assert_allclose(generalized_force(ADS, *qp), tau, atol=1e-5)
    assert_allclose(pinv[0], qp[0], atol=1e-4)


def test_pure_surge_beyond_capacity_gets_all_270_newtons():
    """Six 45 N thrusters can give at most 270 N ahead: both methods must find it."""
    tau = np.array([300.0, 0.0, 0.0])
    for thrust, angle in (allocate_pseudo_inverse(ADS, tau), allocate_qp(ADS, tau)):
        assert_allclose(thrust, 45.0, rtol=1e-5)
        assert_allclose(generalized_force(ADS, thrust, angle), [270.0, 0.0, 0.0], atol=1e-3)


def test_saturation_keeps_limits_and_comes_close_to_the_qp():
    tau = np.array([250.0, 120.0, 40.0])          # beyond what the ADS can give
    thrust, angle = allocate_pseudo_inverse(ADS, tau)
    assert np.all(thrust <= 45.0 + 1e-9)
    qp_thrust, qp_angle = allocate_qp(ADS, tau)
    assert np.all(qp_thrust <= 45.0 * (1 + 1e-6))
    residual = np.linalg.norm(generalized_force(ADS, thrust, angle) - tau)
    best = np.linalg.norm(generalized_force(ADS, qp_thrust, qp_angle) - tau)
    assert best > 1.0                              # it really is infeasible
    assert residual < 1.5 * best                   # the heuristic stays near the optimum


def test_configuration_matrix_columns():
    b, owners = configuration_matrix(supply().thrusters)
    assert b.shape == (3, 6) and owners == [0, 0, 1, 1, 2, 3]
    assert_allclose(b[:, 4], [0.0, 1.0, 32.0], atol=1e-15)   # forward tunnel pushes to starboard


def test_thrust_follows_a_first_order_lag_and_saturates():
    bank = ThrusterBank(ADS, ThrusterDynamics(time_constant=0.5, slew_rate=math.radians(30)))
    for _ in range(50):
        bank.advance(np.full(6, 100.0), np.zeros(6), 0.01)   # 0.5 s
    assert_allclose(bank.thrust, 45.0 * (1.0 - math.exp(-1.0)))


def test_azimuth_turns_the_short_way_at_the_slew_rate():
    bank = ThrusterBank(ADS, ThrusterDynamics(time_constant=0.5, slew_rate=math.radians(30)))
    target = np.full(6, math.radians(-170.0))      # from 0: the short way is negative
    bank.advance(np.zeros(6), target, 1.0)
    assert_allclose(bank.angle, math.radians(-30.0))
    for _ in range(10):
        bank.advance(np.zeros(6), target, 1.0)
    assert_allclose(np.angle(np.exp(1j * (bank.angle - target))), 0.0, atol=1e-12)


@pytest.mark.parametrize("vessel", [ads(), supply()], ids=["ads", "supply"])
def test_bank_force_is_the_generalized_force_of_its_thrusts_and_angles(vessel):
    """The bank's array sums against the per-thruster sum (the supply has fixed tunnels)."""
    bank = ThrusterBank(vessel.thrusters, ThrusterDynamics(0.3, math.radians(60.0)))
    rng = np.random.default_rng(5)
    limits = np.array([t.max_thrust for t in vessel.thrusters])
    for _ in range(3):
        bank.advance(rng.uniform(-1.0, 1.0, len(limits)) * limits,
                     rng.uniform(-math.pi, math.pi, len(limits)), 0.7)
        assert_allclose(bank.force(), generalized_force(vessel.thrusters, bank.thrust, bank.angle),
                        rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("vessel", [ads(), supply()], ids=["ads", "supply"])
def test_stage_forces_are_the_forces_of_single_steps(vessel):
    """The closed form over j steps against j steps of one: thrusts, angles (some reach the
    command half-way, some still turn) and tau at every instant."""
    dynamics = ThrusterDynamics(0.3, math.radians(60.0))
    closed, stepped = (ThrusterBank(vessel.thrusters, dynamics) for _ in range(2))
    rng = np.random.default_rng(8)
    limits = np.array([t.max_thrust for t in vessel.thrusters])
    for _ in range(3):
        thrust = rng.uniform(-1.2, 1.2, len(limits)) * limits
        angle = closed.angle + rng.uniform(-1.5, 1.5, len(limits))
        forces = closed.stage_forces(thrust, angle, 0.1, 8)     # 48 deg of slew
        expected = [stepped.force()]
        for _ in range(8):
            stepped.advance(thrust, angle, 0.1)
            expected.append(generalized_force(vessel.thrusters, stepped.thrust, stepped.angle))
        assert_allclose(forces, np.array(expected).T, rtol=1e-12, atol=1e-9)
        assert_allclose(closed.thrust, stepped.thrust, rtol=1e-12)
        assert_allclose(closed.angle, stepped.angle, atol=1e-12)
