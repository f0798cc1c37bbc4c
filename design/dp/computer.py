"""The DP computer: once per sample, from sensor readings to thruster commands.

This is the Python reference of the exported C step (``aff.design.export.c_code``):
the motion front end (the observer of Section III-C on the accelerometer
suite, or the measured eta of the nPID), the controller of
``aff.design.vessel.controllers`` (Gamma - Delta, or the nPID with its passive
observer) and the thrust allocation of ``aff.models.vessel.thrusters``.

Lost signals. Any input may be NaN or infinite (a dead sensor, a dropped
message), or absurd (beyond ``RANGES``: a corrupted message). Such a value
never reaches the arithmetic; per signal group:

- accelerometers: the single-fault monitor of
  ``aff.design.sensing.accelerometer_monitor`` tests every sample's readings,
  leaves out a lost, stale or wild reading and excludes a faulty sensor;
  (a_co, alpha) then come from the other sensors and the gyro. Each sensor
  left out sets its own bit (``accelerometer_bit``). When the suite gives no
  acceleration (two sensors out, or a fault it cannot isolate), the last u is
  used again for the observer's prediction, and the controller falls back
  to integral action: Delta advances by K_I z_2 instead of by the rejection
  filter (``aff.design.vessel.rejection``), bumplessly both ways;
- position (x or y): no position update (the observer predicts). After the
  first fix, a fix is tested against the observer's prediction by its
  normalised innovation squared (NIS) nu^T S^-1 nu, nu the fix less the
  predicted position and S the predicted position covariance plus the
  fix's noise, both in NED: beyond the chi-square quantile with two
  degrees of freedom at ``FALSE_ALARMS_PER_HOUR`` per sample
  (:func:`position_nis_gate`), the fix contradicts the inertial prediction (a
  jump, a wild point, a bias or drift beyond the gate) and is treated as
  lost; the observer dead-reckons on the accelerometers, its covariance
  grows, and a fix is taken again once it agrees with the prediction as far
  as that covariance says. Rejected fixes count as the accelerometer
  monitor's wild points do (four in a row exclude the reference: a jump
  that stays, a bias, a noisy reference),
  and it comes back once its fixes have passed the gate for
  ``RETURN_TIME``. A fix identical to the one before is held (a
  reference slower than the computer repeats its last fix): it is not
  taken again, and the reference's bit keeps the verdict on its last new
  fix; one held for ``STALE_TIME`` (a frozen reference) is lost until it
  changes;
- heading and gyro: the heading filter of ``aff.design.sensing.heading_filter``
  tests each compass and the gyro's yaw rate against each other and the
  accelerometers' alpha_z. The heading is the mean of the good compasses'
  headings: those it takes, and those held after a reading it took (a held
  reading, as a held fix, is not taken again, and keeps its bit as it was); a
  compass it does not take (lost, frozen, beyond its gate, excluded) sets its
  own bit (``compass_bit``), and with none good the filter's heading stands
  in. The gyro's yaw rate, if not taken, is
  replaced by the filter's rate (the roll and pitch
  rates hold their last good value: on those axes only other gyros check a
  gyro). A gyro whose bias estimate has left its error (a
  drift) is still used, less that bias, with its bit set; once excluded, it
  is judged against the bias it had before its fault, and returns at that
  bias. The gyro's rate is first the vote below, checked as after it;
- gyros: the vote of ``aff.design.sensing.gyro_vote`` takes the median per
  axis of the gyros whose reading is finite, within ``GYRO_RANGE`` and not
  frozen, gates each against it, and gives the median of those that pass: with
  three gyros one that fails on any axis (the roll and pitch rates have no
  other check) is outvoted and named by its bit (``gyro_bit``), and after
  four rejections in a row excluded until it agrees again. With one gyro the
  vote is that gyro;
- gyro rate (none voted, or a rate beyond ``GYRO_RANGE`` radians per sample,
  where the step's series for the rotation would lose accuracy): the last
  good rate is used, and no rate update. A reading more than ``GYRO_GATE`` from the
  observer's predicted rate on some axis (an in-range wild point, which the
  prediction would otherwise turn the gravity estimate with) is treated as
  lost too, unless ``GYRO_REACQUIRE`` readings in a row have been: then the
  next one is used, and the observer's rate estimate restarts at it (the gyro
  is right, the estimate is not);
- reference (any entry): the last good reference is used;
- thrust feedback (any entry): the last commanded tau stands in for it;
- nPID position or heading: the last good value is used; a fix more than
  ``POSITION_GATE`` from the last one used counts as lost, with the same
  ``REACQUIRE_FIXES`` rule. The heading is the median of the compasses whose
  reading is finite and not frozen (``STALE_TIME``), so that with three one
  failing compass is outvoted; a compass more than ``HEADING_GATE`` from that
  median is named by its bit.

Each group sets its bit of the status (``STATUS``; the accelerometers, the
position references and the compasses one bit per sensor besides); a status
of 0 means every input was good. Should
the command itself come out non-finite (an overflow), the last good command
is repeated and the ``output`` bit is set;
a command beyond ``TAU_LIMIT`` is scaled down to it. Should the observer's
state or covariance hold a non-finite value, or one beyond ``STATE_LIMIT``
or ``COVARIANCE_LIMIT`` of ``aff.design.sensing.observer`` (no vessel moves
so), or its innovation covariance not be positive definite (rounding after
extreme inputs), it restarts from
its initial state or covariance and the ``observer`` bit is set. Before the
first good position fix the observer dead-reckons from a local origin at
(0, 0); the first fix moves the origin there and zeroes p_v.

Engaging. While DP is not engaged only the front end runs. The controller
keeps Delta, but not the sample it would pair the next acceleration with;
the nPID starts afresh at each engagement (its observer at the measured eta,
velocity, bias and integral at zero).
"""

