"""Closed-loop scenarios from TOML, and the built-in ones.

A scenario file reads (every key optional; the defaults are
``aff.verify.simulation.vessel.Scenario``'s; every key with its range is in
:data:`SCENARIO_FORMAT`, which the reader takes its keys from)::

    duration = 200.0              # s
    seed = 0                      # load and measurement noise
    sample_time = 0.02            # s (controller rate 50 Hz)
    substeps = 5                  # RK4 steps per sample
    motion_source = "observer"    # AFF designs: "observer" (Section III-C) | "truth"

    [reference]
    bandwidth = 0.2               # rad/s, reference filter
    drift_velocity = [0.0, 0.0]   # m/s, moving positioning frame (NED x, y)

    [[setpoint]]                  # from `time` on; the first is the start
    time = 0.0                    # s
    position = [0.0, 0.0]         # m (NED x, y)
    heading = 0.0                 # deg

    [[load]]                      # loads add up; none: the default ice-like load
    kind = "step"                 # "step" | "ramp" | "ice"
    start = 20.0                  # s
    value = [-40.0, 15.0, 10.0]   # N, N, N m (body frame)

    [noise]                       # standard deviations
    eta = [0.002, 0.002, 0.1]     # m, m, deg: position reference and compass
    accelerometer = 0.01          # m/s^2 per axis ("observer")
    accelerometer_bias = 0.02     # m/s^2, each sensor's constant bias ("observer")
    gyro = 0.05                   # deg/s ("observer")
    nu = [0.002, 0.002, 0.05]     # m/s, m/s, deg/s ("truth")
    nu_dot = [0.01, 0.01, 0.2]    # m/s^2, m/s^2, deg/s^2 ("truth")

    [thrusters]
    time_constant = 0.3           # s
    slew_rate = 60.0              # deg/s

    [plant]                       # the simulated vessel against the design's model
    mass_scale = 1.2              # factor on M, or [surge, sway, yaw] (default 1: the model's)
    damping_scale = [0.5, 0.5, 1.0]   # factor on the linear and quadratic damping

    [[position_reference]]        # up to 3; none: one, "position:1", with [noise] eta
    name = "position:1"           # default "position:K", K from 1 in file order
    noise = 0.002                 # m per horizontal axis, or [x, y] (default: [noise] eta)
    latency = 0.0                 # s, at most 1 s (rounded to whole samples)
    period = 1.0                  # s from one fix to the next, one sample to 1 s (rounded to
                                  # whole samples; default: a new fix every sample)

    [[compass]]                   # up to 3; none: one, "compass:1", with [noise] eta
    name = "compass:1"            # default "compass:K", K from 1 in file order
    noise = 0.1                   # deg (default: [noise] eta's heading noise)
    period = 0.1                  # s from one reading to the next, as for a position reference

    [[gyro]]                      # up to 3; none: one, "gyro:1", with [noise] gyro
    name = "gyro:1"               # default "gyro:K", K from 1 in file order
    noise = 0.05                  # deg/s on the yaw rate (default: [noise] gyro)

    [[fault]]                     # faults add up; none: every sensor healthy
    sensor = "accelerometer:bow"  # accelerometer:NAME, gyro:NAME, compass:NAME, position:NAME
    kind = "bias"                 # dropout | stuck | bias | drift | noise | spike | jump
    start = 20.0                  # s
    duration = 10.0               # s (default: to the end)
    magnitude = [0.5, 0.0, 0.0]   # per entry: m/s^2 | deg/s | deg | m (see below)

A ramp load takes ``start``, ``duration`` and ``value``; an ice load takes any
of ``mean`` (N, N, N m), ``mean_variation``, ``period`` (s), ``impact_rate``
(1/s), ``impact_duration`` ([min, max] s), ``impact_force`` ([min, max] N),
``sway_share`` (see ``aff.models.vessel.loads.IceLoad``).

A fault's ``magnitude`` has an entry per axis of its signal (three for an
accelerometer or the gyro, two for the position reference, one number for
the compass), is the offset of a bias, jump or spike, the rate per second of a
drift and the standard deviation of noise (``aff.models.sensors.faults``), and
is absent for a dropout or a freeze. A fault's ``sensor = "gyro"`` or
``"compass"`` names the first gyro or compass. Which accelerometer names
exist depends on the design's suite, and those of the position references,
compasses and gyros on the scenario's, both checked when the scenario runs.
"""

import inspect
import math
from dataclasses import replace

import numpy as np

from aff.models.config import (bounded_float, check_keys, entries_at_most, finite_float,
                               finite_vector, load_toml, positive_float, whole_number)
