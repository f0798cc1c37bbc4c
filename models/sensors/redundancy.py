"""Readings of several sensors of one kind that a DP vessel carries two or three of.

A DP vessel carries two or three position references, compasses and rate
gyros. The first sensor of each kind draws its noise where a single sensor
of that kind always did (its caller's generator), so that a run with one
sensor keeps its noise sequence; the others draw from a generator of their
own: the compasses' and the gyros' here (the position references, whose
fixes also lag, in ``aff.models.sensors.position_references``).
"""

import numpy as np

from aff.models.sensors.held_readings import HeldReadings


class RedundantSensors:
    """The readings of K sensors of one kind at each sample, stacked sensor by sensor.

    Parameters
    ----------
    sensors : sequence
        The sensors, first included, each with a ``noise`` standard deviation
        (in the unit of its reading): ``aff.models.sensors.compasses.Compass``
        or ``aff.models.sensors.gyros.Gyro``.
    seed : int
        Of the generator the second and later sensors draw from.
    noisy : int
        The entry of a reading that carries the noise (a gyro's r: 2; a
        compass reads one entry, 0).
    every : sequence of int, optional
        Samples from one reading to the next, per sensor
        (``aff.models.sensors.held_readings``); default: every sample.
    """

    def __init__(self, sensors, seed=0, noisy=0, every=None):
        self.sensors = tuple(sensors)
        self.noisy = noisy
        self._every = tuple(every) if every is not None else (1,) * len(self.sensors)
        self._held = None
        self._rng = np.random.default_rng(seed)
        self._std = np.array([sensor.noise for sensor in self.sensors[1:]], dtype=float)

    def measure(self, truth, first_reading):
        """This sample's readings, (K n,), of the true value (n entries: a heading [rad], the
        rate (p, q, r) [rad/s]) given the first sensor's reading."""
        truth = np.atleast_1d(np.asarray(truth, dtype=float))
        others = np.tile(truth, (self._std.size, 1))
        others[:, self.noisy] = (truth[self.noisy]
                                 + self._rng.normal(0.0, 1.0, self._std.size) * self._std)
        readings = np.concatenate([np.atleast_1d(np.asarray(first_reading, dtype=float)),
                                   others.ravel()])
        if self._held is None:
            self._held = HeldReadings(self._every, truth.size)
        return self._held.hold(readings)
