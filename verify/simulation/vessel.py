"""Closed-loop simulation of a DP design on the 3-DOF vessel with thrusters.

Per control sample h (50 Hz, as in Section V): the sensors measure the
plant, the DP computer (``aff.design.dp.computer``: observer, controller and
allocation) commands thrust and azimuth angles, and over the sample interval
the thrusters (first-order lag, saturation, slew limits) and the vessel (RK4,
``substeps`` steps) advance together, a load d(t) evaluated at every RK4
stage (or, in the ice tank, returned by the contact engine step by step).
A vessel given by matrices alone has no thrusters; it gets tau as
commanded (the paper's assumption). With the observer, the DP computer runs
``OBSERVER_WARMUP`` seconds on the vessel at rest in its first pose before DP
is engaged, as it would before a DP operation starts, so that the collective
bias b_l + g has settled.
"""

import copy
import math
from collections import OrderedDict
from dataclasses import dataclass, field, replace

import numpy as np

from aff.design.dp.computer import (STATUS, DpComputer, ObserverFrontEnd, PositionFrontEnd,
                                    accelerometer_bit, compass_bit, gyro_bit, reference_bit)
from aff.design.sensing.motion_source import NoisyDelayedTruth
from aff.models.buffered_function import BufferedFunction
from aff.models.errors import ConfigError, SimulationError
from aff.models.sensors.compasses import Compass
from aff.models.sensors.dp_sensors import DpMeasurement, DpSensors
from aff.models.sensors.faults import FaultInjector
from aff.models.sensors.gyros import Gyro
from aff.models.sensors.held_readings import samples_per_reading
from aff.models.sensors.position_references import PositionReference, PositionReferenceSet
from aff.models.sensors.redundancy import RedundantSensors
from aff.models.sensors.sampling import SAMPLE_TIME
from aff.models.vessel.dynamics import vessel_dynamics, vessel_interval
from aff.models.vessel.loads import IceLoad
from aff.models.vessel.mismatch import PlantScale, plant_vessel
from aff.models.vessel.references import SetpointReference
from aff.models.vessel.thrusters import ThrusterBank, ThrusterDynamics


@dataclass(frozen=True)
class Scenario:
    """What a closed-loop run faces. Defaults: model-scale DP in ice-like loads."""

    duration: float = 200.0                      # [s]
    sample_time: float = SAMPLE_TIME             # controller h [s] (50 Hz)
    substeps: int = 5                            # RK4 steps per sample
    load: object = None                          # d(t); None: IceLoad(seed) over the duration
    seed: int = 0                                # seeds the load and the measurement noise
    setpoints: tuple = ((0.0, (0.0, 0.0, 0.0)),)  # (t [s], (x [m], y [m], psi [rad]))
    reference_bandwidth: float = 0.2             # [rad/s]
    drift_velocity: tuple = (0.0, 0.0)           # positioning frame [m/s]
    motion_source: str = "observer"              # AFF designs: "observer" | "truth"
    eta_noise: tuple = (0.002, 0.002, math.radians(0.1))     # Qualisys-grade position reference
    accelerometer_noise: float = 0.01            # [m/s^2] per axis ("observer")
    accelerometer_bias: float = 0.02             # [m/s^2] std of each sensor's bias ("observer")
    gyro_noise: float = math.radians(0.05)       # [rad/s] ("observer")
    nu_noise: tuple = (0.002, 0.002, math.radians(0.05))     # "truth" only
    nu_dot_noise: tuple = (0.01, 0.01, math.radians(0.2))    # "truth" only
    faults: tuple = ()                           # aff.models.sensors.faults.SensorFault
    position_references: tuple = ()              # PositionReference; none: one, eta_noise's
    compasses: tuple = ()                        # Compass; none: one, eta_noise's heading noise
    gyros: tuple = ()                            # Gyro; none: one, gyro_noise's ("observer")
    thrusters: ThrusterDynamics = field(
        default_factory=lambda: ThrusterDynamics(time_constant=0.3, slew_rate=math.radians(60)))
    plant: PlantScale = PlantScale()             # the simulated vessel against the model


def plant_description(scenario):
    """The simulated plant of a scenario against the design's model (JSON-ready): the
    factors on its mass and damping per DOF, and its thrusters' time constant [s]."""
    return {"mass_scale": list(scenario.plant.mass),
            "damping_scale": list(scenario.plant.damping),
            "thrust_time_constant": scenario.thrusters.time_constant}


