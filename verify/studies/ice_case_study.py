"""The DP-in-ice case study of Section V-C: AFF against the ice-adapted nPID on the same ice.

For every seed, both designs run the scenario of ``aff.verify.studies.ice_scenario`` in a
tank filled with the ice field of that seed (the same field for both), with
the sensor noise of that seed. The DP computers are the generated C steps of
``aff.design.export.c_code`` (the default; each built once per machine,
``aff.verify.simulation.export_cache``) or the Python references. Runs are
independent: they are tasks of Dask (``aff.verify.task_engine``), on the
local cores or on an existing scheduler's workers.

Besides the figures of ``aff simulate`` (``aff.verify.simulation.vessel.run_metrics``),
every run reports how well Delta tracks the simulated ice load. The load
from the contact engine is a train of impulses at the engine's rate; no
estimator with a bandwidth of mu can follow it, and none should. So Delta is
compared with the load passed through the first-order low-pass of the AFF
filter's bandwidth mu (eq. (68) with a perfect M a - tau_o: Delta' = mu (d -
Delta)), per axis: correlation and RMS error.
"""

import math
import statistics
import time

import numpy as np

from aff.design.vessel.controllers import check_filter_step
from aff.models.errors import ConfigError, DesignError, SimulationError
from aff.models.vessel.mismatch import plant_vessel
from aff.verify.runtime import available_cores
from aff.verify.simulation.export_cache import c_step_computer
from aff.verify.simulation.software_in_loop import CStepComputer
from aff.verify.simulation.vessel import (fault_report, plant_description, run_metrics,
                                          simulate_design)
from aff.verify.task_engine import run_tasks

COMPARED = ("rms_position_error", "max_position_error", "max_heading_error")
"""Figures on which AFF should beat the nPID (Section V-C, Figure 10)."""

SERIES_RATE = 5.0
"""Sample rate of the time series kept for the figure [Hz]."""


def low_pass(signal, bandwidth, sample_time):
    """First-order low-pass y' = bandwidth (u - y), exact for u held over each sample.

    Parameters
    ----------
    signal : (n, k) array_like
    bandwidth : float
        [1/s].
    sample_time : float
        [s].

    Returns
    -------
    (n, k) ndarray
        y at the sample instants, starting from y = 0 before the first sample.
    """
    signal = np.asarray(signal, dtype=float)
    gain = 1.0 - math.exp(-bandwidth * sample_time)
    out, state = np.empty_like(signal), np.zeros(signal.shape[1:])
    for k, value in enumerate(signal):
        state = state + gain * (value - state)
        out[k] = state
    return out


def disturbance_tracking(run, bandwidth):
    """How Delta follows the true load low-passed at ``bandwidth``, per axis (X, Y, N).

    Delta after sample k, computed from the measurements at t_k, is compared
    with the filtered load at t_k.

    Returns
    -------
    dict
        ``correlation`` (3 floats) and ``rms_error`` [N, N, N m].
    """
    sample_time = run.t[1] - run.t[0]
    target = low_pass(run.d[:-2], bandwidth, sample_time)        # at t_1 ... t_{n-1}
    delta = run.delta[1:]
    correlation = [float(np.corrcoef(delta[:, i], target[:, i])[0, 1])
                   if np.std(delta[:, i]) > 0 and np.std(target[:, i]) > 0 else 0.0
                   for i in range(3)]
    rms_error = np.sqrt(np.mean((delta - target) ** 2, axis=0))
    return {"correlation": correlation, "rms_error": [float(v) for v in rms_error]}


def ice_metrics(run, bandwidth=None):
    """The figures of ``aff simulate``, the ice load and (given the filter ``bandwidth``
    [1/s]) Delta's tracking of it (JSON-ready)."""
    load = run.d[:-1]
    tracking = ({"disturbance_tracking": disturbance_tracking(run, bandwidth)}
                if bandwidth is not None else {})
    return {**run_metrics(run), "false_alarms": fault_report(run, ())["false_alarms"],
            **tracking, "mean_ice_load": [float(v) for v in np.mean(load, axis=0)],
            "rms_ice_load": [float(v) for v in np.sqrt(np.mean(load ** 2, axis=0))]}


