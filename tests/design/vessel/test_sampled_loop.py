"""The sampled loop: its limit as h -> 0, the nonlinear sampled simulation, discrete LMIs."""

import json
from dataclasses import replace
from types import SimpleNamespace

import casadi as ca
import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from loop_runs import FirstOrderThrust, ramp_run
from scipy.linalg import expm, solve_discrete_lyapunov

import aff.verify.simulation.vessel as vessel_simulation
from aff.design.design_file import load_design
from aff.design.sensing.motion_source import MotionEstimate
from aff.design.vessel.closed_loop import at_point, error_system, tracking_loop
from aff.design.vessel.controllers import AFFController
from aff.design.vessel.error_dynamics import error_dynamics
from aff.design.vessel.sampled_loop import SampledLoop
from aff.models.errors import CertificationError
from aff.models.vessel.dynamics import vessel_dynamics, vessel_interval
from aff.models.vessel.mismatch import PlantScale, plant_vessel
from aff.verify.certificates.certificate import certify
from aff.verify.certificates.lmi import decay_rate, l2_gain
from aff.verify.certificates.recheck import check_certificate
from aff.verify.simulation.vessel import Scenario, simulate_design


@pytest.fixture(scope="module")
def design():
    return load_design("ads-aff")


def _relative(x, y):
    return np.abs(x - y).max() / np.abs(y).max()


@pytest.mark.parametrize("lag", [None, 0.3])
@pytest.mark.parametrize("yaw_rate", [-0.05, 0.05])
def test_the_sampled_loop_tends_to_the_continuous_one(design, lag, yaw_rate):
    """(A_h - I)/h -> A and B_h/h -> E, at first order in h (independent constructions)."""
    continuous = error_system(design, lag)
    errors = []
    for h in (1e-3, 1e-4):
        loop = SampledLoop(design, h, lag)
        for sampled, exact in ((loop.nominal(yaw_rate), continuous.nominal(yaw_rate)),
                               (loop.full(yaw_rate), continuous.full(yaw_rate))):
            a, b = (np.asarray(m) for m in exact)
            errors.append((h, _relative((sampled.a - np.eye(len(a))) / h, a),
                           _relative(sampled.b / h, b)))
    coarse = [e for e in errors if e[0] == 1e-3]
    fine = [e for e in errors if e[0] == 1e-4]
    assert all(max(e[1:]) < 2e-3 for e in fine)
    for (_, a_coarse, b_coarse), (_, a_fine, b_fine) in zip(coarse, fine):
        assert 8.0 < a_coarse / a_fine < 12.0
        assert b_fine < 1e-6 or 8.0 < b_coarse / b_fine < 12.0


@pytest.mark.parametrize("lag", [None, 0.3])
def test_the_sampled_loop_predicts_the_sampled_simulation(design, lag, monkeypatch):
    """The controller code on the nonlinear vessel under a ramp load, against the linear map."""
    h, load_rate = 0.02, np.array([0.5, 0.3, 0.2])      # N/s, N/s, N m/s
    run = ramp_run(design, lag, monkeypatch, h, load_rate, 20.0, 10)
    system = SampledLoop(design, h, lag).full(0.0)
    state, predicted = np.zeros(system.a.shape[0]), []
    for _ in run.t:
        predicted.append(state)
        state = system.a @ state + system.b @ load_rate
    predicted = np.array(predicted)
    position_error = run.eta - run.eta_d                  # heading ~ 0: NED ~ body frame
    assert _relative(predicted[:, :3], position_error) < 2e-3
    assert _relative(predicted[:-1, 6:9], run.d[:-1] - run.delta) < 1e-9


MISMATCH = PlantScale((1.4, 0.7, 1.3), (0.5, 2.0, 1.5))
"""A plant far from the ads model: mass and damping factors per DOF."""


