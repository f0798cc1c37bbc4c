"""Disturbance rejection filters Delta for the vessel: eqs. (57)-(67), one class per filter.

Every filter feeds on the acceleration-based injection of eq. (57),

    eps = d - Delta = M a(t) - Gamma - rho(eta, nu),

available because a = nu' is measured (tau = Gamma - Delta is applied). All
three filters of the paper are instances of one linear form, the observer
(65) of a disturbance model (64),

    d = C_d xi,   xi' = A_d xi + E_d w                                    (64)
    s' = A_d s + L_d (eps + Z z_2),   Delta = C_d s                        (65)

with the filter state s estimating xi: the direct filter (58) is the
constant-load model A_d = 0, C_d = E_d = I, L_d = mu I (eq. (67)); the CLF
filter (61) adds the backstepping state z_2 = nu~ + K_1 eta~_v to the
injection (Z = I). As printed, (61c) drops the factor mu on z_2; (61a), (61b)
and (63) agree with Delta' = mu (eps + z_2), which is what is implemented.

Without acceleration. When the accelerometers give no acceleration (two
sensors out), eps is not available and the filter cannot run; holding Delta
would leave a load that changes meanwhile to the nominal law alone, with a
standing position error. Delta then falls back to integral action on the
backstepping state,

    Delta' = K_I z_2,   K_I = K_I^T > 0,

the CLF filter (61) with the injection eps left out and the gain K_I in place
of mu I. Its argument is the paper's: both nominal laws give (55), V' <=
-z^T Q z + z_2^T eps (P B = col(0, I) / 2), and for a constant load eps' =
-Delta' = -K_I z_2, so W = V + eps^T K_I^-1 eps / 2 has W' <= -z^T Q z, the
cross terms cancelling as in (60)-(62). W does not grow, z tends to zero, and
with z = 0, (40b) or (51b) leave eps = 0: Delta converges to the load as an
integral action does. The default K_I = K_2 M^-1 K_2 / 4 (:func:`fallback_gain`)
places the pair (z_2, eps) of the cascade (51) at critical damping: there
M z_2'' + K_2 z_2' + K_I z_2 = 0, whose polynomial M s^2 + K_2 s + K_I factors
as (s M + K_2 / 2) M^-1 (s M + K_2 / 2), with the eigenvalues of -M^-1 K_2 / 2,
each twice (-0.13 to -0.17 1/s on ads-aff: time constants of 6 to 8 s, where
the nPID's integral action has 27 s).
The switch is bumpless: Delta is continuous, only its rate changes, and when
the acceleration returns the filter starts from the Delta reached.

A :class:`RejectionFilter` holds the matrices of one filter and is the one
place that knows it: its continuous rate (the paper's equation), its sampled
(forward Euler) step in numbers and in CasADi expressions, its fallback step,
its state (size, name, unit), the disturbance model whose error it drives to
zero (the closed-loop block of ``aff.design.vessel.closed_loop``) and its
fastest pole.
A new filter is one subclass and one entry in :data:`REJECTION_FILTERS`
(:func:`register_filter`); the design file, the controllers, the DP step,
the certificates and the export find it there by its ``kind``.
"""

from abc import ABC, abstractmethod

import casadi as ca
import numpy as np

REJECTION_FILTERS = {}
"""The filters a design's ``[rejection] kind`` may name: kind -> :class:`RejectionFilter` class."""


def register_filter(cls):
    """Add a :class:`RejectionFilter` subclass to :data:`REJECTION_FILTERS` under its ``kind``."""
    REJECTION_FILTERS[cls.kind] = cls
    return cls


def injection(mass, acceleration, gamma, rho):
    """eps = M a - Gamma - rho of eq. (57) [N, N, N m]; CasADi or numbers."""
    return ca.DM(mass) @ acceleration - gamma - rho


