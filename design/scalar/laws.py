"""Control laws of the motivating example, Section I-A, for the plant of eq. (1).

Each law is a plain expression in its arguments, so it takes floats as well
as CasADi symbols (the tests substitute symbols to check the closed-loop
identities (5) and (14)-(15)). Notation: gains k = (k1, k2), tracking error
e = (x - x_d, x' - x_d'), b = (0, 1), and u = Gamma - Delta, eq. (2).
"""

import numpy as np
from scipy.linalg import solve_continuous_lyapunov


def error_matrix(k):
    """The Hurwitz matrix A of eq. (3) for gains k = (k1, k2) > 0."""
    k1, k2 = k
    return np.array([[0.0, 1.0], [-k1, -k2]])


def lyapunov_matrix(k, q=1.0):
    """P = P^T > 0 solving P A + A^T P = -q I for the A of eq. (3).

    The printed text under (3) has a slip (docs/errata.md); this is the Lyapunov
    equation the analysis (6) uses.

    Parameters
    ----------
    k : (2,) sequence
        Gains (k1 [1/s^2], k2 [1/s]), both > 0.
    q : float
        Decay weight q > 0.

    Returns
    -------
    (2, 2) ndarray
    """
    a = error_matrix(k)
    return solve_continuous_lyapunov(a.T, -q * np.eye(2))


def _k_times_e(k, e):
    return k[0] * e[0] + k[1] * e[1]


def nominal_term(k, e, velocity, reference_acceleration):
    """Nominal law Gamma of eq. (4): -k e + x'^3 + x_d''(t) [N].

    It cancels the cubic damping of eq. (1), giving e' = A e + b (d - Delta), eq. (5).
    """
    return -_k_times_e(k, e) + velocity ** 3 + reference_acceleration


def nominal_term_model_free(k, e, reference_acceleration):
    """Model-free nominal law of eq. (10a): -k e + x_d''(t) [N].

    The paper prints x_d' here; the desired acceleration is meant (docs/errata.md).
    The damping x'^3 is left to the feedforward as part of the extended
    disturbance d - x'^3.
    """
    return -_k_times_e(k, e) + reference_acceleration


def direct_feedforward(acceleration, delayed_velocity, delayed_control):
    """Direct AFF of eq. (7): Delta(t) = a(t) + x'(t-delta)^3 - u(t-delta) [N].

    With a(t) = x''(t - delta), eq. (1) makes this exactly d(t - delta).
    """
    return acceleration + delayed_velocity ** 3 - delayed_control


def direct_feedforward_model_free(acceleration, delayed_control):
    """Model-free direct AFF of eq. (10b): Delta(t) = a(t) - u(t-delta) [N].

    By eq. (1) this equals d(t - delta) - x'(t - delta)^3, eq. (10c).
    """
    return acceleration - delayed_control


def _two_b_p_e(lyapunov, e):
    """2 b^T P e with b = (0, 1)."""
    return 2.0 * (lyapunov[1][0] * e[0] + lyapunov[1][1] * e[1])


def filtered_feedforward_rate(lyapunov, mu, e, gamma, acceleration, velocity):
    """Filter rate Delta' of eq. (13) [N/s].

    Delta' = 2 b^T P e - mu (Gamma - a - x'^3), which equals 2 b^T P e + mu eps
    with eps = d - Delta (the second line of (13) has a sign slip, see
    docs/errata.md); the closed loop is then eqs. (14)-(15).

    Parameters
    ----------
    lyapunov : (2, 2) array_like
        P of :func:`lyapunov_matrix`.
    mu : float
        Filter gain [1/s], > 0.
    e : (2,) sequence
        Tracking error [m, m/s].
    gamma : float
        The nominal term of eq. (4) applied with this Delta [N].
    acceleration : float
        Measured acceleration a = x'' [m/s^2], undelayed.
    velocity : float
        x' [m/s].
    """
    return _two_b_p_e(lyapunov, e) - mu * (gamma - acceleration - velocity ** 3)


def filtered_feedforward_rate_model_free(lyapunov, mu, e, gamma, acceleration):
    """Model-free filter rate of eq. (17a): Delta' = 2 b^T P e - mu (Gamma - a) [N/s].

    Use with the Gamma of eq. (10a); Delta then integrates the augmented error
    (e, x'' - x_d'').
    """
    return _two_b_p_e(lyapunov, e) - mu * (gamma - acceleration)


def pid_law(k, ki, e, e_integral):
    """The PID baseline of Section I-A-3: u = -k e - k_i int(e) dt [N].

    Parameters
    ----------
    k : (2,) sequence
        Proportional and derivative gains (k1 [N/m], k2 [N s/m]).
    ki : (2,) sequence
        Integral gains on (x - x_d, x' - x_d').
    e, e_integral : (2,) sequence
        The error and its time integral.
    """
    return -_k_times_e(k, e) - _k_times_e(ki, e_integral)


def pid_least_damping(k, ki1):
    """Smallest damping ratio of the PID loop of eq. (1) linearised at rest.

    With k_i = (ki1, 0) the characteristic polynomial is
    s^3 + k2 s^2 + k1 s + ki1 (the cubic damping has no linear part). Real
    poles count as damping 1.
    """
    poles = np.roots([1.0, k[1], k[0], ki1])
    if np.any(poles.real >= 0.0):
        return 0.0
    complex_poles = poles[np.abs(poles.imag) > 1e-12 * np.abs(poles)]
    if complex_poles.size == 0:
        return 1.0
    return float(np.min(-complex_poles.real / np.abs(complex_poles)))


def pid_integral_gain(k, zeta, tolerance=1e-10):
    """The integral gain ki1 at which the PID loop's least damping falls to ``zeta``.

    This is how the two PID variants of Figure 2 are chosen: ``zeta = 1``
    gives the largest integral gain whose linearised response does not
    oscillate at all (the integrator pole meets the slow pole of A); a small
    ``zeta`` gives the integral action "that starts to oscillate".

    Parameters
    ----------
    k : (2,) sequence
        Proportional and derivative gains, > 0.
    zeta : float
        Target damping ratio in (0, 1].

    Returns
    -------
    float
        ki1 > 0, found by bisection on the Routh-Hurwitz range (0, k1 k2).
    """
    if not 0.0 < zeta <= 1.0:
        raise ValueError(f"zeta: expected a damping ratio in (0, 1], got {zeta}")
    low, high = 0.0, k[0] * k[1]
    while high - low > tolerance * high:
        middle = 0.5 * (low + high)
        if pid_least_damping(k, middle) < zeta:
            high = middle
        else:
            low = middle
    return 0.5 * (low + high)
