"""Error dynamics (33)-(35), Propositions 1-2 and the rejection filters, symbolically."""

import casadi as ca
import numpy as np
import pytest
from numpy.testing import assert_allclose

from aff.design.design_file import design_from_dict, load_design
from aff.design.vessel.closed_loop import fallback_matrix, nominal_matrices
from aff.design.vessel.error_dynamics import error_dynamics
from aff.design.vessel.laws import (backstepping_state, iss_constants, prop1_law, prop2_gains,
                                    prop2_law)
from aff.design.vessel.rejection import (REJECTION_FILTERS, ClfFilter, DirectFilter, ModelFilter,
                                         fallback_gain, injection, open_loop_rate)
from aff.models.kinematics import rotation_yaw, yaw_skew
from aff.models.vessel.dynamics import hydrodynamic_terms, vessel_dynamics
from aff.models.vessel.presets import ads

VESSEL = ads()
MASS = VESSEL.mass
SYSTEM = error_dynamics(VESSEL)
RHO = hydrodynamic_terms(VESSEL)


def random_point(rng):
    """A state with r != 0, a moving reference, a control and a load."""
    return {name: rng.uniform(-1.0, 1.0, 3) * scale for name, scale in
            (("eta", 5.0), ("nu", 0.3), ("tau", 50.0), ("d", 30.0), ("eta_d", 5.0),
             ("eta_d_dot", 0.2), ("eta_d_ddot", 0.05))}


def test_derived_error_dynamics_equal_eq35():
    rng = np.random.default_rng(21)
    for _ in range(25):
        p = random_point(rng)
        position_error, velocity_error = (np.asarray(v).ravel() for v in SYSTEM["errors"](
            p["eta"], p["nu"], p["eta_d"], p["eta_d_dot"]))
        rates = SYSTEM["rates"](p["eta"], p["nu"], p["tau"], p["d"], p["eta_d"], p["eta_d_dot"],
                                p["eta_d_ddot"])
        r, rotation = p["nu"][2], np.asarray(rotation_yaw(p["eta"][2]))
        skew = np.asarray(yaw_skew(r))
        v_d = rotation.T @ p["eta_d_dot"]
        a_d = -skew @ v_d + rotation.T @ p["eta_d_ddot"]                        # (34b)
        rho = np.asarray(RHO(p["eta"], p["nu"])).ravel()
        assert abs(r) > 0.0
        assert_allclose(np.asarray(rates[0]).ravel(), -skew @ position_error + velocity_error,
                        atol=1e-12)                                              # (35a)
        assert_allclose(np.asarray(rates[1]).ravel(), p["tau"] + rho + p["d"] - MASS @ a_d,
                        rtol=1e-10, atol=1e-9)                                   # (35b)


def closed_loop_residuals(law, k1, k2, extra_z1_term):
    """Substitute tau = Gamma - Delta into the derived dynamics; return (40)/(51) residuals."""
    eta, nu, d, delta = (ca.SX.sym(n, 3) for n in ("eta", "nu", "d", "Delta"))
    eta_d, eta_d_dot, eta_d_ddot = (ca.SX.sym(n, 3) for n in ("eta_d", "eta_d_dot", "eta_d_ddot"))
    position_error, velocity_error = SYSTEM["errors"](eta, nu, eta_d, eta_d_dot)
    a_d = SYSTEM["reference_acceleration"](eta, nu, eta_d_dot, eta_d_ddot)
    gamma = law(MASS, k1, k2, position_error, velocity_error, nu[2], RHO(eta, nu), a_d)
    position_rate, momentum_rate = SYSTEM["rates"](eta, nu, gamma - delta, d, eta_d, eta_d_dot,
                                                   eta_d_ddot)
    z1, z2 = backstepping_state(k1, position_error, velocity_error)
    z1_dot = position_rate
    mass_z2_dot = momentum_rate + ca.DM(MASS) @ ca.DM(k1) @ position_rate
    eps = d - delta
    skew = yaw_skew(nu[2])
    residual_a = z1_dot - (-skew @ z1 - ca.DM(k1) @ z1 + z2)
    residual_b = mass_z2_dot - (-extra_z1_term * z1 - ca.DM(k2) @ z2 + eps)
    symbols = [eta, nu, d, delta, eta_d, eta_d_dot, eta_d_ddot]
    return ca.Function("residuals", symbols, [residual_a, residual_b])