from aff.models.errors import ConfigError
from aff.models.file_format import REQUIRED, FileFormat, Key, Table
from aff.models.sensors.compasses import MAX_COMPASSES, Compass
from aff.models.sensors.faults import FAULT_KINDS, MAGNITUDE_FREE, SIGNAL_SIZES, SensorFault
from aff.models.sensors.gyros import MAX_GYROS, Gyro
from aff.models.sensors.held_readings import MAX_PERIOD
from aff.models.sensors.position_references import MAX_LATENCY, MAX_REFERENCES, PositionReference
from aff.models.vessel.loads import IceLoad, LoadSum, RampLoad, StepLoad
from aff.models.vessel.mismatch import PlantScale
from aff.models.vessel.thrusters import ThrusterDynamics
from aff.verify.simulation.vessel import Scenario

MOTION_SOURCES = ("observer", "truth")

MAX_DURATION = 3600.0
"""Longest scenario accepted [s]."""

FAULT_LIMITS = {"accelerometer": (1000.0, "m/s^2", 1.0), "gyro": (3600.0, "deg/s", math.pi / 180),
                "compass": (360.0, "deg", math.pi / 180), "position": (1e5, "m", 1.0)}
"""Per signal: the largest |magnitude| a fault may give, its unit in the file, and to SI."""

ICE_RANGES = {"mean_variation": ("", 10.0), "period": ("s", MAX_DURATION),
              "impact_rate": ("1/s", 100.0), "sway_share": ("", 10.0)}
"""Unit and largest value of the scalar [[load]] ice keys (an impact rate beyond one per
sample would draw more pulses than a run has samples)."""

NOISE_RANGES = {"accelerometer": ("m/s^2", 10.0), "accelerometer_bias": ("m/s^2", 10.0),
                "gyro": ("deg/s", 60.0), "eta": ("m, m, deg", (100.0, 100.0, 180.0)),
                "nu": ("m/s, m/s, deg/s", (10.0, 10.0, 60.0)),
                "nu_dot": ("m/s^2, m/s^2, deg/s^2", (10.0, 10.0, 60.0))}
"""Unit and largest value of each [noise] key (per entry for the 3-vectors)."""

MAX_POSITION = 1e7
"""Largest |NED coordinate| [m] of a setpoint: the DP computer's own position range."""

MAX_DRIFT_SPEED = 10.0
"""Largest [reference] drift speed per axis [m/s]."""

MAX_SLEW_RATE = 3600.0
"""Largest thruster slew rate [deg/s]."""

MAX_PLANT_SCALE = 10.0
"""Largest factor of a [plant] table on the model's mass or damping."""


def _sensor_table(kind, prefix, noise_unit, noise_top, noise_default, extra=()):
    """The keys of a [[position_reference]], [[compass]] or [[gyro]] table."""
    return (Key("name", "string", "-", f'"{prefix}:K", K from 1 in file order',
                f'"{prefix}:SOMETHING", at most 64 characters, each once',
                "what a fault's sensor names"),
            Key("noise", noise_unit[0], noise_unit[1], noise_default, f"0 to {noise_top:g}",
                "standard deviation of its white noise" + noise_unit[2]),
            *extra)


_STEP, _RAMP, _ICE = (f'kind = "{kind}"' for kind in ("step", "ramp", "ice"))
_DEFAULTS = Scenario()
_ICE_DEFAULTS = {name: parameter.default for name, parameter in
                 inspect.signature(IceLoad).parameters.items()}


def _listed(values, scale=(1.0, 1.0, 1.0)):
    """A default vector as the file writes it (entries times ``scale``)."""
    return "[" + ", ".join(f"{v * k:g}" for v, k in zip(values, scale)) + "]"


_DEGREES3 = (1.0, 1.0, 180.0 / math.pi)

_PERIOD = Key("period", "float", "s", "0 (a new reading every sample)",
              f"one sample to {MAX_PERIOD:g}, rounded to whole samples",
              "time from one reading to the next; the DP computer receives the last one again "
              "in between")

