"""What a controller knows of the vessel's motion, and an idealised source of it.

The AFF laws need eta, nu and the dynamic acceleration nu' (Section IV-B),
handed over as a :class:`MotionEstimate` once per sample. The real source is
the observer front end of ``aff.design.dp.computer`` on the accelerometer suite.
:class:`NoisyDelayedTruth` is the idealised one: the true motion with white
measurement noise, and nu' one sample late, as an accelerometer-based
estimate would arrive; it is what the sampled-loop noise model of
``aff.design.vessel.sampled_loop`` describes exactly, and what the nPID baseline (which
uses eta alone) gets.
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MotionEstimate:
    """What a controller knows of the vessel's motion at one sample."""

    eta: np.ndarray     # (x, y, psi) in NED [m, m, rad]
    nu: np.ndarray      # (u, v, r) [m/s, m/s, rad/s]
    nu_dot: np.ndarray  # (u', v', r') [m/s^2, m/s^2, rad/s^2]; of the previous sample


class NoisyDelayedTruth:
    """The stand-in source: truth plus white noise, the acceleration one sample late.

    Parameters
    ----------
    eta_noise : (3,) array_like
        Standard deviations of position and heading noise [m, m, rad].
    nu_noise : (3,) array_like
        Standard deviations of velocity noise [m/s, m/s, rad/s].
    nu_dot_noise : (3,) array_like
        Standard deviations of acceleration noise [m/s^2, m/s^2, rad/s^2].
    seed : int
        Seed of the noise generator.
    """

    def __init__(self, eta_noise, nu_noise, nu_dot_noise, seed=0):
        self.eta_noise = np.asarray(eta_noise, dtype=float)
        self.nu_noise = np.asarray(nu_noise, dtype=float)
        self.nu_dot_noise = np.asarray(nu_dot_noise, dtype=float)
        self._rng = np.random.default_rng(seed)
        self._previous_nu_dot = np.full(3, np.nan)

    def measure(self, eta, nu, nu_dot):
        """Measure the true (eta, nu, nu') of this sample; return the estimate a controller sees.

        The returned ``nu_dot`` is the previous sample's (NaN at the first).
        """
        estimate = MotionEstimate(self._noisy(eta, self.eta_noise),
                                  self._noisy(nu, self.nu_noise), self._previous_nu_dot)
        self._previous_nu_dot = self._noisy(nu_dot, self.nu_dot_noise)
        return estimate

    def _noisy(self, value, std):
        return np.asarray(value, dtype=float) + self._rng.normal(0.0, 1.0, 3) * std