def worst(function, rng, trials=25):
    values = []
    for _ in range(trials):
        p = random_point(rng)
        args = [p["eta"], p["nu"], p["d"], rng.normal(size=3) * 20.0, p["eta_d"],
                p["eta_d_dot"], p["eta_d_ddot"]]
        values.extend(float(np.max(np.abs(np.asarray(out)))) for out in function(*args))
    return max(values)


K1 = np.diag([0.3, 0.3, 0.25])
K2 = np.diag([500.0, 800.0, 2000.0])


def test_prop1_gives_eq40():
    rng = np.random.default_rng(22)
    assert worst(closed_loop_residuals(prop1_law, K1, K2, 1.0), rng) < 1e-8


def test_prop2_gives_the_cascade_eq51():
    rng = np.random.default_rng(23)
    k1, k2 = prop2_gains(np.diag([0.2, 0.2, 0.2]), np.diag([500.0, 800.0, 2000.0]), 0.1)
    assert worst(closed_loop_residuals(prop2_law, k1, k2, 0.0), rng) < 1e-8
    # and the check can fail: Prop. 1's law does not give the cascade
    assert worst(closed_loop_residuals(prop1_law, k1, k2, 0.0), rng) > 1e-3


def test_prop2_gains():
    k1, k2 = prop2_gains(np.diag([0.2, 0.3, 0.4]), np.diag([5.0, 6.0, 7.0]), 0.5)
    assert_allclose(np.diag(k1), [0.7, 0.8, 0.9])
    assert_allclose(np.diag(k2), [5.5, 6.5, 7.5])


def test_filters_give_the_error_dynamics_eq59_eq63():
    """With a = nu' of the plant under tau = Gamma - Delta: eps = d - Delta (57), and
    Delta' = mu eps (58) or mu (eps + z_2) (61)."""
    rng = np.random.default_rng(24)
    dynamics = vessel_dynamics(VESSEL)
    k1, k2 = prop2_gains(np.diag([0.2, 0.2, 0.2]), np.diag([500.0, 800.0, 2000.0]), 0.1)
    for _ in range(10):
        p = random_point(rng)
        delta, mu = rng.normal(size=3) * 20.0, 0.7
        position_error, velocity_error = SYSTEM["errors"](p["eta"], p["nu"], p["eta_d"],
                                                          p["eta_d_dot"])
        a_d = SYSTEM["reference_acceleration"](p["eta"], p["nu"], p["eta_d_dot"], p["eta_d_ddot"])
        rho = RHO(p["eta"], p["nu"])
        gamma = prop2_law(MASS, k1, k2, position_error, velocity_error, p["nu"][2], rho, a_d)
        _, acceleration = dynamics(p["eta"], p["nu"], gamma - delta, p["d"])
        eps = p["d"] - delta
        assert_allclose(np.asarray(injection(MASS, acceleration, gamma, rho)).ravel(), eps,
                        atol=1e-9)
        measured = np.asarray(injection(MASS, acceleration, gamma, rho)).ravel()
        _, z2 = backstepping_state(k1, position_error, velocity_error)
        z2 = np.asarray(z2).ravel()
        assert_allclose(DirectFilter(mu).rate(delta, measured, z2), mu * eps, atol=1e-9)
        assert_allclose(ClfFilter(mu).rate(delta, measured, z2), mu * (eps + z2), atol=1e-9)


