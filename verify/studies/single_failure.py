"""The single-failure table of a DP design: every sensor it reads, every kind of fault.

DP class 2 and 3 (IMO MSC/Circ.645 and MSC.1/Circ.1580) require that no
single failure of a sensor loses position. This study runs the design once
without a fault and once per (sensor, fault kind): the default scenario of
``aff.verify.simulation.vessel`` over ``TABLE_DURATION`` s, the fault from
``FAULT_START`` s on to the end of the run (a position jump: for
``JUMP_DURATION`` s), each run's largest position and heading errors from
``FAULT_START`` on held against the design's footprint.

Fault sizes follow the scenario's noise model, sigma being the standard
deviation per sample of the signal's noise (accelerometer:
``accelerometer_noise``; gyro: ``gyro_noise``; compass and position: the
heading and position entries of ``eta_noise``), on every axis of the signal:

- ``bias``: a step of ``SIZES["bias"]`` sigma;
- ``drift``: ``SIZES["drift"]`` sigma per second;
- ``noise``: white noise of ``SIZES["noise"]`` sigma added;
- ``spike``: ``SIZES["spike"]`` sigma in one sample (a wild point);
- ``dropout`` and ``stuck``: the signal lost, or frozen at its last value;
- ``jump`` (position references only): ``JUMP`` m in x, held ``JUMP_DURATION`` s.

The sensors are those the design's DP computer reads: an AFF design each
accelerometer of its suite, each gyro, each compass and each position
reference; the nPID each compass and each position reference. The table's
scenario has ``TABLE_REFERENCES`` references, ``TABLE_COMPASSES`` compasses
and ``TABLE_GYROS`` gyros unless told otherwise.

The footprint is the design file's ``[footprint]`` table (``position`` [m],
``heading`` [deg]); without one, twice the fault-free run's largest errors
plus ``FOOTPRINT_MARGIN`` (2 cm and 0.5 deg at model scale). A run passes
when its largest position and heading errors are within the footprint and
every thrust command was finite.
"""

from dataclasses import replace

import numpy as np

from aff.models.errors import SimulationError
from aff.models.sensors.compasses import Compass
from aff.models.sensors.dp_sensors import DpSensors
from aff.models.sensors.faults import MAGNITUDE_FREE, SIGNAL_SIZES, SensorFault
from aff.models.sensors.gyros import Gyro
from aff.models.sensors.position_references import PositionReference
from aff.verify.simulation.export_cache import c_step_computer
from aff.verify.simulation.vessel import (Scenario, compass_names, dp_computer, fault_report,
                                          gyro_names, reference_names, simulate_design,
                                          tracking_errors)
from aff.verify.task_engine import run_tasks

TABLE_DURATION = 60.0
"""Length of each run of the table [s]."""

FAULT_START = 20.0
"""When each fault begins [s into the run]."""

KINDS = ("dropout", "stuck", "bias", "drift", "noise", "spike")
"""The fault kinds every sensor gets, in the table's order (position references also ``jump``)."""

SIZES = {"bias": 10.0, "drift": 1.0, "noise": 10.0, "spike": 100.0}
"""Fault sizes in units of the signal's noise sigma (a drift: sigma per second)."""

JUMP = 50.0
"""The position reference's jump [m], in x."""

JUMP_DURATION = 30.0
"""How long the jump is held [s]."""

FOOTPRINT_MARGIN = {"position": 0.02, "heading": 0.5}
"""What the default footprint adds to twice the fault-free errors [m, deg]."""


def noise_sigma(scenario, signal):
    """The standard deviation of a signal's noise per sample in ``scenario`` (SI units)."""
    return {"accelerometer": scenario.accelerometer_noise, "gyro": scenario.gyro_noise,
            "compass": scenario.eta_noise[2], "position": scenario.eta_noise[0]}[signal]


TABLE_REFERENCES = 3
"""Position references of the table's scenario: three, as DP class 3 (and most class 2) run."""


TABLE_COMPASSES = 3
"""Compasses of the table's scenario: three, as DP class 2/3 vessels carry."""

TABLE_GYROS = 3
"""Rate gyros of the table's scenario: three, so that one is outvoted on every axis."""