def open_loop_rate(mu, mass, acceleration, measured_thrust, delta):
    """The open-loop load estimator of eq. (68): Delta' = mu (M a - tau_o - Delta).

    It is (58a) with rho = 0 and the measured actuation tau_o in place of
    Gamma - Delta, so it needs no controller in the loop (Section V-B).
    """
    return mu * (ca.DM(mass) @ acceleration - measured_thrust - delta)


def fallback_gain(mass, k2):
    """K_I = K_2 M^-1 K_2 / 4 of the integral fallback (module docstring) [N/m, N/m, N m/rad].

    Parameters
    ----------
    mass : (3, 3) array_like
        M, the vessel's mass matrix with added mass [kg, kg, kg m^2].
    k2 : (3, 3) array_like
        K_2 of the nominal law (Proposition 1 or 2) [N s/m, N s/m, N m s/rad].
    """
    k2 = np.asarray(k2, dtype=float)
    gain = 0.25 * k2 @ np.linalg.solve(np.asarray(mass, dtype=float), k2)
    return 0.5 * (gain + gain.T)


def _product(matrix, vector):
    """matrix @ vector, as CasADi for a CasADi vector (zeros dropped), else as an ndarray."""
    if isinstance(vector, (ca.SX, ca.MX, ca.DM)):
        return ca.sparsify(ca.DM(matrix)) @ vector
    return matrix @ np.asarray(vector, dtype=float)


class RejectionFilter(ABC):
    """A rejection filter of the form (65): s' = A_d s + L_d (eps + Z z_2), Delta = C_d s.

    Subclasses set the class attributes and :meth:`matrices`.

    Parameters
    ----------
    mu : float
        The filter gain of the design's ``[rejection]`` table [1/s], > 0.

    Attributes
    ----------
    a_d, l_d, c_d : ndarray
        A_d (q x q), L_d (q x 3) and C_d (3 x q); F_d = A_d - L_d C_d is Hurwitz.
    e_d : ndarray
        E_d (q x 3): how the disturbance model's input w drives xi, eq. (64).
    c_d_inverse : ndarray
        C_d^+ (q x 3), the pseudo-inverse of C_d: how the fallback moves s.
    """

    kind = None
    """The ``[rejection] kind`` of a design file."""
    equation = None
    """The paper's equation, for messages and reports."""
    couples_z2 = False
    """Whether z_2 joins the injection (the CLF filter)."""
    state_name = "delta"
    """The name of the filter state in the DP step's state layout."""
    state_unit = "N, N, N m"
    state_description = "Delta of the filter"
    sampled_loop = True
    """Whether ``aff.design.vessel.sampled_loop`` derives the filter's sampled loop: it does
    for a constant-load model (A_d = 0, C_d = I), where eps = d - Delta is the state error."""

    def __init__(self, mu):
        self.mu = float(mu)
        self.a_d, self.l_d, self.c_d, self.e_d = (np.asarray(m, dtype=float)
                                                  for m in self.matrices())
        self.c_d_inverse = np.linalg.pinv(self.c_d)
        poles = np.linalg.eigvals(self.a_d - self.l_d @ self.c_d)
        if not np.all(poles.real < 0.0):
            raise ValueError(f"{self.kind} filter: F_d = A_d - L_d C_d is not Hurwitz "
                             f"(poles {poles})")

    @abstractmethod
    def matrices(self):
        """(A_d, L_d, C_d, E_d) of the filter at gain ``self.mu``."""

    @property
    def order(self):
        """q, the size of the filter state s."""
        return self.a_d.shape[0]

    def initial_state(self):
        """s at rest: zeros (Delta = 0)."""
        return np.zeros(self.order)

    def delta(self, state):
        """Delta = C_d s, eq. (65b) [N, N, N m]."""
        return _product(self.c_d, state)

    def rate(self, state, eps, z2):
        """s' = A_d s + L_d (eps + Z z_2): (58a), (61a) or (65a).

        Parameters
        ----------
        state : (q,) ndarray or casadi
            s.
        eps : (3,) ndarray or casadi
            The injection M a - tau_o - rho - Delta of eq. (57) [N, N, N m].
        z2 : (3,) ndarray or casadi
            nu~ + K_1 eta~_v; used by the CLF filter only.
        """
        drive = eps + z2 if self.couples_z2 else eps
        rate = _product(self.l_d, drive)
        if np.any(self.a_d):
            rate = rate + _product(self.a_d, state)
        return rate

    def step(self, state, eps, z2, sample_time):
        """s after one sample h [s] by forward Euler, as the sampled controller runs it."""
        return state + sample_time * self.rate(state, eps, z2)

    def fallback_step(self, state, z2, gain, sample_time):
        """s after one sample h [s] of the integral fallback Delta' = K_I z_2, by forward Euler.

        Delta = C_d s moves by h K_I z_2 through s + C_d^+ h K_I z_2 (C_d^+ the
        pseudo-inverse); the rest of s (the model filter's d') is kept.

        Parameters
        ----------
        state : (q,) ndarray or casadi
            s.
        z2 : (3,) ndarray or casadi
            nu~ + K_1 eta~_v [m/s, m/s, rad/s].
        gain : (3, 3) ndarray
            K_I (:func:`fallback_gain`).
        """
        return state + _product(sample_time * self.c_d_inverse @ gain, z2)

    def fastest_pole(self):
        """The largest |eigenvalue| of the filter's own dynamics [1/s].

        -mu for (58) and (61) (the CLF filter adds the slower z_2 coupling),
        F_d = A_d - L_d C_d for (65).
        """
        return float(np.max(np.abs(np.linalg.eigvals(self.a_d - self.l_d @ self.c_d))))


