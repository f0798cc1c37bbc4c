"""Logs of vessel motion and thrust, as CSV with a header naming every column and its unit.

A log for the open-loop load estimate of Section V-B reads::

    t [s],u_dot [m/s^2],v_dot [m/s^2],r [deg/s],tau_x [N],tau_y [N],tau_n [N m]
    0.00,0.0012,-0.0003,0.01,25.1,-3.2,4.0
    ...

Required: ``t`` and the measured thrust ``tau_x``, ``tau_y``, ``tau_n`` in
the body frame, the body accelerations, either ``u_dot`` and ``v_dot`` or the
horizontal accelerometer readings ``a_x`` and ``a_y`` near CO (equal to them
for a level vessel at low rates, the assumption of Section V-B), and either
the yaw acceleration ``r_dot`` or the gyro rate ``r`` (then differentiated).
Optional: ``x``, ``y``, ``psi`` (the position and heading, for the plot) and
the true load ``d_x``, ``d_y``, ``d_n`` of a synthetic log. Angles and rates
may be given in deg or rad. Time must increase by at least
``MIN_TIME_STEP`` from row to row. A row with an empty
or non-finite cell is an error naming the row and the column, unless the gap
policy ``hold`` is chosen: then the row is dropped and reported, and the
estimate holds the last good sample across the gap.
"""

import csv
import math
import re

import numpy as np

from aff.models.config import parse_file
from aff.models.errors import ConfigError
from aff.models.file_format import FileFormat, Key, Table

MIN_TIME_STEP = 1e-6
"""Smallest time step [s] between rows: a microsecond, far below any sensor's sample time."""

UNITS = {
    "t": {"s": 1.0},
    "u_dot": {"m/s^2": 1.0}, "v_dot": {"m/s^2": 1.0},
    "a_x": {"m/s^2": 1.0}, "a_y": {"m/s^2": 1.0},
    "r": {"rad/s": 1.0, "deg/s": math.pi / 180.0},
    "r_dot": {"rad/s^2": 1.0, "deg/s^2": math.pi / 180.0},
    "tau_x": {"N": 1.0}, "tau_y": {"N": 1.0}, "tau_n": {"N m": 1.0},
    "d_x": {"N": 1.0}, "d_y": {"N": 1.0}, "d_n": {"N m": 1.0},
    "x": {"m": 1.0}, "y": {"m": 1.0}, "psi": {"rad": 1.0, "deg": math.pi / 180.0},
}
"""The columns a log may hold and the units each may be given in (factor to SI)."""

LIMITS = {"t": 1e10, "u_dot": 1e3, "v_dot": 1e3, "a_x": 1e3, "a_y": 1e3, "r": 50.0,
          "r_dot": 1e4, "tau_x": 1e12, "tau_y": 1e12, "tau_n": 1e12, "d_x": 1e12, "d_y": 1e12,
          "d_n": 1e12, "x": 1e7, "y": 1e7, "psi": 1e6}
"""Largest |value| of each column in SI units (s, m/s^2, rad/s, rad/s^2, N, N m, m, rad): a
time stamp may be a Unix time, a heading unwrapped; beyond these a cell is a corrupted one."""

_COLUMNS = {
    "t": ("required", f"time, increasing by at least {MIN_TIME_STEP:g} s from row to row"),
    "u_dot": ("required, or a_x and a_y", "surge acceleration (body frame)"),
    "v_dot": ("required, or a_x and a_y", "sway acceleration (body frame)"),
    "a_x": ("instead of u_dot and v_dot", "accelerometer reading near CO, x (level vessel)"),
    "a_y": ("instead of u_dot and v_dot", "accelerometer reading near CO, y"),
    "r": ("required without r_dot", "yaw rate (gyro), then differentiated"),
    "r_dot": ("required, or r", "yaw acceleration"),
    "tau_x": ("required", "measured thrust, surge (body frame)"),
    "tau_y": ("required", "measured thrust, sway"),
    "tau_n": ("required", "measured thrust, yaw"),
    "d_x": ("optional", "true load of a synthetic log, surge"),
    "d_y": ("optional", "true load, sway"), "d_n": ("optional", "true load, yaw"),
    "x": ("optional", "position, NED x (for the plot)"), "y": ("optional", "position, NED y"),
    "psi": ("optional", "heading")}
"""When each column is needed, and what it holds."""

MOTION_LOG_FORMAT = FileFormat("motion log", (
    "A CSV log of motion and thrust: `aff estimate FILE` (`models/sensors/motion_log.py`). "
    "The header names each column and its unit, `name [unit]`; a row with an empty or "
    "non-finite cell is an error naming the row and the column (`--gaps hold` drops it)."), (
    Table("columns", "The columns, in any order.", tuple(
        Key(name, "number", " or ".join(units), needed, f"|value| at most {LIMITS[name]:g} "
            "in SI units", meaning, (-LIMITS[name], LIMITS[name]))
        for name, units in UNITS.items() for needed, meaning in (_COLUMNS[name],))),
))
"""The motion log, column by column (``aff.models.file_format``)."""

