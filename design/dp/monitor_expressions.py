"""The accelerometer monitor as CasADi expressions: one sample of it inside the exported step.

This is ``aff.design.sensing.accelerometer_monitor.AccelerometerMonitor.check``
written with selections (``aff.design.dp.expressions``): every test is
evaluated, and its outcome chooses between values that are all finite. The
monitor's state travels in the step's state vector (:data:`MONITOR_FIELDS`):
the configuration is a number, 0 for the whole suite, 1 + i without sensor
i and -1 for none, as in the Python reference.
"""

import casadi as ca

from aff.design.dp.expressions import all_within, first_largest, identical, select
from aff.design.sensing.accelerometer_monitor import (BASELINE_TIME, RANGE, RETURN_TIME,
                                                      STALE_LIMIT, WILD_LIMIT, WILD_MEMORY)

MONITOR_FIELDS = ("u", "mu", "s", "baseline_variance", "baseline_count", "excluded", "wild",
                  "stale", "agreeing", "previous")
"""The monitor's entries of the step's state, in order."""


def monitor_sizes(count):
    """{field: size} of :data:`MONITOR_FIELDS` for a monitor of ``count`` = N sensors."""
    m = 3 * count - 6
    return {"u": 6, "mu": m, "s": m, "baseline_variance": 1, "baseline_count": 1,
            "excluded": 1, "wild": count, "stale": count, "agreeing": 1, "previous": 3 * count}


def monitor_values(monitor):
    """{field: values} of a Python monitor's state, for the step's state vector."""
    return {"u": monitor.u, "mu": monitor.mu, "s": monitor.s,
            "baseline_variance": [monitor.baseline_variance],
            "baseline_count": [monitor.baseline_count], "excluded": [monitor.excluded],
            "wild": monitor.wild, "stale": monitor.stale, "agreeing": [monitor.agreeing],
            "previous": monitor.previous}


class _Symbolic:
    """The state of one sample's monitor as expressions, changed as the reference changes it.

    Projections go through the orthonormal bases Q_i of range(V_i): the
    coefficients c_i = Q_i^T x give |P_i x|^2 = |c_i|^2 and P_i x = Q_i c_i.
    """

    def __init__(self, monitor, state):
        self.monitor, self.bases = monitor, [ca.DM(q) for q in monitor.matrices.bases]
        for name in MONITOR_FIELDS:
            setattr(self, name, state[name])
        self.wild = [self.wild[i] for i in range(monitor.count)]

    def coefficients(self, vector):
        """[Q_i^T vector for every sensor i]."""
        return [q.T @ vector for q in self.bases]

    def projection(self, sensor, coefficients):
        """P_sensor x from x's coefficients; zero when ``sensor`` names none (-1)."""
        return sum((sensor == i) * (q @ c) for i, (q, c) in
                   enumerate(zip(self.bases, coefficients)))

    def exclude(self, condition, sensor):
        """AccelerometerMonitor._exclude, taken when ``condition`` holds."""
        take = ca.logic_and(condition, self.excluded < 0)
        self.excluded = select(take, sensor, self.excluded)
        self.agreeing = select(take, 0, self.agreeing)

    @staticmethod
    def most_likely(coefficients):
        """AccelerometerMonitor._most_likely: the sensor with the largest |P_i x|^2."""
        return first_largest([ca.sumsqr(c) for c in coefficients])[0]

    def absorb(self, condition, rest_error):
        """AccelerometerMonitor._absorb, taken when ``condition`` holds."""
        h = self.monitor.h
        count = ca.fmin(self.baseline_count + 1, round(BASELINE_TIME / h))
        gain = ca.fmax(1.0 / count, h / BASELINE_TIME)
        self.baseline_count = select(condition, count, self.baseline_count)
        self.mu = select(condition, self.mu + gain * rest_error, self.mu)
        self.baseline_variance = select(
            condition, (1 - gain) ** 2 * self.baseline_variance + gain ** 2,
            self.baseline_variance)


