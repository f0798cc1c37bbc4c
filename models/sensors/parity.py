"""Gyro-aided parity space of an accelerometer suite: what a single sample can tell of a bias.

With the gyro measuring omega, the omega_bar columns of G(l_c) in eq. (28)
multiply known numbers, and the N readings leave 3N equations for the six
unknowns (a_co, alpha):

    a_c - G_w(l_c) omega_bar(omega) = G_6(l_c) (a_co, alpha) + e,

with G_6 the first six columns of G(l_c) (sensor i's block is [I, S(l_i)^T]
of eq. (24)) and e the reading errors. G_6 has rank 6 unless the sensors are
collinear, so its left null space has dimension m = 3N - 6: an orthonormal
basis V (V G_6 = 0, V V^T = I) turns the readings into the parity residual
r = V (a_c - G_w omega_bar), which no motion of the hull moves. With white
noise of standard deviation sigma per axis, r ~ N(0, sigma^2 I_m), and the
per-sample test T = |r|^2 / sigma^2 > tau is a chi-square test with m degrees
of freedom.

A bias b on sensor i shifts r by V_i b (V_i: the three columns of sensor i),
so T becomes noncentral chi-square with noncentrality |V_i b|^2 / sigma^2 >=
s_i^2 |b|^2 / sigma^2, s_i the smallest singular value of V_i. The smallest
bias detected with probability P_D in every direction is therefore
sigma sqrt(lambda*) / s_i, lambda* the noncentrality at which the test fires
with probability P_D. s_i = 0 when the other sensors are collinear: a bias of
sensor i along one direction then looks like a rotation of the hull, and no
test on the readings can see it.

A persistent bias is detected sooner than this by a test over many samples
(CUSUM, a moving window); the single-sample figure is what a wild point
must exceed.

Isolation and reconfiguration (:class:`SuiteRedundancy`). The parity space
splits orthogonally into range(V_i), the directions a fault of sensor i moves
r in, and its complement {w : V_i^T w = 0}: the parity vectors w^T V that
give sensor i no weight, i.e. the parity space of the suite without sensor
i. So with P_i = V_i V_i^+ the projector onto range(V_i), |r|^2 = |P_i r|^2 +
|(I - P_i) r|^2, where the second term is the suite-without-i's own test
statistic (3N - 9 dof). A single faulty sensor is the i that leaves the rest
consistent: the largest |P_i r|^2 (the GLR of "sensor i is biased").

Without sensor i the other N - 1 give (a_co, alpha) with the gyro when they
are not collinear, by u_-i = G_6,-i^+ (a_-i - G_w,-i omega_bar(omega)). The
full suite's u of eq. (29), u = (B_1; B_2) G^+ a_c, takes omega_bar from the
readings instead. The two agree on every rigid motion, so their difference
is a linear function of the parity residual: with E the full and E_-i the
reduced estimation matrix (zero columns for sensor i), E G_w = 0 and
(E - E_-i) G_6 = 0, hence (E - E_-i)(a_c - G_w omega_bar) = K_i r with
K_i = (E - E_-i) V^T. A constant bias b of the readings (what each sensor
carries from calibration) therefore shifts u_-i from u by K_i V b, the
parity residual's mean times K_i: adding K_i times that mean to u_-i gives
the full suite's collective bias, and the switch from one estimate to the
other is bumpless. The same identity gives the reduced estimate without
E_-i: u_-i + K_i mu = E a_c - K_i (r - mu), where a_c may hold anything in
sensor i's entries (the K_i r term takes it out again).
"""

from dataclasses import dataclass

import numpy as np

from aff.models.errors import GeometryError
from aff.models.sensors.accelerometers import config_matrix, estimation_matrix

FALSE_ALARMS_PER_HOUR = 0.01
"""Default false-alarm rate of the per-sample test: one in 100 hours."""

DETECTION_PROBABILITY = 0.9
"""Default probability with which a bias of the stated size is detected in one sample."""

UNDETECTABLE_TOLERANCE = 1e-9
"""Smallest singular value of V_i below which a direction of sensor i's bias is unseen."""


def motion_matrix(levers):
    """G_6(l_c): the columns of G(l_c), eq. (28), that multiply (a_co, alpha); (3N, 6)."""
    return config_matrix(levers)[:, :6]


def rate_matrix(levers):
    """G_w(l_c): the columns of G(l_c), eq. (28), that multiply omega_bar; (3N, 6)."""
    return config_matrix(levers)[:, 6:]


def parity_matrix(levers):
    """An orthonormal basis V of the left null space of G_6(l_c): (3N - 6, 3N).

    Raises
    ------
    GeometryError
        If the sensors are collinear (G_6 has rank below 6).
    """
    matrix = motion_matrix(levers)
    left, sigma, _ = np.linalg.svd(matrix, full_matrices=True)
    if sigma[-1] <= 1e-10 * sigma[0]:
        raise GeometryError("the accelerometers are collinear: with the gyro they still do "
                            "not determine (a_co, alpha)")
    return left[:, 6:].T


def detection_threshold(dimension, false_alarms_per_hour, sample_time):
    """tau with P(chi2_m > tau) = the per-sample false-alarm probability."""
    from scipy.special import chdtri  # imported here: aff's commands start without it

    return float(chdtri(dimension, false_alarms_per_hour * sample_time / 3600.0))


