"""Rate gyros of a DP vessel: several independent readings of the angular rate omega.

DP class 2 and 3 vessels carry two or three rate sensors (gyros, or the rate
outputs of motion reference units), so that the DP computer can vote among
them on every axis: the roll and pitch rates have no second source in a
3-DOF model, and only a second and a third gyro can outvote one that drifts
there. Each gyro reads omega = (0, 0, r) of the level 3-DOF motion with its
own white noise on r; the second and later draw theirs from their own
generator (``aff.models.sensors.redundancy``).
"""

from dataclasses import dataclass

MAX_GYROS = 3
"""The most rate gyros a DP computer reads (the slots compiled into its step)."""


@dataclass(frozen=True)
class Gyro:
    """One rate gyro.

    Attributes
    ----------
    name : str
        ``gyro:K`` by default (K from 1, in the scenario's order); the name a
        fault's ``sensor`` gives.
    noise : float
        Standard deviation of the white noise on its yaw rate [rad/s].
    """

    name: str
    noise: float

