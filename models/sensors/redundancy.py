"""The noise of the second and later sensors of a kind a DP vessel carries several of.

A DP vessel carries two or three position references, compasses and rate
gyros. The first sensor of each kind draws its noise where a single sensor
of that kind always did (its caller's generator), so that a run with one
sensor keeps its noise sequence; the others draw from a generator of their
own: the compasses' and the gyros' here (the position references, whose
fixes also lag, in ``aff.models.sensors.position_references``).
"""

import numpy as np


class SecondaryNoise:
    """White noise of the second and later of several sensors, one value per sensor.

    Parameters
    ----------
    sensors : sequence
        The sensors, first included, each with a ``noise`` standard deviation
        (in the unit of its reading).
    seed : int
        Of the generator the second and later sensors draw from.
    """

    def __init__(self, sensors, seed=0):
        self._rng = np.random.default_rng(seed)
        self._std = np.array([sensor.noise for sensor in tuple(sensors)[1:]], dtype=float)

    def readings(self, value):
        """The readings of the second and later sensors of a true ``value``: (K - 1,)."""
        return value + self._rng.normal(0.0, 1.0, self._std.size) * self._std
