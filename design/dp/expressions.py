"""Small CasADi (SX) building blocks of the exported DP step: tests and selections.

Every branch of the step is a selection between values that are all
computed and finite, so a NaN input never reaches the arithmetic; these are
the selections and the tests they choose by.
"""

import sys

import casadi as ca


def all_within(vector, bound):
    """1 if every entry of ``vector`` has |entry| <= bound, else 0 (NaN compares false)."""
    result = ca.SX(1)
    for i in range(vector.numel()):
        result = ca.logic_and(result, ca.fabs(vector[i]) <= bound)
    return result


def all_finite(vector):
    """1 if every entry of ``vector`` is finite, else 0."""
    return all_within(vector, sys.float_info.max)


def select(condition, if_true, if_false):
    """Entry-wise condition ? if_true : if_false, never mixing the unselected value in."""
    return ca.if_else(condition, if_true, if_false)


def first_largest(values):
    """(index, value) of the first largest of the scalar expressions ``values``, as numpy's argmax."""
    index, best = ca.SX(0), values[0]
    for i, value in enumerate(values[1:], start=1):
        better = value > best
        index, best = select(better, i, index), select(better, value, best)
    return index, best


def identical(value, before):
    """1 if every entry of ``value`` equals that of ``before`` (NaN never does)."""
    result = ca.SX(1)
    for i in range(value.numel()):
        result = ca.logic_and(result, value[i] == before[i])
    return result
