"""Triaxial accelerometers on a rigid hull: eqs. (22)-(29).

The rigid-body acceleration at a lever arm l from CO, eq. (23),

    a_l = a_co + alpha x l + omega x (omega x l),

is linear in the 12-vector z = (a_co, alpha, omega_bar) of eq. (24), with
omega_bar the six quadratic monomials of omega, eq. (26): a_l = W(l) z. N >= 4
sensors stack into a_c = G(l_c) z, eqs. (27)-(28).

Why four non-coplanar sensors suffice: subtracting sensor 1 from the others
removes a_co and leaves K (l_i - l_1), where K = -S(alpha) + sym(omega_bar) is
an arbitrary 3x3 matrix (skew part from alpha, symmetric part from
omega_bar). K, and with it z, is determined exactly when the three differences
span R^3, i.e. when the sensors are not coplanar.
"""

import casadi as ca
import numpy as np

from aff.models.buffered_function import BufferedFunction
from aff.models.delay import DelayLine
from aff.models.errors import GeometryError
from aff.models.kinematics import rotation_zyx, skew

GRAVITY = 9.81
"""Standard gravity g0 [m/s^2]."""

QUANTITIES = ("a_co_x", "a_co_y", "a_co_z", "alpha_x", "alpha_y", "alpha_z",
              "wx2", "wy2", "wz2", "wxwy", "wxwz", "wywz")
"""Names of the entries of z = (a_co, alpha, omega_bar), eqs. (24) and (26)."""

QUANTITY_UNITS = (("m/s^2",) * 3 + ("rad/s^2",) * 3 + ("rad^2/s^2",) * 6)
"""Units of the entries of z, in the order of :data:`QUANTITIES`."""

RANK_TOLERANCE = 1e-10
"""Relative singular-value threshold below which G(l_c) counts as rank deficient."""


def _omega_bar():
    w = ca.SX.sym("omega", 3)
    bar = ca.vertcat(w[0] ** 2, w[1] ** 2, w[2] ** 2, w[0] * w[1], w[0] * w[2], w[1] * w[2])
    return ca.Function("omega_bar", [w], [bar], ["omega"], ["omega_bar"])


def _lever_matrix():
    l = ca.SX.sym("l", 3)
    lx, ly, lz = l[0], l[1], l[2]
    matrix = ca.vertcat(ca.horzcat(0, -lx, -lx, ly, lz, 0),
                        ca.horzcat(-ly, 0, -ly, lx, 0, lz),
                        ca.horzcat(-lz, -lz, 0, 0, lx, ly))
    return ca.Function("lever_matrix", [l], [matrix], ["l"], ["H"])


omega_bar = _omega_bar()
"""omega_bar(omega) of eq. (26): (wx^2, wy^2, wz^2, wx wy, wx wz, wy wz) [rad^2/s^2]."""

lever_matrix = _lever_matrix()
"""H(l) of eq. (25), 3x6: H(l) omega_bar(omega) = omega x (omega x l) [m/s^2]."""


def _sensor_matrix():
    l = ca.SX.sym("l", 3)
    matrix = ca.horzcat(ca.SX.eye(3), skew(l).T, lever_matrix(l))
    return ca.Function("sensor_matrix", [l], [matrix], ["l"], ["W"])


sensor_matrix = _sensor_matrix()
"""W(l) = [I, S(l)^T, H(l)] of eq. (24), 3x12: a_l = W(l) z, with l in m."""


def config_matrix(levers):
    """Stacked accelerometer configuration matrix G(l_c), eqs. (27)-(28).

    Parameters
    ----------
    levers : (N, 3) array_like or casadi.SX/MX
        Sensor positions relative to CO in the body frame [m]. A CasADi
        matrix gives a symbolic G (for optimising the placement).

    Returns
    -------
    (3N, 12) ndarray, or the CasADi type of ``levers``
        Maps z = (a_co, alpha, omega_bar) to the stacked accelerations a_c.
    """
    if isinstance(levers, (ca.SX, ca.MX)):
        return ca.vertcat(*[sensor_matrix(levers[i, :].T) for i in range(levers.shape[0])])
    levers = np.asarray(levers, dtype=float).reshape(-1, 3)
    return np.vstack([np.asarray(sensor_matrix(lever)) for lever in levers])


def config_rank(matrix):
    """Numerical rank of G(l_c): singular values above :data:`RANK_TOLERANCE` times the largest."""
    sigma = np.linalg.svd(matrix, compute_uv=False)
    if sigma.size == 0 or sigma[0] == 0.0:
        return 0
    return int(np.sum(sigma > RANK_TOLERANCE * sigma[0]))


