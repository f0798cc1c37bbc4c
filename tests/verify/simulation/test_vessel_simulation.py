"""The vessel closed loop: the ISS bound (38), AFF against nPID, scenarios."""

import math
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from aff.design.design_file import design_from_dict, load_design
from aff.design.dp.computer import STATUS, accelerometer_bit
from aff.design.sensing.accelerometer_monitor import RETURN_TIME
from aff.design.sensing.measurement_gate import STALE_TIME
from aff.design.vessel.error_dynamics import error_dynamics
from aff.design.vessel.laws import iss_constants, prop1_law, prop2_law
from aff.design.vessel.rejection import injection
from aff.models.errors import ConfigError
from aff.models.sensors.compasses import Compass
from aff.models.sensors.dp_sensors import DpSensors
from aff.models.sensors.gyros import Gyro
from aff.models.sensors.position_references import PositionReference
from aff.models.vessel.dynamics import hydrodynamic_terms, vessel_dynamics
from aff.models.vessel.loads import RampLoad, StepLoad
from aff.models.vessel.mismatch import PlantScale, plant_vessel
from aff.models.vessel.presets import ads
from aff.models.vessel.thrusters import ThrusterDynamics
from aff.verify.simulation.scenario_file import load_scenario, scenario_from_dict
from aff.verify.simulation.vessel import (WARMED_UP, Scenario, compass_names, fault_report,
                                          gyro_names, reference_names, run_metrics, simulate_design)

SMALL = {"vessel": {"M": [1.0, 1.2, 0.8], "D": [0.3, 0.4, 0.2], "D_quadratic": [0.1, 0.1, 0.1]},
         "law": {"kind": "prop2", "C1": [0.5, 0.5, 0.5], "C2": [0.8, 0.8, 0.8], "kappa1": 0.5},
         "rejection": {"kind": "direct", "mu": 2.0}}


def ideal_loop(design, load):
    """The paper's assumptions: continuous time, tau = Gamma - Delta at once, no saturation.

    Tracks a turning circle (r != 0). Returns t, |x~(t)|, |eps(t)|.
    """
    vessel = design.vessel
    system, rho_function = error_dynamics(vessel), hydrodynamic_terms(vessel)
    t, eta, nu, delta, d = (ca.SX.sym(n, size) for n, size in
                            (("t", 1), ("eta", 3), ("nu", 3), ("Delta", 3), ("d", 3)))
    eta_d = ca.vertcat(2.0 * ca.sin(0.1 * t), 2.0 * (1 - ca.cos(0.1 * t)), 0.1 * t)
    eta_d_dot = ca.jacobian(eta_d, t)
    position_error, velocity_error = system["errors"](eta, nu, eta_d, eta_d_dot)
    a_d = system["reference_acceleration"](eta, nu, eta_d_dot, ca.jacobian(eta_d_dot, t))
    rho = rho_function(eta, nu)
    law = prop1_law if design.law == "prop1" else prop2_law
    gamma = law(vessel.mass, design.k1, design.k2, position_error, velocity_error, nu[2], rho, a_d)
    eta_dot, nu_dot = vessel_dynamics(vessel)(eta, nu, gamma - delta, d)
    delta_dot = design.mu * injection(vessel.mass, nu_dot, gamma, rho)                # (58a)
    loop = ca.Function("loop", [t, eta, nu, delta, d],
                       [ca.vertcat(eta_dot, nu_dot, delta_dot),
                        ca.vertcat(position_error, velocity_error)])
    times = np.linspace(0.0, 60.0, 3001)
    start = np.concatenate([[0.5, -0.3, 0.2], [0.1, 0.0, -0.05], np.zeros(3)])
    solution = solve_ivp(lambda s, x: np.asarray(loop(s, x[:3], x[3:6], x[6:], load(s))[0]).ravel(),
                         (0.0, 60.0), start, t_eval=times, rtol=1e-9, atol=1e-11)
    assert solution.success
    error = [np.linalg.norm(np.asarray(loop(s, x[:3], x[3:6], x[6:], load(s))[1]))
             for s, x in zip(times, solution.y.T)]
    eps = [np.linalg.norm(load(s) - x[6:]) for s, x in zip(times, solution.y.T)]
    return times, np.array(error), np.array(eps)


