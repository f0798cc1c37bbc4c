"""LMI certificates: figures against closed forms, tampering, and the simulated loop."""

import copy
import json
import math
from dataclasses import replace

import casadi as ca
import control
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from aff.design.design_file import design_from_dict, load_design
from aff.design.vessel.closed_loop import error_system
from aff.design.vessel.error_dynamics import error_dynamics
from aff.design.vessel.laws import prop2_law
from aff.models.errors import CertificationError
from aff.models.vessel.dynamics import hydrodynamic_terms, vessel_dynamics
from aff.verify.bench import TOO_FAST
from aff.verify.certificates.certificate import certify
from aff.verify.certificates.inequalities import (decay_weight, delta_form, lmi_matrix,
                                                  lyapunov_decay, scaled_eigenvalues)
from aff.verify.certificates.lmi import (SLACK, EllipsoidProblem, Scaling, decay_rate, l2_gain,
                                         ultimate_bound_gain, vertex_ellipsoid_bound)
from aff.verify.certificates.recheck import FIELDS, check_certificate, vertex_systems
from aff.verify.reports import format_certificate_check


def random_matrix(seed, n, shift):
    """A random real matrix with spectral abscissa -shift (moderately non-normal).

    The eigenvector basis keeps a condition number below 100: near-parallel
    eigenvectors (a random basis reaches 1e3 now and then) need a Lyapunov
    matrix of condition number near its square, which no interior-point
    solver resolves to the 1 % the test asks for.
    """
    rng = np.random.default_rng(seed)
    basis = rng.normal(size=(n, n)) + 2.0 * np.eye(n)
    while np.linalg.cond(basis) > 100.0:
        basis = rng.normal(size=(n, n)) + 2.0 * np.eye(n)
    diagonal = -shift - rng.uniform(0.0, 3.0, n)
    diagonal[0] = -shift
    return basis @ np.diag(diagonal) @ np.linalg.inv(basis)


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 5), st.floats(0.05, 2.0))
def test_single_hurwitz_vertex_gets_its_spectral_abscissa(seed, n, shift):
    a = random_matrix(seed, n, shift)
    rate, p, solver, status = decay_rate([a])
    assert status == "optimal"
    assert 0.99 * shift <= rate <= shift
    assert np.max(np.linalg.eigvalsh(a.T @ p + p @ a + 2.0 * rate * p)) <= 0.0


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 5), st.floats(0.01, 1.0))
def test_unstable_systems_are_refused(seed, n, growth):
    with pytest.raises(CertificationError):
        decay_rate([random_matrix(seed, n, -growth)])


@pytest.fixture(scope="module")
def certificate():
    return certify(load_design("ads-aff"))


def test_shipped_design_is_certified_and_rechecks(certificate):
    assert certificate["certified"] and certificate["status"] == "optimal"
    for key in ("decay_rate", "iss_gain", "l2_gain", "analytic", "solver", "min_eig_margin",
                "A_vertices", "B", "P"):
        assert key in certificate
    valid, reasons, margins = check_certificate(json.loads(json.dumps(certificate)),
                                                load_design("ads-aff"))
    assert valid, reasons
    assert margins["P"] > 0.0 and margins["lmi"] > 0.0


def test_lmi_figures_are_never_worse_than_the_analytic_ones(certificate):
    """The paper's P = diag(I, M) / 2 (in z = T x~) is feasible for the decay LMI at lambda."""
    design = load_design("ads-aff")
    analytic = certificate["analytic"]
    assert certificate["decay_rate_nominal"] >= analytic["lambda"]
    assert certificate["iss_gain"] <= analytic["gamma"]
    t = np.block([[np.eye(3), np.zeros((3, 3))], [design.k1, np.eye(3)]])
    p_paper = t.T @ np.block([[np.eye(3), np.zeros((3, 3))],
                              [np.zeros((3, 3)), design.vessel.mass]]) @ t / 2.0
    for a in vertex_systems(design)["nominal"]["A"]:
        block = a.T @ p_paper + p_paper @ a + 2.0 * analytic["lambda"] * p_paper
        assert np.max(np.linalg.eigvalsh(block)) <= 1e-9 * np.abs(block).max()


