"""The 3-DOF surface vessel of eq. (18), as CasADi functions.

    eta' = R(psi) nu                              (18a)
    M nu' = tau + rho(eta, nu) + d(t)             (18b)

with eta = (x, y, psi) in NED [m, m, rad], nu = (u, v, r) in the body frame
[m/s, m/s, rad/s], M = M_RB + M_A, and

    rho(eta, nu) = -(C_RB(nu) + C_A(nu)) nu - D nu - D_n(nu) nu,

the Coriolis-centripetal terms of the rigid body and of the added mass, linear
damping D and quadratic (cross-flow drag) damping D_n(nu) = diag(d_u |u|,
d_v |v|, d_r |r|). Near zero speed rho is small; it matters when the vessel
turns or drifts.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from aff.models.kinematics import rotation_yaw


def coriolis_matrix(mass, nu):
    """C(nu) of a 3-DOF mass matrix, skew-symmetric, linear in the matrix.

    For M = [[m11, 0, 0], [0, m22, m23], [0, m23, m33]] (port-starboard
    symmetric hull) the standard parametrisation is

        C(nu) = [[0, 0, -m22 v - m23 r], [0, 0, m11 u], [m22 v + m23 r, -m11 u, 0]],

    which gives C_RB for M_RB and C_A for M_A (Fossen 2021, eqs. 6.43, 6.54).

    Parameters
    ----------
    mass : (3, 3) array_like or casadi matrix
        A mass matrix [kg, kg m, kg m^2].
    nu : (3,) casadi or array_like
        Body velocity (u, v, r).
    """
    u, v, r = nu[0], nu[1], nu[2]
    a = mass[1, 1] * v + mass[1, 2] * r
    b = mass[0, 0] * u
    return ca.vertcat(ca.horzcat(0, 0, -a), ca.horzcat(0, 0, b), ca.horzcat(a, -b, 0))


@dataclass(frozen=True)
class Thruster:
    """One thruster: position, rated thrust, and whether it can turn."""

    name: str
    position: tuple         # (x, y) in the body frame relative to CO [m]
    max_thrust: float       # F_max [N]
    azimuth: bool = True    # True: the thrust direction can turn (azimuth thruster)
    angle: float = 0.0      # fixed direction for a non-azimuth thruster [rad] (pi/2: tunnel)


@dataclass(frozen=True)
class Vessel:
    """Rigid-body and hydrodynamic data of a 3-DOF vessel model.

    Matrices are (3, 3) ndarrays in SI units (kg, kg m, kg m^2; N s/m ...).
    """

    name: str
    rigid_body_mass: np.ndarray   # M_RB
    added_mass: np.ndarray        # M_A
    linear_damping: np.ndarray    # D
    quadratic_damping: tuple      # (d_u [N s^2/m^2], d_v [N s^2/m^2], d_r [N m s^2])
    thrusters: tuple              # of Thruster
    length: float                 # L_pp [m]
    source: str                   # where every number comes from

    @property
    def mass(self):
        """M = M_RB + M_A of eq. (18b)."""
        return self.rigid_body_mass + self.added_mass


def hydrodynamic_terms(vessel):
    """rho(eta, nu) of eq. (18b) as a CasADi function ``(eta, nu) -> rho`` [N, N, N m]."""
    eta, nu = ca.SX.sym("eta", 3), ca.SX.sym("nu", 3)
    coriolis = (coriolis_matrix(ca.DM(vessel.rigid_body_mass), nu)
                + coriolis_matrix(ca.DM(vessel.added_mass), nu))
    d_u, d_v, d_r = vessel.quadratic_damping
    quadratic = ca.vertcat(d_u * ca.fabs(nu[0]) * nu[0], d_v * ca.fabs(nu[1]) * nu[1],
                           d_r * ca.fabs(nu[2]) * nu[2])
    rho = -coriolis @ nu - ca.DM(vessel.linear_damping) @ nu - quadratic
    return ca.Function("rho", [eta, nu], [rho], ["eta", "nu"], ["rho"])


def vessel_dynamics(vessel):
    """Eq. (18) as a CasADi function ``(eta, nu, tau, d) -> (eta_dot, nu_dot)``.

    Parameters
    ----------
    vessel : Vessel

    Returns
    -------
    casadi.Function
        tau and d are body-frame forces and moment [N, N, N m].
    """
    eta, nu = ca.SX.sym("eta", 3), ca.SX.sym("nu", 3)
    tau, d = ca.SX.sym("tau", 3), ca.SX.sym("d", 3)
    rho = hydrodynamic_terms(vessel)(eta, nu)
    nu_dot = ca.solve(ca.DM(vessel.mass), tau + rho + d)
    return ca.Function("vessel_dynamics", [eta, nu, tau, d], [rotation_yaw(eta[2]) @ nu, nu_dot],
                       ["eta", "nu", "tau", "d"], ["eta_dot", "nu_dot"])


def vessel_interval(vessel, substeps, held_loads=False):
    """Eq. (18) over one interval h by ``substeps`` RK4 steps, as a CasADi function.

    (eta, nu, tau_stages (3 x 2m+1), d, h) -> (eta, nu) after h, with tau
    given at the RK4 stage times, every h / (2m). The load d is given the same
    way, (3 x 2m+1), or with ``held_loads`` as one value per RK4 step (3 x m),
    held over the step (what a contact engine returns).
    """
    dynamics = vessel_dynamics(vessel)
    eta, nu, h = ca.SX.sym("eta", 3), ca.SX.sym("nu", 3), ca.SX.sym("h")
    taus = ca.SX.sym("tau_stages", 3, 2 * substeps + 1)
    loads = (ca.SX.sym("d_steps", 3, substeps) if held_loads
             else ca.SX.sym("d_stages", 3, 2 * substeps + 1))
    state, step = ca.vertcat(eta, nu), h / substeps

    def rate(x, stage, j):
        load = loads[:, j] if held_loads else loads[:, stage]
        eta_dot, nu_dot = dynamics(x[:3], x[3:], taus[:, stage], load)
        return ca.vertcat(eta_dot, nu_dot)

    for j in range(substeps):
        k1 = rate(state, 2 * j, j)
        k2 = rate(state + step / 2 * k1, 2 * j + 1, j)
        k3 = rate(state + step / 2 * k2, 2 * j + 1, j)
        k4 = rate(state + step * k3, 2 * j + 2, j)
        state = state + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("vessel_interval", [eta, nu, taus, loads, h], [state[:3], state[3:]])
