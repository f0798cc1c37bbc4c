"""The design's loop as a python-control system: its poles, its norm against the certificate."""

import control
import numpy as np
import pytest

from aff.design.design_file import load_design
from aff.design.vessel.closed_loop import closed_loop_poles
from aff.design.vessel.control_systems import OUTPUTS, TRACKING_ERRORS, closed_loop_system
from aff.models.errors import DesignError
from aff.verify.certificates.certificate import certify


@pytest.mark.parametrize("r", [0.0, 0.05])
def test_its_poles_are_those_aff_design_reports(r):
    design = load_design("ads-aff")
    poles = control.poles(closed_loop_system(design, r))
    assert np.allclose(np.sort_complex(poles), np.sort_complex(closed_loop_poles(design, r)),
                       atol=1e-12)


def test_signals_are_named_and_the_sampled_loop_is_discrete():
    design = load_design("ads-aff")
    system = closed_loop_system(design, with_actuators=True, sample_time=0.02)
    assert system.dt == 0.02 and system.nstates == 12
    assert system.state_labels == [*TRACKING_ERRORS, "eps_x", "eps_y", "eps_n", "tau_err_x",
                                   "tau_err_y", "tau_err_n"]
    assert system.input_labels == ["d_dot_x", "d_dot_y", "d_dot_n"]
    assert system.output_labels == list(OUTPUTS)
    assert closed_loop_system(design).isctime()


@pytest.mark.parametrize("with_actuators, sample_time", [(False, None), (True, 0.02)])
def test_the_certified_l2_gain_bounds_its_hinf_norm_at_every_vertex(with_actuators, sample_time):
    """The certificate's common P costs under 1 % on the worst vertex (r = 0)."""
    design = load_design("ads-aff")
    certified = certify(design, with_actuators=with_actuators,
                        sample_time=sample_time)["l2_gain_d_dot"]
    norms = [control.norm(closed_loop_system(design, r, with_actuators=with_actuators,
                                             sample_time=sample_time), p="inf")
             for r in (-design.r_max, 0.0, design.r_max)]
    assert max(norms) <= certified <= 1.01 * max(norms)


def test_the_npid_has_no_aff_loop():
    with pytest.raises(DesignError, match="npid"):
        closed_loop_system(load_design("ads-npid"))