SMALL_PROP1 = {**SMALL, "law": {"kind": "prop1", "K1": [0.6, 0.6, 0.6], "K2": [1.0, 1.0, 1.0]}}


@pytest.mark.parametrize("design", [design_from_dict(SMALL, "small"),
                                    design_from_dict(SMALL_PROP1, "small"),
                                    load_design("ads-aff")],
                         ids=["small-vessel-prop2", "small-vessel-prop1", "ads-aff"])
def test_tracking_error_stays_inside_the_iss_bound_eq38(design):
    scale = np.diag(design.vessel.mass).max()

    def load(s):
        return scale * np.array([0.5 * np.sin(0.3 * s) + 0.2, 0.3 * np.cos(0.5 * s),
                                 0.1 * np.sin(0.7 * s + 1.0)])

    t, error, eps = ideal_loop(design, load)
    c = iss_constants(design.vessel.mass, design.k1, design.k2, design.law, design.c1, design.c2)
    # with eps != 0 the max-form bound is proven with half the rate (see iss_constants)
    bound = np.maximum(c.k * error[0] * np.exp(-c.lam_with_input * t),
                       c.gamma * np.maximum.accumulate(eps))
    assert np.all(error <= bound)
    if design.name == "small":   # here the bound is tight enough to be violated by a 10x error
        assert np.any(error > bound / 10.0)


@pytest.mark.parametrize("rejection", ["direct", "clf", "model"])
def test_sampled_aff_removes_a_constant_load(rejection):
    """No noise, ideal thrusters: Delta converges to d and the vessel returns to the setpoint."""
    load = StepLoad(5.0, (-30.0, 10.0, 5.0))
    scenario = replace(Scenario(), duration=120.0, load=load, eta_noise=(0, 0, 0),
                       nu_noise=(0, 0, 0), nu_dot_noise=(0, 0, 0), motion_source="truth",
                       thrusters=ThrusterDynamics(time_constant=1e-3, slew_rate=100.0))
    design = replace(load_design("ads-aff"), rejection=rejection)
    run = simulate_design(design, scenario)
    assert_allclose(run.delta[-1], [-30.0, 10.0, 5.0], atol=0.05)
    assert np.max(np.abs(run.eta[-1] - run.eta_d[-1])) < 1e-3
    assert np.max(np.abs(run.eta[:, 0])) > 1e-3      # the step did move the vessel first


@pytest.fixture(scope="module")
def ice_runs():
    scenario = replace(Scenario(), duration=100.0)
    return {name: run_metrics(simulate_design(load_design(name), scenario))
            for name in ("ads-aff", "ads-npid")}


def test_aff_beats_npid_on_the_default_ice_load(ice_runs):
    """With the observer of Section III-C on the Table 6 accelerometers in the loop."""
    aff, npid = ice_runs["ads-aff"], ice_runs["ads-npid"]
    assert aff["max_position_error"] < 0.5 * npid["max_position_error"]
    assert aff["rms_position_error"] < 0.5 * npid["rms_position_error"]
    assert aff["max_heading_error"] < npid["max_heading_error"]
    # comparable thrust: each axis's mean |tau| as a share of what the thrusters can give
    thrusters = load_design("ads-aff").vessel.thrusters
    capacity = np.array([sum(t.max_thrust for t in thrusters)] * 2
                        + [sum(t.max_thrust * np.hypot(*t.position) for t in thrusters)])
    share = {name: np.sum(np.asarray(run["mean_abs_thrust"]) / capacity)
             for name, run in ice_runs.items()}
    assert share["ads-aff"] < 1.5 * share["ads-npid"]
    assert abs(aff["mean_abs_thrust"][0] / npid["mean_abs_thrust"][0] - 1.0) < 0.1


def test_aff_estimates_the_load_better_than_the_npid_observer(ice_runs):
    aff, npid = ice_runs["ads-aff"], ice_runs["ads-npid"]
    assert aff["rms_disturbance_estimation_error"][0] < npid["rms_disturbance_estimation_error"][0]


