"""Sensor faults injected into a run: drop-out, freeze, bias, drift, noise, wild point, jump.

A fault acts on one signal of what the DP computer receives (a
``aff.models.sensors.dp_sensors.DpMeasurement``, or the eta of a
``aff.design.sensing.motion_source.MotionEstimate``) while it is active, from
``start`` for ``duration`` seconds:

- ``dropout``: the signal reads NaN;
- ``stuck``: it repeats the value it had when the fault began;
- ``bias`` and ``jump``: ``magnitude`` is added (a jump is what a position
  reference calls it);
- ``drift``: ``magnitude`` per second is added, from zero at ``start``;
- ``noise``: white noise of standard deviation ``magnitude`` is added;
- ``spike``: ``magnitude`` is added at the first active sample only (a wild
  point).

Signals (``SIGNAL_SIZES``): ``accelerometer:NAME`` (one sensor of the suite,
3 axes, m/s^2), ``gyro:NAME`` (one rate gyro, 3 axes, rad/s), ``compass:NAME``
(one compass, rad) and
``position:NAME`` (one position reference, NED x, y, m; ``position:1`` by
default; ``gyro:1`` and ``compass:1`` likewise, and ``gyro`` and ``compass``
alone name the first). Magnitudes are in those SI units here; the
scenario file gives the gyro in deg/s and the compass in deg.
"""

import math
from dataclasses import dataclass, replace

import numpy as np

FAULT_KINDS = ("dropout", "stuck", "bias", "drift", "noise", "spike", "jump")
"""The fault kinds, as a scenario names them."""

MAGNITUDE_FREE = ("dropout", "stuck")
"""Kinds that take no magnitude."""

SIGNAL_SIZES = {"accelerometer": 3, "gyro": 3, "compass": 1, "position": 2}
"""Entries of each kind of signal."""


@dataclass(frozen=True)
class SensorFault:
    """One fault of one signal.

    Attributes
    ----------
    sensor : str
        ``accelerometer:NAME``, ``gyro:NAME``, ``compass:NAME`` (``gyro`` and
        ``compass``: the first of each) or ``position:NAME``.
    kind : str
        One of ``FAULT_KINDS``.
    start : float
        When it begins [s of the run].
    duration : float
        How long it lasts [s]; inf: to the end.
    magnitude : tuple of float
        Per entry of the signal, in its SI unit (per second for a drift, a
        standard deviation for noise); empty for a drop-out or a freeze.
    """

    sensor: str
    kind: str
    start: float
    duration: float = math.inf
    magnitude: tuple = ()

    @property
    def signal(self):
        """The kind of signal: accelerometer, gyro, compass or position."""
        return self.sensor.split(":")[0]

    def active(self, t):
        """Whether the fault acts at time t [s]."""
        return self.start <= t < self.start + self.duration


class FaultInjector:
    """Applies a run's faults to each sample's measurement.

    Parameters
    ----------
    faults : sequence of SensorFault
    accelerometers : sequence of str
        The names of the suite's sensors, in the order of the stacked readings.
    sample_time : float
        h [s]: a spike lasts one sample.
    seed : int
        Of the fault noise.
    references : sequence of str
        The names of the position references, in the order of the stacked fixes.
    compasses, gyros : sequence of str
        The names of the compasses and of the gyros, in the order of their readings.
    """

    def __init__(self, faults, accelerometers=(), sample_time=0.02, seed=0,
                 references=("position:1",), compasses=("compass:1",), gyros=("gyro:1",)):
        self.faults = tuple(faults)
        self._names = list(accelerometers)
        self._references = list(references)
        self._compasses = list(compasses)
        self._gyros = list(gyros)
        self._h = sample_time
        self._rng = np.random.default_rng(seed)
        self._frozen = {}

    def apply(self, measurement, t):
        """The measurement at time t [s] as the faults active then leave it."""
        for index, fault in enumerate(self.faults):
            if not fault.active(t):
                continue
            value = self._read(measurement, fault)
            if fault.kind == "dropout":
                value = np.full_like(value, np.nan)
            elif fault.kind == "stuck":
                value = self._frozen.setdefault(index, value.copy())
            elif fault.kind in ("bias", "jump"):
                value = value + fault.magnitude
            elif fault.kind == "drift":
                value = value + np.asarray(fault.magnitude) * (t - fault.start)
            elif fault.kind == "noise":
                value = value + self._rng.normal(0.0, 1.0, value.size) * fault.magnitude
            elif t < fault.start + self._h * (1.0 - 1e-9):           # spike: its first sample
                value = value + fault.magnitude
            measurement = self._write(measurement, fault, value)
        return measurement

    def _location(self, measurement, fault):
        """(field, entries) of the fault's signal in this kind of measurement."""
        if not hasattr(measurement, "accelerations"):          # a MotionEstimate: eta only
            return "eta", slice(2, 3) if fault.signal == "compass" else slice(0, 2)
        if fault.signal == "accelerometer":
            i = self._names.index(fault.sensor.split(":", 1)[1])
            return "accelerations", slice(3 * i, 3 * i + 3)
        if fault.signal == "position":
            k = self._references.index(fault.sensor)
            return "position", slice(2 * k, 2 * k + 2)
        if fault.signal == "compass":
            k = 0 if fault.sensor == "compass" else self._compasses.index(fault.sensor)
            return "heading", slice(k, k + 1)
        k = 0 if fault.sensor == "gyro" else self._gyros.index(fault.sensor)
        return "gyro", slice(3 * k, 3 * k + 3)

    def _read(self, measurement, fault):
        field, entries = self._location(measurement, fault)
        return np.atleast_1d(np.array(getattr(measurement, field), dtype=float))[entries]

    def _write(self, measurement, fault, value):
        field, entries = self._location(measurement, fault)
        whole = np.atleast_1d(np.array(getattr(measurement, field), dtype=float))
        whole[entries] = value
        return replace(measurement, **{field: whole})