import math
from dataclasses import dataclass

import numpy as np

from aff.design.sensing.accelerometer_monitor import MAX_SENSORS
from aff.design.sensing.accelerometer_monitor import RANGE as ACCELERATION_RANGE
from aff.design.sensing.accelerometer_monitor import AccelerometerMonitor
from aff.design.sensing.gyro_vote import GyroVote
from aff.design.sensing.heading_filter import HeadingFilter
from aff.design.sensing.measurement_gate import MeasurementGate
from aff.design.sensing.motion_source import MotionEstimate
from aff.design.sensing.observer import AccelerationObserver
from aff.design.sensing.voting import median_of_rows
from aff.design.vessel.controllers import make_controller
from aff.models.kinematics import yaw_matrix
from aff.models.sensors.accelerometers import GRAVITY
from aff.models.sensors.compasses import MAX_COMPASSES
from aff.models.sensors.gyros import MAX_GYROS
from aff.models.sensors.parity import FALSE_ALARMS_PER_HOUR, detection_threshold
from aff.models.sensors.position_references import MAX_REFERENCES
from aff.models.vessel.thrusters import PseudoInverseAllocation

STATUS = {"accelerometers": 1, "position": 2, "heading": 4, "gyro": 8, "reference": 16,
          "thrust_feedback": 32, "output": 64, "observer": 128}
"""Status bits of a DP computer step: which inputs were replaced, and why the output was held.

``accelerometers``: the suite gave no acceleration in this sample."""

ACCELEROMETER_STATUS = 256
"""The status bit of the suite's first sensor; sensor i (from 0) has ACCELEROMETER_STATUS << i."""


REFERENCE_STATUS = ACCELEROMETER_STATUS << MAX_SENSORS
"""The status bit of the first position reference; reference k (from 0) has it << k."""


COMPASS_STATUS = REFERENCE_STATUS << MAX_REFERENCES
"""The status bit of the first compass; compass k (from 0) has it << k."""

GYRO_STATUS = COMPASS_STATUS << MAX_COMPASSES
"""The status bit of the first rate gyro; gyro k (from 0) has it << k."""


def accelerometer_bit(sensor):
    """The status bit set when accelerometer ``sensor`` (from 0) is left out of a sample."""
    return ACCELEROMETER_STATUS << sensor


def reference_bit(reference):
    """The status bit set when position reference ``reference`` (from 0) is not good: its fix
    is not used, and not held after a fix that was."""
    return REFERENCE_STATUS << reference


