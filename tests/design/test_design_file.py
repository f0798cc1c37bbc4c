"""Design files, the shipped designs, and the closed-loop matrices they imply."""

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from numpy.testing import assert_allclose

from aff.design.design_file import load_design
from aff.design.shipped import design_names
from aff.design.vessel.closed_loop import closed_loop_matrix, closed_loop_poles, nominal_matrices
from aff.design.vessel.laws import backstepping_state, prop1_law, prop2_law
from aff.design.vessel.npid import npid_law, observer_rates
from aff.design.vessel.rejection import injection
from aff.models.errors import ConfigError
from aff.models.vessel.dynamics import hydrodynamic_terms, vessel_dynamics

AFF = """
[vessel]
preset = "ads"
[law]
kind = "prop2"
C1 = [0.2, 0.2, 0.2]
C2 = [500.0, 800.0, 2000.0]
kappa1 = 0.1
[rejection]
kind = "direct"
mu = 1.0
[envelope]
r_max = 0.05
"""


def write(tmp_path, text):
    path = tmp_path / "design.toml"
    path.write_text(text)
    return path


def test_shipped_designs_load():
    assert {"ads-aff", "ads-npid"} <= set(design_names())
    aff, npid = load_design("ads-aff"), load_design("ads-npid")
    assert aff.law == "prop2" and aff.rejection == "direct" and aff.mu == 2.0
    assert_allclose(aff.k1, 0.4 * np.eye(3))                     # C1 + kappa1 I
    assert_allclose(aff.k2, np.diag([852.5, 1402.5, 3602.5]))    # C2 + I / (4 kappa1)
    assert npid.law == "npid" and npid.npid.kp[0, 0] > 0.0


def test_the_digest_names_the_design(tmp_path):
    first = load_design(write(tmp_path, AFF))
    assert first.digest == load_design(write(tmp_path, AFF + "\n# a comment\n")).digest
    assert first.digest != load_design(write(tmp_path, AFF.replace("mu = 1.0", "mu = 1.5"))).digest


@pytest.mark.parametrize("change, fragment", [
    (("kind = \"prop2\"", "kind = \"prop3\""), "unknown law 'prop3'; allowed: prop1, prop2, npid"),
    (("C1 = [0.2, 0.2, 0.2]", "C1 = [[0.2, 0.1, 0], [0, 0.2, 0], [0, 0, 0.2]]"),
     "C1: expected a symmetric matrix"),
    (("C2 = [500.0, 800.0, 2000.0]", "C2 = [500.0, -800.0, 2000.0]"),
     "C2: expected a positive definite matrix"),
    (("mu = 1.0", "mu = 0.0"), "mu: expected a value > 0"),
    (("mu = 1.0", "mu = -2.0"), "mu: expected a value > 0"),
    (("kappa1 = 0.1", "kappa1 = 0.1\nK1 = [1, 1, 1]"), "unknown key 'K1'; allowed: kind, C1"),
    (("r_max = 0.05", "r_max = 0.05\nv_max = 1.0"), "unknown key 'v_max'; allowed: r_max"),
    (("kind = \"direct\"", "kind = \"kalman\""), "unknown filter 'kalman'"),
    (("preset = \"ads\"", "preset = \"titanic\""), "unknown preset 'titanic'"),
    (("preset = \"ads\"", "preset = [\"ads\"]"), "unknown preset ['ads']"),
    (("C2 = [500.0, 800.0, 2000.0]", "C2 = [500.0, 800.0]"), "C2 has 2 entries; expected 3"),
    (("mu = 1.0", "mu = nan"), "mu: expected a finite number"),
    (("r_max = 0.05", "r_max = 0.05\n[sensors]\nsuite = \"nowhere\""),
     "[sensors] suite: suite 'nowhere': no such file"),
    (("r_max = 0.05", "r_max = 0.05\n[sensors]\nlayout = \"ads\""), "unknown key 'layout'"),
    (("r_max = 0.05", "r_max = 0.05\n[limits]\nthrust = [1, 1, 1]"),
     "give error_range and thrust together"),
    (("preset = \"ads\"", "M = [3000.0, 5000.0, 12000.0]\nD = [1e308, 300.0, 2000.0]"),
     "[vessel]: D: an entry of 1e+308 N s/m, N s, N m s; expected at most 1e+14"),
    (("C2 = [500.0, 800.0, 2000.0]", "C2 = [5e14, 800.0, 2000.0]"),
     "C2: an entry of 5e+14 N s/m, N m s/rad; expected at most 1e+14"),
    (("C1 = [0.2, 0.2, 0.2]", "C1 = [0.2, 1e6, 0.2]"), "C1: an entry of 1e+06 1/s"),
    (("r_max = 0.05", "r_max = 1e300"), "r_max: expected at most 10 rad/s"),
    (("r_max = 0.05", "r_max = 0.05\n[actuators]\ntime_constant = 1e9"),
     "time_constant: expected at most 100 s"),
    (("r_max = 0.05", "r_max = 0.05\n[sensors]\nsuite = \"ads\"\naccelerometer_noise = 1e300"),
     "accelerometer_noise: expected at most 10 m/s^2"),
    (("r_max = 0.05", "r_max = 0.05\n[limits]\nbandwidth = 1e308"),
     "[limits] bandwidth: expected at most 1000 rad/s"),
])
def test_invalid_designs_are_refused(tmp_path, change, fragment):
    with pytest.raises(ConfigError) as error:
        load_design(write(tmp_path, AFF.replace(*change)))
    assert fragment in str(error.value)


