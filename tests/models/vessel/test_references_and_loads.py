"""Reference trajectories and the vessel loads."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from aff.models.errors import ConfigError
from aff.models.vessel.loads import IceLoad, LoadSum, RampLoad, StepLoad
from aff.models.vessel.references import SetpointReference


def test_reference_filter_reaches_the_setpoint_smoothly():
    reference = SetpointReference([(0.0, (0.0, 0.0, 0.0)), (10.0, (2.0, -1.0, 0.3))],
                                  bandwidth=0.5)
    t = np.arange(0.0, 80.0, 0.01)
    eta_d, eta_d_dot, eta_d_ddot = reference.sample(t)
    assert_allclose(eta_d[-1], [2.0, -1.0, 0.3], atol=1e-6)
    assert_allclose(eta_d[t <= 10.0], 0.0)
    # the returned derivatives are the derivatives of the returned signal
    assert_allclose(np.gradient(eta_d[:, 0], t), eta_d_dot[:, 0], atol=2e-4)
    assert_allclose(np.gradient(eta_d_dot[:, 0], t), eta_d_ddot[:, 0], atol=2e-3)
    # third order: eta_d'' is continuous; only the jerk jumps, by w^3 times the step
    assert np.max(np.abs(np.diff(eta_d_ddot[:, 0]))) <= 1.01 * 0.5 ** 3 * 2.0 * 0.01
    assert np.all(eta_d[:, 0] <= 2.0 + 1e-9)      # critically shaped: no overshoot


def test_drifting_frame_moves_the_reference_at_constant_velocity():
    reference = SetpointReference([(0.0, (1.0, 0.0, 0.0))], drift_velocity=(0.047, 0.0))
    t = np.linspace(0.0, 100.0, 501)
    eta_d, eta_d_dot, _ = reference.sample(t)
    assert_allclose(eta_d[:, 0], 1.0 + 0.047 * t, atol=1e-12)
    assert_allclose(eta_d_dot[:, 0], 0.047)


def test_bad_references_are_refused():
    with pytest.raises(ConfigError, match="increase strictly"):
        SetpointReference([(0.0, (0, 0, 0)), (0.0, (1, 0, 0))])
    with pytest.raises(ConfigError, match="bandwidth > 0"):
        SetpointReference([(0.0, (0, 0, 0))], bandwidth=0.0)


def test_step_and_ramp_loads():
    t = np.array([0.0, 4.9, 5.0, 7.5, 10.0, 20.0])
    assert_allclose(StepLoad(5.0, (1.0, 2.0, 3.0))(t)[:, 1], [0, 0, 2, 2, 2, 2])
    assert_allclose(RampLoad(5.0, 5.0, (10.0, 0.0, 0.0))(t)[:, 0], [0, 0, 0, 5, 10, 10])
    total = LoadSum([StepLoad(0.0, (1.0, 0.0, 0.0)), RampLoad(5.0, 5.0, (10.0, 0.0, 0.0))])
    assert_allclose(total(t)[:, 0], [1, 1, 1, 6, 11, 11])


def test_ice_load_is_reproducible_and_built_as_documented():
    first, again = IceLoad(300.0, 6.13, seed=4), IceLoad(300.0, 6.13, seed=4)
    t = np.linspace(0.0, 300.0, 30001)
    assert_allclose(first(t), again(t))
    assert not np.allclose(first(t), IceLoad(300.0, 6.13, seed=5)(t))
    assert 0.25 * 300 * 0.5 < len(first.onsets) < 0.25 * 300 * 1.5     # Poisson, rate 0.25/s
    assert np.all(first.peaks[:, 0] <= -10.0) and np.all(first.peaks[:, 0] >= -60.0)
    lever = first.peaks[:, 2] / first.peaks[:, 1]                       # N = x Y, x on the bow half
    assert np.all((lever >= 0.0) & (lever <= 6.13 / 2))
    calm = IceLoad(300.0, 6.13, seed=4, impact_rate=0.0)
    assert_allclose(calm(np.array([15.0]))[0], [-20.0 * 1.3, 0.0, 0.0])  # mean at its crest
    # each impact is a half sine: its impulse is 2 w / pi times its peak
    t = np.linspace(0.0, 305.0, 610001)
    impulse = np.trapezoid(first(t)[:, 0] - calm(t)[:, 0], t)
    assert math.isclose(impulse, np.sum(2.0 * first.widths / math.pi * first.peaks[:, 0]),
                        rel_tol=1e-5)
