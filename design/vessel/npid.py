"""The baseline the paper compares against: an ice-adapted nonlinear PID with a passive observer.

Control law (Fossen 2021, Section 12.2, in NED errors e = eta_hat - eta_d):

    tau = -R(psi)^T K_p e - K_d nu_hat - R(psi)^T K_i int(e) dt

Observer: the nonlinear passive DP observer of Fossen & Strand (1999) with the
wave filter removed, as ice-adapted DP systems do (Section V-C):

    eta_hat'  = R(psi) nu_hat + K_1 y~
    b_hat'    = K_3 y~
    M nu_hat' = -D nu_hat + R(psi)^T b_hat + tau + R(psi)^T K_4 y~,   y~ = y - eta_hat

with y the measured position and heading, and b a slowly varying NED load.

Tuning rule, per axis i on the decoupled linearisation m = M_ii, d = D_ii:
the PD part places the closed loop m s^2 + (d + K_d) s + K_p at natural
frequency w_c and damping zeta, and K_i = K_p w_c / 10 puts the integrator a
decade below (Fossen's rule of thumb). The observer error
(e_eta, e_nu, e_b) has the characteristic polynomial
s^3 + (k_1 + d/m) s^2 + (k_1 d + k_4)/m s + k_3/m; its three poles are placed
at -w_o.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from aff.models.kinematics import rotation_yaw, wrap_heading


@dataclass(frozen=True)
class NpidGains:
    """Gains of the nPID law and its observer, (3, 3) diagonal ndarrays."""

    kp: np.ndarray   # K_p [N/m, N/m, N m/rad]
    kd: np.ndarray   # K_d [N s/m, ..., N m s/rad]
    ki: np.ndarray   # K_i [N/(m s), ...]
    k1: np.ndarray   # observer position injection [1/s]
    k3: np.ndarray   # observer bias injection [N/m, ...]
    k4: np.ndarray   # observer velocity injection [N/m, ...]


def pid_gains(mass, damping, bandwidth, damping_ratio, integral_ratio=0.1):
    """K_p, K_d, K_i by per-axis pole placement (see the module docstring).

    Parameters
    ----------
    mass, damping : (3, 3) array_like
        M and the linear damping D; only their diagonals are used.
    bandwidth : float
        w_c [rad/s] > 0.
    damping_ratio : float
        zeta > 0.
    integral_ratio : float
        K_i = integral_ratio K_p w_c.

    Raises
    ------
    ValueError
        If the vessel's own damping exceeds what the placement asks for (K_d < 0).
    """
    m, d = np.diag(mass), np.diag(damping)
    kp = m * bandwidth ** 2
    kd = 2.0 * damping_ratio * bandwidth * m - d
    if np.any(kd < 0.0):
        raise ValueError(f"bandwidth {bandwidth} rad/s is too low: the hull damping alone "
                         "is above the requested damping ratio")
    return np.diag(kp), np.diag(kd), np.diag(integral_ratio * kp * bandwidth)


def observer_gains(mass, damping, bandwidth):
    """K_1, K_3, K_4 placing the observer error poles at -w_o (see the module docstring).

    Raises
    ------
    ValueError
        If w_o is so low that the hull damping alone is faster (K_1 < 0).
    """
    m, d = np.diag(mass), np.diag(damping)
    k1 = 3.0 * bandwidth - d / m
    if np.any(k1 < 0.0):
        raise ValueError(f"observer bandwidth {bandwidth} rad/s is below the hull's own decay")
    k4 = m * 3.0 * bandwidth ** 2 - k1 * d
    k3 = m * bandwidth ** 3
    return np.diag(k1), np.diag(k3), np.diag(k4)


def tuned_gains(mass, damping, bandwidth, damping_ratio, observer_bandwidth):
    """All nPID gains from the tuning rule."""
    kp, kd, ki = pid_gains(mass, damping, bandwidth, damping_ratio)
    k1, k3, k4 = observer_gains(mass, damping, observer_bandwidth)
    return NpidGains(kp, kd, ki, k1, k3, k4)


def npid_law(gains, eta_hat, nu_hat, eta_d, error_integral):
    """tau = -R^T K_p e - K_d nu_hat - R^T K_i int(e), e = eta_hat - eta_d [N, N, N m].

    The heading error is wrapped to (-pi, pi]; ``error_integral`` is the
    controller's running integral of those wrapped errors.
    """
    rotation = rotation_yaw(eta_hat[2])
    error = wrap_heading(eta_hat - eta_d)
    return (-rotation.T @ (ca.DM(gains.kp) @ error) - ca.DM(gains.kd) @ nu_hat
            - rotation.T @ (ca.DM(gains.ki) @ error_integral))


def observer_rates(gains, mass, damping, eta_hat, nu_hat, b_hat, measurement, tau):
    """(eta_hat', nu_hat', b_hat') of the passive observer without wave filter."""
    rotation = rotation_yaw(eta_hat[2])
    innovation = wrap_heading(measurement - eta_hat)
    eta_rate = rotation @ nu_hat + ca.DM(gains.k1) @ innovation
    bias_rate = ca.DM(gains.k3) @ innovation
    nu_rate = ca.solve(ca.DM(mass), -ca.DM(damping) @ nu_hat + rotation.T @ b_hat + tau
                       + rotation.T @ (ca.DM(gains.k4) @ innovation))
    return eta_rate, nu_rate, bias_rate