@pytest.mark.parametrize("lag", [None, 0.3])
def test_the_mismatched_loop_predicts_the_simulation_of_that_plant(design, lag, monkeypatch):
    """The controller code on the nonlinear vessel of MISMATCH (a [plant] of the scenario)
    under a ramp load, at h = 2 ms, against the continuous error system of that plant: the
    errors agree to the sampling's O(h); the model's own error system misses them."""
    h, load_rate = 0.002, np.array([2.0, 1.5, 1.0])        # N/s, N/s, N m/s
    run = ramp_run(design, lag, monkeypatch, h, load_rate, 6.0, 4, MISMATCH)

    def predicted(system):
        a, e = (np.asarray(m) for m in system.full(0.0))
        n = a.shape[0]
        step = expm(np.block([[a, e], [np.zeros((3, n + 3))]]) * h)
        state, states = np.concatenate([np.zeros(n), load_rate]), []
        for _ in run.t:
            states.append(state[:n])
            state = step @ state
        return np.array(states)

    position_error, rejection_error = run.eta - run.eta_d, run.d[:-1] - run.delta
    errors = {}
    for name, plant in (("plant", MISMATCH), ("model", PlantScale())):
        states = predicted(error_system(design, lag, plant))
        errors[name] = (_relative(states[:, :3], position_error),
                        _relative(states[:-1, 6:9], rejection_error))
    assert max(errors["plant"]) < 5e-3
    assert errors["model"][1] > 20.0 * errors["plant"][1]


@pytest.mark.parametrize("lag", [None, 0.3])
@pytest.mark.parametrize("kind", ["direct", "clf", "model"])
def test_a_mismatched_loop_is_linearised_at_its_equilibrium(lag, kind):
    """Turning at r_max, the plant's rho differs from the model's, so Delta must carry the
    difference: the loop is linearised where it is at rest (its drift is zero), and that
    difference, from the two vessels' own rho, is not zero."""
    from aff.design.design_file import design_from_dict
    from aff.models.vessel.dynamics import hydrodynamic_terms
    from aff.models.vessel.mismatch import plant_vessel

    document = load_design("ads-aff").document
    design = design_from_dict({**document, "rejection": {"kind": kind, "mu": 2.0}}, "mismatch")
    system = error_system(design, lag, MISMATCH)
    for r in (-design.r_max, design.r_max):
        nu = [0.0, 0.0, r]
        difference = (np.asarray(hydrodynamic_terms(plant_vessel(design.vessel, MISMATCH))(
            np.zeros(3), nu)) - np.asarray(hydrodynamic_terms(design.vessel)(np.zeros(3), nu)))
        assert np.abs(difference).max() > 1.0                          # N m: a real offset
        assert np.abs(np.asarray(system.drift(r))).max() < 1e-9 * np.abs(difference).max()


def test_the_loop_of_a_plant_equal_to_its_model_is_the_nominal_loop(design):
    for lag in (None, 0.3):
        ones, nominal = error_system(design, lag, PlantScale()), error_system(design, lag)
        for r in (-0.05, 0.05):
            for mine, theirs in zip((*ones.full(r), *ones.nominal(r)),
                                    (*nominal.full(r), *nominal.nominal(r))):
                assert np.array_equal(np.asarray(mine), np.asarray(theirs))
            assert not np.asarray(ones.drift(r)).any()


@pytest.mark.parametrize("lag", [None, 0.3])
def test_the_sampled_loop_of_a_plant_predicts_the_sampled_simulation_of_it(design, lag,
                                                                            monkeypatch):
    """The controller code at h = 20 ms on the nonlinear vessel of MISMATCH under a ramp load,
    against the sampled loop of that plant (eq. (a'), with u_k without the lag): agreement to
    the linearisation's error (7e-5 and 1e-4), where the model's sampled loop misses the
    filter's error by a sixth (pairing the acceleration with the sample's own command instead
    of u_k misses by 1e-2)."""
    h, load_rate = 0.02, np.array([0.5, 0.3, 0.2])      # N/s, N/s, N m/s
    run = ramp_run(design, lag, monkeypatch, h, load_rate, 20.0, 10, MISMATCH)
    errors = {}
    for name, plant in (("plant", MISMATCH), ("model", None)):
        system = SampledLoop(design, h, lag, plant).full(0.0)
        state, predicted = np.zeros(system.a.shape[0]), []
        for _ in run.t:
            predicted.append(state)
            state = system.a @ state + system.b @ load_rate
        predicted = np.array(predicted)
        errors[name] = (_relative(predicted[:, :3], run.eta - run.eta_d),
                        _relative(predicted[:-1, 6:9], run.d[:-1] - run.delta))
    assert max(errors["plant"]) < 5e-4
    assert errors["model"][1] > 20.0 * errors["plant"][1]


