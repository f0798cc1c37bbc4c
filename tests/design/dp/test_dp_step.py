"""The DP computer step as CasADi expressions, against its Python reference."""

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad_vec
from scipy.linalg import expm

from aff.design.design_file import load_design
from aff.design.dp.computer import (GYRO_REACQUIRE, REACQUIRE_FIXES, STATUS, accelerometer_bit,
                                    compass_bit, gyro_bit, reference_bit)
from aff.design.dp.step import (allocation_expressions, lower_entries, observer_step, pack_state,
                                reference_computer, state_layout, step_function,
                                symmetric_from_lower)
from aff.design.sensing.accelerometer_monitor import RETURN_TIME, STALE_LIMIT
from aff.design.sensing.measurement_gate import STALE_TIME
from aff.design.sensing.observer import rotation_integral
from aff.models.sensors.compasses import MAX_COMPASSES, Compass
from aff.models.sensors.dp_sensors import DpMeasurement, DpSensors
from aff.models.sensors.gyros import MAX_GYROS, Gyro
from aff.models.sensors.position_references import MAX_REFERENCES, PositionReference
from aff.models.vessel.presets import ads, supply
from aff.models.vessel.thrusters import allocate_pseudo_inverse

H = 0.02


def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


@pytest.mark.parametrize("rate", [0.0, 0.05, 5.0, 1.0 / H])
def test_rotation_integrals_are_the_integrals_of_the_matrix_exponential(rate):
    """int_0^h s^m/m! e^{-S s} ds by the power series, against quadrature of scipy's expm."""
    direction = np.array([0.3, -0.5, 0.81])
    omega = rate * direction / np.linalg.norm(direction)
    symbol = ca.SX.sym("omega", 3)
    for order in (-1, 0, 1, 2):
        series = ca.Function("q", [symbol], [rotation_integral(symbol, H, order)])
        got = np.asarray(series(omega))
        if order < 0:
            expected = expm(-_skew(omega) * H)
        else:
            expected = quad_vec(lambda s: s ** order / math.factorial(order)
                                * expm(-_skew(omega) * s), 0.0, H, epsabs=1e-22,
                                epsrel=1e-13)[0]
        assert_allclose(got, expected, rtol=1e-12, atol=1e-15 * H ** (order + 1))


@pytest.mark.parametrize("measured", [(True, True), (False, True), (True, False),
                                      (False, False)])
