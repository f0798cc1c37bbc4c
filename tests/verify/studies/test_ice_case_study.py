"""The DP-in-ice case study: its scenario (Tables 5 and 7), metrics and command line."""

import json
import math
import statistics
import types
from dataclasses import replace

import numpy as np
import pytest
from cli_helpers import aff_here, assert_bad_input

from aff.design.design_file import load_design
from aff.models.errors import ConfigError
from aff.models.vessel.mismatch import PlantScale
from aff.models.vessel.presets import ads
from aff.verify.studies.ice_case_study import (compare, disturbance_tracking, low_pass, run_ice,
                                               summarise)
from aff.verify.studies.ice_scenario import IceScenario, ice_scenario_from_dict, load_ice_scenario

SHORT = """
seed = 3
[tank]
length = 24.0
width = 8.0
start = [8.0, 4.0]
active_range = 7.0
[[segment]]
heading = 0.0
length = 0.4
[[segment]]
heading = 5.0
length = 0.4
[[segment]]
heading = 10.0
length = 0.4
"""


def test_default_scenario_is_table_5_in_table_7_ice():
    scenario = IceScenario()
    drift = 0.047
    assert scenario.duration == pytest.approx(51.0 / drift)
    loop = scenario.closed_loop(seed=4)
    assert loop.seed == 4 and loop.drift_velocity == (drift, 0.0) and loop.substeps == 2
    times = [t for t, _ in loop.setpoints]
    headings = [math.degrees(target[2]) for _, target in loop.setpoints]
    np.testing.assert_allclose(times, [0.0, 17.0 / drift, 34.0 / drift])
    np.testing.assert_allclose(headings, [0.0, 5.0, 10.0])
    c = scenario.conditions
    assert (c.density, c.thickness, c.concentration, c.floe_size) == (900.0, 0.04, 0.85,
                                                                      (0.5, 1.5))


def test_a_seed_fills_the_same_tank_for_both_designs_and_another_seed_another():
    scenario = ice_scenario_from_dict(_short(), "short", ads())
    vessel = load_design("ads-aff").vessel
    first, again = scenario.plant(vessel, 3), scenario.plant(load_design("ads-npid").vessel, 3)
    other = scenario.plant(vessel, 4)

    def poses(plant):
        return np.array(sorted(map(tuple, plant.tank.floe_poses())))

    np.testing.assert_array_equal(poses(first), poses(again))
    assert poses(other).shape != poses(first).shape or np.any(poses(other) != poses(first))


def _short():
    import tomllib
    return tomllib.loads(SHORT)


@pytest.mark.parametrize("change, fragment", [
    ({"tank": {"length": 10.0}}, "leaves the"),
    ({"tank": {"depth": 1.0}}, "depth"),
    ({"ice": {"concentration": 1.2}}, "concentration"),
    ({"hull": {"frame_angle": 90.0}}, "frame_angle"),
    ({"materials": {"hull_friction": -0.1}}, "hull_friction"),
    ({"tank": {"active_range": 4.0}}, "active_range"),
    ({"segment": [{"heading": 5.0}]}, "length"),
    ({"tank": {"length": 1e6, "width": 1e6}}, r"length: expected > 0 m and at most 1000"),
    ({"tank": {"length": 900.0, "width": 900.0}}, "holds about .* floes; expected at most 20000"),
    ({"ice": {"drift_speed": 1e300}}, "drift_speed: expected > 0 m/s and at most 10"),
    ({"segment": [{"heading": 0.0, "length": 30.0}, {"heading": 5.0, "length": 1e-9}]},
     "segment 2: length 1e-09 m passes in .* less than one sample"),
])
def test_bad_ice_scenarios_are_refused_naming_the_field(change, fragment):
    document = _short()
    for key, value in change.items():
        document[key] = ({**document.get(key, {}), **value} if isinstance(value, dict)
                         else value)
    with pytest.raises(ConfigError, match=fragment):
        ice_scenario_from_dict(document, "short", ads())


def test_low_pass_is_the_exact_first_order_step_response():
    mu, h = 2.0, 0.02
    response = low_pass(np.ones((50, 1)), mu, h)[:, 0]
    np.testing.assert_allclose(response, 1.0 - np.exp(-mu * h * np.arange(1, 51)), rtol=1e-12)


def test_disturbance_tracking_scores_a_perfect_low_passed_estimate_as_exact():
    rng = np.random.default_rng(0)
    load = rng.normal(size=(400, 3)) * [20.0, 10.0, 30.0]
    filtered = low_pass(load, 2.0, 0.02)      # at t_1 ... t_400
    run = types.SimpleNamespace(t=0.02 * np.arange(401), d=np.vstack([load, load[-1:]]),
                                delta=np.vstack([np.zeros((1, 3)), filtered[:-1]]))
    tracking = disturbance_tracking(run, 2.0)
    np.testing.assert_allclose(tracking["correlation"], 1.0)
    np.testing.assert_allclose(tracking["rms_error"], 0.0, atol=1e-12)
    run.delta = -run.delta
    np.testing.assert_allclose(disturbance_tracking(run, 2.0)["correlation"], -1.0)


