"""Sensors slower than the DP computer: a new reading every few samples, the last one in between.

A DP computer runs at 50 Hz, but few of its sensors do: a DGNSS receiver
gives a fix at 1 to 10 Hz, an acoustic reference every one or two seconds,
a gyrocompass its heading at 1 to 20 Hz. The computer's interface keeps the
last telegram of each, so between two readings it receives the same value
again. A sensor with an update ``period`` of n samples here gives a new
reading at samples 0, n, 2n, ... and repeats it exactly until the next;
what a fault does (``aff.models.sensors.faults``) acts on the value the
computer receives, after this hold. The rate gyros and the accelerometers
are read every sample: the observer takes their readings as its inputs,
held over one sample.
"""

import numpy as np

MAX_PERIOD = 1.0
"""Longest update period [s] of a sensor: half the DP computer's stale time, after which it
takes a reading that stays the same as a frozen sensor, so that a reading late by up to a
period is not taken for a freeze."""


def samples_per_reading(period, sample_time):
    """Samples from one reading to the next of a sensor with update period ``period`` [s]
    (0: a new reading every sample), at least one."""
    return max(1, int(round(period / sample_time)))


class HeldReadings:
    """Hold each sensor's reading until its next one.

    Parameters
    ----------
    every : sequence of int
        Samples from one reading to the next, per sensor (1: every sample).
    width : int
        Entries of one sensor's reading (a fix: 2, a heading: 1).
    """

    def __init__(self, every, width):
        self.every, self.width = tuple(int(n) for n in every), int(width)
        self.sample = 0
        self.held = None

    def hold(self, readings):
        """This sample's readings, stacked sensor by sensor: new where a sensor reads now,
        else its last reading."""
        readings = np.asarray(readings, dtype=float)
        if all(n == 1 for n in self.every):
            return readings
        if self.held is None:
            self.held = readings.copy()                 # the first sample: each one reads
        for k, n in enumerate(self.every):
            if self.sample % n == 0:
                self.held[k * self.width:(k + 1) * self.width] = \
                    readings[k * self.width:(k + 1) * self.width]
        self.sample += 1
        return self.held.copy()