def test_scenario_file_fields():
    document = {"duration": 50.0, "seed": 3, "reference": {"drift_velocity": [0.047, 0.0]},
                "setpoint": [{"time": 0.0}, {"time": 10.0, "position": [0.0, 0.0],
                                                  "heading": 5.0}],
                "load": [{"kind": "ramp", "start": 1.0, "duration": 2.0, "value": [1, 2, 3]}],
                "noise": {"eta": [0.01, 0.01, 1.0]}, "thrusters": {"slew_rate": 30.0}}
    scenario = scenario_from_dict(document, "s.toml", ads())
    assert scenario.duration == 50.0 and scenario.seed == 3
    assert math.isclose(scenario.setpoints[1][1][2], math.radians(5.0))
    assert math.isclose(scenario.eta_noise[2], math.radians(1.0))
    assert math.isclose(scenario.thrusters.slew_rate, math.radians(30.0))
    assert_allclose(scenario.load(np.array([3.0]))[0], [1.0, 2.0, 3.0])


@pytest.mark.parametrize("document, fragment", [
    ({"duration": -1.0}, "duration: expected a value > 0"),
    ({"duration": 1e6}, "expected at most 3600"),
    ({"seed": 1.5}, "seed: expected a whole number"),
    ({"load": [{"kind": "tsunami"}]}, "unknown load 'tsunami'; allowed: step, ramp, ice"),
    ({"load": [{"kind": "step", "start": 1.0}]}, "missing key 'value'"),
    ({"load": [{"kind": "ice", "impact_force": [60.0, 10.0]}]}, "expected 0 <= min <= max"),
    ({"noise": {"eta": [0.01, -0.01, 1.0]}}, "[noise] eta: expected 0 to [100.0, 100.0, 180.0]"),
    ({"noise": {"accelerometer": 1e300}}, "[noise] accelerometer: expected 0 to 10 m/s^2"),
    ({"reference": {"bandwidth": 1e308}}, "bandwidth: expected at most 157.08 rad/s"),
    ({"reference": {"drift_velocity": [1e9, 0.0]}}, "expected at most 10 in magnitude"),
    ({"load": [{"kind": "ice", "impact_rate": 1e12}]}, "impact_rate: expected at most 100 1/s"),
    ({"setpoint": [{"time": 0.0, "position": [1e300, 0.0]}]}, "expected at most 1e+07"),
    ({"thrusters": {"slew_rate": 1e300}}, "slew_rate: expected at most 3600 deg/s"),
    ({"wind": 3.0}, "unknown key 'wind'"),
    ({"setpoint": [{"time": 0.0}, {"time": 5.0}, {"time": 1.0}]}, "increase strictly"),
    ({"setpoint": [{"time": 5.0}]}, "time must be 0"),
    ({"setpoint": 3}, "must be a non-empty array of tables"),
    ({"load": [1]}, "must be a non-empty array of tables"),
    ({"duration": 0.1}, "under ten samples"),
    ({"load": [{"kind": "step", "start": 1.0, "value": [1e300, 0, 0]}]}, "beyond any load"),
    ({"load": [{"kind": "ice", "impact_duration": [0.0, 0.0]}]}, "0 < min <= max"),
])
def test_bad_scenarios_are_refused(document, fragment):
    with pytest.raises(ConfigError) as error:
        scenario_from_dict(document, "s.toml", ads())
    assert fragment in str(error.value)


def test_acceleration_is_paired_with_the_thrust_of_its_own_sample():
    """mu h = 1 makes the direct filter Delta_k = d(t_{k-1}) exactly, thruster lag or not."""
    design = replace(load_design("ads-aff"), mu=50.0)
    scenario = replace(Scenario(), duration=20.0, load=RampLoad(1.0, 10.0, (-30.0, 10.0, 5.0)),
                       eta_noise=(0, 0, 0), nu_noise=(0, 0, 0), nu_dot_noise=(0, 0, 0),
                       motion_source="truth")
    run = simulate_design(design, scenario)
    assert_allclose(run.delta[2:], run.d[1:-2], atol=1e-9)


