"""A plant that differs from the design model: its mass and damping scaled per degree of freedom.

A DP controller carries a model of the vessel, eq. (18); the vessel it
drives is never exactly that. Added mass moves with draught and, in ice,
with the floes the hull pushes; damping is known to tens of per cent. A
:class:`PlantScale` says how the simulated plant differs from the model:
factors s_i on the mass and on the damping of each degree of freedom
(surge, sway, yaw). A factor scales its row and column of a matrix
symmetrically,

    M_p = S^(1/2) M S^(1/2),   S = diag(s_u, s_v, s_r),

so M_p[i, i] = s_i M[i, i] exactly, a coupling term M[i, j] becomes
sqrt(s_i s_j) M[i, j], and a symmetric positive definite matrix stays one
(a congruence). The same holds for M_RB and M_A separately (so the
Coriolis terms of each follow), for the linear damping D and for the
quadratic damping coefficients (each its own degree's factor).
"""

import math
from dataclasses import dataclass, replace

import numpy as np

NOMINAL = (1.0, 1.0, 1.0)
"""Factors of a plant equal to the model."""


@dataclass(frozen=True)
class PlantScale:
    """How a plant differs from the model: mass and damping factors per DOF (u, v, r)."""

    mass: tuple = NOMINAL       # s_i on M = M_RB + M_A, each > 0
    damping: tuple = NOMINAL    # s_i on D and on the quadratic damping, each > 0

    def __post_init__(self):
        for name in ("mass", "damping"):
            factors = getattr(self, name)
            if len(factors) != 3 or not all(math.isfinite(f) and f > 0.0 for f in factors):
                raise ValueError(f"PlantScale.{name}: expected 3 finite factors > 0, "
                                 f"got {factors!r}")

    @property
    def nominal(self):
        """Whether the plant is the model."""
        return self.mass == NOMINAL and self.damping == NOMINAL


def congruence(matrix, factors):
    """S^(1/2) A S^(1/2) with S = diag(factors): row i and column i of A each times sqrt(s_i)."""
    root = np.sqrt(np.asarray(factors, dtype=float))
    return np.asarray(matrix, dtype=float) * np.outer(root, root)


def plant_vessel(vessel, scale):
    """The vessel the simulation drives: ``vessel`` with its mass and damping scaled.

    Parameters
    ----------
    vessel : aff.models.vessel.dynamics.Vessel
        The design model.
    scale : PlantScale

    Returns
    -------
    aff.models.vessel.dynamics.Vessel
        ``vessel`` itself for a nominal scale; else a copy whose name says the factors.
    """
    if scale.nominal:
        return vessel
    return replace(
        vessel, name=f"{vessel.name} (plant: mass x{list(scale.mass)}, damping "
                     f"x{list(scale.damping)})",
        rigid_body_mass=congruence(vessel.rigid_body_mass, scale.mass),
        added_mass=congruence(vessel.added_mass, scale.mass),
        linear_damping=congruence(vessel.linear_damping, scale.damping),
        quadratic_damping=tuple(float(d * s) for d, s in zip(vessel.quadratic_damping,
                                                             scale.damping)))
