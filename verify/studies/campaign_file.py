"""Campaign files: designs and sweeps of their gains, scenarios and seeds, the runs of a study.

A campaign file reads (``aff formats campaign`` lists every key)::

    name = "smoke"
    seeds = [0, 1]                  # every run of every design and scenario, once per seed
    backend = "python"              # the DP computer the runs use

    [[design]]                      # a shipped design or a design file
    source = "ads-aff"
    family = "aff"                  # the label its fronts and medians gather under

    [[design.sweep]]                # a grid: every combination of every sweep's values
    key = "law.C2"                  # table.key of the design file
    scale = [0.5, 1.0, 2.0]         # times the design's own value (every entry of a list)

    [[design.sweep]]
    key = "rejection.mu"
    values = [1.0, 2.0, 4.0]        # or set to each value

    [[scenario]]                    # a vessel scenario, as aff simulate takes
    kind = "vessel"
    file = "scenario.toml"          # default: the default scenario; relative to this file
    duration = 60.0                 # s, in place of the scenario's

    [[scenario]]                    # the ice tank, as aff case-study ice takes
    kind = "ice"
    segment_length = 5.0            # m of ice per heading setpoint, in place of Table 5's 17

In place of a grid, a design may be sampled: its sweeps give ranges
(``range``, uniform, or ``scale_range``, log-uniform factors) and the
design says how many points to draw (``samples``), how (``sampling``: a
Latin hypercube, scipy.stats.qmc, or independent uniform draws) and from
which seed (``sample_seed``), so the same file always gives the same points.

Every design variant is validated when the file is read, and every
scenario with the vessel of every design, so a sweep that makes a design
invalid or a scenario that does not fit is a configuration error before any
run starts.
:func:`campaign_runs` lists the runs, each with a key (a digest of what it
depends on) that names it across interruptions and machines.
"""

import hashlib
import itertools
import json
import math
from copy import deepcopy
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from aff.design.design_file import design_from_dict, load_design
from aff.models.config import (check_keys, finite_float, load_named_or_file, positive_float,
                               whole_number)
from aff.models.errors import ConfigError
from aff.models.file_format import REQUIRED, FileFormat, Key, Table
from aff.models.vessel.mismatch import PlantScale
from aff.verify.simulation.scenario_file import MAX_PLANT_SCALE, load_scenario, plant_factors
from aff.verify.simulation.vessel import Scenario
from aff.verify.studies.ice_scenario import IceScenario, check_fits, load_ice_scenario

BACKENDS = ("python", "c")
"""The DP computers a campaign's runs can use: the Python reference, or the generated C step
(built once per machine and design: ``aff.verify.simulation.export_cache``)."""

SCENARIO_KINDS = ("vessel", "ice")
"""The scenarios a campaign's runs can use: those of ``aff simulate`` and the ice tank of
``aff case-study ice`` (``aff.verify.studies.ice_scenario``)."""

FIGURES = ("rms_position_error", "max_position_error", "rms_x_error", "rms_y_error",
           "max_abs_x_error", "max_abs_y_error", "rms_heading_error", "max_heading_error",
           "mean_abs_thrust", "thrust_variation_per_s", "rms_disturbance_estimation_error",
           "false_alarms", "faults", "faults_detected", "faults_isolated",
           "longest_detection_delay", "disturbance_tracking", "mean_ice_load", "rms_ice_load")
"""The figures a run's row can hold (``aff.verify.studies.campaign``), by the names of
``aff simulate --json`` and ``aff case-study ice --json``; a vector figure makes a column per
axis."""

SUMMARY_FIGURES = ("rms_position_error", "mean_abs_thrust", "thrust_variation_per_s")
"""The figures the summary's fronts need: a row keeps them whatever ``metrics`` says."""

SAMPLINGS = ("latin-hypercube", "random")
"""How a sampled design draws its points from its sweeps' ranges."""

