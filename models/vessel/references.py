"""Desired trajectories eta_d(t) with eta_d'(t) and eta_d''(t) for DP.

Setpoint changes pass through a third-order reference filter per degree of
freedom (Fossen 2021, Section 12.1.1),

    eta_d''' + (2 zeta + 1) w eta_d'' + (2 zeta + 1) w^2 eta_d' + w^3 eta_d = w^3 eta_sp,

a critically shaped low-pass (a first-order stage in series with a
second-order one), so eta_d, eta_d' and eta_d'' are continuous even when the
setpoint steps. A constant drift velocity moves the whole reference, which
is the moving positioning frame of Section V: the vessel holds a setpoint in a
frame that travels through the ice.
"""

import numpy as np
from scipy.linalg import expm

from aff.models.errors import ConfigError


class SetpointReference:
    """A smoothed sequence of setpoints, optionally in a drifting frame.

    Parameters
    ----------
    setpoints : sequence of (float, (3,) array_like)
        (time [s], (x [m], y [m], psi [rad])) pairs; each setpoint holds from
        its time on. The first time is the start, the first setpoint the
        initial value of eta_d.
    bandwidth : float
        w [rad/s] > 0 of the reference filter.
    damping : float
        zeta > 0.
    drift_velocity : (2,) array_like
        Velocity of the positioning frame in NED (x, y) [m/s].
    """

    def __init__(self, setpoints, bandwidth=0.2, damping=1.0, drift_velocity=(0.0, 0.0)):
        if not setpoints:
            raise ConfigError("reference: expected at least one setpoint")
        times = [float(t) for t, _ in setpoints]
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ConfigError("reference: setpoint times must increase strictly")
        if not bandwidth > 0.0 or not damping > 0.0:
            raise ConfigError(f"reference: expected bandwidth > 0 and damping > 0, got "
                              f"{bandwidth}, {damping}")
        self.times = np.array(times)
        self.values = np.array([np.asarray(v, dtype=float).reshape(3) for _, v in setpoints])
        self.bandwidth, self.damping = float(bandwidth), float(damping)
        self.drift = np.array([drift_velocity[0], drift_velocity[1], 0.0], dtype=float)
        w, z = self.bandwidth, self.damping
        self._a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0],
                            [-w ** 3, -(2 * z + 1) * w ** 2, -(2 * z + 1) * w]])
        self._b = np.array([0.0, 0.0, w ** 3])
        self._transitions = {}

    def sample(self, times):
        """eta_d, eta_d', eta_d'' at increasing ``times`` [s], each (len(times), 3).

        The filter is propagated exactly between the given times (the
        setpoint is piecewise constant); a setpoint that switches between two
        sample times takes effect from the later one.
        """
        times = np.asarray(times, dtype=float)
        state = np.zeros((3, 3))                       # rows: eta_d, eta_d', eta_d''; cols: DOF
        state[0] = self.values[0]
        out = np.empty((len(times), 3, 3))
        previous = times[0]
        for k, t in enumerate(times):
            step = t - previous
            if step > 0.0:
                index = np.searchsorted(self.times, previous, side="right") - 1
                target = self.values[max(index, 0)]
                state = self._propagate(state, target, step)
            out[k] = state
            previous = t
        eta_d = out[:, 0, :] + (times - times[0])[:, None] * self.drift
        eta_d_dot = out[:, 1, :] + self.drift
        return eta_d, eta_d_dot, out[:, 2, :]

    def _propagate(self, state, target, step):
        """Exact step of the linear filter over ``step`` [s] with a constant setpoint.

        The zero-order-hold solution: expm([[A, b], [0, 0]] step) holds the
        transition matrix and the forced response to a unit setpoint.
        """
        if step not in self._transitions:
            augmented = np.zeros((4, 4))
            augmented[:3, :3] = self._a
            augmented[:3, 3] = self._b
            transition = expm(augmented * step)
            self._transitions[step] = (transition[:3, :3], transition[:3, 3])
        phi, forced = self._transitions[step]
        return phi @ state + np.outer(forced, target)
