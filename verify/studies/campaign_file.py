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

Every design variant is validated when the file is read, so a sweep that
makes a design invalid is a configuration error before any run starts.
:func:`campaign_runs` lists the runs, each with a key (a digest of what it
depends on) that names it across interruptions and machines.
"""

import hashlib
import itertools
import json
import math
from copy import deepcopy
from dataclasses import dataclass
from pathlib import Path

from aff.design.design_file import design_from_dict, load_design
from aff.models.config import (check_keys, finite_float, load_named_or_file, positive_float,
                               whole_number)
from aff.models.errors import ConfigError
from aff.models.file_format import REQUIRED, FileFormat, Key, Table

BACKENDS = ("python",)
"""The DP computers a campaign's runs can use: the Python reference (the generated C, built
once per worker and design, is to come)."""

SCENARIO_KINDS = ("vessel",)
"""The scenarios a campaign's runs can use: those of ``aff simulate`` (the ice tank's, of
``aff case-study ice``, are to come)."""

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
            "the DP computer: the Python reference"),
        Key("design", "array of tables", "-", REQUIRED, "at least one", "the designs"),
        Key("scenario", "array of tables", "-", "one default vessel scenario", "at least one",
            "the scenarios"))),
    Table("[[design]]", "A design and its sweeps.", (
        Key("source", "string", "-", REQUIRED, "a shipped design or a design file",
            "the design (a path is taken from the campaign file's folder)"),
        Key("family", "string", "-", "the design's name", "a non-empty string",
            "the label its runs gather under (medians, fronts)"),
        Key("sweep", "array of tables", "-", "none", "", "the grid over its keys"))),
    Table("[[design.sweep]]", "One axis of a design's grid: `scale` or `values`.", (
        Key("key", "string", "-", REQUIRED, "table.key of the design file", "what it varies"),
        Key("scale", "[floats]", "-", "none", f"1 to {MAX_SWEEP_VALUES} finite numbers",
            "factors on the design's own value (each entry of a list or matrix)"),
        Key("values", "[floats] or [lists]", "-", "none", f"1 to {MAX_SWEEP_VALUES} values",
            "the values to set"))),
    Table("[[scenario]]", "A scenario the designs run in.", (
        Key("kind", "string", "-", '"vessel"', ", ".join(f'"{k}"' for k in SCENARIO_KINDS),
            "an `aff simulate` scenario"),
        Key("file", "string", "-", "the kind's default", "a scenario file",
            "its file (taken from the campaign file's folder)"),
        Key("name", "string", "-", "the file's name, or the kind", "a string, one per scenario",
            "names it in the table"),
        Key("duration", "float", "s", "the scenario's", f"> 0, at most {MAX_DURATION:g}",
            "the length of each run", (0.0, MAX_DURATION)))),
))
"""The campaign file, table by table (``aff.models.file_format``)."""


@dataclass(frozen=True)
class DesignVariant:
    """One point of a design's grid: its validated document and the values swept to it."""

    family: str
    name: str
    document: dict
    swept: tuple      # ((key, value), ...): what the grid set
    source: str       # what its relative paths are taken from, as design_from_dict takes it


@dataclass(frozen=True)
class ScenarioSpec:
    """A scenario of a campaign: its kind, file (None: the kind's default), name, duration."""

    kind: str
    file: str
    name: str
    duration: float     # [s]; None: the scenario's own

    def digest(self):
        """SHA-256 of the scenario's kind, duration and file contents (its run keys use it)."""
        text = Path(self.file).read_text() if self.file else ""
        return hashlib.sha256(json.dumps([self.kind, self.duration, text]).encode()).hexdigest()


@dataclass(frozen=True)
class Campaign:
    """A parsed campaign file."""

    name: str
    seeds: tuple
    backend: str
    designs: tuple       # DesignVariant, grid points of every design in file order
    scenarios: tuple     # ScenarioSpec


@dataclass(frozen=True)
class CampaignRun:
    """One run: a design variant in a scenario with a seed, and the key that names it."""

    index: int
    key: str
    design: DesignVariant
    scenario: ScenarioSpec
    seed: int
    backend: str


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


