"""Voting among a DP computer's rate gyros: the median on every axis, a gate, exclusion, return.

The heading filter (``aff.design.sensing.heading_filter``) checks the gyro's
yaw rate against the compasses and the accelerometers' alpha_z, but nothing
in a 3-DOF DP computer checks its roll and pitch rates, through which a
drifting or noisy gyro turns the observer's gravity estimate. With G >= 2
gyros they check each other. Per sample:

1. a gyro is a candidate when its reading is finite, within ``rate_range``
   (|omega| h, as the DP computer's own range check) and fresh: not an exact
   repeat of its last reading (a gyro is read anew every sample, so a frozen
   one is stale at once; ``aff.design.sensing.measurement_gate``);
2. the vote is the median, per axis, of the candidates that are not
   excluded (of all candidates if every one is): with three gyros one faulty
   reading cannot move it beyond the other two on any axis;
3. each candidate is judged by its squared distance from the vote,
   |omega_k - m|^2 <= 2 sigma^2 c, with sigma the design's gyro noise and c
   the chi-square quantile with three degrees of freedom at
   ``FALSE_ALARMS_PER_HOUR`` per sample: the difference of two healthy
   gyros has variance 2 sigma^2 per axis, and the vote lies between healthy
   readings, nearer than the other gyros, so the rate is conservative (at a
   tail of 1e-3, three healthy gyros were rejected 1.1e-5 times per reading
   in a Monte Carlo of 2e6 samples). Its gate counts the rejections as wild
   points (four in a row exclude the gyro, which returns after agreeing for
   the return time);
4. the rate the DP computer uses is the median, per axis, of the gyros that
   passed (of two, their mean): while a failing gyro's readings are still
   within the gate, it cannot draw the rate beyond the healthy ones, as a
   mean would (by a third of a slow drift, which the heading filter would
   take for the gyro's own bias). With none, the rate is lost (the DP
   computer then holds its last good rate).

With one gyro the vote is that gyro (its distance from itself is zero); with
two that disagree beyond the gate neither is used, since nothing says which
one is right.
"""

import math

import numpy as np

from aff.design.sensing.measurement_gate import MeasurementGate
from aff.design.sensing.voting import median_of_rows
from aff.models.sensors.gyros import MAX_GYROS
from aff.models.sensors.parity import FALSE_ALARMS_PER_HOUR, detection_threshold


class GyroVote:
    """The gates and the vote of G rate gyros (module docstring).

    Parameters
    ----------
    count : int
        G, the gyros read (1 to ``MAX_GYROS``).
    sample_time : float
        h [s].
    noise : float
        sigma, the standard deviation of one gyro's noise per axis [rad/s].
    rate_range : float
        Largest |omega| h [rad] of a candidate reading.
    """

    def __init__(self, count, sample_time, noise, rate_range):
        if not 1 <= count <= MAX_GYROS:
            raise ValueError(f"{count} gyros; the DP computer reads 1 to {MAX_GYROS}")
        self.h, self.rate_range = float(sample_time), float(rate_range)
        self.gates = [MeasurementGate(3, 0.0) for _ in range(count)]
        self.gate = 2.0 * noise ** 2 * detection_threshold(3, FALSE_ALARMS_PER_HOUR, sample_time)

    def vote(self, readings):
        """The rate to use and which gyros were used, from one sample's readings (3G,) [rad/s].

        Returns
        -------
        rate : (3,) ndarray
            The median of the gyros used [rad/s]; NaN if none was.
        used : (G,) ndarray of bool
        """
        h = self.h
        readings = np.asarray(readings, dtype=float).reshape(-1, 3)[:len(self.gates)]
        candidates = np.zeros(len(self.gates), dtype=bool)
        for k, (reading, gate) in enumerate(zip(readings, self.gates)):
            gate.decay(h)
            candidates[k] = (bool(np.isfinite(reading).all())
                             and math.hypot(*reading) * h <= self.rate_range
                             and gate.fresh(reading, h))
        trusted = candidates & ~np.array([gate.excluded for gate in self.gates])
        pool = trusted if trusted.any() else candidates
        used = np.zeros(len(self.gates), dtype=bool)
        if pool.any():
            median = median_of_rows(readings[pool])
            for k in np.flatnonzero(candidates):
                difference = readings[k] - median
                used[k] = self.gates[k].judge(bool(difference @ difference <= self.gate), h)
        if not used.any():
            return np.full(3, np.nan), used
        return median_of_rows(readings[used]), used
