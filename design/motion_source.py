"""Where a controller's motion estimate comes from: the interface, and a stand-in source.

The AFF laws need eta, nu and the dynamic acceleration nu' (Section IV-B).
A source hands them over as a :class:`MotionEstimate` once per sample.
:class:`ObserverSource` is the real one: the LTV observer of Section III-C
on the design's accelerometer suite. :class:`NoisyDelayedTruth` is the
idealised one: the true motion with white measurement noise, and nu' one
sample late, as an accelerometer-based estimate would arrive; it is what the
sampled-loop noise model of ``design.sampled_loop`` describes exactly, and
what the nPID baseline (which uses eta alone) gets.
"""

from dataclasses import dataclass

import numpy as np

from design.observer import AccelerationObserver, ObserverNoise
from models.accelerometers import GRAVITY, AccelerometerArray
from models.kinematics import rotation_yaw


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

    def estimate(self, eta, nu, nu_dot):
        """Measure the true (eta, nu, nu') of this sample; return the estimate a controller sees.

        The returned ``nu_dot`` is the previous sample's (NaN at the first).
        """
        estimate = MotionEstimate(self._noisy(eta, self.eta_noise),
                                  self._noisy(nu, self.nu_noise), self._previous_nu_dot)
        self._previous_nu_dot = self._noisy(nu_dot, self.nu_dot_noise)
        return estimate

    def _noisy(self, value, std):
        return np.asarray(value, dtype=float) + self._rng.normal(0.0, 1.0, 3) * std


REBASE_DISTANCE = 1.0
"""How far [m] the vessel may move from the observer's local origin before it moves too."""


class ObserverSource:
    """The observer of Section III-C on simulated accelerometers, position reference and gyro.

    The 3-DOF motion is read as a level 6-DOF one (no heave, roll or pitch):
    the accelerometers of the suite (``models.accelerometers``: gravity,
    a constant bias per sensor, white noise) see v' = (u', v', 0),
    omega = (0, 0, r) and alpha = (0, 0, r'); the position reference gives
    (x, y) and the compass psi with white noise, the gyro r with white noise.
    The LTV Kalman filter (``design.observer``) turns them into eta, nu and
    nu' = (u', v', r'); eta's heading is the compass reading, and nu' is
    handed over one sample late, as the AFF controller pairs it with the
    thrust of that sample.

    Before the first sample the observer runs ``warmup`` seconds on the
    vessel at rest in its first pose, as it would before DP is engaged, so
    that the collective bias b_l + g has settled when the controller starts.

    Positions are taken from a local origin near the vessel, not from the
    NED origin: p_v = R(psi)^T p rotates with the measured heading, so
    compass noise would enter as |p| times itself, and gyro noise through
    S(p_v) as well. The origin starts at the first fix and moves to the
    estimated position whenever the vessel is more than ``REBASE_DISTANCE``
    from it (the state's p_v shifts with it), so |p| stays within a metre.

    Parameters
    ----------
    levers : (N, 3) array_like
        The suite's accelerometer positions [m].
    sample_time : float
        h [s].
    accelerometer_noise, accelerometer_bias : float
        Standard deviations of the white noise per axis and of each sensor's
        constant bias [m/s^2].
    eta_noise : (3,) array_like
        Position reference and compass noise [m, m, rad].
    gyro_noise : float
        Rate-gyro noise [rad/s].
    seed : int
    warmup : float
        Observer run time at rest before the first sample [s].
    """

    def __init__(self, levers, sample_time, accelerometer_noise, accelerometer_bias, eta_noise,
                 gyro_noise, seed=0, warmup=30.0):
        self._rng = np.random.default_rng(seed)
        levers = np.asarray(levers, dtype=float).reshape(-1, 3)
        bias = self._rng.normal(0.0, accelerometer_bias, levers.shape)
        self.sensors = AccelerometerArray(levers, bias=bias, noise_std=accelerometer_noise,
                                          seed=seed + 1)
        self.levers, self.h = levers, float(sample_time)
        self.eta_noise, self.gyro_noise = np.asarray(eta_noise, dtype=float), float(gyro_noise)
        self.noise = ObserverNoise(accelerometer=max(accelerometer_noise, 1e-6),
                                   position=max(float(self.eta_noise[:2].max()), 1e-6),
                                   gyro=max(self.gyro_noise, 1e-7))
        self.observer, self.warmup = None, float(warmup)
        self._origin = None
        self._previous_nu_dot = np.full(3, np.nan)

    def estimate(self, eta, nu, nu_dot):
        """Measure this sample's true (eta, nu, nu'); return the observer's estimate."""
        eta, nu, nu_dot = (np.asarray(value, dtype=float) for value in (eta, nu, nu_dot))
        if self.observer is None:
            self._start(eta)
        return self._measure(eta, nu, nu_dot)

    def _start(self, eta):
        """Create the observer at the first position fix and run it at rest for ``warmup``."""
        measured = eta + self._rng.normal(0.0, 1.0, 3) * self.eta_noise
        self._origin = measured[:2].copy()
        state = np.zeros(18)
        state[9:12] = (0.0, 0.0, -GRAVITY)
        self.observer = AccelerationObserver(self.levers, self.h, self.noise, state=state)
        at_rest = np.array([eta[0], eta[1], eta[2]])
        for _ in range(int(round(self.warmup / self.h))):
            self._measure(at_rest, np.zeros(3), np.zeros(3))
        self._previous_nu_dot = np.full(3, np.nan)

    def _measure(self, eta, nu, nu_dot):
        attitude = np.array([0.0, 0.0, eta[2]])
        reading = self.sensors.read(np.array([nu_dot[0], nu_dot[1], 0.0]),
                                    np.array([0.0, 0.0, nu_dot[2]]),
                                    np.array([0.0, 0.0, nu[2]]),
                                    np.array([nu[0], nu[1], 0.0]), attitude)
        measured = eta + self._rng.normal(0.0, 1.0, 3) * self.eta_noise
        rate = nu[2] + self._rng.normal(0.0, self.gyro_noise)
        rotation = np.asarray(rotation_yaw(measured[2]))
        local = np.append(measured[:2] - self._origin, 0.0)
        estimate = self.observer.step(reading, rotation.T @ local, np.array([0.0, 0.0, rate]))
        position = (rotation @ estimate.p_v)[:2]
        if np.linalg.norm(position) > REBASE_DISTANCE:
            self.observer.x[0:3] -= rotation.T @ np.append(position, 0.0)
            self._origin = self._origin + position
            position = np.zeros(2)
        position = self._origin + position
        motion = MotionEstimate(np.array([position[0], position[1], measured[2]]),
                                np.array([estimate.v[0], estimate.v[1], rate]),
                                self._previous_nu_dot)
        self._previous_nu_dot = np.array([estimate.v_dot[0], estimate.v_dot[1],
                                          estimate.alpha[2]])
        return motion
