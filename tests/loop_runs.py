"""Runs of the controller code on the vessel without thrusters: the loops the certificates
are of, simulated (first-order or ideal thrust, truth motion, no noise)."""

from dataclasses import replace

import numpy as np

import aff.verify.simulation.vessel as vessel_simulation
from aff.models.vessel.loads import RampLoad
from aff.models.vessel.mismatch import PlantScale
from aff.verify.simulation.vessel import Scenario, simulate_design


class FirstOrderThrust:
    """tau_o' = (tau_c - tau_o) / T on the generalized force, integrated exactly, from
    ``initial`` (held as the command until the first one)."""

    def __init__(self, time_constant, initial=(0.0, 0.0, 0.0)):
        self.time_constant = time_constant
        self._tau, self._command = np.array(initial, dtype=float), np.array(initial, dtype=float)

    def command(self, command):
        self._command = np.asarray(command.tau, dtype=float)

    def stage_forces(self, dt, stages):
        elapsed = dt * np.arange(stages + 1)[:, None]
        forces = self._command + (self._tau - self._command) * np.exp(-elapsed / self.time_constant)
        self._tau = forces[-1]
        return forces.T

    def force(self):
        return self._tau


def ramp_run(design, lag, monkeypatch, h, load_rate, duration, substeps, plant=PlantScale()):
    """The controller code (truth motion, no noise) on the vessel without thrusters, with
    first-order thrust of time constant ``lag`` (or ideal), under the load ramp ``load_rate``."""
    if lag is not None:
        monkeypatch.setattr(vessel_simulation, "IdealActuators", lambda: FirstOrderThrust(lag))
    bare = replace(design, vessel=replace(design.vessel, thrusters=()))
    scenario = Scenario(duration=duration, sample_time=h, substeps=substeps,
                        load=RampLoad(0.0, 1e3, tuple(1e3 * load_rate)),
                        eta_noise=(0, 0, 0), nu_noise=(0, 0, 0), nu_dot_noise=(0, 0, 0),
                        motion_source="truth", plant=plant)
    return simulate_design(bare, scenario)
