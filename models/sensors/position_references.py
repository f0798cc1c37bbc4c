"""Position references of a DP vessel: several independent fixes of (x, y), each with its noise,
latency and update period.

DP class 2 and 3 vessels carry two or three position references (say two
DGNSS receivers and an acoustic one). Each gives the horizontal NED position
with its own white noise and, optionally, a latency (its fix is that many
seconds old) and an update period (a new fix every that many seconds, the
last one repeated in between: ``aff.models.sensors.held_readings``). The
first reference's noise is drawn by the caller, where the single
reference's noise always was, so a run with one reference keeps its noise
sequence; the others draw from their own generator.
"""

from collections import deque
from dataclasses import dataclass

import numpy as np

from aff.models.sensors.held_readings import HeldReadings, samples_per_reading

MAX_REFERENCES = 3
"""The most position references a DP computer reads (the slots compiled into its step)."""

MAX_LATENCY = 1.0
"""Largest latency [s] of a reference: longer, and its first fixes would repeat long enough to
look frozen to the DP computer."""


@dataclass(frozen=True)
class PositionReference:
    """One position reference.

    Attributes
    ----------
    name : str
        ``position:K`` by default (K from 1, in the scenario's order); the
        name a fault's ``sensor`` gives.
    noise : tuple of float
        Standard deviation of the white noise on x and on y [m].
    latency : float
        Age of each fix [s], a whole number of samples.
    period : float
        Time from one fix to the next [s], a whole number of samples; 0: a
        new fix every sample.
    """

    name: str
    noise: tuple
    latency: float = 0.0
    period: float = 0.0


class PositionReferenceSet:
    """The fixes of all references at each sample, stacked (x_1, y_1, x_2, y_2, ...).

    Parameters
    ----------
    references : sequence of PositionReference
    sample_time : float
        h [s].
    seed : int
        Of the noise of the second and later references.
    """

    def __init__(self, references, sample_time, seed=0):
        self.references = tuple(references)
        self._rng = np.random.default_rng(seed)
        self._fixes = [deque(maxlen=int(round(r.latency / sample_time)) + 1)
                       for r in self.references]
        self._held = HeldReadings([samples_per_reading(r.period, sample_time)
                                   for r in self.references], 2)

    def measure(self, position, first_fix):
        """The fixes of this sample, given the true (x, y) [m] and the first reference's fix."""
        position = np.asarray(position, dtype=float)[:2]
        fixes = [np.asarray(first_fix, dtype=float)] + [
            position + self._rng.normal(0.0, 1.0, 2) * np.asarray(r.noise)
            for r in self.references[1:]]
        stacked = []
        for delayed, fix in zip(self._fixes, fixes):
            delayed.append(fix)
            stacked.append(delayed[0])       # the oldest: latency samples ago (or the first)
        return self._held.hold(np.concatenate(stacked))
