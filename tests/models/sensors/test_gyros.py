"""Several rate gyros: their readings, their noise, and the faults that reach each one."""

import math

import numpy as np
import pytest

from aff.models.sensors.dp_sensors import DpSensors
from aff.models.sensors.faults import FaultInjector, SensorFault
from aff.models.sensors.gyros import Gyro
from aff.models.sensors.redundancy import RedundantSensors

LEVERS = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]


def test_the_first_gyro_keeps_the_single_gyro_s_noise_draws():
    """Three gyros on a turning vessel: the first reads exactly as a single gyro would (the
    same draws, so one-gyro runs are unchanged), a noise-free second reads the truth."""
    single = DpSensors(LEVERS, 0.01, 0.02, (0.002, 0.002, 0.003), 0.001, seed=7)
    three = DpSensors(LEVERS, 0.01, 0.02, (0.002, 0.002, 0.003), 0.001, seed=7, gyros=[
        Gyro("gyro:1", 0.001), Gyro("gyro:2", 0.0), Gyro("gyro:3", 0.01)])
    for k in range(20):
        nu = np.array([0.1, 0.0, 0.01 * k])
        one, all_three = (sensors.measure(np.zeros(3), nu, np.zeros(3)) for sensors in
                          (single, three))
        assert one.gyro.shape == (3,) and all_three.gyro.shape == (9,)
        assert np.array_equal(all_three.gyro[0:3], one.gyro) and one.gyro[2] != nu[2]
        assert np.array_equal(all_three.gyro[3:6], [0.0, 0.0, nu[2]])
        assert np.array_equal(one.heading, all_three.heading)          # nothing else moved


def test_each_gyro_has_the_noise_it_is_given_on_its_yaw_rate():
    gyros = RedundantSensors([Gyro("gyro:1", 0.0), Gyro("gyro:2", 0.01), Gyro("gyro:3", 0.03)],
                             seed=3, noisy=2)
    readings = np.array([gyros.measure((0.0, 0.0, 0.2), (0.0, 0.0, 0.2))
                         for _ in range(20000)]).reshape(-1, 3, 3)
    assert np.all(readings[:, 0] == (0.0, 0.0, 0.2))
    assert np.all(readings[:, 1:, :2] == 0.0)                    # level: no roll, no pitch
    # 20000 draws: the sample standard deviation within 3 % (about 6 standard errors)
    assert np.std(readings[:, 1:, 2], axis=0) == pytest.approx([0.01, 0.03], rel=0.03)
    assert abs(np.corrcoef(readings[:, 1, 2], readings[:, 2, 2])[0, 1]) < 0.03


def test_a_gyro_fault_reaches_its_own_gyro_only():
    """``gyro:3`` names the third gyro's three entries; ``gyro`` alone the first gyro's."""
    sensors = DpSensors(LEVERS, 0.01, 0.02, (0.002, 0.002, 0.003), 0.001, seed=1, gyros=[
        Gyro(f"gyro:{k}", 0.001) for k in (1, 2, 3)])
    faults = [SensorFault("gyro:3", "bias", 0.0, math.inf, (0.1, 0.2, 0.3)),
              SensorFault("gyro", "dropout", 0.0)]
    injector = FaultInjector(faults, ["a", "b", "c", "d"], 0.02,
                             gyros=["gyro:1", "gyro:2", "gyro:3"])
    truth = sensors.measure(np.zeros(3), np.array([0.0, 0.0, 0.05]), np.zeros(3))
    faulty = injector.apply(truth, 0.0)
    assert np.isnan(faulty.gyro[0:3]).all()
    assert np.array_equal(faulty.gyro[3:6], truth.gyro[3:6])
    assert np.array_equal(faulty.gyro[6:9], truth.gyro[6:9] + (0.1, 0.2, 0.3))