def _turning_run(design, lag, r, kick, h=0.02, steps=300, substeps=10):
    """The AFF controller code turning at the yaw rate r on the nonlinear vessel of MISMATCH
    (a test-local loop: eq. (18) of the plant by ``vessel_interval``, first-order or ideal
    thrust, truth motion, no load), started at the linearisation's point of rest (Delta =
    (rho_p - rho)(v_d), the thrust holding the turn) with the vessel kicked by ``kick`` (eta,
    nu). Per sample: x~, eps less its rest value, and the thrust at t_k^- (u or tau^)."""
    simulated = plant_vessel(design.vessel, MISMATCH)
    interval, dynamics = vessel_interval(simulated, substeps), vessel_dynamics(simulated)
    errors = error_dynamics(design.vessel)["errors"]
    loop = tracking_loop(design, MISMATCH)
    offset = np.asarray(ca.Function("offset", [loop.yaw_rate], [at_point(
        [loop.rho_mismatch], [loop.tracking, loop.heading_d], [ca.DM.zeros(6), ca.DM(0)])[0]])(
        r)).ravel()
    controller = AFFController(design, h)
    controller.filter_state, controller.delta = offset.copy(), offset.copy()   # d = 0
    start = (np.zeros(3), np.array([0.0, 0.0, 0.0]), np.zeros(3))
    rest_thrust = np.asarray(controller.law(np.zeros(3), np.array([0.0, 0.0, r]), start[0],
                                            np.array([0.0, 0.0, r]), start[2])[0]).ravel()
    applied = rest_thrust - offset
    thrust = FirstOrderThrust(lag, applied) if lag is not None else None
    eta, nu = kick[:3].copy(), np.array([0.0, 0.0, r]) + kick[3:]
    acceleration, states = np.full(3, np.nan), []
    for k in range(steps):
        reference = (np.array([0.0, 0.0, r * k * h]), np.array([0.0, 0.0, r]), np.zeros(3))
        estimate = MotionEstimate(eta, nu, acceleration)            # nu' of the sample before
        acceleration = np.asarray(dynamics(eta, nu, applied, np.zeros(3))[1]).ravel()
        command = np.asarray(controller.step(k * h, estimate, reference, applied)).ravel()
        position_error, velocity_error = errors(eta, nu, reference[0], reference[1])
        states.append(np.concatenate([np.asarray(position_error).ravel(),      # Delta_k: the
                                      np.asarray(velocity_error).ravel(),      # one of the
                                      offset - controller.delta, applied]))    # command
        if thrust is None:
            stages, applied = np.tile(command[:, None], 2 * substeps + 1), command
        else:
            thrust.command(SimpleNamespace(tau=command))
            stages = thrust.stage_forces(h / (2 * substeps), 2 * substeps)
            applied = thrust.force().copy()
        eta, nu = (np.asarray(v).ravel() for v in interval(
            eta, nu, stages, np.zeros((3, 2 * substeps + 1)), h))
    return np.array(states)


