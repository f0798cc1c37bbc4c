"""The input-file reference: every key a reader accepts is described, and described truly."""

import copy
import json
import re
from pathlib import Path

import numpy as np
import pytest
from test_malformed_inputs import READERS

from aff.models.errors import ConfigError
from aff.models.file_format import REQUIRED
from aff.models.vessel.presets import PRESETS
from aff.verify.cli import main
from aff.verify.formats import FORMATS, reference

DOCUMENT = Path(__file__).parents[2] / "docs" / "input-files.md"

TOML_READERS = {"design": ["design ads-aff", "design ads-npid", "design prop1"],
                "suite": ["suite ads"],
                "placement": ["placement ads-hull"], "scenario": ["scenario"],
                "ice scenario": ["ice scenario"], "campaign": ["campaign"]}
"""The documents each TOML format is probed on: the READERS of tests/test_malformed_inputs.py
(valid documents of each kind, with every table the reader knows or most) and a design with
the Proposition 1 law, which no shipped design has."""


def test_the_reference_in_docs_is_what_aff_formats_prints(capsys):
    """docs/input-files.md is the output of ``aff formats``: regenerate it with
    ``aff formats > docs/input-files.md`` when a format changes."""
    assert main(["formats"]) == 0
    printed = capsys.readouterr().out
    assert printed == reference()
    assert DOCUMENT.read_text() == printed


def test_every_key_of_every_format_is_described():
    for kind, file_format in FORMATS.items():
        assert file_format.summary, kind
        for table in file_format.tables:
            assert table.meaning, (kind, table.title)
            names = [key.name for key in table.keys]
            assert len(names) == len(set(names)), (kind, table.title)
            for key in table.keys:
                assert all((key.kind, key.unit, key.default, key.meaning)), (kind, key)
                assert key.allowed or key.kind in ("table", "array of tables"), (kind, key)
                if key.bounds:
                    assert key.bounds[0] <= key.bounds[1], (kind, key)


def _prop1_design():
    """ads-aff with a Proposition 1 law: the shipped designs use the other two."""
    build, document = READERS["design ads-aff"]
    document = copy.deepcopy(document)
    document["law"] = {"kind": "prop1", "K1": [0.3, 0.3, 0.3], "K2": [600.0, 900.0, 2100.0]}
    return build, document


BASES = {**READERS, "design prop1": _prop1_design()}


def _base(reader):
    build, document = BASES[reader]
    return build, copy.deepcopy(document)


def _located(document, heading, variant, reader):
    """The table of ``document`` a format's table describes, made if the document lacks it;
    None where the probe cannot reach it (a variant the document does not use)."""
    if heading == "":
        return document
    name = heading.strip("[]")
    if heading.startswith("[[") and "." in name:          # nested: the first entry of each
        for part in name.split("."):
            document = document.setdefault(part, [{}])[0]
        return document
    if heading.startswith("[["):
        entries = document.setdefault(name, [{}])
        if variant:
            kind = re.search(r'"(.*)"', variant).group(1)
            return next((entry for entry in entries if entry.get("kind") == kind), None)
        return entries[0]
    table = document.setdefault(name, {})
    if variant:
        kind = re.search(r'"(.*)"', variant).group(1)
        return table if table.get("kind") == kind else None
    if heading == "[vessel]" and reader.startswith("design"):     # matrices, not the preset
        vessel = PRESETS[table.pop("preset", "ads")]()
        table.update(M=vessel.mass.tolist(), D=vessel.linear_damping.tolist())
    if heading in ("[sensors]", "[rejection]") and document.get("law", {}).get(
            "kind") == "npid":
        return None                      # the nPID has no rejection filter, no accelerometers
    if heading == "[footprint]":
        table.update(position=0.05, heading=1.0)     # both or neither
    return table


