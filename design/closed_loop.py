"""Linear closed-loop error systems of a design at a frozen yaw rate r.

For the AFF laws the error system is exactly linear in (z, eps) once Gamma has
cancelled rho (eqs. (40), (51), (53)); its matrices follow from the structure
that ``tests/test_vessel_laws.py`` checks against the symbolically derived
dynamics:

    z' = A(r) z + B eps,   A(r) = [[-S(r) - K_1, I], [-M^-1 c, -M^-1 K_2]],   B = [0; M^-1]

with c = I for Prop. 1 and c = 0 for Prop. 2, and for the filters

    direct (59):  eps' = -mu eps + d'
    clf (63):     eps' = -mu eps - mu z_2 + d'
    model (66b):  xi~' = F_d xi~,   eps = C_d xi~.

For the nPID baseline it is the plant linearised at rest under the PID law
(states eta, nu, int e) together with the observer error.
"""

import numpy as np

from design.rejection import ramp_disturbance_model
from models.kinematics import yaw_skew


def nominal_matrices(design, yaw_rate=0.0):
    """A(r) and B of eq. (53) for a Prop. 1 or Prop. 2 design."""
    mass_inverse = np.linalg.inv(design.vessel.mass)
    coupling = np.eye(3) if design.law == "prop1" else np.zeros((3, 3))
    a = np.block([[-np.asarray(yaw_skew(yaw_rate)) - design.k1, np.eye(3)],
                  [-mass_inverse @ coupling, -mass_inverse @ design.k2]])
    b = np.vstack([np.zeros((3, 3)), mass_inverse])
    return a, b


def disturbance_model(design):
    """The disturbance model of a ``model`` rejection: the ramp model at w_n = mu."""
    return ramp_disturbance_model(design.mu)


def closed_loop_matrix(design, yaw_rate=0.0):
    """The autonomous closed-loop error matrix (d' = 0) of a design at yaw rate r.

    Returns
    -------
    ndarray
        (z, eps) for the direct and CLF filters (12 x 12), (z, xi~) for the
        model filter, and (eta, nu, int e, observer error) for the nPID.
    """
    if design.law == "npid":
        return _npid_matrix(design)
    a, b = nominal_matrices(design, yaw_rate)
    mu = design.mu
    if design.rejection == "direct":
        return np.block([[a, b], [np.zeros((3, 6)), -mu * np.eye(3)]])
    if design.rejection == "clf":
        z2_selector = np.hstack([np.zeros((3, 3)), np.eye(3)])
        return np.block([[a, b], [-mu * z2_selector, -mu * np.eye(3)]])
    model = disturbance_model(design)
    f_d = model.a_d - model.l_d @ model.c_d
    return np.block([[a, b @ model.c_d], [np.zeros((model.order, 6)), f_d]])


def _npid_matrix(design):
    gains, vessel = design.npid, design.vessel
    mass_inverse = np.linalg.inv(vessel.mass)
    zero, identity = np.zeros((3, 3)), np.eye(3)
    plant = np.block([
        [zero, identity, zero],
        [-mass_inverse @ gains.kp, -mass_inverse @ (vessel.linear_damping + gains.kd),
         -mass_inverse @ gains.ki],
        [identity, zero, zero]])
    observer = np.block([
        [-gains.k1, identity, zero],
        [-mass_inverse @ gains.k4, -mass_inverse @ vessel.linear_damping, mass_inverse],
        [-gains.k3, zero, zero]])
    return np.block([[plant, np.zeros((9, 9))], [np.zeros((9, 9)), observer]])


def closed_loop_poles(design, yaw_rate=0.0):
    """Eigenvalues of :func:`closed_loop_matrix`, slowest first [1/s]."""
    poles = np.linalg.eigvals(closed_loop_matrix(design, yaw_rate))
    return poles[np.argsort(-poles.real)]
