"""The 3-DOF vessel model of eq. (18) and its presets."""

import math

import casadi as ca
import numpy as np
import pytest
from numpy.testing import assert_allclose

from aff.models.vessel.dynamics import coriolis_matrix, hydrodynamic_terms, vessel_dynamics
from aff.models.vessel.presets import PRESETS, SUPPLY_D_BIS, SUPPLY_M_BIS, ads

rng = np.random.default_rng(11)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_mass_matrices_are_symmetric_positive_definite(name):
    vessel = PRESETS[name]()
    for matrix in (vessel.mass, vessel.rigid_body_mass, vessel.added_mass):
        assert_allclose(matrix, matrix.T)
        assert np.linalg.eigvalsh(matrix)[0] > 0.0
    symmetric_damping = 0.5 * (vessel.linear_damping + vessel.linear_damping.T)
    assert np.linalg.eigvalsh(symmetric_damping)[0] > 0.0


def test_ads_is_the_supply_bis_model_at_the_ads_size():
    vessel = ads()
    mass = 2.535 * 1000.0
    assert np.isclose(vessel.rigid_body_mass[0, 0], mass)
    unscale = np.diag([1.0, 1.0, 1.0 / 6.13])
    assert_allclose(unscale @ vessel.mass @ unscale / mass, SUPPLY_M_BIS, rtol=1e-12)
    assert 1e3 < vessel.mass[0, 0] < 1e4 and 1e3 < vessel.mass[2, 2] < 1e5
    assert sum(t.max_thrust for t in vessel.thrusters) == 270.0  # Table 2
    assert vessel.thrusters[1].position == (2.644, 0.0)          # Table 3, mm -> m


def test_ads_damping_and_rigid_body_follow_the_sources():
    vessel = ads()
    mass, length = 2535.0, 6.13
    unscale = np.diag([1.0, 1.0, 1.0 / length])
    assert_allclose(unscale @ vessel.linear_damping @ unscale / (mass * math.sqrt(9.81 / length)),
                    SUPPLY_D_BIS, rtol=1e-12)
    x_g = 3.18 - length / 2.0                                    # Table 2: CG from the AP
    assert np.isclose(vessel.rigid_body_mass[1, 2], mass * x_g)


def test_coriolis_matches_the_explicit_3dof_form():
    """C(nu) nu = (-(m22 v + m23 r) r, m11 u r, (m22 - m11) u v + m23 u r): Munk moment included."""
    vessel = ads()
    for matrix in (vessel.rigid_body_mass, vessel.added_mass):
        m11, m22, m23 = matrix[0, 0], matrix[1, 1], matrix[1, 2]
        for _ in range(10):
            u, v, r = rng.normal(size=3)
            c = np.asarray(coriolis_matrix(ca.DM(matrix), ca.DM([u, v, r])))
            force = c @ [u, v, r]
            expected = [-(m22 * v + m23 * r) * r, m11 * u * r, (m22 - m11) * u * v + m23 * u * r]
            assert_allclose(force, expected, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_coriolis_does_no_work(name):
    """nu^T C(nu) nu = 0 for C_RB and C_A: the kinetic energy is conserved."""
    vessel = PRESETS[name]()
    for _ in range(20):
        nu = rng.normal(size=3)
        for matrix in (vessel.rigid_body_mass, vessel.added_mass):
            c = np.asarray(coriolis_matrix(ca.DM(matrix), ca.DM(nu)))
            assert_allclose(c, -c.T)
            assert abs(nu @ c @ nu) < 1e-9 * np.abs(matrix).max()


def test_hydrodynamic_terms_dissipate():
    """nu^T rho(eta, nu) = -nu^T (D + D_n) nu < 0: damping takes energy out."""
    vessel = ads()
    rho = hydrodynamic_terms(vessel)
    for _ in range(20):
        eta, nu = rng.normal(size=3), rng.normal(size=3)
        power = float(nu @ np.asarray(rho(eta, nu)).ravel())
        d_u, d_v, d_r = vessel.quadratic_damping
        quadratic = d_u * abs(nu[0]) * nu[0] ** 2 + d_v * abs(nu[1]) * nu[1] ** 2 \
            + d_r * abs(nu[2]) * nu[2] ** 2
        assert np.isclose(power, -(nu @ vessel.linear_damping @ nu) - quadratic)
        assert power < 0.0


def test_dynamics_at_rest_are_newtons_law():
    vessel = ads()
    dynamics = vessel_dynamics(vessel)
    tau, d = np.array([10.0, -5.0, 3.0]), np.array([1.0, 2.0, -1.0])
    eta_dot, nu_dot = dynamics([1.0, 2.0, 0.4], np.zeros(3), tau, d)
    assert_allclose(np.asarray(eta_dot).ravel(), 0.0)
    assert_allclose(np.asarray(nu_dot).ravel(), np.linalg.solve(vessel.mass, tau + d))


def test_kinematics_rotate_body_velocity_into_ned():
    dynamics = vessel_dynamics(ads())
    eta_dot, _ = dynamics([0.0, 0.0, math.pi / 2], [1.0, 0.0, 0.0], np.zeros(3), np.zeros(3))
    assert_allclose(np.asarray(eta_dot).ravel(), [0.0, 1.0, 0.0], atol=1e-15)  # surge heads east