def test_npid_removes_a_constant_load_by_integral_action():
    scenario = replace(Scenario(), duration=150.0, load=StepLoad(5.0, (-30.0, 10.0, 5.0)),
                       eta_noise=(0, 0, 0), nu_noise=(0, 0, 0), nu_dot_noise=(0, 0, 0))
    run = simulate_design(load_design("ads-npid"), scenario)
    error = np.max(np.abs(run.eta - run.eta_d), axis=1)
    assert error[-1] < 2e-3 and error[-1] < 0.2 * error[run.t <= 90.0][-1]   # and still falling
    assert_allclose(run.delta[-1], [-30.0, 10.0, 5.0], atol=0.5)   # the observer's bias


def test_aff_falls_back_to_integral_action_with_two_accelerometers_lost():
    """Two sensors out from 5 s: no acceleration, so Delta moves by K_I z_2 and removes a
    load that arrives at 15 s, where a held Delta would leave K_1^-1 K_2^-1 d (cascade (51))."""
    design, load = load_design("ads-aff"), np.array([-40.0, 15.0, 10.0])
    document = {"duration": 60.0, "load": [{"kind": "step", "start": 15.0, "value": list(load)}],
                "fault": [{"sensor": f"accelerometer:{name}", "kind": "dropout", "start": 5.0}
                          for name in ("bow", "stern")]}
    run = simulate_design(design, scenario_from_dict(document, "s.toml", ads()))
    lost = (run.status & STATUS["accelerometers"]) != 0
    assert lost[run.t[:-1] >= 5.0].all() and not lost[run.t[:-1] < 5.0].any()
    held = np.linalg.solve(design.k2 @ design.k1, load)[0]            # -0.117 m in surge
    error = (run.eta - run.eta_d)[:, 0]
    assert np.max(np.abs(error)) < abs(held)
    assert np.max(np.abs(error[run.t >= 55.0])) < 0.05 * abs(held)
    assert_allclose(run.delta[-1], load, rtol=0.03)


def test_runs_that_share_a_warm_up_are_the_runs_that_make_their_own():
    """The warmed-up front end is copied, not shared: a run that meets it in the cache after
    another run (a fault, a load, a later setpoint, other RK4 steps, another filter) is, bit
    for bit, the run that warms up afresh."""
    design = load_design("ads-aff")
    clean = replace(Scenario(), duration=3.0)
    faulty = replace(clean, faults=_faults({"sensor": "gyro", "kind": "bias", "start": 1.0,
                                            "magnitude": [0.0, 0.0, 1.0]}),
                     load=StepLoad(1.0, (5.0, 0.0, 0.0)), substeps=3,
                     setpoints=((0.0, (0.0, 0.0, 0.0)), (1.0, (0.5, 0.0, 0.0))))
    other = replace(design, rejection="clf")         # the same suite, another controller
    WARMED_UP.clear()
    runs = [simulate_design(design, faulty), simulate_design(design, clean),
            simulate_design(other, clean)]
    assert len(WARMED_UP) == 1                       # one warm-up for all three
    for fresh, cached in ((design, runs[1]), (other, runs[2])):
        WARMED_UP.clear()
        run = simulate_design(fresh, clean)
        for name in ("eta", "tau_command", "delta", "status"):
            assert np.array_equal(getattr(run, name), getattr(cached, name)), name
    assert not np.array_equal(runs[0].eta, runs[1].eta)
    assert not np.array_equal(runs[1].delta, runs[2].delta)


def test_a_vessel_without_thrusters_gets_tau_at_once():
    document = {**SMALL, "rejection": {"kind": "direct", "mu": 2.0}}
    design = design_from_dict(document, "small")
    scenario = replace(Scenario(), duration=5.0, load=StepLoad(1.0, (0.3, 0.0, 0.0)),
                       motion_source="truth")
    run = simulate_design(design, scenario)
    assert_allclose(run.tau_applied[1:], run.tau_command, atol=1e-12)  # held from sample k on