SCENARIO_FORMAT = FileFormat("scenario", (
    "What `aff simulate`, `aff faults --scenario` and the tuning's checks run: "
    "`aff simulate DESIGN --scenario FILE` (`verify/simulation/scenario_file.py`). Every key "
    "is optional."), (
    Table("", "The run.", (
        Key("duration", "float", "s", f"{_DEFAULTS.duration:g}",
            f"> 0, ten samples to {MAX_DURATION:g}",
            "length of the run", (0.0, MAX_DURATION)),
        Key("seed", "int", "-", f"{_DEFAULTS.seed}",
            ">= 0", "seeds the load and the measurement noise"),
        Key("sample_time", "float", "s", f"{_DEFAULTS.sample_time:g}",
            "1e-4 to 1", "the DP computer's sample time h",
            (1e-4, 1.0)),
        Key("substeps", "int", "-", f"{_DEFAULTS.substeps}",
            "1 to 100", "RK4 steps of the vessel per sample",
            (1, 100)),
        Key("motion_source", "string", "-", f'"{_DEFAULTS.motion_source}"', " or ".join(
            f'"{m}"' for m in MOTION_SOURCES), 'what an AFF design measures: its observer on '
            'the accelerometers, or the "truth" with white noise ([noise] nu, nu_dot)'),
        Key("reference", "table", "-", "see [reference]", "", "the reference filter"),
        Key("setpoint", "array of tables", "-", "one, at the origin", "", "the setpoints"),
        Key("load", "array of tables", "-", "an ice-like load", "", "the loads, added up"),
        Key("noise", "table", "-", "see [noise]", "", "the sensors' noise"),
        Key("thrusters", "table", "-", "see [thrusters]", "", "the thrusters' dynamics"),
        Key("plant", "table", "-", "see [plant]", "", "how the simulated vessel differs from "
            "the design's model"),
        Key("fault", "array of tables", "-", "none", "", "sensor faults"),
        Key("position_reference", "array of tables", "-", "one, position:1", "",
            "the position references"),
        Key("compass", "array of tables", "-", "one, compass:1", "", "the compasses"),
        Key("gyro", "array of tables", "-", "one, gyro:1", "", "the rate gyros"))),
    Table("[reference]", "The reference filter the setpoints go through.", (
        Key("bandwidth", "float", "rad/s", f"{_DEFAULTS.reference_bandwidth:g}",
            "> 0, at most pi / sample_time",
            "bandwidth of the third-order reference filter"),
        Key("drift_velocity", "[2 floats]", "m/s", _listed(_DEFAULTS.drift_velocity),
            f"each entry -{MAX_DRIFT_SPEED:g} to {MAX_DRIFT_SPEED:g}",
            "velocity of the positioning frame (NED x, y): the ice drift of Section V-C",
            (-MAX_DRIFT_SPEED, MAX_DRIFT_SPEED)))),
    Table("[[setpoint]]", "Setpoints, each from its time on; the first is the start.", (
        Key("time", "float", "s", REQUIRED, f"0 to {MAX_DURATION:g}; 0 for the first, then "
            "increasing", "when it becomes the setpoint", (0.0, MAX_DURATION)),
        Key("position", "[2 floats]", "m", "[0, 0]", f"each entry at most {MAX_POSITION:g} "
            "in size", "NED x, y", (-MAX_POSITION, MAX_POSITION)),
        Key("heading", "float", "deg", "0", "-3600 to 3600", "psi", (-3600.0, 3600.0)))),
    Table("[[load]]", "A step of the load on the hull.", (
        Key("kind", "string", "-", REQUIRED, '"step"', "the kind of load"),
        Key("start", "float", "s", REQUIRED, "finite", "when it steps"),
        Key("value", "[3 floats]", "N, N, N m", REQUIRED, "each entry at most 1000 times the "
            "thrust available", "the load in the body frame")), variant=_STEP),
    Table("[[load]]", "A ramp of the load on the hull.", (
        Key("kind", "string", "-", REQUIRED, '"ramp"', "the kind of load"),
        Key("start", "float", "s", REQUIRED, "finite", "when it begins"),
        Key("duration", "float", "s", REQUIRED, f"> 0, at most {MAX_DURATION:g}",
            "how long it rises", (0.0, MAX_DURATION)),
        Key("value", "[3 floats]", "N, N, N m", REQUIRED, "as a step's",
            "the load reached, body frame")), variant=_RAMP),
    Table("[[load]]", "An ice-like load (`aff.models.vessel.loads.IceLoad`): a modulated "
          "mean and random impacts.", (
        Key("kind", "string", "-", REQUIRED, '"ice"', "the kind of load"),
        Key("mean", "[3 floats]", "N, N, N m", _listed(_ICE_DEFAULTS["mean"]), "as a step's value",
            "mean load, body frame"),
        Key("mean_variation", "float", "-", f"{_ICE_DEFAULTS['mean_variation']:g}",
            f"0 to {ICE_RANGES['mean_variation'][1]:g}",
            "amplitude a of the modulation 1 + a sin(2 pi t / period)",
            (0.0, ICE_RANGES["mean_variation"][1])),
        Key("period", "float", "s", f"{_ICE_DEFAULTS['period']:g}",
            f"> 0, at most {ICE_RANGES['period'][1]:g}",
            "period of the modulation", (0.0, ICE_RANGES["period"][1])),
        Key("impact_rate", "float", "1/s", f"{_ICE_DEFAULTS['impact_rate']:g}",
            f"0 to {ICE_RANGES['impact_rate'][1]:g}",
            "mean rate of the impacts (Poisson)", (0.0, ICE_RANGES["impact_rate"][1])),
        Key("impact_duration", "[min, max]", "s", _listed(_ICE_DEFAULTS["impact_duration"]),
            f"0 < min <= max <= {MAX_DURATION:g}", "range of an impact's length"),
        Key("impact_force", "[min, max]", "N", _listed(_ICE_DEFAULTS["impact_force"]),
            "0 <= min <= max, at most 1000 "
            "times the thrust available", "range of an impact's peak force"),
        Key("sway_share", "float", "-", f"{_ICE_DEFAULTS['sway_share']:g}",
            f"0 to {ICE_RANGES['sway_share'][1]:g}",
            "share of an impact's force in sway", (0.0, ICE_RANGES["sway_share"][1]))),
          variant=_ICE),
    Table("[noise]", "Standard deviations of the sensors' white noise.", (
        Key("eta", "[3 floats]", "m, m, deg", _listed(_DEFAULTS.eta_noise, _DEGREES3),
            f"0 to {list(NOISE_RANGES['eta'][1])}", "the first position reference (x, y) and "
            "the first compass"),
        Key("accelerometer", "float", "m/s^2", f"{_DEFAULTS.accelerometer_noise:g}",
            f"0 to {NOISE_RANGES['accelerometer'][1]:g}", "each accelerometer, per axis "
            '("observer")', (0.0, NOISE_RANGES["accelerometer"][1])),
        Key("accelerometer_bias", "float", "m/s^2", f"{_DEFAULTS.accelerometer_bias:g}",
            f"0 to {NOISE_RANGES['accelerometer_bias'][1]:g}", "each accelerometer's constant "
            'bias, drawn once per run ("observer")',
            (0.0, NOISE_RANGES["accelerometer_bias"][1])),
        Key("gyro", "float", "deg/s", f"{math.degrees(_DEFAULTS.gyro_noise):g}",
            f"0 to {NOISE_RANGES['gyro'][1]:g}",
            'the first gyro\'s yaw rate ("observer")', (0.0, NOISE_RANGES["gyro"][1])),
        Key("nu", "[3 floats]", "m/s, m/s, deg/s", _listed(_DEFAULTS.nu_noise, _DEGREES3),
            f"0 to {list(NOISE_RANGES['nu'][1])}", 'the measured velocity ("truth")'),
        Key("nu_dot", "[3 floats]", "m/s^2, m/s^2, deg/s^2",
            _listed(_DEFAULTS.nu_dot_noise, _DEGREES3),
            f"0 to {list(NOISE_RANGES['nu_dot'][1])}", 'the measured acceleration ("truth")'))),
    Table("[thrusters]", "The thrusters' dynamics in the simulated vessel.", (
        Key("time_constant", "float", "s", f"{_DEFAULTS.thrusters.time_constant:g}",
            "> 0, at most 100",
            "first-order lag of each thruster's force", (0.0, 100.0)),
        Key("slew_rate", "float", "deg/s", f"{math.degrees(_DEFAULTS.thrusters.slew_rate):g}",
            f"> 0, at most {MAX_SLEW_RATE:g}",
            "how fast an azimuth turns", (0.0, MAX_SLEW_RATE)))),
    Table("[plant]", "The simulated vessel against the design's model (its controller keeps "
          "the model; `aff.models.vessel.mismatch`). The plant's thrust lag is [thrusters] "
          "time_constant.", (
        Key("mass_scale", "float or [3 floats]", "-", "1", f"> 0, at most {MAX_PLANT_SCALE:g}",
            "factor on M = M_RB + M_A, one or per DOF (surge, sway, yaw): M_ii times s_i, "
            "M_ij times sqrt(s_i s_j)", (0.0, MAX_PLANT_SCALE)),
        Key("damping_scale", "float or [3 floats]", "-", "1", f"> 0, at most {MAX_PLANT_SCALE:g}",
            "factor on the linear damping D (as on M) and on each quadratic damping "
            "coefficient", (0.0, MAX_PLANT_SCALE)))),
    Table("[[position_reference]]", f"Up to {MAX_REFERENCES} position references; without "
          "any, one, position:1, with [noise] eta's position noise.", _sensor_table(
              "position_reference", "position",
              ("float or [2 floats]", "m", " per horizontal axis (x, y)"),
              FAULT_LIMITS["position"][0], "[noise] eta's", (
                  Key("latency", "float", "s", "0", f"0 to {MAX_LATENCY:g}, rounded to whole "
                      "samples", "age of each fix", (0.0, MAX_LATENCY)), _PERIOD))),
    Table("[[compass]]", f"Up to {MAX_COMPASSES} compasses; without any, one, compass:1, with "
          "[noise] eta's heading noise.", _sensor_table(
              "compass", "compass", ("float", "deg", ""), NOISE_RANGES["eta"][1][2],
              "[noise] eta's heading", (_PERIOD,))),
    Table("[[gyro]]", f"Up to {MAX_GYROS} rate gyros, read every sample; without any, one, "
          "gyro:1, with [noise] gyro.", _sensor_table(
              "gyro", "gyro", ("float", "deg/s", " on the yaw rate"), NOISE_RANGES["gyro"][1],
              "[noise] gyro")),
    Table("[[fault]]", "Sensor faults; they add up (`aff.models.sensors.faults`).", (
        Key("sensor", "string", "-", REQUIRED, '"accelerometer:NAME", "gyro:NAME", '
            '"compass:NAME", "position:NAME"; "gyro" and "compass" alone: the first',
            "the signal it acts on (the names of the design's suite and the scenario's "
            "sensors)"),
        Key("kind", "string", "-", REQUIRED, ", ".join(FAULT_KINDS), "what it does"),
        Key("start", "float", "s", REQUIRED, ">= 0", "when it begins"),
        Key("duration", "float", "s", "to the end", "> 0", "how long it lasts"),
        Key("magnitude", "float or list", "m/s^2, deg/s, deg or m (per second for a drift)",
            "none (dropout, stuck take none; the others need one)",
            "one entry per axis of the signal (3, 3, 1, 2); |entries| at most "
            + ", ".join(f"{limit:g} {unit}" for limit, unit, _ in FAULT_LIMITS.values()),
            "offset of a bias, jump or spike, rate of a drift, standard deviation of noise"))),
))
"""The scenario file, table by table (``aff.models.file_format``)."""

