"""Disturbance signals d(t): the default profile of increasing severity, and user data.

The analysis of Section I-A assumes d bounded and absolutely continuous with
|d'(t)| <= d_m; both signals here satisfy that (the default is built from
raised-cosine ramps and sine bursts that start at zero; a CSV is interpolated
linearly).
"""

import csv
import math
import re

import numpy as np

from aff.models.config import parse_file
from aff.models.errors import ConfigError
from aff.models.file_format import FileFormat, Key, Table
from aff.models.scalar.severity import SEVERITY_EVENTS


def _raised_cosine(t, start, duration):
    """0 before ``start``, 1 after ``start + duration``, C^1 in between."""
    s = np.clip((t - start) / duration, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(math.pi * s)


def increasing_severity(t, events=SEVERITY_EVENTS):
    """The default disturbance of the motivating example [N].

    A sum of episodes (:data:`SEVERITY_EVENTS`): at each onset the mean load
    moves by ``level`` along a raised-cosine ramp and a sine oscillation of
    growing amplitude and frequency sets in, so ramps get steeper and the
    load livelier from one episode to the next, as in Figure 2.

    Parameters
    ----------
    t : float or ndarray
        Time [s].
    """
    t = np.asarray(t, dtype=float)
    d = np.zeros_like(t)
    for event in events:
        d = d + event.level * _raised_cosine(t, event.start, event.ramp)
        active = t >= event.start
        d = d + np.where(active, event.amplitude
                         * np.sin(2.0 * math.pi * event.frequency * (t - event.start)), 0.0)
    return d


class SampledDisturbance:
    """A disturbance given as samples (t_i, d_i), linearly interpolated.

    Parameters
    ----------
    times, values : (n,) array_like
        Strictly increasing times [s] and loads [N], n >= 2, all finite.
    """

    def __init__(self, times, values):
        self.times = np.asarray(times, dtype=float)
        self.values = np.asarray(values, dtype=float)
        if self.times.size < 2:
            raise ConfigError(f"disturbance: {self.times.size} sample(s); expected at least 2")
        if not (np.all(np.isfinite(self.times)) and np.all(np.isfinite(self.values))):
            raise ConfigError("disturbance: times and values must be finite numbers")
        if np.any(np.diff(self.times) <= 0.0):
            row = int(np.argmax(np.diff(self.times) <= 0.0)) + 2
            raise ConfigError(f"disturbance: t must increase strictly (sample {row})")

    def __call__(self, t):
        """d(t) [N], held at the end values outside the sampled span."""
        return np.interp(t, self.times, self.values)


HEADER_UNITS = ({"s": 1.0, "ms": 1e-3, "min": 60.0, "h": 3600.0},
                {"N": 1.0, "kN": 1e3, "MN": 1e6})
"""The units a CSV header may give t and d in (factor to s and N)."""

DISTURBANCE_FORMAT = FileFormat("disturbance series", (
    "A load d(t) for the scalar example: `aff example scalar --disturbance FILE` "
    "(`models/scalar/disturbances.py`), interpolated linearly. Two columns; an optional "
    "header names their units (`t [min],d [kN]`)."), (
    Table("columns", "The columns, in this order.", tuple(
        Key(name, "number", " or ".join(units), "required", allowed, meaning)
        for name, units, allowed, meaning in zip(
            ("t", "d"), HEADER_UNITS, ("finite, increasing strictly; at least 2 rows",
                                       "finite"), ("time", "the load")))),
))
"""The disturbance CSV, column by column (``aff.models.file_format``)."""

_HEADER_CELL = re.compile(r"^\s*([^\[\]]*?)\s*(?:\[([^\]]*)\])?\s*$")


def _header_factors(row, path):
    """(factor of t, factor of d) of a header row: a cell ``name [unit]`` is in that unit
    (``HEADER_UNITS``), a cell without a unit in s or N."""
    factors = []
    for column, (cell, units) in enumerate(zip(row, HEADER_UNITS), start=1):
        match = _HEADER_CELL.match(cell)
        unit = match.group(2) if match else None
        if match is None or (unit is not None and unit.strip() not in units):
            raise ConfigError(f"{path}: line 1, column {column}: unit of {cell.strip()!r}: "
                              f"expected {', '.join(units)} (or none: {next(iter(units))})")
        factors.append(1.0 if unit is None else units[unit.strip()])
    return factors


def read_disturbance_csv(path):
    """Read a ``t,d`` CSV file: t in s and d in N, or in the units its header names.

    The header is optional; ``t [min],d [kN]`` gives t in minutes and d in
    kilonewtons (``HEADER_UNITS``), converted to s and N.

    Raises
    ------
    ConfigError
        Naming the line of a malformed row, the header's column of a unit not
        known, or the file if it cannot be read.
    """
    rows = parse_file(path, "CSV", lambda text: list(csv.reader(text.splitlines())))
    times, values = [], []
    factors = (1.0, 1.0)
    for number, row in enumerate(rows, start=1):
        if not row or all(not cell.strip() for cell in row):
            continue
        if len(row) != 2:
            raise ConfigError(f"{path}: line {number}: expected 2 columns (t, d), got {len(row)}")
        try:
            t, d = float(row[0]), float(row[1])
        except ValueError:
            if number == 1 and not times:
                factors = _header_factors(row, path)       # a header such as "t [s],d [N]"
                continue
            raise ConfigError(f"{path}: line {number}: expected numbers, got {row}") from None
        if not (math.isfinite(t) and math.isfinite(d)):
            raise ConfigError(f"{path}: line {number}: t and d must be finite, got {row}")
        times.append(t * factors[0])
        values.append(d * factors[1])
    try:
        return SampledDisturbance(times, values)
    except ConfigError as error:
        raise ConfigError(f"{path}: {error}") from None
