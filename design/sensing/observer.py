"""The accelerometer-based state observer of Section III-C: an LTV Kalman filter, eqs. (30)-(32).

State x = (p_v, v, b_l, g, omega, b_omega), 18 entries, all in the body frame:
p_v = R(Theta)^T p the position rotated into the body frame [m], v the body
velocity of CO [m/s], b_l the collective accelerometer bias of the a_co
estimate [m/s^2], g the gravity term of the readings [m/s^2], omega the
angular rate [rad/s] and b_omega the bias of the alpha estimate [rad/s^2].

Gravity sign. An accelerometer measures specific force, so the g of eq. (22)
is g = -R(Theta)^T (0, 0, g0): a level vessel at rest reads (0, 0, -9.81) in
NED axes (z down). With u = (a_co,m, alpha_m) = (B_1, B_2) G^+ a_mc, eq. (29),
the readings give u_a = v' + omega x v + g + b_l, where v' is the derivative
of the body-frame velocity (the nu' of the 3-DOF model). Eq. (30) follows:

    p_v' = -S(omega) p_v + v                            (30a)
    v'   = -S(omega) v - b_l - g + u_a                  (30b)
    g'   = -S(omega) g,   b_l' = 0                      (30c), (30d)
    omega' = b_omega + u_alpha,   b_omega' = 0           (30e), (30f)

with the output y = (p_v, omega), eq. (32). Taking the measured omega(t) as
a known signal in S(omega) makes the model linear time-varying, eq. (31):
x' = A(omega(t)) x + B u. Each sample it is discretised exactly with omega
and u held, Phi = e^{A h} and Gamma = int_0^h e^{A s} ds B, and the Kalman
filter runs on (Phi, Gamma). The accelerometer noise enters through u, so
its covariance Gamma Sigma_u Gamma^T (Sigma_u the covariance of the first
six entries of G^+ a_mc) is process noise. So is the gyro noise d_omega in
S(omega): -S(omega + d_omega) x = -S(omega) x + S(x) d_omega drives p_v, v
and, with |g| = 9.81 m/s^2, above all g; it is held over the sample like u,
with input matrix (S(p_v); S(v); 0; S(g); 0; 0) at the current estimate.
Small random walks on the two biases complete the process noise.

What the AFF laws need is the dynamic acceleration, from the updated
estimate and the same reading: v'_hat = u_a - b_l_hat - g_hat - S(omega) v_hat
and alpha_hat = u_alpha + b_omega_hat.

b_l and g are separately observable only when omega varies enough; their sum,
which is all that v' needs, is observable regardless (the remark at the end
of Section III-C).

The exponential in closed form. With omega held over the sample, the
(p_v, v, g) part of A(omega) is I (x) (-S(omega)) + N (x) I with N nilpotent
(N^3 = 0), and the two commute, so its exponential is e^{N h} (x) Q with the
rotation Q = e^{-S(omega) h}. The body-fixed bias b_l does not rotate; it
enters v and p as a held input does, through Q_1 = int_0^h Q(s) ds and
Q_2 = int_0^h s Q(s) ds. These, and the Q_3 = int_0^h s^2/2 Q(s) ds of the
gyro noise, are c_0 I + c_1 S + c_2 S^2 (as S^3 = -|omega|^2 S) with c_1 and
c_2 power series in (|omega| h)^2 (:func:`rotation_integral`). Phi is the
product T L (:func:`transition_blocks`): T = diag(Q, Q, I, Q, I, I) turns the
rotating blocks, and L shears them with the numbers h, -h, -h^2/2 and the
b_l blocks Q^T Q_2 = h Q_1^T - Q_2^T and Q^T Q_1 = Q_1^T. The expressions are
CasADi's: the exported DP step (``aff.design.dp.step``) is built from them,
and this filter evaluates them through one CasADi function per sample time,
about a quarter of the cost of scipy's ``expm`` of the augmented 27 x 27
matrix, which the tests use as the reference.
"""

import math
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np
from scipy.linalg import lapack