def compass_bit(compass):
    """The status bit set when compass ``compass`` (from 0) is not good: its heading is not
    used, and not held after one that was."""
    return COMPASS_STATUS << compass


def gyro_bit(gyro):
    """The status bit set when rate gyro ``gyro`` (from 0) is left out of the vote."""
    return GYRO_STATUS << gyro


def status_bits(design):
    """Every status bit of a design's DP computer by name: ``STATUS``, one per position
    reference slot (``position:K``, K from 1) and per compass slot (``compass:K``), and for an
    AFF design one per gyro slot (``gyro:K``) and per accelerometer of its suite
    (``accelerometer:NAME``)."""
    bits = dict(STATUS)
    if design.law_family.feedforward and design.suite is not None:
        bits.update({f"accelerometer:{sensor.name}": accelerometer_bit(i)
                     for i, sensor in enumerate(design.suite.sensors)})
    bits.update({f"position:{k + 1}": reference_bit(k) for k in range(MAX_REFERENCES)})
    bits.update({f"compass:{k + 1}": compass_bit(k) for k in range(MAX_COMPASSES)})
    if design.law_family.feedforward:
        bits.update({f"gyro:{k + 1}": gyro_bit(k) for k in range(MAX_GYROS)})
    return bits


GYRO_RANGE = 1.0
"""Largest |omega| h [rad] a gyro reading may show (50 rad/s at 50 Hz); beyond it, it is lost."""

GYRO_GATE = 0.2
"""Largest difference [rad/s] per axis of a gyro reading from the observer's predicted rate.

Twenty times what a vessel's rate changes in a sample at 0.5 rad/s^2 (h = 20 ms).
"""

GYRO_REACQUIRE = 50
"""Gated gyro readings in a row (1 s at 50 Hz) after which the next one is used."""

REBASE_DISTANCE = 1.0
"""How far [m] the vessel may move from the observer's local origin before it moves too."""


RANGES = {"accelerations": ACCELERATION_RANGE, "position": 1e7, "heading": 1e6, "reference": 1e7,
          "thrust_feedback": 1e12}
"""Largest |value| of a good input, per group [SI units: m/s^2, m, rad, m and /s, N and N m].

Generous bounds (100 g; 10 000 km; an unwrapped heading of 160 000 turns):
they only keep a corrupted value from overflowing the arithmetic.
"""

POSITION_GATE = 10.0
"""Largest jump [m] of a position fix, per NED axis, from the last fix the nPID used."""

REACQUIRE_FIXES = 250
"""Jumping fixes in a row (5 s at 50 Hz) after which the nPID uses the next one.

Lost (NaN) fixes in between neither count nor break the row."""

HEADING_GATE = math.radians(1.0)
"""Largest difference [rad] of a compass from the median of the compasses before the nPID
names it (ten times the default compass noise of 0.1 deg)."""

def position_nis_gate(sample_time):
    """Largest NIS of a position fix the observer takes: the chi-square quantile with 2 dof
    whose tail is ``FALSE_ALARMS_PER_HOUR`` per sample of ``sample_time`` [s]."""
    return detection_threshold(2, FALSE_ALARMS_PER_HOUR, sample_time)



TAU_LIMIT = 1e12
"""Largest |tau| entry [N, N m] of a command; a larger one is scaled down to it."""


def _bits(bit, flags):
    """The status bits ``bit(k)`` of the sensors k whose entry of ``flags`` (K,) is set."""
    return sum(bit(k) for k, flag in enumerate(flags.tolist()) if flag)


def _finite(values):
    return bool(np.isfinite(values).all())


def _good(values, group):
    """Whether every entry is finite and within RANGES[group] (the largest |entry| is NaN if
    any entry is, and NaN fails the test)."""
    return bool(np.abs(np.asarray(values, dtype=float)).max() <= RANGES[group])


@dataclass(frozen=True)
class ThrusterCommand:
    """What the DP computer sends at one sample."""

    tau: np.ndarray      # commanded generalized force [N, N, N m]
    thrust: np.ndarray   # (n,) thruster forces [N] (empty for a vessel without thrusters)
    angle: np.ndarray    # (n,) thruster angles [rad]
    status: int          # bits of STATUS