def test_observer_expressions_match_the_python_observer(measured):
    """The masked update, factored by Cholesky, and the prediction as T L P L^T T^T, against
    the Python filter's solve, row selection and full Phi P Phi^T."""
    design = load_design("ads-aff")
    front = reference_computer(design, H).front_end
    observer = front.observer
    rng = np.random.default_rng(4)
    observer.x = observer.x + rng.normal(0.0, 0.1, 18)
    spread = rng.normal(0.0, 1.0, (18, 18))
    observer.p = observer.p + 0.01 * spread @ spread.T
    x, p = ca.SX.sym("x", 18), ca.SX.sym("P", 171)
    readings = ca.SX.sym("a", design.suite.levers.size)
    position, omega = ca.SX.sym("y", 3), ca.SX.sym("w", 3)
    updated, v_dot, alpha, x_next, p_next, _, reset = observer_step(
        front, x, symmetric_from_lower(p), ca.DM(observer.estimation) @ readings,
        ca.DM(observer.input_covariance), position, omega, ca.SX(float(measured[0])),
        ca.SX(float(measured[1])))
    function = ca.Function("f", [x, p, readings, position, omega],
                           [updated, v_dot, alpha, x_next, lower_entries(p_next), reset])
    reading = rng.normal(0.0, 1.0, design.suite.levers.size)
    fix, rate = rng.normal(0.0, 0.1, 3), np.array([0.01, -0.02, 0.05])
    got = [np.asarray(v).ravel() for v in
           function(observer.x, observer.p[np.triu_indices(18)], reading, fix, rate)]
    estimate = observer.step(reading, fix, rate, measured=measured)
    assert_allclose(got[0][3:6], estimate.v, atol=1e-14)
    assert_allclose(got[1], estimate.v_dot, atol=1e-13)
    assert_allclose(got[2], estimate.alpha, atol=1e-13)
    assert_allclose(got[3], observer.x, atol=1e-13)
    assert_allclose(got[4], observer.p[np.triu_indices(18)], atol=1e-13)
    assert got[5][0] == 0.0 and not observer.reset
    if any(measured):                  # an indefinite P: the update is skipped, P restarts
        broken = -np.eye(18)
        got = [np.asarray(v).ravel() for v in
               function(observer.x, broken[np.triu_indices(18)], reading, fix, rate)]
        observer.p = broken
        x_before = observer.x.copy()
        estimate = observer.step(reading, fix, rate, measured=measured)
        assert observer.reset and got[5][0] == 1.0
        assert_allclose(got[0][3:6], x_before[3:6], atol=0.0)
        assert_allclose(got[4], observer.p[np.triu_indices(18)], rtol=1e-13, atol=1e-16)
    corrupt = observer.x.copy()                   # a NaN state: x and P start again
    corrupt[4] = np.nan
    got = [np.asarray(v).ravel() for v in
           function(corrupt, observer.p[np.triu_indices(18)], reading, fix, rate)]
    observer.x = corrupt
    observer.step(reading, fix, rate, measured=measured)
    assert observer.reset and got[5][0] == 1.0
    assert np.all(np.isfinite(observer.x)) and np.all(np.isfinite(got[3]))
    assert_allclose(got[3], observer.x, atol=1e-13)
    assert_allclose(got[4], observer.p[np.triu_indices(18)], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("vessel", [ads, supply])
def test_allocation_expressions_match_the_pseudo_inverse_allocation(vessel):
    """Unsaturated, partly and fully saturated commands: the same thrusts and angles."""
    thrusters = vessel().thrusters
    tau, previous = ca.SX.sym("tau", 3), ca.SX.sym("angle", len(thrusters))
    function = ca.Function("allocate", [tau, previous],
                           list(allocation_expressions(thrusters, tau, previous)))
    scale = max(t.max_thrust for t in thrusters)
    rng = np.random.default_rng(8)
    for size in (0.1, 1.0, 3.0, 10.0):
        for _ in range(25):
            command = rng.normal(0.0, size, 3) * np.array([scale, scale, 3.0 * scale])
            angles = rng.uniform(-3.0, 3.0, len(thrusters))
            thrust, angle = allocate_pseudo_inverse(thrusters, command, angles)
            got_thrust, got_angle = (np.asarray(v).ravel() for v in function(command, angles))
            assert_allclose(got_thrust, thrust, atol=1e-12 * scale)
            assert_allclose(np.angle(np.exp(1j * (got_angle - angle))), 0.0, atol=1e-12)


def _designs():
    aff = load_design("ads-aff")
    bare = replace(aff, vessel=replace(aff.vessel, thrusters=()))
    return {"ads-aff": aff, "clf": replace(aff, rejection="clf"),
            "model": replace(aff, rejection="model"), "prop1": replace(aff, law="prop1"),
            "no-thrusters": bare, "ads-npid": load_design("ads-npid")}


SAMPLES = 600


def _sample(design, sensors, rng, k):
    """A measurement at sample k, with lost, absurd and jumping values now and then.

    The vessel sweeps 12 m and turns (so the observer's origin moves); the
    first position fix comes late; fixes jump 40 m for 5.5 s (the observer
    rejects them, then takes them as a new first fix); the gyro shows wild
    points and a 0.6 rad/s offset for 1.4 s.
    """
    eta = np.array([6.0 * math.sin(0.005 * k), 2.0 * math.sin(0.003 * k),
                    0.5 * math.sin(0.002 * k)])
    truth = sensors.measure(eta, rng.normal(0.0, 0.05, 3), rng.normal(0.0, 0.05, 3))
    accelerations, position = truth.accelerations, truth.position
    heading, gyro = truth.heading, truth.gyro
    if k % 37 == 5:
        accelerations = np.where(rng.random(accelerations.size) < 0.3, np.nan, accelerations)
    if k % 29 == 3 or k < 20:
        position = np.array([np.inf, 1.0])
    if 300 <= k < 300 + 280:
        position = position + 40.0
    if k % 31 == 7:
        heading = 1e9
    if k % 23 == 11:
        gyro = np.array([0.0, np.nan, 0.0])
    if k % 43 == 13:
        gyro = np.array([0.0, 0.0, 60.0])            # finite, beyond the gyro's range
    if k % 53 == 17:
        gyro = gyro + np.array([0.0, 0.0, 5.0])      # in range: a wild point, gated
    if 400 <= k < 470:
        gyro = gyro + np.array([0.6, 0.0, 0.0])      # gated, then reacquired, twice
    if design.law == "npid":
        return DpMeasurement(np.zeros(0), position, heading, gyro)
    return DpMeasurement(accelerations, position, heading, gyro)


def _arguments(state, measurement, reference, feedback, engaged):
    """The step's inputs for a measurement of as many references as it has fixes, as many
    compasses as it has headings and as many gyros as it has rates."""
    fixes = np.asarray(measurement.position, dtype=float)
    position = np.full(2 * MAX_REFERENCES, np.nan)             # unused slots: anything
    position[:fixes.size] = fixes
    headings = np.atleast_1d(np.asarray(measurement.heading, dtype=float))
    heading = np.full(MAX_COMPASSES, np.nan)
    heading[:headings.size] = headings
    rates = np.asarray(measurement.gyro, dtype=float)
    gyro = np.full(3 * MAX_GYROS, np.nan)
    gyro[:rates.size] = rates
    return [state, measurement.accelerations, position, heading, gyro, reference.ravel(),
            feedback, float(engaged), float(fixes.size // 2), float(headings.size),
            float(rates.size // 3)]


@pytest.mark.parametrize("variant", list(_designs()))
def test_step_function_reproduces_the_python_dp_computer(variant):
    """600 samples with lost signals, DP engaged at 50 and paused at 200-260: all outputs."""
    design = _designs()[variant]
    function = step_function(design, H)
    computer = reference_computer(design, H)
    levers = design.suite.levers if design.suite is not None else np.zeros((4, 3))
    sensors = DpSensors(levers, 0.01, 0.02, (0.002, 0.002, 0.002), 0.001, seed=3)
    rng = np.random.default_rng(1)
    layout = state_layout(design)
    statuses, origins, jumps, held, gyro_jumps = set(), set(), [], [], []
    for k in range(SAMPLES):
        measurement = _sample(design, sensors, rng, k)
        reference = rng.normal(0.0, 0.1, (3, 3))
        feedback = rng.normal(0.0, 20.0, 3) if k % 41 != 7 else np.array([np.nan, 0.0, 0.0])
        engaged = k >= 50 and not 200 <= k < 260
        out = [np.asarray(v).ravel() for v in
               function(*_arguments(pack_state(computer), measurement, reference, feedback,
                                    engaged))]
        command = computer.step(measurement, reference, feedback, engaged)
        state = pack_state(computer)
        scale = np.ones_like(state)
        covariance = layout.slice("P") if "P" in layout.offsets else slice(0, 0)
        scale[covariance] = np.max(np.abs(state[covariance]), initial=1.0)
        assert_allclose(out[0] / scale, state / scale, rtol=1e-9, atol=1e-9,
                        err_msg=f"state at sample {k}")
        assert_allclose(out[1], command.tau, rtol=1e-9, atol=1e-9)
        assert_allclose(out[2], command.thrust, rtol=1e-9, atol=1e-9)
        assert_allclose(np.angle(np.exp(1j * (out[3] - command.angle))), 0.0, atol=1e-9)
        assert int(out[4][0]) == command.status, f"status at sample {k}"
        assert_allclose(out[5][6:9], computer.delta, rtol=1e-9, atol=1e-9)
        statuses.add(command.status)
        if "origin" in layout.offsets:
            origins.add(tuple(np.round(state[layout.slice("origin")], 6)))
            gyro_jumps.append(computer.front_end.gyro_jumps)
            jumps.append(bool(computer.front_end.references.gates[0].excluded))
        else:
            held.append(computer.front_end.eta[:2].copy())
            jumps.append(computer.front_end.jumps)
    assert len(statuses) >= 5              # the lost-signal branches were taken
    if "origin" in layout.offsets:
        assert len(origins) > 10             # the local origin moved with the vessel
        assert max(gyro_jumps) == GYRO_REACQUIRE     # gated, then reacquired
        # the 40 m jump is beyond the NIS gate: none of its fixes is used, the reference
        # is excluded (it is excluded now and then before: this vessel's accelerations are
        # random numbers, not those of its positions)
        assert all(jumps[303:580]) and not any(jumps[:50])
    else:                                    # the nPID held its fix through the 40 m jump
        assert max(jumps) == REACQUIRE_FIXES and jumps[570] == 0    # rejected, reacquired
        assert np.array_equal(held[540], held[299])      # the jumped fixes were not used
        assert np.max(held[560] - held[299]) > 30.0       # after 250 of them, the next one was


def _faulty_readings(k, readings, rng, held):
    """The accelerometer faults of the monitor's sequence at sample k (docstring below)."""
    readings = readings.copy()
    if 100 <= k < 150:
        readings[0:3] += rng.normal(0.0, 0.1, 3)          # sensor 1 noisy: wild points
    if 700 <= k < 760:
        readings[3:6] += 0.1                              # sensor 2 biased
    if 720 <= k < 730:
        readings[6:9] = np.nan                            # and sensor 3 lost: none left
    if 1350 <= k < 1420:
        readings[9:12] = held.setdefault("value", readings[9:12].copy())   # sensor 4 frozen
    if k == 1450:
        readings[0] += 1.0                                # a wild point
    return readings


def test_step_function_follows_the_accelerometer_monitor_through_its_faults():
    """1500 samples of a vessel turning on the spot: a noisy sensor excluded and back after
    agreeing for RETURN_TIME, a bias step with a second sensor lost meanwhile, a freeze, a
    wild point; every output and the whole state against the Python computer."""
    design = load_design("ads-aff")
    function = step_function(design, H)
    computer = reference_computer(design, H)
    sensors = DpSensors(design.suite.levers, 0.01, 0.02, (0.002, 0.002, 0.002), 0.001, seed=5)
    rng, held = np.random.default_rng(2), {}
    suite, excluded = [], []
    for k in range(1500):
        rate = 0.002 / H                                 # psi = 0.4 sin(rate t)
        truth = sensors.measure([0.0, 0.0, 0.4 * math.sin(0.002 * k)],
                                [0.0, 0.0, 0.4 * rate * math.cos(0.002 * k)],
                                [0.0, 0.0, -0.4 * rate ** 2 * math.sin(0.002 * k)])
        measurement = replace(truth, accelerations=_faulty_readings(k, truth.accelerations, rng,
                                                                    held))
        reference, feedback = np.zeros((3, 3)), np.array([10.0, -5.0, 2.0])
        out = [np.asarray(v).ravel() for v in
               function(*_arguments(pack_state(computer), measurement, reference, feedback,
                                    k >= 50))]
        command = computer.step(measurement, reference, feedback, k >= 50)
        state = pack_state(computer)
        scale = np.ones_like(state)
        scale[state_layout(design).slice("P")] = np.max(np.abs(state[state_layout(design).slice(
            "P")]))
        assert_allclose(out[0] / scale, state / scale, rtol=1e-9, atol=1e-9,
                        err_msg=f"state at sample {k}")
        assert int(out[4][0]) == command.status, f"status at sample {k}"
        assert_allclose(out[1], command.tau, rtol=1e-9, atol=1e-9)
        monitor = computer.front_end.monitor
        excluded.append(monitor.excluded)
        suite.append(command.status & STATUS["accelerometers"])
    excluded = np.array(excluded)
    changes = [(int(k), int(excluded[k])) for k in np.flatnonzero(np.diff(excluded)) + 1]
    agreeing = round(RETURN_TIME / H)
    assert [sensor for _, sensor in changes] == [0, -1, 1, -1, 3]
    (noisy, _), (back, _), (biased, _), (back_again, _), (frozen, _) = changes
    assert 100 <= noisy < 150 and 150 + agreeing < back < 150 + agreeing + 100
    assert 700 <= biased < 705 and 760 + agreeing < back_again < 760 + agreeing + 100
    assert frozen == 1350 + STALE_LIMIT
    lost = np.flatnonzero(np.array(suite) != 0).tolist()  # sensor 3 lost with 2 out; the wild
    assert lost == list(range(720, 730)) + [1450]         # point while 4 is out: no isolation


def _step_both(function, computer, measurement, engaged, k):
    """One sample at rest through the step and the Python computer, their states and status
    compared; the Python command."""
    out = [np.asarray(v).ravel() for v in
           function(*_arguments(pack_state(computer), measurement, np.zeros((3, 3)),
                                np.zeros(3), engaged))]
    command = computer.step(measurement, np.zeros((3, 3)), np.zeros(3), engaged)
    state = pack_state(computer)
    scale = np.ones_like(state)
    layout = state_layout(computer.design)
    if "P" in layout.offsets:                 # the covariance at its own scale
        scale[layout.slice("P")] = np.max(np.abs(state[layout.slice("P")]))
    assert_allclose(out[0] / scale, state / scale, rtol=1e-9, atol=1e-9,
                    err_msg=f"state at sample {k}")
    assert int(out[4][0]) == command.status, f"status at sample {k}"
    assert_allclose(out[1], command.tau, rtol=1e-9, atol=1e-9)
    return command


def test_the_position_gate_drops_what_the_inertial_prediction_contradicts():
    """A vessel at rest: a 1 m wild point is dropped alone; a 5 m jump for 2 s excludes the
    reference within three fixes, which comes back RETURN_TIME after it agrees again; a fix
    frozen for longer than STALE_TIME is lost. Step and Python alike."""
    design = load_design("ads-aff")
    function = step_function(design, H)
    computer = reference_computer(design, H)
    sensors = DpSensors(design.suite.levers, 0.01, 0.02, (0.002, 0.002, 0.002), 0.001, seed=8)
    frozen, flags, excluded = None, [], []
    for k in range(1300):
        measurement = sensors.measure(np.zeros(3), np.zeros(3), np.zeros(3))
        position = measurement.position.copy()
        if k == 100:
            position[0] += 1.0
        if 200 <= k < 300:
            position += 5.0
        if 1000 <= k < 1250:
            frozen = position if frozen is None else frozen
            position = frozen
        measurement = replace(measurement, position=position)
        command = _step_both(function, computer, measurement, k >= 50, k)
        flags.append(bool(command.status & STATUS["position"]))
        excluded.append(bool(computer.front_end.references.gates[0].excluded))
    flagged = np.flatnonzero(flags)
    back = 300 + round(RETURN_TIME / H)
    stale = 1000 + round(STALE_TIME / H)
    assert flagged.tolist() == [100] + list(range(200, back)) + list(range(stale, 1250))
    assert np.flatnonzero(excluded).tolist() == list(range(202, back - 1))


def test_the_heading_filter_names_the_compass_or_the_gyro_as_the_python_computer_does():
    """A vessel turning slowly: a compass wild point, a 2 deg compass step for 2 s (excluded,
    back after agreeing), a gyro drift (its bias taken off, flagged) that ends at once
    (excluded, back at its healthy bias after agreeing), a compass frozen within its gate
    (held, then frozen after STALE_TIME)."""
    design = load_design("ads-aff")
    function = step_function(design, H)
    computer = reference_computer(design, H)
    sensors = DpSensors(design.suite.levers, 0.01, 0.02, (0.002, 0.002, 0.002), 0.001, seed=12)
    heading_flags, gyro_flags, compass_excluded, gyro_excluded = [], [], [], []
    frozen = None
    for k in range(2300):
        rate = 0.001 / H
        truth = sensors.measure([0.0, 0.0, 0.3 * math.sin(0.001 * k)],
                                [0.0, 0.0, 0.3 * rate * math.cos(0.001 * k)],
                                [0.0, 0.0, -0.3 * rate ** 2 * math.sin(0.001 * k)])
        heading, gyro = truth.heading, truth.gyro.copy()
        if k == 100:
            heading += 0.5
        if 200 <= k < 300:
            heading += math.radians(2.0)
        if 1200 <= k < 1700:
            gyro[2] += 0.002 * (k - 1200) * H               # 2 mrad/s per second
        if k == 2000:                                   # frozen within its gate
            frozen = truth.heading.copy()
        if k >= 2000:
            heading = frozen
        measurement = replace(truth, heading=heading, gyro=gyro)
        command = _step_both(function, computer, measurement, k >= 50, k)
        heading_flags.append(bool(command.status & STATUS["heading"]))
        gyro_flags.append(bool(command.status & STATUS["gyro"]))
        compass_excluded.append(computer.front_end.heading_filter.compasses[0].excluded)
        gyro_excluded.append(computer.front_end.heading_filter.gyro.excluded)
    heading_flags, gyro_flags = np.array(heading_flags), np.array(gyro_flags)
    back = 300 + round(RETURN_TIME / H)
    assert np.flatnonzero(heading_flags[:1000]).tolist() == [100] + list(range(200, back))
    stale = 2000 + round(STALE_TIME / H)             # held until then, with its last verdict
    assert heading_flags[stale:].all() and not heading_flags[2000:stale].any()
    # while the gyro drifts, a compass reading may fall outside its gate now and then, but
    # the compass is not excluded: the drift goes into the gyro's bias
    assert not any(compass_excluded[back:2000]) and heading_flags[back:2000].sum() <= 3
    drifted = np.flatnonzero(gyro_flags)
    assert not gyro_flags[:1200].any() and 1200 < drifted[0] < 1700     # the bias taken off
    # the drift ends: the gyro's jump back excludes it; it returns at its healthy bias
    excluded = np.flatnonzero(gyro_excluded)
    assert 1700 <= excluded[0] < 1710 and excluded[-1] - excluded[0] < round(RETURN_TIME / H) + 50
    assert not gyro_flags[excluded[-1] + 2:].any()
    heading_filter = computer.front_end.heading_filter
    assert abs(heading_filter.bias) < 5.0 * np.sqrt(heading_filter.p[2, 2])      # not the drift


@pytest.mark.parametrize("name", ["ads-aff", "ads-npid"])
def test_step_function_votes_among_three_position_references_as_the_python_computer(name):
    """Three references at rest: the second jumps 5 m, the third is lost meanwhile, the first
    freezes. The AFF observer gates and excludes the jumping one, the nPID takes the median
    and names the outlier; every sample's state and status as the Python computer's."""
    design = load_design(name)
    function = step_function(design, H)
    computer = reference_computer(design, H, references=3)
    levers = design.suite.levers if design.suite is not None else np.zeros((4, 3))
    references = [PositionReference(f"position:{k}", (0.002, 0.002)) for k in (1, 2, 3)]
    sensors = DpSensors(levers, 0.01, 0.02, (0.002, 0.002, 0.002), 0.001, seed=9,
                        references=references)
    frozen, statuses = None, []
    for k in range(900):
        measurement = sensors.measure(np.zeros(3), np.zeros(3), np.zeros(3))
        position = measurement.position.copy()
        if 100 <= k < 300:
            position[2:4] += 5.0
        if 150 <= k < 200:
            position[4:6] = np.nan
        if k >= 400:
            frozen = position[0:2] if frozen is None else frozen
            position[0:2] = frozen
        measurement = replace(measurement, position=position)
        if name == "ads-npid":
            measurement = replace(measurement, accelerations=np.zeros(0))
        command = _step_both(function, computer, measurement, k >= 50, k)
        statuses.append(command.status)
    named = np.array([[bool(status & reference_bit(r)) for r in range(3)] for status in statuses])
    lost = np.array([bool(status & STATUS["position"]) for status in statuses])
    assert not lost.any()                                 # a fix was used at every sample
    assert named[150:200, 2].all() and not named[:150, 2].any()          # the lost one
    assert named[400 + round(STALE_TIME / H):, 0].all()         # the frozen one
    jumped = np.flatnonzero(named[:, 1])
    if name == "ads-aff":         # gated, excluded, back RETURN_TIME after it agrees again
        assert jumped[0] == 100 and jumped[-1] == 300 + round(RETURN_TIME / H) - 1
    else:                         # beyond POSITION_GATE? no: 5 m is within it, not named
        assert jumped.size == 0


@pytest.mark.parametrize("name", ["ads-aff", "ads-npid"])
def test_step_function_takes_slow_references_and_compasses_as_the_python_computer(name):
    """References with a new fix every 1 s, 0.5 s and 0.1 s, compasses with a new reading
    every 0.1 s, 1 s and every sample, on a vessel at rest. A held reading is no fault: none
    is flagged until the 1 s reference jumps 20 m for 10 s (from sample 200) and the 0.1 s
    compass freezes (from sample 1000). The AFF observer flags the jumping reference from its
    first jumped fix until RETURN_TIME after its first good one (it was excluded; the held
    samples count as time), the nPID while its held fix is beyond POSITION_GATE from the
    median; both flag the frozen compass STALE_TIME after its last new reading. Every
    sample's state and status as the Python computer's."""
    design = load_design(name)
    function = step_function(design, H)
    computer = reference_computer(design, H, references=3, compasses=3)
    levers = design.suite.levers if design.suite is not None else np.zeros((4, 3))
    references = [PositionReference(f"position:{k}", (0.002, 0.002), period=period)
                  for k, period in ((1, 1.0), (2, 0.5), (3, 0.1))]
    compasses = [Compass(f"compass:{k}", 0.002, period=period)
                 for k, period in ((1, 0.1), (2, 1.0), (3, 0.0))]
    sensors = DpSensors(levers, 0.01, 0.02, (0.002, 0.002, 0.002), 0.001, seed=13,
                        references=references, compasses=compasses)
    frozen, statuses = None, []
    for k in range(1400):
        measurement = sensors.measure(np.zeros(3), np.zeros(3), np.zeros(3))
        position, heading = measurement.position.copy(), measurement.heading.copy()
        if 200 <= k < 700:
            position[0:2] += 20.0
        if k >= 1000:
            frozen = heading[0] if frozen is None else frozen
            heading[0] = frozen
        measurement = replace(measurement, position=position, heading=heading)
        if name == "ads-npid":
            measurement = replace(measurement, accelerations=np.zeros(0))
        statuses.append(_step_both(function, computer, measurement, k >= 50, k).status)
    references_named = np.array([[bool(status & reference_bit(r)) for r in range(3)]
                                 for status in statuses])
    compasses_named = np.array([[bool(status & compass_bit(c)) for c in range(3)]
                                for status in statuses])
    assert not any(status & (STATUS["position"] | STATUS["heading"]) for status in statuses)
    back = 700 + round(RETURN_TIME / H) if name == "ads-aff" else 700
    assert np.flatnonzero(references_named[:, 0]).tolist() == list(range(200, back))
    assert not references_named[:, 1:].any()
    frozen_at = 1000 + round(STALE_TIME / H)
    assert np.flatnonzero(compasses_named[:, 0]).tolist() == list(range(frozen_at, 1400))
    assert not compasses_named[:, 1:].any()


@pytest.mark.parametrize("group, value", [("accelerations", np.nan), ("position", np.inf),
                                          ("heading", np.nan), ("gyro", -np.inf),
                                          ("reference", np.nan), ("thrust_feedback", 1e300)])
def test_each_lost_input_sets_its_own_status_bit_and_the_command_stays_finite(group, value):
    design = load_design("ads-aff")
    function = step_function(design, H)
    computer = reference_computer(design, H)
    good = {"accelerations": np.tile([0.0, 0.0, -9.81], design.suite.levers.size // 3),
            "position": np.zeros(2 * MAX_REFERENCES), "heading": np.zeros(MAX_COMPASSES),
            "gyro": np.zeros(3 * MAX_GYROS),
            "reference": np.zeros(9), "thrust_feedback": np.zeros(3)}
    rng = np.random.default_rng(0)

    def live(inputs):                      # readings with noise: identical ones are held
        return {**inputs, **{key: inputs[key] + rng.normal(0.0, 1e-3, inputs[key].size)
                             for key in ("accelerations", "position", "heading", "gyro")}}
    state = pack_state(computer)
    for _ in range(3):                     # engaged, so that the filter has a previous sample
        state = function(state, *live(good).values(), 1.0, 1.0, 1.0, 1.0)[0]
    inputs = live(good)
    inputs[group] = np.full_like(good[group], value)
    out = [np.asarray(v).ravel() for v in function(state, *inputs.values(), 1.0, 1.0, 1.0,
                                                     1.0)]
    bit = STATUS["gyro" if group == "gyro" else group.replace("accelerations",
                                                              "accelerometers")]
    if group == "accelerations":           # every sensor lost, each named
        bit += sum(accelerometer_bit(i) for i in range(len(design.suite.sensors)))
    if group == "position":                # the one reference connected, named
        bit += reference_bit(0)
    if group == "heading":                 # the one compass connected, named
        bit += compass_bit(0)
    if group == "gyro":                    # the one gyro connected, named
        bit += gyro_bit(0)
    assert int(out[4][0]) == bit
    assert np.all(np.isfinite(np.concatenate(out)))


@pytest.mark.parametrize("name", ["ads-aff", "ads-npid"])
def test_step_function_votes_among_three_compasses_as_the_python_computer(name):
    """Three compasses on a vessel turning slowly: the second steps 2 deg for 4 s, the third
    is lost for 1 s later, the first freezes. The AFF heading filter gates and excludes the
    stepping one, the nPID takes the median and names it; the heading stays within 0.5 deg
    of the truth throughout; every sample's state and status as the Python computer's."""
    design = load_design(name)
    function = step_function(design, H)
    computer = reference_computer(design, H, compasses=3)
    levers = design.suite.levers if design.suite is not None else np.zeros((4, 3))
    sensors = DpSensors(levers, 0.01, 0.02, (0.002, 0.002, 0.002), 0.001, seed=10,
                        compasses=[Compass(f"compass:{k}", 0.002) for k in (1, 2, 3)])
    rate = 0.001 / H
    frozen, statuses, errors = None, [], []
    for k in range(1400):
        psi = 0.3 * math.sin(0.001 * k)
        measurement = sensors.measure([0.0, 0.0, psi], [0.0, 0.0, 0.3 * rate * math.cos(
            0.001 * k)], [0.0, 0.0, -0.3 * rate ** 2 * math.sin(0.001 * k)])
        heading = measurement.heading.copy()
        if 200 <= k < 400:
            heading[1] += math.radians(2.0)
        if 500 <= k < 550:
            heading[2] = np.nan
        if k >= 1000:
            frozen = heading[0] if frozen is None else frozen
            heading[0] = frozen
        measurement = replace(measurement, heading=heading)
        if name == "ads-npid":
            measurement = replace(measurement, accelerations=np.zeros(0))
        command = _step_both(function, computer, measurement, k >= 50, k)
        statuses.append(command.status)
        front = computer.front_end
        errors.append((front.heading if name == "ads-aff" else front.eta[2]) - psi)
    named = np.array([[bool(status & compass_bit(c)) for c in range(3)] for status in statuses])
    assert not any(status & STATUS["heading"] for status in statuses)   # a heading every sample
    assert np.max(np.abs(errors)) < math.radians(0.5)
    assert named[500:550, 2].all() and not named[:500, 2].any() and not named[550:, 2].any()
    stepped = np.flatnonzero(named[:, 1])
    if name == "ads-aff":     # gated at once, excluded, back RETURN_TIME after it agrees again
        assert stepped.tolist() == list(range(200, 400 + round(RETURN_TIME / H)))
    else:                     # named while 2 deg (beyond HEADING_GATE) from the median
        assert stepped.tolist() == list(range(200, 400))
    frozen_at = 1000 + round(STALE_TIME / H)        # held (a slow compass) until then
    assert named[frozen_at:, 0].all() and not named[:frozen_at, 0].any()


def test_step_function_votes_among_three_gyros_as_the_python_computer():
    """Three gyros on a vessel turning slowly: the third is lost for 1 s and shows a wild
    point, the second drifts in roll (the axis nothing else checks) for 14 s, the first
    freezes once the second is back. The vote outvotes and names each; the observer's
    gravity estimate stays within 0.1 deg of a twin's with healthy gyros (a single gyro with
    that drift turns it by about 58 deg); every sample's state and status are the Python
    computer's."""
    design = load_design("ads-aff")
    function = step_function(design, H)
    computer, twin = (reference_computer(design, H, gyros=3) for _ in range(2))
    sensors = DpSensors(design.suite.levers, 0.01, 0.02, (0.002, 0.002, 0.002), 0.001, seed=11,
                        gyros=[Gyro(f"gyro:{k}", 0.001) for k in (1, 2, 3)])
    rate = 0.001 / H
    frozen, statuses = None, []
    for k in range(1700):
        measurement = sensors.measure(
            [0.0, 0.0, 0.3 * math.sin(0.001 * k)], [0.0, 0.0, 0.3 * rate * math.cos(0.001 * k)],
            [0.0, 0.0, -0.3 * rate ** 2 * math.sin(0.001 * k)])
        gyro = measurement.gyro.copy()
        if 200 <= k < 900:
            gyro[3] += 0.002 * (k - 200) * H                  # 2 mrad/s per second, in roll
        if 100 <= k < 150:
            gyro[6:9] = np.nan
        if k == 170:
            gyro[8] += 0.5
        if k >= 1450:
            frozen = gyro[0:3].copy() if frozen is None else frozen
            gyro[0:3] = frozen
        command = _step_both(function, computer, replace(measurement, gyro=gyro), k >= 50, k)
        twin.step(measurement, np.zeros((3, 3)), np.zeros(3), k >= 50)
        statuses.append(command.status)
        ours, theirs = (c.front_end.observer.x[9:12] for c in (computer, twin))
        cosine = ours @ theirs / np.linalg.norm(ours) / np.linalg.norm(theirs)
        assert math.degrees(math.acos(min(cosine, 1.0))) < 0.1, k
    named = np.array([[bool(status & gyro_bit(g)) for g in range(3)] for status in statuses])
    assert not any(status & STATUS["gyro"] for status in statuses[50:])   # a rate throughout
    drifted = np.flatnonzero(named[:, 1])
    assert 200 < drifted[0] < 500 and named[drifted[0] + 100:900, 1].all()
    assert not named[900 + round(RETURN_TIME / H) + 1:, 1].any()          # back after agreeing
    assert np.flatnonzero(named[:, 2]).tolist() == list(range(100, 150)) + [170]
    assert named[1451:, 0].all() and not named[:1450, 0].any()           # a repeat: stale
