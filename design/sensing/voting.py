"""The median of a few redundant readings, per axis: how a DP computer votes among its sensors.

``numpy.median`` serves any size and spends about 50 us on a 3 x 3 array in
the per-call machinery it needs for that; the DP computer votes among at
most three sensors several times a sample, so it sorts instead. The result
is numpy's, to the bit: the middle reading of an odd count, the mean of the
two middle ones of an even count.
"""

import numpy as np


def median_of_rows(rows):
    """The per-column median of ``rows`` (K, ...) with K >= 1, as ``numpy.median(rows, axis=0)``.

    Parameters
    ----------
    rows : (K, ...) array_like
        K finite readings (a NaN sorts last, where numpy's median would be NaN).

    Returns
    -------
    ndarray
        The median reading, of the shape of one row.
    """
    ordered = np.sort(np.asarray(rows, dtype=float), axis=0)
    middle = len(ordered) // 2
    if len(ordered) % 2:
        return ordered[middle]
    return 0.5 * (ordered[middle - 1] + ordered[middle])