def test_scenario_file_chooses_the_motion_source_and_its_noise():
    document = {"motion_source": "truth",
                "noise": {"accelerometer": 0.02, "accelerometer_bias": 0.0, "gyro": 0.1}}
    scenario = scenario_from_dict(document, "s.toml", ads())
    assert scenario.motion_source == "truth" and scenario.accelerometer_noise == 0.02
    assert scenario.accelerometer_bias == 0.0
    assert math.isclose(scenario.gyro_noise, math.radians(0.1))
    with pytest.raises(ConfigError, match="motion_source: expected one of observer, truth"):
        scenario_from_dict({"motion_source": "gps"}, "s.toml", ads())
    with pytest.raises(ConfigError, match=r"\[noise\] gyro: expected 0 to 60 deg/s"):
        scenario_from_dict({"noise": {"gyro": -1.0}}, "s.toml", ads())


def test_the_observer_needs_the_designs_accelerometer_suite():
    design = design_from_dict({**SMALL, "rejection": {"kind": "direct", "mu": 2.0}}, "small")
    with pytest.raises(ConfigError, match=r"needs the design's accelerometer suite"):
        simulate_design(design, replace(Scenario(), duration=1.0))


def test_the_observer_works_the_same_far_from_the_ned_origin():
    """Positions enter the observer from a local origin: compass noise times |p| stays small."""
    design = load_design("ads-aff")
    runs = {}
    for name, setpoints in (("origin", ((0.0, (0.0, 0.0, 0.0)),)),
                            ("far", ((0.0, (100.0, -60.0, 0.0)),)),
                            ("moving", ((0.0, (0.0, 0.0, 0.0)), (10.0, (3.0, 3.0, 0.0))))):
        runs[name] = run_metrics(simulate_design(design, replace(Scenario(), duration=25.0,
                                                                 setpoints=setpoints)))
    assert math.isclose(runs["far"]["rms_position_error"], runs["origin"]["rms_position_error"],
                        rel_tol=0.05)
    assert runs["moving"]["rms_position_error"] < 0.02       # a 4 m move, rebasing on the way


def _faults(*tables):
    return scenario_from_dict({"fault": list(tables)}, "s.toml", ads()).faults


def test_position_references_are_read_and_bad_ones_refused():
    """Names default to position:K, noise to [noise] eta's, latency rounds to samples; a fault
    on a reference the scenario lacks is refused when the run is set up."""
    document = {"noise": {"eta": [0.003, 0.003, 0.1]},
                "position_reference": [{}, {"name": "position:acoustic", "noise": [0.05, 0.02],
                                            "latency": 0.51}]}
    first, second = scenario_from_dict(document, "s.toml", ads()).position_references
    assert (first.name, first.noise, first.latency) == ("position:1", (0.003, 0.003), 0.0)
    assert second.name == "position:acoustic" and second.noise == (0.05, 0.02)
    assert second.latency == pytest.approx(0.52)              # 26 samples of 20 ms
    for tables, fragment in (([{"name": "gps"}], "expected \"position:SOMETHING\""),
                             ([{}, {"name": "position:1"}], "used twice"),
                             ([{"noise": -1.0}], "noise: expected 0 to"),
                             ([{"latency": 2.0}], "latency: expected 0 to 1 s"),
                             ([{"range": 1.0}], "range"),
                             ([{}, {}, {}, {}], "at most 3")):
        with pytest.raises(ConfigError, match=fragment):
            scenario_from_dict({"position_reference": tables}, "s.toml", ads())
    scenario = replace(Scenario(duration=1.0), faults=_faults(
        {"sensor": "position:2", "kind": "dropout", "start": 0}))
    with pytest.raises(ConfigError, match="position references are position:1"):
        simulate_design(load_design("ads-aff"), scenario)


def test_update_periods_are_read_rounded_to_samples_and_bad_ones_refused():
    """A reference's and a compass's ``period`` rounds to whole samples (default: every
    sample, 0); below one sample, beyond MAX_PERIOD or on a gyro it is refused."""
    document = {"position_reference": [{"period": 1.0}, {"period": 0.51}, {}],
                "compass": [{"period": 0.1}, {}]}
    scenario = scenario_from_dict(document, "s.toml", ads())
    assert [r.period for r in scenario.position_references] == [
        pytest.approx(1.0), pytest.approx(0.52), 0.0]
    assert [c.period for c in scenario.compasses] == [pytest.approx(0.1), 0.0]
    for kind, table, fragment in (("position_reference", {"period": 0.005}, "period: expected "
                                   "one sample"), ("compass", {"period": 1.5}, "to 1 s"),
                                  ("compass", {"period": "fast"}, "period"),
                                  ("gyro", {"period": 0.1}, "period")):
        with pytest.raises(ConfigError, match=fragment):
            scenario_from_dict({kind: [table]}, "s.toml", ads())