def position_references(scenario):
    """The scenario's position references: its own, or one ``position:1`` with the position
    noise of ``eta_noise``."""
    return scenario.position_references or (
        PositionReference("position:1", tuple(scenario.eta_noise[:2])),)


def reference_names(scenario):
    """The names of the scenario's position references, in the order of the stacked fixes."""
    return [reference.name for reference in position_references(scenario)]


def compasses(scenario):
    """The scenario's compasses: its own, or one ``compass:1`` with the heading noise of
    ``eta_noise``."""
    return scenario.compasses or (Compass("compass:1", float(scenario.eta_noise[2])),)


def compass_names(scenario):
    """The names of the scenario's compasses, in the order of the headings."""
    return [compass.name for compass in compasses(scenario)]


def gyros(scenario):
    """The scenario's rate gyros: its own, or one ``gyro:1`` with ``gyro_noise``."""
    return scenario.gyros or (Gyro("gyro:1", float(scenario.gyro_noise)),)


def gyro_names(scenario):
    """The names of the scenario's rate gyros, in the order of their readings."""
    return [gyro.name for gyro in gyros(scenario)]


class EtaSensors:
    """What the nPID reads: the position references and the compasses, from the noisy truth.

    The first reference's fix and the first compass's heading are those of
    ``aff.design.sensing.motion_source.NoisyDelayedTruth``; the other
    references and compasses add their own
    (``aff.models.sensors.position_references``, ``aff.models.sensors.compasses``).
    """

    def __init__(self, scenario):
        references, headings = position_references(scenario), compasses(scenario)
        eta_noise = (*references[0].noise, headings[0].noise)
        self.truth = NoisyDelayedTruth(eta_noise, scenario.nu_noise, scenario.nu_dot_noise,
                                       seed=scenario.seed + 1)
        self.references = PositionReferenceSet(references, scenario.sample_time,
                                               scenario.seed + 3)
        self.compasses = RedundantSensors(headings, scenario.seed + 4, every=[
            samples_per_reading(compass.period, scenario.sample_time) for compass in headings])

    def measure(self, eta, nu, nu_dot):
        """A DpMeasurement of the fixes and the headings (no accelerometers, no gyro)."""
        eta_measured = self.truth.measure(eta, nu, nu_dot).eta
        return DpMeasurement(np.zeros(0), self.references.measure(eta[:2], eta_measured[:2]),
                             self.compasses.measure(eta[2], eta_measured[2]), np.full(3, np.nan))


@dataclass(frozen=True)
class VesselRun:
    """A closed-loop run on the control sample grid."""

    t: np.ndarray           # (n + 1,) [s]
    eta: np.ndarray         # (n + 1, 3) true position and heading
    nu: np.ndarray          # (n + 1, 3)
    eta_d: np.ndarray       # (n + 1, 3) reference
    tau_command: np.ndarray  # (n, 3) commanded
    tau_applied: np.ndarray  # (n + 1, 3) produced by the thrusters at t_k
    d: np.ndarray           # (n + 1, 3) load at t_k
    delta: np.ndarray       # (n, 3) the controller's disturbance estimate after sample k
    design: object
    status: np.ndarray      # (n,) the DP computer's status bits at sample k


class ThrusterActuators:
    """The thruster dynamics, driven by the DP computer's thrust and angle commands."""

    def __init__(self, thrusters, dynamics):
        self.thrusters = thrusters
        self.bank = ThrusterBank(thrusters, dynamics)
        self._thrust, self._angle = self.bank.thrust.copy(), self.bank.angle.copy()

    def command(self, command):
        self._thrust, self._angle = command.thrust, command.angle

    def stage_forces(self, dt, stages):
        """(3, stages + 1) tau at t, t + dt, ..., t + stages dt; the thrusters move on."""
        return self.bank.stage_forces(self._thrust, self._angle, dt, stages)

    def force(self):
        return self.bank.force()


class IdealActuators:
    """The paper's assumption for a vessel without thrusters: tau is applied at once."""

    def __init__(self):
        self._tau = np.zeros(3)

    def command(self, command):
        self._tau = np.asarray(command.tau, dtype=float).copy()

    def stage_forces(self, dt, stages):
        """Nothing lags: tau as commanded at every instant."""
        return np.repeat(self._tau[:, None], stages + 1, axis=1)

    def force(self):
        return self._tau


