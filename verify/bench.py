"""``aff bench``: speed figures measured in one run, so that their ratios are meaningful.

Absolute timings on a shared machine are noisy; what a change should be
judged by is the ratio of two figures taken side by side in the same run.
"""

import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from aff.design.design_file import design_from_dict, load_design
from aff.design.dp.step import pack_state, reference_computer, step_function
from aff.design.sensing.observer import AccelerationObserver
from aff.design.sensing.placement import optimise_placement
from aff.design.sensing.placement_file import load_placement
from aff.design.vessel.uncertainty import ModelUncertainty
from aff.models.errors import CertificationError
from aff.models.sensors.compasses import MAX_COMPASSES
from aff.models.sensors.dp_sensors import DpMeasurement
from aff.models.sensors.gyros import MAX_GYROS
from aff.models.sensors.position_references import MAX_REFERENCES
from aff.models.sensors.suites import load_suite
from aff.models.vessel.loads import LoadSum
from aff.verify.certificates.certificate import certify
from aff.verify.certificates.inequalities import scaled_eigenvalues
from aff.verify.certificates.lmi import counted_solves, decay_feasible, decay_rate, solvers_tried
from aff.verify.certificates.recheck import vertex_systems
from aff.verify.result_files import read_json, write_json
from aff.verify.simulation.software_in_loop import CStepComputer, export_and_build, time_c_loop
from aff.verify.simulation.vessel import WARMED_UP, Scenario, simulate_design
from aff.verify.studies.campaign import campaign_row, run_campaign
from aff.verify.studies.campaign_file import campaign_from_dict, campaign_runs
from aff.verify.studies.ice_scenario import IceScenario
from aff.verify.studies.tuning import MAX_EVALUATIONS, tune
from aff.verify.task_engine import local_client

BENCH_DURATION = 30.0
"""Simulated time of each closed-loop benchmark run [s]."""

ICE_BENCH_DURATION = 200.0
"""Simulated time of the ice-tank benchmark [s]: long enough for the active zone to fill."""


def _real_time_factor(design, scenario, computer=None):
    """Simulated seconds per wall second of ``simulate_design`` (``computer``: its DP computer),
    its observer warm-up included, as in a new ``aff simulate``."""
    WARMED_UP.clear()
    started = time.perf_counter()
    simulate_design(design, scenario, computer=computer)
    return scenario.duration / (time.perf_counter() - started)


BENCH_SECTIONS = ("simulate", "certificates", "placement", "observer", "export", "startup",
                  "optimise", "campaign")
"""What ``aff bench`` measures, in the order it measures it (``--only`` picks some)."""

STARTUP_COMMANDS = {"--help": ["--help"], "sensors check": ["sensors", "check", "ads"],
                    "check-certificate": ["check-certificate", "{certificate}"],
                    "design": ["design", "ads-aff"]}
"""The commands whose wall time is mostly start-up: no solver, no simulation."""

STARTUP_REPEATS = 3
"""Runs of each start-up command; the fastest counts (the others met a busier machine)."""

QUICK = {"simulated": 5.0, "ice": 60.0, "startup_repeats": 1, "optimise_evaluations": 10,
         "campaign_runs": 2}
"""``--quick``: simulated seconds, ice-tank seconds, start-up runs, the optimiser's budget of
evaluations and the campaign's runs, to check the bench runs."""

CAMPAIGN_RUNS = 6
"""Runs of the engine's benchmark campaign (:func:`campaign_timing`)."""

CAMPAIGN_RUN_DURATION = 60.0
"""Simulated time of each of its runs [s]: the run the engine's overhead is judged against."""


