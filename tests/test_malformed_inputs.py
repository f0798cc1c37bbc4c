"""Malformed and extreme versions of every kind of input file are refused with a ConfigError.

Each shipped file (designs, suites, the placement problem) and a scenario and an
ice scenario that use every table are parsed, one entry is dropped or replaced
by an extreme value (NaN, inf, 1e308, -0, an integer too large for a float, a
string, a bool, an empty list, a table, deep nesting), and the file's reader is
called: it must accept the document or refuse it with a ConfigError (one line,
exit status 2 on the command line), never raise anything else. The CSV
readers (a disturbance series, a motion log) meet one extreme cell at a time,
``aff check-certificate`` one entry of a certificate at a time, and the commands
that read one file and need no solver (``aff design``, ``aff sensors check``)
the mutated file itself.
"""

import copy
import json
import math
import tomllib
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aff.design.design_file import design_from_dict, load_design
from aff.design.sensing.placement_file import PLACEMENT_DIR, placement_from_dict
from aff.design.shipped import DESIGN_DIR
from aff.models.errors import ConfigError
from aff.models.scalar.disturbances import read_disturbance_csv
from aff.models.sensors.motion_log import motion_log_text, read_motion_log
from aff.models.sensors.suite_presets import PRESET_DIR
from aff.models.sensors.suites import suite_from_dict
from aff.models.vessel.presets import PRESETS
from aff.verify.certificates.certificate import certify
from aff.verify.cli import main
from aff.verify.simulation.scenario_file import scenario_from_dict
from aff.verify.studies.campaign_file import campaign_from_dict
from aff.verify.studies.ice_scenario import ice_scenario_from_dict

SCENARIO = {
    "duration": 20.0, "seed": 3, "sample_time": 0.02, "substeps": 2, "motion_source": "observer",
    "reference": {"bandwidth": 0.5, "drift_velocity": [0.1, 0.0]},
    "setpoint": [{"time": 0.0, "position": [0.0, 0.0], "heading": 0.0},
                 {"time": 5.0, "position": [1.0, 0.5], "heading": 10.0}],
    "load": [{"kind": "step", "start": 1.0, "value": [10.0, 0.0, 0.0]},
             {"kind": "ramp", "start": 2.0, "duration": 3.0, "value": [0.0, 5.0, 0.0]},
             {"kind": "ice", "impact_rate": 0.5, "impact_duration": [0.3, 1.0],
              "impact_force": [10.0, 40.0], "mean": [-20.0, 0.0, 0.0], "period": 30.0}],
    "noise": {"eta": [0.002, 0.002, 0.1], "nu": [0.001, 0.001, 0.01],
              "nu_dot": [0.01, 0.01, 0.1], "accelerometer": 0.01, "accelerometer_bias": 0.02,
              "gyro": 0.1},
    "thrusters": {"time_constant": 0.3, "slew_rate": 30.0},
    "position_reference": [{"name": "position:1", "noise": 0.002, "latency": 0.1}],
    "compass": [{"name": "compass:1", "noise": 0.1}, {}],
    "fault": [{"sensor": "accelerometer:bow", "kind": "bias", "start": 5.0, "duration": 2.0,
               "magnitude": [0.5, 0.0, 0.0]}],
}
"""A scenario with every table the scenario reader knows."""

ICE = {"seed": 1, "tank": {"length": 78.0, "width": 10.0, "start": [10.0, 5.0]},
       "ice": {"concentration": 0.6, "floe_size": [0.5, 1.5], "drift_speed": 0.05},
       "hull": {"length": 6.0, "beam": 1.3}, "segment": [{"heading": 0.0, "length": 1.0}]}
"""An ice scenario with the tables the ice reader knows."""

CAMPAIGN = {"name": "study", "seeds": [0, 1], "backend": "python",
            "design": [{"source": "ads-aff", "family": "aff",
                        "sweep": [{"key": "law.C2", "scale": [0.5, 2.0]},
                                  {"key": "rejection.mu", "values": [1.0, 4.0]}]}],
            "scenario": [{"kind": "vessel", "name": "short", "duration": 10.0}]}
