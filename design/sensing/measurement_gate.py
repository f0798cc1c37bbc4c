"""What a DP computer keeps of one sensor whose measurements an innovation gate tests.

The rules are the accelerometer monitor's (``aff.design.sensing.accelerometer_monitor``),
for a sensor whose measurements are tested one by one against an estimator's
prediction (a position reference, the compass, the gyro):

- stale: a finite measurement identical to the one before, in every entry,
  for the gate's stale time (a frozen sensor) is not used until it changes:
  ``STALE_TIME`` for a position reference, which repeats its fix between
  updates, and one sample for a sensor read fresh every sample (the compass,
  the gyro);
- wild points: a measurement beyond the gate is not used, and adds one to a
  count that decays with the time constant ``WILD_MEMORY``; the count
  excludes the sensor on reaching ``WILD_LIMIT`` (four in a row);
- return: an excluded sensor comes back once its measurements have passed
  the gate for ``RETURN_TIME`` in a row.
"""

import numpy as np

from aff.design.sensing.accelerometer_monitor import RETURN_TIME, WILD_LIMIT, WILD_MEMORY

STALE_TIME = 2.0
"""How long [s] a measurement may repeat exactly before the sensor counts as frozen.

Longer than the update period of any position reference (a 1 Hz DGNSS
repeats its fix 49 times at 50 Hz)."""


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
        self.agreeing = 0                 # measurements within the gate in a row, excluded

    def decay(self, sample_time):
        """Let the wild-point count decay by one sample [s]."""
        self.wild *= 1.0 - sample_time / WILD_MEMORY

    def fresh(self, value, sample_time):
        """Note a finite measurement; whether it is fresh (not repeated for the stale time)."""
        value = np.asarray(value, dtype=float)
        self.stale = self.stale + 1 if (value == self.previous).all() else 0
        self.previous = value.copy()
        if self.stale > 0 and self.stale * sample_time >= self.stale_time:
            self.agreeing = 0
            return False
        return True

    def judge(self, agrees, sample_time):
        """Whether a fresh measurement is used, given whether it passed the gate."""
        used = agrees and not self.excluded
        if not agrees:
            self.wild += 1.0
            self.excluded = self.excluded or self.wild >= WILD_LIMIT
        if self.excluded:
            self.agreeing = self.agreeing + 1 if agrees else 0
            if self.agreeing >= round(RETURN_TIME / sample_time):
                self.excluded, self.wild, self.agreeing = False, 0.0, 0
        return used
