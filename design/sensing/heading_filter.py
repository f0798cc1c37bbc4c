"""The heading filter: compass, gyro and the accelerometers' angular acceleration check each other.

A DP vessel has one compass and one rate gyro for yaw, but the accelerometer
suite measures the yaw acceleration alpha_z too (eq. (29), through the
observer of ``aff.design.sensing.observer``), so three sensors tell of one
rotation. The filter's state is x = (psi, r, b): heading [rad], yaw rate
[rad/s] and the gyro's bias [rad/s], with

    psi_(k+1) = psi_k + h r_k + h^2 / 2 alpha_k,   r_(k+1) = r_k + h alpha_k,
    b_(k+1) = b_k + w_b,

alpha_k the observer's alpha_z estimate of sample k, whose noise (its
variance from the accelerometers' covariance) and the bias random walk w_b
are the process noise. The compass measures psi, the gyro r + b; each is
tested by its normalised innovation squared against the chi-square quantile
with one degree of freedom at ``FALSE_ALARMS_PER_HOUR`` per sample, and
goes through a ``aff.design.sensing.measurement_gate.MeasurementGate``
(stale, wild points, exclusion, return; both are read anew every sample, so
a reading repeated exactly is stale at once). Updates are sequential scalar
Kalman updates, the compass first. The heading is taken unwrapped, as the
DP computer's compass input is.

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
from aff.models.sensors.parity import FALSE_ALARMS_PER_HOUR, detection_threshold

INITIAL_SPREAD = (0.1, 0.1, 0.01)
"""Standard deviations of the initial (psi, r, b) [rad, rad/s, rad/s]."""


class HeadingFilter:
    """(psi, r, b) from the compass, the gyro's r and alpha_z (module docstring).

    Parameters
    ----------
    sample_time : float
        h [s].
    noise : aff.design.sensing.observer_noise.ObserverNoise
        ``heading`` (compass), ``gyro`` and ``bias_walk``.
    """

    def __init__(self, sample_time, noise):
        h = self.h = float(sample_time)
        self.x, self.p = np.zeros(3), np.diag(np.square(INITIAL_SPREAD))
        self.started = False                        # once a compass heading set psi
        self.compass_noise, self.gyro_noise = noise.heading ** 2, noise.gyro ** 2
        self.bias_walk = noise.bias_walk ** 2 * h
        self.gate = detection_threshold(1, FALSE_ALARMS_PER_HOUR, h)
        self.transition = np.array([[1.0, h, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        self.input = np.array([h * h / 2.0, h, 0.0])
        self.compass, self.gyro = MeasurementGate(1, 0.0), MeasurementGate(3, 0.0)   # read anew
                                                                            # every sample
        self.healthy_bias = 0.0     # b_hat when the gyro was last used unflagged [rad/s]

    def update(self, heading, heading_good, gyro, gyro_good):
        """Test and take this sample's compass heading [rad] and gyro rate (3,) [rad/s].

        ``heading_good`` and ``gyro_good`` say whether each passed the DP
        computer's own checks (finite, in range). Returns whether each was used.
        """
        h = self.h
        self.compass.decay(h)
        self.gyro.decay(h)
        compass_used = False
        if heading_good and self.compass.fresh([heading], h):
            if not self.started:
                self.x[0], self.p[0, :], self.p[:, 0] = heading, 0.0, 0.0
                self.p[0, 0], self.started, compass_used = self.compass_noise, True, True
            else:
                compass_used = self._take(np.array([1.0, 0.0, 0.0]), heading, self.compass_noise,
                                          self.compass)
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
        return compass_used, gyro_used

    def _take(self, row, measured, noise, gate):
        """Gate one scalar measurement = row x + noise; update with it if used."""
        innovation = measured - row @ self.x
        shared = self.p @ row
        variance = row @ shared + noise
        used = gate.judge(bool(innovation * innovation <= self.gate * variance), self.h)
        if used:
            gain = shared / variance
            self.x = self.x + gain * innovation
            self.p = self.p - np.outer(gain, shared)
        return used

    def predict(self, alpha, alpha_variance):
        """Advance one sample with the yaw acceleration alpha [rad/s^2] and its variance."""
        self.x = self.transition @ self.x + self.input * alpha
        self.p = (self.transition @ self.p @ self.transition.T
                  + alpha_variance * np.outer(self.input, self.input))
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
