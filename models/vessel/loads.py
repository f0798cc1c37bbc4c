"""External loads d(t) on the vessel, body frame [N, N, N m]: steps, ramps and ice-like impacts.

Each load is a callable taking an array of times [s] and returning an array
with a trailing axis of 3 (surge force, sway force, yaw moment). Loads add up
with :class:`LoadSum`.
"""

import math
from dataclasses import dataclass

import numpy as np


def _as_times(t):
    return np.asarray(t, dtype=float)


@dataclass(frozen=True)
class StepLoad:
    """``value`` from ``start`` on, zero before."""

    start: float   # [s]
    value: tuple   # (X [N], Y [N], N [N m])

    def __call__(self, t):
        t = _as_times(t)
        return (t[..., None] >= self.start) * np.asarray(self.value, dtype=float)


@dataclass(frozen=True)
class RampLoad:
    """Rises linearly from zero at ``start`` to ``value`` at ``start + duration``, then holds."""

    start: float     # [s]
    duration: float  # [s], > 0
    value: tuple     # (X [N], Y [N], N [N m])

    def __call__(self, t):
        fraction = np.clip((_as_times(t) - self.start) / self.duration, 0.0, 1.0)
        return fraction[..., None] * np.asarray(self.value, dtype=float)


class IceLoad:
    """An ice-like load: random impacts on a slowly varying mean, reproducible by seed.

    The mean is ``mean`` (body frame) modulated by 1 + a sin(2 pi t / period)
    with a = ``mean_variation``. Impacts arrive as a Poisson process of rate
    ``impact_rate``; each is a half-sine pulse of random duration in
    ``impact_duration`` and peak surge force in ``impact_force`` (against the
    bow, i.e. negative surge), with a random sway share (normal, standard
    deviation ``sway_share`` of the peak) acting at a random point on the
    forward half of the hull, which sets the yaw moment N = x Y.

    Parameters
    ----------
    duration : float
        Span over which impacts are drawn [s].
    length : float
        Hull length L [m] (impacts act at x in [0, L/2]).
    seed : int
    """

    def __init__(self, duration, length, seed=0, mean=(-20.0, 0.0, 0.0), mean_variation=0.3,
                 period=60.0, impact_rate=0.25, impact_duration=(0.3, 1.5),
                 impact_force=(10.0, 60.0), sway_share=0.4):
        rng = np.random.default_rng(seed)
        count = rng.poisson(impact_rate * duration)
        self.onsets = np.sort(rng.uniform(0.0, duration, count))
        self.widths = rng.uniform(*impact_duration, count)
        peaks = rng.uniform(*impact_force, count)
        sway = rng.normal(0.0, sway_share, count) * peaks
        lever = rng.uniform(0.0, 0.5 * length, count)
        self.peaks = np.column_stack([-peaks, sway, lever * sway])
        self.mean = np.asarray(mean, dtype=float)
        self.mean_variation, self.period = float(mean_variation), float(period)

    def __call__(self, t):
        t = _as_times(t)
        modulation = 1.0 + self.mean_variation * np.sin(2.0 * math.pi * t / self.period)
        load = modulation[..., None] * self.mean
        for onset, width, peak in zip(self.onsets, self.widths, self.peaks):
            phase = (t - onset) / width
            pulse = np.where((phase >= 0.0) & (phase <= 1.0), np.sin(math.pi * phase), 0.0)
            load = load + pulse[..., None] * peak
        return load


class LoadSum:
    """The sum of several loads."""

    def __init__(self, loads):
        self.loads = tuple(loads)

    def __call__(self, t):
        t = _as_times(t)
        total = np.zeros(t.shape + (3,))
        for load in self.loads:
            total = total + load(t)
        return total
