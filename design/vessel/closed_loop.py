"""Closed-loop error systems of a design, by symbolic Jacobians of the derived dynamics.

For an AFF design the error state is x~ = (eta~_v, nu~) of eqs. (33)-(34),
with the filter's estimation error xi~ = xi - s appended: the state of the
disturbance model (64) that the filter assumes less the filter state (see
``aff.design.vessel.rejection``). For the direct and CLF filters xi = d and
s = Delta, so xi~ is the rejection error eps = d - Delta and the input is d';
for the model filter xi = (d, d') and the input is the model's w. The closed loop is
assembled from the pieces the controller really uses — the vessel model (18),
the error map of ``aff.design.vessel.error_dynamics``, the law of Proposition 1 or 2,
and the filter — and differentiated with CasADi at the origin of the errors,
along a reference that turns at the yaw rate r. Since Gamma cancels rho and
the remaining terms are linear in the errors once r is frozen, these
Jacobians are the exact frozen-r matrices of (53) with (59), (63) or (66):

    d/dt (x~, xi~) = A(r) (x~, xi~) + E w,   w = d' for (58) and (61)

They are affine in r (r enters only through S(r)), so for a time-varying
r(t) with |r| <= r_max the closed loop is a convex combination of the two
vertex systems A(-r_max) and A(+r_max) at every instant, and one quadratic
Lyapunov function that works at both vertices works for every such r(t).

For the nPID baseline the matrix is the plant linearised at rest under the
PID law (states eta, nu, int e) together with the observer error
(:func:`npid_matrix`).

A plant that is not the model (``aff.models.vessel.mismatch``: mass and
damping scaled per DOF) changes the loop in two ways. Its acceleration is
M_p^-1 (tau + d + rho_p): the tracking errors evolve by the plant's M_p and
rho_p, while Gamma, the filter's injection M a - tau - rho and its rho stay
the model's, so the loop's matrices are those of the plant and the
controller together, differentiated as before. And along a turning
reference the origin of the errors needs the thrust -d - rho_p(v_d) where
Gamma(0) supplies -rho(v_d): the filter makes up the difference, so at
the equilibrium Delta = d + rho_p(v_d) - rho(v_d), the rejection error and
the thrust error sit at -(rho_p - rho)(v_d), and the Jacobians are taken
there (``ErrorSystem.drift`` is the rate left at that point: zero when the
filter's disturbance model holds a constant load, as the three shipped
filters' do). With the plant equal to the model both shifts vanish and the
matrices are the nominal ones, entry for entry.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from aff.design.vessel.error_dynamics import error_dynamics
from aff.design.vessel.laws import backstepping_state
from aff.design.vessel.rejection import fallback_gain, injection
from aff.models.kinematics import rotation_yaw
from aff.models.vessel.dynamics import hydrodynamic_terms, vessel_dynamics
from aff.models.vessel.mismatch import PlantScale, plant_vessel


@dataclass(frozen=True)
class ErrorSystem:
    """Frozen-r matrices of an AFF design's closed loop, as CasADi functions of r.

    ``nominal(r) -> (A, B)``: x~' = A x~ + B eps, eq. (53) in x~ coordinates.
    ``full(r) -> (A, E)``: the loop with its filter, input the disturbance
    model's w (d' for the direct and CLF filters).
    ``drift(r) -> rate``: the full loop's rate at the point it is linearised at
    (zero where that point is an equilibrium; see the module docstring).
    In both the first six states are x~ = (eta~_v, nu~).
    """

    nominal: ca.Function
    full: ca.Function
    drift: ca.Function


@dataclass(frozen=True)
class TrackingLoop:
    """Symbolic pieces of an AFF loop along a reference turning at the yaw rate r.

    Everything is expressed in the tracking error x~ = (eta~_v, nu~) of
    eqs. (33)-(34), the reference heading psi_d and r; the vessel's own
    (eta, nu) are recovered from them by inverting (33) and (34a).
    """

    tracking: ca.SX        # x~ (6,)
    yaw_rate: ca.SX        # r [rad/s]
    heading_d: ca.SX       # psi_d [rad]
    eta: ca.SX             # (3,) in terms of x~, psi_d
    nu: ca.SX              # (3,) in terms of x~, r, psi_d
    gamma: ca.SX           # the nominal law Gamma(x~) [N, N, N m]
    rho: ca.SX             # rho(eta, nu) [N, N, N m]
    z2: ca.SX              # nu~ + K_1 eta~_v of the backstepping
    tracking_rates: object  # (applied thrust, load) -> x~', by the plant's dynamics
    rho_mismatch: ca.SX    # rho_p(eta, nu) - rho(eta, nu): what the model misses [N, N, N m]


def tracking_loop(design, plant=PlantScale()):
    """Build the :class:`TrackingLoop` of a ``prop1`` or ``prop2`` design driving the vessel
    ``plant`` makes of its model (``aff.models.vessel.mismatch.PlantScale``)."""
    family = design.law_family
    if not family.feedforward:
        raise ValueError(f"error systems exist for the AFF laws, not {design.law!r}")
    vessel = design.vessel
    simulated = plant_vessel(vessel, plant)
    mass = ca.DM(simulated.mass)
    system = error_dynamics(vessel)             # the errors and a_d are kinematics: the same
    plant_system = error_dynamics(simulated)

    position_error, velocity_error = ca.SX.sym("eta_v_err", 3), ca.SX.sym("nu_err", 3)
    yaw_rate, heading_d = ca.SX.sym("r"), ca.SX.sym("psi_d")
    eta_d = ca.vertcat(0, 0, heading_d)
    eta_d_dot, eta_d_ddot = ca.vertcat(0, 0, yaw_rate), ca.DM.zeros(3)
    heading = heading_d + position_error[2]
    eta = eta_d + rotation_yaw(heading) @ position_error            # inverts (33)
    nu = velocity_error + rotation_yaw(heading).T @ eta_d_dot       # inverts (34a)
    errors = system["errors"](eta, nu, eta_d, eta_d_dot)
    a_d = system["reference_acceleration"](eta, nu, eta_d_dot, eta_d_ddot)
    rho = hydrodynamic_terms(vessel)(eta, nu)
    gamma = family.nominal(design, errors[0], errors[1], nu[2], rho, a_d)
    _, z2 = backstepping_state(design.k1, errors[0], errors[1])

    def tracking_rates(tau, load):
        position_rate, momentum_rate = plant_system["rates"](eta, nu, tau, load, eta_d,
                                                             eta_d_dot, eta_d_ddot)
        return ca.vertcat(position_rate, ca.solve(mass, momentum_rate))

    return TrackingLoop(ca.vertcat(position_error, velocity_error), yaw_rate, heading_d,
                        eta, nu, gamma, rho, z2, tracking_rates,
                        hydrodynamic_terms(simulated)(eta, nu) - rho)


def at_origin(expressions, symbols):
    """The expressions with every symbol in ``symbols`` set to zero."""
    return ca.substitute(expressions, symbols, [ca.DM.zeros(p.shape) for p in symbols])


def at_point(expressions, symbols, values):
    """The expressions with each symbol of ``symbols`` replaced by its entry of ``values``."""
    return ca.substitute(expressions, symbols, values)


def error_system(design, thrust_lag=None, plant=PlantScale()):
    """Build the :class:`ErrorSystem` of a ``prop1`` or ``prop2`` design.

    Parameters
    ----------
    design : aff.design.design_file.Design
    plant : aff.models.vessel.mismatch.PlantScale
        How the vessel the loop drives differs from the design's model (module
        docstring); default: not at all.
    thrust_lag : float, optional
        With a time constant T [s], the loop gets first-order thrusters,
        tau_o' = (Gamma - Delta - tau_o) / T, and the thrust error
        tau~ = tau_o - (Gamma(0) - d) against the thrust that holds the
        origin under the load d is appended to the state (so a constant load
        leaves the origin an equilibrium, and d' drives tau~ too). The filters
        then inject eps = M a - tau_o - rho - Delta, as the sampled controller
        does. Gamma no longer cancels rho at once, so the matrices are the
        linearisation along the turning reference, and they depend on |r| as
        well as r: use r = -r_max, 0, r_max as vertices.
    """
    loop = tracking_loop(design, plant)
    vessel = design.vessel
    dynamics = vessel_dynamics(plant_vessel(vessel, plant))      # the acceleration measured
    tracking, gamma, rho = loop.tracking, loop.gamma, loop.rho
    eta, nu, yaw_rate, heading_d = loop.eta, loop.nu, loop.yaw_rate, loop.heading_d
    tracking_rates = loop.tracking_rates
    # what Delta carries at the equilibrium beyond d: the plant's rho less the model's, on v_d
    offset = at_origin([loop.rho_mismatch], [tracking, heading_d])[0]

    def actuation(delta, load, load_rate):
        """(applied thrust, extra states, their rates) for a given Delta."""
        if thrust_lag is None:
            return gamma - delta, ca.SX(0, 1), ca.SX(0, 1)
        lag_error = ca.SX.sym("tau_err", 3)
        applied = ca.substitute(gamma, tracking, ca.DM.zeros(6)) - load + lag_error
        return applied, lag_error, (gamma - delta - applied) / thrust_lag + load_rate

    load, eps = ca.SX.sym("d", 3), ca.SX.sym("eps", 3)
    applied, lag_state, lag_rate = actuation(load - eps, load, ca.DM.zeros(3))
    nominal_state = ca.vertcat(tracking, lag_state)
    nominal_rate = ca.vertcat(tracking_rates(applied, load), lag_rate)
    nominal_symbols = [tracking, lag_state, eps, load, heading_d]
    nominal_point = [ca.DM.zeros(6), -offset if thrust_lag is not None else ca.SX(0, 1),
                     -offset, ca.DM.zeros(3), ca.DM(0)]

    rejection = design.rejection_filter
    xi, xi_err = ca.SX.sym("xi", rejection.order), ca.SX.sym("xi_err", rejection.order)
    noise = ca.SX.sym("w", rejection.e_d.shape[1])
    load_of_xi = ca.DM(rejection.c_d) @ xi                               # d = C_d xi, (64)
    delta = rejection.delta(xi - xi_err)
    xi_rate = ca.DM(rejection.a_d) @ xi + ca.DM(rejection.e_d) @ noise
    applied, lag_state, lag_rate = actuation(delta, load_of_xi, ca.jtimes(load_of_xi, xi, xi_rate))
    _, acceleration = dynamics(eta, nu, applied, load_of_xi)
    # the filter's injection (57) uses the thrust it paired with: Gamma when tau_o = Gamma - Delta
    filter_rate = rejection.rate(xi - xi_err, injection(vessel.mass, acceleration,
                                                        applied + delta, rho), loop.z2)
    state = ca.vertcat(tracking, xi_err, lag_state)
    rate = ca.vertcat(tracking_rates(applied, load_of_xi), xi_rate - filter_rate, lag_rate)
    symbols = [tracking, xi_err, lag_state, xi, heading_d, noise]
    point = [ca.DM.zeros(6), -ca.DM(rejection.c_d_inverse) @ offset,
             -offset if thrust_lag is not None else ca.SX(0, 1), ca.DM.zeros(rejection.order),
             ca.DM(0), ca.DM.zeros(noise.shape)]

    nominal = ca.Function("nominal_error_system", [yaw_rate],
                          at_point([ca.jacobian(nominal_rate, nominal_state),
                                    ca.jacobian(nominal_rate, eps)], nominal_symbols,
                                   nominal_point), ["r"], ["A", "B"])
    full = ca.Function("closed_loop_error_system", [yaw_rate],
                       at_point([ca.jacobian(rate, state), ca.jacobian(rate, noise)], symbols,
                                point), ["r"], ["A", "E"])
    drift = ca.Function("closed_loop_drift", [yaw_rate], at_point([rate], symbols, point),
                        ["r"], ["rate"])
    return ErrorSystem(nominal, full, drift)


def nominal_matrices(design, yaw_rate=0.0):
    """A(r) and B of eq. (53), in x~ = (eta~_v, nu~) coordinates, as ndarrays."""
    a, b = error_system(design).nominal(yaw_rate)
    return np.asarray(a), np.asarray(b)


def fallback_matrix(design, yaw_rate=0.0):
    """The loop (53) of an AFF design under its integral fallback, in (x~, eps), at yaw rate r.

    eps' = -Delta' = -K_I z_2 for a constant load (``aff.design.vessel.rejection``),
    with z_2 = K_1 eta~_v + nu~: the loop the DP computer runs while the
    accelerometers give no acceleration. (9, 9) ndarray.
    """
    a, b = nominal_matrices(design, yaw_rate)
    gain = fallback_gain(design.vessel.mass, design.k2)
    return np.block([[a, b], [-gain @ np.hstack([design.k1, np.eye(3)]), np.zeros((3, 3))]])


def closed_loop_matrix(design, yaw_rate=0.0, plant=PlantScale()):
    """The autonomous closed-loop error matrix (d' = 0, w = 0) of a design at yaw rate r.

    Parameters
    ----------
    design : aff.design.design_file.Design
    yaw_rate : float
        r [rad/s] for an AFF design; the nPID's loop is that at rest.
    plant : aff.models.vessel.mismatch.PlantScale
        The vessel the loop drives (default: the model).

    Returns
    -------
    ndarray
        (x~, xi~): (x~, eps) for the direct and CLF filters (9 x 9), and
        (eta, nu, int e, observer error) for the nPID (:func:`npid_matrix`).
    """
    if not design.law_family.feedforward:
        return npid_matrix(design, plant)
    return np.asarray(error_system(design, None, plant).full(yaw_rate)[0])


def npid_matrix(design, plant=PlantScale()):
    """The nPID loop with its observer (``aff.design.vessel.npid``) at rest, driving ``plant``.

    Linearised at rest (psi = 0, so R = I, and the quadratic damping has no
    slope), in the state (eta, nu, int e, e_eta, e_nu, e_b) with the observer
    errors e = true - estimate (the load b constant), the thrust is
    tau = -K_p (eta - e_eta) - K_d (nu - e_nu) - K_i int e, and

        eta' = nu,   M_p nu' = -D_p nu + tau,   (int e)' = eta - e_eta,
        e_eta' = e_nu - K_1 e_eta,   e_b' = -K_3 e_eta,
        e_nu' = nu' - M^-1 (-D (nu - e_nu) - e_b + tau + K_4 e_eta),

    the observer running on the model's M and D. With the plant equal to the
    model, e_nu' = M^-1 (-D e_nu + e_b - K_4 e_eta) no longer depends on the
    vessel's own state: the matrix is block triangular, and its eigenvalues
    are those of the PID loop and of the observer, each placed by the tuning
    rule. (18, 18) ndarray.
    """
    gains, vessel = design.npid, design.vessel
    simulated = plant_vessel(vessel, plant)
    mass_inverse, plant_mass_inverse = np.linalg.inv(vessel.mass), np.linalg.inv(simulated.mass)
    damping, plant_damping = vessel.linear_damping, simulated.linear_damping
    zero, identity = np.zeros((3, 3)), np.eye(3)
    thrust = np.hstack([-gains.kp, -gains.kd, -gains.ki, gains.kp, gains.kd, zero])
    velocity_rate = plant_mass_inverse @ (np.hstack([zero, -plant_damping, zero, zero, zero,
                                                     zero]) + thrust)
    estimate_rate = mass_inverse @ (np.hstack([zero, -damping, zero, gains.k4, damping,
                                               -identity]) + thrust)
    return np.vstack([
        np.hstack([zero, identity, zero, zero, zero, zero]),
        velocity_rate,
        np.hstack([identity, zero, zero, -identity, zero, zero]),
        np.hstack([zero, zero, zero, -gains.k1, identity, zero]),
        velocity_rate - estimate_rate,
        np.hstack([zero, zero, zero, -gains.k3, zero, zero])])


def closed_loop_poles(design, yaw_rate=0.0):
    """Eigenvalues of :func:`closed_loop_matrix`, slowest first [1/s]."""
    poles = np.linalg.eigvals(closed_loop_matrix(design, yaw_rate))
    return poles[np.argsort(-poles.real)]
