"""Fault detection, isolation and exclusion of single accelerometers of a suite, once per sample.

The residual. With the gyro's omega the rotation terms of the readings are
known, and the parity residual r = V (a_c - G_w omega_bar(omega)) of
``aff.models.sensors.parity`` is zero for every rigid motion: it is the sum
of the sensors' errors as V sees them, m = 3N - 6 numbers per sample. The
gyro's own noise d_omega enters as 2 |omega| |l| |d_omega|, 3e-4 m/s^2 at
DP rates (0.05 rad/s, 3 m, 1e-3 rad/s): a thousandth of the accelerometer
noise's variance, and left out of the noise model.

Calibration. Each sensor carries a constant bias b_0 from calibration, and r
a constant mean V b_0 with it. The baseline mu is the running mean of r: the
average of every sample taken in so far, then, once ``BASELINE_TIME`` worth
have been, an exponentially weighted one with that time constant (weight
beta_k = max(1 / k, h / BASELINE_TIME) for the k-th sample). Its variance per
unit noise variance, v_k = (1 - beta_k)^2 v_(k-1) + beta_k^2, enters every
test below. A fault is a change of r from mu: a bias present from the start,
or one that grows more slowly than the baseline follows, counts as
calibration.

The tests (sigma: the accelerometer noise per axis the design's observer is
tuned for; thresholds from the chi-square distribution at
``FALSE_ALARMS_PER_HOUR`` each, so at most twice that for the two):

- wild point, every sample: d = |r - mu|^2 / (sigma^2 (1 + v)) against the
  chi-square quantile with m degrees of freedom whose tail is the rate per
  sample;
- change of mean: s, the average of r - mu over ``WINDOW_TIME`` (weight
  beta = h / WINDOW_TIME per sample), whose stationary variance is sigma^2
  c with c = beta / (2 - beta); D = |s|^2 / (sigma^2 (c + v)) against the
  same per-sample quantile. Successive values of D are correlated, and
  the union bound over the samples of an hour keeps the rate within the
  stated one whatever the correlation (taking one window as one independent
  test instead would not: an exponentially weighted average crosses a level
  more often than once per time constant). sigma^2 (c + v) slightly
  overstates the variance of s - it leaves out that mu and s share their
  recent samples - which errs on the safe side too;
- staleness: a reading that is not finite, beyond ``RANGE``, or on all three
  axes identical to the one before (a frozen sensor: live noise never
  repeats a floating-point reading) is not used in that sample.

Isolation. A test that fires on the full suite names the sensor i with the
largest |P_i x|^2 (x: r - mu or s), the GLR of "sensor i alone is at fault"
(``aff.models.sensors.parity``). For the change of mean the rest must then
pass their own test, |(I - P_i) s|^2 within the quantile with m - 3 degrees
of freedom; otherwise no single sensor explains the change and nothing is
excluded.

What follows (the sensors' flags go into the DP computer's status):

- a wild point: that sensor's reading is not used in this sample, and
  neither r nor mu nor s take this sample in. Each adds one to the sensor's
  count, which decays with the time constant ``WILD_MEMORY`` and excludes
  the sensor on reaching ``WILD_LIMIT``: four wild points in a row, or more
  spread over a second or two (a noisy sensor);
- a change of mean isolated to sensor i excludes it from that sample on;
- ``STALE_LIMIT`` stale readings in a row exclude the sensor (a drop-out or a
  freeze; shorter gaps just skip samples).

At most one sensor is out at a time (the single failure of DP class 2 and 3).
With sensor i out, (a_co, alpha) come from the others and the gyro,
u = E_-i (a_c - G_w omega_bar) + K_i mu, computed as E a_c - K_i (r - mu)
with sensor i's entries of a_c zeroed (``aff.models.sensors.parity``: the
K_i mu term keeps the collective bias of eq. (29), so the observer's b_l
estimate holds across the switch). The tests then run on the others'
parity space (I - P_i) alone, where a second fault is detected but cannot be
isolated; mu is updated there only, so that its P_i part keeps what sensor
i read before its fault. While a second sensor is out, or the others' tests
fire, the suite gives no acceleration: u holds its last value and the computer's AFF falls
back to integral action (``STATUS["accelerometers"]``).

Return to service. An excluded sensor whose readings are fresh keeps feeding
s, and comes back once |P_i s|^2 / (sigma^2 (c + v)) stays within the
quantile with 3 degrees of freedom for ``RETURN_TIME``: its readings again
agree with the others' as they did before the fault. A sample in which the
suite gives no acceleration (s not updated) restarts that count.

The baseline starts with a sample of the whole suite: until one arrives, no
sample is taken into it (a sensor missing then would never have its
calibration learnt).
"""

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from aff.models.sensors.parity import FALSE_ALARMS_PER_HOUR, detection_threshold, suite_redundancy