class ObserverFrontEnd:
    """eta, nu and nu' from a ``aff.models.sensors.dp_sensors.DpMeasurement``, through the observer.

    The LTV Kalman filter (``aff.design.sensing.observer``) sees the readings, the
    position in the body frame and the gyro; eta's heading is the compass
    reading, nu's yaw rate the gyro's, and nu' = (u', v', r') is handed over
    one sample late, as the AFF controller pairs it with that sample's thrust.

    Positions are taken from a local origin near the vessel, not from the NED
    origin: p_v = R(psi)^T p rotates with the measured heading, so compass
    noise would enter as |p| times itself, and gyro noise through S(p_v) as
    well. The origin is the first position fix, and moves to the estimated
    position whenever the vessel is more than ``REBASE_DISTANCE`` from it
    (the state's p_v shifts with it), so |p| stays within a metre.

    Parameters
    ----------
    levers : (N, 3) array_like
        The suite's accelerometer positions [m].
    sample_time : float
        h [s].
    noise : aff.design.sensing.observer_noise.ObserverNoise
        What the filter is tuned for.
    references, compasses, gyros : int
        K, the position references, the compasses and the rate gyros it reads
        (1 to ``MAX_REFERENCES``, ``MAX_COMPASSES``, ``MAX_GYROS``).
    """

    def __init__(self, levers, sample_time, noise, references=1, compasses=1, gyros=1):
        levers = np.asarray(levers, dtype=float).reshape(-1, 3)
        state = np.zeros(18)
        state[9:12] = (0.0, 0.0, -GRAVITY)
        self.observer = AccelerationObserver(levers, sample_time, noise, state=state)
        self.origin, self.started = np.zeros(2), False
        self.references = References(references)
        self.position_gate = position_nis_gate(sample_time)
        self.gyro_jumps = 0
        level = self.observer.estimation @ np.tile((0.0, 0.0, -GRAVITY), len(levers))
        self.monitor = AccelerometerMonitor(levers, sample_time, noise.accelerometer, level)
        matrices = self.monitor.matrices             # u = (E - K V) a_c, per configuration
        estimation = matrices.estimation - matrices.bias_transfer @ matrices.parity
        self.input_covariances = (noise.accelerometer ** 2
                                  * estimation @ estimation.transpose(0, 2, 1))
        self.heading, self.gyro = 0.0, np.zeros(3)
        self.heading_filter = HeadingFilter(sample_time, noise, compasses)
        self.gyro_vote = GyroVote(gyros, sample_time, noise.gyro, GYRO_RANGE)
        self.previous_nu_dot = np.full(3, np.nan)

    def estimate(self, measurement):
        """Return (MotionEstimate, status bits) of this sample's measurement."""
        status, gyro_used = self._heading_and_rate(measurement)
        checked = self.monitor.check(measurement.accelerations, self.gyro)
        readings_good = checked.config >= 0
        if not readings_good:
            status |= STATUS["accelerometers"]
        status |= _bits(accelerometer_bit, checked.out)
        rotation = yaw_matrix(self.heading)
        used, references_good = self._accept_fixes(measurement.position, rotation)
        position_good = bool(used.any())
        if not references_good.any():
            status |= STATUS["position"]
        status |= _bits(reference_bit, ~references_good)
        fixes = np.asarray(measurement.position, dtype=float).reshape(-1, 2)[:used.size]
        local = (np.append(np.mean(fixes[used], axis=0) - self.origin, 0.0) if position_good
                 else np.zeros(3))
        input_covariance = self.input_covariances[max(checked.config, 0)]
        estimate = self.observer.step_input(
            checked.u, rotation.T @ local, self.gyro, measured=(position_good, gyro_used),
            input_covariance=input_covariance, position_count=max(int(used.sum()), 1))
        self.heading_filter.predict(estimate.alpha[2], input_covariance[5, 5])
        if self.observer.reset:
            status |= STATUS["observer"]
        position = (rotation @ estimate.p_v)[:2]
        if math.hypot(position[0], position[1]) > REBASE_DISTANCE:      # p_v moved on by Phi_pp = Q
            shift = rotation.T @ np.append(position, 0.0)
            self.observer.x[0:3] -= self.observer.transition[0:3, 0:3] @ shift
            self.origin = self.origin + position
            position = np.zeros(2)
        position = self.origin + position
        motion = MotionEstimate(np.array([position[0], position[1], self.heading]),
                                np.array([estimate.v[0], estimate.v[1], self.gyro[2]]),
                                self.previous_nu_dot)
        self.previous_nu_dot = (np.array([estimate.v_dot[0], estimate.v_dot[1],
                                          estimate.alpha[2]])
                                if readings_good else np.full(3, np.nan))
        return motion, status

    def _heading_and_rate(self, measurement):
        """Set this sample's heading and angular rate through the heading filter.

        Returns (status bits of the compasses and the gyro, whether the gyro's
        reading is used).
        """
        status = 0
        headings = compass_readings(measurement, len(self.heading_filter.compasses))
        headings_good = np.array([_good(heading, "heading") for heading in headings])
        rate, gyros_used = self.gyro_vote.vote(measurement.gyro)
        status |= _bits(gyro_bit, ~gyros_used)
        gyro_good = self._accept_gyro(rate)
        compasses_good, gyro_used = self.heading_filter.update(
            np.where(headings_good, headings, 0.0), headings_good,
            rate if gyro_good else np.zeros(3), gyro_good)
        status |= _bits(compass_bit, ~compasses_good)
        if compasses_good.any():          # new, or held after a reading that was taken
            self.heading = float(np.sum(headings[compasses_good])) / int(compasses_good.sum())
        else:
            status |= STATUS["heading"]
            if self.heading_filter.started:
                self.heading = self.heading_filter.heading
        if gyro_used:
            self.gyro = rate.copy()
            if self.heading_filter.gyro_biased:          # a drift: flagged, and taken off
                status |= STATUS["gyro"]
                self.gyro[2] -= self.heading_filter.bias
        else:
            status |= STATUS["gyro"]
            self.gyro[2] = self.heading_filter.rate
        return status, gyro_used

    def _accept_gyro(self, gyro):
        """Whether a gyro reading is used: finite, within range and near the predicted rate.

        A reading taken after ``GYRO_REACQUIRE`` gated ones restarts the
        observer's rate estimate at it, as a reacquired fix restarts p_v.
        """
        if not (_finite(gyro) and math.hypot(*gyro) * self.observer.h <= GYRO_RANGE):
            return False
        if np.max(np.abs(np.asarray(gyro) - self.observer.x[12:15])) <= GYRO_GATE:
            self.gyro_jumps = 0
            return True
        if self.gyro_jumps < GYRO_REACQUIRE:
            self.gyro_jumps += 1
            return False
        self.gyro_jumps = 0                                 # reacquired: the rate estimate
        self.observer.x[12:15] = gyro                       # restarts at the reading
        return True

    def _accept_fixes(self, position, rotation):
        """Which references' fixes are used, and which references are good.

        A fix is used when it is finite, new (not held, not frozen), within the
        NIS gate, and its reference not excluded; a reference whose fix is held
        is good if its last new fix was used. Returns (used, good), (K,) bool
        each. The first fix of all sets the local origin (p_v restarts at
        zero there); later references of that sample are gated against it.
        """
        h = self.observer.h
        fixes = np.asarray(position, dtype=float).reshape(-1, 2)
        used = np.zeros(self.references.count, dtype=bool)
        good = np.zeros(self.references.count, dtype=bool)
        for k, gate in enumerate(self.references.gates):
            fix = fixes[k].copy()
            if not gate.receive(fix, _good(fix, "position"), h):
                good[k] = gate.held and gate.used
                continue
            if not self.started:
                self.origin, self.started = fix, True
                self.observer.x[0:3] = 0.0
                used[k] = good[k] = gate.used = True
                continue
            used[k] = good[k] = gate.judge(
                bool(self.position_nis(fix, rotation) <= self.position_gate), h)
        return used, good

    def position_nis(self, fix, rotation):
        """nu^T S^-1 nu of a fix [m] against the observer's predicted position (NED, planar)."""
        observer = self.observer
        innovation = fix - self.origin - (rotation @ observer.x[0:3])[:2]
        planar = rotation[:2] @ observer.p[0:3, 0:3] @ rotation[:2].T
        covariance = planar + observer.noise.position ** 2 * np.eye(2)
        determinant = covariance[0, 0] * covariance[1, 1] - covariance[0, 1] ** 2
        return (covariance[1, 1] * innovation[0] ** 2 + covariance[0, 0] * innovation[1] ** 2
                - 2.0 * covariance[0, 1] * innovation[0] * innovation[1]) / determinant


