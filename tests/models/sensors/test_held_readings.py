"""Sensors slower than the DP computer: each reading held until the next."""

import numpy as np
import pytest

from aff.design.sensing.measurement_gate import STALE_TIME
from aff.models.sensors.compasses import Compass
from aff.models.sensors.dp_sensors import DpSensors
from aff.models.sensors.held_readings import MAX_PERIOD, HeldReadings, samples_per_reading
from aff.models.sensors.position_references import PositionReference

LEVERS = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
H = 0.02


def _sensors(periods, seed=3):
    """DpSensors with three references and three compasses of these update periods [s]."""
    return DpSensors(LEVERS, 0.01, 0.02, (0.002, 0.002, 0.003), 0.001, seed=seed, references=[
        PositionReference(f"position:{k}", (0.002, 0.002), period=p)
        for k, p in enumerate(periods, start=1)], compasses=[
        Compass(f"compass:{k}", 0.003, period=p) for k, p in enumerate(periods, start=1)])


@pytest.mark.parametrize("periods", [(1.0, 0.1, 0.0), (0.04, MAX_PERIOD, 0.5)])
def test_a_slow_sensor_reads_what_a_fast_twin_reads_at_its_own_instants_and_holds_it(periods):
    """At samples 0, n, 2n, ... a sensor of period n h gives the reading its every-sample twin
    gives there (the same noise draws); in between its last one again, exactly. What is read
    every sample (accelerometers, gyros) is the twin's."""
    slow, fast = _sensors(periods), _sensors((0.0, 0.0, 0.0))
    every = [samples_per_reading(p, H) for p in periods]
    twin = []
    for k in range(250):
        eta = np.array([0.01 * k, -0.02 * k, 0.003 * k])
        held, live = (s.measure(eta, np.zeros(3), np.zeros(3)) for s in (slow, fast))
        twin.append(live)
        assert np.array_equal(held.accelerations, live.accelerations)
        assert np.array_equal(held.gyro, live.gyro)
        for s, n in enumerate(every):
            source = twin[k - k % n]                        # the twin at the last instant
            assert np.array_equal(held.position[2 * s:2 * s + 2], source.position[2 * s:2 * s + 2])
            assert held.heading[s] == source.heading[s]
    assert [len({tuple(t.position[2 * s:2 * s + 2]) for t in twin}) for s in range(3)] == [
        250] * 3                                            # the twin changes every sample


def test_every_sample_is_the_default_and_the_longest_period_is_not_yet_frozen():
    """Period 0 and one sample both give a new reading every sample; a reading held for
    MAX_PERIOD, and one a period late, repeats for less than the DP computer's STALE_TIME."""
    assert samples_per_reading(0.0, H) == samples_per_reading(H, H) == 1
    assert samples_per_reading(1.0, H) == 50
    assert 2 * samples_per_reading(MAX_PERIOD, H) * H <= STALE_TIME   # a period late, too
    hold = HeldReadings([1, 3], 2)
    readings = [hold.hold([k, -k, 10 * k, -10 * k]) for k in range(7)]
    assert [r[0] for r in readings] == list(range(7))
    assert [r[2] for r in readings] == [0, 0, 0, 30, 30, 30, 60]