def test_a_suite_the_observer_cannot_use_is_refused_with_the_design(tmp_path):
    """Four sensors on a line: G(l_c) is singular, found when the design is read."""
    suite = tmp_path / "line.toml"
    suite.write_text("".join(f"[[sensor]]\nposition = [{x}.0, 0.0, 0.0]\n" for x in range(4)))
    text = AFF.replace("r_max = 0.05", f"r_max = 0.05\n[sensors]\nsuite = \"{suite}\"")
    with pytest.raises(ConfigError, match=r"\[sensors\] suite: G\(l_c\) has rank 6 < 12"):
        load_design(write(tmp_path, text))


def test_a_suite_of_more_accelerometers_than_status_bits_is_refused(tmp_path):
    """Twelve sensors are read; a thirteenth would have no status bit of its own."""
    rng = np.random.default_rng(0)
    for count, refused in ((12, False), (13, True)):
        suite = tmp_path / f"suite{count}.toml"
        suite.write_text("".join(f"[[sensor]]\nposition = {rng.uniform(-3, 3, 3).tolist()}\n"
                                 for _ in range(count)))
        text = AFF.replace("r_max = 0.05", f"r_max = 0.05\n[sensors]\nsuite = \"{suite}\"")
        if refused:
            with pytest.raises(ConfigError, match="13 accelerometers; the DP computer reads "
                                                  "at most 12"):
                load_design(write(tmp_path, text))
        else:
            assert len(load_design(write(tmp_path, text)).suite.sensors) == 12


def test_a_suite_file_is_found_beside_the_design_that_names_it(tmp_path, monkeypatch):
    folder = tmp_path / "project"
    folder.mkdir()
    levers = [(3.0, 0.5, 0.3), (3.0, -0.5, -0.3), (-3.0, 0.5, -0.3), (-3.0, -0.5, 0.3),
              (0.0, 0.0, 0.5)]
    (folder / "suite5.toml").write_text("".join(f"[[sensor]]\nposition = {list(lever)}\n"
                                                for lever in levers))
    design = folder / "design.toml"
    design.write_text(AFF.replace("r_max = 0.05",
                                  "r_max = 0.05\n[sensors]\nsuite = \"suite5.toml\""))
    monkeypatch.chdir(tmp_path)                 # not the design's folder
    assert np.allclose(load_design("project/design.toml").suite.levers, levers)
    (folder / "suite5.toml").rename(tmp_path / "suite5.toml")    # in the working directory only
    with pytest.raises(ConfigError, match="suite5.toml"):
        load_design("project/design.toml")


def test_user_matrices_make_a_vessel(tmp_path):
    matrices = "M = [3000.0, 5000.0, 12000.0]\nD = [100.0, 300.0, 2000.0]"
    text = AFF.replace('preset = "ads"', matrices)
    design = load_design(write(tmp_path, text))
    assert_allclose(design.vessel.mass, np.diag([3000.0, 5000.0, 12000.0]))
    bad = AFF.replace('preset = "ads"', "M = [3000.0, 5000.0, 12000.0]")
    with pytest.raises(ConfigError, match="missing key 'D'"):
        load_design(write(tmp_path, bad))