def compass_readings(measurement, count):
    """The headings [rad] of a measurement's first ``count`` compasses, (count,) (a single
    number is one compass's)."""
    headings = np.atleast_1d(np.asarray(measurement.heading, dtype=float))
    if headings.size < count:
        raise ValueError(f"{headings.size} compass headings; this DP computer reads {count}")
    return headings[:count]


class References:
    """The gates (``aff.design.sensing.measurement_gate``) of the position references."""

    def __init__(self, count):
        if not 1 <= count <= MAX_REFERENCES:
            raise ValueError(f"{count} position references; the DP computer reads 1 to "
                             f"{MAX_REFERENCES}")
        self.gates = [MeasurementGate(2) for _ in range(count)]

    @property
    def count(self):
        """K, the references read."""
        return len(self.gates)


class PositionFrontEnd:
    """The nPID's measurement: eta from the position references and compasses, held when lost.

    The fix is the median, per axis, of the references whose fix is finite
    and not frozen (``STALE_TIME``): with three references one
    faulty fix cannot move it beyond the other two; with two it is their
    mean. A reference more than ``POSITION_GATE`` from the median (per axis)
    has its status bit set, though the median stands. A fix that jumps more
    than ``POSITION_GATE`` (per axis) from the last one used is treated as
    lost, unless ``REACQUIRE_FIXES`` fixes in a row have jumped: the next one
    is then used (a reacquired reference). The heading is the median of the
    compasses whose reading is finite and not frozen (with two, their mean: a
    failing one moves it by half its error), and a compass more than
    ``HEADING_GATE`` from it has its status bit set.

    Parameters
    ----------
    references : int
        K, the position references it reads (1 to ``MAX_REFERENCES``).
    sample_time : float
        h [s].
    compasses : int
        The compasses it reads (1 to ``MAX_COMPASSES``).
    """

    def __init__(self, references=1, sample_time=0.02, compasses=1):
        if not 1 <= compasses <= MAX_COMPASSES:
            raise ValueError(f"{compasses} compasses; the DP computer reads 1 to "
                             f"{MAX_COMPASSES}")
        self.eta = np.zeros(3)
        self.started, self.jumps = False, 0
        self.references, self.h = References(references), sample_time
        self.compasses = [MeasurementGate(1) for _ in range(compasses)]

    def estimate(self, measurement):
        """Return (MotionEstimate with eta only, status bits) of a measurement's position
        fixes and heading (``aff.models.sensors.dp_sensors.DpMeasurement``)."""
        status = 0
        fixes = np.asarray(measurement.position, dtype=float).reshape(-1, 2)
        usable = np.array([_good(fixes[k], "position") and gate.fresh(fixes[k], self.h)
                           for k, gate in enumerate(self.references.gates)])
        status |= _bits(reference_bit, ~usable)
        fix = median_of_rows(fixes[:usable.size][usable]) if usable.any() else None
        if fix is not None:                       # a reference far from the others is named
            status |= sum(reference_bit(k) for k in np.flatnonzero(usable) if np.max(
                np.abs(fixes[k] - fix)) > POSITION_GATE)
        if fix is not None and self._accept_fix(fix):
            self.eta[:2] = fix
        else:
            status |= STATUS["position"]
        status |= self._vote_heading(measurement)
        return MotionEstimate(self.eta.copy(), np.full(3, np.nan), np.full(3, np.nan)), status

    def _vote_heading(self, measurement):
        """Take the median of the usable compasses as the heading; its status bits."""
        headings = compass_readings(measurement, len(self.compasses))
        usable = np.array([_good(heading, "heading") and gate.fresh([heading], self.h)
                           for heading, gate in zip(headings, self.compasses)])
        status = _bits(compass_bit, ~usable)
        if not usable.any():
            return status | STATUS["heading"]
        self.eta[2] = float(median_of_rows(headings[usable]))
        return status + sum(compass_bit(int(k)) for k in np.flatnonzero(usable)
                            if abs(headings[k] - self.eta[2]) > HEADING_GATE)

    def _accept_fix(self, fix):
        """Whether a position fix is used (the first one always is)."""
        if self.started and np.max(np.abs(fix - self.eta[:2])) <= POSITION_GATE:
            self.jumps = 0
            return True
        if self.started and self.jumps < REACQUIRE_FIXES:
            self.jumps += 1
            return False
        self.started, self.jumps = True, 0
        return True