@pytest.mark.parametrize("lag", [None, 0.3])
def test_the_sampled_loop_of_a_plant_holds_along_a_turn(design, lag):
    """Turning at r_max, where the plant's rho is not the model's: started where the loop is
    linearised, the controller code on the nonlinear vessel of MISMATCH stays there, and a
    kick follows the sampled loop of that plant, the error shrinking with the kick's square
    (eps recorded a sample late, the error stayed at 4-9 %: a first-order miss is caught)."""
    r = design.r_max
    rest = _turning_run(design, lag, r, np.zeros(6))
    assert np.abs(rest[:, :9]).max() < 1e-9
    assert np.abs(rest[:, 9:] - rest[0, 9:]).max() < 1e-9 * np.abs(rest[0, 9:]).max()
    system = SampledLoop(design, 0.02, lag, MISMATCH).full(r)
    errors = []
    for scale in (1.0, 0.1):
        kicked = _turning_run(design, lag, r, scale * np.array([0.02, -0.02, 0.004, 0.01,
                                                                -0.005, 0.001]))
        deviation = kicked - rest
        state, predicted = np.concatenate([deviation[0, :6], np.zeros(6)]), []
        for _ in deviation:
            predicted.append(state)
            state = system.a @ state
        predicted = np.array(predicted)
        errors.append(max(_relative(predicted[:, :6], deviation[:, :6]),
                          _relative(predicted[:, 6:], deviation[:, 6:])))
    assert errors[0] < 0.02 and 8.0 < errors[0] / errors[1] < 12.0      # 0.6-0.8 % at 2 cm


@pytest.mark.parametrize("lag", [None, 0.3])
def test_the_sampled_loop_of_a_plant_equal_to_its_model_is_the_models(design, lag):
    """Given as a plant, the model's loop is the same on (x~, eps, tau^); without the lag the
    thrust deficit u it carries enters nothing (to rounding: M M^-1 - I)."""
    for r in (-0.05, 0.0, 0.05):
        model = SampledLoop(design, 0.02, lag).full(r)
        given = SampledLoop(design, 0.02, lag, PlantScale()).full(r)
        n = model.a.shape[0]
        assert given.a.shape[0] == n + (3 if lag is None else 0)
        assert np.array_equal(given.a[:n, :n], model.a) and np.array_equal(given.b[:n], model.b)
        assert np.abs(given.a[:n, n:]).max(initial=0.0) < 1e-15


def _schur_matrix(seed, n, radius):
    """A random real matrix with spectral radius ``radius`` and an eigenbasis of condition <= 4.

    (A near-singular eigenbasis makes a matrix so far from normal that no
    solver settles its Lyapunov inequality near the spectral rate.)
    """
    rng = np.random.default_rng(seed)
    turns = [np.linalg.qr(rng.normal(size=(n, n)))[0] for _ in range(2)]
    basis = turns[0] @ np.diag(rng.uniform(0.5, 2.0, n)) @ turns[1]
    moduli = radius * rng.uniform(0.3, 1.0, n)
    moduli[0] = radius
    signs = np.where(rng.uniform(size=n) < 0.2, -1.0, 1.0)
    signs[0] = 1.0
    return basis @ np.diag(signs * moduli) @ np.linalg.inv(basis)


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 5), st.floats(0.05, 2.0))
def test_single_schur_vertex_gets_its_spectral_radius(seed, n, rate):
    h = 0.02
    a = _schur_matrix(seed, n, np.exp(-rate * h))
    certified, p, _, status = decay_rate([a], sample_time=h)
    assert status == "optimal"
    assert 0.99 * rate <= certified <= rate
    assert np.max(np.linalg.eigvalsh(a.T @ p @ a - np.exp(-2.0 * certified * h) * p)) <= 0.0


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 5), st.floats(1.001, 1.2))
def test_unstable_discrete_systems_are_refused(seed, n, radius):
    with pytest.raises(CertificationError):
        decay_rate([_schur_matrix(seed, n, radius)], sample_time=0.02)


def test_discrete_l2_gain_is_the_discrete_hinf_norm(design):
    system = SampledLoop(design, 0.02).full(0.0)
    c = np.eye(6, system.a.shape[0])
    reference = control.norm(control.ss(system.a, system.b, c[:3], np.zeros((3, 3)), 0.02),
                             p="inf")
    assert np.isclose(l2_gain([system.a], system.b, c[:3], sample_time=0.02)["gain"],
                      reference, rtol=2e-3)