MAX_SAMPLES = 10_000
"""Most points a sampled design draws."""

MAX_SEEDS = 1000
"""Most seeds a campaign lists."""

MAX_RUNS = 100_000
"""Most runs a campaign file may expand to."""

MAX_SWEEP_VALUES = 100
"""Most values one sweep lists."""

MAX_DURATION = 3600.0
"""Longest run [s] a campaign may ask for."""

CAMPAIGN_FORMAT = FileFormat("campaign", (
    "What `aff campaign FILE` runs (`verify/studies/campaign_file.py`): designs, each with an "
    "optional grid of sweeps over its design-file keys, scenarios and seeds; every combination "
    "is one run."), (
    Table("", "The campaign.", (
        Key("name", "string", "-", "the file's name", "a non-empty string",
            "names the campaign and its table"),
        Key("seeds", "[ints]", "-", "[0]", f"1 to {MAX_SEEDS} whole numbers, 0 to 2^31 - 1",
            "the seeds of every run (sensor noise, ice)"),
        Key("backend", "string", "-", '"python"', ", ".join(f'"{b}"' for b in BACKENDS),
            "the DP computer: the Python reference or the generated C step"),
        Key("metrics", "[strings]", "-", "every figure", ", ".join(FIGURES),
            "the figures each row keeps (besides " + ", ".join(SUMMARY_FIGURES)
            + ", which the fronts need)"),
        Key("design", "array of tables", "-", REQUIRED, "at least one", "the designs"),
        Key("scenario", "array of tables", "-", "one default vessel scenario", "at least one",
            "the scenarios"))),
    Table("[[design]]", "A design and its sweeps.", (
        Key("source", "string", "-", REQUIRED, "a shipped design or a design file",
            "the design (a path is taken from the campaign file's folder)"),
        Key("family", "string", "-", "the design's name", "a non-empty string",
            "the label its runs gather under (medians, fronts)"),
        Key("sweep", "array of tables", "-", "none", "",
            "the grid over its keys, or the ranges it samples"),
        Key("samples", "int", "-", "none: a grid", f"1 to {MAX_SAMPLES}",
            "points drawn from the sweeps' ranges (every sweep then gives a range)",
            (1, MAX_SAMPLES)),
        Key("sampling", "string", "-", '"latin-hypercube"',
            ", ".join(f'"{s}"' for s in SAMPLINGS), "how the points are drawn"),
        Key("sample_seed", "int", "-", "0", "0 to 2^31 - 1", "the seed of the draw",
            (0, 2 ** 31 - 1)))),
    Table("[[design.sweep]]", "One axis of a design's grid (`scale` or `values`) or of its "
          "sample (`scale_range` or `range`).", (
        Key("key", "string", "-", REQUIRED, "table.key of the design file", "what it varies"),
        Key("scale", "[floats]", "-", "none", f"1 to {MAX_SWEEP_VALUES} finite numbers",
            "factors on the design's own value (each entry of a list or matrix)"),
        Key("values", "[floats] or [lists]", "-", "none", f"1 to {MAX_SWEEP_VALUES} values",
            "the values to set"),
        Key("scale_range", "[float, float]", "-", "none", "0 < low <= high, finite",
            "factors drawn log-uniformly from [low, high]"),
        Key("range", "[float, float]", "-", "none", "low <= high, finite",
            "values drawn uniformly from [low, high]"))),
    Table("[[scenario]]", "A scenario the designs run in.", (
        Key("kind", "string", "-", '"vessel"', ", ".join(f'"{k}"' for k in SCENARIO_KINDS),
            "an `aff simulate` scenario, or the ice tank of `aff case-study ice`"),
        Key("file", "string", "-", "the kind's default", "a scenario file of its kind",
            "its file (taken from the campaign file's folder); a vessel scenario's [[fault]] "
            "tables make faulty runs"),
        Key("name", "string", "-", "the file's name, or the kind", "a string, one per scenario",
            "names it in the table"),
        Key("duration", "float", "s", "the scenario's", f"> 0, at most {MAX_DURATION:g}",
            "vessel only: the length of each run", (0.0, MAX_DURATION)),
        Key("segment_length", "float", "m", "the scenario's (17 m, Table 5)",
            "> 0; the run must stay in the tank",
            "ice only: the length of ice of every heading setpoint", (0.0, math.inf)),
        Key("mass_scale", "float or [3 floats]", "-", "the scenario's [plant]",
            f"> 0, at most {MAX_PLANT_SCALE:g}", "the simulated vessel's mass factors against "
            "the design's model, as a scenario's [plant] (with damping_scale, in place of it)",
            (0.0, MAX_PLANT_SCALE)),
        Key("damping_scale", "float or [3 floats]", "-", "the scenario's [plant]",
            f"> 0, at most {MAX_PLANT_SCALE:g}", "the same for its damping",
            (0.0, MAX_PLANT_SCALE)))),
))
"""The campaign file, table by table (``aff.models.file_format``)."""