def run_ice(design, scenario, seed, computer=None, progress=None):
    """One closed-loop run of ``design`` in the ice of ``seed``.

    Parameters
    ----------
    design : aff.design.design_file.Design
    scenario : aff.verify.studies.ice_scenario.IceScenario
    seed : int
    computer : object, optional
        A DP computer (``aff.verify.simulation.software_in_loop.CStepComputer``);
        default: the Python reference.
    progress : callable, optional
        As in ``simulate_design``.

    Returns
    -------
    aff.verify.simulation.vessel.VesselRun
        With ``d`` the mean ice load over each sample.

    Raises
    ------
    aff.models.config.ConfigError
        If the scenario's ice conditions cannot be met for this seed.
    aff.verify.simulation.vessel.SimulationError
        If the closed loop diverged.
    """
    try:
        plant = scenario.plant(plant_vessel(design.vessel, scenario.loop.plant), seed)
    except ValueError as error:
        raise ConfigError(f"the ice field of seed {seed}: {error}") from None
    try:
        return simulate_design(design, scenario.closed_loop(seed), progress=progress,
                               computer=computer, plant=plant)
    except FloatingPointError as error:
        raise SimulationError(f"{design.name}, seed {seed}: {error}") from None


def _series(run, bandwidth):
    """The run at SERIES_RATE for the figure (JSON-ready lists).

    Errors, the heading setpoint [deg], the commanded thrust tau [N, N, N m]
    and Delta are sampled; the ice load is averaged over each series
    interval (``load``) and low-passed at ``bandwidth`` at the full rate first
    (``load_filtered``), the target of :func:`disturbance_tracking`.
    """
    sample_time = run.t[1] - run.t[0]
    every = max(1, int(round(1.0 / (SERIES_RATE * sample_time))))
    samples = (len(run.delta) // every) * every
    error = run.eta[:samples:every] - run.eta_d[:samples:every]
    load = run.d[:samples]
    return {"t": run.t[:samples:every].tolist(), "x_error": error[:, 0].tolist(),
            "y_error": error[:, 1].tolist(),
            "heading_error": np.degrees(np.angle(np.exp(1j * error[:, 2]))).tolist(),
            "heading_setpoint": np.degrees(run.eta_d[:samples:every, 2]).tolist(),
            "thrust": run.tau_command[:samples:every].tolist(),
            "delta": run.delta[:samples:every].tolist(),
            "load": load.reshape(-1, every, 3).mean(axis=1).tolist(),
            "load_filtered": low_pass(load, bandwidth, sample_time)[::every].tolist()}


def _run_task(task):
    """Worker: one (design, seed) run; returns its metrics (and series, if asked)."""
    label, design, scenario, seed, backend, build, bandwidth, keep_series = task
    if build:
        computer = CStepComputer(build["library"], build["manifest"])
    else:
        computer = (c_step_computer(design, scenario.loop.sample_time) if backend == "c"
                    else None)
    started = time.perf_counter()
    run = run_ice(design, scenario, seed, computer)
    wall = time.perf_counter() - started
    metrics = {"seed": seed, **ice_metrics(run, bandwidth),
               "real_time_factor": scenario.duration / wall}
    return label, seed, metrics, _series(run, bandwidth) if keep_series else None


def _median(records, key):
    values = [record[key] for record in records]
    if isinstance(values[0], list):
        return [statistics.median(column) for column in zip(*values)]
    return statistics.median(values)


def summarise(per_seed):
    """Median and [min, max] over seeds of every figure (lists per component).

    Of ``disturbance_tracking`` only the median is kept.
    """
    keys = [k for k in per_seed[0] if k not in ("seed", "disturbance_tracking")]
    median = {key: _median(per_seed, key) for key in keys}
    spread = {}
    for key in keys:
        values = np.array([record[key] for record in per_seed], dtype=float)
        spread[key] = [values.min(axis=0).tolist(), values.max(axis=0).tolist()]
    tracking = [record["disturbance_tracking"] for record in per_seed]
    median["disturbance_tracking"] = {key: _median(tracking, key)
                                      for key in ("correlation", "rms_error")}
    return median, spread


def compare(aff, npid):
    """On how many seeds AFF has the smaller figure, for each of COMPARED, and thrust ratio."""
    wins = {key: sum(a[key] < b[key] for a, b in zip(aff, npid)) for key in COMPARED}
    thrust = [sum(a["mean_abs_thrust"][:2]) / sum(b["mean_abs_thrust"][:2])
              for a, b in zip(aff, npid)]
    return {"seeds": len(aff), "aff_better": wins,
            "aff_better_on_all_three": sum(all(a[k] < b[k] for k in COMPARED)
                                           for a, b in zip(aff, npid)),
            "thrust_ratio_median": statistics.median(thrust)}


def check_case_study_designs(designs, sample_time):
    """Refuse a pair of designs the case study cannot compare.

    Parameters
    ----------
    designs : dict
        ``{"aff": Design, "npid": Design}``.
    sample_time : float
        The scenario's controller sample time h [s].

    Raises
    ------
    DesignError
        If ``aff`` is not an AFF design measuring through its accelerometer
        observer, ``npid`` is an AFF design, the two are for different hulls,
        or the AFF filter is too fast for the sample time; the message starts
        with the option that names the design (``--aff``, ``--npid``).
    """
    aff, npid = designs["aff"], designs["npid"]
    if not aff.law_family.feedforward or aff.suite is None:
        raise DesignError(f"--aff: {aff.name} is not an AFF design measuring through its "
                          "accelerometer observer ([sensors] suite = ...)")
    if npid.law_family.feedforward:
        raise DesignError(f"--npid: {npid.name} is a {npid.law} design; expected the nPID "
                          "baseline (law kind = \"npid\")")
    if not (aff.vessel.name == npid.vessel.name and aff.vessel.thrusters == npid.vessel.thrusters
            and np.array_equal(aff.vessel.mass, npid.vessel.mass)):
        raise DesignError(f"--npid: {npid.name} is for another vessel than {aff.name}; both "
                          "must drive the same hull")
    check_filter_step(aff, sample_time)


def run_case_study(designs, scenario, seeds, backend="c", workers=None,
                   progress=lambda line: None, on_run=lambda done, total, note: None,
                   builds=None, scheduler=None):
    """Run every design on every seed; per-seed figures, medians, spread and comparison.

    Parameters
    ----------
    designs : dict
        ``{"aff": Design, "npid": Design}``.
    scenario : aff.verify.studies.ice_scenario.IceScenario
    seeds : sequence of int
    backend : {"c", "python"}
    workers : int, optional
        Worker processes; default: the cores available, at most the runs. 1
        runs in this process.
    scheduler : str, optional
        A Dask scheduler's address: its workers run the runs instead.
    progress : callable
        Receives a line per stage.
    on_run : callable
        ``on_run(done, total, note)`` after every finished run.
    builds : dict, optional
        Exports already built on this machine for this sample time (label ->
        ``{"library": path, "manifest": dict}``), used instead of the workers'
        builds (``aff.verify.simulation.export_cache``).

    Returns
    -------
    dict
        ``{"aff": {...}, "npid": {...}, "comparison": {...}, ...}``; each design
        has ``design``, ``digest``, ``per_seed`` (metric dicts), ``median``
        and ``spread``, and ``false_alarms``: how often its DP computer raised a
        status bit over all these fault-free runs (``fault_report``);
        ``series`` holds the first seed's time series per design; ``workers``
        (None on a scheduler's) and ``scheduler`` say where the runs ran, and
        ``plant`` (``plant_description``) what vessel they drove.

    Raises
    ------
    DesignError
        For designs :func:`check_case_study_designs` refuses (checked first).
    """
    check_case_study_designs(designs, scenario.loop.sample_time)
    seeds = list(seeds)
    bandwidth = designs["aff"].mu
    total = len(designs) * len(seeds)
    workers = min(workers or available_cores(), total)
    started = time.perf_counter()
    builds = builds or {}
    tasks = [(label, design, scenario, seed, backend, builds.get(label), bandwidth,
              seed == seeds[0]) for seed in seeds for label, design in designs.items()]
    where = (f"the workers of {scheduler}" if scheduler else
             f"{workers} worker{'s' * (workers > 1)}")
    progress(f"running {total} runs of {scenario.duration:g} s ({len(seeds)} "
             f"seed{'s' * (len(seeds) > 1)} x {len(designs)} designs) on {where} ...")
    results = run_tasks(_run_task, tasks, workers, lambda done, total, result: on_run(
        done, total, f"{result[0]} seed {result[1]}"), scheduler, progress)
    report = {"seeds": seeds, "backend": backend, "workers": None if scheduler else workers,
              "scheduler": scheduler, "plant": plant_description(scenario.loop),
              "duration": scenario.duration, "sample_time": scenario.loop.sample_time,
              "filter_bandwidth": bandwidth, "wall_s": time.perf_counter() - started,
              "series": {}}
    for label, design in designs.items():
        mine = sorted((r for r in results if r[0] == label), key=lambda r: seeds.index(r[1]))
        per_seed = [r[2] for r in mine]
        median, spread = summarise(per_seed)
        report[label] = {"design": design.name, "digest": design.digest, "per_seed": per_seed,
                         "median": median, "spread": spread,
                         "false_alarms": sum(record["false_alarms"] for record in per_seed)}
        report["series"][label] = mine[0][3]
    report["comparison"] = compare(report["aff"]["per_seed"], report["npid"]["per_seed"])
    return report