BASELINE_TIME = 60.0
"""Time constant [s] of the baseline mu of the parity residual."""

WINDOW_TIME = 0.5
"""Time constant [s] of the residual's short average s, the change-of-mean test."""

WILD_MEMORY = 1.0
"""Time constant [s] with which a sensor's count of wild points decays."""

WILD_LIMIT = 3.0
"""Count of wild points at which a sensor is excluded."""

STALE_LIMIT = 25
"""Stale readings in a row (0.5 s at 50 Hz) that exclude a sensor."""

RETURN_TIME = 10.0
"""How long [s] an excluded sensor must agree with the others before it comes back."""

RANGE = 1e3
"""Largest |reading| [m/s^2] of a good reading (100 g)."""

MAX_SENSORS = 12
"""The most accelerometers a suite of a DP computer holds: the monitor names each by a status
bit of its own, and they fit in a 32-bit status beside the other sensors' bits."""

UNKNOWN_BASELINE = 1e30
"""v before the first sample: the baseline is unknown, so no test can fire."""


def window_variance(sample_time):
    """c = beta / (2 - beta), beta = h / WINDOW_TIME: the variance of s per unit noise variance."""
    gain = sample_time / WINDOW_TIME
    return gain / (2.0 - gain)


@lru_cache(maxsize=16)
def _thresholds(dimension, sample_time):
    """The chi-square thresholds of :class:`MonitorThresholds`, at the rate per sample."""
    whole = detection_threshold(dimension, FALSE_ALARMS_PER_HOUR, sample_time)
    rest = detection_threshold(dimension - 3, FALSE_ALARMS_PER_HOUR, sample_time)
    return whole, rest, whole, rest, detection_threshold(3, FALSE_ALARMS_PER_HOUR, sample_time)


@dataclass(frozen=True)
class MonitorThresholds:
    """The chi-square thresholds of the monitor's tests (module docstring)."""

    sample: float        # wild point, full suite (m dof)
    sample_rest: float   # wild point, one sensor out (m - 3 dof)
    window: float        # change of mean, full suite
    window_rest: float   # change of mean, one sensor out
    agreement: float     # return to service (3 dof)

    @classmethod
    def of(cls, dimension, sample_time):
        return cls(*_thresholds(dimension, sample_time))


@dataclass(frozen=True)
class MonitorOutput:
    """What the monitor makes of one sample."""

    u: np.ndarray        # (a_co, alpha) for the observer [m/s^2, rad/s^2]
    config: int          # 0: every sensor; 1 + i: all but sensor i; -1: no acceleration
    out: np.ndarray      # (N,) bool: sensor not used in this sample