@dataclass(frozen=True)
class DesignVariant:
    """One point of a design's grid: its validated document and the values swept to it."""

    family: str
    name: str
    document: dict
    swept: tuple      # ((key, value, scale?), ...): what the grid set, or the factor on it
    source: str       # what its relative paths are taken from, as design_from_dict takes it
    digest: str       # the design's digest (``Design.digest``)


@dataclass(frozen=True)
class ScenarioSpec:
    """A scenario of a campaign: its kind, file (None: the kind's default), name and what
    the campaign sets in it."""

    kind: str
    file: str
    name: str
    duration: float = None          # [s], vessel scenarios; None: the scenario's own
    segment_length: float = None    # [m], ice scenarios; None: the scenario's own
    plant: PlantScale = None        # the simulated vessel; None: the scenario's own

    def digest(self):
        """SHA-256 of the scenario's kind, file contents and settings (its run keys use it)."""
        text = Path(self.file).read_text() if self.file else ""
        return hashlib.sha256(json.dumps(
            [self.kind, self.duration, text]
            + ([self.segment_length] if self.segment_length else [])
            + ([self.plant.mass, self.plant.damping] if self.plant else [])).encode()).hexdigest()

    def scenario(self, vessel):
        """The scenario for a design of ``vessel``, before its seed is set: an
        ``aff.verify.simulation.vessel.Scenario`` or an ``IceScenario``.

        Raises
        ------
        ConfigError
            If its file is invalid, or the ice run does not fit the tank.
        """
        if self.kind == "ice":
            scenario = load_ice_scenario(self.file, vessel) if self.file else IceScenario()
            if self.segment_length:
                scenario = replace(scenario, segments=tuple(
                    (heading, self.segment_length) for heading, _ in scenario.segments))
                check_fits(scenario, "segment_length")
            if self.plant:
                scenario = replace(scenario, loop=replace(scenario.loop, plant=self.plant))
            return scenario
        scenario = load_scenario(self.file, vessel) if self.file else Scenario()
        return replace(scenario, duration=self.duration or scenario.duration,
                       plant=self.plant or scenario.plant)

    def sample_time(self, vessel):
        """The DP computer's sample time h [s] in this scenario."""
        scenario = self.scenario(vessel)
        return scenario.loop.sample_time if self.kind == "ice" else scenario.sample_time


@dataclass(frozen=True)
class Campaign:
    """A parsed campaign file."""

    name: str
    seeds: tuple
    backend: str
    designs: tuple       # DesignVariant, grid points of every design in file order
    scenarios: tuple     # ScenarioSpec
    metrics: tuple = None   # the figures its rows keep (FIGURES); None: every one


@dataclass(frozen=True)
class CampaignRun:
    """One run: a design variant in a scenario with a seed, and the key that names it."""

    index: int
    key: str
    design: DesignVariant
    scenario: ScenarioSpec
    seed: int
    backend: str
    scenario_digest: str        # :meth:`ScenarioSpec.digest`
    metrics: tuple = None       # as the campaign's