def detectable_noncentrality(dimension, threshold, detection_probability):
    """lambda* with P(noncentral chi2_m(lambda*) > threshold) = detection_probability."""
    from scipy.special import chndtrinc

    return float(chndtrinc(threshold, dimension, 1.0 - detection_probability))


def minimum_detectable_bias(levers, noise, sample_time,
                            false_alarms_per_hour=FALSE_ALARMS_PER_HOUR,
                            detection_probability=DETECTION_PROBABILITY, variance=1.0):
    """Per sensor, the smallest bias [m/s^2] the per-sample parity test detects in any direction.

    With ``variance`` < 1 the test is on an average of the residual whose
    covariance is ``variance`` sigma^2 I (a moving average over many samples,
    once it has settled on the bias) at the same threshold: the figure
    shrinks by sqrt(variance).

    Parameters
    ----------
    levers : (N, 3) array_like
        Sensor positions relative to CO in the body frame [m], N >= 3.
    noise : float
        White noise per sensor axis, sigma [m/s^2].
    sample_time : float
        h [s]: the test runs once per sample.
    false_alarms_per_hour : float
        Allowed false alarms of the fault-free suite [1/h].
    detection_probability : float
        P_D in (0, 1).
    variance : float
        Of the tested residual per unit noise variance: 1 for one sample.

    Returns
    -------
    (N,) ndarray
        sigma sqrt(lambda*) / s_i per sensor; inf where some direction of
        that sensor's bias cannot be seen at all.
    """
    parity = parity_matrix(levers)
    dimension = parity.shape[0]
    threshold = detection_threshold(dimension, false_alarms_per_hour, sample_time)
    scale = noise * np.sqrt(variance * detectable_noncentrality(dimension, threshold,
                                                                detection_probability))
    smallest = np.array([np.linalg.svd(parity[:, 3 * i:3 * i + 3], compute_uv=False)[-1]
                         for i in range(parity.shape[1] // 3)])
    with np.errstate(divide="ignore"):
        return np.where(smallest > UNDETECTABLE_TOLERANCE, scale / smallest, np.inf)


def excluded_estimation(levers, sensor):
    """G_6,-i^+ with zero columns for sensor i: (a_co, alpha) from the others and the gyro; (6, 3N).

    Applied to a_c - G_w(l_c) omega_bar(omega), it recovers (a_co, alpha)
    from the readings of every sensor but ``sensor``.

    Raises
    ------
    GeometryError
        If the other sensors are collinear.
    """
    levers = np.asarray(levers, dtype=float).reshape(-1, 3)
    keep = np.delete(np.arange(3 * len(levers)), np.arange(3 * sensor, 3 * sensor + 3))
    matrix = motion_matrix(levers)[keep]
    sigma = np.linalg.svd(matrix, compute_uv=False)
    if matrix.shape[0] < 6 or sigma[-1] <= 1e-10 * sigma[0]:       # two sensors: always
        raise GeometryError(f"without sensor {sensor + 1} the accelerometers are collinear")
    estimation = np.zeros((6, 3 * len(levers)))
    estimation[:, keep] = np.linalg.pinv(matrix)
    return estimation


@dataclass(frozen=True)
class SuiteRedundancy:
    """The matrices a single-fault monitor of a suite needs (module docstring).

    Every sensor of a suite that eq. (29) resolves can be excluded: were the
    other N - 1 collinear, all N would be coplanar.

    Attributes
    ----------
    parity : (m, 3N) ndarray
        V, m = 3N - 6.
    rate : (3N, 6) ndarray
        G_w(l_c).
    bases : (N, m, 3) ndarray
        Q_i, an orthonormal basis of range(V_i): P_i = Q_i Q_i^T, and
        |P_i x|^2 = |Q_i^T x|^2.
    estimation : (6, 3N) ndarray
        E = (B_1; B_2) G^+ of eq. (29).
    bias_transfer : (N + 1, 6, m) ndarray
        [0] zero, [1 + i] K_i = (E - E_-i) V^T: u = E a_c - K (r - mu) is the
        estimate of every sensor, or of all but sensor i.
    """

    parity: np.ndarray
    rate: np.ndarray
    bases: np.ndarray
    estimation: np.ndarray
    bias_transfer: np.ndarray

    @property
    def dimension(self):
        """m = 3N - 6."""
        return self.parity.shape[0]

    @property
    def count(self):
        """N, the sensors of the suite."""
        return self.bases.shape[0]

    @property
    def projectors(self):
        """(N, m, m): P_i onto range(V_i)."""
        return self.bases @ self.bases.transpose(0, 2, 1)


def suite_redundancy(levers):
    """The :class:`SuiteRedundancy` of a layout of at least four non-coplanar sensors.

    Raises
    ------
    GeometryError
        If the layout does not resolve z (eq. (29)).
    """
    levers = np.asarray(levers, dtype=float).reshape(-1, 3)
    full = estimation_matrix(levers)[:6]
    parity = parity_matrix(levers)
    bases = [np.linalg.svd(parity[:, 3 * i:3 * i + 3], full_matrices=False)[0]
             for i in range(len(levers))]
    transfer = [np.zeros((6, parity.shape[0]))] + [
        (full - excluded_estimation(levers, i)) @ parity.T for i in range(len(levers))]
    return SuiteRedundancy(parity, rate_matrix(levers), np.array(bases), full,
                           np.array(transfer))