class DpComputer:
    """Front end, controller and allocation of one design, stepped once per sample.

    Parameters
    ----------
    design : aff.design.design_file.Design
    sample_time : float
        h [s].
    front_end : ObserverFrontEnd or PositionFrontEnd, optional
        Without one, each measurement is already a ``MotionEstimate`` (the
        idealised source of ``aff.design.sensing.motion_source``).
    """

    def __init__(self, design, sample_time, front_end=None):
        self.design, self.front_end = design, front_end
        self.controller = make_controller(design, sample_time)
        self.thrusters = design.vessel.thrusters
        self.allocation = PseudoInverseAllocation(self.thrusters) if self.thrusters else None
        self.angle = np.array([t.angle for t in self.thrusters], dtype=float)
        self.reference = np.zeros((3, 3))
        self.tau = np.zeros(3)

    @property
    def delta(self):
        """The controller's disturbance estimate [N, N, N m]."""
        return self.controller.delta

    def step(self, measurement, reference, thrust_feedback, engaged=True):
        """One sample: estimate, command tau, allocate it.

        Parameters
        ----------
        measurement : aff.models.sensors.dp_sensors.DpMeasurement or MotionEstimate
        reference : (eta_d, eta_d', eta_d'') at this sample
        thrust_feedback : (3,) array_like
            tau_o, the generalized force the thrusters produce now [N, N, N m].
        engaged : bool
            Whether DP is engaged. If not, only the front end runs (the
            observer settles before DP starts) and the command is zero.

        Returns
        -------
        ThrusterCommand
        """
        estimate, status = (self.front_end.estimate(measurement) if self.front_end
                            else (measurement, 0))
        if not engaged:
            self.tau = np.zeros(3)
            self.controller.disengage()    # the nPID starts afresh; AFF keeps Delta
            return self._allocate(status)
        reference = np.asarray(reference, dtype=float)
        if _good(reference, "reference"):
            self.reference = reference.copy()
        else:
            status |= STATUS["reference"]
        feedback = np.asarray(thrust_feedback, dtype=float)
        if not _good(feedback, "thrust_feedback"):
            feedback, status = self.tau, status | STATUS["thrust_feedback"]
        tau = self.controller.step(0.0, estimate, tuple(self.reference), feedback)
        if _finite(tau):
            largest = np.max(np.abs(tau))
            self.tau = np.asarray(tau, dtype=float) * (TAU_LIMIT / largest if largest > TAU_LIMIT
                                                       else 1.0)
        else:
            status |= STATUS["output"]
        return self._allocate(status)

    def _allocate(self, status):
        if not self.thrusters:
            return ThrusterCommand(self.tau.copy(), np.zeros(0), np.zeros(0), status)
        if not self.tau.any():          # nothing to allocate (DP not engaged): what the
            return ThrusterCommand(     # allocation gives for tau = 0, idle and angles kept
                self.tau.copy(), np.zeros(len(self.thrusters)), self.angle.copy(), status)
        thrust, self.angle = self.allocation(self.tau, self.angle)
        return ThrusterCommand(self.tau.copy(), thrust, self.angle.copy(), status)
