"""A design's closed loop as a python-control ``StateSpace``, for the analysis tools people know.

The matrices are those the certificates are made of: the frozen-r error
system of ``aff.design.vessel.closed_loop`` (eqs. (53) with (59), (63) or
(66)) in continuous time, or the sampled loop of
``aff.design.vessel.sampled_loop`` (discrete, with ``dt`` = h). The state is
x~ = (eta~_v, nu~) of eqs. (33)-(34), the filter's estimation error (eps =
d - Delta for the direct and CLF filters) and, with the thrust lag, the
thrust error tau~; the input is the disturbance model's w (d' for the direct
and CLF filters, N/s and N m/s); the output is the tracking error eta~_v
[m, m, rad], part of the x~ that the certificates bound (their L2 gain from d'
to x~ is therefore at least the H-infinity norm of this system at every yaw
rate of the envelope). So
``control.bode_plot``, ``control.norm`` or ``control.step_response`` work on
it directly, and each signal carries its name.
"""

import control
import numpy as np

from aff.design.vessel.closed_loop import error_system
from aff.models.errors import DesignError

TRACKING_ERRORS = ("x_err", "y_err", "psi_err", "u_err", "v_err", "r_err")
"""The names of x~ = (eta~_v, nu~) [m, m, rad, m/s, m/s, rad/s], the first six states."""

OUTPUTS = TRACKING_ERRORS[:3]
"""The outputs: eta~_v [m, m, rad]."""


def closed_loop_system(design, r=0.0, *, with_actuators=False, sample_time=None):
    """The AFF design's closed loop at the frozen yaw rate ``r`` as a ``control.StateSpace``.

    Parameters
    ----------
    design : aff.design.design_file.Design
        A prop1 or prop2 design.
    r : float
        The reference's yaw rate [rad/s] at which the loop is frozen.
    with_actuators : bool
        Include the design's first-order thrust lag (states ``tau_err_*``).
    sample_time : float, optional
        h [s]: the loop sampled at the controller rate (discrete, ``dt`` = h;
        the direct and CLF filters only); default: continuous time.

    Returns
    -------
    control.StateSpace
        States ``TRACKING_ERRORS``, the filter error (``eps_*`` or
        ``xi_err_*``) and ``tau_err_*``; inputs ``d_dot_*`` (``w_*`` for the
        model filter); outputs ``OUTPUTS``.

    Raises
    ------
    DesignError
        For the nPID baseline (no AFF loop), or a sampled model filter.
    """
    if not design.law_family.feedforward:
        raise DesignError(f"{design.name}: the {design.law} baseline has no AFF error system; "
                          "closed_loop_system covers the laws of Propositions 1-2")
    lag = design.thrust_time_constant if with_actuators else None
    if sample_time is None:
        a, b = (np.asarray(m) for m in error_system(design, lag).full(r))
    else:
        from aff.design.vessel.sampled_loop import SampledLoop, check_sampled  # scipy's expm

        check_sampled(design)
        sampled = SampledLoop(design, sample_time, lag).full(r)
        a, b = np.asarray(sampled.a), np.asarray(sampled.b)
    n, axes = a.shape[0], ("x", "y", "n")
    order = n - 6 - (3 if with_actuators else 0)
    direct = design.rejection in ("direct", "clf")
    filter_states = ([f"eps_{axis}" for axis in axes] if direct
                     else [f"xi_err_{k + 1}" for k in range(order)])
    states = [*TRACKING_ERRORS, *filter_states, *(f"tau_err_{axis}" for axis in axes
                                                  if with_actuators)]
    inputs = ([f"d_dot_{axis}" for axis in axes] if direct
              else [f"w_{k + 1}" for k in range(b.shape[1])])
    c = np.hstack([np.eye(3), np.zeros((3, n - 3))])
    return control.ss(a, b, c, np.zeros((3, b.shape[1])), *(() if sample_time is None
                                                            else (sample_time,)),
                      states=states, inputs=inputs, outputs=list(OUTPUTS),
                      name=f"{design.name} closed loop".replace(".", "_"))   # no '.' allowed
