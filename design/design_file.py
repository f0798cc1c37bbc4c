"""A controller design: vessel, nominal law, disturbance rejection and envelope, from TOML.

A design file reads::

    name = "my-design"                # optional
    description = "..."               # optional

    [vessel]
    preset = "ads"                    # or M = [[...]], D = [[...]] (+ optional M_A, D_quadratic)

    [law]
    kind = "prop2"                    # "prop1" | "prop2" | "npid"
    C1 = [0.2, 0.2, 0.2]              # prop2: K1 = C1 + kappa1 I, K2 = C2 + I / (4 kappa1)
    C2 = [500.0, 800.0, 2000.0]
    kappa1 = 0.1
    # prop1: K1 = [...], K2 = [...]
    # npid: bandwidth, damping_ratio, observer_bandwidth (the tuning rule of aff.design.vessel.npid)

    [rejection]                       # not for npid
    kind = "direct"                   # "direct" (58) | "clf" (61) | "model" (65)
    mu = 1.0                          # [1/s]

    [envelope]
    r_max = 0.05                      # yaw-rate bound [rad/s]

    [actuators]                       # optional
    time_constant = 0.3               # first-order thrust lag T_t [s]

    [sensors]                         # AFF designs: the accelerometer suite of the observer
    suite = "ads"                     # a suite preset or file (beside this one)
    accelerometer_noise = 0.01        # optional: noise the observer is tuned for [m/s^2],
    position_noise = 0.002            # ... the position reference [m]
    gyro_noise = 0.00087              # ... and the rate gyro [rad/s] (defaults shown)

    [limits]                          # optional: what gain tuning must respect
    bandwidth = 0.4                   # largest |pole| of the loop (53) at r = 0 [rad/s]
    noise_thrust = [6.0, 9.0, 8.0]    # RMS thrust from measurement noise [N, N, N m]
    error_range = [0.05, 0.05, 0.05]  # expected |eta~| [m, m, rad] ...
    thrust = [60.0, 60.0, 60.0]       # ... and the feedback thrust available there [N, N, N m]
    decay_rate = 0.2                  # smallest certified decay rate of the sampled loop [1/s]
    max_heading_error = 2.0           # largest simulated peak heading error [deg]

    [footprint]                       # optional: what a single sensor failure may cost
    position = 0.05                   # largest position error [m] (aff faults)
    heading = 1.0                     # largest heading error [deg]

A gain written as a list of three numbers is a diagonal matrix; a list of three
rows is a full matrix. Shipped designs live in ``design/designs/``.
"""

import functools
import hashlib
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from aff.design.sensing.accelerometer_monitor import MAX_SENSORS
from aff.design.sensing.observer_noise import ObserverNoise
from aff.design.shipped import DESIGN_DIR
from aff.design.vessel.law_families import LAW_FAMILIES
from aff.design.vessel.rejection import REJECTION_FILTERS
from aff.design.vessel.uncertainty import ModelUncertainty
from aff.models.config import (check_keys, entries_at_most, finite_float, finite_vector,
                               load_named_or_file, matrix3, positive_float,
                               symmetric_positive_definite)
from aff.models.errors import ConfigError
from aff.models.file_format import REQUIRED, FileFormat, Key, Table
from aff.models.sensors.accelerometers import singularity_reason
from aff.models.sensors.suites import MAX_LEVER_ARM, load_suite
from aff.models.vessel.dynamics import Vessel
from aff.models.vessel.presets import PRESETS

DEFAULT_THRUST_TIME_CONSTANT = 0.3
"""First-order thrust lag T_t [s] when a design does not state one (model-scale azimuths)."""

DEFAULT_OBSERVER_NOISE = ObserverNoise(accelerometer=0.01, position=0.002,
                                       gyro=math.radians(0.05))
"""The noise the observer is tuned for when [sensors] does not say (the default scenario's)."""
OBSERVER_NOISE_KEYS = {"accelerometer_noise": ("accelerometer", "m/s^2", 10.0),
                       "position_noise": ("position", "m", 100.0),
                       "gyro_noise": ("gyro", "rad/s", math.radians(60.0)),
                       "heading_noise": ("heading", "rad", math.pi)}
"""The [sensors] noise keys: the ObserverNoise field, unit and largest plausible value."""

