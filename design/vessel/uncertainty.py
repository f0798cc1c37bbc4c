"""The model error a design must tolerate: a box of plant masses, dampings and thrust lags.

A design's ``[uncertainty]`` table bounds how far the vessel may be from
its model: the plant's mass matrix is s_m M with |s_m - 1| <= ``mass``, its
damping (linear and quadratic) s_d times the model's with |s_d - 1| <=
``damping``, one factor for every degree of freedom, and optionally its
thrust lag anywhere in [T_min, T_max]. The controller keeps the model
(``aff.models.vessel.mismatch``; the loop of one such plant is
``aff.design.vessel.closed_loop.error_system(design, lag, plant)``, and sampled
``aff.design.vessel.sampled_loop.SampledLoop(design, h, lag, plant)``).

Why the corners of the box suffice. The loop's rate depends on the plant
through M_p^-1 (tau + d + rho_p), and with one factor for every DOF

    M_p^-1 = M^-1 / s_m,   M_p^-1 C(M_p) = M^-1 C(M),   M_p^-1 D_p = (s_d / s_m) M^-1 D

(the Coriolis matrix is linear in the mass matrix; the quadratic damping
scales as D does). Its Jacobians, the matrices A of the frozen-r loop, are
therefore affine in alpha = 1/s_m and beta = s_d/s_m, and in 1/T through
the thrust lag's rows alone. The box maps onto {alpha in [1/(1+m),
1/(1-m)], beta/alpha in [1-delta, 1+delta]}: the quadrilateral between the
lines beta = (1-delta) alpha and beta = (1+delta) alpha, whose vertices are
the images of the box's four corners. An LMI affine in A that holds at the
vertices of a convex set holds on all of it, and for each fixed yaw rate
the set of (alpha, beta, 1/T) is that quadrilateral times an interval; for
each fixed plant the loop is piecewise affine in r with a kink at r = 0
(the plant's quadratic damping d_r |r| r is not the model's, so a term in
|r| survives Gamma's cancellation). So a certificate at every corner of the
box (four plants, times the two ends of the lag's range) and at r = -r_max,
0, r_max holds for every plant in the box and every r(t) in the envelope.
The design's own [actuators] time_constant must lie in the lag's range.
The sampled loop's matrices are exponentials of these, I + h A + O(h^2): affine
only to first order in h, so for it the check on a grid of plants inside the
box (``aff.verify.certificates.certificate``) is what covers the plants
between the corners.

A factor per DOF would break this: with the sway-yaw coupling of M and D
the matrices are not affine in the factors' inverses (a chord's midpoint
misses by 14 % on the ADS), so such a box is refused rather than certified
on its corners.
"""

import math
from dataclasses import dataclass

from aff.models.vessel.mismatch import PlantScale

BOX_GRID = (0.0, 0.5, 1.0)
"""Where in each of the box's ranges of s_m, s_d and T (0: one end, 1: the other) the dense
check evaluates the loop, besides the corners it is certified at (the middle of a range of
s_m is not that of 1/s_m: a check, not a vertex, so either serves)."""


@dataclass(frozen=True)
class ModelUncertainty:
    """A box of plants around the model: relative mass and damping errors, a thrust-lag range."""

    mass: float = 0.0                    # |s_m - 1| at most this, 0 <= mass < 1
    damping: float = 0.0                 # |s_d - 1| at most this, 0 <= damping < 1
    thrust_time_constant: tuple = None   # (T_min, T_max) [s], or None: the design's T_t

    def __post_init__(self):
        for name in ("mass", "damping"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value < 1.0):
                raise ValueError(f"ModelUncertainty.{name}: expected 0 <= it < 1, got {value!r}")
        lags = self.thrust_time_constant
        if lags is not None and not (len(lags) == 2 and 0.0 < lags[0] <= lags[1]
                                     and math.isfinite(lags[1])):
            raise ValueError(f"ModelUncertainty.thrust_time_constant: expected 0 < T_min <= "
                             f"T_max, got {lags!r}")

    def plants(self, where=(0.0, 1.0)):
        """The plants at the fractions ``where`` of the mass and the damping ranges (every
        pair; default: the four corners), as ``PlantScale``; a range of zero width once."""
        def points(error):
            return sorted({(1.0 - error) * (1.0 - f) + (1.0 + error) * f for f in where})

        return [PlantScale((s_m,) * 3, (s_d,) * 3)
                for s_m in points(self.mass) for s_d in points(self.damping)]

    def lags(self, nominal, where=(0.0, 1.0)):
        """The thrust lags [s] at the fractions ``where`` of the box's range, or ``nominal``
        alone if the box gives none."""
        if self.thrust_time_constant is None:
            return [nominal]
        low, high = self.thrust_time_constant
        return sorted({low * (1.0 - f) + high * f for f in where})

    def describe(self):
        """The box as a certificate states it (JSON-ready)."""
        return {"mass": self.mass, "damping": self.damping,
                "thrust_time_constant": (list(self.thrust_time_constant)
                                         if self.thrust_time_constant else None)}