def _swept_document(document, key, value, scale, where):
    """A copy of a design document with ``key`` (table.key) set to ``value`` or scaled."""
    table_name, _, name = key.partition(".")
    if not table_name or not name:
        raise ConfigError(f"{where}: key {key!r}: expected table.key of the design file "
                          "(law.C2, rejection.mu)")
    swept = deepcopy(document)
    table = swept.setdefault(table_name, {})
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: key {key!r}: {table_name!r} is not a table of the design")
    if scale:
        if name not in table:
            raise ConfigError(f"{where}: key {key!r}: the design does not set it, so it has no "
                              "value to scale (use values)")
        table[name] = _scaled(table[name], value, f"{where}: key {key!r}")
    else:
        table[name] = value
    return swept


def _scaled(entry, factor, where):
    if isinstance(entry, list):
        return [_scaled(item, factor, where) for item in entry]
    if isinstance(entry, bool) or not isinstance(entry, (int, float)):
        raise ConfigError(f"{where}: its value {entry!r} is not a number to scale")
    return entry * factor


GRID_KINDS = ("scale", "values")
"""The keys of a [[design.sweep]] that list a grid axis."""

RANGE_KINDS = ("scale_range", "range")
"""The keys of a [[design.sweep]] that give a range to sample."""


def _sweep_axis(sweep, where):
    """(key, kind, entries) of one [[design.sweep]] table: kind one of GRID_KINDS (entries
    the values) or RANGE_KINDS (entries the range's two ends)."""
    if not isinstance(sweep, dict):
        raise ConfigError(f"{where}: expected a table")
    check_keys(sweep, CAMPAIGN_FORMAT.allowed("[[design.sweep]]"), where,
               CAMPAIGN_FORMAT.required("[[design.sweep]]"))
    given = [kind for kind in GRID_KINDS + RANGE_KINDS if kind in sweep]
    if len(given) != 1:
        raise ConfigError(f"{where}: expected one of {', '.join(GRID_KINDS + RANGE_KINDS)}"
                          + (f", got {' and '.join(given)}" if given else ""))
    (kind,) = given
    entries = sweep[kind]
    if not isinstance(sweep["key"], str):
        raise ConfigError(f"{where}: key: expected a string, got {sweep['key']!r}")
    if kind in RANGE_KINDS:
        if not isinstance(entries, list) or len(entries) != 2:
            raise ConfigError(f"{where}: {kind}: expected [low, high]")
        low, high = (finite_float(v, f"{where}: {kind}") for v in entries)
        if low > high or (kind == "scale_range" and low <= 0.0):
            raise ConfigError(f"{where}: {kind}: expected {'0 < ' * (kind == 'scale_range')}"
                              f"low <= high, got [{low:g}, {high:g}]")
        return sweep["key"], kind, (low, high)
    if not isinstance(entries, list) or not 1 <= len(entries) <= MAX_SWEEP_VALUES:
        raise ConfigError(f"{where}: {kind}: expected a list of 1 to {MAX_SWEEP_VALUES} values")
    if kind == "scale":
        entries = [finite_float(v, f"{where}: scale") for v in entries]
    return sweep["key"], kind, entries


def sample_points(ranges, samples, sampling, seed):
    """``samples`` points of the box ``ranges`` ((kind, low, high) per axis).

    A Latin hypercube (``scipy.stats.qmc.LatinHypercube``: each axis's range cut in
    ``samples`` equal slices, one point in each) or independent uniform draws, on
    [0, 1) per axis, mapped uniformly onto a ``range`` and log-uniformly onto a
    ``scale_range`` (factors: 0.5 and 2 are as far from 1).

    Returns
    -------
    (samples, len(ranges)) ndarray
    """
    if sampling == "latin-hypercube":
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(len(ranges), rng=np.random.default_rng(seed)).random(samples)
    else:
        unit = np.random.default_rng(seed).random((samples, len(ranges)))
    points = np.empty_like(unit)
    for axis, (kind, low, high) in enumerate(ranges):
        if kind == "scale_range":
            points[:, axis] = np.exp(np.log(low) + unit[:, axis] * (np.log(high) - np.log(low)))
        else:
            points[:, axis] = low + unit[:, axis] * (high - low)
    return points


