"""Gain tuning: a lower certified gain, every limit met (checked independently), and the CLI."""

from dataclasses import replace
from pathlib import Path

import control
import numpy as np
import pytest

from aff.design.design_file import design_from_dict, load_design
from aff.design.vessel.closed_loop import nominal_matrices
from aff.design.vessel.controllers import aff_law_function
from aff.design.vessel.sampled_loop import SampledLoop
from aff.models.errors import CertificationError, ConfigError
from aff.verify.certificates.certificate import certify
from aff.verify.certificates.inequalities import delta_form, lmi_matrix, scaled_eigenvalues
from aff.verify.certificates.lmi import decay_feasible
from aff.verify.reports import format_tuning_report, tuning_report
from aff.verify.simulation.vessel import Scenario, run_metrics, simulate_design
from aff.verify.studies.tuning import SEARCH_FACTOR, compare_in_simulation, parameters, tune

SCENARIO = Scenario()


def _frozen_hinf_norms(design):
    """The discrete H-infinity norm d' -> eta~ of the tuned loop at each vertex (python-control)."""
    loop = SampledLoop(design, SCENARIO.sample_time, design.thrust_time_constant)
    norms = []
    for r in (-design.r_max, 0.0, design.r_max):
        system = loop.full(r)
        c = np.eye(3, system.a.shape[0])
        norms.append(control.norm(control.ss(system.a, system.b, c, np.zeros((3, 3)),
                                             SCENARIO.sample_time), p="inf"))
    return norms


@pytest.fixture(scope="module")
def tuned():
    return tune(load_design("ads-aff"), SCENARIO, max_evaluations=60)


def test_tuning_lowers_the_certified_gain_within_the_limits(tuned):
    start, result, limits = tuned["start"], tuned["tuned"], tuned["limits"]
    design = tuned["design"]
    assert result["l2_gain"] < 0.97 * start["l2_gain"]
    # the certified gain bounds the frozen-r H-infinity norms, and is close to the worst
    norms = _frozen_hinf_norms(design)
    assert max(norms) <= result["l2_gain"] <= 1.05 * max(norms)
    # limits: the defaults are the start's own bandwidth and noise thrust
    assert limits["bandwidth"] == start["bandwidth"]
    poles = np.linalg.eigvals(nominal_matrices(design)[0])
    assert np.max(np.abs(poles)) <= limits["bandwidth"]
    assert np.all(result["noise_thrust"] <= limits["noise_thrust"])
    assert design.mu * SCENARIO.sample_time <= 1.0
    ratios = np.asarray(parameters(design)) / np.asarray(parameters(load_design("ads-aff")))
    assert np.all((1.0 / SEARCH_FACTOR <= ratios) & (ratios <= SEARCH_FACTOR))
    certificate = certify(design, with_actuators=True, sample_time=SCENARIO.sample_time)
    assert certificate["certified"], certificate.get("reason")


def _position_gain_by_differences(design, step=1e-5):
    """dGamma/deta at rest on the setpoint, by central differences of the controller's law."""
    law = aff_law_function(design)
    zero = np.zeros(3)
    columns = []
    for axis in range(3):
        offset = np.eye(3)[axis] * step
        plus, minus = (np.asarray(law(sign * offset, zero, zero, zero, zero)[0]).ravel()
                       for sign in (1.0, -1.0))
        columns.append((plus - minus) / (2.0 * step))
    return np.column_stack(columns)


def test_a_stated_thrust_limit_holds_for_the_tuned_gains():
    start = load_design("ads-aff")
    error_range = [0.05, 0.05, 0.05]
    # 15 % above the start: less than the unlimited tuning takes in surge (C2_x up a third)
    available = 1.15 * (np.abs(_position_gain_by_differences(start)) @ error_range)
    document = dict(start.document, limits={"error_range": error_range,
                                            "thrust": available.tolist()})
    limited = design_from_dict(document, "limited")
    result = tune(limited, SCENARIO, max_evaluations=40)
    assert result["tuned"]["l2_gain"] < result["start"]["l2_gain"]
    thrust = np.abs(_position_gain_by_differences(result["design"])) @ error_range
    assert np.all(thrust <= np.asarray(available) * (1.0 + 1e-6))
    assert np.allclose(thrust, result["tuned"]["feedback_thrust"], rtol=1e-6)


@pytest.mark.parametrize("limits, message", [
    ({"error_range": [0.1, 0.1, 0.1]}, "give error_range and thrust together"),
    ({"bandwidth": -1.0}, "bandwidth"),
    ({"noise_thrust": [1.0, 0.0, 1.0]}, "expected positive entries"),
    ({"speed": 1.0}, "speed"),
    ({"decay_rate": 0.0}, "decay_rate"),
    ({"max_heading_error": -2.0}, "max_heading_error"),
])
def test_bad_limits_are_refused(limits, message):
    document = dict(load_design("ads-aff").document, limits=limits)
    with pytest.raises(ConfigError, match=message):
        design_from_dict(document, "bad")