def test_a_loop_marginal_between_its_vertices_is_refused_not_given_a_zero_rate():
    """Both vertices are Hurwitz (eigenvalues -1, -1) and P = I meets the decay LMI at
    lambda = 0, but their mean has the eigenvalue 0: no positive rate exists."""
    a1 = np.array([[-1.0, 2.0], [0.0, -1.0]])
    a2 = a1.T.copy()
    assert np.isclose(np.max(np.linalg.eigvals(0.5 * (a1 + a2)).real), 0.0)
    for a in (a1, a2):
        assert np.max(np.linalg.eigvalsh(a.T + a)) <= 1e-12          # P = I at lambda = 0
    with pytest.raises(CertificationError, match="no positive decay rate"):
        decay_rate([a1, a2])


def test_l2_gain_at_zero_yaw_rate_is_the_hinf_norm():
    vertices = vertex_systems(load_design("ads-aff"))
    a = 0.5 * sum(vertices["nominal"]["A"])            # the vertices are affine in r: r = 0
    b = vertices["nominal"]["B"][0]
    c = np.hstack([np.eye(3), np.zeros((3, 3))])        # eps -> position error, a square system
    reference = control.norm(control.ss(a, b, c, np.zeros((3, 3))), p="inf")
    assert np.isclose(l2_gain([a], b, c)["gain"], reference, rtol=2e-3)


@pytest.mark.parametrize("rate", [0.05, 1.0, 20.0])
def test_ellipsoid_gain_of_a_first_order_lag_is_its_exact_ultimate_bound(rate):
    """x' = -a x + w: V = p x^2 gives |x| <= sup|w| / sqrt(alpha (2a - alpha)), least at alpha = a.

    1 / a is also the exact ultimate bound (a constant w reaches it), so the
    line search over alpha must find it, up to the certificate's back-off.
    """
    found = ultimate_bound_gain([np.array([[-rate]])], np.array([[1.0]]), np.array([[1.0]]),
                                rate)
    assert found["gain"] == pytest.approx((1.0 + SLACK) ** 2 / rate, rel=1e-4)
    assert found["alpha"] == pytest.approx(rate * (1.0 - SLACK), rel=0.02)


def _scaled_ellipsoid_problem(vertices, b, c, sample_time):
    f, g = delta_form(vertices, b, sample_time)
    scaling = Scaling(f, g, c)
    f_bar = [scaling.system(a) for a in f]
    g_bar = [scaling.input_matrix(b_i) for b_i in g]
    c_bar = scaling.output_matrix(c)
    return f_bar, g_bar, c_bar, EllipsoidProblem(f_bar, g_bar, c_bar, sample_time)


@pytest.mark.parametrize("thrust_lag", [None, 0.3])
@pytest.mark.parametrize("sample_time", [None, 0.02])
def test_the_ellipsoid_search_finds_the_gain_of_a_fine_search_over_every_alpha(
        sample_time, thrust_lag):
    """The local search from the vertex bound's best alpha loses nothing on the shipped loop:
    a grid over all of (0, w) refined by Brent's method on the LMIs finds no smaller gain."""
    vertices = vertex_systems(load_design("ads-aff"), thrust_lag, sample_time)["full"]
    a, b = vertices["A"], vertices["B"]
    c = np.hstack([np.eye(6), np.zeros((6, a[0].shape[0] - 6))])
    decay = decay_rate(a, sample_time=sample_time)[0]
    found = ultimate_bound_gain(a, b, c, decay, sample_time=sample_time)
    *_, problem = _scaled_ellipsoid_problem(a, b, c, sample_time)
    w = decay_weight(decay, sample_time)

    def bound(log_alpha):
        try:
            return problem.solve(math.exp(log_alpha))[0]
        except CertificationError:
            return math.inf

    grid = np.linspace(math.log(1e-4 * w), math.log(0.999 * w), 25)
    best = int(np.argmin([bound(x) for x in grid]))
    fine = minimize_scalar(bound, bounds=(grid[max(best - 1, 0)], grid[min(best + 1, 24)]),
                           method="bounded", options={"xatol": 1e-3})
    chosen = problem.solve(found["alpha"] / (1.0 - SLACK))[0]      # before the back-off
    assert chosen <= fine.fun * (1.0 + 2e-4)          # t is the squared gain: 1e-4 of the gain


