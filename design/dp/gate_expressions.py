"""``aff.design.sensing.measurement_gate.MeasurementGate`` as CasADi expressions.

A gate's state travels in the step's state vector as five entries or
blocks: the last finite measurement, the stale count, the decaying count of
wild points, the excluded flag and the agreeing count. One sample is two
phases, as in the Python gate: :func:`gate_fresh` notes the measurement and
says whether it is fresh; :func:`gate_judge` takes the verdict of the
innovation gate for a fresh measurement that was tested.
"""

import casadi as ca

from aff.design.dp.expressions import identical, select
from aff.design.sensing.measurement_gate import RETURN_TIME, STALE_TIME, WILD_LIMIT, WILD_MEMORY


def gate_fresh(previous, stale, value, in_range, sample_time, stale_time=STALE_TIME):
    """MeasurementGate.fresh for a measurement given when ``in_range`` is 1.

    Returns (fresh, previous, stale, frozen): frozen is 1 for an in-range
    measurement that repeated for the stale time (its agreeing count restarts).
    """
    stale = select(in_range, select(identical(value, previous), stale + 1, 0), stale)
    previous = select(in_range, value, previous)
    fresh = ca.logic_and(in_range, ca.logic_not(ca.logic_and(
        stale > 0, stale * sample_time >= stale_time)))
    return fresh, previous, stale, ca.logic_and(in_range, ca.logic_not(fresh))


def gate_held(fresh, stale):
    """1 for a fresh measurement that repeats the one before (``stale``: the new stale count):
    MeasurementGate.held."""
    return ca.logic_and(fresh, stale > 0)


def gate_judge(wild, excluded, agreeing, checked, agrees, frozen, sample_time, decays=1,
               held=0):
    """MeasurementGate.decay, then .judge for a ``checked`` measurement (.hold for a ``held``
    one).

    Returns (used, wild, excluded, agreeing): used is 1 for a checked
    measurement that passed the gate while its sensor was not excluded.
    ``decays`` is 0 for a slot whose sensor is not connected.
    """
    wild = wild * select(ca.logic_and(decays, ca.logic_not(held)),
                         1.0 - sample_time / WILD_MEMORY, 1.0)
    agrees = ca.logic_and(checked, agrees)
    rejected = ca.logic_and(checked, ca.logic_not(agrees))
    used = ca.logic_and(agrees, ca.logic_not(excluded))
    wild = select(rejected, wild + 1.0, wild)
    excluded = ca.logic_or(excluded, ca.logic_and(rejected, wild >= WILD_LIMIT))
    counting = ca.logic_and(excluded, checked)
    passing = ca.logic_and(ca.logic_and(excluded, held), agreeing > 0)    # time goes on
    agreeing = select(counting, select(agrees, agreeing + 1, 0),
                      select(passing, agreeing + 1, select(frozen, 0, agreeing)))
    back = ca.logic_and(ca.logic_or(counting, passing),
                        agreeing >= round(RETURN_TIME / sample_time))
    return (used, select(back, 0, wild), ca.logic_and(excluded, ca.logic_not(back)),
            select(back, 0, agreeing))