def run_bench(progress=lambda line: None, sections=BENCH_SECTIONS, quick=False):
    """Speed figures of the workbench, measured in one run so that their ratios mean something.

    Parameters
    ----------
    progress : callable
        Called with a line before each measurement.
    sections : sequence of str
        Which of ``BENCH_SECTIONS`` to measure.
    quick : bool
        Shorter runs (``QUICK``): the same code, noisier figures.

    Returns
    -------
    dict
        ``sections`` measured, and per section: ``simulate``:
        ``simulate_real_time_factor`` (design -> simulated seconds per wall
        second of ``aff simulate``, the Python reference) and
        ``aff_over_npid_cost``; ``certificates``: ``certificate`` (per solver,
        one LMI solve and a decay-rate search of ads-aff, the rate and its
        margin), ``scs_over_clarabel_time``, ``certificate_variants`` (of
        :func:`certificate_variant_timing`), ``box_certificate_variants`` (the same over
        ``BENCH_BOX``), ``box_over_model_time`` (per variant, the ratio of their wall
        times) and ``refusal`` (of :func:`refusal_timing`); ``placement``: per N (4 and 6,
        the ``ads-hull`` problem) the IPOPT time per start and for all starts, and
        ``placement_6_over_4``; ``observer``: ``observer_step_us`` (one update
        of the LTV Kalman observer, Table 6 suite) and
        ``observer_share_of_sample``; ``export``: the figures of
        :func:`dp_step_timing` for ads-aff, ``simulate_real_time_factor_c``
        (the same scenario as ``simulate`` through the generated C step) and
        ``ice_tank`` (:func:`ice_tank_timing`); ``startup``: ``startup_s``
        (:func:`startup_timing`); ``optimise``: ``optimise`` (:func:`optimise_timing`);
        ``campaign``: ``campaign`` (:func:`campaign_timing`).
    """
    duration = QUICK["simulated"] if quick else BENCH_DURATION
    scenario = Scenario(duration=duration)
    report = {"sections": list(sections), "simulated_seconds": duration, "quick": quick,
              "sample_rate_hz": 1.0 / scenario.sample_time}
    if "simulate" in sections:
        factors = {}
        for name in ("ads-aff", "ads-npid"):
            progress(f"bench: aff simulate {name}, {duration:g} s simulated ...")
            factors[name] = _real_time_factor(load_design(name), scenario)
        report.update(simulate_real_time_factor=factors,
                      aff_over_npid_cost=factors["ads-npid"] / factors["ads-aff"])
    if "certificates" in sections:
        progress("bench: decay-rate certificate of ads-aff with Clarabel, then SCS ...")
        solvers = {name: _certificate_timing(name) for name in ("CLARABEL", "SCS")}
        clarabel, scs = solvers["CLARABEL"], solvers["SCS"]
        progress("bench: aff certify ads-aff, continuous and sampled, without and with the "
                 "thrust lag ...")
        progress("bench: refusing a design too fast for its thrusters, continuous and "
                 "sampled ...")
        model = load_design("ads-aff")
        variants = certificate_variant_timing(model, scenario.sample_time)
        progress("bench: aff certify ads-aff over a box of +-20 % mass and +-50 % damping ...")
        boxed = certificate_variant_timing(replace(model, uncertainty=BENCH_BOX),
                                           scenario.sample_time)
        report.update(certificate=solvers, certificate_variants=variants,
            box_certificate_variants=boxed, box_over_model_time={
                name: boxed[name]["seconds"] / variants[name]["seconds"] for name in variants},
            refusal=refusal_timing(scenario.sample_time),
            scs_over_clarabel_time=(scs["decay_search_s"] / clarabel["decay_search_s"]
                                    if scs["certified"] and clarabel["certified"] else None))
    if "placement" in sections:
        progress("bench: aff sensors place ads-hull with N = 4 and N = 6 ...")
        placement = {str(n): _placement_timing(n) for n in (4, 6)}
        report.update(placement=placement, placement_6_over_4=(
            placement["6"]["per_start_s"] / placement["4"]["per_start_s"]))
    if "observer" in sections:
        progress("bench: LTV Kalman observer update ...")
        observer = _observer_step_seconds(scenario.sample_time)
        report.update(observer_step_us=1e6 * observer,
                      observer_share_of_sample=observer / scenario.sample_time)
    if "export" in sections:
        report.update(_export_timing(scenario, progress,
                                     QUICK["ice"] if quick else ICE_BENCH_DURATION))
    if "startup" in sections:
        repeats = QUICK["startup_repeats"] if quick else STARTUP_REPEATS
        progress(f"bench: start-up of {', '.join(STARTUP_COMMANDS)} (fastest of {repeats}) ...")
        report["startup_s"] = startup_timing(repeats)
    if "optimise" in sections:
        progress("bench: aff design ads-aff --optimise --seeds 0 ...")
        report["optimise"] = optimise_timing(load_design("ads-aff"), scenario, (
            QUICK["optimise_evaluations"] if quick else MAX_EVALUATIONS))
    if "campaign" in sections:
        runs = QUICK["campaign_runs"] if quick else CAMPAIGN_RUNS
        progress(f"bench: a campaign of {runs} runs of {CAMPAIGN_RUN_DURATION:g} s (ads-npid), "
                 "here one after another and on LocalClusters of one and two workers ...")
        report["campaign"] = campaign_timing(runs)
    return report


