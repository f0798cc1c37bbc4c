"""The open-loop load estimate (68): the filter, the bias correction, the log reader, the CLI."""

import re

import numpy as np
import pytest

from aff.design.sensing.load_estimator import open_loop_estimate, planar_bias_corrected_acceleration
from aff.models.errors import ConfigError
from aff.models.sensors.motion_log import motion_log_text, read_motion_log
from aff.models.vessel.presets import ads
from aff.verify.studies.log_estimate import estimate_report, synthetic_log


def test_the_sampled_filter_is_exact_for_a_constant_injection():
    """Delta(t) = c + (Delta_0 - c) e^{-mu t} on an uneven grid."""
    times = np.cumsum(np.r_[0.0, np.random.default_rng(0).uniform(0.005, 0.05, 400)])
    mass = np.diag([2.0, 3.0, 4.0])
    acceleration = np.tile([1.0, -2.0, 0.5], (len(times), 1))
    thrust = np.tile([0.5, 1.0, -1.0], (len(times), 1))
    constant = mass @ acceleration[0] - thrust[0]
    delta = open_loop_estimate(times, acceleration, thrust, mass, 1.7, initial=np.zeros(3))
    exact = constant * (1.0 - np.exp(-1.7 * times))[:, None]
    assert np.allclose(delta, exact, rtol=1e-12, atol=1e-12)


def test_the_kalman_filter_removes_a_constant_accelerometer_bias():
    t = np.arange(0.0, 120.0, 0.02)
    heading = 0.3 * np.sin(0.05 * t)
    yaw_rate = 0.015 * np.cos(0.05 * t)
    x, y = 0.2 * np.sin(0.2 * t), 0.1 * np.sin(0.3 * t + 1.0)
    x_dot, y_dot = 0.04 * np.cos(0.2 * t), 0.03 * np.cos(0.3 * t + 1.0)
    x_ddot, y_ddot = -0.008 * np.sin(0.2 * t), -0.009 * np.sin(0.3 * t + 1.0)
    c, s = np.cos(heading), np.sin(heading)
    u, v = c * x_dot + s * y_dot, -s * x_dot + c * y_dot
    # body-frame derivative of (u, v): R^T p'' - S(r) (u, v)
    truth = np.column_stack([c * x_ddot + s * y_ddot + yaw_rate * v,
                             -s * x_ddot + c * y_ddot - yaw_rate * u])
    bias = np.array([0.02, -0.015])
    rng = np.random.default_rng(1)
    noise = rng.normal(0.0, 0.01, truth.shape)
    position = np.column_stack([x, y]) + rng.normal(0.0, 0.002, (len(t), 2))
    late = slice(3000, None)
    # body accelerations with a bias, and accelerometer readings (adding omega x v)
    transport = np.column_stack([-yaw_rate * v, yaw_rate * u])
    for readings, specific_force in ((truth + bias + noise, False),
                                     (truth + transport + bias + noise, True)):
        corrected = planar_bias_corrected_acceleration(t, position, heading, yaw_rate, readings,
                                                       specific_force=specific_force)
        assert np.all(np.abs(np.mean(corrected[late] - truth[late], axis=0)) < 0.002)
        assert np.sqrt(np.mean((corrected[late] - truth[late]) ** 2)) < 0.012
    assert np.all(np.abs(np.mean(readings[late] - truth[late], axis=0)) > 0.01)


@pytest.fixture(scope="module")
def log_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("log") / "ads.csv"
    path.write_text(motion_log_text(synthetic_log(60.0, seed=2)))
    return path


def test_the_synthetic_log_estimate_follows_the_true_load(log_file):
    log = read_motion_log(log_file)
    report, _ = estimate_report(log, ads(), 1.0, str(log_file))
    truth = report["truth"]
    assert truth["rms_error_after_the_filter"]["x"] < 0.25 * truth["rms_load"]["x"]
    assert truth["correlation"]["x"] > 0.4
    # without the position the bias stays in: a clearly worse surge estimate
    blind = {key: value for key, value in log.items() if key not in ("x", "y", "psi")}
    report_blind, _ = estimate_report(blind, ads(), 1.0, "blind")
    assert (report_blind["truth"]["rms_error_after_the_filter"]["x"]
            > 1.5 * truth["rms_error_after_the_filter"]["x"])


HEAD = "t [s],u_dot [m/s^2],v_dot [m/s^2],r [deg/s],tau_x [N],tau_y [N],tau_n [N m]"


@pytest.mark.parametrize("text, message", [
    ("t [s],u_dot [m/s^2],r [deg/s],tau_x [N],tau_y [N],tau_n [N m]\n0,0,0,0,0,0\n",
     "missing columns: expected u_dot+v_dot or a_x+a_y"),
    (HEAD.replace("[deg/s]", "[rpm]") + "\n", "column r: unit 'rpm'"),
    (HEAD + "\n0,0,0,0,0,0,0\n0.02,0,0,0,0,0,0\n0.01,0,0,0,0,0,0\n",
     "line 4: time 0.01 s does not increase"),
    (HEAD + "\n0,0,0,0,0,0,0\n0.02,0,nan,0,0,0,0\n0.04,0,0,0,0,0,0\n",
     "line 3: column v_dot: expected a finite number"),
    (HEAD + "\n0,0,0,0,0,0\n", "line 2: expected 7 columns"),
    (HEAD + "\n0,0,0,0,0,0,0\n1e-300,0,0,0,0,0,0\n",
     "line 3: time step 1e-300 s; expected at least 1e-06 s"),
    ("t,u_dot\n", "line 1, column 1: expected 'name [unit]'"),
    (HEAD + "\n0,0,0,0,0,0,0\n0.02,1e308,0,0,0,0,0\n",
     "line 3: column u_dot: 1e308 is beyond 1000 in SI units"),
    (HEAD + "\n0,0,0,0,0,0,0\n0.02,0,0,0,0,0,1e300\n", "line 3: column tau_n: 1e300"),
])
def test_malformed_logs_name_the_line(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(message)):
        read_motion_log(path)


def test_the_hold_policy_drops_and_reports_gaps(tmp_path):
    path = tmp_path / "gaps.csv"
    path.write_text(HEAD + "\n0,0,0,0,1,0,0\n0.02,0,,0,1,0,0\n0.04,0,0,0,1,0,0\n")
    log = read_motion_log(path, gaps="hold")
    assert log["dropped_rows"] == [3] and np.allclose(log["t"], [0.0, 0.04])