HEADER = ("t [s]", "u_dot [m/s^2]", "v_dot [m/s^2]", "r [deg/s]", "tau_x [N]", "tau_y [N]",
          "tau_n [N m]", "x [m]", "y [m]", "psi [deg]", "d_x [N]", "d_y [N]", "d_n [N m]")
"""The header of the synthetic logs this workbench writes."""

_CELL = re.compile(r"^\s*([A-Za-z_]+)\s*\[([^\]]+)\]\s*$")


def _columns(header, path):
    """Column name -> (index, factor to SI) from the header row."""
    columns = {}
    for index, cell in enumerate(header):
        match = _CELL.match(cell)
        if not match:
            raise ConfigError(f"{path}: line 1, column {index + 1}: expected 'name [unit]', "
                              f"got {cell!r}")
        name, unit = match.group(1), match.group(2).strip()
        if name not in UNITS:
            raise ConfigError(f"{path}: line 1: unknown column {name!r}; known: "
                              f"{', '.join(UNITS)}")
        if unit not in UNITS[name]:
            raise ConfigError(f"{path}: line 1: column {name}: unit {unit!r}; expected "
                              f"{' or '.join(UNITS[name])}")
        if name in columns:
            raise ConfigError(f"{path}: line 1: column {name} appears twice")
        columns[name] = (index, UNITS[name][unit])
    for group in (("t",), ("tau_x", "tau_y", "tau_n")):
        for name in group:
            if name not in columns:
                raise ConfigError(f"{path}: missing column {name!r} (found {', '.join(columns)})")
    for options in ((("u_dot", "v_dot"), ("a_x", "a_y")), (("r_dot",), ("r",))):
        if not any(all(name in columns for name in option) for option in options):
            wanted = " or ".join("+".join(option) for option in options)
            raise ConfigError(f"{path}: missing columns: expected {wanted} "
                              f"(found {', '.join(columns)})")
    return columns


def read_motion_log(path, gaps="error"):
    """Read a log (see the module docstring) into SI units.

    Parameters
    ----------
    path : str or Path
    gaps : {"error", "hold"}
        What a row with an empty or non-finite cell means.

    Returns
    -------
    dict
        Column name -> (n,) array in SI units, and ``dropped_rows``: the file
        line numbers of rows dropped under ``hold``.

    Raises
    ------
    ConfigError
        Naming the line and the column of what is wrong.
    """
    rows = parse_file(path, "CSV", lambda text: list(csv.reader(text.splitlines())))
    if not rows:
        raise ConfigError(f"{path}: empty log")
    columns = _columns(rows[0], path)
    values = {name: [] for name in columns}
    dropped = []
    for number, row in enumerate(rows[1:], start=2):
        if not row or all(not cell.strip() for cell in row):
            continue
        if len(row) != len(rows[0]):
            raise ConfigError(f"{path}: line {number}: expected {len(rows[0])} columns, got "
                              f"{len(row)}")
        parsed, bad = {}, None
        for name, (index, factor) in columns.items():
            try:
                value = float(row[index]) * factor
            except ValueError:
                value = math.nan
            if not math.isfinite(value) and bad is None:
                bad = name
            parsed[name] = value
        if bad is None:
            absurd = next((name for name, value in parsed.items() if abs(value) > LIMITS[name]),
                          None)
            if absurd is not None:
                raise ConfigError(f"{path}: line {number}: column {absurd}: "
                                  f"{row[columns[absurd][0]].strip()} is beyond "
                                  f"{LIMITS[absurd]:g} in SI units (a corrupted cell?)")
        if bad is not None:
            if gaps == "hold" and bad != "t":
                dropped.append(number)
                continue
            raise ConfigError(f"{path}: line {number}: column {bad}: expected a finite number, "
                              f"got {row[columns[bad][0]]!r}"
                              + ("" if bad == "t" else " (or use the gap policy 'hold')"))
        if values["t"] and parsed["t"] <= values["t"][-1]:
            raise ConfigError(f"{path}: line {number}: time {parsed['t']:g} s does not "
                              f"increase (previous {values['t'][-1]:g} s)")
        if values["t"] and parsed["t"] - values["t"][-1] < MIN_TIME_STEP:
            raise ConfigError(f"{path}: line {number}: time step "
                              f"{parsed['t'] - values['t'][-1]:g} s; expected at least "
                              f"{MIN_TIME_STEP:g} s")
        for name, value in parsed.items():
            values[name].append(value)
    if len(values["t"]) < 2:
        raise ConfigError(f"{path}: expected at least two rows of data")
    log = {name: np.asarray(column) for name, column in values.items()}
    log["dropped_rows"] = dropped
    return log


def motion_log_text(table):
    """The CSV text of a table (column name -> array, SI units) under :data:`HEADER`."""
    names = [_CELL.match(cell).group(1) for cell in HEADER]
    factors = [UNITS[name][_CELL.match(cell).group(2)] for name, cell in zip(names, HEADER)]
    lines = [",".join(HEADER)]
    for k in range(len(table["t"])):
        lines.append(",".join(f"{table[name][k] / factor:.9g}"
                              for name, factor in zip(names, factors)))
    return "\n".join(lines) + "\n"