class _ConstantLoadFilter(RejectionFilter):
    """A_d = 0, C_d = E_d = I, L_d = mu I: the constant-load model of eq. (67)."""

    def matrices(self):
        zero, identity = np.zeros((3, 3)), np.eye(3)
        return zero, self.mu * identity, identity, identity


@register_filter
class DirectFilter(_ConstantLoadFilter):
    """The direct filter (58): Delta' = mu eps = mu (M a - Gamma - rho)."""

    kind = "direct"
    equation = "(58)"
    state_description = "Delta of the filter (58)"


@register_filter
class ClfFilter(_ConstantLoadFilter):
    """The CLF-based filter (61): Delta' = mu (eps + z_2), z_2 = nu~ + K_1 eta~_v."""

    kind = "clf"
    equation = "(61)"
    couples_z2 = True
    state_description = "Delta of the filter (61)"


@register_filter
class ModelFilter(RejectionFilter):
    """The disturbance-model filter (65) on the integrated (constant-rate) model d'' = w.

    xi = (d, d'), A_d = [[0, I], [0, 0]], C_d = [I, 0], E_d = [0; I]; the gain
    L_d = [2 zeta w_n I; w_n^2 I] with w_n = mu and zeta = 1/sqrt(2) places
    each axis of F_d at s^2 + 2 zeta w_n s + w_n^2. A ramp-like load (ice
    compaction, a turning current) is then tracked without lag, which the
    direct filter cannot do. Its Euler-sampled loop is not derived (see
    ``aff.design.vessel.sampled_loop``).
    """

    kind = "model"
    equation = "(65)"
    state_name = "xi"
    state_unit = "-"
    state_description = "state of the disturbance model filter (65)"
    sampled_loop = False
    damping = 1.0 / np.sqrt(2.0)

    def matrices(self):
        identity, zero = np.eye(3), np.zeros((3, 3))
        bandwidth = self.mu
        a_d = np.block([[zero, identity], [zero, zero]])
        c_d = np.hstack([identity, zero])
        l_d = np.vstack([2.0 * self.damping * bandwidth * identity, bandwidth ** 2 * identity])
        return a_d, l_d, c_d, np.vstack([zero, identity])
