"""The vessel-parallel (VP) tracking error dynamics, eqs. (33)-(35), derived symbolically.

The errors are defined as in the paper,

    eta~_v = R(psi)^T (eta - eta_d(t)),   v_d = R(psi)^T eta_d'(t),   nu~ = nu - v_d,

and their time derivatives are obtained by the chain rule with CasADi's
Jacobians along eta' = R(psi) nu of eq. (18a) and the vessel dynamics (18b),
not typed in from (35). The tests compare the result with (35).
"""

import casadi as ca

from aff.models.kinematics import rotation_yaw
from aff.models.vessel.dynamics import hydrodynamic_terms


def _time_derivative(expression, pairs):
    """d/dt of ``expression`` given (variable, its time derivative) pairs."""
    return sum((ca.jacobian(expression, variable) @ rate for variable, rate in pairs),
               ca.SX.zeros(expression.shape))


def error_dynamics(vessel):
    """The VP error system of a vessel, as CasADi functions.

    Parameters
    ----------
    vessel : aff.models.vessel.dynamics.Vessel

    Returns
    -------
    dict of casadi.Function
        ``errors``: (eta, nu, eta_d, eta_d_dot) -> (eta_v_err, nu_err), eq. (33), (34a);
        ``rates``: (eta, nu, tau, d, eta_d, eta_d_dot, eta_d_ddot) ->
        (eta_v_err_dot, M nu_err_dot), their derivatives along (18);
        ``reference_acceleration``: (eta, nu, eta_d_dot, eta_d_ddot) -> a_d = d/dt v_d.
    """
    eta, nu = ca.SX.sym("eta", 3), ca.SX.sym("nu", 3)
    tau, d = ca.SX.sym("tau", 3), ca.SX.sym("d", 3)
    eta_d, eta_d_dot, eta_d_ddot = (ca.SX.sym(name, 3)
                                    for name in ("eta_d", "eta_d_dot", "eta_d_ddot"))
    mass = ca.DM(vessel.mass)
    rotation = rotation_yaw(eta[2])
    eta_dot = rotation @ nu                                               # (18a)
    nu_dot = ca.solve(mass, tau + hydrodynamic_terms(vessel)(eta, nu) + d)  # (18b)

    position_error = rotation.T @ (eta - eta_d)                           # (33)
    desired_velocity = rotation.T @ eta_d_dot                             # (34a)
    velocity_error = nu - desired_velocity
    along = [(eta, eta_dot), (nu, nu_dot), (eta_d, eta_d_dot), (eta_d_dot, eta_d_ddot)]
    position_error_dot = _time_derivative(position_error, along)
    reference_acceleration = _time_derivative(desired_velocity, along)   # a_d of (34b)
    momentum_error_dot = mass @ _time_derivative(velocity_error, along)

    errors = ca.Function("vp_errors", [eta, nu, eta_d, eta_d_dot],
                         [position_error, velocity_error],
                         ["eta", "nu", "eta_d", "eta_d_dot"], ["eta_v_err", "nu_err"])
    rates = ca.Function("vp_error_rates", [eta, nu, tau, d, eta_d, eta_d_dot, eta_d_ddot],
                        [position_error_dot, momentum_error_dot],
                        ["eta", "nu", "tau", "d", "eta_d", "eta_d_dot", "eta_d_ddot"],
                        ["eta_v_err_dot", "M_nu_err_dot"])
    acceleration = ca.Function("reference_acceleration", [eta, nu, eta_d_dot, eta_d_ddot],
                               [reference_acceleration],
                               ["eta", "nu", "eta_d_dot", "eta_d_ddot"], ["a_d"])
    return {"errors": errors, "rates": rates, "reference_acceleration": acceleration}
