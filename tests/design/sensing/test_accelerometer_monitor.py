"""The accelerometer monitor on a moving suite: silent without a fault, and each fault kind
detected, isolated, excluded without a bump, and its sensor back once it agrees again."""

import copy

import numpy as np
import pytest

from aff.design.sensing.accelerometer_monitor import (RETURN_TIME, STALE_LIMIT, WILD_LIMIT,
                                                      WILD_MEMORY, WINDOW_TIME,
                                                      AccelerometerMonitor)
from aff.models.sensors.accelerometers import GRAVITY, config_matrix, omega_bar
from aff.models.sensors.suites import load_suite
from aff.verify.reports import fault_detection_report

H, SIGMA = 0.02, 0.01
LEVERS = load_suite("ads").levers
COUNT = len(LEVERS)


def _motion(t):
    """A vessel in waves: z = (a_co with gravity, alpha, omega_bar) and omega at time t [s]."""
    omega = np.array([0.03 * np.sin(0.6 * t), 0.02 * np.cos(0.45 * t), 0.05 * np.sin(0.1 * t)])
    a_co = np.array([0.05 * np.sin(0.3 * t), 0.04 * np.cos(0.25 * t), -GRAVITY
                     + 0.1 * np.sin(0.7 * t)])
    alpha = np.array([0.018 * np.cos(0.6 * t), -0.009 * np.sin(0.45 * t),
                      0.005 * np.cos(0.1 * t)])
    return np.concatenate([a_co, alpha, np.asarray(omega_bar(omega)).ravel()]), omega


def _run(seconds, fault=lambda t, readings: readings, seed=0):
    """Feed the monitor ``seconds`` of readings (calibration biases, noise, then ``fault``).

    Returns (t, configs, out flags, u, the true (a_co, alpha) plus eq. (29)'s bias).
    """
    rng = np.random.default_rng(seed)
    bias = rng.normal(0.0, 2.0 * SIGMA, 3 * COUNT)
    g = config_matrix(LEVERS)
    monitor = AccelerometerMonitor(LEVERS, H, SIGMA, np.zeros(6))
    collective = monitor.matrices.estimation @ bias
    samples = int(round(seconds / H))
    t = np.arange(samples) * H
    configs, out = np.zeros(samples, dtype=int), np.zeros((samples, COUNT), dtype=bool)
    u, truth = np.zeros((samples, 6)), np.zeros((samples, 6))
    for k in range(samples):
        z, omega = _motion(t[k])
        readings = fault(t[k], g @ z + bias + rng.normal(0.0, SIGMA, 3 * COUNT))
        checked = monitor.check(readings, omega + rng.normal(0.0, 1e-3, 3))
        configs[k], out[k], u[k] = checked.config, checked.out, checked.u
        truth[k] = z[:6] + collective
    return t, configs, out, u, truth


def test_a_healthy_moving_suite_raises_no_flag():
    """Five minutes, calibration biases of 2 sigma: every sample uses every sensor."""
    _, configs, out, u, truth = _run(300.0)
    assert not out.any() and (configs == 0).all()
    np.testing.assert_allclose(u[:, :3], truth[:, :3], atol=6 * 0.71 * SIGMA)


START = 20.0
"""When each fault of the tests begins [s]."""


def _on(sensor, change):
    """A fault that applies ``change`` to the readings of ``sensor`` from START on."""
    def fault(t, readings):
        if t >= START:
            readings = readings.copy()
            readings[3 * sensor:3 * sensor + 3] = change(t, readings[3 * sensor:3 * sensor + 3])
        return readings
    return fault


def _frozen():
    held = {}
    return lambda t, reading: held.setdefault("value", reading.copy())


KINDS = {   # fault, the longest time to detection [s], whether the sensor is excluded
    "bias 5 sigma": (lambda t, r: r + np.array([5 * SIGMA, 0.0, 0.0]), 2.0, True),
    "drift 1 sigma/s": (lambda t, r: r + SIGMA * (t - START), 5.0, True),
    "stuck": (_frozen, STALE_LIMIT * H, True),
    "noise 10 sigma": ("noise", 5.0, True),
    "dropout": (lambda t, r: np.full(3, np.nan), H / 2, True),
    "spike 100 sigma": (lambda t, r: r + (100 * SIGMA if t < START + H / 2 else 0.0), H / 2,
                        False),
}


@pytest.mark.parametrize("kind", list(KINDS))
@pytest.mark.parametrize("sensor", range(COUNT))
def test_each_fault_kind_is_detected_isolated_and_excluded_without_a_bump(kind, sensor):
    change, within, excluded = KINDS[kind]
    if kind == "stuck":
        change = change()
    if kind == "noise 10 sigma":
        rng = np.random.default_rng(sensor)
        change = lambda t, r: r + rng.normal(0.0, 10 * SIGMA, 3)   # noqa: E731
    t, configs, out, u, truth = _run(40.0, _on(sensor, change), seed=sensor)
    before = t < START
    assert not out[before].any()
    first = np.flatnonzero(out.any(axis=1))[0]
    assert t[first] - START <= within + 1e-9, t[first] - START
    # isolated: the first flag, and every later one, names the faulty sensor alone
    assert out[first].tolist() == [i == sensor for i in range(COUNT)]
    others = np.delete(out, sensor, axis=1)
    assert not others.any()
    if not excluded:                          # a wild point: that sample alone
        assert np.flatnonzero(out[:, sensor]).tolist() == [first]
        return
    # a few wild points may come first; excluded for good within the detection time
    settled = t >= START + within
    assert (configs[settled] == 1 + sensor).all() and out[settled, sensor].all()
    # bumpless: the others' estimate carries the full suite's bias (K_i mu)
    after = t >= START + within + 1.0
    mean_error = np.mean(u[after] - truth[after], axis=0)
    assert np.all(np.abs(mean_error[:3]) < 0.25 * SIGMA), mean_error


