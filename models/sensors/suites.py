"""Accelerometer suites: named sensor positions, from a preset or a TOML file.

A suite file reads::

    name = "my vessel"            # optional
    description = "..."           # optional

    [[sensor]]
    name = "bow"
    position = [3.0, 0.0, 0.3]    # m, body frame (x fwd, y stb, z down), relative to CO
    note = "..."                  # optional

The presets ``gunnerus`` (Table 1) and ``ads`` (Table 6) are such files,
shipped in ``models/sensors/suites/``.
"""

from dataclasses import dataclass

import numpy as np

from aff.models.config import check_keys, finite_vector, load_named_or_file
from aff.models.errors import ConfigError
from aff.models.file_format import REQUIRED, FileFormat, Key, Table
from aff.models.sensors.suite_presets import PRESET_DIR

MAX_LEVER_ARM = 1000.0
"""Largest lever-arm coordinate accepted [m]: well beyond any hull, far below overflow."""

SUITE_FORMAT = FileFormat("suite", (
    "An accelerometer suite: `aff sensors check FILE`, or a design's `[sensors] suite` "
    "(`models/sensors/suites.py`; presets in `models/sensors/suites/`)."), (
    Table("", "The suite.", (
        Key("name", "string", "-", "the file's path", "any", "what reports call it"),
        Key("description", "string", "-", '""', "any", "a line about it"),
        Key("sensor", "array of tables", "-", REQUIRED, "at least one", "the accelerometers"))),
    Table("[[sensor]]", "One triaxial accelerometer, aligned with the body axes.", (
        Key("name", "string", "-", '"sensor K", K from 1', "non-empty, each once",
            "what faults and reports name it by"),
        Key("position", "[3 floats]", "m", REQUIRED,
            f"each entry at most {MAX_LEVER_ARM:g} in size",
            "lever arm l from CO, body frame (x forward, y starboard, z down)",
            (-MAX_LEVER_ARM, MAX_LEVER_ARM)),
        Key("note", "string", "-", '""', "any", "a remark (the mounting, say)"))),
))
"""The suite file, table by table (``aff.models.file_format``)."""


@dataclass(frozen=True)
class Sensor:
    """One triaxial accelerometer, aligned with the body axes."""

    name: str
    position: tuple  # (x, y, z) lever arm l from CO in the body frame [m]


@dataclass(frozen=True)
class SensorSuite:
    """A named set of accelerometers."""

    name: str
    description: str
    sensors: tuple  # of Sensor

    @property
    def levers(self):
        """(N, 3) ndarray of lever arms l_i [m], in the order of the file."""
        return np.array([sensor.position for sensor in self.sensors], dtype=float).reshape(-1, 3)


def suite_from_dict(document, source):
    """Build a :class:`SensorSuite` from a parsed suite document.

    Parameters
    ----------
    document : dict
        As parsed from TOML.
    source : str
        What to call the document in messages (its path or preset name).

    Raises
    ------
    ConfigError
        For unknown keys, missing or malformed positions, non-finite numbers
        and repeated sensor names.
    """
    check_keys(document, SUITE_FORMAT.allowed(""), source, required=SUITE_FORMAT.required(""))
    entries = document["sensor"]
    if not isinstance(entries, list) or not entries:
        raise ConfigError(f"{source}: 'sensor' must be a non-empty array of tables ([[sensor]])")
    sensors = []
    for index, entry in enumerate(entries, start=1):
        where = f"{source}: sensor {index}"
        check_keys(entry, SUITE_FORMAT.allowed("[[sensor]]"), where,
                   required=SUITE_FORMAT.required("[[sensor]]"))
        name = entry.get("name", f"sensor {index}")
        if not isinstance(name, str) or not name:
            raise ConfigError(f"{where}: name must be a non-empty string, got {name!r}")
        where = f"{source}: sensor '{name}'"
        if any(sensor.name == name for sensor in sensors):
            raise ConfigError(f"{where}: name used twice; sensor names must be unique")
        if not isinstance(entry.get("note", ""), str):
            raise ConfigError(f"{where}: note must be a string")
        position = finite_vector(entry["position"], 3, f"{where}: position", "x, y, z in m")
        if max(abs(c) for c in position) > MAX_LEVER_ARM:
            raise ConfigError(f"{where}: position {list(position)} lies more than "
                              f"{MAX_LEVER_ARM:g} m from CO; expected a lever arm on the hull")
        sensors.append(Sensor(name, position))
    for key in ("name", "description"):
        if not isinstance(document.get(key, ""), str):
            raise ConfigError(f"{source}: {key} must be a string")
    return SensorSuite(document.get("name", source), document.get("description", ""),
                       tuple(sensors))


def load_suite(spec, relative_to=None):
    """Load a suite by preset name or from a TOML file.

    Parameters
    ----------
    spec : str or Path
        A preset name (see :func:`preset_names`) or the path of a suite file.
    relative_to : Path, optional
        The folder of the file that names the suite, against which a
        relative path is resolved (default: the working directory).

    Raises
    ------
    ConfigError
        If ``spec`` is neither a preset nor a readable, valid suite file.
    """
    return load_named_or_file(spec, PRESET_DIR, "suite", "presets", suite_from_dict,
                              relative_to)
