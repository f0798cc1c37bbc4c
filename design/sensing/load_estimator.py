"""The open-loop load estimate of Section V-B, eq. (68), on a sampled log.

    Delta' = mu (M a - tau_o - Delta)                                  (68)

is (58a) with rho = 0 and the measured thrust tau_o in place of
Gamma - Delta: it needs no controller model, only the accelerations, the
mass matrix and the thrust (see ``aff.design.vessel.rejection.open_loop_rate``). On a
log with samples at t_k the input M a_k - tau_o,k is held until t_{k+1},
and the first-order filter is advanced exactly:

    Delta_{k+1} = Delta_k + (1 - e^{-mu (t_{k+1} - t_k)}) (M a_k - tau_o,k - Delta_k),

which is right for uneven sample times and for gaps alike (across a gap
the last good sample is held).

A constant accelerometer bias b becomes a load error M b, so when the log
holds the position, the accelerations are first corrected by the Kalman
filter of the planar subset of (30a)-(30d), as in Section V-B.
"""

import numpy as np
from scipy.linalg import expm


def yaw_acceleration(times, yaw_rate):
    """r' from a gyro log by second-order differences on the (possibly uneven) grid [rad/s^2]."""
    return np.gradient(np.asarray(yaw_rate, dtype=float), np.asarray(times, dtype=float))


def open_loop_estimate(times, acceleration, thrust, mass, mu, initial=None):
    """Delta at every sample of a log, eq. (68).

    Parameters
    ----------
    times : (n,) array_like
        Strictly increasing sample times [s].
    acceleration : (n, 3) array_like
        (u', v', r') [m/s^2, m/s^2, rad/s^2].
    thrust : (n, 3) array_like
        Measured tau_o [N, N, N m].
    mass : (3, 3) array_like
        M, rigid body and added mass.
    mu : float
        Filter gain [1/s] > 0.
    initial : (3,) array_like, optional
        Delta at the first sample; default -tau_o,0, the load that the thrust
        balances when the vessel holds still.

    Returns
    -------
    (n, 3) ndarray
        The estimate of the body-frame load [N, N, N m].
    """
    times = np.asarray(times, dtype=float)
    injection = (np.asarray(acceleration, dtype=float) @ np.asarray(mass, dtype=float).T
                 - np.asarray(thrust, dtype=float))
    delta = np.empty_like(injection)
    delta[0] = -np.asarray(thrust, dtype=float)[0] if initial is None else initial
    weights = -np.expm1(-mu * np.diff(times))
    for k, weight in enumerate(weights):
        delta[k + 1] = delta[k] + weight * (injection[k] - delta[k])
    return delta


def planar_bias_corrected_acceleration(times, position, heading, yaw_rate, acceleration,
                                       specific_force=True, accelerometer_noise=0.01,
                                       position_noise=0.002, bias_walk=1e-4):
    """(u', v') with the accelerometer bias removed: the subset (30a)-(30d) of Section V-B.

    For a level vessel with one accelerometer near CO the planar part of
    eq. (30) is, with p_v = R(psi)^T p in the horizontal plane and the
    collective bias b (gravity has no horizontal part when level),

        p_v' = -S(r) p_v + v,   v' = -S(r) v - b + a_m,   b' = 0,

    observed through the logged position. A Kalman filter on it, with r and
    a_m held over each (possibly uneven) sample, gives v' = a_m - b - S(r) v.
    When the log holds the body accelerations (u', v') with a bias instead
    of accelerometer readings, the S(r) v terms drop out: v' = a_m - b.

    Parameters
    ----------
    times : (n,) array_like
        [s].
    position : (n, 2) array_like
        NED (x, y) [m].
    heading, yaw_rate : (n,) array_like
        psi [rad] and r [rad/s].
    acceleration : (n, 2) array_like
        The horizontal accelerometer readings a_m [m/s^2], or (u', v') with a
        bias when ``specific_force`` is False.
    specific_force : bool
        Whether ``acceleration`` holds readings (v' + omega x v + b) or (v' + b).
    accelerometer_noise, position_noise : float
        Standard deviations [m/s^2, m] the filter is tuned for.
    bias_walk : float
        Random walk of b [m/s^2/sqrt(s)].

    Returns
    -------
    (n, 2) ndarray
        (u', v') [m/s^2].
    """
    times = np.asarray(times, dtype=float)
    position, acceleration = np.asarray(position, float), np.asarray(acceleration, float)
    heading, yaw_rate = np.asarray(heading, float), np.asarray(yaw_rate, float)
    identity = np.eye(2)
    output = np.hstack([identity, np.zeros((2, 4))])
    noise = position_noise ** 2 * identity
    x, covariance = np.zeros(6), np.diag([1.0, 1.0, 1.0, 1.0, 0.1, 0.1])
    result = np.empty_like(acceleration)
    for k in range(len(times)):
        c, s = np.cos(heading[k]), np.sin(heading[k])
        measured = np.array([[c, s], [-s, c]]) @ position[k]           # R(psi)^T p
        if k == 0:
            x[:2] = measured
        gain = np.linalg.solve(output @ covariance @ output.T + noise, output @ covariance).T
        x = x + gain @ (measured - output @ x)
        correction = np.eye(6) - gain @ output
        covariance = correction @ covariance @ correction.T + gain @ noise @ gain.T
        rotation = np.array([[0.0, -yaw_rate[k]], [yaw_rate[k], 0.0]])   # S(r) in the plane
        transport = rotation if specific_force else np.zeros((2, 2))
        result[k] = acceleration[k] - x[4:] - transport @ x[2:4]
        if k + 1 == len(times):
            break
        step = times[k + 1] - times[k]
        augmented = np.zeros((8, 8))
        augmented[0:2, 0:2], augmented[0:2, 2:4] = -rotation, identity
        augmented[2:4, 2:4], augmented[2:4, 4:6], augmented[2:4, 6:8] = -transport, -identity, \
            identity
        transition = expm(augmented * step)
        phi, gamma = transition[:6, :6], transition[:6, 6:]
        x = phi @ x + gamma @ acceleration[k]
        walk = np.zeros(6)
        walk[4:] = bias_walk ** 2 * step
        # the reading's noise is held over the sample like the reading itself
        covariance = (phi @ covariance @ phi.T
                      + accelerometer_noise ** 2 * gamma @ gamma.T + np.diag(walk))
    return result
