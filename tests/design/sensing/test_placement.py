"""Accelerometer placement: criteria against numpy, optima against random layouts, the file."""

import casadi as ca
import numpy as np
import pytest

from aff.design.sensing.placement import (CONDITION_POWERS, PlacementProblem, condition_bound,
                                          criterion_value, information_matrix, is_feasible,
                                          objective_value, optimise_placement, random_placements,
                                          symbolic_criterion)
from aff.design.sensing.placement_file import load_placement, placement_from_dict
from aff.models.errors import ConfigError
from aff.models.sensors.accelerometers import config_matrix
from aff.verify.reports import format_placement_report, placement_report

BOX = (np.array([-3.0, -0.6, -0.3]), np.array([3.0, 0.6, 0.4]))


def problem(criterion, sensors=4, fault_tolerant=False, starts=6):
    lower, upper = (np.tile(corner, (sensors, 1)) for corner in BOX)
    return PlacementProblem(sensors, lower, upper, 0.5, 0.01, criterion,
                            fault_tolerant=fault_tolerant, starts=starts)


@pytest.mark.parametrize("criterion", ["a-optimal", "d-optimal"])
def test_symbolic_criteria_equal_the_numpy_ones(criterion):
    chosen = problem(criterion, sensors=5)
    for levers in random_placements(chosen, 5, np.random.default_rng(3)):
        symbolic = symbolic_criterion(chosen, ca.DM(information_matrix(levers)))
        assert np.isclose(float(symbolic), criterion_value(chosen, levers), rtol=1e-9)


@pytest.mark.parametrize("power", CONDITION_POWERS)
def test_the_smooth_condition_bound_brackets_the_condition_number(power):
    chosen = problem("condition")
    for levers in random_placements(chosen, 20, np.random.default_rng(4)):
        bound = np.exp(float(condition_bound(ca.DM(information_matrix(levers)), power)))
        exact = np.linalg.cond(config_matrix(levers))
        assert exact * (1.0 - 1e-9) <= bound <= 12.0 ** (1.0 / power) * exact * (1.0 + 1e-9)


@pytest.mark.parametrize("criterion", ["a-optimal", "d-optimal", "condition"])
@pytest.mark.parametrize("sensors", [4, 6])
def test_the_optimum_is_feasible_and_beats_1000_random_placements(criterion, sensors):
    chosen = problem(criterion, sensors)
    result = optimise_placement(chosen)
    levers = result["positions"]
    assert is_feasible(chosen, levers)
    gaps = [np.linalg.norm(a - b) for i, a in enumerate(levers) for b in levers[i + 1:]]
    assert min(gaps) >= 0.5 - 1e-7
    random_best = min(objective_value(chosen, layout) for layout in
                      random_placements(chosen, 1000, np.random.default_rng(11)))
    assert result["objective"] <= random_best


def test_fault_tolerant_placement_survives_the_loss_of_a_sensor_better():
    robust = optimise_placement(problem("a-optimal", 5, fault_tolerant=True))
    plain_problem = problem("a-optimal", 5)
    plain = optimise_placement(plain_problem)

    def worst_loss(levers):
        return max(criterion_value(plain_problem, np.delete(levers, j, axis=0))
                   for j in range(len(levers)))

    assert np.isclose(robust["objective"], worst_loss(robust["positions"]), rtol=1e-12)
    assert worst_loss(robust["positions"]) < worst_loss(plain["positions"])
    assert plain["objective"] <= criterion_value(plain_problem, robust["positions"])


def test_the_shipped_problem_loads():
    placement = load_placement("ads-hull")
    assert placement.problem.sensors == 4 and placement.baseline.name == "ads"
    assert np.allclose(placement.problem.upper, np.tile(BOX[1], (4, 1)))


GOOD = {"sensors": 5, "criterion": "a-optimal", "min_spacing": 0.5, "noise_std": 0.01,
        "region": [{"lower": [-3.0, -0.6, -0.3], "upper": [3.0, 0.6, 0.4]}]}


@pytest.mark.parametrize("change, message", [
    ({"sensors": 3}, "sensors: expected a whole number from 4"),
    ({"criterion": "e-optimal"}, "criterion: unknown 'e-optimal'"),
    ({"region": [GOOD["region"][0]] * 2}, "one box for all sensors or one per sensor"),
    ({"region": [{"lower": [0.0, 0.0, 0.0], "upper": [1.0, 0.0, 1.0]}]}, "upper > lower"),
    ({"sensors": 4, "fault_tolerant": True}, "needs at least 5 sensors"),
    ({"criterion": "d-optimal", "weights": [1.0] * 12}, "only for the a-optimal"),
    ({"weights": [1.0] * 11}, "weights"),
    ({"noise_std": 0.0}, "noise_std"),
    ({"min_spacing": -1.0}, "min_spacing: expected 0 to 1000 m"),
    ({"noise_std": 1e300}, "noise_std: expected at most 10 m/s"),
    ({"region": [{"lower": [-1e300, 0.0, 0.0], "upper": [1.0, 1.0, 1.0]}]},
     r"lower: an entry of 1e\+300 m; expected at most 1000"),
    ({"colour": "red"}, "colour"),
])
def test_bad_problems_are_refused(change, message):
    with pytest.raises(ConfigError, match=message):
        placement_from_dict({**GOOD, **change}, "problem.toml")


def test_a_baseline_of_another_size_is_compared_not_crashed(tmp_path):
    """Five sensors placed, the four of Table 6 as the baseline: criteria are compared; the
    problem's regions are per sensor of the problem, so they are not applied to the baseline."""
    placement = placement_from_dict({**GOOD, "baseline": "ads"}, str(tmp_path / "five.toml"))
    positions = next(iter(random_placements(placement.problem, 1, np.random.default_rng(0))))
    report = placement_report(placement, {"positions": positions, "starts": 1, "solved": 1},
                              placement.baseline)
    baseline = report["baseline"]
    assert len(baseline["positions"]) == 4 and baseline["inside_regions"] is None
    assert np.isclose(baseline["criterion_value"],
                      objective_value(placement.problem, placement.baseline.levers))
    assert "the baseline has 4 sensors, the problem 5" in format_placement_report(report)


def test_a_baseline_file_is_found_beside_the_problem_and_refused_up_front(tmp_path):
    (tmp_path / "mine.toml").write_text("".join(
        f"[[sensor]]\nposition = [{x}, {y}, {z}]\n"
        for x, y, z in ((3, 0.5, 0.3), (3, -0.5, -0.3), (-3, 0.5, -0.3), (-3, -0.5, 0.3))))
    placement = placement_from_dict({**GOOD, "baseline": "mine.toml"},
                                    str(tmp_path / "problem.toml"))
    assert np.allclose(placement.baseline.levers[0], (3.0, 0.5, 0.3))
    with pytest.raises(ConfigError, match="problem.toml: baseline: suite 'nowhere.toml'"):
        placement_from_dict({**GOOD, "baseline": "nowhere.toml"}, str(tmp_path / "problem.toml"))


def test_regions_too_small_for_the_spacing_are_refused():
    crowded = placement_from_dict({**GOOD, "min_spacing": 5.0}, "crowded").problem
    with pytest.raises(ConfigError, match="min_spacing: no placement keeps 5 m"):
        optimise_placement(crowded)