@pytest.mark.parametrize("sample_time", [None, 0.02])
def test_the_vertex_bound_is_the_bound_of_one_vertex_and_below_that_of_several(sample_time):
    """Q_0 of a Lyapunov (Stein) equation is the least Q of one vertex's ellipsoid LMI."""
    vertices = vertex_systems(load_design("ads-aff"), 0.3, sample_time)["full"]
    a, b = vertices["A"], vertices["B"]
    c = np.hstack([np.eye(6), np.zeros((6, 6))])
    w = decay_weight(decay_rate(a, sample_time=sample_time)[0], sample_time)
    for fraction in (0.05, 0.3, 0.7):
        f_bar, g_bar, c_bar, common = _scaled_ellipsoid_problem(a, b, c, sample_time)
        several = vertex_ellipsoid_bound(f_bar, g_bar, c_bar, fraction * w, sample_time)
        assert several <= common.solve(fraction * w)[0] * (1.0 + 1e-3)
        for index in range(len(a)):
            *single, problem = _scaled_ellipsoid_problem([a[index]], [b[index]], c, sample_time)
            exact = vertex_ellipsoid_bound(*single, fraction * w, sample_time)
            # to the solver's accuracy: its P meets the LMIs to its tolerances, and t comes
            # from P^-1 (a certificate backs off by SLACK and is re-checked with a margin)
            assert problem.solve(fraction * w)[0] == pytest.approx(exact, rel=1e-3)


def test_sampled_inequalities_hold_between_the_vertices_they_were_solved_at():
    """The delta-form term h [F G]^T P [F G] is convex in (F, G): the vertices' LMIs cover the hull."""
    design = load_design("ads-aff")
    document = certify(design, sample_time=0.02)
    assert document["certified"]
    rng = np.random.default_rng(3)
    for lmi in document["lmis"]:
        a = [np.asarray(m) for m in document["systems"][lmi["system"]]["A_vertices"]]
        b = [np.asarray(m) for m in document["systems"][lmi["system"]]["B_vertices"]]
        for _ in range(20):
            weights = rng.dirichlet(np.ones(len(a)))
            mixed_a = sum(w * m for w, m in zip(weights, a))
            mixed_b = sum(w * m for w, m in zip(weights, b))
            f, g = delta_form([mixed_a], [mixed_b], 0.02)
            block = lmi_matrix(lmi["kind"], f[0], np.asarray(lmi["P"]), 0.02, g=g[0],
                               c=np.asarray(lmi["C"]) if "C" in lmi else None,
                               rate=lmi.get("rate"), alpha=lmi.get("alpha"),
                               rho=lmi.get("rho"), gain=lmi.get("gain"))
            assert scaled_eigenvalues(block)[-1] < 0.0


@pytest.mark.parametrize("envelope", [{"r_max": 10.0, "yaw_rates": [-10.0, 10.0]},
                                      {"r_max": 10.0}, {"yaw_rates": [-0.05, 0.0, 0.05]}])
def test_an_edited_envelope_is_not_certified(certificate, envelope):
    """The LMIs were solved at |r| <= 0.05 rad/s: a certificate claiming more is INVALID,
    with the claim named, though every matrix in it is untouched."""
    forged = {**json.loads(json.dumps(certificate)), **envelope}
    valid, reasons, _ = check_certificate(forged, load_design("ads-aff"))
    assert not valid
    assert {key for key in envelope} <= {reason.split(":")[0] for reason in reasons}


@pytest.mark.parametrize("tamper", ["P", "rate", "A", "gain", "digest"])
def test_tampered_certificates_fail(certificate, tamper):
    forged = copy.deepcopy(json.loads(json.dumps(certificate)))
    if tamper == "P":
        p = np.array(forged["lmis"][1]["P"])
        p[6, 6] = -abs(p[6, 6])
        forged["lmis"][1]["P"] = p.tolist()
    elif tamper == "rate":
        forged["lmis"][1]["rate"] *= 1.5
        forged["decay_rate"] = forged["lmis"][1]["rate"]
    elif tamper == "A":
        forged["systems"]["full"]["A_vertices"][0][3][3] *= 0.5
    elif tamper == "gain":
        forged["iss_gain"] *= 0.5
    else:
        forged["design_digest"] = "0" * 64
    valid, reasons, _ = check_certificate(forged, load_design("ads-aff"))
    assert not valid and reasons


