"""Robustness margins: the largest model error a design still certifies for, and is stable for.

For each way the vessel may differ from its model (the mass alone, the
damping alone, both by the same relative error), a bisection on the relative
error e of an ``[uncertainty]`` box (``aff.design.vessel.uncertainty``: one
factor for every DOF, within 1 - e to 1 + e) finds the largest e at which
the box still holds:

- :func:`certified_margins`: ``certify`` succeeds over the box. That is a
  margin of the certificate (one Lyapunov function with a decay rate and
  gains for every plant of the box and every yaw rate of the envelope).
- :func:`stability_margins`: every plant of a grid of the box
  (``STABILITY_GRID`` of each range) has a stable frozen loop at each of
  ``STABILITY_RATES`` yaw rates (Hurwitz, or Schur when sampled). That is
  weaker (no common Lyapunov function, only a grid), and it is what the
  nPID baseline, which has no certificate here, can be given: its loop at
  rest driving the plant (``aff.design.vessel.closed_loop.npid_matrix``).

A bisection step that holds moves the lower end up, one that does not moves
the upper end down, so a margin reported is an error that held, within the
resolution of the first that did not. It assumes that a box holds when a
larger one does: true of the LMIs (the boxes' quadrilaterals are nested), and
in practice as far as the solver, the dense check and the grid agree. The
boxes keep the design's thrust lag (a lag range of its own [uncertainty]
table is not part of these margins).
"""

from dataclasses import replace

import numpy as np

from aff.design.vessel.closed_loop import npid_matrix
from aff.design.vessel.uncertainty import ModelUncertainty
from aff.verify.certificates.certificate import certify
from aff.verify.certificates.inequalities import spectral_decay
from aff.verify.certificates.recheck import frozen_systems

LARGEST_ERROR = 0.95
"""The largest relative error tried [-]: a plant 5 % to 195 % of the model."""

BISECTIONS = 6
"""Halvings of the bracket [0, LARGEST_ERROR]: a resolution of 0.95 / 64, 1.5 %."""

PARAMETERS = {"mass": ("mass",), "damping": ("damping",), "uniform": ("mass", "damping")}
"""Each margin and the box entries it sets to the same relative error."""

STABILITY_GRID = (0.0, 0.25, 0.5, 0.75, 1.0)
"""Where in each of a box's ranges :func:`stability_margins` takes the plants (25 per box)."""

STABILITY_RATES = 5
"""Equally spaced yaw rates across the envelope at which an AFF loop's stability is checked."""


def _bisect(figure):
    """{margin, failed_at, value} for ``figure(error) -> value or None`` (None: it fails)."""
    nominal = figure(0.0)
    if nominal is None:
        return {"margin": None, "failed_at": 0.0, "value": None}
    value = figure(LARGEST_ERROR)
    if value is not None:
        return {"margin": LARGEST_ERROR, "failed_at": None, "value": value}
    low, high, value = 0.0, LARGEST_ERROR, nominal
    for _ in range(BISECTIONS):
        middle = 0.5 * (low + high)
        found = figure(middle)
        if found is not None:
            low, value = middle, found
        else:
            high = middle
    return {"margin": low, "failed_at": high, "value": value}


def _margins(figure, name, kind, progress):
    """Per margin of PARAMETERS, :func:`_bisect` with the figure's value named ``name``."""
    report = {}
    for margin, keys in PARAMETERS.items():
        progress(f"{kind} margin: {margin} ...")
        found = _bisect(lambda error: figure(ModelUncertainty(**{k: error for k in keys})))
        report[margin] = {"margin": found["margin"], "failed_at": found["failed_at"],
                          name: found["value"]}
    return report