from aff.design.sensing.observer_noise import ObserverNoise
from aff.models.buffered_function import BufferedFunction
from aff.models.kinematics import skew
from aff.models.sensors.accelerometers import GRAVITY, estimation_matrix

STATES = ("p_v", "v", "b_l", "g", "omega", "b_omega")
"""The 3-vectors of the observer state, in order."""


def _block(name):
    index = STATES.index(name)
    return slice(3 * index, 3 * index + 3)


_P_V, _V, _B_L, _G, _OMEGA, _B_OMEGA = (_block(name) for name in STATES)
_ROTATING = (_P_V, _V, _G)
"""The blocks that -S(omega) turns in A(omega), and that gyro noise drives."""


def _constant_system_matrix():
    """The part of A(omega) of eq. (31) that does not depend on omega."""
    a = np.zeros((18, 18))
    identity = np.eye(3)
    a[_P_V, _V] = identity
    a[_V, _B_L], a[_V, _G] = -identity, -identity
    a[_OMEGA, _B_OMEGA] = identity
    return a


_CONSTANT_SYSTEM_MATRIX = _constant_system_matrix()

SERIES_TERMS = 8
"""Terms of the power series in (|omega| h)^2 of the rotation integrals.

Enough to be rounding-exact for |omega| h up to the gyro range of the DP
computer, 1 rad per sample."""


def system_matrix(omega):
    """A(omega) of eq. (31), 18 x 18."""
    a = _CONSTANT_SYSTEM_MATRIX.copy()
    rotation = -skew(omega)
    for block in _ROTATING:
        a[block, block] = rotation
    return a


def input_matrix():
    """B of eq. (31), 18 x 6: u = (a_co,m, alpha_m) drives v' and omega'."""
    b = np.zeros((18, 6))
    b[_V, 0:3] = np.eye(3)
    b[_OMEGA, 3:6] = np.eye(3)
    return b


def rotation_integral(omega, h, order):
    """int_0^h s^m / m! e^{-S(omega) s} ds for m = ``order`` (m = -1: e^{-S h} itself).

    Returns c_0 I + c_1 S + c_2 S^2, the c_i power series in x = |omega|^2 h^2:
    the terms n = 2j + 1 and 2j + 2 of e^{-S s} = sum (-s S)^n / n! give
    S^n = (-|omega|^2)^j S and (-|omega|^2)^j S^2.

    Parameters
    ----------
    omega : (3,) casadi.SX
        The angular rate held over the sample [rad/s].
    h : float
        The sample time [s].
    order : int
        m, -1 to 2.

    Returns
    -------
    (3, 3) casadi.SX
    """
    cross = skew(omega)
    x = ca.dot(omega, omega) * h ** 2

    def series(first):                # sum_j (-x)^j a_j, Horner
        total = ca.SX(0)
        for j in reversed(range(SERIES_TERMS)):
            n = first + 2 * j
            if order < 0:
                coefficient = 1.0 / math.factorial(n)
            else:
                coefficient = 1.0 / ((order + n + 1) * math.factorial(order) * math.factorial(n))
            total = total * (-x) + coefficient
        return total

    power = 0 if order < 0 else order + 1
    c0 = h ** power / (1.0 if order < 0 else math.factorial(order + 1))
    c1 = -h ** (power + 1) * series(1)
    c2 = h ** (power + 2) * series(2)
    return c0 * ca.SX.eye(3) + c1 * cross + c2 * (cross @ cross)