def test_simulated_loop_stays_inside_the_certified_ellipsoid(certificate):
    """V = x~' P x~ obeys V(t) <= e^(-alpha t) V(0) + rho sup|eps|^2 along the nonlinear loop."""
    design = load_design("ads-aff")
    lmi = next(e for e in certificate["lmis"] if e["kind"] == "ellipsoid"
               and e["system"] == "nominal")
    p, alpha, rho = np.array(lmi["P"]), lmi["alpha"], lmi["rho"]
    vessel = design.vessel
    system, rho_of = error_dynamics(vessel), hydrodynamic_terms(vessel)
    t, eta, nu, delta = (ca.SX.sym(n, k) for n, k in (("t", 1), ("eta", 3), ("nu", 3),
                                                       ("Delta", 3)))
    eta_d = ca.vertcat(3.0 * ca.sin(0.03 * t), 3.0 * (1 - ca.cos(0.03 * t)), 0.03 * t)
    eta_d_dot = ca.jacobian(eta_d, t)
    errors = system["errors"](eta, nu, eta_d, eta_d_dot)
    a_d = system["reference_acceleration"](eta, nu, eta_d_dot, ca.jacobian(eta_d_dot, t))
    gamma = prop2_law(vessel.mass, design.k1, design.k2, errors[0], errors[1], nu[2],
                      rho_of(eta, nu), a_d)
    load = ca.vertcat(30.0 * ca.sin(0.5 * t), 20.0 * ca.cos(0.3 * t), 15.0 * ca.sin(0.8 * t))
    eta_dot, nu_dot = vessel_dynamics(vessel)(eta, nu, gamma - delta, load)
    # Delta is held at a crude, constant estimate so that eps = d - Delta is large
    loop = ca.Function("loop", [t, eta, nu, delta],
                       [ca.vertcat(eta_dot, nu_dot), ca.vertcat(*errors), load - delta])
    held = np.array([5.0, -5.0, 2.0])
    times = np.linspace(0.0, 120.0, 2401)
    start = np.array([0.05, -0.03, 0.01, 0.0, 0.0, 0.0])
    solution = solve_ivp(lambda s, x: np.asarray(loop(s, x[:3], x[3:], held)[0]).ravel(),
                         (0.0, 120.0), start, t_eval=times, rtol=1e-9, atol=1e-12)
    assert solution.success
    outputs = [loop(s, x[:3], x[3:], held) for s, x in zip(times, solution.y.T)]
    error = np.array([np.asarray(o[1]).ravel() for o in outputs])
    eps = np.array([np.linalg.norm(np.asarray(o[2]).ravel()) for o in outputs])
    assert np.max(np.abs(solution.y[5])) <= design.r_max     # r(t) stays in the envelope
    v = np.einsum("ti,ij,tj->t", error, p, error)
    bound = np.exp(-alpha * times) * v[0] + rho * np.maximum.accumulate(eps) ** 2
    assert np.all(v <= bound * (1.0 + 1e-9))
    assert np.max(v / bound) > 0.01                          # the bound is not vacuous here


def test_the_loop_with_thrusters_is_piecewise_affine_in_r():
    """|r| enters through the damping, so r = -r_max, 0, r_max are the vertices."""
    system = error_system(load_design("ads-aff"), thrust_lag=0.3)
    a = {r: np.asarray(system.full(r)[0]) for r in (-0.05, -0.025, 0.0, 0.025, 0.05)}
    scale = np.abs(a[0.05]).max()
    for half, end in ((0.025, 0.05), (-0.025, -0.05)):
        assert np.abs(a[half] - 0.5 * (a[0.0] + a[end])).max() < 1e-12 * scale
    assert a[0.0].shape == (12, 12)


def test_shipped_design_certifies_with_its_thrusters():
    design = load_design("ads-aff")
    document = certify(design, with_actuators=True)
    assert document["certified"] and document["yaw_rates"] == [-0.05, 0.0, 0.05]
    valid, reasons, _ = check_certificate(json.loads(json.dumps(document)), design)
    assert valid, reasons