def test_compasses_are_read_and_bad_ones_refused():
    """Names default to compass:K, noise (deg in the file) to [noise] eta's heading noise; a
    fault on a compass the scenario lacks is refused when the run is set up."""
    document = {"noise": {"eta": [0.003, 0.003, 0.2]},
                "compass": [{}, {"name": "compass:fibre-optic", "noise": 0.05}]}
    first, second = scenario_from_dict(document, "s.toml", ads()).compasses
    assert first == Compass("compass:1", pytest.approx(math.radians(0.2)))
    assert second == Compass("compass:fibre-optic", pytest.approx(math.radians(0.05)))
    assert scenario_from_dict({}, "s.toml", ads()).compasses == ()
    for tables, fragment in (([{"name": "gyrocompass"}], "expected \"compass:SOMETHING\""),
                             ([{"name": "compass:" + "x" * 60}], "at most 64"),
                             ([{}, {"name": "compass:1"}], "used twice"),
                             ([{"noise": -1.0}], "noise"), ([{"noise": 200.0}], "noise"),
                             ([{"bias": 1.0}], "bias"), ([{}, {}, {}, {}], "at most 3")):
        with pytest.raises(ConfigError, match=fragment):
            scenario_from_dict({"compass": tables}, "s.toml", ads())
    scenario = replace(Scenario(duration=1.0), faults=_faults(
        {"sensor": "compass:2", "kind": "dropout", "start": 0}))
    with pytest.raises(ConfigError, match="compasses are compass:1"):
        simulate_design(load_design("ads-aff"), scenario)
    with pytest.raises(ConfigError, match="one heading"):     # the idealised source: one
        simulate_design(load_design("ads-aff"), replace(
            Scenario(duration=1.0), motion_source="truth", compasses=(first, second)))


def test_gyros_are_read_and_bad_ones_refused():
    """Names default to gyro:K, noise (deg/s in the file) to [noise] gyro's; a fault on a gyro
    the scenario lacks is refused when the run is set up."""
    document = {"noise": {"gyro": 0.2}, "gyro": [{}, {"name": "gyro:mru", "noise": 0.01}]}
    first, second = scenario_from_dict(document, "s.toml", ads()).gyros
    assert first == Gyro("gyro:1", pytest.approx(math.radians(0.2)))
    assert second == Gyro("gyro:mru", pytest.approx(math.radians(0.01)))
    for tables, fragment in (([{"name": "mru"}], "expected \"gyro:SOMETHING\""),
                             ([{}, {"name": "gyro:1"}], "used twice"),
                             ([{"noise": 100.0}], "noise"), ([{}, {}, {}, {}], "at most 3")):
        with pytest.raises(ConfigError, match=fragment):
            scenario_from_dict({"gyro": tables}, "s.toml", ads())
    scenario = replace(Scenario(duration=1.0), faults=_faults(
        {"sensor": "gyro:2", "kind": "dropout", "start": 0}))
    with pytest.raises(ConfigError, match="gyros are gyro:1"):
        simulate_design(load_design("ads-aff"), scenario)


def test_the_redundant_sensor_example_has_three_of_each_for_an_hour():
    """examples/redundant-sensors.toml, the README's false-alarm hour: three references,
    compasses and gyros, each with the default noise; the references with a fix every
    second, the compasses with a heading every 0.1 s."""
    path = Path(__file__).parents[3] / "examples" / "redundant-sensors.toml"
    scenario = load_scenario(path, ads())
    assert scenario.duration == 3600.0 and not scenario.faults
    assert reference_names(scenario) == [f"position:{k}" for k in (1, 2, 3)]
    assert compass_names(scenario) == [f"compass:{k}" for k in (1, 2, 3)]
    assert gyro_names(scenario) == [f"gyro:{k}" for k in (1, 2, 3)]
    defaults = Scenario()
    assert {c.noise for c in scenario.compasses} == {defaults.eta_noise[2]}
    assert {g.noise for g in scenario.gyros} == {defaults.gyro_noise}
    assert [r.period for r in scenario.position_references] == pytest.approx([1.0, 1.0, 1.0])
    assert [c.period for c in scenario.compasses] == pytest.approx([0.1, 0.1, 0.1])


