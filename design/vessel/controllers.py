"""Sampled-data DP controllers for the vessel: AFF (Props. 1-2 with a rejection filter) and nPID.

A controller runs once per sample time h (50 Hz in Section V). At sample k it
is handed the time, the motion estimate (see ``aff.design.sensing.motion_source``: eta_k,
nu_k and the acceleration nu'_{k-1} of the previous sample), the reference
(eta_d, eta_d', eta_d'') at t_k, and the thrust the thrusters produce now,
tau_o,k (load-cell feedback). It returns the commanded tau_k [N, N, N m].

The AFF injection uses the applied thrust: eps_{k-1} = M a_{k-1} - tau_o,{k-1}
- rho_{k-1} - Delta_{k-1}, which is eq. (57) whenever the thrusters deliver
tau = Gamma - Delta, and stays the true d - Delta when they lag or saturate.
The filter state advances by forward Euler with step h
(``RejectionFilter.step`` of ``aff.design.vessel.rejection``). A sample
without acceleration (nu'_{k-1} not finite: the accelerometers give none)
advances it by the integral fallback Delta' = K_I z_2 instead
(``RejectionFilter.fallback_step``), with z_2 of sample k - 1.
"""

import casadi as ca
import numpy as np

from aff.design.vessel.error_dynamics import error_dynamics
from aff.design.vessel.laws import backstepping_state
from aff.design.vessel.npid import npid_law, observer_rates
from aff.design.vessel.rejection import fallback_gain
from aff.models.buffered_function import BufferedFunction
from aff.models.errors import DesignError
from aff.models.kinematics import rotation_yaw, wrap_heading, yaw_matrix
from aff.models.vessel.dynamics import hydrodynamic_terms


def aff_law_function(design):
    """(eta, nu, eta_d, eta_d', eta_d'') -> (Gamma, rho, z_2) of an AFF design's law."""
    vessel = design.vessel
    system = error_dynamics(vessel)
    eta, nu = ca.SX.sym("eta", 3), ca.SX.sym("nu", 3)
    eta_d, eta_d_dot, eta_d_ddot = (ca.SX.sym(n, 3) for n in ("eta_d", "eta_d_dot", "eta_d_ddot"))
    position_error, velocity_error = system["errors"](eta, nu, eta_d, eta_d_dot)
    position_error = wrap_heading(position_error)
    a_d = system["reference_acceleration"](eta, nu, eta_d_dot, eta_d_ddot)
    rho = hydrodynamic_terms(vessel)(eta, nu)
    gamma = design.law_family.nominal(design, position_error, velocity_error, nu[2], rho, a_d)
    _, z2 = backstepping_state(design.k1, position_error, velocity_error)
    return ca.Function("aff_law", [eta, nu, eta_d, eta_d_dot, eta_d_ddot], [gamma, rho, z2],
                       ["eta", "nu", "eta_d", "eta_d_dot", "eta_d_ddot"], ["Gamma", "rho", "z2"])


class AFFController:
    """tau = Gamma - Delta: an AFF law (Proposition 1 or 2) with its rejection filter.

    Parameters
    ----------
    design : aff.design.design_file.Design
        A design of an AFF law (``law_family.feedforward``).
    dt : float
        Sample time h [s].

    Attributes
    ----------
    filter_state : ndarray
        The state s of the design's rejection filter (``aff.design.vessel.rejection``).
    previous : tuple or None
        (rho, z_2, thrust feedback) of the last sample, which the next
        sample's acceleration pairs with; None after a pause.
    fallback_gain : ndarray
        K_I of the integral fallback (``aff.design.vessel.rejection.fallback_gain``).
    """

    def __init__(self, design, dt):
        if not design.law_family.feedforward:
            raise ValueError(f"AFFController needs an AFF design, got {design.law}")
        self.design, self.dt = design, float(dt)
        self.mass = np.asarray(design.vessel.mass)
        self.law = BufferedFunction(aff_law_function(design))
        self.rejection = design.rejection_filter
        check_filter_step(design, dt)
        self.filter_state = self.rejection.initial_state()
        self.fallback_gain = fallback_gain(self.mass, design.k2)
        self.delta = np.zeros(3)
        self.previous = None

    def step(self, t, estimate, reference, thrust):
        """Return tau_k; advance Delta with the acceleration of the previous sample.

        The acceleration nu'_{k-1} is paired with the thrust and rho of sample
        k - 1, which the controller kept from its last call; without it, Delta
        advances by the integral fallback on z_2 of sample k - 1.
        """
        if self.previous is not None:
            rho, z2, previous_thrust = self.previous
            if np.isfinite(estimate.nu_dot).all():
                eps = self.mass @ estimate.nu_dot - previous_thrust - rho - self.delta
                self.filter_state = self.rejection.step(self.filter_state, eps, z2, self.dt)
            else:
                self.filter_state = self.rejection.fallback_step(
                    self.filter_state, z2, self.fallback_gain, self.dt)
            self.delta = self.rejection.delta(self.filter_state)
        gamma, rho, z2 = self.law(estimate.eta, estimate.nu, *reference)
        self.previous = (rho, z2, np.asarray(thrust, dtype=float))
        return gamma - self.delta

    def disengage(self):
        """Forget the sample the next acceleration would pair with; keep Delta."""
        self.previous = None