class PrescribedLoadPlant:
    """The vessel under a load given as a function of time, d(t).

    The load is evaluated at every RK4 stage of every sample, all at once.

    Parameters
    ----------
    vessel : aff.models.vessel.dynamics.Vessel
    load : callable
        times (any shape) -> loads (..., 3) [N, N, N m], body frame.
    times : (n + 1,) ndarray
        The sample instants [s].
    substeps : int
    """

    def __init__(self, vessel, load, times, substeps):
        h, m = times[1] - times[0], substeps
        self.load, self.times, self.h = load, times, h
        self.stage_loads = load(times[:-1, None] + h * np.arange(2 * m + 1) / (2 * m))
        self.interval = BufferedFunction(vessel_interval(vessel, m))

    def load_now(self, k):
        """d(t_k) [N, N, N m]."""
        return self.stage_loads[k, 0]

    def advance(self, k, eta, nu, tau_stages):
        """(eta, nu) at t_{k+1} from t_k, with tau at the RK4 stages."""
        return self.interval(eta, nu, tau_stages, self.stage_loads[k].T, self.h)

    def loads(self):
        """(n + 1, 3) d at the sample instants."""
        return self.load(self.times)


OBSERVER_WARMUP = 30.0
"""How long [s] the observer runs at rest before DP is engaged."""


def dp_computer(design, scenario):
    """The sensors and the Python DP computer a design meets in a scenario.

    AFF designs measure through the observer on their [sensors] suite, or
    through the idealised source (``motion_source = "truth"``); the nPID
    baseline, which uses eta alone, always gets the noisy truth.

    Returns
    -------
    sensors : aff.models.sensors.dp_sensors.DpSensors
        or aff.design.sensing.motion_source.NoisyDelayedTruth
    computer : aff.design.dp.computer.DpComputer

    Raises
    ------
    ConfigError
        If the observer is asked for and the design names no [sensors] suite.
    """
    h = scenario.sample_time
    feedforward = design.law_family.feedforward
    if feedforward and scenario.motion_source == "observer":
        if design.suite is None:
            raise ConfigError(f"{design.name}: the observer needs the design's accelerometer "
                              "suite ([sensors] suite = ...), or use motion_source = \"truth\"")
        references, headings = position_references(scenario), compasses(scenario)
        sensors = DpSensors(design.suite.levers, scenario.accelerometer_noise,
                            scenario.accelerometer_bias, scenario.eta_noise,
                            scenario.gyro_noise, seed=scenario.seed + 1, references=references,
                            sample_time=h, compasses=headings, gyros=gyros(scenario))
        return sensors, DpComputer(design, h, ObserverFrontEnd(
            design.suite.levers, h, design.observer_noise, references=len(references),
            compasses=len(headings), gyros=len(gyros(scenario))))
    if not feedforward:
        return EtaSensors(scenario), DpComputer(design, h, PositionFrontEnd(
            len(position_references(scenario)), h, len(compasses(scenario))))
    if max(len(position_references(scenario)), len(compasses(scenario)),
           len(gyros(scenario))) > 1:
        raise ConfigError(f"{design.name}: motion_source = \"truth\" measures one position, "
                          "one heading and one rate; several position references, compasses or "
                          "gyros need the observer")
    sensors = NoisyDelayedTruth(scenario.eta_noise, scenario.nu_noise, scenario.nu_dot_noise,
                                seed=scenario.seed + 1)
    return sensors, DpComputer(design, h, None)


def warm_up(computer, sensors, pose, sample_time):
    """Run a DP computer, not engaged, for ``OBSERVER_WARMUP`` on a vessel at rest in ``pose``
    [m, m, rad], if its sensors feed the observer (``DpSensors``); else do nothing."""
    if not isinstance(sensors, DpSensors):
        return
    at_rest = np.zeros(3)
    for _ in range(int(round(OBSERVER_WARMUP / sample_time))):
        computer.step(sensors.measure(pose, at_rest, at_rest), np.zeros((3, 3)), at_rest,
                      engaged=False)


WARMED_UP = OrderedDict()
"""The last ``WARMED_UP_KEPT`` warmed-up (sensors, observer front end) pairs, by what they
depend on: the suite's levers, the observer's noise model, the scenario's sensor fields and
the first pose."""

WARMED_UP_KEPT = 4
"""How many warm-ups :data:`WARMED_UP` keeps (the most recently used)."""