def transition_blocks(omega, x, h):
    """The exact discretisation of eq. (31) over one sample, in factors: Phi = T L.

    Parameters
    ----------
    omega : (3,) casadi.SX
        The angular rate held over the sample [rad/s].
    x : (18,) casadi.SX
        The state estimate, where the gyro noise's input matrix is taken.
    h : float
        The sample time [s].

    Returns
    -------
    turn, shear : (18, 18) casadi.SX
        T and L (the module docstring).
    input_gain : (18, 6) casadi.SX
        Gamma's columns for u = (a_co,m, alpha_m).
    gyro_gain : (18, 3) casadi.SX
        Gamma's columns for the gyro noise, held over the sample.
    rotation : (3, 3) casadi.SX
        Q = e^{-S(omega) h}, the p_v block of Phi.
    """
    rotation = rotation_integral(omega, h, -1)
    first, second, third = (rotation_integral(omega, h, m) for m in (0, 1, 2))
    nilpotent = {(0, 0): 1.0, (0, 1): h, (0, 3): -h ** 2 / 2, (1, 1): 1.0, (1, 3): -h,
                 (3, 3): 1.0}                                         # blocks p, v, -, g
    shear, turn = ca.SX(18, 18), ca.SX(18, 18)
    for (i, j), value in nilpotent.items():
        shear[3 * i:3 * i + 3, 3 * j:3 * j + 3] = value * ca.SX.eye(3)
    shear[0:3, 6:9] = second.T - h * first.T      # -Q^T Q_2, as Q^T Q_2 = h Q_1^T - Q_2^T
    shear[3:6, 6:9] = -first.T                    # -Q^T Q_1 = -Q_1^T
    for block in (2, 4, 5):
        shear[3 * block:3 * block + 3, 3 * block:3 * block + 3] = ca.SX.eye(3)
    shear[12:15, 15:18] = h * ca.SX.eye(3)
    for block in range(6):
        turn[3 * block:3 * block + 3, 3 * block:3 * block + 3] = (
            rotation if block in (0, 1, 3) else ca.SX.eye(3))
    input_gain = ca.SX(18, 6)
    input_gain[0:3, 0:3], input_gain[3:6, 0:3] = second, first
    input_gain[12:15, 3:6] = h * ca.SX.eye(3)
    skew_p, skew_v, skew_g = skew(x[0:3]), skew(x[3:6]), skew(x[9:12])
    gyro_gain = ca.SX(18, 3)
    gyro_gain[0:3, :] = first @ skew_p + second @ skew_v - third @ skew_g
    gyro_gain[3:6, :] = first @ skew_v - second @ skew_g
    gyro_gain[9:12, :] = first @ skew_g
    return turn, shear, input_gain, gyro_gain, rotation


@lru_cache(maxsize=8)
def transition_function(h):
    """(omega, x) -> (Phi, Gamma) of one sample h [s], dense, as a ``BufferedFunction``."""
    omega, x = ca.SX.sym("omega", 3), ca.SX.sym("x", 18)
    turn, shear, input_gain, gyro_gain, _ = transition_blocks(omega, x, h)
    return ca.Function("observer_transition", [omega, x],
                       [ca.densify(turn @ shear), ca.densify(ca.horzcat(input_gain, gyro_gain))])


STATE_LIMIT = 1e6
"""Largest |entry| of a sound observer state (SI units: m, m/s, m/s^2, rad/s, rad/s^2).

No vessel moves so: a state beyond it (dead reckoning through absurd
accelerations, say) is corrupt, and the filter restarts as for a non-finite one."""

COVARIANCE_LIMIT = 1e12
"""Largest |entry| of a sound covariance (a standard deviation of 10^6 SI units)."""

OUTPUT_MATRIX = np.vstack([np.eye(18)[_P_V], np.eye(18)[_OMEGA]])
"""C of eq. (32): y = (p_v, omega)."""

_DIAGONAL = np.diag_indices(18)
_UPPER = np.triu_indices(18, 1)


@dataclass(frozen=True)
class ObserverEstimate:
    """The observer's output at one sample (body frame)."""

    p_v: np.ndarray
    v: np.ndarray            # [m/s]
    v_dot: np.ndarray        # body-frame derivative of v [m/s^2]
    alpha: np.ndarray        # angular acceleration [rad/s^2]
    omega: np.ndarray        # [rad/s]
    collective_bias: np.ndarray  # b_l + g [m/s^2]
    covariance: np.ndarray   # 18 x 18, after the measurement update