def test_the_first_reference_keeps_its_noise_and_the_others_their_latency():
    """Three references measure the same truth: the first as the single reference would (the
    same noise draws), the third 0.1 s late."""
    levers = load_design("ads-aff").suite.levers
    single = DpSensors(levers, 0.01, 0.02, (0.002, 0.002, 0.002), 0.001, seed=4)
    three = DpSensors(levers, 0.01, 0.02, (0.002, 0.002, 0.002), 0.001, seed=4, references=[
        PositionReference("position:1", (0.002, 0.002)),
        PositionReference("position:2", (0.0, 0.0)),
        PositionReference("position:3", (0.0, 0.0), latency=0.1)])
    for k in range(10):
        eta = np.array([0.1 * k, -0.05 * k, 0.0])
        one, all_three = (sensors.measure(eta, np.zeros(3), np.zeros(3)).position
                          for sensors in (single, three))
        assert np.array_equal(one, all_three[0:2])
        assert np.array_equal(all_three[2:4], eta[:2])                       # noise-free
        assert np.array_equal(all_three[4:6], np.array([0.1, -0.05]) * max(k - 5, 0))


def test_scenario_faults_are_read_in_si_units_and_bad_ones_refused():
    bias, spike, stuck = _faults(
        {"sensor": "accelerometer:bow", "kind": "bias", "start": 5, "magnitude": [0.5, 0, 0]},
        {"sensor": "gyro", "kind": "spike", "start": 1.5, "magnitude": [0, 0, 90.0]},
        {"sensor": "compass", "kind": "stuck", "start": 0, "duration": 2.0})
    assert bias.magnitude == (0.5, 0.0, 0.0) and math.isinf(bias.duration)
    assert spike.magnitude[2] == pytest.approx(math.pi / 2)      # deg/s in the file
    assert stuck.magnitude == () and stuck.duration == 2.0
    assert _faults({"sensor": "compass", "kind": "jump", "start": 0,
                    "magnitude": 90})[0].magnitude == pytest.approx((math.pi / 2,))
    for table, fragment in (
            ({"sensor": "sonar", "kind": "bias", "start": 0, "magnitude": 1}, "sensor: expected"),
            ({"sensor": "position:", "kind": "jump", "start": 0, "magnitude": [1, 0]},
             "sensor: expected"),
            ({"sensor": "accelerometer:", "kind": "stuck", "start": 0}, "sensor: expected"),
            ({"sensor": "gyro", "kind": "freeze", "start": 0}, "kind: expected one of"),
            ({"sensor": "gyro", "kind": "dropout", "start": 0, "magnitude": [1, 0, 0]},
             "takes none"),
            ({"sensor": "gyro", "kind": "bias", "start": 0}, "needs one"),
            ({"sensor": "gyro", "kind": "bias", "start": 0, "magnitude": [1, 0]}, "3 entries"),
            ({"sensor": "gyro", "kind": "noise", "start": 0, "magnitude": [-1, 0, 0]}, ">= 0"),
            ({"sensor": "position:1", "kind": "jump", "start": 0, "magnitude": [1e6, 0]},
             "above 100000 m"),
            ({"sensor": "compass", "kind": "stuck", "start": -1}, "start: expected >= 0"),
            ({"sensor": "compass", "kind": "stuck", "start": 0, "size": 1}, "size")):
        with pytest.raises(ConfigError, match=fragment):
            _faults(table)


def test_faults_a_run_cannot_apply_are_refused_before_it_starts():
    scenario = replace(Scenario(duration=1.0), faults=_faults(
        {"sensor": "accelerometer:keel", "kind": "stuck", "start": 0}))
    with pytest.raises(ConfigError, match="fault 1: sensor 'accelerometer:keel'.*bow"):
        simulate_design(load_design("ads-aff"), scenario)
    scenario = replace(Scenario(duration=1.0), faults=_faults(
        {"sensor": "gyro", "kind": "stuck", "start": 0}))
    with pytest.raises(ConfigError, match="does not read it"):
        simulate_design(load_design("ads-npid"), scenario)