_ICE_KEYS = SCENARIO_FORMAT.allowed("[[load]]", _ICE)[1:]


def _degrees3(value, where, units):
    """(a, b, c) with the third entry given in degrees, returned in radians."""
    first, second, third = finite_vector(value, 3, where, units)
    return first, second, math.radians(third)


def _interval(value, where, unit, positive=False):
    low, high = finite_vector(value, 2, where, f"[min, max] in {unit}")
    if not 0.0 <= low <= high or (positive and low <= 0.0):
        relation = "0 < min <= max" if positive else "0 <= min <= max"
        raise ConfigError(f"{where}: expected {relation}, got [{low:g}, {high:g}]")
    return low, high


def _tables(value, where, name):
    """An array of tables ([[name]]), non-empty."""
    if not isinstance(value, list) or not value or not all(isinstance(v, dict) for v in value):
        raise ConfigError(f"{where}: '{name}' must be a non-empty array of tables ([[{name}]])")
    return value


def _load_vector(value, where, limit):
    vector = finite_vector(value, 3, where, "X N, Y N, N N m")
    if max(abs(v) for v in vector) > limit:
        raise ConfigError(f"{where}: |value| exceeds {limit:g}, beyond any load the vessel "
                          "could hold (1000 x its total thrust)")
    return vector