def linearised_loop(design):
    """Jacobian at rest of the full nonlinear loop (eta, nu, Delta), built from the models.

    Independent of ``closed_loop_matrix``: it uses the vessel model, the law
    and the filter as implemented, in the original coordinates.
    """
    vessel = design.vessel
    eta, nu, delta = ca.SX.sym("eta", 3), ca.SX.sym("nu", 3), ca.SX.sym("Delta", 3)
    rho = hydrodynamic_terms(vessel)(eta, nu)
    rotation_t = ca.vertcat(ca.horzcat(ca.cos(eta[2]), ca.sin(eta[2]), 0),
                            ca.horzcat(-ca.sin(eta[2]), ca.cos(eta[2]), 0),
                            ca.horzcat(0, 0, 1))
    position_error, velocity_error = rotation_t @ eta, nu   # eta_d = 0
    law = prop1_law if design.law == "prop1" else prop2_law
    gamma = law(vessel.mass, design.k1, design.k2, position_error, velocity_error, nu[2], rho,
                ca.DM.zeros(3))
    eta_dot, nu_dot = vessel_dynamics(vessel)(eta, nu, gamma - delta, ca.DM.zeros(3))
    if design.rejection == "direct":
        delta_dot = design.mu * injection(vessel.mass, nu_dot, gamma, rho)          # (58a)
    else:
        _, z2 = backstepping_state(design.k1, position_error, velocity_error)
        delta_dot = design.mu * (injection(vessel.mass, nu_dot, gamma, rho) + z2)   # (61a)
    state = ca.vertcat(eta, nu, delta)
    jacobian = ca.Function("J", [state], [ca.jacobian(ca.vertcat(eta_dot, nu_dot, delta_dot),
                                                      state)])
    return np.asarray(jacobian(np.zeros(9)))


@pytest.mark.parametrize("law, rejection", [("prop2", "direct"), ("prop2", "clf"),
                                            ("prop1", "direct"), ("prop1", "clf")])
def test_closed_loop_matrix_has_the_poles_of_the_linearised_loop(tmp_path, law, rejection):
    text = AFF.replace('kind = "direct"', f'kind = "{rejection}"')
    if law == "prop1":
        text = text.replace('kind = "prop2"\nC1 = [0.2, 0.2, 0.2]\nC2 = [500.0, 800.0, 2000.0]\n'
                            'kappa1 = 0.1', 'kind = "prop1"\nK1 = [0.3, 0.3, 0.25]\n'
                            'K2 = [400.0, 900.0, 1500.0]')
    design = load_design(write(tmp_path, text))
    expected = np.sort_complex(np.linalg.eigvals(linearised_loop(design)))
    assert_allclose(np.sort_complex(closed_loop_poles(design)), expected, atol=1e-9)


def test_poles_are_stable_and_the_yaw_rate_enters_affinely():
    design = load_design("ads-aff")
    assert np.all(closed_loop_poles(design).real < 0.0)
    at_zero, at_max = closed_loop_matrix(design, 0.0), closed_loop_matrix(design, design.r_max)
    at_half = closed_loop_matrix(design, design.r_max / 2)
    assert_allclose(at_half, 0.5 * (at_zero + at_max), atol=1e-12 * np.abs(at_max).max())
    assert not np.allclose(at_zero, at_max)
    npid = closed_loop_poles(load_design("ads-npid"))
    assert np.all(npid.real < 0.0) and len(npid) == 18


def test_npid_tuning_rule_places_the_poles_of_a_decoupled_vessel(tmp_path):
    """Diagonal M and D: PD poles at w_c with damping zeta, observer poles at -w_o (triple)."""
    text = """
[vessel]
M = [1000.0, 2000.0, 5000.0]
D = [50.0, 100.0, 400.0]
[law]
kind = "npid"
bandwidth = 0.4
damping_ratio = 0.7
observer_bandwidth = 1.5
"""
    design = load_design(write(tmp_path, text))
    gains, m, d = design.npid, np.diag(design.vessel.mass), np.diag(design.vessel.linear_damping)
    for i in range(3):
        pd_poles = np.roots([m[i], d[i] + gains.kd[i, i], gains.kp[i, i]])
        assert_allclose(np.abs(pd_poles), 0.4)
        assert_allclose(-pd_poles.real / np.abs(pd_poles), 0.7)
        k1, k3, k4 = gains.k1[i, i], gains.k3[i, i], gains.k4[i, i]
        observer = np.roots([1.0, k1 + d[i] / m[i], (k1 * d[i] + k4) / m[i], k3 / m[i]])
        assert_allclose(observer, -1.5, atol=1e-4)
    assert np.isclose(gains.ki[0, 0], 0.1 * gains.kp[0, 0] * 0.4)
    observer_block = closed_loop_matrix(design)[9:, 9:]
    assert_allclose(np.linalg.eigvals(observer_block), -1.5, atol=1e-4)


