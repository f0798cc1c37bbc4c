"""A placement problem for ``aff sensors place``, from TOML.

A problem file reads::

    name = "my-hull"                  # optional
    sensors = 4                       # N >= 4 triaxial accelerometers
    criterion = "a-optimal"           # "a-optimal" | "d-optimal" | "condition"
    min_spacing = 0.5                 # [m]
    noise_std = 0.01                  # [m/s^2], per axis
    weights = [1, 1, 0.01, ...]       # optional, a-optimal: 12 weights on z (QUANTITIES)
    fault_tolerant = false            # optional, N > 4: the worst over one sensor lost
    starts = 12                       # optional: random starts of IPOPT
    seed = 0                          # optional
    baseline = "ads"                  # optional: a suite preset or file (beside this one)

    [[region]]                        # one box for all sensors, or one per sensor
    lower = [-3.0, -0.6, -0.3]        # [m], body frame relative to CO
    upper = [3.0, 0.6, 0.4]

Shipped problems live in ``design/sensing/placements/``.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aff.design.sensing.placement import CRITERIA, DP_WEIGHTS, PlacementProblem
from aff.models.config import (bounded_float, check_keys, entries_at_most, finite_vector,
                               load_named_or_file, positive_float, whole_number)
from aff.models.errors import ConfigError
from aff.models.file_format import REQUIRED, FileFormat, Key, Table
from aff.models.sensors.accelerometers import QUANTITIES
from aff.models.sensors.suites import MAX_LEVER_ARM, load_suite

PLACEMENT_DIR = Path(__file__).parent / "placements"

MAX_NOISE_STD = 10.0
"""Largest accelerometer noise [m/s^2] a problem may state: a g of noise is no sensor."""

MAX_SENSORS, MAX_STARTS = 32, 200
"""Most sensors a problem places, and most random starts of IPOPT."""

PLACEMENT_FORMAT = FileFormat("placement", (
    "A sensor placement problem: `aff sensors place FILE` (`design/sensing/placement_file.py`; "
    "shipped problems in `design/sensing/placements/`)."), (
    Table("", "The problem.", (
        Key("name", "string", "-", "the file's stem", "any", "what reports call it"),
        Key("sensors", "int", "-", REQUIRED, f"4 to {MAX_SENSORS}",
            "N, the triaxial accelerometers to place", (4, MAX_SENSORS)),
        Key("criterion", "string", "-", REQUIRED, ", ".join(f'"{c}"' for c in CRITERIA),
            "what the placement optimises (the conditioning of G(l_c))"),
        Key("min_spacing", "float", "m", REQUIRED, f"0 to {MAX_LEVER_ARM:g}",
            "least distance between two sensors", (0.0, MAX_LEVER_ARM)),
        Key("noise_std", "float", "m/s^2", REQUIRED, f"> 0, at most {MAX_NOISE_STD:g}",
            "each sensor's noise per axis", (0.0, MAX_NOISE_STD)),
        Key("weights", "[12 floats]", "-", "the DP weights", ">= 0, not all zero; a-optimal "
            "only", "weights of the a-optimal criterion on z: " + ", ".join(QUANTITIES)),
        Key("fault_tolerant", "bool", "-", "false", "true needs at least 5 sensors",
            "optimise the worst case over one sensor lost"),
        Key("starts", "int", "-", "12", f"1 to {MAX_STARTS}", "random starts of IPOPT",
            (1, MAX_STARTS)),
        Key("seed", "int", "-", "0", "0 to 2^31 - 1", "seeds the starts", (0, 2 ** 31 - 1)),
        Key("baseline", "string", "-", "none", "a suite preset or file (found beside this "
            "file)", "a suite to compare the placement with"),
        Key("region", "array of tables", "-", REQUIRED, "one, or one per sensor",
            "where the sensors may go"))),
    Table("[[region]]", "A box in the body frame (relative to CO).", (
        Key("lower", "[3 floats]", "m", REQUIRED, f"each entry at most {MAX_LEVER_ARM:g} in "
            "size, below upper", "the box's lower corner", (-MAX_LEVER_ARM, MAX_LEVER_ARM)),
        Key("upper", "[3 floats]", "m", REQUIRED, "the same, above lower",
            "the box's upper corner", (-MAX_LEVER_ARM, MAX_LEVER_ARM)))),
))
"""The placement file, table by table (``aff.models.file_format``)."""


@dataclass(frozen=True)
class PlacementFile:
    """A parsed problem: its name, the :class:`PlacementProblem` and the baseline named in it."""

    name: str
    problem: PlacementProblem
    baseline: object = None     # aff.models.sensors.suites.SensorSuite to compare with, or None


def _regions(tables, sensors, source):
    if not isinstance(tables, list) or not tables:
        raise ConfigError(f"{source}: [[region]]: expected at least one box")
    if len(tables) not in (1, sensors):
        raise ConfigError(f"{source}: [[region]]: expected one box for all sensors or one per "
                          f"sensor ({sensors}), got {len(tables)}")
    lower, upper = [], []
    for index, table in enumerate(tables):
        where = f"{source}: [[region]] {index + 1}"
        if not isinstance(table, dict):
            raise ConfigError(f"{where}: expected a table with lower and upper")
        check_keys(table, PLACEMENT_FORMAT.allowed("[[region]]"), where,
                   required=PLACEMENT_FORMAT.required("[[region]]"))
        low, high = (np.asarray(entries_at_most(
            finite_vector(table[side], 3, f"{where} {side}", "x, y, z in m"), f"{where} {side}",
            MAX_LEVER_ARM, "m")) for side in ("lower", "upper"))
        if np.any(high <= low):
            raise ConfigError(f"{where}: expected upper > lower in every axis, got lower "
                              f"{low.tolist()} and upper {high.tolist()}")
        lower.append(low)
        upper.append(high)
    if len(tables) == 1:
        lower, upper = lower * sensors, upper * sensors
    return np.array(lower), np.array(upper)


def placement_from_dict(document, source):
    """Validate a parsed problem document.

    Raises
    ------
    ConfigError
        Naming the field and the reason.
    """
    check_keys(document, PLACEMENT_FORMAT.allowed(""), source,
               required=PLACEMENT_FORMAT.required(""))
    sensors = whole_number(document["sensors"], f"{source}: sensors", 4, MAX_SENSORS)
    criterion = document["criterion"]
    if criterion not in CRITERIA:
        raise ConfigError(f"{source}: criterion: unknown {criterion!r}; allowed: "
                          f"{', '.join(CRITERIA)}")
    spacing = bounded_float(document["min_spacing"], f"{source}: min_spacing", "m", 0.0,
                            MAX_LEVER_ARM)
    weights = DP_WEIGHTS
    if "weights" in document:
        if criterion != "a-optimal":
            raise ConfigError(f"{source}: weights: only for the a-optimal criterion")
        weights = finite_vector(document["weights"], 12, f"{source}: weights",
                                ", ".join(QUANTITIES))
        if min(weights) < 0.0 or max(weights) <= 0.0:
            raise ConfigError(f"{source}: weights: expected entries >= 0, not all zero")
    fault_tolerant = document.get("fault_tolerant", False)
    if not isinstance(fault_tolerant, bool):
        raise ConfigError(f"{source}: fault_tolerant: expected true or false")
    if fault_tolerant and sensors < 5:
        raise ConfigError(f"{source}: fault_tolerant: needs at least 5 sensors (4 remain after "
                          f"one is lost), got {sensors}")
    baseline = document.get("baseline")
    if baseline is not None and not isinstance(baseline, str):
        raise ConfigError(f"{source}: baseline: expected a suite name or file")
    if baseline is not None:                 # read now, beside this file: refused before IPOPT
        try:
            baseline = load_suite(baseline, relative_to=Path(source).parent)
        except ConfigError as error:
            raise ConfigError(f"{source}: baseline: {error}") from None
    lower, upper = _regions(document["region"], sensors, source)
    problem = PlacementProblem(
        sensors, lower, upper, spacing,
        positive_float(document["noise_std"], f"{source}: noise_std", "m/s^2", MAX_NOISE_STD),
        criterion,
        tuple(weights), fault_tolerant,
        whole_number(document.get("starts", 12), f"{source}: starts", 1, MAX_STARTS),
        whole_number(document.get("seed", 0), f"{source}: seed", 0, 2 ** 31 - 1))
    name = document.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise ConfigError(f"{source}: name must be a string")
    return PlacementFile(name, problem, baseline)


def load_placement(spec):
    """Load a shipped placement problem by name or a problem TOML file."""
    return load_named_or_file(spec, PLACEMENT_DIR, "placement problem", "problems",
                              placement_from_dict)