def _load(table, where, duration, vessel, seed):
    kind = table.get("kind")
    # a thousand times the thrust available (or, without thrusters, 1000 m/s^2 on the hull)
    limit = 1000.0 * (sum(t.max_thrust for t in vessel.thrusters)
                      or float(np.max(np.diag(vessel.mass))))
    if kind == "step":
        check_keys(table, SCENARIO_FORMAT.allowed("[[load]]", _STEP), where,
                   required=SCENARIO_FORMAT.required("[[load]]", _STEP))
        return StepLoad(finite_float(table["start"], f"{where}: start"),
                        _load_vector(table["value"], f"{where}: value", limit))
    if kind == "ramp":
        check_keys(table, SCENARIO_FORMAT.allowed("[[load]]", _RAMP), where,
                   required=SCENARIO_FORMAT.required("[[load]]", _RAMP))
        return RampLoad(finite_float(table["start"], f"{where}: start"),
                        positive_float(table["duration"], f"{where}: duration", "s",
                                       MAX_DURATION),
                        _load_vector(table["value"], f"{where}: value", limit))
    if kind == "ice":
        check_keys(table, SCENARIO_FORMAT.allowed("[[load]]", _ICE), where)
        options = {}
        for key in _ICE_KEYS:
            if key not in table:
                continue
            if key == "mean":
                options[key] = _load_vector(table[key], f"{where}: mean", limit)
            elif key == "impact_duration":
                options[key] = _interval(table[key], f"{where}: {key}", "s", positive=True)
                if options[key][1] > MAX_DURATION:
                    raise ConfigError(f"{where}: impact_duration: expected at most "
                                      f"{MAX_DURATION:g} s")
            elif key == "impact_force":
                options[key] = _interval(table[key], f"{where}: {key}", "N")
                if options[key][1] > limit:
                    raise ConfigError(f"{where}: impact_force exceeds {limit:g} N")
            else:
                options[key] = finite_float(table[key], f"{where}: {key}")
                if options[key] < 0.0 or (key == "period" and options[key] == 0.0):
                    raise ConfigError(f"{where}: {key}: expected a value >= 0"
                                      + (" and > 0" if key == "period" else ""))
                unit, largest = ICE_RANGES[key]
                if options[key] > largest:
                    raise ConfigError(f"{where}: {key}: expected at most {largest:g} {unit}, "
                                      f"got {options[key]:g}")
        return IceLoad(duration, vessel.length, seed=seed, **options)
    raise ConfigError(f"{where}: kind: unknown load {kind!r}; allowed: step, ramp, ice")


