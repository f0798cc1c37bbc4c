"""Certified robustness margins: the largest model error each certificate still holds for.

For each way the vessel may differ from its model (the mass alone, the
damping alone, both by the same relative error), :func:`certified_margins`
bisects on the relative error e of a design's ``[uncertainty]`` box
(``aff.design.vessel.uncertainty``) for the largest e at which ``certify``
succeeds. That is a margin of the certificate (a common Lyapunov function
with a decay rate and gains for every plant of the box), not of stability:
each plant of a larger box may still be stable. A bisection step that
certifies moves the lower end up, one that does not moves the upper end
down, so the margin reported is one that certified, within ``resolution``
of the first that did not. The bisection assumes that a box certifies when
a larger one does: true of the LMIs (the boxes' quadrilaterals are nested),
and in practice as far as the solver and the dense check agree. With the
thrust lag, the boxes keep the design's T_t (any lag range of its own
[uncertainty] table is not part of these margins).
"""

from dataclasses import replace

from aff.design.vessel.uncertainty import ModelUncertainty
from aff.verify.certificates.certificate import certify

LARGEST_ERROR = 0.95
"""The largest relative error tried [-]: a plant 5 % to 195 % of the model."""

BISECTIONS = 6
"""Halvings of the bracket [0, LARGEST_ERROR]: a resolution of 0.95 / 64, 1.5 %."""

PARAMETERS = {"mass": ("mass",), "damping": ("damping",), "uniform": ("mass", "damping")}
"""Each margin and the box entries it sets to the same relative error."""


def certified_margins(design, with_actuators=False, progress=lambda line: None):
    """The largest relative mass error, damping error and both together that certify.

    Parameters
    ----------
    design : aff.design.design_file.Design
        An AFF design; its own [uncertainty] table, if any, is replaced.
    with_actuators : bool
        Certify the loop with the design's thrust lag.
    progress : callable
        Receives a line per margin.

    Returns
    -------
    dict
        ``design``, ``with_actuators``, ``resolution``; per margin of PARAMETERS
        ``margin`` (the largest certified error, 0 if only the model certifies,
        None if not even the model does), ``failed_at`` (the smallest error
        tried that did not certify, or None if LARGEST_ERROR did) and its
        certificates' ``decay_rate`` at ``margin``; ``certificates``: how many
        certificates were made.
    """
    made = [0]

    def certifies(keys, error):
        made[0] += 1
        box = ModelUncertainty(**{key: error for key in keys})
        document = certify(replace(design, uncertainty=box), with_actuators=with_actuators,
                           name_scale=False)
        return document.get("decay_rate") if document["certified"] else None

    report = {"design": design.name, "with_actuators": with_actuators,
              "resolution": LARGEST_ERROR / 2 ** BISECTIONS}
    nominal = certifies((), 0.0)
    for name, keys in PARAMETERS.items():
        progress(f"margins of {design.name}: {name} ...")
        if nominal is None:
            report[name] = {"margin": None, "failed_at": 0.0, "decay_rate": None}
            continue
        rate = certifies(keys, LARGEST_ERROR)
        if rate is not None:
            report[name] = {"margin": LARGEST_ERROR, "failed_at": None, "decay_rate": rate}
            continue
        low, high, low_rate = 0.0, LARGEST_ERROR, nominal
        for _ in range(BISECTIONS):
            middle = 0.5 * (low + high)
            rate = certifies(keys, middle)
            if rate is not None:
                low, low_rate = middle, rate
            else:
                high = middle
        report[name] = {"margin": low, "failed_at": high, "decay_rate": low_rate}
    report["certificates"] = made[0]
    return report
