"""The DP-in-ice scenario of Section V-C: a numerical ice tank and the Table 5 setpoints.

A scenario file reads (every key optional; the defaults are the paper's
case: Table 7 ice, Table 5 setpoints, the Table 2 hull)::

    seed = 0                      # first seed: the ice field and the sensor noise
    sample_time = 0.02            # s (the 50 Hz of Section V)
    substeps = 2                  # engine and RK4 steps per sample

    [tank]
    length = 78.0                 # m (HSVA's large ice tank is 78 m x 10 m)
    width = 10.0                  # m
    start = [8.0, 5.0]            # m, CO in the tank at the start (the NED origin)
    clearance = 0.05              # m, open water around the hull at the start
    active_range = 10.0           # m along the tank from CO; the ice beyond is held still

    [ice]                         # Table 7
    density = 900.0               # kg/m^3
    thickness = 0.04              # m
    concentration = 0.85          # fraction of the tank covered
    floe_size = [0.5, 1.5]        # m, min and max
    drift_speed = 0.047           # m/s, the positioning frame through the ice

    [materials]                   # aff.models.ice.tank.TankMaterials
    ice_friction = 0.35           # ice-ice
    hull_friction = 0.10          # ice-hull
    wall_friction = 0.30          # ice-wall
    drag_time = 40.0              # s, e-folding time of a floe's velocity in water
    flexural_strength = 45.9e3    # Pa (Table 7)
    breaking_coefficient = 1.0    # c of the bending load c sigma_f h^2
    breaking_time = 0.2           # s, how long a push must last to break a floe
    rubble_size = 0.25            # m, smaller pieces are pushed under the hull

    [hull]                        # Table 2, model scale
    length = 6.67                 # m, in the waterline
    beam = 1.37                   # m
    stem_angle = 45.0             # deg, the bow's sides to the centre line (waterline)
    frame_angle = 45.0            # deg, the hull's sides to the horizontal (ice bending)

    [[segment]]                   # Table 5: heading setpoints, each for a length of ice
    heading = 0.0                 # deg
    length = 17.0                 # m

    [noise]                       # as in an `aff simulate` scenario
    [thrusters]                   # as in an `aff simulate` scenario
    [plant]                       # as in an `aff simulate` scenario

The positioning frame {n} moves along the tank (+x) at the drift speed; the
vessel holds the origin of {n} at each segment's heading, so each segment
lasts its length over the drift speed.
"""

import math
from dataclasses import dataclass, field, replace

from aff.models.config import check_keys, finite_float, finite_vector, load_toml
from aff.models.errors import ConfigError
from aff.models.file_format import REQUIRED, FileFormat, Key, Table
from aff.models.ice.field import IceConditions, managed_ice_field
from aff.models.ice.tank import (IceTank, IceTankPlant, TankMaterials, breaking_load,
                                 waterline_polygon)
from aff.verify.simulation.scenario_file import MAX_DURATION, SCENARIO_FORMAT, scenario_from_dict
from aff.verify.simulation.vessel import Scenario

TABLE_5 = ((0.0, 17.0), (5.0, 17.0), (10.0, 17.0))
"""Heading setpoints [deg] and the length of ice [m] each is held for (Table 5)."""

ENGINE_STEPS = 2
"""Contact-engine (and RK4) steps per 20 ms sample by default: the engine runs at 100 Hz."""

ADS_HULL = (6.67, 1.37, 45.0, 45.0)
"""Waterline length [m], beam [m], stem and frame angles [deg] of the ADS, model scale (Table 2)."""