def warmed_up(design, scenario, pose):
    """:func:`dp_computer` after :func:`warm_up` in ``pose``, with fresh copies.

    Only the observer's front end and the sensors take part in the warm-up
    (the computer is not engaged: its controller and allocation are as
    built), and they depend on the suite, the observer's noise model, the
    scenario's sensor fields and the first pose; not on the law, the filter
    or the vessel, nor on the scenario's faults (applied from t = 0), load,
    duration, later setpoints, reference filter or plant. Runs that differ
    only in those (the rows of a single-failure table, a start and a tuned
    design) share one warm-up: it runs once, and each run gets deep copies
    of the sensors (their noise generator included) and the front end as it
    left them, in a computer built for its own design.
    """
    sensors, computer = dp_computer(design, scenario)
    if not isinstance(sensors, DpSensors):
        return sensors, computer                   # no observer: nothing to warm up
    sensing = replace(scenario, faults=(), load=None, duration=0.0, setpoints=(),
                      reference_bandwidth=0.0, drift_velocity=(), substeps=0, thrusters=None)
    key = (repr(np.asarray(design.suite.levers, dtype=float).tolist()),
           repr(design.observer_noise), repr(sensing), tuple(np.asarray(pose, dtype=float)))
    if key not in WARMED_UP:
        warm_up(computer, sensors, pose, scenario.sample_time)
        WARMED_UP[key] = (sensors, computer.front_end)
        while len(WARMED_UP) > WARMED_UP_KEPT:
            WARMED_UP.popitem(last=False)
    WARMED_UP.move_to_end(key)
    sensors, front_end = copy.deepcopy(WARMED_UP[key])
    return sensors, DpComputer(design, scenario.sample_time, front_end)


def fault_injector(design, scenario, sensors):
    """The injector of the scenario's faults, checked against what the design measures.

    Raises
    ------
    ConfigError
        If a fault names an accelerometer the design's suite does not have,
        or a signal (accelerometer, gyro) that this run does not measure.
    """
    measured = isinstance(sensors, DpSensors)
    names = [sensor.name for sensor in design.suite.sensors] if measured else []
    references, headings, rates = (reference_names(scenario), compass_names(scenario),
                                   gyro_names(scenario))
    for index, fault in enumerate(scenario.faults, start=1):
        if fault.signal == "position" and fault.sensor not in references:
            raise ConfigError(f"fault {index}: sensor {fault.sensor!r}: the scenario's position "
                              f"references are {', '.join(references)}")
        if fault.signal == "compass" and fault.sensor not in ["compass", *headings]:
            raise ConfigError(f"fault {index}: sensor {fault.sensor!r}: the scenario's compasses "
                              f"are {', '.join(headings)}")
        if fault.signal == "gyro" and measured and fault.sensor not in ["gyro", *rates]:
            raise ConfigError(f"fault {index}: sensor {fault.sensor!r}: the scenario's gyros "
                              f"are {', '.join(rates)}")
        if fault.signal in ("accelerometer", "gyro") and not measured:
            raise ConfigError(f"fault {index}: sensor {fault.sensor!r}: {design.name} does not "
                              "read it here (the nPID, or motion_source = \"truth\", uses eta "
                              "alone)")
        if fault.signal == "accelerometer" and fault.sensor.split(":", 1)[1] not in names:
            raise ConfigError(f"fault {index}: sensor {fault.sensor!r}: the suite of "
                              f"{design.name} has {', '.join(names)}")
    return FaultInjector(scenario.faults, names, scenario.sample_time, seed=scenario.seed + 2,
                         references=references, compasses=headings, gyros=rates)


