"""Compasses of a DP vessel: several independent readings of the heading psi, each with its noise.

DP class 2 and 3 vessels carry three gyrocompasses, so that the DP computer
can vote: one compass that fails (freezes, drifts, jumps) is outvoted by the
other two. Each compass reads the heading, unwrapped as the DP computer's
compass input is, with its own white noise; the second and later draw
theirs from their own generator (``aff.models.sensors.redundancy``).
"""

from dataclasses import dataclass

MAX_COMPASSES = 3
"""The most compasses a DP computer reads (the slots compiled into its step)."""


@dataclass(frozen=True)
class Compass:
    """One compass.

    Attributes
    ----------
    name : str
        ``compass:K`` by default (K from 1, in the scenario's order); the name
        a fault's ``sensor`` gives.
    noise : float
        Standard deviation of its white noise [rad].
    period : float
        Time from one reading to the next [s], a whole number of samples
        (``aff.models.sensors.held_readings``); 0: a new reading every sample.
    """

    name: str
    noise: float
    period: float = 0.0