def singularity_reason(levers):
    """Why a layout cannot resolve z, or ``""`` if it can.

    Parameters
    ----------
    levers : (N, 3) array_like
        Sensor positions relative to CO in the body frame [m].

    Returns
    -------
    str
        Names the cause: fewer than four sensors, or a rank below 12 (the
        sensors are coplanar).
    """
    levers = np.asarray(levers, dtype=float).reshape(-1, 3)
    if len(levers) < 4:
        return (f"{len(levers)} sensor(s) give {3 * len(levers)} equations for the 12 unknowns "
                "of z; at least 4 non-coplanar sensors are needed")
    rank = config_rank(config_matrix(levers))
    if rank < 12:
        return (f"G(l_c) has rank {rank} < 12 (smallest singular value below {RANK_TOLERANCE:g} "
                "of the largest): the sensors are coplanar")
    return ""


def estimation_matrix(levers):
    """Least-squares inverse G(l_c)^+ that recovers z from a_c, eq. (29).

    For N = 4 this is G^-1; for N > 4 the Moore-Penrose pseudo-inverse, which
    weights all sensors equally (equal, independent noise per axis).

    Parameters
    ----------
    levers : (N, 3) array_like
        Sensor positions relative to CO in the body frame [m].

    Returns
    -------
    (12, 3N) ndarray

    Raises
    ------
    GeometryError
        If fewer than four sensors are given or they are coplanar.
    """
    reason = singularity_reason(levers)
    if reason:
        raise GeometryError(reason)
    return np.linalg.pinv(config_matrix(levers))


def specific_force(count):
    """Noise- and bias-free readings of ``count`` accelerometers, eq. (22a) with (23).

    Sign convention: an accelerometer measures specific force, the inertial
    acceleration minus gravity. The term g of eq. (22a) is therefore
    g = -R(Theta)^T (0, 0, g0) in the body frame, and a level vessel at rest
    reads (0, 0, -g0) in NED axes (z down). It obeys eq. (22b).

    Parameters
    ----------
    count : int
        Number of triaxial sensors N.

    Returns
    -------
    casadi.Function
        ``(levers[N,3] m, a_co m/s^2, alpha rad/s^2, omega rad/s, v m/s,
        Theta rad) -> a_mc (3N) m/s^2``, where v is the body velocity of CO and
        a_co its body-frame derivative.
    """
    levers = ca.SX.sym("levers", count, 3)
    a_co, alpha, omega = ca.SX.sym("a_co", 3), ca.SX.sym("alpha", 3), ca.SX.sym("omega", 3)
    velocity, attitude = ca.SX.sym("v", 3), ca.SX.sym("Theta", 3)
    z = ca.vertcat(a_co, alpha, omega_bar(omega))
    gravity = -rotation_zyx(attitude).T @ ca.DM([0.0, 0.0, GRAVITY])
    common = ca.cross(omega, velocity) + gravity
    readings = config_matrix(levers) @ z + ca.repmat(common, count, 1)
    return ca.Function(f"specific_force_{count}", [levers, a_co, alpha, omega, velocity, attitude],
                       [readings], ["levers", "a_co", "alpha", "omega", "v", "Theta"], ["a_mc"])


class AccelerometerArray:
    """The sensor model of eq. (22a): rigid-body reading + gravity + bias + noise, delayed.

    Parameters
    ----------
    levers : (N, 3) array_like
        Sensor positions relative to CO in the body frame [m].
    bias : (N, 3) array_like, optional
        Constant bias b of each sensor [m/s^2]; zero by default.
    noise_std : float, optional
        Standard deviation of the white noise w on each axis [m/s^2], >= 0.
    delay_samples : int, optional
        Whole-sample transport delay of the output [samples], >= 0.
    seed : int, optional
        Seed of the noise generator, for reproducible runs.
    """

    def __init__(self, levers, bias=None, noise_std=0.0, delay_samples=0, seed=None):
        self.levers = np.asarray(levers, dtype=float).reshape(-1, 3)
        count = len(self.levers)
        self.bias = (np.zeros((count, 3)) if bias is None
                     else np.asarray(bias, dtype=float).reshape(count, 3))
        if not noise_std >= 0.0:
            raise ValueError(f"noise_std: expected >= 0 m/s^2, got {noise_std}")
        self.noise_std = float(noise_std)
        self._force = BufferedFunction(specific_force(count))
        self._rng = np.random.default_rng(seed)
        self._delay = DelayLine(delay_samples, None)

    def read(self, a_co, alpha, omega, velocity, attitude):
        """Take one sample; return the stacked reading a_mc (3N) [m/s^2] seen by the user.

        The arguments are the true motion at this sample (see
        :func:`specific_force` for units). With a delay of n samples the
        returned reading is the one taken n calls earlier, and NaN for the
        first n calls (no reading has arrived yet).
        """
        exact = self._force(self.levers, a_co, alpha, omega, velocity, attitude)[0]
        noise = self._rng.normal(0.0, self.noise_std, exact.shape) if self.noise_std else 0.0
        delayed = self._delay.push(exact + self.bias.ravel() + noise)
        return np.full(exact.shape, np.nan) if delayed is None else delayed
