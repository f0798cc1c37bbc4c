"""A fourth rejection filter, written as one class and registered at run time, runs everywhere.

The class below is all a contributor writes: a filter of the constant-load
model with a gain per axis, s' = diag(w) mu eps. Registered under a new
kind, it is read from a design file, certified (continuous and sampled),
simulated and exported to C, which agrees with the Python reference.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from aff.design import RejectionFilter, design_from_dict
from aff.design.vessel.closed_loop import closed_loop_matrix
from aff.design.vessel.rejection import REJECTION_FILTERS
from aff.models import ConfigError
from aff.models.vessel.loads import StepLoad
from aff.verify import CStepComputer, Scenario, certify, export_and_build, simulate_design
from aff.verify.result_files import read_json
from aff.verify.simulation.software_in_loop import compare_runs

WEIGHTS = np.array([1.0, 0.5, 2.0])
H = 0.02


class AxisWeightedFilter(RejectionFilter):
    """Delta' = mu diag(1, 0.5, 2) eps: the direct filter (58) with a gain per axis."""

    kind = "axis-weighted"
    equation = "(58) per axis"
    state_description = "Delta of the axis-weighted filter"

    def matrices(self):
        zero, identity = np.zeros((3, 3)), np.eye(3)
        return zero, self.mu * np.diag(WEIGHTS), identity, identity


@pytest.fixture
def weighted_design(monkeypatch):
    monkeypatch.setitem(REJECTION_FILTERS, AxisWeightedFilter.kind, AxisWeightedFilter)
    return design_from_dict({
        "name": "ads-weighted",
        "vessel": {"preset": "ads"},
        "law": {"kind": "prop2", "C1": [0.3, 0.3, 0.3], "C2": [850.0, 1400.0, 3600.0],
                "kappa1": 0.1},
        "rejection": {"kind": "axis-weighted", "mu": 1.0},
        "envelope": {"r_max": 0.05},
        "sensors": {"suite": "ads"},
    }, "ads-weighted")


def test_an_unregistered_kind_is_refused_with_the_registered_ones():
    with pytest.raises(ConfigError, match="allowed: direct, clf, model"):
        design_from_dict({"vessel": {"preset": "ads"},
                          "law": {"kind": "prop1", "K1": [1, 1, 1], "K2": [1, 1, 1]},
                          "rejection": {"kind": "axis-weighted", "mu": 1.0}}, "x")


def test_the_new_filter_closes_the_loop_with_its_own_gains(weighted_design):
    """At r = 0 the rejection error obeys eps' = -mu diag(w) eps + d', eq. (59) per axis."""
    a = closed_loop_matrix(weighted_design, 0.0)
    assert a.shape == (9, 9)
    assert_allclose(a[6:, 6:], -np.diag(WEIGHTS), atol=1e-9)
    assert_allclose(a[6:, :6], 0.0, atol=1e-9)


def test_the_new_filter_is_certified_continuous_and_sampled(weighted_design):
    continuous = certify(weighted_design)
    assert continuous["certified"], continuous.get("reason")
    assert continuous["rejection"] == "axis-weighted"
    sampled = certify(weighted_design, with_actuators=True, sample_time=H)
    assert sampled["certified"], sampled.get("reason")
    # the slowest filter axis (w = 0.5) bounds the decay of the loop from above
    assert continuous["decay_rate"] <= 0.5 * weighted_design.mu


@pytest.mark.slow
def test_the_new_filter_simulates_and_exports_to_c_that_agrees_with_python(weighted_design,
                                                                          tmp_path):
    scenario = Scenario(duration=40.0, load=StepLoad(2.0, [30.0, -20.0, 10.0]))
    python_run = simulate_design(weighted_design, scenario)
    # Delta settles on the step load (the slowest axis, w = 0.5, within 28 s: 14 time
    # constants); measurement noise times M makes it jitter, so its last 10 s are averaged
    settled = python_run.delta[python_run.t[1:] > 30.0].mean(axis=0)
    assert_allclose(settled, [30.0, -20.0, 10.0], rtol=0.15)
    # unoptimised (-O0: a compile of seconds); the rounding is the same, IEEE operations in order
    report = export_and_build(weighted_design, H, tmp_path / "export", flags=["-O0"])
    manifest = read_json(tmp_path / "export" / "manifest.json")
    descriptions = {entry["name"]: entry["description"] for entry in manifest["state"]}
    assert descriptions["delta"] == "Delta of the axis-weighted filter"
    c_run = simulate_design(weighted_design, scenario,
                            computer=CStepComputer(report["library"], manifest))
    assert compare_runs(c_run, python_run)["max_rel_difference"] < 1e-9