@pytest.mark.parametrize("law", ["prop1", "prop2"])
def test_jacobian_error_system_is_eq40_or_eq51_in_x_coordinates(tmp_path, law):
    """A_x = T^-1 A_z T with A_z of (40)/(51) and T of (44); B = (0, M^-1)."""
    text = AFF if law == "prop2" else AFF.replace(
        'kind = "prop2"\nC1 = [0.2, 0.2, 0.2]\nC2 = [500.0, 800.0, 2000.0]\nkappa1 = 0.1',
        'kind = "prop1"\nK1 = [0.3, 0.3, 0.25]\nK2 = [400.0, 900.0, 1500.0]')
    design = load_design(write(tmp_path, text))
    mass_inverse = np.linalg.inv(design.vessel.mass)
    coupling = np.eye(3) if law == "prop1" else np.zeros((3, 3))
    for r in (0.0, 0.05, -0.2):
        skew = np.array([[0.0, -r, 0.0], [r, 0.0, 0.0], [0.0, 0.0, 0.0]])
        a_z = np.block([[-skew - design.k1, np.eye(3)],
                        [-mass_inverse @ coupling, -mass_inverse @ design.k2]])
        t = np.block([[np.eye(3), np.zeros((3, 3))], [design.k1, np.eye(3)]])
        a, b = nominal_matrices(design, r)
        assert_allclose(a, np.linalg.solve(t, a_z @ t), atol=1e-12)
        assert_allclose(b, np.vstack([np.zeros((3, 3)), mass_inverse]), atol=1e-15)


def test_model_filter_loop_is_the_cascade_eq66():
    design = replace(load_design("ads-aff"), rejection="model")
    full = closed_loop_matrix(design, 0.03)
    a, b = nominal_matrices(design, 0.03)
    model = design.rejection_filter
    assert_allclose(full[:6, :6], a, atol=1e-12)
    assert_allclose(full[:6, 6:], b @ model.c_d, atol=1e-12)
    assert_allclose(full[6:, :6], 0.0, atol=1e-9)
    assert_allclose(full[6:, 6:], model.a_d - model.l_d @ model.c_d, atol=1e-9)


def test_npid_poles_are_those_of_the_linearised_law_and_observer():
    """Jacobian of the loop built from npid_law, observer_rates and the vessel model."""
    design = load_design("ads-npid")
    vessel, gains = design.vessel, design.npid
    names = ("eta", "nu", "integral", "eta_hat", "nu_hat", "b_hat")
    eta, nu, integral, eta_hat, nu_hat, b_hat = (ca.SX.sym(n, 3) for n in names)
    tau = npid_law(gains, eta_hat, nu_hat, ca.DM.zeros(3), integral)
    eta_dot, nu_dot = vessel_dynamics(vessel)(eta, nu, tau, ca.DM.zeros(3))
    observer = observer_rates(gains, vessel.mass, vessel.linear_damping, eta_hat, nu_hat, b_hat,
                              eta, tau)
    state = ca.vertcat(eta, nu, integral, eta_hat, nu_hat, b_hat)
    rate = ca.vertcat(eta_dot, nu_dot, eta_hat, *observer)
    jacobian = np.asarray(ca.Function("J", [state], [ca.jacobian(rate, state)])(np.zeros(18)))
    # the surge observer poles form a triple root at -1: eigenvalues of such a
    # cluster move by about (rounding)^(1/3), hence the tolerance
    assert_allclose(np.sort_complex(np.linalg.eigvals(jacobian)),
                    np.sort_complex(closed_loop_poles(design)), atol=1e-4)
