"""The Python DP computer's front ends: what they do with wild but in-range readings."""

from dataclasses import replace

import numpy as np

from aff.design.design_file import load_design
from aff.design.dp.computer import GYRO_GATE, GYRO_REACQUIRE, STATUS
from aff.design.dp.step import reference_computer
from aff.models.sensors.dp_sensors import DpSensors

H = 0.02


def _gravity_tilt_deg(computer):
    """Angle [deg] between the observer's gravity estimate and the body z axis."""
    g = computer.front_end.observer.x[9:12]
    return float(np.degrees(np.arccos(-g[2] / np.linalg.norm(g))))


def test_an_in_range_gyro_wild_point_does_not_turn_the_gravity_estimate():
    """One roll-rate sample of 5 rad/s (in range) at rest: gated, the estimate as without it.

    Predicted with it, the gravity estimate would turn by 5 rad/s x 20 ms = 5.7 deg.
    """
    design = load_design("ads-aff")
    rest, reference = np.zeros(3), np.zeros((3, 3))
    runs = {}
    for wild in (False, True):
        computer = reference_computer(design, H)
        sensors = DpSensors(design.suite.levers, 0.01, 0.0, (0.01, 0.01, 0.001), 0.001, seed=2)
        statuses, tilts = [], []
        for k in range(1000):
            measurement = sensors.measure(rest, rest, rest)
            if wild and k == 600:
                measurement = replace(measurement, gyro=measurement.gyro + (5.0, 0.0, 0.0))
            statuses.append(computer.step(measurement, reference, rest, engaged=False).status)
            tilts.append(_gravity_tilt_deg(computer))
        runs[wild] = statuses, np.array(tilts)
    statuses, tilts = runs[True]
    assert 5.0 > GYRO_GATE
    assert statuses[600] & STATUS["gyro"] and not statuses[601] & STATUS["gyro"]
    assert not runs[False][0][600] & STATUS["gyro"]
    assert np.max(np.abs(tilts - runs[False][1])) < 0.5      # a rate update skipped, no more


def test_a_gyro_that_stays_off_the_prediction_passes_the_range_gate_but_not_the_heading_filter():
    """A 0.5 rad/s yaw-rate offset that persists: the observer's range gate holds it off
    GYRO_REACQUIRE times, then restarts its rate estimate at the reading; the heading filter,
    whose compass and alpha say the vessel does not turn, keeps the gyro excluded."""
    design = load_design("ads-aff")
    computer = reference_computer(design, H)
    sensors = DpSensors(design.suite.levers, 0.01, 0.0, (0.01, 0.01, 0.001), 0.001, seed=4)
    rest, reference = np.zeros(3), np.zeros((3, 3))
    gated, jumps = [], []
    for k in range(450):
        measurement = sensors.measure(rest, rest, rest)
        if k >= 300:
            measurement = replace(measurement, gyro=measurement.gyro + (0.0, 0.0, 0.5))
        status = computer.step(measurement, reference, rest, engaged=False).status
        gated.append(bool(status & STATUS["gyro"]))
        jumps.append(computer.front_end.gyro_jumps)
    assert [k for k, flag in enumerate(gated) if flag] == list(range(300, 450))
    assert max(jumps) == GYRO_REACQUIRE and jumps[300 + GYRO_REACQUIRE + 1:] == [0] * (
        450 - 301 - GYRO_REACQUIRE)                      # reacquired by the range gate
    assert computer.front_end.heading_filter.gyro.excluded
    assert abs(computer.front_end.gyro[2]) < 0.05      # the filter's rate, not the reading
