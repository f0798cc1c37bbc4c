"""What a DP computer keeps of one sensor whose measurements an innovation gate tests.

The rules are the accelerometer monitor's (``aff.design.sensing.accelerometer_monitor``),
for a sensor whose measurements are tested one by one against an estimator's
prediction (a position reference, the compass, the gyro):

- held: a sensor slower than the DP computer (a DGNSS fix at 1 Hz, a
  gyrocompass at 10 Hz; ``aff.models.sensors.held_readings``) repeats its
  last measurement until the next. A finite measurement identical to the one
  before, in every entry, is held (:attr:`MeasurementGate.held`): an
  estimator that tests its sensors one by one takes nothing from it (it is
  no new information) and counts the sensor as good or not by its last new
  measurement (:meth:`MeasurementGate.hold`); before any measurement was taken
  it is not good. A repeat is known by being equal to the sample before, so a
  corrupted value between two held ones makes the second new again (judged,
  and if it passes taken, once more);
- stale: a measurement held for the gate's stale time (a frozen sensor) is
  not used until it changes: ``STALE_TIME``, longer than the update period
  of any sensor, for the position references and the compasses; one sample
  for the gyros, which are read anew every sample, so that a gyro is never
  held;
- wild points: a measurement beyond the gate is not used, and adds one to a
  count that decays by the factor 1 - h / ``WILD_MEMORY`` with each sample
  that does not hold the last measurement; the count excludes the sensor on
  reaching ``WILD_LIMIT`` (four wild measurements in a row, at any update
  rate);
- return: an excluded sensor comes back once its measurements have passed
  the gate for ``RETURN_TIME`` in a row (held samples after a measurement
  that passed count as time passing).
"""

import numpy as np

from aff.design.sensing.accelerometer_monitor import RETURN_TIME, WILD_LIMIT, WILD_MEMORY

STALE_TIME = 2.0
"""How long [s] a measurement may repeat exactly before the sensor counts as frozen.

Twice the longest update period of a sensor,
``aff.models.sensors.held_readings.MAX_PERIOD`` (a 1 Hz DGNSS repeats its fix
49 times at 50 Hz), so that a reading late by up to a period is not a freeze."""


class MeasurementGate:
    """The stale, wild-point, exclusion and return state of one sensor (module docstring).

    Parameters
    ----------
    size : int
        Entries of one measurement.
    stale_time : float, optional
        How long [s] it may repeat exactly; default ``STALE_TIME``. 0: not at all.
    """

    def __init__(self, size, stale_time=STALE_TIME):
        self.stale_time = stale_time
        self.previous = np.zeros(size)    # last finite measurement
        self.stale = 0                    # measurements in a row identical to the one before
        self.wild = 0.0                   # decaying count of measurements beyond the gate
        self.excluded = False
        self.agreeing = 0                 # samples since it began to pass the gate, excluded
        self.held = False                 # the last measurement repeated, within the stale time
        self.used = False                 # whether its last new measurement was used

    def decay(self, sample_time):
        """Let the wild-point count decay by one sample [s]."""
        self.wild *= 1.0 - sample_time / WILD_MEMORY

    def fresh(self, value, sample_time):
        """Note a finite measurement; whether it is fresh (not repeated for the stale time).

        A fresh measurement that repeats the one before is :attr:`held`.
        """
        value = np.asarray(value, dtype=float)
        self.stale = self.stale + 1 if (value == self.previous).all() else 0
        self.previous = value.copy()
        self.held = False
        if self.stale > 0 and self.stale * sample_time >= self.stale_time:
            self.agreeing = 0
            return False
        self.held = self.stale > 0
        return True

    def receive(self, value, usable, sample_time):
        """Note one sample's measurement, ``usable`` if finite and in range; whether it is new:
        fresh and not held, to be judged.

        A held one is noted as by :meth:`hold` (:attr:`held` says so, and
        :attr:`used` whether the sensor is good); every other sample lets the
        wild-point count decay.
        """
        self.held = False
        fresh = bool(usable) and self.fresh(value, sample_time)
        if self.held:
            self.hold(sample_time)
            return False
        self.decay(sample_time)
        return fresh

    def judge(self, agrees, sample_time):
        """Whether a fresh measurement is used, given whether it passed the gate."""
        self.used = agrees and not self.excluded
        if not agrees:
            self.wild += 1.0
            self.excluded = self.excluded or self.wild >= WILD_LIMIT
        if self.excluded:
            self.agreeing = self.agreeing + 1 if agrees else 0
            self._return_after(sample_time)
        return self.used

    def hold(self, sample_time):
        """Note a held measurement (nothing is judged, the wild count keeps); whether the
        sensor is good: its last new measurement was used."""
        if self.excluded and self.agreeing > 0:
            self.agreeing += 1
            self._return_after(sample_time)
        return self.used

    def _return_after(self, sample_time):
        """Let an excluded sensor return once it has passed for ``RETURN_TIME``."""
        if self.agreeing >= round(RETURN_TIME / sample_time):
            self.excluded, self.wild, self.agreeing = False, 0.0, 0
