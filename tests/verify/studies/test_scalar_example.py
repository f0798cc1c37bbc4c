"""The motivating example in closed loop: delays, filters and Figure 2's claims."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from aff.design.scalar.controllers import DirectAFF, FilteredAFF, delay_in_samples
from aff.design.scalar.laws import lyapunov_matrix
from aff.models.scalar.disturbances import increasing_severity
from aff.models.scalar.plant import scalar_plant
from aff.verify.simulation.sampled_data import simulate
from aff.verify.studies.scalar_example import figure2_conclusions, run_example, summarize

K = (2.0, 5.0)
DT = 1e-3


class Recorder:
    """Wraps a controller and logs its Delta at every sample."""

    def __init__(self, controller):
        self.controller = controller
        self.deltas = []

    def step(self, t, state, rates):
        u = self.controller.step(t, state, rates)
        self.deltas.append(self.controller.delta)
        return u


@pytest.mark.parametrize("model_free", [False, True])
def test_direct_feedforward_is_the_disturbance_n_samples_ago(model_free):
    """eq. (7): Delta_k = d(t_{k-n}); eq. (10c): d(t_{k-n}) - x'(t_{k-n})^3."""
    n = 7
    recorder = Recorder(DirectAFF(K, n, DT, model_free=model_free))
    run = simulate(scalar_plant, [recorder], increasing_severity, [0.3, -0.2], 40.0, DT)[0]
    deltas = np.array(recorder.deltas)
    assert np.all(deltas[:n] == 0.0)
    expected = run.d[:-1 - n, 0] - (run.state[:-1 - n, 1] ** 3 if model_free else 0.0)
    assert_allclose(deltas[n:], expected, rtol=0.0, atol=1e-12)


def test_filter_state_follows_the_sampled_eq13():
    """Delta_{k+1} - Delta_k = h (2 b^T P e_k + mu (d_k - Delta_k))."""
    mu = 20.0
    recorder = Recorder(FilteredAFF(K, mu, DT))
    run = simulate(scalar_plant, [recorder], increasing_severity, [0.5, 0.0], 30.0, DT)[0]
    deltas = np.array(recorder.deltas)
    p = lyapunov_matrix(K)
    e = run.state[:-1]
    predicted = DT * (2.0 * e @ p[1] + mu * (run.d[:-1, 0] - deltas))
    assert_allclose(np.diff(deltas), predicted[:-1], rtol=0.0, atol=1e-12)


def test_filtered_aff_removes_a_constant_load_without_a_reference():
    run = simulate(scalar_plant, [FilteredAFF(K, 5.0, DT)], lambda t: 0.8 + 0.0 * t,
                   [0.0, 0.0], 30.0, DT)[0]
    assert abs(run.state[-1, 0]) < 1e-6 and abs(run.u[-1, 0] + 0.8) < 1e-6
    assert np.max(np.abs(run.state[:, 0])) > 0.01  # the load did push the mass first


def test_direct_aff_recovers_the_disturbance_free_trajectory_as_delay_vanishes():
    """The deviation shrinks in proportion to delta and stays inside the ISS bound of (8)."""
    duration, start = 40.0, [1.0, 0.0]
    free = simulate(scalar_plant, [DirectAFF(K, 1, DT)], lambda t: 0.0 * t, start, duration, DT)[0]
    delays = [20, 10, 5, 1]
    runs = simulate(scalar_plant, [DirectAFF(K, n, DT) for n in delays], increasing_severity,
                    start, duration, DT)
    deviation = [np.max(np.linalg.norm(r.state - free.state, axis=1)) for r in runs]
    for longer, shorter in zip(deviation, deviation[1:3]):
        assert 1.8 < longer / shorter < 2.1
    assert deviation[-1] < 1e-3 * np.max(np.abs(free.state[:, 0]))
    # (8): V0' <= -q|e|^2 + 2 p_M |e| d_m delta_eff, hence ultimately
    # |e| <= 2 p_M d_m delta_eff / q * sqrt(p_M / p_m), with q = 1 and delta_eff <= (n + 1) h
    t = np.linspace(0.0, duration, 400001)
    d_m = np.max(np.abs(np.gradient(increasing_severity(t), t)))
    p_min, p_max = np.linalg.eigvalsh(lyapunov_matrix(K))
    for n, dev in zip(delays, deviation):
        assert dev <= 2.0 * p_max * d_m * (n + 1) * DT * np.sqrt(p_max / p_min)


def test_delay_must_be_whole_samples():
    assert delay_in_samples(0.01, 1e-3) == 10
    for bad in (0.0105, 0.0, -0.01):
        with pytest.raises(ValueError, match="whole multiple"):
            delay_in_samples(bad, 1e-3)


@pytest.fixture(scope="module")
def summary():
    return summarize(run_example())


def test_figure2_claims_hold_on_the_default_profile(summary):
    for name, claim in summary["conclusions"].items():
        assert claim["holds"], f"{name}: {claim['statement']}"


def test_figure2_claims_can_fail(summary):
    """Swap the strong and weak AFF variants: the claims must notice."""
    variants = dict(summary["variants"])
    variants["direct_low_delta"], variants["direct_high_delta"] = (
        variants["direct_high_delta"], variants["direct_low_delta"])
    claims = figure2_conclusions(variants)
    assert not claims["strong_aff_recovers_nominal"]["holds"]
    assert not claims["weak_aff_comparable_to_pid"]["holds"]
    variants = dict(summary["variants"])
    variants["pid_low_ki"], variants["pid_high_ki"] = (variants["pid_high_ki"],
                                                       variants["pid_low_ki"])
    claims = figure2_conclusions(variants)
    assert not claims["more_integral_action_rejects_better"]["holds"]
    assert not claims["more_integral_action_oscillates"]["holds"]


def test_summary_reports_each_variant_with_its_parameters(summary):
    variants = summary["variants"]
    assert list(variants) == ["direct_low_delta", "direct_high_delta", "filtered_high_mu",
                              "filtered_low_mu", "pid_low_ki", "pid_high_ki"]
    assert variants["direct_low_delta"]["delta"] < variants["direct_high_delta"]["delta"]
    assert variants["filtered_high_mu"]["mu"] > variants["filtered_low_mu"]["mu"]
    assert variants["pid_high_ki"]["ki"][0] > variants["pid_low_ki"]["ki"][0]
    for metrics in variants.values():
        assert 0.0 < metrics["rms_x"] <= metrics["max_abs_x"]
        assert metrics["u_total_variation_per_s"] > 0.0