def simulate_design(design, scenario=Scenario(), progress=None, computer=None, plant=None,
                    actuators=None):
    """Run a design's controller in closed loop over a scenario.

    Parameters
    ----------
    design : aff.design.design_file.Design
    scenario : Scenario
    progress : callable, optional
        Called with the fraction done, about every 5 % of the run.
    computer : object, optional
        A DP computer with the ``step`` and ``delta`` of
        ``aff.design.dp.computer.DpComputer`` (the generated C step of
        ``aff.verify.simulation.software_in_loop``, say); default: the design's Python DP computer.
    plant : object, optional
        The vessel and what loads it, with the ``load_now``, ``advance`` and
        ``loads`` of ``PrescribedLoadPlant`` (the ice tank of
        ``aff.models.ice.tank.IceTankPlant``, say), built for the vessel of
        ``scenario.plant``; default: the design's vessel scaled by
        ``scenario.plant`` (``aff.models.vessel.mismatch``) under ``scenario.load``.
    actuators : object, optional
        The thrusters the DP computer commands, with the ``force``, ``command``
        and ``stage_forces`` of ``ThrusterActuators``; default: the vessel's
        thrusters with ``scenario.thrusters`` (ideal thrust for a vessel
        without any). A plant FMU, which holds its thrusters, is both ``plant``
        and ``actuators`` (``aff.verify.simulation.fmu_in_loop.FmuPlant``).

    Returns
    -------
    VesselRun
    """
    vessel, h, m = design.vessel, scenario.sample_time, scenario.substeps
    samples = int(round(scenario.duration / h))
    t = h * np.arange(samples + 1)
    reference = SetpointReference(scenario.setpoints, scenario.reference_bandwidth,
                                  drift_velocity=scenario.drift_velocity)
    eta_d, eta_d_dot, eta_d_ddot = reference.sample(t)

    def reference_at(k):
        return np.array([eta_d[k], eta_d_dot[k], eta_d_ddot[k]])

    simulated = plant_vessel(vessel, scenario.plant)     # the DP computer keeps the model
    if plant is None:
        load = scenario.load or IceLoad(scenario.duration, vessel.length, seed=scenario.seed)
        plant = PrescribedLoadPlant(simulated, load, t, m)
    dynamics = BufferedFunction(vessel_dynamics(simulated))
    if computer is None:
        sensors, computer = warmed_up(design, scenario, eta_d[0])
    else:
        sensors, _ = dp_computer(design, scenario)
        warm_up(computer, sensors, eta_d[0], h)
    faults = fault_injector(design, scenario, sensors)
    if actuators is None:
        actuators = (ThrusterActuators(vessel.thrusters, scenario.thrusters) if vessel.thrusters
                     else IdealActuators())

    eta = np.zeros((samples + 1, 3))
    nu = np.zeros((samples + 1, 3))
    eta[0] = eta_d[0]
    applied = np.zeros((samples + 1, 3))
    command = np.zeros((samples, 3))
    delta = np.zeros((samples, 3))
    status = np.zeros(samples, dtype=int)
    report_every = max(1, samples // 20)
    for k in range(samples):
        applied[k] = actuators.force()
        nu_dot = dynamics(eta[k], nu[k], applied[k], plant.load_now(k))[1]
        measurement = faults.apply(sensors.measure(eta[k], nu[k], nu_dot), t[k])
        order = computer.step(measurement, reference_at(k), applied[k])
        command[k], delta[k], status[k] = order.tau, computer.delta, order.status
        actuators.command(order)
        tau_stages = actuators.stage_forces(h / (2 * m), 2 * m)   # from just after t_k
        eta[k + 1], nu[k + 1] = plant.advance(k, eta[k], nu[k], tau_stages)
        if progress and k % report_every == 0:
            progress(k / samples)
    applied[samples] = actuators.force()
    if not (np.isfinite(eta).all() and np.isfinite(nu).all()):
        raise SimulationError(f"{design.name}: the closed loop diverged (non-finite state)")
    return VesselRun(t, eta, nu, eta_d, command, applied, plant.loads(), delta, design, status)


FAULT_AFTERMATH = 10.0
"""How long [s] after a fault ends its signal's flags are still its doing (a reacquired fix)."""


def _fault_bits(run, fault, references, headings, rates):
    """(the status bits of the fault's kind of signal, the bits that name one sensor of that
    kind, the bit of the fault's very sensor)."""
    if fault.signal == "accelerometer":
        names = [sensor.name for sensor in run.design.suite.sensors]
        sensors = sum(accelerometer_bit(i) for i in range(len(names)))
        return (STATUS["accelerometers"] | sensors, sensors,
                accelerometer_bit(names.index(fault.sensor.split(":", 1)[1])))
    if fault.signal == "position":
        sensors = sum(reference_bit(k) for k in range(len(references)))
        return (STATUS["position"] | sensors, sensors,
                reference_bit(references.index(fault.sensor)))
    if fault.signal == "compass":
        sensors = sum(compass_bit(k) for k in range(len(headings)))
        own = 0 if fault.sensor == "compass" else headings.index(fault.sensor)
        return STATUS["heading"] | sensors, sensors, compass_bit(own)
    if len(rates) == 1:        # the vote keeps its only gyro: the group's bit names it
        return STATUS["gyro"] | gyro_bit(0), STATUS["gyro"], STATUS["gyro"]
    sensors = sum(gyro_bit(k) for k in range(len(rates)))
    own = 0 if fault.sensor == "gyro" else rates.index(fault.sensor)
    return STATUS["gyro"] | sensors, sensors, gyro_bit(own)


def fault_report(run, faults, references=("position:1",), compasses=("compass:1",),
                 gyros=("gyro:1",)):
    """What the DP computer made of each injected fault, and its flags with none active.

    Parameters
    ----------
    run : VesselRun
    faults : sequence of aff.models.sensors.faults.SensorFault
    references, compasses, gyros : sequence of str
        The names of the run's position references, compasses and gyros
        (:func:`reference_names`, :func:`compass_names`, :func:`gyro_names`).

    Returns
    -------
    dict
        ``faults``: per fault ``sensor``, ``kind``, ``start`` [s],
        ``detected_at`` (the first sample [s] from its start to
        ``FAULT_AFTERMATH`` after its end at which a status bit of its kind
        of signal was set; None if never), ``isolated`` (at that sample the
        status names that very sensor and no other of its kind: an
        accelerometer's, a position reference's, a compass's or a gyro's own bit alone), and
        ``excluded_for`` [s] (samples its own bit was set while it was
        active); ``false_alarms``: the times some bit was raised (a rise of
        a non-zero status) outside every fault's window.
    """
    t = run.t[:-1]
    h = run.t[1] - run.t[0]
    explained = np.zeros(t.size, dtype=bool)
    entries = []
    for fault in faults:
        family, sensors, own = _fault_bits(run, fault, list(references), list(compasses),
                                           list(gyros))
        flagged = (run.status & family) != 0
        end = fault.start + (h if fault.kind == "spike" else fault.duration)
        active = (t >= fault.start) & (t < end)
        window = (t >= fault.start) & (t < end + FAULT_AFTERMATH)
        explained |= window
        hits = np.flatnonzero(flagged & window)
        entries.append({"sensor": fault.sensor, "kind": fault.kind, "start": fault.start,
                        "detected_at": float(t[hits[0]]) if hits.size else None,
                        "isolated": bool(hits.size) and int(run.status[hits[0]] & sensors) == own,
                        "excluded_for": float(h * np.count_nonzero(
                            ((run.status & own) != 0) & active))})
    raised = run.status != 0
    rises = raised & ~np.concatenate([[False], raised[:-1]])
    return {"faults": entries, "false_alarms": int(np.count_nonzero(rises & ~explained))}


def tracking_errors(run):
    """(distance [m], heading [deg]) of a run at every sample: the NED distance to the
    reference, and the heading error wrapped to (-180, 180]."""
    error = run.eta - run.eta_d
    return np.hypot(error[:, 0], error[:, 1]), np.degrees(np.angle(np.exp(1j * error[:, 2])))


def run_metrics(run):
    """Figures of merit of a run (JSON-ready).

    Position errors are NED distances to the reference [m]; heading error in
    deg; thrust usage from the applied generalized force; the disturbance
    estimation error compares the controller's Delta with the true d.
    """
    error = run.eta - run.eta_d
    distance, heading = tracking_errors(run)
    tau = run.tau_applied
    duration = run.t[-1] - run.t[0]
    estimation = run.delta - run.d[:-1]
    return {
        "rms_position_error": float(np.sqrt(np.mean(distance ** 2))),
        "max_position_error": float(np.max(distance)),
        "rms_x_error": float(np.sqrt(np.mean(error[:, 0] ** 2))),
        "rms_y_error": float(np.sqrt(np.mean(error[:, 1] ** 2))),
        "max_abs_x_error": float(np.max(np.abs(error[:, 0]))),
        "max_abs_y_error": float(np.max(np.abs(error[:, 1]))),
        "rms_heading_error": float(np.sqrt(np.mean(heading ** 2))),
        "max_heading_error": float(np.max(np.abs(heading))),
        "mean_abs_thrust": [float(v) for v in np.mean(np.abs(tau), axis=0)],
        "thrust_variation_per_s": [float(v) for v in
                                   np.sum(np.abs(np.diff(tau, axis=0)), axis=0) / duration],
        "rms_disturbance_estimation_error": [float(v) for v in
                                             np.sqrt(np.mean(estimation ** 2, axis=0))],
    }