def check_filter_step(design, dt):
    """Refuse a filter too fast for forward Euler at the sample time.

    The filter's own dynamics (``RejectionFilter.fastest_pole``) must satisfy
    |1 + h lambda| < 1 with room to spare: this asks h max|lambda| <= 1.

    Raises
    ------
    DesignError
        Naming the design, the fastest filter pole and the sample time.
    """
    fastest = design.rejection_filter.fastest_pole()
    if fastest * dt > 1.0:
        raise DesignError(f"{design.name}: rejection filter too fast for the sample time: its "
                          f"fastest pole {fastest:.3g} 1/s times h = {dt:g} s is "
                          f"{fastest * dt:.3g} > 1; lower mu to at most "
                          f"{design.mu / (fastest * dt):.3g} 1/s")


def npid_function(design, dt):
    """One sample of the nPID and its observer, Euler-discretised, as a CasADi function."""
    vessel, gains = design.vessel, design.npid
    eta_hat, nu_hat, b_hat = (ca.SX.sym(n, 3) for n in ("eta_hat", "nu_hat", "b_hat"))
    measurement, thrust, integral = (ca.SX.sym(n, 3) for n in ("y", "tau_o", "integral"))
    eta_d, eta_d_dot = ca.SX.sym("eta_d", 3), ca.SX.sym("eta_d_dot", 3)
    velocity_reference = rotation_yaw(eta_hat[2]).T @ eta_d_dot
    tau = npid_law(gains, eta_hat, nu_hat - velocity_reference, eta_d, integral)
    eta_rate, nu_rate, b_rate = observer_rates(gains, vessel.mass, vessel.linear_damping,
                                               eta_hat, nu_hat, b_hat, measurement, thrust)
    return ca.Function(
        "npid_step", [eta_hat, nu_hat, b_hat, measurement, thrust, eta_d, eta_d_dot, integral],
        [tau, eta_hat + dt * eta_rate, nu_hat + dt * nu_rate, b_hat + dt * b_rate,
         integral + dt * wrap_heading(eta_hat - eta_d)],
        ["eta_hat", "nu_hat", "b_hat", "y", "tau_o", "eta_d", "eta_d_dot", "integral"],
        ["tau", "eta_hat_next", "nu_hat_next", "b_hat_next", "integral_next"])


class NpidController:
    """The ice-adapted nPID baseline with its passive observer (``aff.design.vessel.npid``).

    Uses only the measured eta of the estimate (a conventional DP system has
    no acceleration feedforward); the observer is fed the applied thrust.
    With a moving reference, K_d acts on nu_hat - R^T eta_d'.
    """

    def __init__(self, design, dt):
        if design.law != "npid":
            raise ValueError(f"NpidController needs an npid design, got {design.law}")
        self.design, self.dt = design, float(dt)
        self._step = BufferedFunction(npid_function(design, dt))
        self.disengage()

    def disengage(self):
        """Start afresh at the next engagement: the observer at the measured eta, the rest 0."""
        self.eta_hat = None
        self.nu_hat, self.b_hat, self.integral = np.zeros(3), np.zeros(3), np.zeros(3)
        self.delta = np.zeros(3)   # the observer's bias in the body frame, for comparison with d

    def step(self, t, estimate, reference, thrust):
        """Return tau_k; the observer then advances one sample with y_k and tau_o,k."""
        if self.eta_hat is None:
            self.eta_hat = np.asarray(estimate.eta, dtype=float).copy()
        eta_d, eta_d_dot, _ = reference
        tau, eta_hat, nu_hat, b_hat, integral = self._step(
            self.eta_hat, self.nu_hat, self.b_hat, estimate.eta, thrust, eta_d, eta_d_dot,
            self.integral)
        self.eta_hat, self.nu_hat, self.b_hat, self.integral = eta_hat, nu_hat, b_hat, integral
        self.delta = yaw_matrix(eta_hat[2]).T @ b_hat
        return tau


def make_controller(design, dt):
    """The sampled controller a design calls for: AFF for an AFF law, else the nPID."""
    if design.law_family.feedforward:
        return AFFController(design, dt)
    return NpidController(design, dt)
