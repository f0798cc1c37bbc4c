"""Disturbance rejection Delta for the vessel: eqs. (57)-(68).

All filters feed on the acceleration-based injection of eq. (57),

    eps = d - Delta = M a(t) - Gamma - rho(eta, nu),

available because a = nu' is measured (tau = Gamma - Delta is applied). The
expressions take CasADi matrices (symbols or numbers).
"""

import casadi as ca
import numpy as np


def injection(mass, acceleration, gamma, rho):
    """eps = M a - Gamma - rho of eq. (57) [N, N, N m]."""
    return ca.DM(mass) @ acceleration - gamma - rho


def direct_filter_rate(mu, mass, acceleration, gamma, rho):
    """Delta' of the direct filter, eq. (58a): mu (M a - Gamma - rho) = mu eps.

    Parameters
    ----------
    mu : float
        Filter gain [1/s] > 0.
    mass : (3, 3) array_like
    acceleration : casadi (3,)
        The measured dynamic acceleration a = nu'.
    gamma, rho : casadi (3,)
        The applied nominal law and rho(eta, nu).
    """
    return mu * injection(mass, acceleration, gamma, rho)


def clf_filter_rate(mu, mass, acceleration, gamma, rho, z2):
    """Delta' of the CLF filter, eq. (61a): mu (M a - Gamma - rho + z_2).

    (61c) as printed drops a factor mu on z_2; (61a), (61b) and (63) agree
    with this form (see ERRATA). ``z2`` is nu~ + K_1 eta~_v.
    """
    return mu * (injection(mass, acceleration, gamma, rho) + z2)


def open_loop_rate(mu, mass, acceleration, measured_thrust, delta):
    """The open-loop load estimator of eq. (68): Delta' = mu (M a - tau_o - Delta).

    It is (58a) with rho = 0 and the measured actuation tau_o in place of
    Gamma - Delta, so it needs no controller in the loop (Section V-B).
    """
    return mu * (ca.DM(mass) @ acceleration - measured_thrust - delta)


class DisturbanceModel:
    """A linear disturbance model (64) and its observer gain for eq. (65).

    Parameters
    ----------
    a_d, c_d, l_d : array_like
        A_d (q x q), C_d (3 x q), L_d (q x 3), with F_d = A_d - L_d C_d Hurwitz.
    name : str
    """

    def __init__(self, a_d, c_d, l_d, name):
        self.a_d = np.asarray(a_d, dtype=float)
        self.c_d = np.asarray(c_d, dtype=float)
        self.l_d = np.asarray(l_d, dtype=float)
        self.name = name
        poles = np.linalg.eigvals(self.a_d - self.l_d @ self.c_d)
        if not np.all(poles.real < 0.0):
            raise ValueError(f"{name}: F_d = A_d - L_d C_d is not Hurwitz (poles {poles})")

    @property
    def order(self):
        """q, the dimension of the disturbance state xi."""
        return self.a_d.shape[0]

    def state_rate(self, xi_hat, eps):
        """xi_hat' = A_d xi_hat + L_d eps, eq. (65a)."""
        return ca.DM(self.a_d) @ xi_hat + ca.DM(self.l_d) @ eps

    def output(self, xi_hat):
        """Delta = C_d xi_hat, eq. (65b)."""
        return ca.DM(self.c_d) @ xi_hat


def constant_disturbance_model(mu):
    """A_d = 0, C_d = I, L_d = mu I: the model that makes (65) the direct filter (58), eq. (67)."""
    return DisturbanceModel(np.zeros((3, 3)), np.eye(3), mu * np.eye(3), "constant")


def ramp_disturbance_model(bandwidth, damping=1.0 / np.sqrt(2.0)):
    """The integrated (constant-rate) disturbance model: d'' = w, per axis.

    xi = (d, d'), A_d = [[0, I], [0, 0]], C_d = [I, 0]; observable. The gain
    L_d = [2 zeta w_n I; w_n^2 I] places each axis of F_d at
    s^2 + 2 zeta w_n s + w_n^2. A ramp-like load (ice compaction, a turning
    current) is then tracked without lag, which the direct filter cannot do.

    Parameters
    ----------
    bandwidth : float
        w_n [rad/s] > 0.
    damping : float
        zeta > 0.
    """
    if not bandwidth > 0.0 or not damping > 0.0:
        raise ValueError(f"expected bandwidth > 0 and damping > 0, got {bandwidth}, {damping}")
    identity, zero = np.eye(3), np.zeros((3, 3))
    a_d = np.block([[zero, identity], [zero, zero]])
    c_d = np.hstack([identity, zero])
    l_d = np.vstack([2.0 * damping * bandwidth * identity, bandwidth ** 2 * identity])
    return DisturbanceModel(a_d, c_d, l_d, "ramp")