def test_summary_and_comparison_follow_the_per_seed_figures():
    rng = np.random.default_rng(2)

    def record(seed):
        return {"seed": seed, "rms_position_error": float(rng.uniform()),
                "max_position_error": float(rng.uniform()),
                "max_heading_error": float(rng.uniform()),
                "mean_abs_thrust": rng.uniform(size=3).tolist(),
                "disturbance_tracking": {"correlation": rng.uniform(size=3).tolist(),
                                         "rms_error": rng.uniform(size=3).tolist()}}

    aff, npid = [record(s) for s in range(5)], [record(s) for s in range(5)]
    median, spread = summarise(aff)
    assert median["rms_position_error"] == statistics.median(
        r["rms_position_error"] for r in aff)
    assert median["mean_abs_thrust"][1] == statistics.median(r["mean_abs_thrust"][1] for r in aff)
    assert spread["max_heading_error"] == [min(r["max_heading_error"] for r in aff),
                                           max(r["max_heading_error"] for r in aff)]
    result = compare(aff, npid)
    assert result["aff_better"]["max_position_error"] == sum(
        a["max_position_error"] < b["max_position_error"] for a, b in zip(aff, npid))


@pytest.mark.slow
def test_case_study_command_reports_both_designs_per_seed(tmp_path):
    """The JSON report, on the Python computers (the README's example runs the C default)."""
    scenario, plot = tmp_path / "short.toml", tmp_path / "figure10.png"
    scenario.write_text(SHORT)
    result = aff_here("case-study", "ice", "--scenario", scenario, "--seeds", "2",
                      "--workers", "1", "--backend", "python", "--json", "--plot", plot)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["seeds"] == [3, 4] and report["backend"] == "python"
    assert "2/4 runs" in result.stderr and "4/4 runs" in result.stderr
    simulate_keys = set(json.loads(aff_here("simulate", "ads-npid", "--duration", "1",
                                            "--json").stdout))
    for label, name in (("aff", "ads-aff"), ("npid", "ads-npid")):
        per_seed = report[label]["per_seed"]
        assert report[label]["design"] == name and [r["seed"] for r in per_seed] == [3, 4]
        assert {k for k in simulate_keys if k in per_seed[0]} >= {
            "rms_position_error", "max_position_error", "max_heading_error",
            "mean_abs_thrust", "rms_disturbance_estimation_error"}
        assert report[label]["median"]["max_position_error"] == pytest.approx(
            statistics.median(r["max_position_error"] for r in per_seed))
        for record in per_seed:
            assert max(np.abs(record["mean_ice_load"])) > 0.0
    assert report["plant"] == {"mass_scale": [1.0] * 3, "damping_scale": [1.0] * 3,
                               "thrust_time_constant": 0.3}
    wins = report["comparison"]["aff_better"]["max_position_error"]
    assert wins == sum(a["max_position_error"] < b["max_position_error"] for a, b in
                       zip(report["aff"]["per_seed"], report["npid"]["per_seed"]))
    assert plot.stat().st_size > 10000


def test_case_study_refuses_bad_options(tmp_path):
    assert_bad_input(aff_here("case-study", "ice", "--seeds", "0"), "--seeds")
    assert_bad_input(aff_here("case-study", "ice", "--workers", "2", "--scheduler",
                              "tcp://127.0.0.1:8786"), "--workers")
    assert_bad_input(aff_here("case-study", "ice", "--aff", "ads-npid"), "--aff")
    assert_bad_input(aff_here("case-study", "ice", "--npid", "ads-aff"), "--npid")
    bad = tmp_path / "bad.toml"
    bad.write_text("[tank]\nwidth = 'wide'\n")
    assert_bad_input(aff_here("case-study", "ice", "--scenario", bad), "width")
    assert_bad_input(aff_here("case-study", "ice", "--plot", tmp_path / "x.txt"), ".png")


def test_a_seed_makes_the_tank_reproducible_through_breaking_and_the_active_zone():
    """Two tanks of one seed pushed alike give the same loads, bit for bit."""
    scenario = ice_scenario_from_dict(_short(), "short", ads())
    vessel = ads()

    def push():
        plant = scenario.plant(vessel, 3)
        loads = plant.tank.advance((8.0, 4.0, 0.0), (0.2, 0.0, 0.01), 0.01, 3000)
        return loads, plant.tank.breaks

    (first, breaks), (second, again) = push(), push()
    assert breaks > 0 and breaks == again
    np.testing.assert_array_equal(first, second)


def test_an_ice_scenario_s_plant_table_scales_the_vessel_in_the_tank(tmp_path):
    """[plant] in an ice scenario: the tank drives the scaled vessel (a heavier hull moves
    otherwise on the same ice), and the loop keeps the design's model."""
    design = load_design("ads-npid")
    path = tmp_path / "heavy.toml"
    path.write_text(SHORT.replace("seed = 3", "seed = 3\n[plant]\nmass_scale = 2.0", 1))
    heavy = load_ice_scenario(path, design.vessel)
    assert heavy.loop.plant.mass == (2.0, 2.0, 2.0)
    nominal = replace(heavy, loop=replace(heavy.loop, plant=PlantScale()))
    short = [replace(s, segments=((0.0, 0.05),)) for s in (heavy, nominal)]
    runs = [run_ice(design, s, 3) for s in short]
    assert not np.allclose(runs[0].nu, runs[1].nu)
