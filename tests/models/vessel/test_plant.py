"""The plant as CasADi functions against the numpy thrusters and integration of the simulator."""

import math

import numpy as np
import pytest

from aff.models.vessel.dynamics import vessel_dynamics, vessel_interval
from aff.models.vessel.plant import plant_outputs, plant_state_size, plant_step
from aff.models.vessel.presets import PRESETS
from aff.models.vessel.thrusters import ThrusterBank, ThrusterDynamics

DYNAMICS = ThrusterDynamics(time_constant=0.3, slew_rate=math.radians(60.0))


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_the_plant_step_is_the_thruster_bank_and_rk4_of_the_simulator(preset):
    """Random commands beyond the limits and angles far past +-pi, ads (azimuths) and supply
    (tunnels too): 100 samples of the CasADi step against ThrusterBank and vessel_interval."""
    vessel, h, substeps = PRESETS[preset](), 0.02, 5
    rng = np.random.default_rng(7)
    bank = ThrusterBank(vessel.thrusters, DYNAMICS)
    n = len(vessel.thrusters)
    bank.thrust = rng.uniform(0.0, 1.0, n) * bank.max_thrust
    bank.angle = np.where(bank.azimuth, rng.uniform(-3.0, 3.0, n), bank.angle)
    state = np.concatenate([rng.normal(size=3), 0.2 * rng.normal(size=3), bank.thrust,
                            bank.angle])
    assert state.size == plant_state_size(vessel)
    step, interval = plant_step(vessel, DYNAMICS, h, substeps), vessel_interval(vessel, substeps)
    outputs, dynamics = plant_outputs(vessel), vessel_dynamics(vessel)
    for _ in range(100):
        thrust_command = rng.uniform(-1.3, 1.3, n) * bank.max_thrust
        angle_command = rng.uniform(-9.0, 9.0, n)
        load = 1e5 * rng.normal(size=3)
        tau, nu_dot = (np.asarray(value).ravel() for value in outputs(state, load))
        assert tau == pytest.approx(bank.force(), rel=1e-12, abs=1e-6)
        assert nu_dot == pytest.approx(np.asarray(dynamics(state[:3], state[3:6], bank.force(),
                                                           load)[1]).ravel(),
                                       rel=1e-12, abs=1e-12)
        stages = bank.stage_forces(thrust_command, angle_command, h / (2 * substeps),
                                   2 * substeps)
        eta, nu = (np.asarray(value).ravel() for value in interval(
            state[:3], state[3:6], stages, np.repeat(load[:, None], 2 * substeps + 1, axis=1), h))
        expected = np.concatenate([eta, nu, bank.thrust, bank.angle])
        assert np.asarray(step(state, thrust_command, angle_command, load)).ravel() == (
            pytest.approx(expected, rel=1e-12, abs=1e-9))
        state = expected


def test_an_azimuth_turns_the_short_way_at_the_slew_rate():
    """From 170 deg commanded to -170 deg: 20 deg through 180, at 60 deg/s, in 1/3 s."""
    vessel = PRESETS["ads"]()
    n = len(vessel.thrusters)
    state = np.concatenate([np.zeros(6), np.zeros(n), np.full(n, math.radians(170.0))])
    step = plant_step(vessel, DYNAMICS, 0.02, 5)
    angles = []
    for _ in range(25):
        state = np.asarray(step(state, np.zeros(n), np.full(n, math.radians(-170.0)),
                                np.zeros(3))).ravel()
        angles.append(math.degrees(state[6 + n]))
    wrapped = [(a + 180.0) % 360.0 - 180.0 for a in angles]
    assert wrapped[0] == pytest.approx(171.2, abs=1e-9)             # 60 deg/s for 0.02 s
    assert all(abs(a) > 169.0 for a in wrapped)                     # never through 0 deg
    assert wrapped[-1] == pytest.approx(-170.0, abs=1e-9)           # there after 1/3 s