def test_an_uncertified_start_is_refused_before_any_search():
    start = load_design("ads-aff")
    fast = design_from_dict(dict(start.document, law={"kind": "prop2", "C1": [3.0] * 3,
                                                       "C2": [8500.0, 14000.0, 36000.0],
                                                       "kappa1": 0.1}), "fast")
    slow_sampling = replace(SCENARIO, sample_time=0.3)
    with pytest.raises(CertificationError, match="the starting design is not certified"):
        tune(fast, slow_sampling, max_evaluations=5)


def test_a_decay_rate_limit_holds_for_the_tuned_gains(tuned):
    """With the start's own decay rate as the limit, the answer decays at least as fast: its
    decay LMI at the limit holds when re-checked with numpy (no solver)."""
    limit = tuned["start"]["decay_rate"]
    start = load_design("ads-aff")
    limited = design_from_dict(dict(start.document, limits={"decay_rate": limit}), "limited")
    result = tune(limited, SCENARIO, max_evaluations=40)
    assert result["tuned"]["l2_gain"] <= result["start"]["l2_gain"]
    assert result["tuned"]["decay_rate"] >= limit * (1.0 - 1e-3)
    loop = SampledLoop(result["design"], SCENARIO.sample_time, start.thrust_time_constant)
    vertices = [loop.full(r).a for r in (-start.r_max, 0.0, start.r_max)]
    p = decay_feasible(vertices, limit, SCENARIO.sample_time)[0]
    for f in delta_form(vertices, None, SCENARIO.sample_time)[0]:
        block = lmi_matrix("decay", f, p, SCENARIO.sample_time, rate=limit)
        assert scaled_eigenvalues(block)[-1] < 0.0


@pytest.mark.slow
def test_a_box_is_a_requirement_the_tuned_design_certifies_over():
    """With [uncertainty], the gain minimised is the one certified at every corner of the
    box: it bounds each corner's frozen H-infinity norms, is no less than the model's own for
    the same gains (equal to 1e-4 here: the worst gain is the static one, d' -> eta~ at rest,
    which the plant's mass and damping do not change), and the tuned design's certificate
    holds over the box."""
    from aff.models.vessel.mismatch import PlantScale
    from aff.verify.studies.tuning import loop_figures, noise_variances

    boxed = load_design(str(Path(__file__).parents[3] / "examples" / "ads-aff-uncertain.toml"))
    result = tune(boxed, SCENARIO, max_evaluations=16)
    design, gain = result["design"], result["tuned"]["l2_gain"]
    assert design.uncertainty == boxed.uncertainty and gain <= result["start"]["l2_gain"]
    norms = []
    for s_m in (0.8, 1.2):
        for s_d in (0.5, 1.5):
            plant = PlantScale((s_m,) * 3, (s_d,) * 3)
            loop = SampledLoop(design, SCENARIO.sample_time, design.thrust_time_constant, plant)
            for r in (-design.r_max, 0.0, design.r_max):
                system = loop.full(r)
                norms.append(control.norm(control.ss(
                    system.a, system.b, np.eye(3, system.a.shape[0]), np.zeros((3, 3)),
                    SCENARIO.sample_time), p="inf"))
    assert max(norms) <= gain <= 1.1 * max(norms)
    model = loop_figures(replace(design, uncertainty=None), SCENARIO.sample_time,
                         noise_variances(SCENARIO))["l2_gain"]
    assert model <= gain * (1.0 + 1e-4)
    certificate = certify(design, with_actuators=True, sample_time=SCENARIO.sample_time)
    assert certificate["certified"], certificate.get("reason")
    assert certificate["uncertainty"]["mass"] == 0.2


@pytest.fixture(scope="module")
def short_comparison():
    """Start and tuned on one short seed, with measured motion (no observer warm-up)."""
    scenario = replace(SCENARIO, duration=10.0, motion_source="truth")
    return scenario, [compare_in_simulation(load_design("ads-aff"), load_design("ads-aff"),
                                            scenario, 1, limits={"max_heading_error": limit})
                      for limit in (1e-6, 1e3)]


def test_the_comparison_bounds_the_peak_heading_error(short_comparison):
    scenario, (tight, loose) = short_comparison
    metrics = run_metrics(simulate_design(load_design("ads-aff"), replace(scenario, seed=0)))
    assert tight["tuned"]["max_heading_error"] == metrics["max_heading_error"] > 1e-6
    assert not tight["within_limits"] and loose["within_limits"]


def test_the_report_names_every_figure_that_moved_and_which_way(tuned, short_comparison):
    """Decay rate (higher is better) and every simulated metric (lower is better)."""
    _, (simulation, _) = short_comparison
    worse = dict(simulation, tuned={key: 2.0 * value for key, value in
                                    simulation["start"].items()})
    certificate = {"certified": True, "decay_rate": 0.2, "l2_gain_d_dot": 0.01}
    text = format_tuning_report(tuning_report(load_design("ads-aff"), tuned, certificate, worse,
                                              SCENARIO.sample_time))
    for key in simulation["start"]:
        line = next(line for line in text.splitlines() if line.strip().startswith(key))
        assert line.endswith("(+100.0 %, worse)")
    start_decay, tuned_decay = tuned["start"]["decay_rate"], tuned["tuned"]["decay_rate"]
    decay_line = next(line for line in text.splitlines() if "decay rate (vertices)" in line)
    assert decay_line.endswith("better)" if tuned_decay > start_decay else "worse)")