class AccelerationObserver:
    """The LTV Kalman filter of eqs. (30)-(32) on one accelerometer suite.

    Parameters
    ----------
    levers : (N, 3) array_like
        Accelerometer positions relative to CO [m].
    sample_time : float
        h [s].
    noise : aff.design.sensing.observer_noise.ObserverNoise
    state : (18,) array_like, optional
        Initial estimate; default: at rest, level (g = (0, 0, -g0)), no bias.
    covariance : (18, 18) array_like, optional
        Initial covariance; default: broad (1 m, 1 m/s, 0.5 m/s^2 on the
        biases and on g, 0.1 rad/s, 0.05 rad/s^2).

    Attributes
    ----------
    estimation : (6, 3N) ndarray
        (B_1; B_2) G^+ of eq. (29): the stacked readings to u = (a_co, alpha).
    input_covariance : (6, 6) ndarray
        Sigma_u, the covariance of u from the accelerometer noise [m^2/s^4, ...].
    measurement_covariance : (6, 6) ndarray
        R of the output y = (p_v, omega) of eq. (32) [m^2, rad^2/s^2].
    bias_walk : (18,) ndarray
        Per-sample variance of the random walks of b_l and b_omega.
    """

    def __init__(self, levers, sample_time, noise=ObserverNoise(), state=None,
                 covariance=None):
        self.h, self.noise = float(sample_time), noise
        estimation = estimation_matrix(levers)[:6]
        self.estimation = estimation                       # (B_1; B_2) G^+
        self.input_covariance = noise.accelerometer ** 2 * estimation @ estimation.T
        self.measurement_covariance = np.diag([noise.position ** 2] * 3 + [noise.gyro ** 2] * 3)
        self.x = np.zeros(18) if state is None else np.asarray(state, dtype=float).copy()
        if state is None:
            self.x[_G] = (0.0, 0.0, -GRAVITY)
        self.initial_state = self.x.copy()
        spread = np.repeat([1.0, 1.0, 0.5, 0.5, 0.1, 0.05], 3)
        self.initial_covariance = (np.diag(spread ** 2) if covariance is None
                                   else np.asarray(covariance, dtype=float).copy())
        self.p = self.initial_covariance.copy()
        self.transition = np.eye(18)       # Phi of the last prediction
        self.reset = False                 # whether the last step restarted x or P
        self.bias_walk = np.zeros(18)          # per-sample covariance of the bias random walks
        self.bias_walk[_B_L] = self.bias_walk[_B_OMEGA] = noise.bias_walk ** 2 * self.h
        self._transition = BufferedFunction(transition_function(self.h))
        self._input_noise = np.zeros((9, 9))       # of (u, gyro noise), held over the sample
        self._input_noise[:6, :6] = self.input_covariance
        self._input_noise[6:, 6:] = noise.gyro ** 2 * np.eye(3)
        self._outputs = {flags: self._output_rows(flags)
                         for flags in ((True, True), (True, False), (False, True))}

    def _output_rows(self, measured):
        """(rows of y, the states they measure, R of those rows) for the flags ``measured``."""
        rows = np.flatnonzero(np.repeat(np.asarray(measured, dtype=bool), 3))
        states = np.argmax(OUTPUT_MATRIX[rows], axis=1)      # C selects one state per row
        return rows, states, self.measurement_covariance[np.ix_(rows, rows)]

    def discretise(self, omega):
        """(Phi, Gamma) of one sample with omega [rad/s] and the inputs held.

        Gamma's first six columns take u = (a_co,m, alpha_m); its last three
        the gyro noise, whose input matrix (S(p_v); S(v); 0; S(g); 0; 0) is
        taken at the current estimate. They are the exponential of the
        augmented [[A(omega), B, gyro input], [0, 0, 0]] h, taken in closed
        form (:func:`transition_blocks`): to rounding for |omega| h <= 1 rad,
        the DP computer's gyro range; the series loses digits beyond it
        (about 4e-10 at 2 rad, 2e-3 at 5 rad), so readings past that range
        must not reach this filter.
        """
        return self._transition(omega, self.x)

    def step(self, a_mc, position_body, omega, measured=(True, True)):
        """One sample: update with y = (p_v, omega), output, then predict with the reading.

        Parameters
        ----------
        a_mc : (3N,) array_like
            The stacked accelerometer reading of this sample [m/s^2].
        position_body : (3,) array_like
            Measured p_v = R(Theta)^T p [m].
        omega : (3,) array_like
            Measured angular rate [rad/s].
        measured : (bool, bool)
            Whether p_v and omega were measured this sample; the update uses
            only the rows of eq. (32) that were (none: prediction only).

        Returns
        -------
        ObserverEstimate
            At this sample, after the measurement update.
        """
        return self.step_input(self.estimation @ np.asarray(a_mc, dtype=float), position_body,
                               omega, measured)

    def step_input(self, u, position_body, omega, measured=(True, True), input_covariance=None,
                   position_count=1):
        """:meth:`step` with u = (a_co,m, alpha_m) given, not made from the readings by eq. (29).

        Parameters
        ----------
        u : (6,) array_like
            The input of eq. (31) [m/s^2, rad/s^2], from whichever sensors give it.
        input_covariance : (6, 6) array_like, optional
            Its covariance; default: ``input_covariance``, that of eq. (29).
        position_count : int
            How many independent fixes ``position_body`` averages: its noise
            variance is the position noise's over this count.
        position_body, omega, measured
            As for :meth:`step`.
        """
        omega, u = np.asarray(omega, dtype=float), np.asarray(u, dtype=float)
        self.reset = not (np.abs(self.x).max() <= STATE_LIMIT
                          and np.abs(self.p).max() <= COVARIANCE_LIMIT)       # NaN fails too
        if self.reset:                     # a corrupted state: start again
            self.x, self.p = self.initial_state.copy(), self.initial_covariance.copy()
        flags = (bool(measured[0]), bool(measured[1]))
        if flags in self._outputs:
            rows, states, noise = self._outputs[flags]
            if position_count != 1 and flags[0]:
                noise = noise.copy()
                noise[:3, :3] /= position_count
            self._update(np.concatenate([position_body, omega])[rows], states, noise)
        estimate = self._estimate(u, omega)
        phi, gamma = self.discretise(omega)
        self.transition = phi
        self.x = phi @ self.x + gamma[:, :6] @ u
        self._input_noise[:6, :6] = (self.input_covariance if input_covariance is None
                                     else input_covariance)
        self.p = phi @ self.p @ phi.T + gamma @ self._input_noise @ gamma.T
        self.p[_DIAGONAL] += self.bias_walk
        return estimate

    def _update(self, measurement, states, noise):
        """Kalman measurement update with the rows of y = C x, eq. (32), that were measured.

        ``states`` are the states those rows of C select, ``noise`` their R.
        P+ = P - K C P with K = P C^T (C P C^T + R)^-1, kept exactly symmetric
        by mirroring its lower triangle (C P is just rows of P, so this costs
        a sixth of the Joseph form; the exported C step computes the same).

        Should C P C^T + R not be positive definite and finite (rounding after
        extreme inputs), the update is skipped and P restarts from the
        initial covariance; ``reset`` tells. (A state or covariance that is
        not finite at all restarts at the start of :meth:`step`.)
        """
        measured = self.p[states]                                    # C P
        innovation_covariance = measured[:, states] + noise
        if not np.isfinite(innovation_covariance).all():
            self.p, self.reset = self.initial_covariance.copy(), True
            return
        _, solved, info = lapack.dposv(innovation_covariance, measured)   # Cholesky, then solve
        if info != 0 or not np.isfinite(solved).all():    # info > 0: not positive definite
            self.p, self.reset = self.initial_covariance.copy(), True
            return
        gain = solved.T
        self.x = self.x + gain @ (measurement - self.x[states])
        updated = self.p - gain @ measured
        updated[_UPPER] = updated.T[_UPPER]
        self.p = updated

    def _estimate(self, u, omega):
        x = self.x
        v, collective = x[_V], x[_B_L] + x[_G]
        return ObserverEstimate(
            p_v=x[_P_V].copy(), v=v.copy(),
            v_dot=u[:3] - collective - skew(omega) @ v,
            alpha=u[3:] + x[_B_OMEGA], omega=x[_OMEGA].copy(),
            collective_bias=collective, covariance=self.p.copy())
