"""Pareto fronts of two figures to minimise: the error a design family reaches at each cost.

A campaign (issue 18) compares design families at equal thrust cost: each
run gives a point (cost, error), both lower-is-better, and a family's front
is the set of its points that no other point of the family dominates (no
worse in both figures and better in one). Read as a step function, the
front gives the least error the family attains at a cost up to c
(:func:`attainable_error`); two families' step functions cross where one
family's advantage changes hands (:func:`advantage_changes`).
"""

import numpy as np


def pareto_front(points):
    """Indices of the points no other point dominates, in order of increasing first figure.

    Parameters
    ----------
    points : (n, 2) array_like
        (cost, error) per point, both to be minimised; a point with a NaN is left out.

    Returns
    -------
    (m,) ndarray of int

    Notes
    -----
    q dominates p when q <= p in both figures and q < p in one. Sorted by cost,
    then by error, a point is on the front when its error is below that of
    every point before it, or it repeats the last point taken (equal points do
    not dominate one another): one pass, O(n log n).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    candidates = np.flatnonzero(np.isfinite(points).all(axis=1))
    order = candidates[np.lexsort((points[candidates, 1], points[candidates, 0]))]
    front, best, last = [], np.inf, None
    for index in order:
        point = points[index]
        if point[1] < best or (last is not None and np.array_equal(point, points[last])):
            front.append(index)
            best, last = point[1], index
    return np.array(front, dtype=int)


def attainable_error(points, costs):
    """The least error among the points whose cost is at most each of ``costs`` (inf if none).

    Parameters
    ----------
    points : (n, 2) array_like
        (cost, error) per point.
    costs : array_like

    Returns
    -------
    ndarray
        Of the shape of ``costs``.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    front = points[pareto_front(points)]
    costs = np.asarray(costs, dtype=float)
    if not front.size:
        return np.full(costs.shape, np.inf)
    taken = np.searchsorted(front[:, 0], costs, side="right")     # points with cost <= c
    return np.where(taken > 0, front[np.maximum(taken - 1, 0), 1], np.inf)


def advantage_changes(first, second):
    """The costs at which the family with the lower attainable error changes.

    Parameters
    ----------
    first, second : (n, 2) array_like
        (cost, error) points of two families.

    Returns
    -------
    list of (float, int)
        (cost, sign) at each change: sign -1 where ``first`` attains the lower
        error from that cost on, +1 where ``second`` does, 0 where they tie;
        the first entry is where both first attain an error at all.
    """
    first, second = (np.asarray(p, dtype=float).reshape(-1, 2) for p in (first, second))
    costs = np.unique(np.concatenate([first[pareto_front(first), 0],
                                      second[pareto_front(second), 0]]))
    a, b = attainable_error(first, costs), attainable_error(second, costs)
    both = np.isfinite(a) & np.isfinite(b)
    changes, previous = [], None
    for cost, ours, theirs in zip(costs[both], a[both], b[both]):
        sign = int(np.sign(ours - theirs))
        if sign != previous:
            changes.append((float(cost), sign))
            previous = sign
    return changes