def test_gains_too_fast_for_the_thrusters_are_refused_with_the_scaling_that_works():
    design = design_from_dict(TOO_FAST, "too-fast")
    assert certify(design)["certified"]                    # the paper's instant thrust: fine
    refusal = certify(design, with_actuators=True)
    scale = refusal["max_gain_scale"]
    assert not refusal["certified"] and f"certify when scaled by {scale:.3g}" in refusal["reason"]
    assert 0.0 < scale < 1.0
    named = replace(design, k1=scale * design.k1, k2=scale * design.k2)
    assert certify(named, with_actuators=True)["certified"]      # the scale named certifies
    edge = refusal["stability_gain_scale"]
    assert scale <= edge < 1.0 and f"beyond {edge:.3g}" in refusal["reason"]
    faster = replace(design, k1=1.2 * edge * design.k1, k2=1.2 * edge * design.k2)
    assert not certify(faster, with_actuators=True)["certified"]


@pytest.mark.parametrize("document", [[1, 2], {"systems": 3}, {"systems": {}, "lmis": [{}]},
                                      {"systems": {"full": {"A_vertices": [[[-1.0]]],
                                                            "B": [[1.0]]}},
                                       "lmis": [{"kind": "decay", "system": "full",
                                                 "P": [[float("nan")]], "rate": 0.5}]}])
def test_malformed_certificates_are_invalid_not_crashes(document):
    valid, reasons, _ = check_certificate(document)
    assert not valid and reasons


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 6), st.sampled_from([None, 0.05]))
def test_the_rate_a_lyapunov_matrix_certifies_is_where_its_decay_lmi_turns(seed, n, h):
    """lyapunov_decay against a root of the largest eigenvalue of the decay LMI, rate by rate."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n)) - 3.0 * np.eye(n)                # Hurwitz, not normal
    if h is not None:
        a = np.eye(n) + h * a / (1.0 + np.max(np.abs(np.linalg.eigvals(a))) * h)   # Schur
    spread = rng.normal(size=(n, n))
    p = spread @ spread.T + 0.5 * np.eye(n)
    vertices = [a, a + 0.05 * rng.normal(size=(n, n))]
    f = delta_form(vertices, None, h)[0]

    def largest(rate):                  # the decay LMI of eq. (decay) at P, worst vertex
        return max(np.linalg.eigvalsh(lmi_matrix("decay", fi, p, h, rate=rate))[-1] for fi in f)

    assume(largest(-50.0) < 0.0 < largest(50.0))        # the root lies in (-50, 50) 1/s
    root = brentq(largest, -50.0, 50.0, xtol=1e-12)
    assert lyapunov_decay(vertices, p, h) == pytest.approx(root, rel=1e-7, abs=1e-9)
    assert lyapunov_decay(vertices, np.full_like(p, np.nan), h) == -math.inf
    assert lyapunov_decay(vertices, -p, h) == -math.inf


@pytest.fixture(scope="module")
def lagged_and_sampled():
    design = load_design("ads-aff")
    return (json.loads(json.dumps(certify(design, with_actuators=True))),
            json.loads(json.dumps(certify(design, sample_time=0.02))))


def _scaled(value, factor):
    return (np.asarray(value, dtype=float) * factor).tolist()


CLAIM_EDITS = [
    ("format", lambda c: "aff-certificate/0", False),
    ("certified", lambda c: False, False),
    ("status", lambda c: "optimal_inaccurate", False),
    ("with_actuators", lambda c: True, False),
    ("A_vertices", lambda c: _scaled(c["A_vertices"], 0.5), False),
    ("B", lambda c: _scaled(c["B"], 2.0), False),
    ("P", lambda c: _scaled(c["P"], 2.0), False),
    ("min_eig_margin", lambda c: {"P": 0.5, "lmi": 0.5}, False),
    ("comparison", lambda c: {key: 2.0 * value for key, value in c["comparison"].items()},
     False),
    ("dense_check", lambda c: {"yaw_rates": 201, "largest_scaled_eigenvalue": -1.0}, False),
    ("note", lambda c: "certified by hand", False),
    ("design", lambda c: "another", True),
    ("law", lambda c: "prop1", True),
    ("rejection", lambda c: "model", True),
    ("mu", lambda c: 4.0, True),
    ("analytic", lambda c: {key: 2.0 * value for key, value in c["analytic"].items()}, True),
]
"""(field, its forged value, whether only the design can refute it)."""


@pytest.mark.parametrize("field, forge, needs_design", CLAIM_EDITS,
                         ids=[edit[0] for edit in CLAIM_EDITS])
def test_every_claim_of_a_certificate_is_rechecked(certificate, field, forge, needs_design):
    """One field forged, every matrix untouched: INVALID with that field named (with the design
    when only the design can say the claim is wrong), and VALID without the forgery."""
    design = load_design("ads-aff")
    original = json.loads(json.dumps(certificate))
    forged = {**original, field: forge(original)}
    assert check_certificate(original, design)[0]
    for given_design in ((design,) if needs_design else (None, design)):
        valid, reasons, _ = check_certificate(forged, given_design)
        assert not valid and any(reason.startswith(field) for reason in reasons), reasons


def test_the_lag_and_the_dense_check_a_certificate_states_are_rechecked(lagged_and_sampled):
    """A lagged certificate's thrust lag is its design's; a sampled one's dense check is
    recomputed at 201 yaw rates; every field of both is one check-certificate knows."""
    design = load_design("ads-aff")
    lagged, sampled = lagged_and_sampled
    for document in (lagged, sampled):
        assert set(document) <= set(FIELDS) and check_certificate(document, design)[0]
    forged = {**lagged, "thrust_time_constant": 2.0 * lagged["thrust_time_constant"]}
    valid, reasons, _ = check_certificate(forged, design)
    assert not valid and any(r.startswith("thrust_time_constant: the certificate states")
                             for r in reasons), reasons
    forged = {**sampled, "dense_check": {**sampled["dense_check"],
                                         "largest_scaled_eigenvalue": -1.0}}
    valid, reasons, _ = check_certificate(forged, design)
    assert not valid and any(r.startswith("dense_check") for r in reasons), reasons


def test_a_gain_stated_for_another_output_is_invalid(certificate):
    """Halving an LMI's C halves the output its gain bounds, and so its gain: the LMIs still
    hold, but the gain is no longer the tracking error's. The output is re-checked."""
    forged = json.loads(json.dumps(certificate))
    index = next(i for i, lmi in enumerate(forged["lmis"]) if lmi["kind"] == "l2")
    forged["lmis"][index]["C"] = _scaled(forged["lmis"][index]["C"], 0.5)
    valid, reasons, _ = check_certificate(forged)
    assert not valid and reasons == [f"LMI {index} (l2): C is not the output x~ = (eta~_v, nu~) "
                                     "its gain is stated for"], reasons