@dataclass(frozen=True)
class IceScenario:
    """A DP-in-ice run: tank, ice, hull, setpoints and the closed loop's settings."""

    tank_size: tuple = (78.0, 10.0)          # length, width [m]
    start: tuple = (8.0, 5.0)                # CO in the tank at the start [m]
    clearance: float = 0.05                  # [m]
    active_range: float = 10.0               # floes beyond this along the tank are held [m]
    conditions: IceConditions = IceConditions()
    materials: TankMaterials = TankMaterials()
    hull: tuple = ADS_HULL                   # length, beam [m], stem, frame angle [deg]
    segments: tuple = TABLE_5                # (heading [deg], length [m]) pairs
    loop: Scenario = field(default_factory=lambda: Scenario(substeps=ENGINE_STEPS))
    seed: int = 0

    @property
    def duration(self):
        """Length of the run [s]: the ice travelled over the drift speed."""
        return sum(length for _, length in self.segments) / self.conditions.drift_speed

    def closed_loop(self, seed):
        """The closed-loop settings of one seed: Table 5 setpoints in the drifting frame."""
        times, setpoints = 0.0, []
        for heading, length in self.segments:
            setpoints.append((times, (0.0, 0.0, math.radians(heading))))
            times += length / self.conditions.drift_speed
        return replace(self.loop, duration=self.duration, seed=seed, setpoints=tuple(setpoints),
                       drift_velocity=(self.conditions.drift_speed, 0.0))

    def plant(self, vessel, seed):
        """The vessel in a fresh tank whose ice field is drawn from ``seed``.

        Returns
        -------
        aff.models.ice.tank.IceTankPlant
        """
        length, width = self.tank_size
        ice = managed_ice_field(length, width, self.conditions, seed=seed)
        hull = waterline_polygon(self.hull[0], self.hull[1], math.radians(self.hull[2]))
        rigid = vessel.rigid_body_mass
        tank = IceTank(ice, hull, rigid[0, 0], rigid[2, 2], (*self.start, 0.0),
                       self.materials, self.clearance, math.radians(self.hull[3]),
                       self.active_range)
        return IceTankPlant(vessel, tank, self.start, self.loop.sample_time, self.loop.substeps)


ICE_RANGES = {"tank": 1000.0, "active_range": 1000.0, "density": 2000.0, "thickness": 10.0,
              "drift_speed": 10.0, "floe_size": 100.0, "hull": 1000.0, "angle": 90.0,
              "segment": 10_000.0}
"""Largest values: tank sides and the active range [m] (the engine holds every floe of the
tank), ice density [kg/m^3], thickness [m], drift speed [m/s], floe size [m], hull length and
beam [m], hull angles [deg], and a segment's length [m]."""


MAX_FLOES = 20_000
"""Most floes a tank may hold (the default holds about 660): each is a body of the engine."""


_MATERIAL_MEANINGS = {
    "ice_friction": ("-", "0 to 2", "Coulomb coefficient ice-ice"),
    "hull_friction": ("-", "0 to 2", "ice-hull"),
    "wall_friction": ("-", "0 to 2", "ice-tank wall"),
    "drag_time": ("s", "> 0", "e-folding time of a free floe's velocity in water"),
    "flexural_strength": ("Pa", "> 0", "sigma_f (Table 7)"),
    "breaking_coefficient": ("-", "> 0", "c of the bending load c sigma_f h^2"),
    "breaking_time": ("s", "> 0", "how long a push must last to break a floe"),
    "rubble_size": ("m", "> 0", "pieces smaller than this are pushed under the hull")}