def _sweep_axis(sweep, where):
    """(key, [(value, scale?)]) of one [[design.sweep]] table."""
    if not isinstance(sweep, dict):
        raise ConfigError(f"{where}: expected a table")
    check_keys(sweep, CAMPAIGN_FORMAT.allowed("[[design.sweep]]"), where,
               CAMPAIGN_FORMAT.required("[[design.sweep]]"))
    if ("scale" in sweep) == ("values" in sweep):
        raise ConfigError(f"{where}: expected one of scale and values")
    kind = "scale" if "scale" in sweep else "values"
    values = sweep[kind]
    if not isinstance(values, list) or not 1 <= len(values) <= MAX_SWEEP_VALUES:
        raise ConfigError(f"{where}: {kind}: expected a list of 1 to {MAX_SWEEP_VALUES} values")
    if kind == "scale":
        values = [finite_float(v, f"{where}: scale") for v in values]
    if not isinstance(sweep["key"], str):
        raise ConfigError(f"{where}: key: expected a string, got {sweep['key']!r}")
    return sweep["key"], [(value, kind == "scale") for value in values]


def _label(key, value, scale):
    short = key.partition(".")[2]
    return f"{short}x{value:g}" if scale else f"{short}={json.dumps(value)}"


def _design_grid(entry, where):
    """(source, family, axes) of one [[design]] table, its grid not yet expanded."""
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
    return source, family, [_sweep_axis(sweep, f"{where}: sweep {k}")
                            for k, sweep in enumerate(sweeps, 1)]


def _design_variants(grid, where, folder):
    """The validated points of one design's grid (:func:`_design_grid`)."""
    source, family, axes = grid
    path = Path(source) if Path(source).is_absolute() else folder / source
    source = str(path) if path.suffix == ".toml" else source
    try:
        base = load_design(source)
    except ConfigError as error:
        raise ConfigError(f"{where}: source: {error}") from None
    family = family or base.name
    variants = []
    for point in itertools.product(*(values for _, values in axes)):
        document = dict(base.document)
        swept = []
        for (key, _), (value, scale) in zip(axes, point):
            document = _swept_document(document, key, value, scale, where)
            swept.append((key, value if not scale else f"x{value:g}"))
        labels = [_label(key, value, scale) for (key, _), (value, scale) in zip(axes, point)]
        name = base.name + (f"[{','.join(labels)}]" if labels else "")
        document["name"] = name
        try:
            design_from_dict(document, source)                    # refuse it now, not mid-run
        except ConfigError as error:
            raise ConfigError(f"{where}: {name}: {error}") from None
        variants.append(DesignVariant(family, name, document, tuple(swept), source))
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
    duration = entry.get("duration")
    if duration is not None:
        duration = positive_float(duration, f"{where}: duration", "s", at_most=MAX_DURATION)
    return ScenarioSpec(kind, file, str(name), duration)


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
    points = sum(math.prod(len(values) for _, values in axes) for _, _, axes in grids)
    runs = points * len(scenarios) * len(seeds)
    if runs > MAX_RUNS:
        raise ConfigError(f"{source}: {runs} runs: expected at most {MAX_RUNS}")
    designs = [variant for k, grid in enumerate(grids, 1)
               for variant in _design_variants(grid, f"{source}: design {k}", folder)]
    if len({variant.name for variant in designs}) != len(designs):
        raise ConfigError(f"{source}: design: two designs of the grid have one name (list a "
                          "design once, or give its sweeps distinct values)")
    name = document.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{source}: name: expected a non-empty string")
    return Campaign(name, seeds, backend, tuple(designs), scenarios)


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
    (:meth:`ScenarioSpec.digest`), its seed and the backend: two runs with one
    key compute the same figures, whichever campaign or machine runs them.
    """
    runs = []
    for design, scenario, seed in itertools.product(campaign.designs, campaign.scenarios,
                                                    campaign.seeds):
        key = hashlib.sha256(json.dumps(
            [design.document, scenario.digest(), seed, campaign.backend],
            sort_keys=True).encode()).hexdigest()
        runs.append(CampaignRun(len(runs), key, design, scenario, seed, campaign.backend))
    return runs