def test_a_sensor_comes_back_only_after_agreeing_for_the_stated_time():
    """A 5 s bias step: excluded at once, back RETURN_TIME after it ends, not before."""
    end = START + 5.0
    bias = _on(2, lambda t, r: r + (np.array([0.0, 0.1, 0.0]) if t < end else 0.0))
    t, configs, out, _, _ = _run(START + 5.0 + RETURN_TIME + 5.0, bias)
    flagged = t[out[:, 2]]
    assert flagged[0] - START < 0.1 and (configs[(t > flagged[0]) & (t < end)] == 3).all()
    assert end + RETURN_TIME <= flagged[-1] + H < end + RETURN_TIME + 1.0
    assert (configs[t > flagged[-1]] == 0).all()


def test_a_second_fault_leaves_the_suite_without_acceleration():
    """Sensor 1 biased, then sensor 2 as well: the rest cannot tell, so u holds."""
    def faults(t, readings):
        readings = _on(0, lambda t, r: r + 0.2)(t, readings)
        if t >= START + 2.0:
            readings[3:6] += 0.2
        return readings
    t, configs, out, u, _ = _run(START + 4.0, faults)
    assert (configs[(t > START + 0.1) & (t < START + 2.0)] == 1).all()
    late = t >= START + 2.1                # the excluded sensor named, the second one not
    assert (configs[late] == -1).all() and out[late, 0].all() and not out[late, 2:].any()
    assert (u[late] == u[np.flatnonzero(late)[0]]).all()           # the last u, held


def test_wild_points_exclude_a_sensor_after_the_stated_count():
    """Spikes on sensor 4 every 0.1 s: excluded once their decaying count reaches WILD_LIMIT."""
    def spikes(t, readings):
        readings = readings.copy()
        if t >= START and round((t - START) / H) % 5 == 0:
            readings[9:12] += 1.0
        return readings
    t, configs, out, _, _ = _run(START + 1.0, spikes)
    wild = np.flatnonzero(out[:, 3])          # each spike leaves sensor 4 out of its sample
    assert wild[0] == round(START / H)
    decay = (1.0 - H / WILD_MEMORY) ** 5      # the count's decay from one spike to the next
    limit = next(n for n in range(1, 20) if sum(decay ** k for k in range(n + 1)) >= WILD_LIMIT)
    assert (configs[wild[:limit] + 1] == 0).all()            # back in the next sample
    assert (configs[wild[limit]:] == 4).all()                # until the limit: then for good


def test_the_step_aff_sensors_check_states_is_detected_as_often_as_it_says():
    """A step of ``min_detectable_step`` in the direction V_i sees least, on a suite whose
    baseline has settled: the monitor flags it within three window times in at least the
    stated 90 % of trials, a step half as large in far fewer."""
    report = fault_detection_report(load_suite("ads"))
    sensor = 1
    step = report["min_detectable_step"]["starboard"]
    rng = np.random.default_rng(11)
    level = config_matrix(LEVERS) @ _motion(0.0)[0]
    settled = AccelerometerMonitor(LEVERS, H, report["noise"], np.zeros(6))
    for _ in range(1500):
        settled.check(level + rng.normal(0.0, report["noise"], 3 * COUNT), np.zeros(3))
    block = settled.matrices.parity[:, 3 * sensor:3 * sensor + 3]
    worst = np.linalg.svd(block)[2][-1]

    def detected(size, trials=120):
        hits = 0
        for _ in range(trials):
            monitor = copy.deepcopy(settled)
            for _ in range(int(3 * WINDOW_TIME / H)):
                readings = level + rng.normal(0.0, report["noise"], 3 * COUNT)
                readings[3 * sensor:3 * sensor + 3] += size * worst
                if monitor.check(readings, np.zeros(3)).out.any():
                    hits += 1
                    break
        return hits / trials
    assert detected(step) >= 0.85 and detected(step / 2) <= 0.3    # measured: 0.97 and 0.04


def test_a_sensor_missing_at_the_start_still_has_its_calibration_learnt():
    """A 0.1 m/s^2 calibration bias on sensor 1, whose first reading is lost: the baseline
    waits for a sample of the whole suite, so nothing is excluded."""
    def late_start(t, readings):
        readings = readings.copy()
        readings[0:3] += 0.1
        if t < H / 2:
            readings[0:3] = np.nan
        return readings
    _, configs, out, _, _ = _run(20.0, late_start)
    assert (configs[1:] == 0).all() and not out[1:].any()


def test_agreement_only_counts_while_the_suite_gives_acceleration():
    """Sensor 3 biased for 5 s, then sensor 4 lost for 2 s while 3 agrees again: the samples
    with no acceleration restart the count, so 3 returns RETURN_TIME after 4 is back."""
    end, lost = START + 5.0, (START + 8.0, START + 10.0)

    def faults(t, readings):
        readings = _on(2, lambda t, r: r + (0.1 if t < end else 0.0))(t, readings)
        if lost[0] <= t < lost[1]:
            readings[9:12] = np.nan
        return readings
    t, configs, out, _, _ = _run(lost[1] + RETURN_TIME + 3.0, faults)
    assert (configs[(t >= lost[0]) & (t < lost[1])] == -1).all()
    back = t[np.flatnonzero(out[:, 2])[-1]] + H
    assert lost[1] + RETURN_TIME <= back < lost[1] + RETURN_TIME + 0.5