def _format():
    """The ice scenario file's :class:`aff.models.file_format.FileFormat`."""
    defaults, loop = IceScenario(), SCENARIO_FORMAT.table("")
    conditions, materials = defaults.conditions, TankMaterials()

    def positive(name, unit, default, largest, meaning):
        return Key(name, "float", unit, f"{default:g}", f"> 0, at most {largest:g}", meaning,
                   (0.0, largest))

    return FileFormat("ice scenario", (
        "The DP-in-ice case study of Section V-C: `aff case-study ice --scenario FILE` "
        "(`verify/studies/ice_scenario.py`). Every key is optional; the defaults are the "
        "paper's case (Table 7 ice, Table 5 setpoints, the Table 2 hull)."), (
        Table("", "The runs.", (
            *(key for key in loop.keys if key.name in ("seed", "sample_time")),
            Key("substeps", "int", "-", f"{ENGINE_STEPS}", "1 to 100",
                "contact-engine and RK4 steps per sample", (1, 100)),
            Key("tank", "table", "-", "see [tank]", "", "the tank"),
            Key("ice", "table", "-", "see [ice]", "", "the ice (Table 7)"),
            Key("materials", "table", "-", "see [materials]", "", "contact and breaking"),
            Key("hull", "table", "-", "see [hull]", "", "the waterline hull (Table 2)"),
            Key("segment", "array of tables", "-", "Table 5", "",
                "heading setpoints, each for a length of ice"),
            Key("noise", "table", "-", "as a scenario's", "", "the sensors' noise"),
            Key("thrusters", "table", "-", "as a scenario's", "", "the thrusters' dynamics"),
            Key("plant", "table", "-", "as a scenario's", "",
                "how the simulated vessel differs from the design's model"))),
        Table("[tank]", "The numerical ice tank (HSVA's large tank is 78 m x 10 m).", (
            positive("length", "m", defaults.tank_size[0], ICE_RANGES["tank"],
                     "along the drift, at least twice the largest floe"),
            positive("width", "m", defaults.tank_size[1], ICE_RANGES["tank"],
                     "across it, at least twice the largest floe"),
            Key("start", "[2 floats]", "m", f"[{defaults.start[0]:g}, {defaults.start[1]:g}]",
                "inside the tank, the run too", "CO in the tank at the start (the NED origin)"),
            Key("clearance", "float", "m", f"{defaults.clearance:g}", "0 to 1",
                "open water around the hull at the start", (0.0, 1.0)),
            positive("active_range", "m", defaults.active_range, ICE_RANGES["active_range"],
                     "along the tank from CO, the floes that move (beyond: held still); "
                     "clears the hull by two of the largest floes"))),
        Table("[ice]", "The ice (Table 7).", (
            positive("density", "kg/m^3", conditions.density, ICE_RANGES["density"],
                     "of the floes"),
            positive("thickness", "m", conditions.thickness, ICE_RANGES["thickness"],
                     "of the floes"),
            Key("concentration", "float", "-", f"{conditions.concentration:g}",
                f"between 0 and 1, at most {MAX_FLOES} floes in the tank",
                "fraction of the tank covered", (0.0, 1.0)),
            Key("floe_size", "[min, max]", "m", f"[{conditions.floe_size[0]:g}, "
                f"{conditions.floe_size[1]:g}]", f"0 < min < max <= {ICE_RANGES['floe_size']:g}",
                "range of the floes' sizes"),
            positive("drift_speed", "m/s", conditions.drift_speed, ICE_RANGES["drift_speed"],
                     "of the positioning frame through the ice"))),
        Table("[materials]", "Contact, breaking and drag (`aff.models.ice.tank.TankMaterials`).",
              tuple(Key(key, "float", unit, f"{getattr(materials, key):g}", allowed, meaning,
                        (0.0, 2.0) if allowed == "0 to 2" else ())
                    for key, (unit, allowed, meaning) in _MATERIAL_MEANINGS.items())),
        Table("[hull]", "The waterline hull (Table 2, model scale).", (
            positive("length", "m", defaults.hull[0], ICE_RANGES["hull"], "in the waterline"),
            positive("beam", "m", defaults.hull[1], ICE_RANGES["hull"], "in the waterline"),
            positive("stem_angle", "deg", defaults.hull[2], ICE_RANGES["angle"],
                     "the bow's sides to the centre line (waterline)"),
            Key("frame_angle", "float", "deg", f"{defaults.hull[3]:g}", "> 0, below 90",
                "the hull's sides to the horizontal (ice bending)", (0.0, ICE_RANGES["angle"])))),
        Table("[[segment]]", "A heading setpoint held for a length of ice (Table 5); each "
              "lasts its length over the drift speed.", (
            Key("heading", "float", "deg", "0", "finite", "the heading setpoint"),
            Key("length", "float", "m", REQUIRED, f"> 0, at most {ICE_RANGES['segment']:g}, "
                "one sample at the drift speed at least", "of ice it is held for",
                (0.0, ICE_RANGES["segment"])))),
        SCENARIO_FORMAT.table("[noise]"), SCENARIO_FORMAT.table("[thrusters]"),
        SCENARIO_FORMAT.table("[plant]"),
    ))