MATRIX_LIMIT = 1e14
"""Largest |entry| of a vessel matrix or a gain matrix, in SI units: a 300 000 t tanker's yaw
inertia is about 3e12 kg m^2. Beyond it the products of the models overflow."""

MAX_YAW_RATE = 10.0
"""Largest envelope yaw rate r_max [rad/s]; DP vessels turn at hundredths of that."""

MAX_TIME_CONSTANT = 100.0
"""Largest thrust time constant [s]."""

LIMIT_RANGES = {"bandwidth": ("rad/s", 1e3), "decay_rate": ("1/s", 1e3),
                "max_heading_error": ("deg", 180.0), "noise_thrust": ("N, N, N m", 1e12),
                "error_range": ("m, m, rad", 1e3), "thrust": ("N, N, N m", 1e12)}
"""The [limits] keys: unit and largest value."""

LIMIT_KEYS = ("bandwidth", "noise_thrust", "error_range", "thrust", "decay_rate",
              "max_heading_error")


def _format():
    """The design file's :class:`aff.models.file_format.FileFormat`."""
    noise_meaning = {"accelerometer": "each accelerometer, per axis",
                     "position": "the position reference, per axis",
                     "gyro": "the rate gyro", "heading": "the compass"}
    laws = tuple(Table("[law]", f"The {kind} law: {family.__doc__.splitlines()[0]}",
                       (Key("kind", "string", "-", REQUIRED, f'"{kind}"', "the law"),
                        *family.fields), variant=f'kind = "{kind}"')
                 for kind, family in LAW_FAMILIES.items())
    filters = ", ".join(f'"{kind}" eq. {cls.equation}' for kind, cls in REJECTION_FILTERS.items())
    return FileFormat("design", (
        "A controller design: `aff design FILE`, and every command that takes a DESIGN "
        "(`design/design_file.py`; shipped designs in `design/designs/`)."), (
        Table("", "The design.", (
            Key("name", "string", "-", "the file's stem", "any", "what reports call it"),
            Key("description", "string", "-", '""', "any", "a line about it"),
            Key("vessel", "table", "-", REQUIRED, "", "the vessel model"),
            Key("law", "table", "-", REQUIRED, "", "the nominal law"),
            Key("rejection", "table", "-", "required for an AFF law, absent for npid", "",
                "the disturbance rejection filter"),
            Key("envelope", "table", "-", "r_max = 0", "", "the yaw-rate envelope"),
            Key("actuators", "table", "-", f"time_constant = {DEFAULT_THRUST_TIME_CONSTANT:g}",
                "", "the thrusters' lag"),
            Key("sensors", "table", "-", "none (AFF designs without it cannot run the "
                "observer)", "", "the accelerometer suite and the observer's noise model"),
            Key("limits", "table", "-", "none", "", "what gain tuning must respect"),
            Key("footprint", "table", "-", "twice the fault-free errors plus 2 cm and 0.5 deg",
                "", "what a single sensor failure may cost (aff faults)"),
            Key("uncertainty", "table", "-", "none: the plant is the model", "",
                "the box of plants the certificate must hold for (an AFF law)"))),
        Table("[vessel]", "The vessel: a preset, or its matrices (not both).", (
            Key("preset", "string", "-", "none", ", ".join(f'"{name}"' for name in PRESETS),
                "a shipped vessel"),
            Key("M", "3x3", "kg, kg m, kg m^2", "required without a preset",
                f"symmetric positive definite, |entries| at most {MATRIX_LIMIT:g}",
                "mass matrix with added mass"),
            Key("D", "3x3", "N s/m, N s, N m s", "required without a preset",
                f"D + D^T positive definite, |entries| at most {MATRIX_LIMIT:g}",
                "linear damping"),
            Key("M_A", "3x3", "kg, kg m, kg m^2", "zero",
                "symmetric positive definite, M - M_A positive definite",
                "added mass (the rest of M is the rigid body)"),
            Key("D_quadratic", "[3 floats]", "N s^2/m^2, N s^2/m^2, N m s^2", "[0, 0, 0]",
                f"0 to {MATRIX_LIMIT:g}", "quadratic damping d_u, d_v, d_r", (0.0, MATRIX_LIMIT)),
            Key("length", "float", "m", "1", f"> 0, at most {MAX_LEVER_ARM:g}",
                "length, where ice impacts act", (0.0, MAX_LEVER_ARM)))),
        *laws,
        Table("[rejection]", "The disturbance rejection filter of an AFF law.", (
            Key("kind", "string", "-", REQUIRED, filters, "the filter"),
            Key("mu", "float", "1/s", REQUIRED, "> 0, at most 1e6", "its gain",
                (0.0, 1e6)))),
        Table("[envelope]", "The yaw rates the certificate covers.", (
            Key("r_max", "float", "rad/s", "0", f"> 0, at most {MAX_YAW_RATE:g}",
                "the bound on |r|", (0.0, MAX_YAW_RATE)),)),
        Table("[actuators]", "The thrusters as the certificate with actuators models them.", (
            Key("time_constant", "float", "s", f"{DEFAULT_THRUST_TIME_CONSTANT:g}",
                f"> 0, at most {MAX_TIME_CONSTANT:g}", "first-order thrust lag T_t",
                (0.0, MAX_TIME_CONSTANT)),)),
        Table("[uncertainty]", "How far the vessel may be from the model: `aff certify` holds "
              "for every plant of this box (`design/vessel/uncertainty.py`), one factor for "
              "every DOF.", (
            Key("mass", "float", "-", "0", "0 to below 1",
                "relative error of the plant's M: s_m M with |s_m - 1| at most this",
                (0.0, 1.0)),
            Key("damping", "float", "-", "0", "0 to below 1",
                "relative error of the plant's linear and quadratic damping", (0.0, 1.0)),
            Key("thrust_time_constant", "[min, max]", "s", "the [actuators] time_constant",
                f"0 < min <= max <= {MAX_TIME_CONSTANT:g}",
                "the plant's thrust lag, anywhere in the range (certify --with-actuators)"))),
        Table("[sensors]", "An AFF design's accelerometer suite and the noise its observer is "
              "tuned for.", (
            Key("suite", "string", "-", "required when the table is given",
                "a suite preset or a suite file (found beside this file)",
                f"the accelerometers (at most {MAX_SENSORS})"),
            *(Key(key, "float", unit, f"{getattr(DEFAULT_OBSERVER_NOISE, name):g}",
                  f"> 0, at most {largest:g}", f"noise of {noise_meaning[name]}",
                  (0.0, largest))
              for key, (name, unit, largest) in OBSERVER_NOISE_KEYS.items()))),
        Table("[limits]", "What `aff design --optimise` must respect (error_range and thrust "
              "together).", tuple(
            Key(key, "float" if key in _SCALAR_LIMITS else "[3 floats]", unit, "none",
                f"> 0, at most {largest:g}", _LIMIT_MEANINGS[key], (0.0, largest))
            for key, (unit, largest) in ((key, LIMIT_RANGES[key]) for key in LIMIT_KEYS))),
        Table("[footprint]", "What a single sensor failure may cost (both or neither).", tuple(
            Key(key, "float", unit, "twice the fault-free error plus "
                + ("2 cm" if key == "position" else "0.5 deg"), f"> 0, at most {largest:g}",
                f"largest {key} error", (0.0, largest))
            for key, (unit, largest) in FOOTPRINT_KEYS.items())),
    ))


