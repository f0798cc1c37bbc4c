"""Figures: labels that would print over each other are joined."""

from aff.models.sensors.suites import load_suite
from aff.verify.figures import setpoint_steps, shared_labels


def test_sensors_on_one_spot_of_a_view_share_one_label():
    suite = load_suite("ads")
    names = [sensor.name for sensor in suite.sensors]
    top = dict((label, tuple(point)) for point, label in shared_labels(suite.levers, names, 0, 1))
    side = [label for _, label in shared_labels(suite.levers, names, 0, 2)]
    assert sorted(top) == sorted(names)                       # apart seen from above
    assert "starboard, port" in side and len(side) == len(names) - 1   # one spot from the side


def test_points_apart_keep_their_own_labels():
    points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.01, 0.0, 0.0], [0.0, 1.0, 0.0]]
    assert [label for _, label in shared_labels(points, "abcd", 0, 1)] == ["a", "b, c", "d"]


def test_a_slewed_setpoint_is_one_step_to_where_it_goes():
    t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
    setpoint = [0.0, 0.0, 2.5, 5.0, 5.0, 5.0, 10.0, 10.0]
    assert setpoint_steps(t, setpoint) == [(1.0, 5.0), (5.0, 10.0)]
    assert setpoint_steps(t, [3.0] * 8) == []
    assert setpoint_steps(t, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 2.0]) == [(5.0, None)]