def _label(key, value, scale):
    short = key.partition(".")[2]
    if isinstance(value, float):
        return f"{short}x{value:.4g}" if scale else f"{short}={value:.4g}"
    return f"{short}={json.dumps(value)}"


def _design_grid(entry, where):
    """(source, family, axes, draw) of one [[design]] table, its points not yet made: draw
    is None for a grid, else (samples, sampling, seed)."""
    if not isinstance(entry, dict):
        raise ConfigError(f"{where}: expected a table")
    check_keys(entry, CAMPAIGN_FORMAT.allowed("[[design]]"), where,
               CAMPAIGN_FORMAT.required("[[design]]"))
    source = entry["source"]
    if not isinstance(source, str):
        raise ConfigError(f"{where}: source: expected a design name or a file path")
    family = entry.get("family")
    if family is not None and (not isinstance(family, str) or not family):
        raise ConfigError(f"{where}: family: expected a non-empty string")
    sweeps = entry.get("sweep", [])
    if not isinstance(sweeps, list):
        raise ConfigError(f"{where}: sweep: expected an array of tables ([[design.sweep]])")
    axes = [_sweep_axis(sweep, f"{where}: sweep {k}") for k, sweep in enumerate(sweeps, 1)]
    ranged = [kind in RANGE_KINDS for _, kind, _ in axes]
    if "samples" not in entry:
        for key in ("sampling", "sample_seed"):
            if key in entry:
                raise ConfigError(f"{where}: {key}: only with samples (a sampled design)")
        if any(ranged):
            raise ConfigError(f"{where}: samples: a sweep gives a range, so the design needs "
                              "the number of points to draw from it")
        return source, family, axes, None
    samples = whole_number(entry["samples"], f"{where}: samples", 1, MAX_SAMPLES)
    if not axes or not all(ranged):
        raise ConfigError(f"{where}: samples: a sampled design's sweeps all give a range "
                          f"({' or '.join(RANGE_KINDS)})")
    sampling = entry.get("sampling", SAMPLINGS[0])
    if sampling not in SAMPLINGS:
        raise ConfigError(f"{where}: sampling: expected one of {', '.join(SAMPLINGS)}, "
                          f"got {sampling!r}")
    seed = whole_number(entry.get("sample_seed", 0), f"{where}: sample_seed", 0, 2 ** 31 - 1)
    return source, family, axes, (samples, sampling, seed)


def _grid_points(axes, draw):
    """Each point of a design's grid or sample: ((key, value, scale?), ...) per point."""
    if draw is None:
        return [tuple((key, value, kind == "scale") for (key, kind, _), value in zip(axes, point))
                for point in itertools.product(*(entries for _, _, entries in axes))]
    points = sample_points([(kind, *entries) for _, kind, entries in axes], *draw)
    return [tuple((key, float(value), kind == "scale_range")
                  for (key, kind, _), value in zip(axes, point)) for point in points]


def _point_count(axes, draw):
    return draw[0] if draw else math.prod(len(entries) for _, _, entries in axes)


