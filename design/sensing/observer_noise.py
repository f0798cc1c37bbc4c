"""The noise levels the observer of ``aff.design.sensing.observer`` is tuned for.

Apart from the filter itself, so that reading a design file (its [sensors]
table) does not load the filter's matrix exponential.
"""

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ObserverNoise:
    """Noise levels the filter is tuned for (standard deviations)."""

    accelerometer: float = 0.01       # white noise per sensor axis [m/s^2]
    position: float = 0.002           # p_v measurement [m]
    gyro: float = 0.001               # omega measurement [rad/s]
    heading: float = math.radians(0.1)  # compass [rad] (the heading filter's)
    bias_walk: float = 1e-4           # random walk of b_l and b_omega [per sqrt(s)]