def campaign_timing(runs=CAMPAIGN_RUNS, duration=CAMPAIGN_RUN_DURATION):
    """The task engine's cost: one campaign (ads-npid on ``runs`` seeds of a ``duration`` s
    vessel scenario) run here one after another, then on a LocalCluster of one worker and
    of two (``aff.verify.task_engine``).

    Each place runs one short warm-up run first (imports, the observer's warm-up), so that
    the figures are those of a campaign's steady state; a cluster's start is not timed.

    Returns
    -------
    dict
        ``serial_s``, ``one_worker_s``, ``two_workers_s`` [s]; ``two_over_one``
        (the goal: at most 0.55); ``overhead_per_task_s``, (one worker - here) / runs;
        and ``overhead_share``, that over the time of one run here (the goal: 5 %).
    """
    def campaign(seeds, length):
        return campaign_from_dict({"name": "bench", "seeds": list(seeds),
                                   "design": [{"source": "ads-npid"}],
                                   "scenario": [{"name": "bench", "duration": length}]},
                                  "bench")

    (warm_up,) = campaign_runs(campaign([10 ** 6], 1.0))
    timed = campaign(range(runs), duration)
    figures = {}
    with tempfile.TemporaryDirectory(prefix="aff-bench-campaign-") as folder:
        campaign_row(warm_up)
        started = time.perf_counter()
        run_campaign(timed, Path(folder) / "here")
        figures["serial_s"] = time.perf_counter() - started
        for workers, name in ((1, "one_worker_s"), (2, "two_workers_s")):
            with local_client(workers) as client:
                client.run(campaign_row, warm_up)                  # on every worker
                started = time.perf_counter()
                run_campaign(timed, Path(folder) / name, client=client)
                figures[name] = time.perf_counter() - started
    overhead = (figures["one_worker_s"] - figures["serial_s"]) / runs
    return {**figures, "runs": runs, "run_duration": duration,
            "two_over_one": figures["two_workers_s"] / figures["one_worker_s"],
            "overhead_per_task_s": overhead,
            "overhead_share": overhead / (figures["serial_s"] / runs)}


def _export_timing(scenario, progress, ice_duration):
    progress("bench: exported C step of ads-aff: export, compile, C loop, ctypes, CasADi, "
             "numpy ...")
    design = load_design("ads-aff")
    with tempfile.TemporaryDirectory(prefix="aff-bench-") as scratch:
        directory = Path(scratch) / "export"
        built = export_and_build(design, scenario.sample_time, directory)
        figures = dp_step_timing(design, scenario.sample_time, directory, built)
        progress(f"bench: aff simulate ads-aff --backend c, {scenario.duration:g} s simulated "
                 "...")
        computer = CStepComputer(built["library"], read_json(directory / "manifest.json"))
        figures["simulate_real_time_factor_c"] = {
            "ads-aff": _real_time_factor(design, scenario, computer)}
        progress(f"bench: ads-aff (generated C) in the default ice tank, "
                 f"{ice_duration:g} s simulated, and in open water ...")
        figures["ice_tank"] = ice_tank_timing(directory, built, ice_duration)
    return figures


BENCH_BOX = ModelUncertainty(mass=0.2, damping=0.5)
"""The [uncertainty] box the bench certifies ads-aff over: that of
``examples/ads-aff-uncertain.toml``."""