def table_scenario(duration=TABLE_DURATION, references=TABLE_REFERENCES,
                   compasses=TABLE_COMPASSES, gyros=TABLE_GYROS):
    """The default scenario over ``duration`` s with ``references`` position references
    (``position:1`` ...), ``compasses`` compasses (``compass:1`` ...) and ``gyros`` rate gyros
    (``gyro:1`` ...), each with the default noise."""
    defaults = Scenario()
    noise = defaults.eta_noise
    return Scenario(duration=duration, position_references=tuple(
        PositionReference(f"position:{k}", tuple(noise[:2])) for k in range(1, references + 1)),
        compasses=tuple(Compass(f"compass:{k}", noise[2]) for k in range(1, compasses + 1)),
        gyros=tuple(Gyro(f"gyro:{k}", defaults.gyro_noise) for k in range(1, gyros + 1)))


def read_sensors(design, scenario):
    """The signals the design's DP computer reads in ``scenario``, as fault ``sensor`` names."""
    sensors, _ = dp_computer(design, scenario)
    measured = (["accelerometer:" + sensor.name for sensor in design.suite.sensors]
                + gyro_names(scenario) if isinstance(sensors, DpSensors) else [])
    return measured + compass_names(scenario) + reference_names(scenario)


def single_failures(design, scenario):
    """The table's faults: every kind on every sensor the design reads, sized by the noise."""
    faults = []
    for sensor in read_sensors(design, scenario):
        signal = sensor.split(":")[0]
        sigma, size = noise_sigma(scenario, signal), SIGNAL_SIZES[signal]
        for kind in KINDS:
            magnitude = () if kind in MAGNITUDE_FREE else (SIZES[kind] * sigma,) * size
            faults.append(SensorFault(sensor, kind, FAULT_START, magnitude=magnitude))
        if signal == "position":
            faults.append(SensorFault(sensor, "jump", FAULT_START, JUMP_DURATION,
                                      (JUMP,) + (0.0,) * (size - 1)))
    return faults


def footprint(design, fault_free):
    """``position`` [m] and ``heading`` [deg]: the design's [footprint], or the default from
    the fault-free run's metrics (module docstring); ``source`` says which."""
    if design.footprint:
        return {**design.footprint, "source": "design"}
    return {"position": 2.0 * fault_free["max_position_error"] + FOOTPRINT_MARGIN["position"],
            "heading": 2.0 * fault_free["max_heading_error"] + FOOTPRINT_MARGIN["heading"],
            "source": "default"}


def _run(task):
    """Worker: one run of the table, with at most one fault.

    Returns its largest position [m] and heading [deg] errors from
    ``FAULT_START`` on (the start-up transient before it is no fault's doing),
    whether every thrust was finite, and what ``fault_report`` makes of it.
    """
    design, scenario, backend = task
    computer = c_step_computer(design, scenario.sample_time) if backend == "c" else None
    try:
        run = simulate_design(design, scenario, computer=computer)
    except SimulationError as error:
        return {"error": str(error)}
    distance, heading = (errors[run.t >= FAULT_START] for errors in tracking_errors(run))
    finite = bool(np.isfinite(run.tau_command).all() and np.isfinite(run.tau_applied).all())
    return {"max_position_error": float(np.max(distance)),
            "max_heading_error": float(np.max(np.abs(heading))), "finite_thrust": finite,
            **fault_report(run, scenario.faults, reference_names(scenario),
                          compass_names(scenario), gyro_names(scenario))}


