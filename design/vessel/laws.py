"""Nominal DP tracking laws Gamma of Propositions 1 and 2, and their ISS constants.

Both laws act on the VP errors of eq. (33) and use the backstepping
coordinates z_1 = eta~_v, z_2 = nu~ + K_1 eta~_v (z = T x~, eq. (44)). With
tau = Gamma - Delta and eps = d - Delta they give

    Prop. 1, eq. (37):  z_1' = -S(r) z_1 - K_1 z_1 + z_2,  M z_2' = -z_1 - K_2 z_2 + eps   (40)
    Prop. 2, eq. (49):  z_1' = -S(r) z_1 - K_1 z_1 + z_2,  M z_2' = -K_2 z_2 + eps         (51)

The expressions take CasADi matrices (symbols or numbers).
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from aff.models.kinematics import yaw_skew


def prop2_gains(c1, c2, kappa1):
    """K_1 = C_1 + kappa_1 I and K_2 = C_2 + I / (4 kappa_1) of Proposition 2.

    Parameters
    ----------
    c1, c2 : (3, 3) array_like
        Symmetric positive definite C_1 [1/s] and C_2 [kg/s, kg m^2/s ...].
    kappa1 : float
        kappa_1 > 0 [1/s].
    """
    identity = np.eye(3)
    return (np.asarray(c1, dtype=float) + kappa1 * identity,
            np.asarray(c2, dtype=float) + identity / (4.0 * kappa1))


def backstepping_state(k1, position_error, velocity_error):
    """z = (z_1, z_2) = (eta~_v, nu~ + K_1 eta~_v) of Section IV-A."""
    return position_error, velocity_error + ca.DM(k1) @ position_error


def _nominal(mass, k1, k2, position_error, velocity_error, yaw_rate, rho,
             reference_acceleration, identity_weight):
    mass, k1, k2 = ca.DM(mass), ca.DM(k1), ca.DM(k2)
    position_gain = identity_weight * ca.DM.eye(3) + k2 @ k1 - mass @ k1 @ yaw_skew(yaw_rate)
    return (-position_gain @ position_error - (k2 + mass @ k1) @ velocity_error - rho
            + mass @ reference_acceleration)


def prop1_law(mass, k1, k2, position_error, velocity_error, yaw_rate, rho,
              reference_acceleration):
    """Gamma of Proposition 1, eq. (37) [N, N, N m].

    Gamma = -[I + K_2 K_1 - M K_1 S(r)] eta~_v - [K_2 + M K_1] nu~ - rho(eta, nu) + M a_d.

    Parameters
    ----------
    mass : (3, 3) array_like
        M of eq. (18b).
    k1, k2 : (3, 3) array_like
        Symmetric positive definite gains K_1 [1/s] and K_2.
    position_error, velocity_error : casadi (3,)
        eta~_v and nu~ of eqs. (33)-(34).
    yaw_rate : casadi scalar
        r [rad/s].
    rho : casadi (3,)
        rho(eta, nu) of eq. (18b).
    reference_acceleration : casadi (3,)
        a_d of eq. (34b).
    """
    return _nominal(mass, k1, k2, position_error, velocity_error, yaw_rate, rho,
                    reference_acceleration, 1.0)


def prop2_law(mass, k1, k2, position_error, velocity_error, yaw_rate, rho,
              reference_acceleration):
    """Gamma of Proposition 2, eq. (49): as (37) without the identity in the first gain.

    Use with K_1, K_2 from :func:`prop2_gains`; arguments as :func:`prop1_law`.
    """
    return _nominal(mass, k1, k2, position_error, velocity_error, yaw_rate, rho,
                    reference_acceleration, 0.0)


@dataclass(frozen=True)
class IssConstants:
    """The constants of the bound (38): |x~(t)| <= max{k |x~0| e^(-lambda t), gamma ||eps||}."""

    k: float        # overshoot, eq. (47)
    lam: float      # decay rate lambda [1/s], eq. (47), as printed (valid for eps = 0)
    lam_with_input: float  # lambda / 2 [1/s]: the rate (38) is proven with when eps != 0
    gamma: float    # ISS gain from eps, eq. (48) [m/N and rad/(N m) mixed: |x~| per |eps|]
    c1: float
    c2: float
    c3: float       # c_3 (Prop. 1) or c_3 bar (Prop. 2)
    sigma1: float
    sigma2: float


def iss_constants(mass, k1, k2, law, c1_gain=None, c2_gain=None):
    """The analytic k, lambda, gamma of Propositions 1-2, eqs. (42)-(48) and (52).

    c_1 = min{1, lambda_min(M)} / 2 and c_2 = max{1, lambda_max(M)} / 2 bound
    V = z_1' z_1 / 2 + z_2' M z_2 / 2 of (41); c_3 = lambda_min(K_1, K_2) / 2 for
    Prop. 1, c_3 bar = lambda_min(C_1, C_2) / 2 for Prop. 2; sigma_1,2 are the
    square roots of the extreme eigenvalues of T'T, eq. (45). Then
    k = sigma_2 / sigma_1 sqrt(c_2 / c_1), lambda = c_3 / c_2 and
    gamma = c_2 / (sigma_1 c_1 c_3), as printed.

    Note: lambda = c_3 / c_2 is the decay rate of |z| for eps = 0 (where
    V' <= -2 c_3 |z|^2); outside the ball |z| >= |eps| / c_3 only
    V' <= -c_3 |z|^2 holds, so with a nonzero eps the max-form bound (38)
    is guaranteed with half that rate.

    Parameters
    ----------
    mass, k1, k2 : (3, 3) array_like
    law : {"prop1", "prop2"}
    c1_gain, c2_gain : (3, 3) array_like, optional
        C_1 and C_2, required for Prop. 2.
    """
    eig = np.linalg.eigvalsh
    mass_eig = eig(np.asarray(mass, dtype=float))
    c1 = 0.5 * min(1.0, mass_eig[0])
    c2 = 0.5 * max(1.0, mass_eig[-1])
    if law == "prop1":
        c3 = 0.5 * min(eig(k1)[0], eig(k2)[0])
    elif law == "prop2":
        c3 = 0.5 * min(eig(c1_gain)[0], eig(c2_gain)[0])
    else:
        raise ValueError(f"law: expected 'prop1' or 'prop2', got {law!r}")
    transform = np.block([[np.eye(3), np.zeros((3, 3))], [np.asarray(k1), np.eye(3)]])
    t_eig = eig(transform.T @ transform)
    sigma1, sigma2 = float(np.sqrt(t_eig[0])), float(np.sqrt(t_eig[-1]))
    return IssConstants(k=sigma2 / sigma1 * np.sqrt(c2 / c1), lam=c3 / c2,
                        lam_with_input=c3 / (2.0 * c2),
                        gamma=c2 / (sigma1 * c1 * c3), c1=c1, c2=c2, c3=c3,
                        sigma1=sigma1, sigma2=sigma2)