def certificate_variant_timing(design, sample_time):
    """Wall time and solver calls of each certificate ``aff certify`` offers, in-process.

    Returns
    -------
    dict
        Per variant (``continuous``, ``with_actuators``, ``sampled``,
        ``sampled_with_actuators``): ``seconds``, ``solves`` (solver calls,
        failed ones included), ``certified`` and ``decay_rate`` [1/s].
    """
    variants = {"continuous": (False, None), "with_actuators": (True, None),
                "sampled": (False, sample_time), "sampled_with_actuators": (True, sample_time)}
    figures = {}
    for name, (with_actuators, h) in variants.items():
        with counted_solves() as calls:
            started = time.perf_counter()
            document = certify(design, with_actuators=with_actuators, sample_time=h)
            elapsed = time.perf_counter() - started
        figures[name] = {"seconds": elapsed, "solves": len(calls),
                         "certified": document["certified"],
                         "decay_rate": document.get("decay_rate")}
    return figures


TOO_FAST = {"vessel": {"preset": "ads"},
            "law": {"kind": "prop2", "C1": [5.0, 5.0, 5.0], "C2": [85000.0, 140000.0, 360000.0],
                    "kappa1": 0.1},
            "rejection": {"kind": "direct", "mu": 2.0}, "envelope": {"r_max": 0.05},
            "actuators": {"time_constant": 0.3}}
"""A Prop. 2 design whose gains its 0.3 s thrusters cannot follow (a design document): it
certifies with instant thrust, and with the lag it is refused, naming a gain scale."""


def refusal_timing(sample_time):
    """Wall time and solver calls of refusing ``TOO_FAST`` with its thrust lag, in continuous
    time and sampled, and whether the gain scale each refusal names certifies.

    Returns
    -------
    dict
        Per variant (``with_actuators``, ``sampled_with_actuators``): ``seconds``, ``solves``,
        ``certified`` (False for a refusal), ``max_gain_scale`` (0 if none is named) and
        ``named_scale_certifies``.
    """
    design = design_from_dict(TOO_FAST, "too-fast")
    figures = {}
    for name, h in (("with_actuators", None), ("sampled_with_actuators", sample_time)):
        with counted_solves() as calls:
            started = time.perf_counter()
            document = certify(design, with_actuators=True, sample_time=h)
            elapsed = time.perf_counter() - started
        scale = document.get("max_gain_scale") or 0.0
        named = scale > 0.0 and certify(replace(design, k1=scale * design.k1,
                                                k2=scale * design.k2),
                                        with_actuators=True, sample_time=h)["certified"]
        figures[name] = {"seconds": elapsed, "solves": len(calls),
                         "certified": document["certified"], "max_gain_scale": scale,
                         "named_scale_certifies": bool(named)}
    return figures


def startup_timing(repeats=STARTUP_REPEATS):
    """Wall seconds of each of ``STARTUP_COMMANDS`` as a user runs it (a new interpreter).

    ``check-certificate`` re-checks a continuous certificate of ads-aff,
    written beforehand. The fastest of ``repeats`` runs counts. The runs may
    write Python's bytecode cache even where ``PYTHONDONTWRITEBYTECODE`` is
    set, as an installed workbench has it: else every run would compile the
    workbench's sources again (about 90 ms here).

    Raises
    ------
    RuntimeError
        If a command fails (its wall time would mean nothing).
    """
    with tempfile.TemporaryDirectory(prefix="aff-bench-") as scratch:
        certificate = Path(scratch) / "certificate.json"
        document = certify(load_design("ads-aff"))
        document["design_source"] = "ads-aff"
        write_json(certificate, document)
        seconds = {}
        environment = {key: value for key, value in os.environ.items()
                       if key != "PYTHONDONTWRITEBYTECODE"}
        for name, arguments in STARTUP_COMMANDS.items():
            command = [sys.executable, "-m", "aff.verify.cli",
                       *(a.format(certificate=certificate) for a in arguments)]
            runs = []
            for _ in range(repeats):
                started = time.perf_counter()
                result = subprocess.run(command, capture_output=True, text=True, check=False,
                                        env=environment)
                runs.append(time.perf_counter() - started)
                if result.returncode != 0:
                    raise RuntimeError(f"aff {' '.join(arguments)} failed: {result.stderr}")
            seconds[name] = min(runs)
    return seconds