def test_direct_and_clf_filters_are_the_model_filter_of_a_constant_load_eq67():
    """(65) with A_d = 0, C_d = I, L_d = mu I: xi' = A_d xi + L_d eps is (58), in numbers
    and in CasADi expressions alike."""
    xi, eps, z2 = np.array([1.0, -2.0, 3.0]), np.array([0.5, 0.1, -0.4]), np.array([2.0, 0, 1])
    for kind, drive in (("direct", eps), ("clf", eps + z2)):
        rejection = REJECTION_FILTERS[kind](0.7)
        general = rejection.a_d @ xi + rejection.l_d @ drive
        assert_allclose(general, 0.7 * drive)
        assert_allclose(rejection.rate(xi, eps, z2), general)
        assert_allclose(rejection.delta(xi), xi)
        symbols = [ca.SX.sym(name, 3) for name in ("xi", "eps", "z2")]
        step = ca.Function("step", symbols, [rejection.step(*symbols, 0.02)])
        assert_allclose(np.asarray(step(xi, eps, z2)).ravel(), rejection.step(xi, eps, z2, 0.02))
        assert_allclose(rejection.step(xi, eps, z2, 0.02), xi + 0.02 * 0.7 * drive)


def _fallback_designs():
    """ads-aff (Prop. 2) and a Prop. 1 design on the same vessel."""
    aff = load_design("ads-aff")
    prop1 = dict(aff.document, law={"kind": "prop1", "K1": [0.4, 0.5, 0.3],
                                    "K2": [900.0, 1500.0, 3000.0]})
    return aff, design_from_dict(prop1, "prop1")


@pytest.mark.parametrize("law", ["prop2", "prop1"])
def test_the_integral_fallback_keeps_the_clf_of_the_nominal_law(law):
    """With eps' = -Delta' = -K_I z_2, W = z^T P z + eps^T K_I^-1 eps / 2 has W' = -z^T Q z
    exactly (no eps terms), on the loop (53) the CasADi Jacobians derive, at r != 0; and the
    loop is Hurwitz."""
    design = dict(zip(("prop2", "prop1"), _fallback_designs()))[law]
    mass, k1, k2 = design.vessel.mass, design.k1, design.k2
    gain = fallback_gain(mass, k2)
    identity, zero = np.eye(3), np.zeros((3, 3))
    transform = np.block([[identity, zero], [k1, identity]])            # z = T x~, eq. (44)
    for r in (0.03, -0.05):
        a, b = nominal_matrices(design, r)
        a_z, b_z = transform @ a @ np.linalg.inv(transform), transform @ b
        loop = np.block([[a_z, b_z], [np.hstack([zero, -gain]), zero]])
        lyapunov = 0.5 * np.block([[identity, zero, zero], [zero, mass, zero],
                                   [zero, zero, np.linalg.inv(gain)]])
        cross = -0.5 * identity if law == "prop2" else zero             # z_1^T z_2 of (51a)
        q = np.block([[k1, cross, zero], [cross, k2, zero], [zero, zero, zero]])
        assert_allclose(loop.T @ lyapunov + lyapunov @ loop, -q, atol=1e-9 * np.max(k2))
        assert np.max(np.linalg.eigvals(loop).real) < 0.0


def test_the_fallback_gain_makes_the_cascade_critically_damped():
    """Prop. 2 at r = 0: the loop's poles are those of -K_1 and, twice, those of -M^-1 K_2 / 2
    (M s^2 + K_2 s + K_I factors as (s M + K_2/2) M^-1 (s M + K_2/2))."""
    design, _ = _fallback_designs()
    mass, k1, k2 = design.vessel.mass, design.k1, design.k2
    gain = fallback_gain(mass, k2)
    half = np.linalg.eigvals(-0.5 * np.linalg.solve(mass, k2))
    expected = np.sort(np.concatenate([np.linalg.eigvals(-k1), half, half]).real)
    poles = np.linalg.eigvals(fallback_matrix(design, 0.0))
    assert_allclose(np.sort(poles.real), expected, rtol=1e-5)
    assert np.max(np.abs(poles.imag)) < 1e-5 * np.max(np.abs(poles))  # double, not complex
    assert_allclose(gain, gain.T) and np.all(np.linalg.eigvalsh(gain) > 0.0)


