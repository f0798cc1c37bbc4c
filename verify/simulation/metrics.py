"""Figures of merit of a closed-loop run, on a uniform sample grid."""

import numpy as np


def rms(signal):
    """Root mean square over the samples, per column."""
    signal = np.asarray(signal, dtype=float)
    return np.sqrt(np.mean(signal ** 2, axis=0))


def max_abs(signal):
    """Largest magnitude over the samples, per column."""
    return np.max(np.abs(np.asarray(signal, dtype=float)), axis=0)


def total_variation_per_second(signal, duration):
    """Control oscillation: sum_k |u_{k+1} - u_k| divided by the duration [unit/s].

    A smooth input that follows the load scores about the load's own
    variation; an oscillating one scores more, however small its mean.
    """
    signal = np.asarray(signal, dtype=float)
    return np.sum(np.abs(np.diff(signal, axis=0)), axis=0) / duration