def optimise_timing(design, scenario, evaluations=MAX_EVALUATIONS):
    """``aff design DESIGN --optimise --seeds 0`` in-process: the tuning and its certificate.

    ``evaluations`` is the tuning's budget (that of ``aff design --optimise`` by default).

    Returns
    -------
    dict
        ``seconds`` (tuning and certificate), ``tune_s``, ``certify_s``,
        ``evaluations``, ``solves`` (solver calls of both) and ``certified``.
    """
    with counted_solves() as calls:
        started = time.perf_counter()
        result = tune(design, scenario, max_evaluations=evaluations)
        tuned = time.perf_counter()
        document = certify(result["design"], with_actuators=True,
                           sample_time=scenario.sample_time)
        done = time.perf_counter()
    return {"seconds": done - started, "tune_s": tuned - started, "certify_s": done - tuned,
            "evaluations": result["evaluations"], "solves": len(calls),
            "certified": document["certified"]}


def _fixed_inputs(design):
    """One sample's inputs near rest: level readings, small offsets, engaged."""
    count = design.suite.levers.size if design.suite is not None else 0
    return {"accelerations": np.tile([0.01, -0.02, -9.81], count // 3),
            "position": np.array([0.01, -0.02]), "heading": np.array([0.01]),
            "gyro": np.array([0.0, 0.0, 0.002]), "reference": np.zeros(9),
            "thrust_feedback": np.array([1.0, -2.0, 0.5]), "engaged": 1, "references": 1,
            "compasses": 1, "gyros": 1}


def _per_call(call, calls):
    started = time.perf_counter()
    for _ in range(calls):
        call()
    return 1e6 * (time.perf_counter() - started) / calls


def dp_step_timing(design, sample_time, directory, built):
    """Microseconds per DP computer step, four ways on the same inputs, and the export's cost.

    ``directory`` holds the design's export for ``sample_time`` and ``built`` is
    what ``aff.verify.simulation.software_in_loop.export_and_build`` reported making it.

    Returns
    -------
    dict
        ``c_loop_us`` (the generated C called from a C loop), ``ctypes_us``
        (the same library through ctypes), ``casadi_python_us`` (the CasADi
        Function called from Python), ``numpy_us`` (the Python reference);
        ``step_flops`` and ``step_gflops_per_s`` (the C loop's rate);
        ``casadi_python_over_c_loop``, ``numpy_over_c_loop``,
        ``ctypes_over_c_loop``; ``export_s`` and ``compile_s`` (wall time),
        and the ``compiler`` command of the build.
    """
    inputs = _fixed_inputs(design)
    measurement = DpMeasurement(inputs["accelerations"], inputs["position"],
                                inputs["heading"], inputs["gyro"])
    reference = inputs["reference"].reshape(3, 3)
    feedback = inputs["thrust_feedback"]
    c_loop = time_c_loop(directory, inputs)
    c_step = CStepComputer(built["library"], read_json(Path(directory) / "manifest.json"))
    ctypes_us = _per_call(lambda: c_step.step(measurement, reference, feedback), 20000)
    function = step_function(design, sample_time)
    arguments = [pack_state(reference_computer(design, sample_time)),
                 inputs["accelerations"],
                 np.concatenate([inputs["position"], np.zeros(2 * MAX_REFERENCES - 2)]),
                 np.concatenate([inputs["heading"], np.zeros(MAX_COMPASSES - 1)]),
                 np.concatenate([inputs["gyro"], np.zeros(3 * MAX_GYROS - 3)]),
                 inputs["reference"], feedback, 1.0, 1.0, 1.0, 1.0]

    def casadi_call():
        arguments[0] = function(*arguments)[0]

    casadi_us = _per_call(casadi_call, 2000)
    computer = reference_computer(design, sample_time)
    numpy_us = _per_call(lambda: computer.step(measurement, reference, feedback), 500)
    flops = built["operations"]["floating_point"]
    return {"c_loop_us": c_loop, "ctypes_us": ctypes_us, "casadi_python_us": casadi_us,
            "numpy_us": numpy_us, "step_flops": flops,
            "step_gflops_per_s": flops / c_loop / 1e3,
            "casadi_python_over_c_loop": casadi_us / c_loop,
            "numpy_over_c_loop": numpy_us / c_loop, "ctypes_over_c_loop": ctypes_us / c_loop,
            "export_s": built["export_s"], "compile_s": built["compile_s"],
            "compiler": built["compiler"]}


def _observer_step_seconds(sample_time, steps=2000):
    """Wall time of one observer update (measurement update, output, prediction) [s]."""
    observer = AccelerationObserver(load_suite("ads").levers, sample_time)
    rng = np.random.default_rng(0)
    readings = rng.normal(0.0, 0.01, (steps, 12)) + np.tile([0.0, 0.0, -9.81], 4)
    positions = rng.normal(0.0, 0.01, (steps, 3))
    rates = rng.normal(0.0, 0.01, (steps, 3))
    started = time.perf_counter()
    for reading, position, rate in zip(readings, positions, rates):
        observer.step(reading, position, rate)
    return (time.perf_counter() - started) / steps


def _placement_timing(sensors):
    """IPOPT time of the ``ads-hull`` placement with ``sensors`` accelerometers."""
    problem = replace(load_placement("ads-hull").problem, sensors=sensors)
    problem = replace(problem, lower=np.tile(problem.lower[0], (sensors, 1)),
                      upper=np.tile(problem.upper[0], (sensors, 1)))
    started = time.perf_counter()
    result = optimise_placement(problem)
    elapsed = time.perf_counter() - started
    return {"total_s": elapsed, "starts": result["starts"], "solved": result["solved"],
            "per_start_s": elapsed / result["starts"], "criterion_value": result["objective"]}


def _certificate_timing(solver):
    """One LMI solve and one whole decay-rate search of ads-aff with one solver.

    The margin is the smallest scaled eigenvalue margin of the LMI blocks at
    the rate found (``aff.verify.certificates.inequalities.scaled_eigenvalues``): how cleanly the
    solver's P satisfies what it claims.
    """
    vertices = vertex_systems(load_design("ads-aff"))["full"]["A"]
    with solvers_tried([solver]):
        started = time.perf_counter()
        decay_feasible(vertices, 0.1)
        single = time.perf_counter() - started
        started = time.perf_counter()
        try:
            rate, p, _, _ = decay_rate(vertices)
        except CertificationError as refusal:
            return {"certified": False, "reason": str(refusal), "single_solve_s": single}
        search = time.perf_counter() - started
    margin = min(-scaled_eigenvalues(a.T @ p + p @ a + 2.0 * rate * p)[-1] for a in vertices)
    return {"certified": True, "single_solve_s": single, "decay_search_s": search,
            "decay_rate": rate, "margin": float(margin), "p_condition": float(np.linalg.cond(p))}


def ice_tank_timing(directory, built, duration=ICE_BENCH_DURATION, seed=0):
    """ads-aff through its generated C step in the default ice tank, and the same in open water.

    ``directory`` and ``built`` are the ads-aff export, as in :func:`dp_step_timing`.

    Returns
    -------
    dict
        ``real_time_factor`` (simulated over wall seconds of the ice run),
        ``open_water_real_time_factor`` (the same run with no load),
        ``ice_over_open_water_cost`` (their ratio: what the contact engine
        costs), ``simulated_s``, ``engine_rate_hz``, and the tank's
        ``active_floes`` at the end, ``floes``, ``breaks`` and ``rubble``.
    """
    design, scenario = load_design("ads-aff"), IceScenario()
    loop = replace(scenario.closed_loop(seed), duration=duration)
    manifest = read_json(Path(directory) / "manifest.json")
    plant = scenario.plant(design.vessel, seed)
    started = time.perf_counter()
    simulate_design(design, loop, computer=CStepComputer(built["library"], manifest),
                    plant=plant)
    ice_s = time.perf_counter() - started
    started = time.perf_counter()
    simulate_design(design, replace(loop, load=LoadSum(())),
                    computer=CStepComputer(built["library"], manifest))
    open_water_s = time.perf_counter() - started
    tank = plant.tank
    return {"simulated_s": duration, "real_time_factor": duration / ice_s,
            "open_water_real_time_factor": duration / open_water_s,
            "ice_over_open_water_cost": ice_s / open_water_s,
            "engine_rate_hz": loop.substeps / loop.sample_time,
            "active_floes": sum(f.body_type == f.DYNAMIC for f in tank.floes),
            "floes": len(tank.floes), "breaks": tank.breaks, "rubble": tank.rubble}
