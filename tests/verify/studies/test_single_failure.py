"""The single-failure table: its faults, its footprint, its verdicts, in Python and in C."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from cli_helpers import aff_here, assert_bad_input

from aff.design.design_file import design_from_dict, load_design
from aff.models.errors import ConfigError
from aff.verify.simulation.vessel import Scenario, run_metrics, simulate_design
from aff.verify.studies.single_failure import (FAULT_START, FOOTPRINT_MARGIN, JUMP, JUMP_DURATION,
                                               KINDS, SIZES, footprint, run_single_failure_table,
                                               single_failures, table_scenario)

SCENARIO = Scenario(duration=25.0)


def test_the_table_has_every_kind_on_every_sensor_the_computer_reads():
    design = load_design("ads-aff")
    table = single_failures(design, SCENARIO)
    sensors = ([f"accelerometer:{sensor.name}" for sensor in design.suite.sensors]
               + ["gyro:1", "compass:1", "position:1"])
    assert list(dict.fromkeys(fault.sensor for fault in table)) == sensors
    assert len(table) == len(sensors) * len(KINDS) + 1          # and the reference's jump
    assert all(fault.start == FAULT_START for fault in table)
    faults = {(fault.sensor, fault.kind): fault for fault in table}
    assert faults[("gyro:1", "bias")].magnitude == pytest.approx(
        [SIZES["bias"] * SCENARIO.gyro_noise] * 3)
    assert faults[(sensors[0], "noise")].magnitude == pytest.approx(
        [SIZES["noise"] * SCENARIO.accelerometer_noise] * 3)
    assert faults[("compass:1", "spike")].magnitude == pytest.approx(
        [SIZES["spike"] * SCENARIO.eta_noise[2]])
    assert faults[("position:1", "drift")].magnitude == pytest.approx(
        [SIZES["drift"] * SCENARIO.eta_noise[0]] * 2)
    assert faults[("position:1", "stuck")].magnitude == ()
    jump = faults[("position:1", "jump")]
    assert jump.magnitude == (JUMP, 0.0) and jump.duration == JUMP_DURATION
    assert math.isinf(faults[("compass:1", "dropout")].duration)
    # the nPID reads eta alone
    assert {fault.sensor for fault in single_failures(load_design("ads-npid"), SCENARIO)} == {
        "compass:1", "position:1"}


def test_a_design_states_its_footprint_or_gets_the_default():
    fault_free = {"max_position_error": 0.01, "max_heading_error": 0.2}
    default = footprint(load_design("ads-aff"), fault_free)
    assert default == {"position": 0.02 + FOOTPRINT_MARGIN["position"],
                       "heading": 0.4 + FOOTPRINT_MARGIN["heading"], "source": "default"}
    document = dict(load_design("ads-aff").document, footprint={"position": 0.05, "heading": 1})
    stated = footprint(design_from_dict(document, "stated"), fault_free)
    assert stated == {"position": 0.05, "heading": 1.0, "source": "design"}
    for table, message in (({"position": 0.05}, "missing key 'heading'"),
                           ({"position": -1.0, "heading": 1.0}, "position"),
                           ({"position": 0.05, "heading": 400.0}, "at most 180 deg"),
                           ({"position": 0.05, "heading": 1.0, "yaw": 2.0}, "yaw")):
        with pytest.raises(ConfigError, match=message):
            design_from_dict(dict(document, footprint=table), "bad")


@pytest.fixture(scope="module")
def npid_rows():
    design = load_design("ads-npid")
    chosen = [fault for fault in single_failures(design, SCENARIO)
              if (fault.sensor, fault.kind) in {("compass:1", "dropout"), ("position:1", "jump")}]
    return design, chosen, run_single_failure_table(design, SCENARIO, workers=1, faults=chosen)


def _errors_from_the_fault_start(run):
    """Largest NED distance [m] and |heading error| [deg] to the reference from FAULT_START on."""
    error = (run.eta - run.eta_d)[run.t >= FAULT_START]
    heading = np.degrees(np.abs(np.angle(np.exp(1j * error[:, 2]))))
    return float(np.hypot(error[:, 0], error[:, 1]).max()), float(heading.max())


def test_each_row_is_the_run_of_its_fault_judged_by_the_footprint(npid_rows):
    design, chosen, report = npid_rows
    free_run = simulate_design(design, SCENARIO)
    free = _errors_from_the_fault_start(free_run)
    assert (report["fault_free"]["max_position_error"],
            report["fault_free"]["max_heading_error"]) == free
    # the start-up transient is left out: it is no fault's doing
    assert free[0] < run_metrics(free_run)["max_position_error"]
    limit = report["footprint"]
    assert limit["position"] == pytest.approx(2.0 * free[0] + FOOTPRINT_MARGIN["position"])
    for fault, row in zip(chosen, report["runs"], strict=True):
        position, heading = _errors_from_the_fault_start(
            simulate_design(design, replace(SCENARIO, faults=(fault,))))
        assert (row["sensor"], row["kind"]) == (fault.sensor, fault.kind)
        assert (row["max_position_error"], row["max_heading_error"]) == (position, heading)
        assert row["position_increase"] == pytest.approx(position - free[0])
        assert row["passed"] == (position <= limit["position"] and heading <= limit["heading"])
    assert report["passed"] + report["failed"] == 2
    assert report["all_passed"] == (report["failed"] == 0)
    # both flagged at once: the lost compass, and the jump by the position gate
    assert all(row["detected_at"] == FAULT_START for row in report["runs"])


@pytest.mark.slow
def test_every_accelerometer_fault_of_the_table_is_isolated_and_kept_within_the_footprint():
    """The stern sensor, every kind: flagged at once (a drift within 2 s), its own bit alone,
    excluded for the rest of the run (a wild point for its sample), no false alarm."""
    design = load_design("ads-aff")
    chosen = [fault for fault in single_failures(design, SCENARIO)
              if fault.sensor == "accelerometer:stern"]
    report = run_single_failure_table(design, SCENARIO, workers=1, faults=chosen)
    assert [row["kind"] for row in report["runs"]] == list(KINDS)
    rest = SCENARIO.duration - FAULT_START
    for row in report["runs"]:
        delay = 2.0 if row["kind"] == "drift" else 0.1
        assert row["detected_at"] - FAULT_START <= delay and row["isolated"], row
        assert row["excluded_for"] == pytest.approx(     # less the samples before exclusion
            SCENARIO.sample_time if row["kind"] == "spike" else rest, abs=delay + 0.2), row
        assert row["passed"] and row["false_alarms"] == 0, row
    assert report["fault_free"]["false_alarms"] == 0


@pytest.mark.slow
def test_the_c_step_meets_each_signal_s_fault_as_the_python_reference_does():
    """ads-aff, one fault per signal: the rows of the C table are those of the Python one."""
    design = load_design("ads-aff")
    scenario = Scenario(duration=23.0)
    first, second = (f"accelerometer:{sensor.name}" for sensor in design.suite.sensors[:2])
    chosen = [fault for fault in single_failures(design, scenario)
              if (fault.sensor, fault.kind) in {(first, "stuck"), (second, "noise"),
                                                (second, "drift"), ("gyro:1", "spike"),
                                                ("compass:1", "dropout"), ("position:1", "jump")}]
    tables = {backend: run_single_failure_table(design, scenario, backend, workers=1,
                                                faults=chosen) for backend in ("python", "c")}
    python, c = tables["python"], tables["c"]
    assert np.isclose(c["fault_free"]["max_position_error"],
                      python["fault_free"]["max_position_error"], rtol=1e-9)
    for ours, theirs in zip(python["runs"], c["runs"], strict=True):
        for key in ("detected_at", "isolated", "excluded_for", "passed"):
            assert ours[key] == theirs[key], (ours["sensor"], ours["kind"], key)
        for key in ("max_position_error", "max_heading_error"):
            assert np.isclose(ours[key], theirs[key], rtol=1e-9), (ours["sensor"], key)
    flagged = {(row["sensor"], row["kind"]): row for row in python["runs"]}
    assert flagged[("compass:1", "dropout")]["detected_at"] == FAULT_START     # lost
    assert flagged[("position:1", "jump")]["detected_at"] == FAULT_START       # gated
    for key in ((first, "stuck"), (second, "noise"), (second, "drift")):     # excluded
        assert flagged[key]["isolated"] and flagged[key]["excluded_for"] > 0.0, key


@pytest.mark.slow
def test_faults_command_reports_the_whole_table(tmp_path):
    plot = tmp_path / "table.png"
    result = aff_here("faults", "ads-npid", "--duration", "21", "--workers", "1", "--json",
                      "--references", "1", "--compasses", "1", "--plot", plot)
    report = json.loads(result.stdout)
    assert result.returncode == (0 if report["all_passed"] else 1), result.stderr
    assert len(report["runs"]) == 2 * len(KINDS) + 1 and report["backend"] == "python"
    assert report["passed"] == sum(row["passed"] for row in report["runs"])
    assert "14/14 runs" in result.stderr
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_faults_command_refuses_bad_options(tmp_path):
    assert_bad_input(aff_here("faults", "ads-npid", "--duration", "10"),
                     "--duration: expected more than the faults' start")
    assert_bad_input(aff_here("faults", "ads-npid", "--plot", tmp_path / "table.txt"), ".png")
    assert_bad_input(aff_here("faults", "ads-npid", "--workers", "0"), "--workers")
    assert_bad_input(aff_here("faults", "ads-npid", "--compasses", "4"), "--compasses")


@pytest.mark.slow
@pytest.mark.parametrize("name, sensor, kinds, others", [
    ("ads-aff", "compass:2", ("bias", "drift"), {"references": 1, "gyros": 1}),
    ("ads-npid", "compass:2", ("bias", "drift"), {"references": 1}),
    ("ads-aff", "gyro:2", ("drift", "noise"), {"references": 1, "compasses": 1})])
def test_three_compasses_or_gyros_outvote_a_failing_one(name, sensor, kinds, others):
    """The second of the table's three compasses with a 10 sigma step or a drift of sigma per
    second, or of its three gyros with that drift or 10 sigma of noise on every axis: flagged
    with its own bit alone and kept within the footprint, the heading within 0.2 deg and the
    position within 5 mm of the fault-free run's. With a single compass the AFF heading
    followed a biased one once it returned; with a single gyro its drift and noise failed,
    through the roll and pitch axes that nothing else checks."""
    design = load_design(name)
    scenario = table_scenario(duration=40.0, **others)
    chosen = [fault for fault in single_failures(design, scenario)
              if fault.sensor == sensor and fault.kind in kinds]
    report = run_single_failure_table(design, scenario, workers=1, faults=chosen)
    assert [row["kind"] for row in report["runs"]] == list(kinds)
    for row in report["runs"]:
        assert row["isolated"] and row["passed"] and row["false_alarms"] == 0, row
        assert row["heading_increase"] < 0.2 and row["position_increase"] < 0.005, row
    assert report["fault_free"]["false_alarms"] == 0