def scenario_from_dict(document, source, vessel):
    """Validate a parsed scenario document for a vessel (its length places ice impacts).

    Raises
    ------
    ConfigError
        Naming the field and the reason.
    """
    check_keys(document, SCENARIO_FORMAT.allowed(""), source)
    defaults = Scenario()
    fields = {}
    duration = positive_float(document.get("duration", defaults.duration), f"{source}: duration",
                              "s")
    if duration > MAX_DURATION:
        raise ConfigError(f"{source}: duration: {duration:g} s; expected at most "
                          f"{MAX_DURATION:g} s")
    fields["duration"] = duration
    fields["seed"] = whole_number(document.get("seed", defaults.seed), f"{source}: seed")
    sample_time = positive_float(document.get("sample_time", defaults.sample_time),
                                 f"{source}: sample_time", "s")
    if not 1e-4 <= sample_time <= 1.0:
        raise ConfigError(f"{source}: sample_time: expected 1e-4 s to 1 s, got {sample_time:g}")
    fields["sample_time"] = sample_time
    if duration < 10.0 * sample_time:
        raise ConfigError(f"{source}: duration: {duration:g} s is under ten samples of "
                          f"{sample_time:g} s")
    fields["substeps"] = whole_number(document.get("substeps", defaults.substeps),
                                      f"{source}: substeps", 1, 100)
    if "motion_source" in document:
        if document["motion_source"] not in MOTION_SOURCES:
            raise ConfigError(f"{source}: motion_source: expected one of "
                              f"{', '.join(MOTION_SOURCES)}, got {document['motion_source']!r}")
        fields["motion_source"] = document["motion_source"]

    reference = document.get("reference", {})
    check_keys(reference, SCENARIO_FORMAT.allowed("[reference]"), f"{source}: [reference]")
    if "bandwidth" in reference:
        fields["reference_bandwidth"] = positive_float(       # Nyquist: faster means nothing
            reference["bandwidth"], f"{source}: [reference] bandwidth", "rad/s",
            math.pi / sample_time)
    if "drift_velocity" in reference:
        fields["drift_velocity"] = entries_at_most(
            finite_vector(reference["drift_velocity"], 2, f"{source}: [reference] drift_velocity",
                          "NED x, y in m/s"),
            f"{source}: [reference] drift_velocity", MAX_DRIFT_SPEED, "m/s")
    if "setpoint" in document:
        setpoints = []
        for index, entry in enumerate(_tables(document["setpoint"], source, "setpoint"),
                                      start=1):
            where = f"{source}: setpoint {index}"
            check_keys(entry, SCENARIO_FORMAT.allowed("[[setpoint]]"), where,
                       required=SCENARIO_FORMAT.required("[[setpoint]]"))
            x, y = entries_at_most(finite_vector(entry.get("position", [0.0, 0.0]), 2,
                                                 f"{where}: position", "NED x, y in m"),
                                   f"{where}: position", MAX_POSITION, "m")
            heading = math.radians(bounded_float(entry.get("heading", 0.0), f"{where}: heading",
                                                 "deg", -3600.0, 3600.0))
            setpoints.append((bounded_float(entry["time"], f"{where}: time", "s", 0.0,
                                            MAX_DURATION), (x, y, heading)))
        if setpoints[0][0] != 0.0:
            raise ConfigError(f"{source}: setpoint 1: time must be 0 (it is the start); "
                              f"got {setpoints[0][0]:g}")
        if any(b[0] <= a[0] for a, b in zip(setpoints, setpoints[1:])):
            raise ConfigError(f"{source}: setpoint times must increase strictly")
        fields["setpoints"] = tuple(setpoints)
    if "load" in document:
        entries = _tables(document["load"], source, "load")
        fields["load"] = LoadSum(_load(entry, f"{source}: load {i}", duration, vessel,
                                       fields["seed"])
                                 for i, entry in enumerate(entries, start=1))
    noise = document.get("noise", {})
    check_keys(noise, SCENARIO_FORMAT.allowed("[noise]"), f"{source}: [noise]")
    for key, unit, scale in (("accelerometer", "m/s^2", 1.0),
                             ("accelerometer_bias", "m/s^2", 1.0),
                             ("gyro", "deg/s", math.pi / 180.0)):
        if key in noise:
            value = bounded_float(noise[key], f"{source}: [noise] {key}", unit, 0.0,
                                  NOISE_RANGES[key][1])
            fields[f"{key}_noise" if key != "accelerometer_bias" else key] = value * scale
    for key, units in (("eta", "m, m, deg"), ("nu", "m/s, m/s, deg/s"),
                       ("nu_dot", "m/s^2, m/s^2, deg/s^2")):
        if key in noise:
            given = finite_vector(noise[key], 3, f"{source}: [noise] {key}", units)
            if min(given) < 0.0 or any(v > top for v, top in zip(given, NOISE_RANGES[key][1])):
                raise ConfigError(f"{source}: [noise] {key}: expected 0 to "
                                  f"{list(NOISE_RANGES[key][1])} ({units}), got {list(given)}")
            values = _degrees3(list(given), f"{source}: [noise] {key}", units)
            fields[f"{key}_noise"] = values
    thrusters = document.get("thrusters", {})
    check_keys(thrusters, SCENARIO_FORMAT.allowed("[thrusters]"), f"{source}: [thrusters]")
    if thrusters:
        fields["thrusters"] = ThrusterDynamics(
            positive_float(thrusters.get("time_constant", defaults.thrusters.time_constant),
                           f"{source}: [thrusters] time_constant", "s", 100.0),
            math.radians(positive_float(
                thrusters.get("slew_rate", math.degrees(defaults.thrusters.slew_rate)),
                f"{source}: [thrusters] slew_rate", "deg/s", MAX_SLEW_RATE)))
    plant = document.get("plant", {})
    check_keys(plant, SCENARIO_FORMAT.allowed("[plant]"), f"{source}: [plant]")
    if plant:
        fields["plant"] = PlantScale(*(
            plant_factors(plant.get(key, 1.0), f"{source}: [plant] {key}")
            for key in ("mass_scale", "damping_scale")))
    if "position_reference" in document:
        fields["position_references"] = _position_references(
            _tables(document["position_reference"], source, "position_reference"), source,
            fields.get("eta_noise", defaults.eta_noise)[0], sample_time)
    if "compass" in document:
        fields["compasses"] = _compasses(_tables(document["compass"], source, "compass"), source,
                                         fields.get("eta_noise", defaults.eta_noise)[2],
                                         sample_time)
    if "gyro" in document:
        fields["gyros"] = _gyros(_tables(document["gyro"], source, "gyro"), source,
                                 fields.get("gyro_noise", defaults.gyro_noise))
    if "fault" in document:
        fields["faults"] = tuple(_fault(entry, f"{source}: fault {i}") for i, entry in
                                 enumerate(_tables(document["fault"], source, "fault"), start=1))
    return replace(defaults, **fields)


