"""The heading filter: the compasses, the gyro and the accelerometers' alpha_z check each other.

A DP vessel has one to three compasses and a rate gyro for yaw, and the
accelerometer suite measures the yaw acceleration alpha_z too (eq. (29),
through the observer of ``aff.design.sensing.observer``), so at least three
sensors tell of one rotation. The filter's state is x = (psi, r, b): heading [rad], yaw rate
[rad/s] and the gyro's bias [rad/s], with

    psi_(k+1) = psi_k + h r_k + h^2 / 2 alpha_k,   r_(k+1) = r_k + h alpha_k,
    b_(k+1) = b_k + w_b,

alpha_k the observer's alpha_z estimate of sample k, whose noise (its
variance from the accelerometers' covariance) and the bias random walk w_b
are the process noise. Each compass measures psi, the gyro r + b; each is
tested by its normalised innovation squared against the chi-square quantile
with one degree of freedom at ``FALSE_ALARMS_PER_HOUR`` per sample, and
goes through its own ``aff.design.sensing.measurement_gate.MeasurementGate``
(held, stale, wild points, exclusion, return). A compass may be slower than
the filter: a reading it repeats is held, and only a new one is tested (one
held for ``STALE_TIME`` is a frozen compass); the gyro is read anew every
sample, so a reading it repeats is stale at once. The compasses are tested
against the predicted psi, each on its own, and the n new ones that pass are
taken as one measurement, their mean, with the noise variance R / n (the compasses
share the design's noise model, as the position references do); with one
compass this is the single compass's update. Updates are sequential scalar
Kalman updates, the compasses first. The headings are taken unwrapped, as
the DP computer's compass inputs are.

Voting. With three compasses, one that fails is outvoted: the other two
hold the filter's psi, so a step, a drift or a freeze of the third soon
leaves the gate, and four rejected readings in a row exclude it. With two,
a failing compass is found the same way as long as the gyro and alpha_z
hold psi between them (they do for the length of a gate, not for ever).

A step of a gyro bias shows at once in the gyro's innovation, since the
filter's r follows alpha and the compass; a step of the compass in the
compass's. A slow drift of the gyro is taken into b: without a fault, b's
estimate is its own estimation error, whose variance P_bb bounds (the
random walk of b it assumes makes P_bb the larger), so b_hat^2 / P_bb
beyond the same quantile (:attr:`gyro_biased`) says the gyro has drifted,
at a false-alarm rate no higher than the stated one,
and the DP computer then uses its rate less b_hat. A slow drift of the
compass is followed until it leaves the gate.

Return of the gyro. While the gyro is excluded nothing measures b, so
b_hat stays where the fault left it: after a drift that ends, the drifted
value, against which a healthy gyro never agrees. An excluded gyro is
therefore judged against the bias it had when it was last used unflagged,
b_0 (:attr:`healthy_bias`): it returns once it has agreed with r_hat + b_0
for the return time, as it did before its fault, and b_hat restarts at b_0.
"""

import numpy as np

from aff.design.sensing.measurement_gate import MeasurementGate
from aff.models.sensors.compasses import MAX_COMPASSES
from aff.models.sensors.parity import FALSE_ALARMS_PER_HOUR, detection_threshold

INITIAL_SPREAD = (0.1, 0.1, 0.01)
"""Standard deviations of the initial (psi, r, b) [rad, rad/s, rad/s]."""


