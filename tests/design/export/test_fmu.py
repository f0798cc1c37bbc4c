"""The FMU of the DP computer: fmpy validates it and runs it in closed loop."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from aff.design.design_file import load_design
from aff.design.export.fmu import guid, source_files
from aff.models.sensors.dp_sensors import DpMeasurement
from aff.models.sensors.faults import SensorFault
from aff.verify.cli import main
from aff.verify.simulation.fmu_in_loop import FmuStepComputer
from aff.verify.simulation.software_in_loop import CStepComputer, compare_runs, export_and_build
from aff.verify.simulation.vessel import Scenario, simulate_design

H = 0.02


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """ads-aff and ads-npid exported with --fmu and built: name -> export report."""
    folder = tmp_path_factory.mktemp("fmu")
    return {name: export_and_build(load_design(name), H, folder / name, fmu=True)
            for name in ("ads-aff", "ads-npid")}


@pytest.mark.parametrize("design_name", ["ads-aff", "ads-npid"])
def test_fmpy_finds_no_problem_in_the_fmu(fmus, design_name):
    assert validate_fmu(fmus[design_name]["fmu"]) == []
    description = read_model_description(fmus[design_name]["fmu"])
    assert description.coSimulation.canHandleVariableCommunicationStepSize is False
    assert float(description.defaultExperiment.stepSize) == H
    names = {v.name for v in description.modelVariables}
    assert {"tau.X", "delta_hat.N", "status", "engaged", "references"} <= names
    configuration = description.buildConfigurations[0]        # FMI 2's <SourceFiles>
    assert configuration.sourceFileSets[0].sourceFiles == source_files(
        configuration.modelIdentifier)
    outputs = description.outputs
    assert outputs and all(unknown.dependencies == [] for unknown in outputs)


def test_the_fmu_in_the_loop_is_the_c_step_and_the_python_reference(fmus):
    """20 s with a lost accelerometer and a biased one: fmpy's run, the C wrapper's (ctypes)
    and the Python reference's within 1e-9 of one another."""
    report = fmus["ads-aff"]
    design = load_design("ads-aff")
    scenario = Scenario(duration=20.0, faults=(
        SensorFault("accelerometer:bow", "dropout", 5.0, 2.0, ()),
        SensorFault("accelerometer:stern", "bias", 10.0, math.inf, (0.5, 0.0, 0.0))))
    fmu = FmuStepComputer(report["fmu"])
    try:
        fmu_run = simulate_design(design, scenario, computer=fmu)
    finally:
        fmu.close()
    manifest = json.loads((Path(report["directory"]) / "manifest.json").read_text())
    c_run = simulate_design(design, scenario,
                            computer=CStepComputer(report["library"], manifest))
    python_run = simulate_design(design, scenario)
    assert compare_runs(fmu_run, c_run)["max_rel_difference"] == 0.0
    assert compare_runs(fmu_run, python_run)["max_rel_difference"] < 1e-9
    assert np.array_equal(fmu_run.status, c_run.status)
    assert np.any(fmu_run.status != 0)                  # the faults were flagged


def _measurements(seed, count=60):
    rng = np.random.default_rng(seed)
    return [DpMeasurement(np.tile([0.0, 0.0, -9.81], 4) + rng.normal(0.0, 0.01, 12),
                          rng.normal(0.0, 0.01, 2), np.array([0.01]), np.zeros(3))
            for _ in range(count)]


def _run(computer, measurements):
    return np.array([computer.step(m, np.zeros((3, 3)), np.zeros(3)).tau
                     for m in measurements])


def test_two_instances_of_one_loaded_binary_do_not_share_a_state(fmus, tmp_path):
    """Both instances from one extracted folder, so one copy of NAME.so in the process."""
    first, second = _measurements(1), _measurements(2)
    alone = [FmuStepComputer(fmus["ads-aff"]["fmu"], name) for name in ("a", "b")]
    expected = [_run(alone[0], first), _run(alone[1], second)]
    shared = extract(fmus["ads-aff"]["fmu"], str(tmp_path / "shared"))
    together = [FmuStepComputer(fmus["ads-aff"]["fmu"], name, unzipped=shared)
                for name in ("c", "d")]
    got = [[], []]
    for one, other in zip(first, second):
        got[0].append(together[0].step(one, np.zeros((3, 3)), np.zeros(3)).tau)
        got[1].append(together[1].step(other, np.zeros((3, 3)), np.zeros(3)).tau)
    for computer in alone + together:
        computer.close()
    assert np.array_equal(np.array(got[0]), expected[0])
    assert np.array_equal(np.array(got[1]), expected[1])
    assert not np.array_equal(expected[0], expected[1])


def test_a_reset_instance_starts_again_as_a_new_one(fmus):
    measurements = _measurements(3, 30)
    computer = FmuStepComputer(fmus["ads-aff"]["fmu"])
    first = _run(computer, measurements)
    computer.slave.reset()
    computer.slave.setupExperiment(startTime=0.0)
    computer.slave.enterInitializationMode()
    computer.slave.exitInitializationMode()
    computer.steps = 0
    again = _run(computer, measurements)
    computer.close()
    assert np.array_equal(first, again)


@pytest.fixture
def slave(fmus):
    path = fmus["ads-aff"]["fmu"]
    description = read_model_description(path)
    directory = extract(path)
    instance = FMU2Slave(guid=description.guid, unzipDirectory=directory,
                         modelIdentifier=description.coSimulation.modelIdentifier,
                         instanceName="order")
    instance.instantiate()
    yield instance
    instance.freeInstance()


def test_calls_out_of_order_are_refused_with_an_error(slave):
    with pytest.raises(FMICallException):
        slave.doStep(0.0, H)                       # before initialisation
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    with pytest.raises(FMICallException):
        slave.setInteger([0], [2])                 # a fixed parameter, after initialisation
    with pytest.raises(FMICallException):
        slave.doStep(0.0, 1.5 * H)                 # not a multiple of the sample time
    with pytest.raises(FMICallException):
        slave.doStep(1.0, H)                       # not the FMU's time
    slave.doStep(0.0, 2 * H)                       # two samples
    slave.doStep(2 * H, H)
    slave.terminate()
    with pytest.raises(FMICallException):
        slave.doStep(3 * H, H)                     # after fmi2Terminate


def test_an_fmu_without_a_build_is_refused_in_one_line(tmp_path, capsys):
    assert main(["export", "ads-npid", "--out", str(tmp_path / "f"), "--fmu", "--no-build"]) == 2
    error = capsys.readouterr().err
    assert "--fmu" in error and "--no-build" in error and len(error.strip().splitlines()) == 1
    assert not (tmp_path / "f").exists()


def test_the_guid_names_the_design_and_its_sample_time(fmus):
    manifest = json.loads((Path(fmus["ads-aff"]["directory"]) / "manifest.json").read_text())
    assert read_model_description(fmus["ads-aff"]["fmu"]).guid == guid(manifest)
    others = [guid({**manifest, "sample_time": 0.01}),
              guid({**manifest, "design": {**manifest["design"], "digest": "0" * 64}}),
              guid(json.loads((Path(fmus["ads-npid"]["directory"]) / "manifest.json")
                              .read_text()))]
    assert len({guid(manifest), *others}) == 4