def _probes(bounded=False):
    """(kind, reader, table) of every table a base document reaches (with ``bounded``, that
    has a bounded or a required key)."""
    for kind, readers in TOML_READERS.items():
        for reader in readers:
            for table in FORMATS[kind].tables:
                if _located(_base(reader)[1], table.heading, table.variant, reader) is None:
                    continue                     # a variant this document does not use
                if bounded and not any(key.bounds or key.default == REQUIRED
                                       for key in table.keys):
                    continue
                yield pytest.param(kind, reader, table, id=f"{reader}: {table.title}")


def test_every_table_of_every_toml_format_is_probed():
    probed = {(p.values[0], p.values[2].title) for p in _probes()}
    assert probed == {(kind, table.title) for kind in TOML_READERS
                      for table in FORMATS[kind].tables}


@pytest.mark.parametrize("kind, reader, table", list(_probes()))
def test_a_reader_allows_exactly_the_keys_its_format_describes(kind, reader, table):
    """An unknown key in each table is refused, and the keys the refusal names as allowed
    are the format's (for a [law], whose kind is read after its keys, those of every law)."""
    build, document = _base(reader)
    located = _located(document, table.heading, table.variant, reader)
    located["not_a_key"] = 1.0
    with pytest.raises(ConfigError, match="unknown key 'not_a_key'") as refusal:
        build(document, "file.toml")
    allowed = str(refusal.value).split("allowed: ", 1)[1].split(", ")
    same_heading = [key.name for other in FORMATS[kind].tables if other.heading == table.heading
                    for key in other.keys]
    assert allowed in ([key.name for key in table.keys], list(dict.fromkeys(same_heading)))


@pytest.mark.parametrize("kind, reader, table", list(_probes(bounded=True)))
def test_a_value_beyond_a_key_s_bounds_is_refused_naming_the_key(kind, reader, table):
    """Each bounded key, set just above its upper bound and just below its lower one (every
    entry of a list), makes the reader refuse the file with a message naming the key; a
    required key left out, too. (A reader that takes more than its format says fails.)"""
    probed = 0
    for key in table.keys:
        values = []
        if key.bounds:
            low, high = key.bounds
            step = (lambda v: 1.0) if key.kind == "int" else (
                lambda v: max(abs(v) * 1e-6, 1e-12))
            values = [high + step(high), low - step(low)]
        for value in values + ([None] if key.default == REQUIRED else []):
            build, document = _base(reader)
            located = _located(document, table.heading, table.variant, reader)
            if value is None:
                located.pop(key.name, None)
            else:
                entries = re.match(r"\[(\d+) floats\]", key.kind)
                located[key.name] = ([value] * int(entries.group(1)) if entries
                                     else int(value) if key.kind == "int" else value)
            with pytest.raises(ConfigError, match=re.escape(key.name)):
                build(document, "file.toml")
            probed += 1
    assert probed


def test_a_suite_reader_and_the_motion_log_s_columns_come_from_their_formats():
    """The CSV formats are the readers' own tables: the motion log's columns are its UNITS,
    each with its LIMITS; the series' units its HEADER_UNITS."""
    from aff.models.scalar.disturbances import HEADER_UNITS
    from aff.models.sensors.motion_log import LIMITS, UNITS

    columns = FORMATS["motion log"].table("columns").keys
    assert [key.name for key in columns] == list(UNITS)
    assert all(key.bounds == (-LIMITS[key.name], LIMITS[key.name]) for key in columns)
    series = FORMATS["disturbance series"].table("columns").keys
    assert [key.unit for key in series] == [" or ".join(units) for units in HEADER_UNITS]


def test_formats_refuses_an_unknown_kind_and_prints_json(capsys):
    assert main(["formats", "scenario", "--json"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert list(document) == ["scenario"]
    assert [t["heading"] for t in document["scenario"]["tables"]][:2] == ["", "[reference]"]
    assert np.isfinite([b for t in document["scenario"]["tables"] for k in t["keys"]
                        for b in k["bounds"]]).all()
    assert main(["formats", "logbook"]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "'logbook': not a kind of file; kinds: design" in error[0]