def _positive(table, key, where, unit, default, at_most):
    value = finite_float(table.get(key, default), f"{where} {key}")
    if not 0.0 < value <= at_most:
        raise ConfigError(f"{where} {key}: expected > 0 {unit} and at most {at_most:g}, got "
                          f"{value:g}")
    return value


ICE_SCENARIO_FORMAT = _format()
"""The ice scenario file, table by table (``aff.models.file_format``)."""


def ice_scenario_from_dict(document, source, vessel):
    """Validate a parsed ice scenario (see the module docstring).

    Raises
    ------
    ConfigError
        Naming the field and the reason.
    """
    check_keys(document, ICE_SCENARIO_FORMAT.allowed(""), source)
    defaults = IceScenario()
    loop_keys = ("seed", "sample_time", "substeps", "noise", "thrusters", "plant")
    loop = scenario_from_dict({"substeps": ENGINE_STEPS}
                              | {k: document[k] for k in loop_keys if k in document}, source,
                              vessel)
    tank = document.get("tank", {})
    where = f"{source}: [tank]"
    check_keys(tank, ICE_SCENARIO_FORMAT.allowed("[tank]"), where)
    size = tuple(_positive(tank, key, where, "m", default, ICE_RANGES["tank"])
                 for key, default in zip(("length", "width"), defaults.tank_size))
    start = finite_vector(tank.get("start", list(defaults.start)), 2, f"{where} start",
                          "x, y in m")
    clearance = finite_float(tank.get("clearance", defaults.clearance), f"{where} clearance")
    if not 0.0 <= clearance <= 1.0:
        raise ConfigError(f"{where} clearance: expected 0 to 1 m, got {clearance:g}")
    active_range = _positive(tank, "active_range", where, "m", defaults.active_range,
                             ICE_RANGES["active_range"])

    ice = document.get("ice", {})
    where = f"{source}: [ice]"
    check_keys(ice, ICE_SCENARIO_FORMAT.allowed("[ice]"), where)
    base = defaults.conditions
    floe_size = finite_vector(ice.get("floe_size", list(base.floe_size)), 2, f"{where} floe_size",
                              "[min, max] in m")
    if not 0.0 < floe_size[0] < floe_size[1] <= ICE_RANGES["floe_size"]:
        raise ConfigError(f"{where} floe_size: expected 0 < min < max <= "
                          f"{ICE_RANGES['floe_size']:g} m, got {list(floe_size)}")
    concentration = finite_float(ice.get("concentration", base.concentration),
                                 f"{where} concentration")
    if not 0.0 < concentration < 1.0:
        raise ConfigError(f"{where} concentration: expected a fraction in (0, 1), got "
                          f"{concentration:g}")
    conditions = IceConditions(_positive(ice, "density", where, "kg/m^3", base.density,
                                         ICE_RANGES["density"]),
                               _positive(ice, "thickness", where, "m", base.thickness,
                                         ICE_RANGES["thickness"]),
                               concentration, floe_size,
                               _positive(ice, "drift_speed", where, "m/s", base.drift_speed,
                                         ICE_RANGES["drift_speed"]))
    floes = size[0] * size[1] * concentration / ((floe_size[0] + floe_size[1]) / 2.0) ** 2
    if floes > MAX_FLOES:
        raise ConfigError(f"{where}: a {size[0]:g} x {size[1]:g} m tank of floes "
                          f"{floe_size[0]:g}-{floe_size[1]:g} m holds about {floes:.3g} floes; "
                          f"expected at most {MAX_FLOES} (a smaller tank or larger floes)")
    if min(size) < 2.0 * floe_size[1]:
        raise ConfigError(f"{source}: [tank]: each side must be at least twice the largest "
                          f"floe, {floe_size[1]:g} m")

    materials = document.get("materials", {})
    where = f"{source}: [materials]"
    check_keys(materials, ICE_SCENARIO_FORMAT.allowed("[materials]"), where)
    try:
        tank_materials = TankMaterials(**{key: finite_float(value, f"{where} {key}")
                                          for key, value in materials.items()})
    except ValueError as error:
        raise ConfigError(f"{where} {error}") from None

    hull = document.get("hull", {})
    where = f"{source}: [hull]"
    check_keys(hull, ICE_SCENARIO_FORMAT.allowed("[hull]"), where)
    shape = tuple(_positive(hull, key, where, unit, default, ICE_RANGES[kind])
                  for key, unit, default, kind in
                  zip(("length", "beam", "stem_angle", "frame_angle"), ("m", "m", "deg", "deg"),
                      defaults.hull, ("hull", "hull", "angle", "angle")))
    if not shape[3] < 90.0:
        raise ConfigError(f"{where} frame_angle: expected below 90 deg, got {shape[3]:g}")
    try:
        waterline_polygon(shape[0], shape[1], math.radians(shape[2]))
        breaking_load(tank_materials, conditions.thickness, math.radians(shape[3]))
    except ValueError as error:
        raise ConfigError(f"{where} {error}") from None

    segments = defaults.segments
    if "segment" in document:
        entries = document["segment"]
        if not isinstance(entries, list) or not entries or not all(
                isinstance(e, dict) for e in entries):
            raise ConfigError(f"{source}: 'segment' must be a non-empty array of tables "
                              "([[segment]])")
        segments = []
        for index, entry in enumerate(entries, start=1):
            where = f"{source}: segment {index}"
            check_keys(entry, ICE_SCENARIO_FORMAT.allowed("[[segment]]"), where,
                       required=ICE_SCENARIO_FORMAT.required("[[segment]]"))
            segments.append((finite_float(entry.get("heading", 0.0), f"{where} heading"),
                             _positive(entry, "length", where, "m", None,
                                       ICE_RANGES["segment"])))
        segments = tuple(segments)

    reach = shape[0] / 2.0
    if active_range < reach + 2.0 * floe_size[1]:
        raise ConfigError(f"{source}: [tank] active_range: {active_range:g} m does not clear "
                          f"the hull ({reach:g} m from CO) by two of the largest floes "
                          f"({2.0 * floe_size[1]:g} m)")
    scenario = IceScenario(size, start, clearance, active_range, conditions, tank_materials,
                           shape, segments, loop, loop.seed)
    check_fits(scenario, source)
    return scenario


