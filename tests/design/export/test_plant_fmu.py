"""The plant FMU (aff export-plant): fmpy validates it, and coupled with the DP computer's FMU
it reproduces aff simulate --backend c."""

import json
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from aff.design.design_file import load_design
from aff.models.vessel.dynamics import vessel_dynamics
from aff.models.vessel.loads import StepLoad
from aff.verify.cli import main
from aff.verify.simulation.fmu_in_loop import FmuPlant, FmuStepComputer
from aff.verify.simulation.software_in_loop import (CStepComputer, compare_runs, export_and_build,
                                                    export_plant_fmu)
from aff.verify.simulation.vessel import Scenario, SetpointReference, simulate_design

H = 0.02

SCENARIO = Scenario(duration=20.0, load=StepLoad(0.0, (3e4, -2e4, 4e5)),
                    setpoints=((0.0, (1.0, -0.5, 0.05)), (5.0, (4.0, 2.0, 0.3))))
"""A load constant over every sample (from t = 0 on), and two setpoints: the plant FMU holds
the load over a sample, where the simulator evaluates it at every RK4 stage."""


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    design = load_design("ads-aff")
    return export_plant_fmu(design.vessel, SCENARIO.thrusters, H, SCENARIO.substeps,
                            tmp_path_factory.mktemp("plant") / "plant")


def test_fmpy_finds_no_problem_in_the_plant_fmu(plant):
    assert validate_fmu(plant["fmu"]) == []
    description = read_model_description(plant["fmu"])
    assert float(description.defaultExperiment.stepSize) == H
    names = [v.name for v in description.modelVariables]
    loads = {names.index(f"load.{axis}") + 1 for axis in "XYN"}
    for unknown in description.outputs:          # only nu' follows an input, the load, at once
        expected = loads if unknown.variable.name.startswith("nu_dot.") else set()
        assert {names.index(v.name) + 1 for v in unknown.dependencies} == expected
    initial = {unknown.variable.name: {v.name for v in unknown.dependencies}
               for unknown in description.initialUnknowns}
    assert initial["eta.psi"] == {"eta_start.psi"} and initial["nu_dot.u"] == {
        f"load.{axis}" for axis in "XYN"}
    assert {"thruster[6].angle_command", "eta_start.psi", "tau.N"} <= set(names)


def test_the_two_fmus_coupled_reproduce_the_c_step_against_the_python_plant(plant, tmp_path):
    """The DP computer's FMU and the plant's, run by fmpy and closed through the simulator's
    sensors, against aff simulate --backend c over 20 s with setpoint changes and a load."""
    design = load_design("ads-aff")
    report = export_and_build(design, H, tmp_path / "dp", fmu=True)
    times = H * np.arange(round(SCENARIO.duration / H) + 1)
    start = SetpointReference(SCENARIO.setpoints, SCENARIO.reference_bandwidth).sample(times)[0][0]
    computer, vessel = FmuStepComputer(report["fmu"]), FmuPlant(plant["fmu"], SCENARIO.load,
                                                                 times, start)
    try:
        coupled = simulate_design(design, SCENARIO, computer=computer, plant=vessel,
                                  actuators=vessel)
        at_rest = vessel.acceleration(len(times) - 1)
        state = (coupled.eta[-1], coupled.nu[-1], coupled.tau_applied[-1])
    finally:
        computer.close()
        vessel.close()
    manifest = json.loads((Path(report["directory"]) / "manifest.json").read_text())
    c_run = simulate_design(design, SCENARIO, computer=CStepComputer(report["library"], manifest))
    assert compare_runs(coupled, c_run)["max_rel_difference"] < 1e-9
    assert np.abs(coupled.eta - c_run.eta).max() < 1e-9
    assert np.array_equal(coupled.status, c_run.status)
    assert np.abs(coupled.eta[-1] - coupled.eta[0]).max() > 1.0        # it did move
    expected = np.asarray(vessel_dynamics(design.vessel)(*state, SCENARIO.load(times[-1]))[1])
    assert at_rest == pytest.approx(expected.ravel(), rel=1e-12, abs=1e-12)


def _slave(fmu, directory, name="plant"):
    description = read_model_description(fmu)
    slave = FMU2Slave(guid=description.guid, unzipDirectory=directory,
                      modelIdentifier=description.coSimulation.modelIdentifier,
                      instanceName=name)
    slave.instantiate()
    return slave, {v.name: v.valueReference for v in description.modelVariables}


def test_the_plant_fmu_refuses_calls_out_of_order(plant, tmp_path):
    slave, references = _slave(plant["fmu"], extract(plant["fmu"], str(tmp_path / "x")))
    with pytest.raises(FMICallException):                       # not initialised
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
    with pytest.raises(FMICallException):                       # a start time of NaN
        slave.setupExperiment(startTime=float("nan"))
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setReal([references["eta_start.x"]], [12.0])
    assert slave.getReal([references["eta.x"]]) == [12.0]      # eta is eta_start from now on
    slave.exitInitializationMode()
    assert slave.getReal([references["eta.x"]]) == [12.0]
    thrust = references["thruster[1].thrust_command"]
    for call in (lambda: slave.setReal([references["eta_start.y"]], [1.0]),   # fixed now
                 lambda: slave.setReal([references["tau.X"]], [1.0]),         # an output
                 lambda: slave.setReal([thrust], [float("nan")]),             # not finite
                 lambda: slave.setReal([references["load.X"]], [float("inf")]),
                 lambda: slave.doStep(currentCommunicationPoint=0.0,
                                      communicationStepSize=1.5 * H),
                 lambda: slave.doStep(currentCommunicationPoint=float("nan"),
                                      communicationStepSize=H),
                 lambda: slave.doStep(currentCommunicationPoint=H,             # wrong time
                                      communicationStepSize=H)):
        with pytest.raises(FMICallException):
            call()
    slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=3 * H)   # a multiple
    slave.doStep(currentCommunicationPoint=3 * H, communicationStepSize=H)
    slave.setReal([references["load.X"]], [1e300])             # finite, but the vessel is not
    with pytest.raises(FMICallException):
        slave.doStep(currentCommunicationPoint=4 * H, communicationStepSize=100 * H)
    with pytest.raises(FMICallException):                       # failed: no step after it
        slave.doStep(currentCommunicationPoint=4 * H, communicationStepSize=H)
    slave.terminate()
    slave.freeInstance()


def test_export_plant_writes_the_fmu_and_refuses_a_vessel_without_thrusters(tmp_path, capsys):
    out = tmp_path / "plant"
    assert main(["export-plant", "ads-aff", "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert Path(report["fmu"]).is_file() and validate_fmu(report["fmu"]) == []
    design = tmp_path / "bare.toml"
    design.write_text('[vessel]\nM = [[1e6, 0, 0], [0, 1e6, 0], [0, 0, 1e8]]\n'
                      'D = [[1e4, 0, 0], [0, 1e4, 0], [0, 0, 1e6]]\n'
                      '[law]\nkind = "prop1"\nK1 = [0.1, 0.1, 0.1]\nK2 = [1e5, 1e5, 1e7]\n'
                      '[rejection]\nkind = "direct"\nmu = 1.0\n')
    assert main(["export-plant", str(design), "--out", str(tmp_path / "bare")]) == 2
    error = capsys.readouterr().err
    assert "has no thrusters" in error and "Traceback" not in error
    assert not (tmp_path / "bare").exists()
