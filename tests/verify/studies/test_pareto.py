"""Pareto fronts against a brute-force dominance check."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aff.verify.studies.pareto import advantage_changes, attainable_error, pareto_front


def _dominated(points, i):
    """Brute force: whether some point is no worse than point i in both figures, better in one."""
    p = points[i]
    return any(np.all(q <= p) and np.any(q < p) for j, q in enumerate(points)
               if j != i and np.isfinite(q).all())


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 100_000), st.integers(0, 40), st.booleans())
def test_the_front_is_exactly_the_points_nothing_dominates(seed, count, coarse):
    rng = np.random.default_rng(seed)
    points = rng.uniform(0.0, 1.0, (count, 2))
    if coarse:                       # ties in one figure, in both, and repeated points
        points = np.round(points * 4.0) / 4.0
    if count > 2:
        points[rng.integers(count)] = (np.nan, 0.0)   # a failed run
    front = pareto_front(points)
    expected = [i for i in range(count)
                if np.isfinite(points[i]).all() and not _dominated(points, i)]
    assert sorted(front.tolist()) == expected
    assert np.all(np.diff(points[front, 0]) >= 0.0)           # in order of cost
    assert np.all(np.diff(points[front, 1]) <= 0.0)           # error falls along it


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 100_000), st.integers(1, 30))
def test_the_attainable_error_is_the_least_error_within_each_cost(seed, count):
    rng = np.random.default_rng(seed)
    points = rng.uniform(0.0, 1.0, (count, 2))
    costs = rng.uniform(-0.1, 1.1, 25)
    expected = [min((e for c, e in points if c <= cost), default=np.inf) for cost in costs]
    assert attainable_error(points, costs) == pytest.approx(expected)


def test_the_advantage_changes_hands_where_the_fronts_cross():
    """A is better while cheap, B from cost 2 on, tied from 4 on."""
    a = [(1.0, 5.0), (2.0, 4.0), (4.0, 1.0)]
    b = [(1.5, 6.0), (2.0, 3.0), (4.0, 1.0), (5.0, 2.0)]
    assert advantage_changes(a, b) == [(1.5, -1), (2.0, 1), (4.0, 0)]
    assert advantage_changes(b, a) == [(1.5, 1), (2.0, -1), (4.0, 0)]