class HeadingFilter:
    """(psi, r, b) from the compasses, the gyro's r and alpha_z (module docstring).

    Parameters
    ----------
    sample_time : float
        h [s].
    noise : aff.design.sensing.observer_noise.ObserverNoise
        ``heading`` (each compass), ``gyro`` and ``bias_walk``.
    compasses : int
        K, the compasses it reads (1 to ``MAX_COMPASSES``).
    """

    def __init__(self, sample_time, noise, compasses=1):
        if not 1 <= compasses <= MAX_COMPASSES:
            raise ValueError(f"{compasses} compasses; the DP computer reads 1 to "
                             f"{MAX_COMPASSES}")
        h = self.h = float(sample_time)
        self.x, self.p = np.zeros(3), np.diag(np.square(INITIAL_SPREAD))
        self.started = False                        # once a compass heading set psi
        self.compass_noise, self.gyro_noise = noise.heading ** 2, noise.gyro ** 2
        self.bias_walk = noise.bias_walk ** 2 * h
        self.gate = detection_threshold(1, FALSE_ALARMS_PER_HOUR, h)
        self.transition = np.array([[1.0, h, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        self.input = np.array([h * h / 2.0, h, 0.0])
        self.input_outer = np.outer(self.input, self.input)
        self.compasses = [MeasurementGate(1) for _ in range(compasses)]
        self.gyro = MeasurementGate(3, 0.0)                 # read anew every sample
        self.healthy_bias = 0.0     # b_hat when the gyro was last used unflagged [rad/s]

    def update(self, headings, headings_good, gyro, gyro_good):
        """Test and take this sample's compass headings (K,) [rad] and gyro rate (3,) [rad/s].

        ``headings_good`` (K,) and ``gyro_good`` say whether each passed the
        DP computer's own checks (finite, in range). Returns (which compasses
        are good (K,) bool: their new reading used, or held after one that was;
        whether the gyro's rate was used).
        """
        h = self.h
        self.gyro.decay(h)
        good = self._take_compasses(np.asarray(headings, dtype=float), headings_good)
        gyro_used = False
        if gyro_good and self.gyro.fresh(gyro, h):
            excluded = self.gyro.excluded             # then judged at its healthy bias
            measured = gyro[2] - (self.healthy_bias - self.x[2] if excluded else 0.0)
            gyro_used = self._take(np.array([0.0, 1.0, 1.0]), measured, self.gyro_noise,
                                   self.gyro)
            if excluded and not self.gyro.excluded:  # back: b_hat restarts at that bias
                self.x[2] = self.healthy_bias
            if gyro_used and not self.gyro_biased:
                self.healthy_bias = float(self.x[2])
        return good, gyro_used

    def _take_compasses(self, headings, headings_good):
        """Gate each new compass reading against the predicted psi, update with the mean of
        those that pass (the first of all sets psi); which compasses are good (used, or held
        after a reading that was), (K,) bool."""
        h = self.h
        used = np.array([gate.receive([heading], good, h) for heading, good, gate in
                         zip(headings, headings_good, self.compasses)])
        good = np.array([gate.held and gate.used for gate in self.compasses])
        if self.started:
            innovations = headings - self.x[0]
            variance = self.p[0, 0] + self.compass_noise
            for k in np.flatnonzero(used):
                used[k] = self.compasses[k].judge(
                    bool(innovations[k] * innovations[k] <= self.gate * variance), h)
        else:
            for k in np.flatnonzero(used):
                self.compasses[k].used = True
        good |= used
        count = int(used.sum())
        if count:
            heading = float(np.sum(headings[used])) / count
            if not self.started:
                self.x[0], self.p[0, :], self.p[:, 0] = heading, 0.0, 0.0
                self.p[0, 0], self.started = self.compass_noise / count, True
            else:
                self._update(np.array([1.0, 0.0, 0.0]), heading, self.compass_noise / count)
        return good

    def _take(self, row, measured, noise, gate):
        """Gate one scalar measurement = row x + noise; update with it if used."""
        innovation = measured - row @ self.x
        variance = row @ (self.p @ row) + noise
        used = gate.judge(bool(innovation * innovation <= self.gate * variance), self.h)
        if used:
            self._update(row, measured, noise)
        return used

    def _update(self, row, measured, noise):
        """The Kalman update with one scalar measurement = row x + noise (variance)."""
        innovation = measured - row @ self.x
        shared = self.p @ row
        gain = shared / (row @ shared + noise)
        self.x = self.x + gain * innovation
        self.p = self.p - gain[:, None] * shared

    def predict(self, alpha, alpha_variance):
        """Advance one sample with the yaw acceleration alpha [rad/s^2] and its variance."""
        self.x = self.transition @ self.x + self.input * alpha
        self.p = (self.transition @ self.p @ self.transition.T
                  + alpha_variance * self.input_outer)
        self.p[2, 2] += self.bias_walk

    @property
    def heading(self):
        """psi estimate [rad]."""
        return float(self.x[0])

    @property
    def gyro_biased(self):
        """Whether b_hat is beyond what its estimation error explains (module docstring)."""
        return bool(self.x[2] * self.x[2] > self.gate * self.p[2, 2])

    @property
    def bias(self):
        """b estimate [rad/s]: the gyro's yaw-rate bias."""
        return float(self.x[2])

    @property
    def rate(self):
        """r estimate [rad/s]: the filtered yaw rate."""
        return float(self.x[1])