class AccelerometerMonitor:
    """The single-fault monitor of one suite (module docstring).

    Parameters
    ----------
    levers : (N, 3) array_like
        The suite's sensor positions [m].
    sample_time : float
        h [s].
    noise : float
        sigma, the white noise per sensor axis [m/s^2].
    u : (6,) array_like
        What u is before the first usable sample.
    """

    def __init__(self, levers, sample_time, noise, u):
        self.matrices = suite_redundancy(levers)
        self.h, self.sigma2 = float(sample_time), float(noise) ** 2
        count, m = self.matrices.count, self.matrices.dimension
        self.thresholds = MonitorThresholds.of(m, self.h)
        self._projectors = self.matrices.projectors
        self._rests = np.array([np.eye(m)] + [np.eye(m) - p for p in self._projectors])
        self.window_gain = self.h / WINDOW_TIME
        self.window_variance = window_variance(self.h)
        self.mu, self.s = np.zeros(m), np.zeros(m)
        self.baseline_variance, self.baseline_count = UNKNOWN_BASELINE, 0
        self.excluded = -1                   # the excluded sensor, or -1
        self.wild, self.stale = np.zeros(count), np.zeros(count, dtype=int)
        self.agreeing = 0                    # samples the excluded sensor has agreed in a row
        self.previous = np.zeros(3 * count)     # what a first reading is compared with
        self.u = np.asarray(u, dtype=float).copy()

    @property
    def count(self):
        """N, the sensors of the suite."""
        return self.matrices.count

    def check(self, readings, omega):
        """One sample: test the readings, exclude or restore a sensor, estimate u.

        Parameters
        ----------
        readings : (3N,) array_like
            This sample's stacked readings a_c [m/s^2]; any entry may be NaN.
        omega : (3,) array_like
            The angular rate the DP computer uses in this sample [rad/s].

        Returns
        -------
        MonitorOutput
        """
        by_sensor = np.asarray(readings, dtype=float).reshape(-1, 3)
        previous = self.previous.reshape(-1, 3)                  # a view: updated in place
        good = (np.abs(by_sensor) <= RANGE).all(axis=1)
        fresh = good & ~(by_sensor == previous).all(axis=1)
        previous[good] = by_sensor[good]
        self.stale += 1
        self.stale[fresh] = 0
        self.wild *= 1.0 - self.h / WILD_MEMORY
        for i in np.flatnonzero(self.stale >= STALE_LIMIT):
            self._exclude(i)
        out = ~fresh
        if self.excluded >= 0:
            out[self.excluded] = True
        zeroed = by_sensor * fresh[:, None]
        zeroed[~fresh] = 0.0                                    # NaN * 0 is NaN
        zeroed = zeroed.ravel()
        w0, w1, w2 = omega
        rate = np.array([w0 * w0, w1 * w1, w2 * w2, w0 * w1, w0 * w2, w1 * w2])
        residual = self.matrices.parity @ (zeroed - self.matrices.rate @ rate)
        error = residual - self.mu
        missing = np.flatnonzero(out)
        config = 0 if missing.size == 0 else (1 + int(missing[0]) if missing.size == 1 else -1)
        config = self._test(error, config, fresh, out)
        self._restore(fresh, config)
        if config >= 0:
            self.u = (self.matrices.estimation @ zeroed
                      - self.matrices.bias_transfer[config] @ (residual - self.mu))
        if config > 0:
            out[config - 1] = True
        return MonitorOutput(self.u.copy(), config, out)

    def _test(self, error, config, fresh, out):
        """The wild-point and change-of-mean tests; the configuration they leave."""
        if config < 0:
            return config
        t, rest = self.thresholds, self._rests[config]     # the directions the tests use
        if self.baseline_count == 0:          # a sample of the whole suite starts the baseline
            if config == 0:
                self._absorb(error, rest)
            return config
        scale = self.sigma2 * (1.0 + self.baseline_variance)
        if error @ rest @ error > scale * (t.sample if config == 0 else t.sample_rest):
            if config > 0:
                return -1                          # a second sensor: cannot be isolated
            wild = self._most_likely(error)
            self.wild[wild] += 1.0
            if self.wild[wild] >= WILD_LIMIT:
                self._exclude(wild)
            return 1 + wild
        watched = self._rests[0] if (self.excluded >= 0 and fresh[self.excluded]
                                            and out.sum() == 1) else rest
        self.s += self.window_gain * watched @ (error - self.s)
        scale = self.sigma2 * (self.window_variance + self.baseline_variance)
        if self.s @ rest @ self.s > scale * (t.window if config == 0 else t.window_rest):
            if config > 0:
                return -1
            suspect = self._most_likely(self.s)
            remainder = self.s - self._projectors[suspect] @ self.s
            if remainder @ remainder > scale * t.window_rest:
                return -1                          # no single sensor explains it
            self._exclude(suspect)
            return 1 + suspect
        self._absorb(error, rest)
        return config

    def _most_likely(self, vector):
        """The sensor whose fault best explains ``vector`` (largest |P_i vector|^2)."""
        return int(np.argmax([vector @ p @ vector for p in self._projectors]))

    def _absorb(self, error, rest):
        """Take this sample into the baseline, in the directions ``rest``."""
        self.baseline_count = min(self.baseline_count + 1, round(BASELINE_TIME / self.h))
        gain = max(1.0 / self.baseline_count, self.h / BASELINE_TIME)
        self.mu += gain * rest @ error
        self.baseline_variance = (1.0 - gain) ** 2 * self.baseline_variance + gain ** 2

    def _exclude(self, sensor):
        """Exclude ``sensor`` unless one is already out."""
        if self.excluded < 0:
            self.excluded, self.agreeing = int(sensor), 0

    def _restore(self, fresh, config):
        """Count the excluded sensor's agreement; bring it back after ``RETURN_TIME``."""
        i = self.excluded
        if i < 0:
            return
        scale = self.sigma2 * (self.window_variance + self.baseline_variance)
        agrees = config >= 0 and fresh[i] and self.s @ self._projectors[i] @ self.s <= (
            scale * self.thresholds.agreement)
        self.agreeing = self.agreeing + 1 if agrees else 0
        if self.agreeing >= round(RETURN_TIME / self.h):
            self.excluded, self.agreeing, self.wild[i] = -1, 0, 0.0
