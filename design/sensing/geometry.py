"""How well an accelerometer layout resolves z = (a_co, alpha, omega_bar): eqs. (27)-(29).

The figures a designer needs are the unit-safe ones: the noise gain of each
estimated quantity (row norm of G^+, the standard deviation of that estimate
per unit of white sensor noise on every axis) and the volume the sensors
enclose. The paper's test of Section III-B, |eig(G^-1)| < 1, is reported too,
but G mixes dimensionless columns (a_co) with columns in metres (alpha,
omega_bar), so its eigenvalues, singular values and condition number change
with the length unit; they are quoted for lever arms in metres.
"""

from dataclasses import dataclass

import numpy as np

from aff.models.sensors.accelerometers import (QUANTITIES, QUANTITY_UNITS, config_matrix,
                                               config_rank, estimation_matrix, singularity_reason)

UNIT_NOTE = ("singular values, condition number and eig(G^-1) mix columns of different "
             "units and change with the length unit (quoted for lever arms in m); the noise "
             "gains and the volume carry their units and convert like any physical quantity")


@dataclass(frozen=True)
class SuiteAssessment:
    """The figures of merit of one layout; ``None`` where a figure does not exist."""

    sensors: int
    rank: int
    singular_values: tuple         # of G, descending
    condition_number: float        # sigma_max / sigma_min; inf when singular
    eig_abs_G_inv: tuple           # |eig(G^-1)|, N = 4 only
    noise_gain: dict               # quantity -> std per unit sensor noise (None if singular)
    noise_gain_units: dict         # quantity -> unit of that gain
    enclosed_volume: float         # m^3: the tetrahedron (N = 4) or the convex hull
    singular: bool
    reason: str                    # why it is singular; "" if usable

    @property
    def max_abs_eig_G_inv(self):
        """The paper's figure of Section III-B, max |eig(G^-1)| (N = 4 only)."""
        return max(self.eig_abs_G_inv) if self.eig_abs_G_inv else None


def enclosed_volume(levers):
    """Volume enclosed by the sensor positions [m^3].

    For four sensors the tetrahedron |det(l2 - l1, l3 - l1, l4 - l1)| / 6; for
    more, the convex hull; 0 for fewer than four or coplanar positions.
    """
    levers = np.asarray(levers, dtype=float).reshape(-1, 3)
    if len(levers) < 4:
        return 0.0
    if len(levers) == 4:
        return abs(float(np.linalg.det(levers[1:] - levers[0]))) / 6.0
    from scipy.spatial import ConvexHull, QhullError  # a slow import, for N > 4 only

    try:
        return float(ConvexHull(levers).volume)
    except QhullError:
        return 0.0


def noise_gains(pseudo_inverse):
    """Row norms of G^+: std of each estimated quantity per unit sensor noise.

    With independent white noise of standard deviation s on every sensor
    axis, the estimate z = G^+ a_mc has covariance s^2 G^+ G^+^T, so entry i
    has standard deviation s |row_i(G^+)|.
    """
    return np.linalg.norm(pseudo_inverse, axis=1)


def _gain_unit(unit):
    return "(m/s^2)/(m/s^2)" if unit == "m/s^2" else f"({unit})/(m/s^2)"


def assess_suite(levers):
    """All figures of merit of a layout, eqs. (27)-(29).

    Parameters
    ----------
    levers : (N, 3) array_like
        Sensor positions relative to CO in the body frame [m].

    Returns
    -------
    SuiteAssessment
        ``singular`` is set, with the reason, for fewer than four sensors or
        coplanar ones; the noise gains are then ``None``.
    """
    levers = np.asarray(levers, dtype=float).reshape(-1, 3)
    count = len(levers)
    matrix = config_matrix(levers)
    sigma = np.linalg.svd(matrix, compute_uv=False)
    rank = config_rank(matrix)
    units = {name: _gain_unit(unit) for name, unit in zip(QUANTITIES, QUANTITY_UNITS)}
    reason = singularity_reason(levers)
    singular = bool(reason)
    eig_abs = ()
    gains = None
    if not singular:
        pseudo_inverse = estimation_matrix(levers)
        gains = dict(zip(QUANTITIES, (float(g) for g in noise_gains(pseudo_inverse))))
        if count == 4:
            eig_abs = tuple(sorted((float(v) for v in np.abs(np.linalg.eigvals(pseudo_inverse))),
                                   reverse=True))
    condition = float("inf") if singular else float(sigma[0] / sigma[-1])
    return SuiteAssessment(count, rank, tuple(float(s) for s in sigma), condition, eig_abs,
                           gains, units, enclosed_volume(levers), singular, reason)