def certified_margins(design, with_actuators=False, sample_time=None,
                      progress=lambda line: None):
    """The largest relative mass error, damping error and both together that certify.

    Parameters
    ----------
    design : aff.design.design_file.Design
        An AFF design; its own [uncertainty] table, if any, is replaced.
    with_actuators : bool
        Certify the loop with the design's thrust lag.
    sample_time : float, optional
        Certify the sampled loop at this h [s].
    progress : callable
        Receives a line per margin.

    Returns
    -------
    dict
        Per margin of PARAMETERS ``margin`` (the largest certified error, 0
        if only the model certifies, None if not even the model does),
        ``failed_at`` (the smallest error tried that did not certify, or None
        if LARGEST_ERROR did) and the ``decay_rate`` certified at ``margin``
        [1/s]; ``certificates``: how many certificates were made.
    """
    made = [0]

    def decay_rate(box):
        made[0] += 1
        document = certify(replace(design, uncertainty=box), with_actuators=with_actuators,
                           sample_time=sample_time, name_scale=False)
        return document.get("decay_rate") if document["certified"] else None

    report = _margins(decay_rate, "decay_rate", f"{design.name}: certified", progress)
    report["certificates"] = made[0]
    return report


def least_decay(design, box, with_actuators=False, sample_time=None):
    """The least spectral decay rate [1/s] of the frozen loops of the plants on the grid of
    ``box`` (``STABILITY_GRID``), at STABILITY_RATES yaw rates for an AFF design, at rest for
    the nPID: positive if every one is stable.

    Raises
    ------
    ValueError
        For the nPID with a thrust lag or a sample time (its loop is derived at rest, in
        continuous time, with thrust as commanded).
    """
    lag = design.thrust_time_constant if with_actuators else None
    plants = box.plants(STABILITY_GRID)
    if not design.law_family.feedforward:
        if with_actuators or sample_time is not None:
            raise ValueError(f"the {design.law} loop is analysed at rest in continuous time, "
                             "with thrust as commanded")
        return min(spectral_decay(npid_matrix(design, plant)) for plant in plants)
    rates = np.linspace(-design.r_max, design.r_max, STABILITY_RATES) if design.r_max else [0.0]
    return min(spectral_decay(frozen(r)[1][0], sample_time) for plant in plants
               for frozen in [frozen_systems(design, lag, sample_time, plant)] for r in rates)


def stability_margins(design, with_actuators=False, sample_time=None,
                      progress=lambda line: None):
    """The largest relative mass error, damping error and both for which every plant of the
    box's grid is stable (the arguments of :func:`certified_margins`; the nPID only at rest,
    in continuous time, without a thrust lag).

    Returns
    -------
    dict
        Per margin of PARAMETERS ``margin``, ``failed_at`` (as for
        :func:`certified_margins`) and the ``spectral_decay`` [1/s] of the
        least stable plant at ``margin``.
    """
    def decay(box):
        found = least_decay(design, box, with_actuators, sample_time)
        return found if found > 0.0 else None

    return _margins(decay, "spectral_decay", f"{design.name}: stability", progress)


def robustness_margins(design, with_actuators=False, sample_time=None,
                       progress=lambda line: None):
    """The report of ``aff certify DESIGN --margins``: the certified margins of an AFF design
    (None for the nPID, with the reason), and every design's stability margins.

    Raises
    ------
    ValueError
        For the nPID with a thrust lag or a sample time (its loop is analysed at rest, in
        continuous time, with thrust as commanded).
    """
    report = {"design": design.name, "law": design.law, "with_actuators": with_actuators,
              "sample_time": sample_time, "resolution": LARGEST_ERROR / 2 ** BISECTIONS,
              "stability_grid": len(STABILITY_GRID) ** 2}
    if design.law_family.feedforward:
        report["certified"] = certified_margins(design, with_actuators, sample_time, progress)
        report["stability_rates"] = STABILITY_RATES if design.r_max else 1
    else:
        report["certified"] = None
        report["reason"] = (f"the {design.law} baseline has no LMI certificate here: its "
                            "stability margins only, of its loop at rest")
    report["stability"] = stability_margins(design, with_actuators, sample_time, progress)
    return report