@pytest.fixture(scope="module")
def sampled_certificate(design):
    return certify(design, sample_time=0.02)


def test_shipped_design_certifies_sampled_and_rechecks(design, sampled_certificate):
    document = json.loads(json.dumps(sampled_certificate))
    assert document["certified"] and document["sample_time"] == 0.02
    assert document["yaw_rates"] == [-0.05, 0.0, 0.05]
    assert document["dense_check"]["largest_scaled_eigenvalue"] < 0.0
    valid, reasons, _ = check_certificate(document, design)
    assert valid, reasons
    continuous = certify(design)
    assert np.isclose(document["decay_rate"], continuous["decay_rate"], rtol=0.02)


def test_a_sampled_certificate_checked_as_continuous_fails(sampled_certificate):
    forged = json.loads(json.dumps(sampled_certificate))
    forged["sample_time"] = None
    assert not check_certificate(forged)[0]
    forged["sample_time"] = 0.04
    assert not check_certificate(forged)[0]


def test_sampling_too_slow_for_the_gains_is_refused_with_the_scaling_that_works(design):
    h = 0.3
    assert certify(design, sample_time=h)["certified"]
    design = replace(design, k1=10.0 * design.k1, k2=10.0 * design.k2)
    assert certify(design)["certified"]                    # continuous time: fine
    refusal = certify(design, sample_time=h)
    scale = refusal["max_gain_scale"]
    assert refusal["certified"] is False and f"scaled by {scale:.3g}" in refusal["reason"]
    assert 0.0 < scale < 1.0
    named = replace(design, k1=scale * design.k1, k2=scale * design.k2)
    assert certify(named, sample_time=h)["certified"]            # the scale named certifies


def test_measurement_noise_gives_the_simulated_thrust_noise(design, monkeypatch):
    """The discrete Lyapunov equation of the sampled loop against the simulated command RMS."""
    lag = design.thrust_time_constant
    monkeypatch.setattr(vessel_simulation, "IdealActuators", lambda: FirstOrderThrust(lag))
    bare = replace(design, vessel=replace(design.vessel, thrusters=()))
    scenario = Scenario(duration=200.0, load=lambda t: np.zeros(np.shape(t) + (3,)),
                        motion_source="truth")
    run = simulate_design(bare, scenario)
    loop = SampledLoop(design, scenario.sample_time, lag)
    noise, c_thrust, d_thrust = loop.measurement_noise(0.0)
    covariance = np.diag(np.concatenate([scenario.eta_noise, scenario.nu_noise,
                                         scenario.nu_dot_noise]) ** 2)
    state = solve_discrete_lyapunov(loop.full(0.0).a, noise @ covariance @ noise.T)
    predicted = np.sqrt(np.diag(c_thrust @ state @ c_thrust.T
                                + d_thrust @ covariance @ d_thrust.T))
    simulated = run.tau_command[500:].std(axis=0)       # after the first 10 s
    assert np.allclose(simulated, predicted, rtol=0.06)
    # the injection's rho on the noisy nu: at rest drho/dnu = -D, so the direct filter's
    # eps gains -h mu D n_nu (0.15 % of the yaw noise thrust, below the comparison above)
    h, mu = scenario.sample_time, design.mu
    assert np.allclose(noise[6:9, 3:6], -h * mu * design.vessel.linear_damping,
                       rtol=1e-12, atol=1e-12)


def test_a_sampled_certificate_with_a_vertex_removed_fails(design, sampled_certificate):
    forged = json.loads(json.dumps(sampled_certificate))
    forged["yaw_rates"] = [-0.05, 0.05]
    for kind in ("nominal", "full"):
        for key in ("A_vertices", "B_vertices"):
            del forged["systems"][kind][key][1]
    valid, reasons, _ = check_certificate(forged, design)
    assert not valid and any("equally spaced vertex yaw rates" in r for r in reasons)