def _design_variants(grid, where, folder):
    """The validated points of one design's grid or sample (:func:`_design_grid`), each with
    its design."""
    source, family, axes, draw = grid
    path = Path(source) if Path(source).is_absolute() else folder / source
    source = str(path) if path.suffix == ".toml" else source
    try:
        base = load_design(source)
    except ConfigError as error:
        raise ConfigError(f"{where}: source: {error}") from None
    family = family or base.name
    variants = []
    for number, point in enumerate(_grid_points(axes, draw), 1):
        document = dict(base.document)
        for key, value, scale in point:
            document = _swept_document(document, key, value, scale, where)
        labels = [f"#{number}"] * (draw is not None)      # drawn values may round alike
        labels += [_label(key, value, scale) for key, value, scale in point]
        name = base.name + (f"[{','.join(labels)}]" if labels else "")
        document["name"] = name
        try:
            design = design_from_dict(document, source)           # refuse it now, not mid-run
        except ConfigError as error:
            raise ConfigError(f"{where}: {name}: {error}") from None
        variants.append((DesignVariant(family, name, document, point, source, design.digest),
                         design))
    return variants


def _scenario(entry, where, folder):
    if not isinstance(entry, dict):
        raise ConfigError(f"{where}: expected a table")
    check_keys(entry, CAMPAIGN_FORMAT.allowed("[[scenario]]"), where)
    kind = entry.get("kind", "vessel")
    if kind not in SCENARIO_KINDS:
        raise ConfigError(f"{where}: kind: expected one of {', '.join(SCENARIO_KINDS)}, "
                          f"got {kind!r}")
    file = entry.get("file")
    if file is not None:
        if not isinstance(file, str):
            raise ConfigError(f"{where}: file: expected a path")
        path = Path(file) if Path(file).is_absolute() else folder / file
        if not path.is_file():
            raise ConfigError(f"{where}: file: {path} does not exist")
        file = str(path)
    name = entry.get("name", Path(file).stem if file else kind)
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{where}: name: expected a non-empty string")
    settings = {}
    for key, unit, own_kind in (("duration", "s", "vessel"), ("segment_length", "m", "ice")):
        if key in entry:
            if kind != own_kind:
                raise ConfigError(f"{where}: {key}: only for {own_kind} scenarios (this one "
                                  f"is {kind!r})")
            settings[key] = positive_float(entry[key], f"{where}: {key}", unit,
                                           at_most=MAX_DURATION if key == "duration" else None)
    if "mass_scale" in entry or "damping_scale" in entry:
        settings["plant"] = PlantScale(*(plant_factors(entry.get(key, 1.0), f"{where}: {key}")
                                         for key in ("mass_scale", "damping_scale")))
    return ScenarioSpec(kind, file, name, **settings)