_SCALAR_LIMITS = ("bandwidth", "decay_rate", "max_heading_error")

_LIMIT_MEANINGS = {
    "bandwidth": "largest |pole| of the loop (53) at r = 0",
    "noise_thrust": "largest RMS thrust from measurement noise",
    "error_range": "expected |eta~| at which the thrust below must suffice",
    "thrust": "feedback thrust available at error_range",
    "decay_rate": "smallest certified decay rate of the sampled loop",
    "max_heading_error": "largest simulated peak heading error"}


@dataclass(frozen=True)
class Design:
    """A validated design. Gains are (3, 3) ndarrays; absent entries are None."""

    name: str
    description: str
    vessel: Vessel
    law: str                 # a kind of LAW_FAMILIES: "prop1" | "prop2" | "npid"
    k1: np.ndarray = None    # K_1 [1/s] (prop1, prop2)
    k2: np.ndarray = None    # K_2 (prop1, prop2)
    c1: np.ndarray = None    # C_1 (prop2)
    c2: np.ndarray = None    # C_2 (prop2)
    kappa1: float = None     # kappa_1 [1/s] (prop2)
    npid: object = None      # aff.design.vessel.npid.NpidGains (npid)
    npid_tuning: dict = field(default_factory=dict)
    rejection: str = None    # a kind of REJECTION_FILTERS: "direct" | "clf" | "model" (AFF laws)
    mu: float = None         # filter gain [1/s]
    r_max: float = 0.0       # yaw-rate envelope [rad/s]
    thrust_time_constant: float = DEFAULT_THRUST_TIME_CONSTANT  # T_t [s]
    limits: dict = field(default_factory=dict)  # [limits]: keys of LIMIT_KEYS, vectors as arrays
    footprint: dict = field(default_factory=dict)  # [footprint]: position [m], heading [deg]
    uncertainty: ModelUncertainty = None  # [uncertainty]: the box of plants, or None
    suite: object = None     # aff.models.sensors.suites.SensorSuite of [sensors], or None
    observer_noise: ObserverNoise = DEFAULT_OBSERVER_NOISE  # the observer's tuning ([sensors])
    document: dict = field(default_factory=dict)  # the parsed file, for hashing

    @property
    def law_family(self):
        """The :class:`aff.design.vessel.law_families.LawFamily` of ``law``."""
        return LAW_FAMILIES[self.law]()

    @functools.cached_property
    def rejection_filter(self):
        """The :class:`aff.design.vessel.rejection.RejectionFilter` at gain mu, or None.

        Made once per design (it holds no state; the DP step's layout asks for it often)."""
        return REJECTION_FILTERS[self.rejection](self.mu) if self.rejection else None

    @property
    def digest(self):
        """SHA-256 of the design document in canonical JSON: names this exact design."""
        text = json.dumps(self.document, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _uncertainty(table, where, thrust_time_constant):
    """The [uncertainty] table as a ``ModelUncertainty``; its lag range must hold the design's
    ``thrust_time_constant`` [s]."""
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: expected a table")
    check_keys(table, DESIGN_FORMAT.allowed("[uncertainty]"), where)
    errors = {}
    for key in ("mass", "damping"):
        value = table.get(key, 0.0)
        if isinstance(value, list):
            raise ConfigError(f"{where} {key}: expected one relative error for every DOF; a "
                              "box per DOF is not certified (the loop is not affine in it: "
                              "design/vessel/uncertainty.py)")
        errors[key] = finite_float(value, f"{where} {key}")
        if not 0.0 <= errors[key] < 1.0:
            raise ConfigError(f"{where} {key}: expected 0 to below 1, got {errors[key]:g}")
    lags = None
    if "thrust_time_constant" in table:
        given = table["thrust_time_constant"]
        if not isinstance(given, list) or len(given) != 2:
            raise ConfigError(f"{where} thrust_time_constant: expected [min, max] in s")
        lags = tuple(positive_float(v, f"{where} thrust_time_constant", "s", MAX_TIME_CONSTANT)
                     for v in given)
        if lags[0] > lags[1]:
            raise ConfigError(f"{where} thrust_time_constant: expected min <= max, got "
                              f"{list(lags)}")
        if not lags[0] <= thrust_time_constant <= lags[1]:
            raise ConfigError(f"{where} thrust_time_constant: {list(lags)} s does not hold the "
                              f"design's [actuators] time_constant, {thrust_time_constant:g} s")
    return ModelUncertainty(errors["mass"], errors["damping"], lags)


def _vessel(table, where):
    check_keys(table, DESIGN_FORMAT.allowed("[vessel]"), where)
    if "preset" in table:
        if set(table) != {"preset"}:
            raise ConfigError(f"{where}: give either preset or matrices, not both")
        preset = table["preset"]
        if not isinstance(preset, str) or preset not in PRESETS:
            raise ConfigError(f"{where}: unknown preset {preset!r}; presets: "
                              f"{', '.join(sorted(PRESETS))}")
        return PRESETS[preset]()
    for key in ("M", "D"):
        if key not in table:
            raise ConfigError(f"{where}: missing key '{key}' (or give a preset)")
    mass = entries_at_most(symmetric_positive_definite(table["M"], f"{where}: M"),
                           f"{where}: M", MATRIX_LIMIT, "kg, kg m, kg m^2")
    damping = entries_at_most(matrix3(table["D"], f"{where}: D"), f"{where}: D", MATRIX_LIMIT,
                              "N s/m, N s, N m s")
    if np.linalg.eigvalsh(0.5 * (damping + damping.T))[0] <= 0.0:
        raise ConfigError(f"{where}: D: expected a dissipative damping (D + D^T > 0)")
    added = (entries_at_most(symmetric_positive_definite(table["M_A"], f"{where}: M_A"),
                             f"{where}: M_A", MATRIX_LIMIT, "kg, kg m, kg m^2")
             if "M_A" in table else np.zeros((3, 3)))
    if np.linalg.eigvalsh(mass - added)[0] <= 0.0:
        raise ConfigError(f"{where}: M_A: expected M - M_A (the rigid body) positive definite")
    quadratic = (finite_vector(table["D_quadratic"], 3, f"{where}: D_quadratic", "d_u, d_v, d_r")
                 if "D_quadratic" in table else (0.0, 0.0, 0.0))
    if min(quadratic) < 0.0:
        raise ConfigError(f"{where}: D_quadratic: expected entries >= 0, got {list(quadratic)}")
    entries_at_most(quadratic, f"{where}: D_quadratic", MATRIX_LIMIT, "N s^2/m^2, N m s^2")
    length = positive_float(table.get("length", 1.0), f"{where}: length", "m", MAX_LEVER_ARM)
    return Vessel("custom", mass - added, added, damping, quadratic, (), length,
                  "user matrices")


def design_from_dict(document, source):
    """Validate a parsed design document.

    Raises
    ------
    ConfigError
        For unknown laws, rejections or keys, gains that are not symmetric
        positive definite, mu <= 0, or a missing table.
    """
    check_keys(document, DESIGN_FORMAT.allowed(""), source,
               required=DESIGN_FORMAT.required(""))
    vessel = _vessel(document["vessel"], f"{source}: [vessel]")
    law_table = document["law"]
    check_keys(law_table, [key for kind in LAW_FAMILIES
                           for key in DESIGN_FORMAT.allowed("[law]", f'kind = "{kind}"')],
               f"{source}: [law]", required=("kind",))
    law = law_table["kind"]
    if not isinstance(law, str) or law not in LAW_FAMILIES:
        raise ConfigError(f"{source}: [law] kind: unknown law {law!r}; allowed: "
                          f"{', '.join(LAW_FAMILIES)}")
    family = LAW_FAMILIES[law]()
    where = f"{source}: [law] ({law})"
    check_keys(law_table, DESIGN_FORMAT.allowed("[law]", f'kind = "{law}"'), where,
               required=DESIGN_FORMAT.required("[law]", f'kind = "{law}"'))
    fields = {"name": document.get("name", Path(source).stem), "law": law,
              "description": document.get("description", ""), "vessel": vessel,
              "document": document, **family.gains(law_table, vessel, where)}
    if not family.feedforward:
        if "rejection" in document:
            raise ConfigError(f"{source}: [rejection]: the {law} law has no AFF rejection filter")
    else:
        if "rejection" not in document:
            raise ConfigError(f"{source}: missing table [rejection] (kind, mu)")
        table = document["rejection"]
        check_keys(table, DESIGN_FORMAT.allowed("[rejection]"), f"{source}: [rejection]",
                   required=DESIGN_FORMAT.required("[rejection]"))
        if not isinstance(table["kind"], str) or table["kind"] not in REJECTION_FILTERS:
            raise ConfigError(f"{source}: [rejection] kind: unknown filter {table['kind']!r}; "
                              f"allowed: {', '.join(REJECTION_FILTERS)}")
        fields["rejection"] = table["kind"]
        fields["mu"] = positive_float(table["mu"], f"{source}: [rejection] mu", "1/s")
        if fields["mu"] > 1e6:
            raise ConfigError(f"{source}: [rejection] mu: expected at most 1e6 1/s, got "
                              f"{fields['mu']:g}")
    envelope = document.get("envelope", {})
    check_keys(envelope, DESIGN_FORMAT.allowed("[envelope]"), f"{source}: [envelope]")
    if "r_max" in envelope:
        fields["r_max"] = positive_float(envelope["r_max"], f"{source}: [envelope] r_max",
                                         "rad/s", MAX_YAW_RATE)
    actuators = document.get("actuators", {})
    check_keys(actuators, DESIGN_FORMAT.allowed("[actuators]"), f"{source}: [actuators]")
    if "time_constant" in actuators:
        fields["thrust_time_constant"] = positive_float(
            actuators["time_constant"], f"{source}: [actuators] time_constant", "s",
            MAX_TIME_CONSTANT)
    fields["limits"] = _limits(document.get("limits", {}), f"{source}: [limits]")
    fields["footprint"] = _footprint(document.get("footprint", {}), f"{source}: [footprint]")
    if "uncertainty" in document:
        fields["uncertainty"] = _uncertainty(
            document["uncertainty"], f"{source}: [uncertainty]",
            fields.get("thrust_time_constant", DEFAULT_THRUST_TIME_CONSTANT))
        if not family.feedforward:
            raise ConfigError(f"{source}: [uncertainty]: the certificates over a box cover the "
                              f"AFF laws, not {law}")
    sensors = document.get("sensors", {})
    check_keys(sensors, DESIGN_FORMAT.allowed("[sensors]"), f"{source}: [sensors]",
               required=("suite",) if sensors else ())
    if sensors:
        if not family.feedforward:
            raise ConfigError(f"{source}: [sensors]: the {law} law uses no accelerometers")
        try:
            fields["suite"] = load_suite(sensors["suite"], relative_to=Path(source).parent)
        except ConfigError as error:
            raise ConfigError(f"{source}: [sensors] suite: {error}") from None
        if len(fields["suite"].sensors) > MAX_SENSORS:
            raise ConfigError(f"{source}: [sensors] suite: {len(fields['suite'].sensors)} "
                              f"accelerometers; the DP computer reads at most {MAX_SENSORS}")
        singular = singularity_reason(fields["suite"].levers)
        if singular:                     # the observer's eq. (29) needs G(l_c) of rank 12
            raise ConfigError(f"{source}: [sensors] suite: {singular}")
        tuning = {field_name: positive_float(sensors[key], f"{source}: [sensors] {key}", unit,
                                             largest)
                  for key, (field_name, unit, largest) in OBSERVER_NOISE_KEYS.items()
                  if key in sensors}
        fields["observer_noise"] = replace(DEFAULT_OBSERVER_NOISE, **tuning)
    for key in ("name", "description"):
        if not isinstance(fields[key], str):
            raise ConfigError(f"{source}: {key} must be a string")
    return Design(**fields)


def _limits(table, where):
    """The [limits] table: positive numbers (bandwidth, decay rate, heading error), positive
    3-vectors for the rest."""
    check_keys(table, DESIGN_FORMAT.allowed("[limits]"), where)
    if ("error_range" in table) != ("thrust" in table):
        raise ConfigError(f"{where}: give error_range and thrust together (the thrust "
                          "available at that error)")
    limits = {}
    for key in ("bandwidth", "decay_rate", "max_heading_error"):
        unit, largest = LIMIT_RANGES[key]
        if key in table:
            limits[key] = positive_float(table[key], f"{where} {key}", unit, largest)
    for key in ("noise_thrust", "error_range", "thrust"):
        unit, largest = LIMIT_RANGES[key]
        if key in table:
            vector = np.asarray(finite_vector(table[key], 3, f"{where} {key}", unit))
            if np.any(vector <= 0.0):
                raise ConfigError(f"{where} {key}: expected positive entries, got "
                                  f"{vector.tolist()}")
            limits[key] = entries_at_most(vector, f"{where} {key}", largest, unit)
    return limits


FOOTPRINT_KEYS = {"position": ("m", 1000.0), "heading": ("deg", 180.0)}
"""The [footprint] keys: unit and largest value."""


def _footprint(table, where):
    """The [footprint] table: the largest position [m] and heading [deg] errors of a single
    failure, both given (``aff.verify.studies.single_failure``)."""
    check_keys(table, DESIGN_FORMAT.allowed("[footprint]"), where,
               required=DESIGN_FORMAT.allowed("[footprint]") if table else ())
    footprint = {}
    for key, (unit, largest) in FOOTPRINT_KEYS.items():
        if key in table:
            footprint[key] = positive_float(table[key], f"{where} {key}", unit, largest)
    return footprint


DESIGN_FORMAT = _format()
"""The design file, table by table (``aff.models.file_format``)."""


def load_design(spec):
    """Load a shipped design by name or a design TOML file.

    Raises
    ------
    ConfigError
        If ``spec`` is neither, or the file is not a valid design.
    """
    return load_named_or_file(spec, DESIGN_DIR, "design", "designs", design_from_dict)