@pytest.mark.parametrize("kind", sorted(REJECTION_FILTERS))
def test_the_fallback_step_moves_delta_by_h_k_i_z2_and_keeps_the_rest(kind):
    rejection = REJECTION_FILTERS[kind](0.7)
    rng = np.random.default_rng(7)
    state, z2 = rng.normal(size=rejection.order), rng.normal(size=3)
    gain = fallback_gain(MASS, np.diag([850.0, 1400.0, 3600.0]))
    moved = rejection.fallback_step(state, z2, gain, 0.02)
    assert_allclose(rejection.delta(moved) - rejection.delta(state), 0.02 * gain @ z2,
                    rtol=1e-12)
    null = np.eye(rejection.order) - np.linalg.pinv(rejection.c_d) @ rejection.c_d
    assert_allclose(null @ moved, null @ state, atol=1e-12)            # a model filter's d'
    symbols = [ca.SX.sym("s", rejection.order), ca.SX.sym("z2", 3)]
    step = ca.Function("fallback", symbols, [rejection.fallback_step(*symbols, gain, 0.02)])
    assert_allclose(np.asarray(step(state, z2)).ravel(), moved, rtol=1e-12)


def test_ramp_model_observer_tracks_a_ramp_without_lag():
    """On d = d0 + s t the observer error xi~ obeys (66b) and dies out: Delta -> d exactly."""
    model = ModelFilter(2.0)
    poles = np.linalg.eigvals(model.a_d - model.l_d @ model.c_d)
    assert_allclose(np.sort_complex(poles)[:2], [-np.sqrt(2) - 1j * np.sqrt(2)] * 2, atol=1e-6)
    dt, slope = 1e-3, np.array([1.0, -0.5, 0.2])
    xi_hat = np.zeros(6)
    for k in range(10000):
        d = 2.0 + slope * k * dt
        eps = d - model.c_d @ xi_hat
        xi_hat = model.step(xi_hat, eps, None, dt)
    assert_allclose(model.c_d @ xi_hat, 2.0 + slope * 10000 * dt, atol=1e-3)


def test_iss_constants_by_hand():
    """For M = I the constants reduce to closed forms."""
    k1, k2 = 2.0 * np.eye(3), 3.0 * np.eye(3)
    constants = iss_constants(np.eye(3), k1, k2, "prop1")
    assert constants.c1 == constants.c2 == 0.5 and constants.c3 == 1.0
    # T'T = [[5 I, 2 I], [2 I, I]]: eigenvalues 3 -+ sqrt(8)
    assert np.isclose(constants.sigma1 ** 2, 3.0 - np.sqrt(8.0))
    assert np.isclose(constants.k, np.sqrt((3.0 + np.sqrt(8.0)) / (3.0 - np.sqrt(8.0))))
    assert np.isclose(constants.lam, 2.0)
    assert np.isclose(constants.gamma, 1.0 / constants.sigma1)


def test_iss_constants_of_prop2_use_c1_c2():
    c1, c2 = np.diag([0.2, 0.2, 0.2]), np.diag([500.0, 800.0, 2000.0])
    k1, k2 = prop2_gains(c1, c2, 0.1)
    constants = iss_constants(MASS, k1, k2, "prop2", c1, c2)
    assert np.isclose(constants.c3, 0.1)
    assert np.isclose(constants.c2, 0.5 * np.linalg.eigvalsh(MASS)[-1])
    with pytest.raises(ValueError, match="law"):
        iss_constants(MASS, k1, k2, "prop3")


def test_open_loop_estimator_is_58_without_a_controller_eq68():
    """With rho = 0 and M a = tau_o + d: Delta' = mu (d - Delta)."""
    rng = np.random.default_rng(25)
    for _ in range(10):
        thrust, load, delta = (rng.normal(size=3) * 30.0 for _ in range(3))
        acceleration = np.linalg.solve(MASS, thrust + load)
        rate = np.asarray(open_loop_rate(1.0, MASS, acceleration, thrust, delta)).ravel()
        assert_allclose(rate, load - delta, atol=1e-9)
