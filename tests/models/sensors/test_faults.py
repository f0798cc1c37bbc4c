"""Injected sensor faults: each kind does to its signal what the module says, and only then."""

import math

import numpy as np
import pytest

from aff.design.sensing.motion_source import MotionEstimate
from aff.models.sensors.dp_sensors import DpMeasurement
from aff.models.sensors.faults import FaultInjector, SensorFault

H = 0.02
NAMES = ("bow", "starboard", "stern", "port")


def _healthy(k):
    """A measurement whose every entry is known: readings 1..12 (+ k), gyro, heading, fix."""
    return DpMeasurement(np.arange(1.0, 13.0) + k, np.array([10.0, 20.0]) + k, 0.5,
                         np.array([0.01, 0.02, 0.03]))


def _run(fault, samples=100):
    injector = FaultInjector([fault], NAMES, H, seed=1)
    return [injector.apply(_healthy(k), k * H) for k in range(samples)]


def test_each_kind_acts_on_its_accelerometer_only_while_active():
    start, duration = 0.5, 1.0                              # samples 25 to 74
    kinds = {"dropout": (), "stuck": (), "bias": (0.5, -0.5, 1.0), "jump": (0.5, -0.5, 1.0),
             "drift": (1.0, 2.0, 3.0), "spike": (9.0, 0.0, 0.0)}
    for kind, magnitude in kinds.items():
        runs = _run(SensorFault("accelerometer:stern", kind, start, duration, magnitude))
        for k, measurement in enumerate(runs):
            healthy = _healthy(k).accelerations
            got = measurement.accelerations
            np.testing.assert_array_equal(np.delete(got, range(6, 9)),
                                          np.delete(healthy, range(6, 9)))   # the others
            stern, truth = got[6:9], healthy[6:9]
            if not 25 <= k < 75:
                np.testing.assert_array_equal(stern, truth)
            elif kind == "dropout":
                assert np.all(np.isnan(stern))
            elif kind == "stuck":
                np.testing.assert_array_equal(stern, _healthy(25).accelerations[6:9])
            elif kind in ("bias", "jump"):
                np.testing.assert_allclose(stern, truth + magnitude)
            elif kind == "drift":
                np.testing.assert_allclose(stern, truth + np.multiply(magnitude, k * H - start))
            else:
                np.testing.assert_allclose(stern, truth + (magnitude if k == 25 else 0.0))


def test_noise_has_the_stated_standard_deviation_on_the_gyro():
    runs = _run(SensorFault("gyro", "noise", 0.0, math.inf, (0.1, 0.0, 0.2)), samples=20000)
    offsets = np.array([m.gyro for m in runs]) - _healthy(0).gyro
    np.testing.assert_allclose(offsets.std(axis=0), [0.1, 0.0, 0.2], rtol=0.03)


def test_compass_and_position_faults_reach_both_kinds_of_measurement():
    compass = SensorFault("compass", "bias", 0.0, math.inf, (0.25,))
    position = SensorFault("position:1", "jump", 0.0, math.inf, (50.0, -5.0))
    injector = FaultInjector([compass, position], NAMES, H)
    measured = injector.apply(_healthy(0), 0.0)
    assert measured.heading == pytest.approx(0.75)
    np.testing.assert_allclose(measured.position, [60.0, 15.0])
    estimate = injector.apply(MotionEstimate(np.array([1.0, 2.0, 0.5]), None, None), 0.0)
    np.testing.assert_allclose(estimate.eta, [51.0, -3.0, 0.75])   # the nPID's eta
