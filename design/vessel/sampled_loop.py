"""The sampled-data AFF loop: one controller sample h as an exact linear map.

The controller of ``aff.design.vessel.controllers`` runs every h seconds. At
sample k it holds the command tau_c,k = Gamma(x~_k) - Delta_k until k + 1,
and it advances the direct or CLF filter with the acceleration of sample
k - 1, paired with the thrust and rho of that sample:

    Delta_k = Delta_{k-1} + h mu (eps_{k-1} [+ z2_{k-1}]),  eps_{k-1} = d_{k-1} - Delta_{k-1},

the forward-Euler form of (58a) and (61a). With the load a ramp within each
sample, d(t_k + s) = d_k + s d'_k, the rejection error eps_k = d_k - Delta_k
obeys, exactly,

    eps_{k+1} = (1 - h mu) eps_k [- h mu Z x~_k] + h d'_k,                  (a)

(with L_d = mu I; the code uses the filter's L_d, so a filter of the same
constant-load model with other gains per axis is covered as well)

and the plant between samples is driven by the thrust deficit

    v(t) = tau_c + d(t) - Gamma(0) = K x~_k + eps_k + s d'_k,               (b)

where K = dGamma/dx~ and Z = dz_2/dx~ are Jacobians at the origin of the
errors. The continuous plant x_p' = A_p x_p + B_v v + B_w d' (x_p = x~, or
(x~, tau^) with first-order thrusters, tau^ = tau_o + d - Gamma(0)) is
integrated over the sample with v ramping as in (b): one matrix exponential
of the augmented system (x_p, v, d') gives Phi, G_v and G_d in

    x_p,k+1 = Phi x_p,k + G_v (K x~_k + eps_k) + G_d d'_k.                   (c)

(a) and (c) are the discrete loop; with eps_k as input instead of (a) they
are the sampled nominal loop, the counterpart of (53).

Measurement noise: the controller sees x~_k + n_x,k (white noise on eta and
nu; at the origin of the errors x~ moves one to one with the measured eta
and nu, as R(psi_d) = I and eta_d' = (0, 0, r) is unchanged by a rotation
about z) and a_k + n_a,k. Then K n_x joins the command, and the injection
M a - tau_o - rho(measured) gains M n_a - R n_x, R = drho/dx~, so that

    eps_{k+1} gets - h mu (M n_a,k + (Z - R) n_x,k)

(see :meth:`SampledLoop.measurement_noise`).

A plant that is not the model (``aff.models.vessel.mismatch``). The plant
between samples is then the vessel's, M_p and rho_p, linearised where the
loop is at rest along the turn, as for the continuous loop
(``aff.design.vessel.closed_loop``): x~ = 0 and eps = v = tau^ = -(rho_p -
rho)(v_d). And the filter no longer sees the load: with the plant's
acceleration the injection of sample k is

    M a_k - tau_k - rho_k = d_k + f(x~_k, u_k),
    f = (M M_p^-1 - I)(Gamma(0) + u) + M M_p^-1 rho_p - rho,

where u_k = tau_k + d_k - Gamma(0) is the thrust deficit the acceleration
is paired with: tau^_k with the thrust lag, and without it the thrust of
the end of the last sample, u_k = v(t_k^-) = K x~_{k-1} + eps_{k-1} +
h d'_{k-1} by (b), which the loop then carries as a state. So (a) becomes

    eps_{k+1} = eps_k - h L_d (eps_k + F_x x~_k + F_u u_k) [- h L_d Z x~_k] + h d'_k,   (a')

with F_x and F_u the Jacobians of f at the point of rest. For the model
itself f is zero: u enters nothing, and the loop restricted to (x~, eps,
tau^) is the model's, entry for entry.

The model filter (65) is not covered: Euler-discretised, its estimation
error is driven by the disturbance state itself (the true xi evolves by
e^{A_d h}, the observer by I + h A_d), so its sampled loop has no input of
the form d' or w alone.

Dependence on r: the matrices are exponentials of matrices affine in r, so
they are not affine in r themselves. The certificate (``verify``) is stated
at a grid of yaw rates and reports how far the curve leaves its chords.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.linalg import expm

from aff.design.vessel.closed_loop import at_point, tracking_loop
from aff.design.vessel.rejection import injection
from aff.models.errors import DesignError
from aff.models.vessel.dynamics import vessel_dynamics
from aff.models.vessel.mismatch import PlantScale, plant_vessel


def check_sampled(design):
    """Refuse a design whose sampled loop is not derived here.

    Raises
    ------
    DesignError
        For a law without AFF (the nPID) or a filter with ``sampled_loop``
        False (the model filter (65)), naming it.
    """
    if not design.law_family.feedforward:
        raise DesignError(f"{design.name}: sampled error systems exist for the AFF laws, not "
                          f"{design.law!r}")
    rejection = design.rejection_filter
    if not rejection.sampled_loop:
        raise DesignError(f"{design.name}: the sampled loop covers the filters of a "
                          f"constant-load model (direct, CLF), not the {rejection.kind!r} filter "
                          f"{rejection.equation} (its Euler observer is driven by the "
                          "disturbance state itself)")


@dataclass(frozen=True)
class SampledSystem:
    """x_{k+1} = A x_k + B w_k for one yaw rate; the first six states are x~."""

    a: np.ndarray
    b: np.ndarray


class SampledLoop:
    """The sampled nominal and filtered loops of a design at a sample time h.

    Parameters
    ----------
    design : aff.design.design_file.Design
        A ``prop1`` or ``prop2`` design with the direct or CLF filter.
    sample_time : float
        Controller sample time h [s].
    thrust_lag : float, optional
        First-order thrust time constant T [s]; None for thrust as commanded.
    plant : aff.models.vessel.mismatch.PlantScale, optional
        The vessel the loop drives, if not the model (module docstring). Given,
        even equal to the model, the loop without the thrust lag carries the
        thrust deficit u_k of (a'), so that the loops of a box of plants have
        one state; None: the model's loop, without u.

    Raises
    ------
    DesignError
        For a law without AFF or a filter whose sampled loop is not derived
        (``RejectionFilter.sampled_loop``; see the module docstring).
    """

    def __init__(self, design, sample_time, thrust_lag=None, plant=None):
        check_sampled(design)
        self.design, self.h, self.lag = design, float(sample_time), thrust_lag
        self.carries_thrust = plant is not None and thrust_lag is None    # u_k of (a')
        plant = PlantScale() if plant is None else plant
        self.gain = design.rejection_filter.l_d              # L_d = mu I for (58) and (61)
        loop = tracking_loop(design, plant)
        tracking, heading_d = loop.tracking, loop.heading_d
        # at rest along the turn, the thrust deficit makes up what the model's rho misses
        rest = -at_point([loop.rho_mismatch], [tracking, heading_d],
                         [ca.DM.zeros(6), ca.DM(0)])[0]
        thrust_deficit = ca.SX.sym("v", 3)
        gamma_at_origin = ca.substitute(loop.gamma, tracking, ca.DM.zeros(6))
        if thrust_lag is None:
            state = tracking
            rate = loop.tracking_rates(gamma_at_origin + thrust_deficit, ca.DM.zeros(3))
            load_rate_input = ca.DM.zeros(6, 3)
            paired, rest_state = thrust_deficit, ca.DM.zeros(6)
        else:
            lag_state = ca.SX.sym("tau_hat", 3)
            state = ca.vertcat(tracking, lag_state)
            rate = ca.vertcat(loop.tracking_rates(gamma_at_origin + lag_state, ca.DM.zeros(3)),
                              (thrust_deficit - lag_state) / thrust_lag)
            load_rate_input = ca.vertcat(ca.DM.zeros(6, 3), ca.DM.eye(3))
            paired, rest_state = lag_state, ca.vertcat(ca.DM.zeros(6), rest)
        applied = gamma_at_origin + paired                   # with d = 0: f needs tau + d only
        acceleration = vessel_dynamics(plant_vessel(design.vessel, plant))(
            loop.eta, loop.nu, applied, ca.DM.zeros(3))[1]
        seen = injection(design.vessel.mass, acceleration, applied, loop.rho)   # d + f, d = 0
        point = ([state, thrust_deficit, heading_d], [rest_state, rest, ca.DM(0)])
        z2_gain = (ca.jacobian(loop.z2, tracking) if design.rejection_filter.couples_z2
                   else ca.DM.zeros(3, 6))
        self._jacobians = ca.Function(
            "sampled_plant", [loop.yaw_rate],
            at_point([ca.jacobian(rate, state), ca.jacobian(rate, thrust_deficit),
                      ca.jacobian(loop.gamma, tracking), z2_gain,
                      ca.jacobian(seen, tracking), ca.jacobian(seen, paired)], *point)
            + [load_rate_input], ["r"], ["A_p", "B_v", "K", "Z", "F_x", "F_u", "B_w"])
        self._rho_gain = ca.Function("rho_gain", [loop.yaw_rate],
                                     at_point([ca.jacobian(loop.rho, tracking)], *point))
        self.mass = np.asarray(design.vessel.mass)

    def plant_step(self, yaw_rate):
        """(Phi, G_v, G_d, K, Z, F_x, F_u) of eqs. (c) and (a') at a frozen yaw rate r [rad/s]."""
        a_p, b_v, k, z, f_x, f_u, b_w = (np.asarray(m) for m in self._jacobians(yaw_rate))
        n = a_p.shape[0]
        augmented = np.zeros((n + 6, n + 6))
        augmented[:n, :n], augmented[:n, n:n + 3], augmented[:n, n + 3:] = a_p, b_v, b_w
        augmented[n:n + 3, n + 3:] = np.eye(3)                 # v' = d' within the sample
        step = expm(augmented * self.h)
        return step[:n, :n], step[:n, n:n + 3], step[:n, n + 3:], k, z, f_x, f_u

    def nominal(self, yaw_rate):
        """The sampled counterpart of (53): x_p,k+1 = (Phi + G_v K S) x_p,k + G_v eps_k."""
        return self._nominal(self.plant_step(yaw_rate))

    def full(self, yaw_rate):
        """The loop with its filter: state (x~, eps[, tau^ or u]), input d'_k [N/s, N/s, N m/s]."""
        return self._full(self.plant_step(yaw_rate))

    def systems(self, yaw_rate):
        """(:meth:`nominal`, :meth:`full`) at one yaw rate, from one plant step."""
        step = self.plant_step(yaw_rate)
        return self._nominal(step), self._full(step)

    def _nominal(self, step):
        phi, g_v, _, k, *_ = step
        return SampledSystem(phi + g_v @ k @ self._tracking_selection(phi), g_v)

    def _full(self, step):
        """Eqs. (c) and (a'), with u_{k+1} = K x~_k + eps_k + h d'_k if the loop carries it,
        in the order (x_p, eps, u), then permuted to (x~, eps, tau^ or u)."""
        phi, g_v, g_d, k, z, f_x, f_u = step
        n, gain_h = phi.shape[0], self.gain * self.h
        selection = self._tracking_selection(phi)
        # the thrust the injection pairs with: tau^ of x_p, or u in columns of its own
        paired = np.eye(3, n, 6) if self.lag is not None else np.zeros((3, n))
        eps_row = [-gain_h @ ((z + f_x) @ selection + f_u @ paired), np.eye(3) - gain_h]
        rows = [[phi + g_v @ k @ selection, g_v], eps_row]
        inputs = [g_d, self.h * np.eye(3)]
        if self.carries_thrust:
            rows = [rows[0] + [np.zeros((n, 3))], eps_row + [-gain_h @ f_u],
                    [k @ selection, np.eye(3), np.zeros((3, 3))]]
            inputs.append(self.h * np.eye(3))
        order = self._order(n)
        return SampledSystem(np.block(rows)[np.ix_(order, order)], np.vstack(inputs)[order])

    def _order(self, n_plant):
        """(x~, eps, tau^ or u) from (x_p, eps, u): x_p = (x~[, tau^]) has n_plant states."""
        carried = 3 if self.carries_thrust else 0
        return (list(range(6)) + list(range(n_plant, n_plant + 3)) + list(range(6, n_plant))
                + list(range(n_plant + 3, n_plant + 3 + carried)))

    def measurement_noise(self, yaw_rate):
        """How white measurement noise enters the loop of :meth:`full`.

        The noise of sample k is n_k = (n_eta, n_nu, n_a) [m, m, rad; m/s,
        m/s, rad/s; m/s^2, m/s^2, rad/s^2]: on the measured eta and nu, and
        on the acceleration that the filter uses at the next sample.

        Returns
        -------
        n : ndarray
            N in X_{k+1} = A X_k + B d'_k + N n_k.
        c_thrust, d_thrust : ndarray
            The commanded thrust less the load-holding one,
            tau_c - (Gamma(0) - d) = c_thrust X_k + d_thrust n_k [N, N, N m].
        """
        _, g_v, _, k, z, *_ = self.plant_step(yaw_rate)
        rho_gain = np.asarray(self._rho_gain(yaw_rate))      # one output: the (3, 6) DM itself
        n_plant, gain_h = g_v.shape[0], self.gain * self.h
        rows = [[g_v @ k, np.zeros((n_plant, 3))],
                [-gain_h @ (z - rho_gain), -gain_h @ self.mass]]
        if self.carries_thrust:                       # the thrust commanded on the noisy x~
            rows.append([k, np.zeros((3, 3))])
        noise = np.block(rows)[self._order(n_plant)]
        c_thrust = np.hstack([k, np.eye(3), np.zeros((3, noise.shape[0] - 9))])
        d_thrust = np.hstack([k, np.zeros((3, 3))])
        return noise, c_thrust, d_thrust

    @staticmethod
    def _tracking_selection(phi):
        return np.eye(6, phi.shape[0])