def run_single_failure_table(design, scenario=None, backend="python", workers=None,
                             progress=lambda line: None, on_run=lambda done, total: None,
                             faults=None, scheduler=None):
    """Run the design fault-free and under each single failure; the table with PASS/FAIL.

    Parameters
    ----------
    design : aff.design.design_file.Design
    scenario : aff.verify.simulation.vessel.Scenario, optional
        What every run faces (its faults replaced by the table's); default:
        :func:`table_scenario`.
    backend : {"python", "c"}
        The Python DP computer, or its exported C step (built once per machine:
        ``aff.verify.simulation.export_cache``).
    workers : int, optional
        Worker processes; default: the cores available. 1 runs in this process.
    scheduler : str, optional
        A Dask scheduler's address: its workers run the runs (``aff.verify.task_engine``).
    progress : callable
        Receives a line per stage.
    on_run : callable
        ``on_run(done, total)`` after every finished run.
    faults : sequence of aff.models.sensors.faults.SensorFault, optional
        The single failures to run; default: :func:`single_failures`.

    Returns
    -------
    dict
        ``design``, ``digest``, ``backend``, ``scheduler`` (None: this machine),
        ``duration`` and ``fault_start``
        [s]; ``fault_free`` (its largest errors from ``fault_start`` on, as
        every run's, and its ``false_alarms``); ``footprint``; ``runs``: per fault
        ``sensor``, ``kind``, ``magnitude`` (SI), ``detected_at`` [s] or None,
        ``isolated``, ``excluded_for`` [s], ``max_position_error`` [m] and
        ``max_heading_error`` [deg] (with their increase over the fault-free
        run), ``finite_thrust``, ``false_alarms`` and ``passed`` (or ``error``
        and ``passed`` false, for a run that diverged); ``passed`` and
        ``failed`` (counts) and ``all_passed``.
    """
    scenario = scenario or table_scenario()
    faults = list(single_failures(design, scenario) if faults is None else faults)
    if not faults or scenario.duration <= FAULT_START:
        raise ValueError(f"a table needs faults and runs longer than {FAULT_START:g} s")
    runs = [replace(scenario, faults=(fault,) if fault else ()) for fault in [None] + faults]
    progress(f"{design.name}: a fault-free run and {len(faults)} single failures of "
             f"{scenario.duration:g} s ({backend}{', built once per machine' * (backend == 'c')}"
             ") ...")
    results = run_tasks(_run, [(design, run, backend) for run in runs], workers,
                        lambda done, total, result: on_run(done, total), scheduler,
                        progress)
    fault_free = results[0]
    if "error" in fault_free or not fault_free["finite_thrust"]:
        raise SimulationError(f"{design.name}: the fault-free run failed: "
                              f"{fault_free.get('error', 'a thrust command was not finite')}")
    limit = footprint(design, fault_free)
    rows = [_row(fault, result, fault_free, limit) for fault, result in zip(faults, results[1:])]
    passed = sum(row["passed"] for row in rows)
    return {"design": design.name, "digest": design.digest, "backend": backend,
            "scheduler": scheduler,
            "duration": scenario.duration, "fault_start": FAULT_START,
            "position_references": len(reference_names(scenario)),
            "compasses": len(compass_names(scenario)), "gyros": len(gyro_names(scenario)),
            "fault_free": fault_free, "footprint": limit, "runs": rows, "passed": passed,
            "failed": len(rows) - passed, "all_passed": passed == len(rows)}


def _row(fault, result, fault_free, limit):
    row = {"sensor": fault.sensor, "kind": fault.kind, "magnitude": list(fault.magnitude)}
    if "error" in result:
        return {**row, "error": result["error"], "passed": False}
    (figures,) = result["faults"]
    position, heading = result["max_position_error"], result["max_heading_error"]
    return {**row, **{key: figures[key] for key in ("detected_at", "isolated", "excluded_for")},
            "max_position_error": position,
            "position_increase": position - fault_free["max_position_error"],
            "max_heading_error": heading,
            "heading_increase": heading - fault_free["max_heading_error"],
            "finite_thrust": result["finite_thrust"], "false_alarms": result["false_alarms"],
            "passed": bool(position <= limit["position"] and heading <= limit["heading"]
                           and result["finite_thrust"])}


def format_single_failure_table(report):
    """Text of ``aff faults``: one line per single failure, then the verdict."""
    limit = report["footprint"]
    free = report["fault_free"]
    lines = [f"single-failure table of {report['design']} ({report['backend']}, "
             f"{report['position_references']} position reference"
             f"{'s' * (report['position_references'] > 1)}, {report['compasses']} "
             f"compass{'es' * (report['compasses'] > 1)}, {report['gyros']} "
             f"gyro{'s' * (report['gyros'] > 1)}): faults at "
             f"{report['fault_start']:g} s of {report['duration']:g} s runs; footprint "
             f"{limit['position']:.3g} m, {limit['heading']:.3g} deg ({limit['source']}); "
             f"fault-free: {free['max_position_error']:.3g} m, "
             f"{free['max_heading_error']:.3g} deg",
             f"  {'sensor':<22} {'kind':<8} {'detected [s]':>12} {'max pos [m]':>12} "
             f"{'max hdg [deg]':>13}  verdict"]
    for row in report["runs"]:
        if "error" in row:
            lines.append(f"  {row['sensor']:<22} {row['kind']:<8} FAIL: {row['error']}")
            continue
        detected = ("-" if row["detected_at"] is None
                    else f"{row['detected_at'] - report['fault_start']:+.2f}")
        lines.append(f"  {row['sensor']:<22} {row['kind']:<8} {detected:>12} "
                     f"{row['max_position_error']:>12.4g} {row['max_heading_error']:>13.4g}  "
                     f"{'PASS' if row['passed'] else 'FAIL'}"
                     f"{'' if row['finite_thrust'] else ' (non-finite thrust)'}")
    lines.append(f"{report['passed']} of {len(report['runs'])} single failures within the "
                 f"footprint" + ("" if report["all_passed"] else
                                 f"; {report['failed']} outside it"))
    return "\n".join(lines)