@pytest.mark.parametrize("forgery, named", [
    ({"thrust_time_constant": True, "with_actuators": True}, "thrust_time_constant"),
    ({"sample_time": True}, "sample_time"),
    ({"analytic": {"k": 1.0, "lambda": 0.0, "gamma": 1.0}}, "comparison"),
    ({"mu": True}, "mu")])
def test_a_boolean_for_a_number_or_a_zero_divisor_is_invalid_not_a_crash(certificate, forgery,
                                                                          named):
    """Found by review: JSON true passed as the number 1, and a zero lambda divided by zero
    (an internal error) when comparison was re-derived."""
    forged = {**json.loads(json.dumps(certificate)), **forgery}
    valid, reasons, _ = check_certificate(forged, load_design("ads-aff"))
    assert not valid and any(reason.startswith(named) for reason in reasons), reasons


def test_a_certificate_without_lmis_is_invalid_and_states_no_margin(certificate):
    """Nothing to check is no certificate: INVALID, and no margin reported (none was found,
    and an infinite one is not a number the report can carry)."""
    forged = {**json.loads(json.dumps(certificate)), "lmis": []}
    valid, reasons, margins = check_certificate(forged)
    assert not valid and "lmis: the certificate holds no LMI" in reasons
    assert margins == {"P": None, "lmi": None}
    text = format_certificate_check({"valid": valid, "reasons": reasons, "margins": margins},
                                    "c.json")
    assert "INVALID" in text and "margins" not in text
