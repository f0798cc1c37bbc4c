"""Gain tuning: a lower certified gain, every limit met (checked independently), and the CLI."""

from dataclasses import replace

import control
import numpy as np
import pytest

from aff.design.design_file import design_from_dict, load_design
from aff.design.vessel.closed_loop import nominal_matrices
from aff.design.vessel.controllers import aff_law_function
from aff.design.vessel.sampled_loop import SampledLoop
from aff.models.errors import CertificationError, ConfigError
from aff.verify.certificates.certificate import certify
from aff.verify.simulation.vessel import Scenario
from aff.verify.studies.tuning import SEARCH_FACTOR, parameters, tune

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