def test_the_fault_report_names_what_the_dp_computer_flagged_and_when():
    """A drop-out, a gyro wild point, a position jump and a frozen compass in one run."""
    faults = _faults(
        {"sensor": "accelerometer:stern", "kind": "dropout", "start": 4.0, "duration": 2.0},
        {"sensor": "gyro", "kind": "spike", "start": 8.0, "magnitude": [300.0, 0, 0]},
        {"sensor": "position:1", "kind": "jump", "start": 10.0, "duration": 2.0,
         "magnitude": [50.0, 0.0]},
        {"sensor": "compass", "kind": "stuck", "start": 13.0, "duration": 3.0})
    run = simulate_design(load_design("ads-aff"), replace(Scenario(duration=16.5), faults=faults))
    report = fault_report(run, faults)
    dropout, spike, jump, stuck = report["faults"]
    assert dropout["detected_at"] == pytest.approx(4.0) and dropout["isolated"]
    assert dropout["excluded_for"] == pytest.approx(2.0)           # every sample of it
    stern = accelerometer_bit(2)          # longer than STALE_LIMIT: out until it agrees again
    after = (run.t[:-1] >= 6.0) & (run.t[:-1] < 6.0 + RETURN_TIME - 1.0)
    assert np.all(run.status[after] & stern) and not np.any(run.status & ~stern & 0xF00)
    assert spike["detected_at"] == pytest.approx(8.0) and spike["isolated"]
    assert spike["excluded_for"] == pytest.approx(0.02)
    assert jump["detected_at"] == pytest.approx(10.0) and jump["isolated"]
    assert jump["excluded_for"] == pytest.approx(2.0)              # under the 5 s reacquire
    assert stuck["detected_at"] == pytest.approx(13.0 + STALE_TIME) and stuck["isolated"]
    assert stuck["excluded_for"] == pytest.approx(3.0 - STALE_TIME)   # held first, then frozen
    assert report["false_alarms"] == 0
    quiet = simulate_design(load_design("ads-aff"), Scenario(duration=16.0))
    assert fault_report(quiet, ())["false_alarms"] == 0 and not np.any(quiet.status)


def test_the_simulated_vessel_is_the_scenario_s_plant_and_the_controller_keeps_the_model(
        tmp_path):
    """With [plant] mass_scale 1.4, the run's velocity follows M_p nu' = tau + d + rho_p (to
    the trapezoid rule's error over a sample), not the model's M; a [plant] of ones is the
    default run, bit for bit."""
    design = load_design("ads-npid")
    path = tmp_path / "heavy.toml"
    path.write_text("duration = 6.0\n[plant]\nmass_scale = 1.4\ndamping_scale = [1.0, 2.0, "
                    "0.5]\n")
    scenario = load_scenario(path, design.vessel)
    assert scenario.plant == PlantScale((1.4,) * 3, (1.0, 2.0, 0.5))
    run = simulate_design(design, scenario)

    def residual(vessel):
        rates = vessel_dynamics(vessel)
        nu_dot = np.array([np.asarray(rates(run.eta[k], run.nu[k], run.tau_applied[k],
                                            run.d[min(k, len(run.d) - 1)])[1]).ravel()
                           for k in range(len(run.t))])
        h = run.t[1] - run.t[0]
        return np.abs(np.diff(run.nu, axis=0) - 0.5 * h * (nu_dot[1:] + nu_dot[:-1])).max()

    plant = residual(plant_vessel(design.vessel, scenario.plant))
    assert plant < 0.1 * residual(design.vessel)
    ones = tmp_path / "ones.toml"
    ones.write_text("duration = 6.0\n[plant]\nmass_scale = [1.0, 1.0, 1.0]\n")
    same = simulate_design(design, load_scenario(ones, design.vessel))
    default = simulate_design(design, Scenario(duration=6.0))
    assert np.array_equal(same.eta, default.eta) and np.array_equal(same.nu, default.nu)
