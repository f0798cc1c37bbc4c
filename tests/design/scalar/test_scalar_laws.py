"""The motivating example's laws substituted into eq. (1), symbolically."""

import casadi as ca
import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from aff.design.scalar.laws import (direct_feedforward, direct_feedforward_model_free, error_matrix,
                                    filtered_feedforward_rate, filtered_feedforward_rate_model_free,
                                    lyapunov_matrix, nominal_term, nominal_term_model_free,
                                    pid_integral_gain, pid_least_damping)
from aff.models.scalar.plant import scalar_plant

K = (2.0, 5.0)


def zero_everywhere(expression, symbols, trials=25, seed=0):
    """Evaluate ``expression`` at random values of ``symbols``; return the worst |value|."""
    function = ca.Function("residual", symbols, [expression])
    rng = np.random.default_rng(seed)
    return max(float(np.max(np.abs(np.asarray(function(*rng.uniform(-2.0, 2.0, len(symbols)))))))
               for _ in range(trials))


@pytest.fixture
def symbols():
    names = "x v x_d v_d a_d d Delta mu".split()
    return {name: ca.SX.sym(name) for name in names}


def acceleration(s, u):
    return scalar_plant(ca.vertcat(s["x"], s["v"]), u, s["d"])[1]


@pytest.mark.parametrize("q", [0.5, 1.0, 3.0])
def test_lyapunov_matrix_solves_eq3(q):
    a, p = error_matrix(K), lyapunov_matrix(K, q)
    assert_allclose(p @ a + a.T @ p, -q * np.eye(2), atol=1e-12)
    assert np.all(np.linalg.eigvalsh(p) > 0.0)


def test_nominal_law_gives_error_dynamics_eq5(symbols):
    s = symbols
    e = (s["x"] - s["x_d"], s["v"] - s["v_d"])
    u = nominal_term(K, e, s["v"], s["a_d"]) - s["Delta"]
    e_dot = ca.vertcat(s["v"] - s["v_d"], acceleration(s, u) - s["a_d"])
    expected = ca.DM(error_matrix(K)) @ ca.vertcat(*e) + ca.vertcat(0, s["d"] - s["Delta"])
    assert zero_everywhere(e_dot - expected, list(s.values())) < 1e-12


def test_model_free_law_puts_the_damping_into_the_disturbance_eq10a(symbols):
    s = symbols
    e = (s["x"] - s["x_d"], s["v"] - s["v_d"])
    u = nominal_term_model_free(K, e, s["a_d"]) - s["Delta"]
    e_dot = ca.vertcat(s["v"] - s["v_d"], acceleration(s, u) - s["a_d"])
    extended = s["d"] - s["v"] ** 3
    expected = ca.DM(error_matrix(K)) @ ca.vertcat(*e) + ca.vertcat(0, extended - s["Delta"])
    assert zero_everywhere(e_dot - expected, list(s.values())) < 1e-12


def test_direct_feedforward_reproduces_the_delayed_disturbance_eq7_eq10c(symbols):
    """With a = x''(t - delta), (7) gives d(t - delta) and (10b) gives (10c)."""
    s = symbols  # here x, v, d, Delta stand for the values at t - delta
    u_delayed = s["Delta"]
    a = acceleration(s, u_delayed)
    assert zero_everywhere(direct_feedforward(a, s["v"], u_delayed) - s["d"],
                           list(s.values())) < 1e-12
    assert zero_everywhere(direct_feedforward_model_free(a, u_delayed) - (s["d"] - s["v"] ** 3),
                           list(s.values())) < 1e-12


def test_filter_gives_the_closed_loop_eq14_eq15(symbols):
    """eps' = -2 b^T P e - mu eps + d'; the misprinted sign of (13) would fail this."""
    s = symbols
    p = lyapunov_matrix(K)
    e = (s["x"] - s["x_d"], s["v"] - s["v_d"])
    gamma = nominal_term(K, e, s["v"], s["a_d"])
    a = acceleration(s, gamma - s["Delta"])
    delta_dot = filtered_feedforward_rate(p, s["mu"], e, gamma, a, s["v"])
    eps = s["d"] - s["Delta"]
    two_bpe = 2.0 * (p[1, 0] * e[0] + p[1, 1] * e[1])
    # eps' = d' - Delta', so the d' terms cancel and -Delta' must equal -2 b^T P e - mu eps
    assert zero_everywhere(-delta_dot - (-two_bpe - s["mu"] * eps), list(s.values())) < 1e-12
    misprint = two_bpe - s["mu"] * eps
    assert zero_everywhere(delta_dot - misprint, list(s.values())) > 1e-3


def test_model_free_filter_tracks_the_extended_disturbance_eq17(symbols):
    s = symbols
    p = lyapunov_matrix(K)
    e = (s["x"] - s["x_d"], s["v"] - s["v_d"])
    gamma = nominal_term_model_free(K, e, s["a_d"])
    a = acceleration(s, gamma - s["Delta"])
    delta_dot = filtered_feedforward_rate_model_free(p, s["mu"], e, gamma, a)
    eps = s["d"] - s["v"] ** 3 - s["Delta"]
    two_bpe = 2.0 * (p[1, 0] * e[0] + p[1, 1] * e[1])
    assert zero_everywhere(delta_dot - (two_bpe + s["mu"] * eps), list(s.values())) < 1e-12


def test_pid_gain_for_a_damping_ratio_matches_python_control():
    for zeta in (0.1, 0.2, 0.5):
        ki = pid_integral_gain(K, zeta)
        loop = control.tf([1.0], [1.0, K[1], K[0], ki])
        _, damping, _ = control.damp(loop, doprint=False)
        assert np.isclose(np.min(damping), zeta, atol=1e-6)


def test_low_pid_gain_is_where_the_poles_turn_complex():
    ki = pid_integral_gain(K, 1.0)

    def discriminant(c):  # of s^3 + b s^2 + c' s + d: > 0 three real roots, < 0 a complex pair
        b, c1, d = K[1], K[0], c
        return 18 * b * c1 * d - 4 * b ** 3 * d + b ** 2 * c1 ** 2 - 4 * c1 ** 3 - 27 * d ** 2

    assert discriminant(ki * (1 - 1e-6)) > 0.0 > discriminant(ki * (1 + 1e-6))
    assert pid_least_damping(K, 0.99 * ki) == 1.0


def test_pid_gain_rejects_a_damping_ratio_outside_0_1():
    with pytest.raises(ValueError, match="zeta"):
        pid_integral_gain(K, 1.5)