def plant_factors(value, where):
    """A [plant] factor: one number for every DOF, or three (surge, sway, yaw), each > 0 and at
    most ``MAX_PLANT_SCALE``; a tuple of three."""
    factors = ([finite_float(value, where)] * 3 if not isinstance(value, list)
               else list(finite_vector(value, 3, where, "surge, sway, yaw factors")))
    if not all(0.0 < f <= MAX_PLANT_SCALE for f in factors):
        raise ConfigError(f"{where}: expected factors > 0 and at most {MAX_PLANT_SCALE:g}, "
                          f"got {factors}")
    return tuple(factors)


def _sensor_tables(tables, source, kind, prefix, most, keys):
    """(where, table, name) of each [[KIND]] table of one kind of sensor: at most ``most``,
    each with only ``keys``, named ``PREFIX:SOMETHING`` (default ``PREFIX:K``, K from 1)
    without repeats."""
    if len(tables) > most:
        raise ConfigError(f"{source}: {kind}: {len(tables)} tables; the DP computer reads at "
                          f"most {most}")
    names = []
    for index, table in enumerate(tables, start=1):
        where = f"{source}: {kind} {index}"
        check_keys(table, keys, where)
        name = table.get("name", f"{prefix}:{index}")
        if not (isinstance(name, str) and name.startswith(f"{prefix}:")
                and len(prefix) + 1 < len(name) <= 64):
            raise ConfigError(f"{where}: name: expected \"{prefix}:SOMETHING\" of at most 64 "
                              f"characters (what a fault's sensor names), got {name!r}")
        if name in names:
            raise ConfigError(f"{where}: name: {name!r} is used twice")
        names.append(name)
        yield where, table, name


def _update_period(table, where, sample_time):
    """A sensor table's ``period`` [s], rounded to whole samples; 0 (every sample) if absent."""
    if "period" not in table:
        return 0.0
    period = finite_float(table["period"], f"{where}: period")
    if not sample_time / 2.0 <= period <= MAX_PERIOD:
        raise ConfigError(f"{where}: period: expected one sample ({sample_time:g} s) to "
                          f"{MAX_PERIOD:g} s, got {period:g}")
    return round(period / sample_time) * sample_time


def _compasses(tables, source, default_noise, sample_time):
    """The [[compass]] tables as Compasses (module docstring); noise in deg in the file."""
    return tuple(
        Compass(name, math.radians(bounded_float(table["noise"], f"{where}: noise", "deg", 0.0,
                                                 NOISE_RANGES["eta"][1][2]))
                if "noise" in table else default_noise,
                _update_period(table, where, sample_time))
        for where, table, name in _sensor_tables(tables, source, "compass", "compass",
                                                 MAX_COMPASSES,
                                                 SCENARIO_FORMAT.allowed("[[compass]]")))