def campaign_from_dict(document, source, folder=Path(".")):
    """Validate a parsed campaign document; ``folder`` is where its relative paths start.

    Raises
    ------
    ConfigError
        Naming the field and the reason.
    """
    check_keys(document, CAMPAIGN_FORMAT.allowed(""), source, CAMPAIGN_FORMAT.required(""))
    seeds = document.get("seeds", [0])
    if not isinstance(seeds, list) or not 1 <= len(seeds) <= MAX_SEEDS:
        raise ConfigError(f"{source}: seeds: expected a list of 1 to {MAX_SEEDS} whole numbers")
    seeds = tuple(whole_number(s, f"{source}: seeds", 0, 2 ** 31 - 1) for s in seeds)
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"{source}: seeds: a seed is listed twice")
    backend = document.get("backend", "python")
    if backend not in BACKENDS:
        raise ConfigError(f"{source}: backend: expected one of {', '.join(BACKENDS)}, "
                          f"got {backend!r}")
    entries = document["design"]
    if not isinstance(entries, list) or not entries:
        raise ConfigError(f"{source}: design: expected an array of tables ([[design]])")
    grids = [_design_grid(entry, f"{source}: design {k}") for k, entry in enumerate(entries, 1)]
    scenarios = document.get("scenario", [{}])
    if not isinstance(scenarios, list) or not scenarios:
        raise ConfigError(f"{source}: scenario: expected an array of tables ([[scenario]])")
    scenarios = tuple(_scenario(entry, f"{source}: scenario {k}", folder)
                      for k, entry in enumerate(scenarios, 1))
    if len({s.name for s in scenarios}) != len(scenarios):
        raise ConfigError(f"{source}: scenario: two scenarios have one name (give them names)")
    if len({s.digest() for s in scenarios}) != len(scenarios):
        raise ConfigError(f"{source}: scenario: two scenarios are the same (same kind, file "
                          "and settings): their runs would be the same runs")
    points = sum(_point_count(axes, draw) for _, _, axes, draw in grids)
    runs = points * len(scenarios) * len(seeds)
    if runs > MAX_RUNS:
        raise ConfigError(f"{source}: {runs} runs: expected at most {MAX_RUNS}")
    validated = [pair for k, grid in enumerate(grids, 1)
                 for pair in _design_variants(grid, f"{source}: design {k}", folder)]
    designs = [variant for variant, _ in validated]
    if len({variant.name for variant in designs}) != len(designs):
        raise ConfigError(f"{source}: design: two designs of the grid have one name (list a "
                          "design once, or give its sweeps distinct values)")
    vessels = {design.vessel.name: design.vessel for _, design in validated}
    for spec in scenarios:                           # every scenario fits every design's hull
        for vessel in vessels.values():
            try:
                scenario = spec.scenario(vessel)
            except ConfigError as error:
                raise ConfigError(f"{source}: scenario {spec.name}: {error}") from None
        if (backend == "c" and spec.kind == "vessel" and scenario.motion_source != "observer"
                and any(design.law_family.feedforward for _, design in validated)):
            raise ConfigError(f"{source}: scenario {spec.name}: the C backend runs the exported "
                              "DP computer, which measures through the observer; its "
                              f"motion_source is {scenario.motion_source!r}")
    name = document.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{source}: name: expected a non-empty string")
    metrics = document.get("metrics")
    if metrics is not None:
        if not isinstance(metrics, list) or not metrics:
            raise ConfigError(f"{source}: metrics: expected a non-empty list of figure names")
        unknown = [m for m in metrics if m not in FIGURES]
        if unknown:
            raise ConfigError(f"{source}: metrics: unknown figure {unknown[0]!r}; figures: "
                              f"{', '.join(FIGURES)}")
        metrics = tuple(dict.fromkeys([*SUMMARY_FIGURES, *metrics]))
    return Campaign(name, seeds, backend, tuple(designs), scenarios, metrics)


CAMPAIGN_DIR = Path(__file__).parent / "campaigns"
"""The shipped campaigns (``aff campaign NAME``)."""


def load_campaign(spec):
    """Read and validate a shipped campaign (by name) or a campaign file
    (:func:`campaign_from_dict`); a relative path in it is taken from its folder."""
    def build(document, source):
        folder = Path(source).parent if source.endswith(".toml") else CAMPAIGN_DIR
        return campaign_from_dict(document, source, folder)

    return load_named_or_file(spec, CAMPAIGN_DIR, "campaign", "campaigns", build)


def campaign_runs(campaign):
    """Every run of a campaign, designs outermost, then scenarios, then seeds.

    A run's ``key`` is a digest of its design document, its scenario
    (:meth:`ScenarioSpec.digest`), its seed, the backend and the figures its row
    keeps (when the campaign chooses them): two runs with one key make the
    same row, whichever campaign or machine of the same workbench runs them.
    """
    runs = []
    digests = {spec.name: spec.digest() for spec in campaign.scenarios}
    for design, scenario, seed in itertools.product(campaign.designs, campaign.scenarios,
                                                    campaign.seeds):
        kept = [list(campaign.metrics)] if campaign.metrics else []
        key = hashlib.sha256(json.dumps(
            [design.document, digests[scenario.name], seed, campaign.backend, *kept],
            sort_keys=True).encode()).hexdigest()
        runs.append(CampaignRun(len(runs), key, design, scenario, seed, campaign.backend,
                                digests[scenario.name], campaign.metrics))
    return runs