def monitor_step(monitor, state, accelerations, omega):
    """One sample of the monitor; what ``AccelerometerMonitor.check`` computes.

    Parameters
    ----------
    monitor : aff.design.sensing.accelerometer_monitor.AccelerometerMonitor
        For its matrices, thresholds and sample time (not its state).
    state : dict
        The step's state blocks, :data:`MONITOR_FIELDS` among them.
    accelerations : casadi.SX
        (3N,) this sample's readings [m/s^2].
    omega : casadi.SX
        (3,) the angular rate used in this sample [rad/s].

    Returns
    -------
    (dict, casadi.SX, casadi.SX, list)
        The monitor's new state blocks, u (6,), the configuration and, per
        sensor, 1 if it is left out of this sample.
    """
    count, h = monitor.count, monitor.h
    t, matrices, sigma2 = monitor.thresholds, monitor.matrices, monitor.sigma2
    self = _Symbolic(monitor, state)
    readings = [accelerations[3 * i:3 * i + 3] for i in range(count)]
    previous = [state["previous"][3 * i:3 * i + 3] for i in range(count)]
    good = [all_within(reading, RANGE) for reading in readings]
    fresh = [ca.logic_and(g, ca.logic_not(identical(reading, before)))
             for g, reading, before in zip(good, readings, previous)]
    self.previous = ca.vertcat(*[select(g, reading, before)
                                 for g, reading, before in zip(good, readings, previous)])
    stale = [select(fresh[i], 0, state["stale"][i] + 1) for i in range(count)]
    self.wild = [w * (1.0 - h / WILD_MEMORY) for w in self.wild]
    for i in range(count):
        self.exclude(stale[i] >= STALE_LIMIT, i)
    out = [ca.logic_or(ca.logic_not(fresh[i]), self.excluded == i) for i in range(count)]
    zeroed = ca.vertcat(*[select(fresh[i], readings[i], 0) for i in range(count)])
    rate = ca.vertcat(omega[0] ** 2, omega[1] ** 2, omega[2] ** 2, omega[0] * omega[1],
                      omega[0] * omega[2], omega[1] * omega[2])
    residual = ca.DM(matrices.parity) @ (zeroed - ca.DM(matrices.rate) @ rate)
    error = residual - self.mu
    missing = sum(out)
    single = sum(out[i] * (1 + i) for i in range(count))
    config = select(missing == 0, 0, select(missing == 1, single, -1))
    left_out = config - 1                       # the sensor whose directions the tests drop

    # AccelerometerMonitor._test
    testing = config >= 0
    first = ca.logic_and(testing, self.baseline_count == 0)
    error_parts = self.coefficients(error)
    rest_error = error - self.projection(left_out, error_parts)
    self.absorb(ca.logic_and(first, config == 0), rest_error)    # the whole suite starts it
    testing = ca.logic_and(testing, ca.logic_not(first))
    whole = config == 0
    scale = sigma2 * (1.0 + self.baseline_variance)
    wild = ca.logic_and(testing, ca.dot(error, rest_error)
                        > scale * select(whole, t.sample, t.sample_rest))
    suspect = self.most_likely(error_parts)
    counted = ca.logic_and(wild, whole)
    self.wild = [select(ca.logic_and(counted, suspect == i), w + 1.0, w)
                 for i, w in enumerate(self.wild)]
    wild_count = sum((suspect == i) * w for i, w in enumerate(self.wild))
    self.exclude(ca.logic_and(counted, wild_count >= WILD_LIMIT), suspect)
    after_wild = select(whole, 1 + suspect, -1)

    watching = ca.logic_and(testing, ca.logic_not(wild))
    excluded_fresh = sum((self.excluded == i) * fresh[i] for i in range(count))
    everything = ca.logic_and(ca.logic_and(self.excluded >= 0, excluded_fresh), missing == 1)
    s_parts = self.coefficients(self.s)
    dropped = self.projection(left_out, error_parts) - self.projection(left_out, s_parts)
    watched = select(everything, error - self.s, error - self.s - dropped)
    self.s = select(watching, self.s + monitor.window_gain * watched, self.s)
    s_parts = self.coefficients(self.s)
    scale = sigma2 * (monitor.window_variance + self.baseline_variance)
    rest_s = self.s - self.projection(left_out, s_parts)
    changed = ca.logic_and(watching, ca.dot(self.s, rest_s)
                           > scale * select(whole, t.window, t.window_rest))
    culprit = self.most_likely(s_parts)
    explained = sum((culprit == i) * ca.sumsqr(c) for i, c in enumerate(s_parts))
    isolated = ca.logic_and(ca.logic_and(changed, whole),
                            ca.sumsqr(self.s) - explained <= scale * t.window_rest)
    self.exclude(isolated, culprit)
    after_change = select(isolated, 1 + culprit, -1)
    self.absorb(ca.logic_and(watching, ca.logic_not(changed)), rest_error)
    config = select(wild, after_wild, select(changed, after_change, config))

    # AccelerometerMonitor._restore, with the baseline variance after this sample's update
    scale = sigma2 * (monitor.window_variance + self.baseline_variance)
    excluded_fresh = sum((self.excluded == i) * fresh[i] for i in range(count))
    agreement = sum((self.excluded == i) * ca.sumsqr(c) for i, c in enumerate(s_parts))
    agrees = ca.logic_and(ca.logic_and(config >= 0, excluded_fresh),
                          agreement <= scale * t.agreement)
    agreeing = select(agrees, self.agreeing + 1, 0)
    back = ca.logic_and(self.excluded >= 0, agreeing >= round(RETURN_TIME / h))
    self.wild = [select(ca.logic_and(back, self.excluded == i), 0, w)
                 for i, w in enumerate(self.wild)]
    self.agreeing = select(self.excluded >= 0, select(back, 0, agreeing), self.agreeing)
    self.excluded = select(back, -1, self.excluded)

    # u = E a_c - K (r - mu) of the configuration, with the baseline after this sample
    deviation = residual - self.mu
    transfer = sum((config == k) * (ca.DM(matrices.bias_transfer[k]) @ deviation)
                   for k in range(1, count + 1))
    u = select(config >= 0, ca.DM(matrices.estimation) @ zeroed - transfer, self.u)
    out = [ca.logic_or(out[i], config == 1 + i) for i in range(count)]
    new = {"u": u, "mu": self.mu, "s": self.s, "baseline_variance": self.baseline_variance,
           "baseline_count": self.baseline_count, "excluded": self.excluded,
           "wild": ca.vertcat(*self.wild), "stale": ca.vertcat(*stale),
           "agreeing": self.agreeing, "previous": self.previous}
    return new, u, config, out