def _gyros(tables, source, default_noise):
    """The [[gyro]] tables as Gyros (module docstring); noise in deg/s in the file."""
    return tuple(
        Gyro(name, math.radians(bounded_float(table["noise"], f"{where}: noise", "deg/s", 0.0,
                                              NOISE_RANGES["gyro"][1]))
             if "noise" in table else default_noise)
        for where, table, name in _sensor_tables(tables, source, "gyro", "gyro", MAX_GYROS,
                                                 SCENARIO_FORMAT.allowed("[[gyro]]")))


def _position_references(tables, source, default_noise, sample_time):
    """The [[position_reference]] tables as PositionReferences (module docstring)."""
    references = []
    for where, table, name in _sensor_tables(tables, source, "position_reference", "position",
                                             MAX_REFERENCES,
                                             SCENARIO_FORMAT.allowed("[[position_reference]]")):
        noise = table.get("noise", default_noise)
        noise = finite_vector(noise if isinstance(noise, list) else [noise, noise], 2,
                              f"{where}: noise", "x, y in m")
        if min(noise) < 0.0 or max(noise) > FAULT_LIMITS["position"][0]:
            raise ConfigError(f"{where}: noise: expected 0 to {FAULT_LIMITS['position'][0]:g} m, "
                              f"got {list(noise)}")
        latency = finite_float(table.get("latency", 0.0), f"{where}: latency")
        if not 0.0 <= latency <= MAX_LATENCY:
            raise ConfigError(f"{where}: latency: expected 0 to {MAX_LATENCY:g} s, got "
                              f"{latency:g}")
        references.append(PositionReference(name, noise,
                                            round(latency / sample_time) * sample_time,
                                            _update_period(table, where, sample_time)))
    return tuple(references)


def _fault(table, where):
    """One [[fault]] table as a SensorFault (magnitudes in SI units)."""
    check_keys(table, SCENARIO_FORMAT.allowed("[[fault]]"), where,
               required=SCENARIO_FORMAT.required("[[fault]]"))
    sensor, kind = table["sensor"], table["kind"]
    signal = sensor.split(":", 1)[0] if isinstance(sensor, str) else None
    if not (sensor in ("gyro", "compass") or (
            signal in ("accelerometer", "position", "compass", "gyro")
            and sensor.split(":", 1)[1:] not in ([], [""]))):
        raise ConfigError(f"{where}: sensor: expected \"accelerometer:NAME\", \"gyro:NAME\", "
                          f"\"compass:NAME\" or \"position:NAME\" (\"gyro\" or \"gyro:1\", "
                          f"\"compass:1\", \"position:1\": the first of each), got {sensor!r}")
    if kind not in FAULT_KINDS:
        raise ConfigError(f"{where}: kind: expected one of {', '.join(FAULT_KINDS)}, got {kind!r}")
    start = finite_float(table["start"], f"{where}: start")
    if start < 0.0:
        raise ConfigError(f"{where}: start: expected >= 0 s, got {start:g}")
    duration = (positive_float(table["duration"], f"{where}: duration", "s")
                if "duration" in table else math.inf)
    if kind in MAGNITUDE_FREE:
        if "magnitude" in table:
            raise ConfigError(f"{where}: magnitude: a {kind} fault takes none")
        return SensorFault(sensor, kind, start, duration)
    if "magnitude" not in table:
        raise ConfigError(f"{where}: magnitude: a {kind} fault needs one")
    limit, unit, scale = FAULT_LIMITS[signal]
    size = SIGNAL_SIZES[signal]
    value = table["magnitude"]
    magnitude = finite_vector(value if size > 1 or isinstance(value, list) else [value], size,
                              f"{where}: magnitude", f"{size} entries in {unit}")
    if max(abs(m) for m in magnitude) > limit:
        raise ConfigError(f"{where}: magnitude: |entries| above {limit:g} {unit}")
    if kind == "noise" and min(magnitude) < 0.0:
        raise ConfigError(f"{where}: magnitude: a noise level is >= 0")
    return SensorFault(sensor, kind, start, duration, tuple(m * scale for m in magnitude))


def load_scenario(path, vessel):
    """Read and validate a scenario file (see the module docstring)."""
    return scenario_from_dict(load_toml(path), str(path), vessel)


def step_and_impulse_scenario(vessel, duration=120.0, seed=0):
    """The demo's comparison: a step load at 20 s on top of ice impacts with no mean.

    The step (-40 N, 15 N, 10 N m) is scaled by F_total / 270 N to the vessel's
    thrusters, so the ADS sees the model-scale numbers.
    """
    scale = sum(t.max_thrust for t in vessel.thrusters) / 270.0
    step = StepLoad(20.0, tuple(scale * np.array([-40.0, 15.0, 10.0])))
    impacts = IceLoad(duration, vessel.length, seed=seed, mean=(0.0, 0.0, 0.0),
                      impact_force=(10.0 * scale, 60.0 * scale))
    return replace(Scenario(), duration=duration, seed=seed, load=LoadSum([step, impacts]))
