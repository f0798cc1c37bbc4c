"""The sensors of a DP computer: accelerometer suite, position references, compasses, gyros.

The 3-DOF motion is read as a level 6-DOF one (no heave, roll or pitch): the
accelerometers of the suite (``aff.models.sensors.accelerometers``: gravity, a constant
bias per sensor, white noise) see v' = (u', v', 0), omega = (0, 0, r) and
alpha = (0, 0, r'); the position references
(``aff.models.sensors.position_references``) give (x, y) and the compasses
(``aff.models.sensors.compasses``) psi with white noise, the gyros
(``aff.models.sensors.gyros``) omega = (0, 0, r) with white noise on r.
"""

from dataclasses import dataclass

import numpy as np

from aff.models.sensors.accelerometers import AccelerometerArray
from aff.models.sensors.compasses import Compass
from aff.models.sensors.gyros import Gyro
from aff.models.sensors.held_readings import samples_per_reading
from aff.models.sensors.position_references import PositionReference, PositionReferenceSet
from aff.models.sensors.redundancy import RedundantSensors
from aff.models.sensors.sampling import SAMPLE_TIME


@dataclass(frozen=True)
class DpMeasurement:
    """What the DP computer receives at one sample; any entry may be NaN (a lost signal)."""

    accelerations: np.ndarray   # (3N,) stacked accelerometer readings a_mc [m/s^2]
    position: np.ndarray        # (2K,) (x, y) in NED of each position reference [m]
    heading: np.ndarray         # (K,) psi from each compass [rad]
    gyro: np.ndarray            # (3G,) (p, q, r) of each gyro [rad/s]


class DpSensors:
    """Simulated sensors of a DP computer on a vessel moving in 3 DOF.

    Parameters
    ----------
    levers : (N, 3) array_like
        The suite's accelerometer positions relative to CO [m].
    accelerometer_noise, accelerometer_bias : float
        Standard deviations of the white noise per axis and of each sensor's
        constant bias [m/s^2].
    eta_noise : (3,) array_like
        Position reference and compass noise [m, m, rad] (of the first of each).
    gyro_noise : float
        Rate-gyro noise on r [rad/s] (of the first gyro).
    seed : int
    references : sequence of PositionReference, optional
        Default: one, ``position:1``, with the position noise of ``eta_noise``.
    sample_time : float
        h [s], for the references' latencies and the update periods.
    compasses : sequence of Compass, optional
        Default: one, ``compass:1``, with the heading noise of ``eta_noise``.
    gyros : sequence of Gyro, optional
        Default: one, ``gyro:1``, with ``gyro_noise``.
    """

    def __init__(self, levers, accelerometer_noise, accelerometer_bias, eta_noise, gyro_noise,
                 seed=0, references=None, sample_time=SAMPLE_TIME, compasses=None, gyros=None):
        self._rng = np.random.default_rng(seed)
        levers = np.asarray(levers, dtype=float).reshape(-1, 3)
        bias = self._rng.normal(0.0, accelerometer_bias, levers.shape)
        self.accelerometers = AccelerometerArray(levers, bias=bias,
                                                 noise_std=accelerometer_noise, seed=seed + 1)
        self.eta_noise = np.asarray(eta_noise, dtype=float)
        references = references or (PositionReference("position:1", tuple(self.eta_noise[:2])),)
        self.eta_noise[:2] = references[0].noise
        self.references = PositionReferenceSet(references, sample_time, seed + 2)
        compasses = compasses or (Compass("compass:1", float(self.eta_noise[2])),)
        self.eta_noise[2] = compasses[0].noise
        self.compasses = RedundantSensors(compasses, seed + 3, every=[
            samples_per_reading(compass.period, sample_time) for compass in compasses])
        gyros = gyros or (Gyro("gyro:1", float(gyro_noise)),)
        self.gyro_noise = gyros[0].noise
        self.gyros = RedundantSensors(gyros, seed + 4, noisy=2)       # noise on r only

    def measure(self, eta, nu, nu_dot):
        """Take one sample of the true (eta, nu, nu') [m, rad; m/s, rad/s; m/s^2, rad/s^2]."""
        eta, nu, nu_dot = (np.asarray(value, dtype=float) for value in (eta, nu, nu_dot))
        reading = self.accelerometers.read(np.array([nu_dot[0], nu_dot[1], 0.0]),
                                           np.array([0.0, 0.0, nu_dot[2]]),
                                           np.array([0.0, 0.0, nu[2]]),
                                           np.array([nu[0], nu[1], 0.0]),
                                           np.array([0.0, 0.0, eta[2]]))
        measured = eta + self._rng.normal(0.0, 1.0, 3) * self.eta_noise
        rate = nu[2] + self._rng.normal(0.0, self.gyro_noise)
        return DpMeasurement(reading, self.references.measure(eta[:2], measured[:2]),
                             self.compasses.measure(eta[2], measured[2]),
                             self.gyros.measure((0.0, 0.0, nu[2]), (0.0, 0.0, rate)))