def check_fits(scenario, source):
    """That each segment lasts a sample at least, and the run stays inside the tank and
    within the longest duration accepted.

    Raises
    ------
    ConfigError
        Naming ``source``, if it does not.
    """
    speed, h = scenario.conditions.drift_speed, scenario.loop.sample_time
    for index, (_, segment) in enumerate(scenario.segments, start=1):
        if segment < speed * h:                     # the setpoint would hold for no sample
            raise ConfigError(f"{source}: segment {index}: length {segment:g} m passes in "
                              f"{segment / speed:g} s at the drift speed, less than one "
                              f"sample (h = {h:g} s); expected at least {speed * h:g} m")
    length, width = scenario.tank_size
    x, y = scenario.start
    travel = sum(length for _, length in scenario.segments)
    reach = scenario.hull[0] / 2.0
    if not (reach <= x and x + travel + reach <= length and reach <= y <= width - reach):
        raise ConfigError(f"{source}: [tank]: a hull reaching {reach:g} m from CO, starting at "
                          f"({x:g}, {y:g}) m and travelling {travel:g} m, leaves the "
                          f"{length:g} x {width:g} m tank")
    if scenario.duration > MAX_DURATION:
        raise ConfigError(f"{source}: the segments take {scenario.duration:g} s at the drift "
                          f"speed; expected at most {MAX_DURATION:g} s")


def load_ice_scenario(path, vessel):
    """Read and validate an ice scenario file (see the module docstring)."""
    return ice_scenario_from_dict(load_toml(path), str(path), vessel)