"""A campaign with every table the campaign reader knows (no file: the scenario's default)."""

EXTREMES = (math.nan, math.inf, -math.inf, 1e308, -1e308, -0.0, 0, 10 ** 400, "text", True,
            [], {}, [[[[[1.0]]]]], [1e308, 1e308, 1e308])


def _toml(path):
    return tomllib.loads(Path(path).read_text())


READERS = {
    **{f"design {path.stem}": (lambda d, s: design_from_dict(d, s), _toml(path))
       for path in sorted(DESIGN_DIR.glob("*.toml"))},
    **{f"suite {path.stem}": (suite_from_dict, _toml(path))
       for path in sorted(PRESET_DIR.glob("*.toml"))},
    **{f"placement {path.stem}": (placement_from_dict, _toml(path))
       for path in sorted(PLACEMENT_DIR.glob("*.toml"))},
    "scenario": (lambda d, s: scenario_from_dict(d, s, PRESETS["ads"]()), SCENARIO),
    "ice scenario": (lambda d, s: ice_scenario_from_dict(d, s, PRESETS["ads"]()), ICE),
    "campaign": (campaign_from_dict, CAMPAIGN),
}


def _places(node):
    """(container, key) of every entry of a parsed document, tables and lists included."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for key, value in list(items):
        yield node, key
        if isinstance(value, (dict, list)):
            yield from _places(value)


def _mutate(document, data):
    """Drop one entry of ``document`` (in place) or replace it by one of EXTREMES, as
    hypothesis draws; (whether it was dropped, the value put in its place)."""
    container, key = data.draw(st.sampled_from(list(_places(document))), label="entry")
    dropped = data.draw(st.booleans(), label="drop")
    value = None if dropped else data.draw(st.sampled_from(EXTREMES), label="value")
    if dropped:
        del container[key]
    else:
        container[key] = copy.deepcopy(value)
    return dropped, value


@pytest.mark.parametrize("reader", sorted(READERS))
def test_the_unmutated_documents_are_accepted(reader):
    build, document = READERS[reader]
    build(copy.deepcopy(document), "file.toml")


@pytest.mark.parametrize("reader", sorted(READERS))
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_a_dropped_or_extreme_entry_is_accepted_or_refused_with_a_config_error(reader, data):
    build, document = READERS[reader]
    document = copy.deepcopy(document)
    _mutate(document, data)
    try:
        build(document, "file.toml")
    except ConfigError as error:
        assert "\n" not in str(error) and str(error).startswith("file.toml")


@pytest.mark.parametrize("suite", [10 ** 400, "x" * 5000, ["ads"]])
def test_a_suite_that_names_no_file_is_refused_not_raised(suite):
    """Found by the test above: a name longer than the file system takes raised OSError."""
    document = copy.deepcopy(READERS["design ads-aff"][1])
    document["sensors"]["suite"] = suite
    with pytest.raises(ConfigError, match=r"^file.toml: \[sensors\] suite: suite"):
        design_from_dict(document, "file.toml")


CELLS = ("nan", "inf", "-inf", "1e308", "-0", "1" * 400, "", "x", "1,2", "0x10", "1e-320",
         "[1]", '"', "t [s]", "9" * 5000)
"""Extreme cells of a CSV file: what a corrupted log or series may hold."""


def _disturbance_text():
    return "t [s],d [N]\n" + "".join(f"{0.5 * k},{0.1 * k}\n" for k in range(20))


def _motion_log_text():
    t = [0.02 * k for k in range(20)]
    zeros = [0.0] * 20
    return motion_log_text({"t": t, "u_dot": zeros, "v_dot": zeros, "r": zeros,
                            "tau_x": zeros, "tau_y": zeros, "tau_n": zeros, "x": zeros,
                            "y": zeros, "psi": zeros, "d_x": zeros, "d_y": zeros, "d_n": zeros})


CSV_READERS = {"disturbance": (read_disturbance_csv, _disturbance_text()),
               "motion log": (read_motion_log, _motion_log_text())}


@pytest.mark.parametrize("reader", sorted(CSV_READERS))
@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_an_extreme_cell_of_a_csv_is_accepted_or_refused_with_a_config_error(reader, data,
                                                                           tmp_path):
    read, text = CSV_READERS[reader]
    read(_written(tmp_path, text))                        # the file as it is reads
    rows = [line.split(",") for line in text.splitlines()]
    row = data.draw(st.integers(0, len(rows) - 1), label="row")
    column = data.draw(st.integers(0, len(rows[row]) - 1), label="column")
    rows[row][column] = data.draw(st.sampled_from(CELLS), label="cell")
    try:
        read(_written(tmp_path, "\n".join(",".join(cells) for cells in rows) + "\n"))
    except ConfigError as error:
        assert "\n" not in str(error) and "file.csv" in str(error)


FIGURES = ("decay_rate", "decay_rate_nominal", "iss_gain", "l2_gain", "iss_gain_d_dot",
           "l2_gain_d_dot", "r_max", "yaw_rates", "law", "mu", "analytic", "comparison",
           "certified", "status", "format")
"""Top-level claims of a certificate: a changed one is never VALID."""

ABSURD = (math.nan, math.inf, -math.inf, 1e308, -1e308, 10 ** 400, "text", [], {},
          [[[[[1.0]]]]], [1e308, 1e308, 1e308])
"""The EXTREMES no entry of a valid certificate holds (not -0, 0 or true, which may stand
for a number it holds)."""


def _written(folder, text):
    path = folder / "file.csv"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def certificate_text():
    document = certify(load_design("ads-aff"))
    document["design_source"] = "ads-aff"
    return json.dumps(document)


@settings(max_examples=200, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_dropped_or_extreme_entry_of_a_certificate_is_valid_or_invalid_never_a_crash(
        data, certificate_text, tmp_path, capsys):
    """check-certificate on a certificate with one entry dropped or replaced: exit 0 (VALID),
    1 (INVALID, the claim named) or 2 (a file it cannot read, one line); never a traceback.
    Never VALID when a figure it states was dropped or changed, nor when any entry outside
    its provenance became an absurd value (NaN, inf, 1e308, text, a table, ...)."""
    original = json.loads(certificate_text)
    document = copy.deepcopy(original)
    dropped, value = _mutate(document, data)
    path = tmp_path / "certificate.json"
    path.write_text(json.dumps(document))
    status = main(["check-certificate", str(path), "--json"])
    out, err = capsys.readouterr()
    assert status in (0, 1, 2) and "Traceback" not in err
    if status == 2:
        assert len(err.strip().splitlines()) == 1 and err.startswith("aff: ")
    if status == 0:
        changed = {name for name in set(original) | set(document)
                   if json.dumps(original.get(name)) != json.dumps(document.get(name))}
        absurd = not dropped and repr(value) in map(repr, ABSURD)
        assert json.loads(out)["valid"] and not changed & set(FIGURES), changed
        assert not (absurd and changed - {"design_source", "solver"}), changed


COMMANDS = {"design": (["design"], READERS["design ads-aff"][1]),
            "sensors check": (["sensors", "check"], READERS["suite ads"][1])}
"""Commands that read one file and need no solver or simulation, with a document for each."""


def _finite_json(text):
    """The parsed JSON, refusing NaN and infinities (not JSON, and not a result)."""
    def refuse(constant):
        raise AssertionError(f"{constant} in the output")
    return json.loads(text, parse_constant=refuse)


@pytest.mark.parametrize("command", sorted(COMMANDS))
@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_command_given_a_dropped_or_extreme_entry_exits_0_1_or_2_in_one_line(
        command, data, tmp_path, capsys):
    """The file written back as TOML and given to the command: exit 0 or 1 with finite JSON,
    or 2 with one line; never a traceback."""
    arguments, document = COMMANDS[command]
    document = copy.deepcopy(document)
    _mutate(document, data)
    path = tmp_path / "file.toml"
    path.write_text(tomli_w.dumps(document))
    status = main([*arguments, str(path), "--json"])
    out, err = capsys.readouterr()
    assert status in (0, 1, 2) and "Traceback" not in err
    if status == 2:
        assert len(err.strip().splitlines()) == 1 and err.startswith("aff: ") and not out
    else:
        _finite_json(out)
