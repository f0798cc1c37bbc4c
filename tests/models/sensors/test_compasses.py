"""Several compasses: their readings, their noise, and the faults that reach each one."""

import math

import numpy as np
import pytest

from aff.models.sensors.compasses import Compass
from aff.models.sensors.dp_sensors import DpSensors
from aff.models.sensors.faults import FaultInjector, SensorFault
from aff.models.sensors.redundancy import RedundantSensors

LEVERS = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]


def test_the_first_compass_keeps_the_single_compass_s_noise_draws():
    """Three compasses read the same turning vessel: the first exactly as a single compass
    would (the same draws, so one-compass runs are unchanged), the others with their own."""
    single = DpSensors(LEVERS, 0.01, 0.02, (0.002, 0.002, 0.003), 0.001, seed=7)
    three = DpSensors(LEVERS, 0.01, 0.02, (0.002, 0.002, 0.003), 0.001, seed=7, compasses=[
        Compass("compass:1", 0.003), Compass("compass:2", 0.0), Compass("compass:3", 0.01)])
    for k in range(20):
        eta = np.array([0.0, 0.0, 0.05 * k])
        one, all_three = (sensors.measure(eta, np.zeros(3), np.zeros(3)) for sensors in
                          (single, three))
        assert one.heading.shape == (1,) and all_three.heading.shape == (3,)
        assert all_three.heading[0] == one.heading[0] != eta[2]
        assert all_three.heading[1] == eta[2]                          # noise-free
        assert np.array_equal(one.position, all_three.position)       # nothing else moved


def test_each_compass_has_the_noise_it_is_given():
    compasses = RedundantSensors([Compass("compass:1", 0.0), Compass("compass:2", 0.01),
                                  Compass("compass:3", 0.03)], seed=3)
    readings = np.array([compasses.measure(1.0, 1.0) for _ in range(20000)])
    assert np.all(readings[:, 0] == 1.0)
    # the sample standard deviation of 20000 draws is within 3 % of sigma (about 6 of its own
    # standard errors), and the two compasses' noises are independent
    assert np.std(readings[:, 1:], axis=0) == pytest.approx([0.01, 0.03], rel=0.03)
    assert abs(np.corrcoef(readings[:, 1], readings[:, 2])[0, 1]) < 0.03
    assert np.mean(readings[:, 1:], axis=0) == pytest.approx([1.0, 1.0], abs=1e-3)


def test_a_compass_fault_reaches_its_own_compass_only():
    """``compass:2`` names the second heading; ``compass`` alone the first."""
    sensors = DpSensors(LEVERS, 0.01, 0.02, (0.002, 0.002, 0.003), 0.001, seed=1, compasses=[
        Compass(f"compass:{k}", 0.003) for k in (1, 2, 3)])
    faults = [SensorFault("compass:2", "bias", 0.0, math.inf, (0.25,)),
              SensorFault("compass", "stuck", 0.0)]
    injector = FaultInjector(faults, ["a", "b", "c", "d"], 0.02,
                             compasses=["compass:1", "compass:2", "compass:3"])
    first = None
    for k in range(5):
        truth = sensors.measure(np.array([0.0, 0.0, 0.1 * k]), np.zeros(3), np.zeros(3))
        faulty = injector.apply(truth, 0.02 * k)
        first = truth.heading[0] if first is None else first
        assert faulty.heading[0] == first                              # frozen at its start
        assert faulty.heading[1] == truth.heading[1] + 0.25
        assert faulty.heading[2] == truth.heading[2]
        assert np.array_equal(faulty.accelerations, truth.accelerations)
