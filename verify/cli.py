"""The ``aff`` command line: parses arguments and hands each command to its module.

Exit status: 0 success, 1 a result that fails its purpose (a singular sensor
suite, no certificate, a failed build or run), 2 bad input or an output that
cannot be written (one line on stderr, no traceback). The library's errors
(``aff.models.errors``) carry their status; :func:`main` alone maps them.

Each command imports the modules it runs when it runs, so that ``--help``
and the light commands do not wait for the solvers, the simulators and
matplotlib to load; only what the parser itself shows is imported here.
"""

import argparse
import math
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

from aff.design.shipped import design_names
from aff.models.errors import AffError, ConfigError
from aff.models.scalar.severity import SEVERITY_DURATION, describe_profile
from aff.models.sensors.sampling import SAMPLE_TIME
from aff.models.sensors.suite_presets import preset_names
from aff.verify.runtime import single_threaded_blas

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
"""The file suffixes ``--plot`` takes: matplotlib writes the figure in the format they name."""


def load_design(spec):
    """A design by name or file (``aff.design.design_file.load_design``, loaded on first use)."""
    from aff.design.design_file import load_design as read_design

    return read_design(spec)


class _VersionAction(argparse.Action):
    """``--version``: the installed version, looked up only when asked for."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="show the version and exit"):
        super().__init__(option_strings, dest, nargs=0, default=default, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from importlib.metadata import version

        print(f"{parser.prog} {version('aff')}")
        parser.exit()


def _print_json(document):
    from aff.verify.result_files import json_text

    print(json_text(document))


def _emit(args, report, render):
    """Print ``report`` as JSON with --json, else as ``render(report)`` (and the plot path).

    Either way, a NaN or infinite number in the report is a failed result
    (``NonFiniteResultError``, exit 1, naming the entry), never printed.
    """
    from aff.verify.result_files import require_finite

    require_finite(report)
    if args.json:
        _print_json(report)
        return
    print(render(report))
    if getattr(args, "plot", None):
        print(f"figure: {args.plot}")


def _plot(args, report, draw):
    """Draw ``--plot`` when given: ``draw(figures, path)`` with ``aff.verify.figures``.

    matplotlib is loaded only then; the figure is written to a temporary file
    and renamed, and the report notes the file.
    """
    if args.plot:
        from aff.verify import figures
        from aff.verify.result_files import atomic_path

        with atomic_path(args.plot) as temporary:
            draw(figures, temporary)
        report["plot"] = args.plot


def _progress(line):
    print(line, file=sys.stderr, flush=True)


def sensors_place(args):
    """``aff sensors place PROBLEM``."""
    from aff.design.sensing.placement import optimise_placement
    from aff.design.sensing.placement_file import load_placement
    from aff.verify.reports import format_placement_report, placement_report
    from aff.verify.result_files import prepare_output

    placement = load_placement(args.problem)
    if args.plot:
        prepare_output(args.plot, FIGURE_SUFFIXES)
    problem = placement.problem
    _progress(f"placing {problem.sensors} accelerometers ({problem.criterion}"
              f"{', fault tolerant' if problem.fault_tolerant else ''}) with IPOPT from "
              f"{problem.starts} starts ...")
    result = optimise_placement(problem, progress=_progress)
    report = placement_report(placement, result, placement.baseline)
    _plot(args, report, lambda figures, path: figures.plot_placement(
        report, (problem.lower, problem.upper), path))
    _emit(args, report, format_placement_report)
    return 0 if report["beats_random"] else 1


def estimate(args):
    """``aff estimate LOG.csv``."""
    from aff.models.sensors.motion_log import read_motion_log
    from aff.verify.result_files import prepare_output
    from aff.verify.studies.log_estimate import estimate_report, format_estimate_report

    vessel = _vessel_preset(args.vessel)
    mu = _positive_number(args.mu, "--mu", "1/s")
    if args.plot:
        prepare_output(args.plot, FIGURE_SUFFIXES)
    log = read_motion_log(args.log, gaps=args.gaps)
    report, series = estimate_report(log, vessel, mu, args.log)
    _plot(args, report, lambda figures, path: figures.plot_load_estimate(
        series, f"open-loop load estimate (68) of {args.log}, mu = {mu:g} 1/s", path))
    _emit(args, report, format_estimate_report)
    return 0


def make_log(args):
    """``aff make-log OUT.csv``."""
    from aff.models.sensors.motion_log import HEADER, motion_log_text
    from aff.verify.result_files import atomic_path, prepare_output
    from aff.verify.studies.log_estimate import synthetic_log

    prepare_output(args.out, ".csv")
    duration = _duration(args.duration)
    seed = _whole_number(args.seed, "--seed", 2 ** 31 - 1)
    _progress(f"simulating the ADS under ads-npid in the ice-like load for {duration:g} s ...")
    text = motion_log_text(synthetic_log(duration, seed))
    with atomic_path(args.out) as temporary:
        Path(temporary).write_text(text, encoding="utf-8")
    print(f"synthetic log written to {args.out} (columns: {', '.join(HEADER)})")
    return 0


def sensors_check(args):
    """``aff sensors check SUITE``."""
    from aff.models.sensors.suites import load_suite
    from aff.verify.reports import format_suite_report, suite_report
    from aff.verify.result_files import prepare_output

    if args.plot:
        prepare_output(args.plot, FIGURE_SUFFIXES)
    report = suite_report(load_suite(args.suite))
    _plot(args, report, lambda figures, path: figures.plot_suite(report, path))
    _emit(args, report, format_suite_report)
    return 1 if report["singular"] else 0


def example_scalar(args):
    """``aff example scalar``."""
    from aff.verify.reports import format_example_summary
    from aff.verify.result_files import prepare_output
    from aff.verify.studies.scalar_example import run_example, summarize

    if args.disturbance:
        from aff.models.scalar.disturbances import read_disturbance_csv

        disturbance = read_disturbance_csv(args.disturbance)
        source = args.disturbance
    else:
        disturbance, source = None, "default"
    if args.plot:
        prepare_output(args.plot, FIGURE_SUFFIXES)
    run = run_example(disturbance, source, progress=_progress)
    summary = summarize(run)
    _plot(args, summary, lambda figures, path: figures.plot_scalar_example(run, path))
    _emit(args, summary, format_example_summary)
    return 0


def design(args):
    """``aff design DESIGN [--optimise]``."""
    from aff.verify.reports import design_report, format_design_report

    chosen = load_design(args.design)
    if not args.optimise:
        if args.out:
            raise ConfigError("--out: only with --optimise (it writes the tuned design)")
        if args.duration is not None:
            raise ConfigError("--duration: only with --optimise (it sets the simulated time)")
        _emit(args, design_report(chosen), format_design_report)
        return 0
    return _optimise(args, chosen)


def _optimise(args, chosen):
    """``aff design DESIGN --optimise``: tune, certify, compare in simulation."""
    from aff.verify.certificates.certificate import certify
    from aff.verify.reports import format_tuning_report, tuning_report
    from aff.verify.result_files import prepare_output, write_toml
    from aff.verify.simulation.scenario_file import load_scenario
    from aff.verify.simulation.vessel import Scenario
    from aff.verify.studies.tuning import check_tunable, compare_in_simulation, tune

    if args.out:
        prepare_output(args.out, ".toml")
    seeds = _whole_number(args.seeds)
    scenario = load_scenario(args.scenario, chosen.vessel) if args.scenario else Scenario()
    if args.duration is not None:
        scenario = replace(scenario, duration=_duration(args.duration))
    h = scenario.sample_time
    check_tunable(chosen)
    box = " over its [uncertainty] box" if chosen.uncertainty else ""
    _progress(f"tuning {chosen.name}: minimising the certified l2 gain d' -> eta~ of the loop "
              f"sampled at h = {h:g} s with thrust lag {chosen.thrust_time_constant:g} s{box} ...")
    result = tune(chosen, scenario, progress=_progress)
    tuned = result["design"]
    _progress(f"certifying {tuned.name} (sampled, with thrust lag{box}) ...")
    certificate = certify(tuned, with_actuators=True, sample_time=h)
    simulation = (compare_in_simulation(chosen, tuned, scenario, seeds, _progress,
                                        result["limits"]) if seeds else None)
    report = tuning_report(chosen, result, certificate, simulation, h)
    accepted = certificate["certified"] and (simulation is None or (
        simulation["confirms"] and simulation["within_limits"]))
    if args.out and accepted:
        write_toml(args.out, tuned.document, comment=(
            f"{tuned.name}: tuned by aff design --optimise from {args.design}\n"
            f"certified l2 gain d' -> eta~ (sampled at {h:g} s, thrust lag "
            f"{chosen.thrust_time_constant:g} s): {report['start']['l2_gain']:.4g} -> "
            f"{report['tuned']['l2_gain']:.4g}"))
        report["out"] = args.out
    _emit(args, report, format_tuning_report)
    return 0 if accepted else 1


def simulate(args):
    """``aff simulate DESIGN [--backend c [--compare-python]]``."""
    from aff.design.vessel.controllers import check_filter_step
    from aff.verify.progress import RunProgress
    from aff.verify.reports import format_run_report
    from aff.verify.result_files import prepare_output
    from aff.verify.simulation.scenario_file import load_scenario
    from aff.verify.simulation.software_in_loop import compare_runs
    from aff.verify.simulation.vessel import (Scenario, compass_names, fault_report, gyro_names,
                                              plant_description, reference_names, run_metrics,
                                              simulate_design)

    chosen = load_design(args.design)
    if args.plot:
        prepare_output(args.plot, FIGURE_SUFFIXES)
    if args.compare_python and args.backend != "c":
        raise ConfigError("--compare-python: only with --backend c (it compares the C step "
                          "with the Python reference)")
    if args.build_dir and args.backend != "c":
        raise ConfigError("--build-dir: only with --backend c (it keeps the C export)")
    scenario = (load_scenario(args.scenario, chosen.vessel) if args.scenario
                else Scenario())
    if args.duration is not None:
        scenario = replace(scenario, duration=_duration(args.duration))
    if chosen.law_family.feedforward:
        check_filter_step(chosen, scenario.sample_time)
    backend = {"backend": args.backend}
    computer = None
    if args.backend == "c":
        computer, backend = _c_computer(chosen, scenario, args.build_dir)
    _progress(f"simulating {chosen.name} ({args.backend}) for {scenario.duration:g} s at "
              f"{1.0 / scenario.sample_time:g} Hz ...")
    started = time.perf_counter()
    shown = RunProgress()                   # a bar once the run has taken two seconds
    run = simulate_design(chosen, scenario, progress=shown, computer=computer)
    shown.finish()
    wall = time.perf_counter() - started
    if args.compare_python:
        _progress(f"simulating {chosen.name} (python reference) ...")
        reference_started = time.perf_counter()
        reference = simulate_design(chosen, scenario)
        backend["python_wall_s"] = time.perf_counter() - reference_started
        backend.update(compare_runs(run, reference))
    report = {"design": chosen.name, "digest": chosen.digest, "law": chosen.law,
              "scenario": args.scenario or "default (ice-like impacts on a varying mean)",
              "duration": scenario.duration, "seed": scenario.seed,
              "plant": plant_description(scenario), **run_metrics(run),
              **fault_report(run, scenario.faults, reference_names(scenario),
                              compass_names(scenario), gyro_names(scenario)),
              "real_time_factor": scenario.duration / wall, **backend}
    _plot(args, report, lambda figures, path: figures.plot_vessel_runs(
        {chosen.name: run}, path, f"{chosen.name} on {report['scenario']}"))
    _emit(args, report, format_run_report)
    return 0


def faults(args):
    """``aff faults DESIGN``: the single-failure table (every sensor x every fault kind)."""
    from aff.models.sensors.compasses import MAX_COMPASSES
    from aff.models.sensors.gyros import MAX_GYROS
    from aff.models.sensors.position_references import MAX_REFERENCES
    from aff.verify.progress import ProgressBar
    from aff.verify.result_files import prepare_output
    from aff.verify.studies.single_failure import (FAULT_START, TABLE_DURATION,
                                                   format_single_failure_table,
                                                   run_single_failure_table, single_failures,
                                                   table_scenario)

    chosen = load_design(args.design)
    duration = _duration(args.duration) if args.duration else TABLE_DURATION
    if duration <= FAULT_START:
        raise ConfigError(f"--duration: expected more than the faults' start, {FAULT_START:g} s, "
                          f"got {duration:g}")
    scheduler, workers = _engine(args)
    counts = {}
    for option, most in (("references", MAX_REFERENCES), ("compasses", MAX_COMPASSES),
                         ("gyros", MAX_GYROS)):
        counts[option] = _whole_number(getattr(args, option), f"--{option}", most)
        if counts[option] < 1:
            raise ConfigError(f"--{option}: expected 1 to {most}, got {counts[option]}")
    if args.plot:
        prepare_output(args.plot, FIGURE_SUFFIXES)
    scenario = table_scenario(duration, **counts)
    bar = ProgressBar(len(single_failures(chosen, scenario)) + 1, "runs")
    report = run_single_failure_table(chosen, scenario, args.backend, workers, _progress,
                                      on_run=lambda done, total: bar.update(done),
                                      scheduler=scheduler)
    _plot(args, report, lambda figures, path: figures.plot_single_failure_table(report, path))
    _emit(args, report, format_single_failure_table)
    return 0 if report["all_passed"] else 1


def case_study_ice(args):
    """``aff case-study ice``: AFF against the ice-adapted nPID on the same ice fields."""
    from aff.verify.progress import ProgressBar
    from aff.verify.reports import format_ice_case_study
    from aff.verify.result_files import prepare_output
    from aff.verify.studies.ice_case_study import check_case_study_designs, run_case_study
    from aff.verify.studies.ice_scenario import IceScenario, check_fits, load_ice_scenario

    designs = {"aff": load_design(args.aff), "npid": load_design(args.npid)}
    scenario = (load_ice_scenario(args.scenario, designs["aff"].vessel) if args.scenario
                else IceScenario())
    if args.segment_length is not None:
        length = _positive_number(args.segment_length, "--segment-length", "m")
        scenario = replace(scenario, segments=tuple((heading, length)
                                                    for heading, _ in scenario.segments))
        check_fits(scenario, "--segment-length")
    check_case_study_designs(designs, scenario.loop.sample_time)
    seeds = _whole_number(args.seeds, "--seeds", largest=1000)
    if seeds == 0:
        raise ConfigError("--seeds: expected at least 1")
    first = (_whole_number(args.first_seed, "--first-seed", largest=10 ** 9)
             if args.first_seed is not None else scenario.seed)
    scheduler, workers = _engine(args)
    if args.plot:
        prepare_output(args.plot, FIGURE_SUFFIXES)
    bar = ProgressBar(2 * seeds, "runs")
    report = run_case_study(designs, scenario, range(first, first + seeds), args.backend,
                            workers, progress=_progress,
                            on_run=lambda done, total, note: bar.update(done, note),
                            scheduler=scheduler)
    report["scenario"] = args.scenario or "default: Tables 5 and 7 in a 78 m x 10 m tank"
    _plot(args, report, lambda figures, path: figures.plot_ice_case_study(
        report, path, f"DP in ice, seed {first}: {designs['aff'].name} and "
        f"{designs['npid'].name}"))
    del report["series"]
    _emit(args, report, format_ice_case_study)
    return 0


def _c_computer(design, scenario, build_dir):
    """Export and build the design's C step for the scenario's sample time; load it."""
    from aff.verify.result_files import read_json
    from aff.verify.simulation.software_in_loop import CStepComputer, export_and_build

    if design.law_family.feedforward and scenario.motion_source != "observer":
        raise ConfigError(f"{design.name}: --backend c runs the exported DP computer, which "
                          "measures through the observer; the scenario's motion_source is "
                          f"{scenario.motion_source!r}")
    import tempfile

    with tempfile.TemporaryDirectory(prefix="aff-sil-") as scratch:
        directory = Path(build_dir) if build_dir else Path(scratch) / "export"
        _progress(f"exporting and compiling {design.name} (C, h = {scenario.sample_time:g} s) ...")
        report = export_and_build(design, scenario.sample_time, directory)
        computer = CStepComputer(report["library"], read_json(directory / "manifest.json"))
    return computer, {"backend": "c", "export_s": report["export_s"],
                      "compile_s": report["compile_s"], "operations": report["operations"]}


def export_command(args):
    """``aff export DESIGN --out DIR``."""
    from aff.design.export.c_code import check_name
    from aff.design.vessel.controllers import check_filter_step
    from aff.verify.certificates.recheck import check_certificate
    from aff.verify.reports import format_export_report
    from aff.verify.result_files import read_json
    from aff.verify.simulation.software_in_loop import export_and_build

    if args.name is not None:
        check_name(args.name)                # before any work
    if args.fmu and args.no_build:
        raise ConfigError("--fmu: the FMU holds the compiled step; it cannot be made with "
                          "--no-build")
    chosen = load_design(args.design)
    sample_time = _sample_time(args.sample_time)
    certificate = None
    if args.certificate:
        certificate = read_json(args.certificate)
        valid, reasons, _ = check_certificate(certificate, chosen)
        if not valid or not certificate.get("certified"):
            raise ConfigError(f"--certificate: {args.certificate} is not a valid certificate "
                              f"of {chosen.name}: {'; '.join(reasons) or 'not certified'}")
    if chosen.law_family.feedforward:
        check_filter_step(chosen, sample_time)
    _progress(f"exporting {chosen.name} to {args.out} ...")
    report = export_and_build(chosen, sample_time, Path(args.out), args.name, certificate,
                              build=not args.no_build, fmu=args.fmu)
    report["design"] = chosen.name
    _emit(args, report, format_export_report)
    return 0


def campaign_command(args):
    """``aff campaign FILE``."""
    from aff.verify.reports import format_campaign_summary
    from aff.verify.result_files import prepare_output
    from aff.verify.runtime import available_cores
    from aff.verify.studies.campaign import campaign_summary, run_campaign
    from aff.verify.studies.campaign_file import load_campaign
    from aff.verify.task_engine import task_client

    campaign = load_campaign(args.campaign)
    folder = Path(args.out) if args.out else Path("aff-out") / f"campaign-{campaign.name}"
    scheduler, workers = _engine(args)
    if args.plot:
        prepare_output(args.plot, FIGURE_SUFFIXES)
    with task_client(scheduler, workers or available_cores(), _progress) as client:
        rows = run_campaign(campaign, folder, resume=args.resume, progress=_progress,
                            client=client)
    summary = campaign_summary(campaign, rows)
    summary.update(folder=str(folder), table=str(folder / "runs.parquet"))
    _plot(args, summary, lambda figures, path: figures.plot_campaign_fronts(summary, path))
    if args.json:
        summary["runs"] = rows
    _emit(args, summary, format_campaign_summary)
    return 0 if summary["failed"] == 0 else 1


def export_plant_command(args):
    """``aff export-plant DESIGN --out DIR``."""
    from aff.design.export.c_code import check_name
    from aff.design.export.plant import check_vessel
    from aff.verify.reports import format_plant_export_report
    from aff.verify.simulation.scenario_file import load_scenario
    from aff.verify.simulation.software_in_loop import export_plant_fmu
    from aff.verify.simulation.vessel import Scenario

    if args.name is not None:
        check_name(args.name)                # before any work
    chosen = load_design(args.design)
    check_vessel(chosen.vessel)
    scenario = load_scenario(args.scenario, chosen.vessel) if args.scenario else Scenario()
    sample_time = _sample_time(args.sample_time)
    _progress(f"exporting the vessel of {chosen.name} with its thrusters to {args.out} ...")
    report = export_plant_fmu(chosen.vessel, scenario.thrusters, sample_time, scenario.substeps,
                              Path(args.out), args.name)
    report.update(design=chosen.name, vessel=chosen.vessel.name, sample_time=sample_time,
                  substeps=scenario.substeps)
    _emit(args, report, format_plant_export_report)
    return 0


def certify_command(args):
    """``aff certify DESIGN``."""
    from aff.verify.certificates.certificate import certify
    from aff.verify.reports import format_certificate
    from aff.verify.result_files import prepare_output

    chosen = load_design(args.design)
    if args.margins:
        return _margins(args, chosen)
    if args.out:
        prepare_output(args.out, ".json")
    sample_time = _sample_time(args.sample_time) if args.sampled else None
    document = certify(chosen, with_actuators=args.with_actuators, sample_time=sample_time,
                       progress=_progress)
    document["design_source"] = args.design
    return _report_certificate(args, document, format_certificate)


def _margins(args, design):
    """``aff certify DESIGN --margins``: the largest model errors that still certify, and the
    largest for which the loop is stable."""
    from aff.verify.certificates.margins import robustness_margins
    from aff.verify.reports import format_margins

    if args.out:
        raise ConfigError("--out: not with --margins (it writes no certificate)")
    if not design.law_family.feedforward and (args.with_actuators or args.sampled):
        option = "--sampled" if args.sampled else "--with-actuators"
        raise ConfigError(f"{option}: the {design.law} loop is analysed at rest in continuous "
                          "time with thrust as commanded; drop it for --margins")
    sample_time = _sample_time(args.sample_time) if args.sampled else None
    report = robustness_margins(design, args.with_actuators, sample_time, _progress)
    _emit(args, report, format_margins)
    held = report["certified"] or report["stability"]
    return 0 if held["mass"]["margin"] is not None else 1    # None: the model fails too


def _report_certificate(args, document, render):
    """Write a certified ``document`` to ``--out``, report it; the exit status (1: refused)."""
    from aff.verify.result_files import write_json

    if args.out and document["certified"]:
        write_json(args.out, document)
        document["out"] = args.out
    _emit(args, document, render)
    return 0 if document["certified"] else 1


def certify_system_command(args):
    """``aff certify-system FILE``: the LMIs on a polytopic system the user brings."""
    from aff.verify.certificates.polytope import certify_polytope, read_system_file
    from aff.verify.reports import format_system_certificate
    from aff.verify.result_files import prepare_output

    vertices, dt, name = read_system_file(args.system)
    if args.out:
        prepare_output(args.out, ".json")
    sample_time = _sample_time(args.sample_time) if args.sample_time is not None else dt
    _progress(f"certifying {name}: {len(vertices)} vertices, "
              + (f"discrete time, h = {sample_time:g} s" if sample_time else "continuous time")
              + " ...")
    document = certify_polytope(vertices, sample_time, name)
    return _report_certificate(args, document, format_system_certificate)


def formats_command(args):
    """``aff formats [KIND ...]``."""
    from aff.verify.formats import FORMATS, reference, reference_document

    unknown = [kind for kind in args.kinds if kind not in FORMATS]
    if unknown:
        raise ConfigError(f"formats: {unknown[0]!r}: not a kind of file; kinds: "
                          f"{', '.join(FORMATS)}")
    kinds = args.kinds or None
    if args.json:
        _print_json(reference_document(kinds))
    else:
        print(reference(kinds), end="")
    return 0


def check_certificate_command(args):
    """``aff check-certificate FILE``."""
    from aff.verify.certificates.recheck import check_certificate
    from aff.verify.reports import format_certificate_check
    from aff.verify.result_files import read_json

    document = read_json(args.certificate)
    source = document.get("design_source") if isinstance(document, dict) else None
    design_to_compare = None
    if source:
        try:
            design_to_compare = load_design(source)
        except ConfigError as error:
            _progress(f"note: the certified design is not available ({error}); "
                      "checking the stored matrices only")
    valid, reasons, margins = check_certificate(document, design_to_compare)
    report = {"valid": valid, "reasons": reasons, "margins": margins,
              "design_compared": design_to_compare is not None}
    _emit(args, report, lambda checked: format_certificate_check(checked, args.certificate))
    return 0 if valid else 1


def bench(args):
    """``aff bench``."""
    from aff.verify.bench import BENCH_SECTIONS, run_bench
    from aff.verify.reports import format_bench_report

    sections = BENCH_SECTIONS
    if args.only is not None:
        sections = [name.strip() for name in args.only.split(",")]
        unknown = [name for name in sections if name not in BENCH_SECTIONS]
        if unknown:
            raise ConfigError(f"--only: unknown section {', '.join(map(repr, unknown))}; "
                              f"sections: {', '.join(BENCH_SECTIONS)}")
    report = run_bench(_progress, sections, quick=args.quick)
    _emit(args, report, format_bench_report)
    return 0


def demo(args):
    """``aff demo``."""
    from aff.verify.demo import run_demo
    from aff.verify.reports import format_demo_summary
    from aff.verify.result_files import prepare_folder

    workers = _workers(args.workers)
    prepare_folder(args.out)
    summary = run_demo(args.out, _progress, workers)
    if args.json:
        _print_json(summary)
    else:
        print(format_demo_summary(summary))
    print(f"results written to {args.out}/", file=sys.stderr if args.json else sys.stdout)
    return 0


def _workers(text):
    """The value of --workers (None when not given): 1 to 256 processes."""
    workers = _whole_number(text, "--workers", largest=256) if text else None
    if workers == 0:
        raise ConfigError("--workers: expected at least 1")
    return workers


def _engine(args):
    """(scheduler, workers) of a study's --scheduler and --workers: one of them, or neither."""
    if args.scheduler is not None and not args.scheduler.strip():
        raise ConfigError("--scheduler: expected an address (tcp://host:8786), got nothing")
    if args.scheduler and args.workers:
        raise ConfigError("--workers: the scheduler's workers run the runs; give one of "
                          "--scheduler and --workers")
    return args.scheduler, _workers(args.workers)


def _add_engine_arguments(sub):
    """A study's --scheduler and --workers (``aff.verify.task_engine``)."""
    sub.add_argument("--scheduler", metavar="ADDRESS",
                     help="run on the workers of this Dask scheduler (tcp://host:8786, from "
                          "dask scheduler and dask worker, dask-jobqueue or dask-kubernetes)")
    sub.add_argument("--workers", metavar="N",
                     help="worker processes of a Dask LocalCluster on this machine (default: "
                          "its cores; 1: the runs one after another in this process)")


def _duration(text):
    """The value of --duration [s], above 0 and at most an hour."""
    duration = _positive_number(text, "--duration", "s")
    if duration > 3600.0:
        raise ConfigError(f"--duration: expected at most 3600 s, got {duration:g}")
    return duration


def _sample_time(text):
    """The value of --sample-time [s], in [1e-4, 1]."""
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"--sample-time: expected seconds, got {text!r}") from None
    if not 1e-4 <= value <= 1.0:
        raise ConfigError(f"--sample-time: expected 1e-4 s to 1 s, got {text}")
    return value


def _whole_number(text, option="--seeds", largest=100):
    """The value of a whole-number option, from 0 to ``largest``."""
    from aff.models.config import whole_number

    try:
        value = int(text)
    except ValueError:
        raise ConfigError(f"{option}: expected a whole number, got {text!r}") from None
    return whole_number(value, option, 0, largest)


def _positive_number(text, option, unit):
    """The value of an option that takes a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"{option}: expected a number in {unit}, got {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise ConfigError(f"{option}: expected a finite value > 0 {unit}, got {text}")
    return value


def _vessel_preset(name):
    """A vessel preset by name, for commands that need no design."""
    from aff.models.vessel.presets import PRESETS

    if name not in PRESETS:
        raise ConfigError(f"--vessel: unknown preset {name!r}; presets: "
                          f"{', '.join(sorted(PRESETS))}")
    return PRESETS[name]()


def _add_sample_time_argument(sub, what):
    sub.add_argument("--sample-time", default=str(SAMPLE_TIME), metavar="H",
                     help=f"{what} [s] (default: %(default)s, 50 Hz as in Section V)")


def _add_export_arguments(sub, default_name):
    """DESIGN, --out and --name of an export command; ``default_name`` says what NAME is
    without --name."""
    _add_design_argument(sub)
    sub.add_argument("--out", metavar="DIR", required=True,
                     help="folder to write (created; an earlier export there is replaced)")
    sub.add_argument("--name", metavar="NAME",
                     help=f"prefix of every file and C symbol (default: {default_name})")


def _add_design_argument(sub):
    sub.add_argument("design", metavar="DESIGN",
                     help=f"a shipped design ({', '.join(design_names())}) or a design TOML file")


class _Parser(argparse.ArgumentParser):
    """argparse with the workbench's errors: one line naming the problem, exit status 2.

    The subcommands' parsers are of this class too (argparse makes them of the parent's).
    """

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _add_certificate_outputs(sub):
    """``--json`` and ``--out FILE.json`` of a command that makes a certificate."""
    sub.add_argument("--json", action="store_true", help="print the certificate as JSON")
    sub.add_argument("--out", metavar="FILE.json",
                     help="write the certificate to FILE.json (only when certified)")


def _add_report_arguments(sub, report, figure):
    """``--json`` (print ``report`` as JSON) and ``--plot FILE`` (write ``figure`` as PNG, PDF or
    SVG, by the file's suffix)."""
    sub.add_argument("--json", action="store_true", help=f"print {report} as JSON")
    sub.add_argument("--plot", metavar="FILE",
                     help=f"write {figure} to FILE (PNG, PDF or SVG, by its suffix)")


def build_parser():
    """The argument parser of ``aff`` and all its subcommands."""
    parser = _Parser(
        prog="aff",
        description="Acceleration feedforward (AFF) design workbench for marine surface "
                    "vessels in dynamic positioning (Kjerstad & Skjetne, IEEE Access 2016).")
    parser.add_argument("--version", action=_VersionAction)
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sub = commands.add_parser("demo", help="run the whole pipeline on the built-in design",
                              description="Check the preset sensor suites, run the motivating "
                                          "example of Section I-A, compare ads-aff (measuring "
                                          "through its accelerometer observer) with ads-npid "
                                          "on the vessel, certify ads-aff with instant "
                                          "thrust, with thrust lag and as the sampled loop, "
                                          "export it as C and run that in the loop beside the "
                                          "Python run, and run both designs in the ice tank; "
                                          "write figures and JSON to OUT.")
    sub.add_argument("--out", default="aff-out", help="output folder (default: aff-out)")
    sub.add_argument("--workers", metavar="N",
                     help="worker processes for the stages (default: the cores available)")
    sub.add_argument("--json", action="store_true", help="print the summary as JSON")
    sub.set_defaults(handler=demo)

    sub = commands.add_parser(
        "design", help="derived gains, ISS constants and poles of a design",
        description="Validate a design and print its derived gains (K1, K2 of Propositions "
                    "1-2, or the nPID gains of the tuning rule), the analytic ISS constants "
                    "k, lambda, gamma of eqs. (38), (47)-(48), and the closed-loop poles at "
                    "r = 0. With --optimise, tune the design by COBYLA on its certified l2 "
                    "gain (a minute or two). Exit 0 tuned, certified and (unless --seeds 0) "
                    "better in simulation within [limits] max_heading_error, 1 otherwise, 2 "
                    "bad input.")
    _add_design_argument(sub)
    sub.add_argument("--json", action="store_true", help="print the report as JSON")
    sub.add_argument("--optimise", action="store_true",
                     help="tune the gains and mu to minimise the certified l2 gain from d' to "
                          "eta~ of the sampled loop with thrust lag, within the design's "
                          "[limits] (default: its own bandwidth and noise thrust); certify and "
                          "simulate the result against the start")
    sub.add_argument("--out", metavar="FILE.toml",
                     help="with --optimise: write the tuned design (only when it is accepted: "
                          "certified and, with --seeds, better within the limits)")
    sub.add_argument("--scenario", metavar="FILE.toml",
                     help="with --optimise: sample time, noise and loads (default: the "
                          "simulate defaults)")
    sub.add_argument("--seeds", default="3", metavar="N",
                     help="with --optimise: simulate start and tuned on seeds 0..N-1 "
                          "(default: 3; 0 skips the simulation)")
    sub.add_argument("--duration", metavar="SECONDS",
                     help="with --optimise: simulated time of each run [s] (default: the "
                          "scenario's, 200 s for the simulate defaults)")
    sub.set_defaults(handler=design)

    sub = commands.add_parser(
        "simulate", help="closed-loop simulation of a design with thrusters",
        description="Run a design's controller at 50 Hz on the 3-DOF vessel with thruster "
                    "dynamics, allocation and measurement noise, and report position, heading, "
                    "thrust and disturbance-estimation figures. The default scenario is 200 s "
                    "of ice-like impacts on a slowly varying load (seed 0).")
    _add_design_argument(sub)
    sub.add_argument("--scenario", metavar="FILE",
                     help="scenario TOML (duration, seed, setpoints, loads, noise, thrusters)")
    _add_report_arguments(sub, "the metrics", "errors and Delta vs d")
    sub.add_argument("--duration", metavar="SECONDS",
                     help="simulated time [s], replacing the scenario's (default 200 s)")
    sub.add_argument("--backend", choices=("python", "c"), default="python",
                     help="run the Python DP computer (default) or the exported C step, "
                          "compiled and called through ctypes (software in the loop)")
    sub.add_argument("--compare-python", action="store_true",
                     help="with --backend c: run the Python reference too and report "
                          "max_rel_difference (largest difference over the run / largest "
                          "magnitude, per signal)")
    sub.add_argument("--build-dir", metavar="DIR",
                     help="with --backend c: keep the export and its build in DIR "
                          "(default: a temporary folder)")
    sub.set_defaults(handler=simulate)

    sub = commands.add_parser(
        "export", help="generate the DP computer step as C (CasADi) with a wrapper",
        description="Generate one sample of the design's DP computer (observer, nominal law, "
                    "rejection filter, thrust allocation, lost-signal handling) as C with "
                    "CasADi's code generator, plus a wrapper (NAME_init, NAME_update), an "
                    "example, a self test, a Makefile, CMakeLists.txt, manifest.json and a "
                    "README, then compile it with -std=c99 -Wall -Wextra -Werror -pedantic "
                    "and run the self test. Exit 0 done, 1 the compiler or self test "
                    "failed, 2 bad input.")
    _add_export_arguments(sub, "the design's name with - as _")
    _add_sample_time_argument(sub, "controller sample time the step is generated for")
    sub.add_argument("--certificate", metavar="FILE.json",
                     help="a certificate of this design (aff certify --out); it is re-checked "
                          "and its figures go into manifest.json")
    sub.add_argument("--no-build", action="store_true",
                     help="write the files only; do not compile or run the self test")
    sub.add_argument("--fmu", action="store_true",
                     help="also write NAME.fmu: an FMI 2.0 co-simulation FMU of the same step "
                          "(needs fmpy, for the FMI headers: pip install 'aff[fmu]')")
    sub.add_argument("--json", action="store_true", help="print the report as JSON")
    sub.set_defaults(handler=export_command)

    sub = commands.add_parser(
        "campaign", help="a study: designs and their gain grids x scenarios x seeds",
        description="Run every run of a campaign file (aff formats campaign): each design "
                    "variant of its grids or samples in each scenario (a vessel scenario or "
                    "the ice tank) with each seed, on the Python reference or the generated "
                    "C, as Dask tasks on the local cores or a scheduler's workers. Each run's "
                    "row (its swept values, figures of merit and provenance, or its error) "
                    "goes into runs.jsonl in the output folder as it finishes, and the table "
                    "runs.parquet is written at the end; the summary gives each design's "
                    "medians and spread over the seeds and each family's Pareto fronts of "
                    "RMS position error against thrust cost (mean |tau|, thrust variation). "
                    "Exit 0 every run done, 1 some failed (they are rows with their error), "
                    "2 bad input.")
    sub.add_argument("campaign", metavar="CAMPAIGN",
                     help="a shipped campaign (smoke, aff-vs-npid-ice, mismatch-corners) or a "
                          "campaign TOML file")
    sub.add_argument("--out", metavar="DIR",
                     help="folder of the journal and the table (default: "
                          "aff-out/campaign-NAME)")
    sub.add_argument("--resume", action="store_true",
                     help="continue the campaign whose journal --out holds: only the runs it "
                          "lacks are run")
    _add_engine_arguments(sub)
    _add_report_arguments(sub, "the summary and every row (runs)",
                          "the Pareto fronts with the seeds' spread")
    sub.set_defaults(handler=campaign_command)

    sub = commands.add_parser(
        "export-plant", help="the vessel with its thrusters as an FMU, for any FMI master",
        description="Generate the design's vessel with its thrusters (the 3-DOF model of eq. "
                    "(18), first-order thrust, slew-limited azimuths, the load on the hull as "
                    "an input) as C with CasADi's code generator and pack it as an FMI 2.0 "
                    "co-simulation FMU, NAME.fmu, built with -std=c99 -Wall -Wextra -Werror "
                    "-pedantic: to run a DP controller of your own against this plant, or "
                    "aff export --fmu's against it. Needs fmpy (its FMI headers): pip install "
                    "'aff[fmu]'. Exit 0 done, 1 the compiler failed, 2 bad input.")
    _add_export_arguments(sub, "the vessel's name and _plant")
    _add_sample_time_argument(sub, "the FMU's sample, its smallest communication step")
    sub.add_argument("--scenario", metavar="FILE.toml",
                     help="take the thrusters' dynamics ([thrusters]) and the RK4 substeps "
                          "from this scenario (default: the default scenario's)")
    sub.add_argument("--json", action="store_true", help="print the report as JSON")
    sub.set_defaults(handler=export_plant_command)

    sub = commands.add_parser(
        "certify", help="LMI certificate: decay rate, ISS and L2 gains",
        description="Certify a Prop. 1/2 design with LMIs (Clarabel, SCS as fallback) "
                    "over the yaw-rate envelope |r| <= r_max of its closed-loop error system "
                    "(vertices r = +-r_max; with --sampled or --with-actuators also r = 0, and "
                    "a check at 201 rates between the vertices for --sampled; with the "
                    "design's [uncertainty] box at every corner of it, and a check on a grid "
                    "of its plants): the decay rate, "
                    "the ultimate-bound (ISS) gain and the L2 gain from eps and from d' to the "
                    "tracking error, side by side with the analytic k, lambda, gamma. "
                    "Exit 0 certified, 1 not certifiable (with the reason), 2 bad input.")
    _add_design_argument(sub)
    _add_certificate_outputs(sub)
    sub.add_argument("--with-actuators", action="store_true",
                     help="certify the loop with first-order thrusters (the design's "
                          "[actuators] time_constant, 0.3 s by default); if it fails, report "
                          "the largest gain scaling that certifies")
    sub.add_argument("--sampled", action="store_true",
                     help="certify the sampled loop the controller runs (discrete-time LMIs at "
                          "the sample time, acceleration one sample late; direct and CLF "
                          "filters); if it fails, report the largest gain scaling that certifies")
    _add_sample_time_argument(sub, "controller sample time for --sampled")
    sub.add_argument("--margins", action="store_true",
                     help="instead: the largest relative error of the plant's mass, of its "
                          "damping, and of both, for which the certificate still holds "
                          "(a bisection on the [uncertainty] box, about 20 certificates; "
                          "with --with-actuators and --sampled, of that loop), and for which "
                          "the loop is stable on a grid of the box (the nPID's at rest, its "
                          "only margins)")
    sub.set_defaults(handler=certify_command)

    sub = commands.add_parser(
        "certify-system", help="LMI certificate of a polytopic system of your own",
        description="Certify a polytopic LTI family x' = A_i x + B_i w, y = C x (discrete "
                    "with dt) given by its vertices in a JSON file (A: a list of matrices, B: "
                    "one or one per vertex, C, optional dt and name) or an .npz archive (arrays "
                    "A, B, C, dt): the decay rate, the ultimate-bound (ISS) gain and the L2 "
                    "gain from w to y, each with one Lyapunov function for the whole convex "
                    "hull, in a certificate check-certificate re-checks. Exit 0 certified, 1 "
                    "not certifiable (with the reason), 2 bad input.")
    sub.add_argument("system", metavar="FILE", help="the vertices: FILE.json or FILE.npz")
    sub.add_argument("--sample-time", metavar="H",
                     help="the vertices are discrete-time with this sample time [s] (default: "
                          "the file's dt, else continuous time)")
    _add_certificate_outputs(sub)
    sub.set_defaults(handler=certify_system_command)

    sub = commands.add_parser(
        "check-certificate", help="re-check a certificate with numpy alone",
        description="Re-check every inequality of a certificate with numpy (no solver): each "
                    "P positive definite and each LMI block negative definite by a margin, the "
                    "stated figures consistent with them, and, when the design can be loaded, "
                    "the stored matrices equal to the design's. Exit 0 valid, 1 invalid.")
    sub.add_argument("certificate", metavar="FILE.json", help="a certificate from aff certify")
    sub.add_argument("--json", action="store_true", help="print the verdict as JSON")
    sub.set_defaults(handler=check_certificate_command)

    sub = commands.add_parser(
        "formats", help="the reference of every input file",
        description="Print every key of the input files the workbench reads (design, suite, "
                    "placement, scenario, ice scenario, motion log, disturbance series, "
                    "certificate, system), with its type, unit, default, allowed values and "
                    "meaning, as Markdown (docs/input-files.md is this output). Name kinds to "
                    "print only those; quote a kind of two words.")
    sub.add_argument("kinds", nargs="*", metavar="KIND",
                     help="kinds of file (default: all)")
    sub.add_argument("--json", action="store_true", help="print the formats as JSON")
    sub.set_defaults(handler=formats_command)

    sub = commands.add_parser("bench", help="speed figures, as ratios within one run",
                              description="Time the workbench in one run, so that the ratios "
                                          "of its figures mean something: simulation (Python "
                                          "and generated C, open water and ice tank), each "
                                          "certificate with its solver calls, placement, the "
                                          "observer, the exported C step, the start-up of the "
                                          "commands that need no solver, and the optimiser. "
                                          "One to two minutes.")
    sub.add_argument("--json", action="store_true", help="print the figures as JSON")
    sub.add_argument("--quick", action="store_true",
                     help="shorter runs (5 s simulated, a 60 s ice tank, one start-up run per "
                          "command, 10 optimiser evaluations): checks that the bench works; its "
                          "figures are noisier")
    sub.add_argument("--only", metavar="SECTION[,SECTION...]",
                     help="measure only these sections: simulate, certificates, placement, "
                          "observer, export, startup, optimise (default: all)")
    sub.set_defaults(handler=bench)

    sensors = commands.add_parser("sensors", help="accelerometer suites",
                                  description="Work with accelerometer suites.")
    sensor_commands = sensors.add_subparsers(dest="sensors_command", required=True,
                                             metavar="COMMAND")
    sub = sensor_commands.add_parser(
        "check", help="rank, conditioning and noise gains of a suite",
        description="Assess how well a suite resolves (a_co, alpha, omega_bar), eqs. (27)-(29): "
                    "rank and singular values of G(l_c), condition number, |eig(G^-1)| (the "
                    "test of Section III-B), the noise gain of each estimated quantity and the "
                    "enclosed volume. Exit 0 usable, 1 singular, 2 bad input.")
    sub.add_argument("suite", metavar="SUITE",
                     help=f"a preset ({', '.join(preset_names())}) or a suite TOML file")
    _add_report_arguments(sub, "the report", "top and side views")
    sub.set_defaults(handler=sensors_check)
    sub = sensor_commands.add_parser(
        "place", help="optimal accelerometer placement (IPOPT, several starts)",
        description="Place N triaxial accelerometers in their mounting regions, at least "
                    "min_spacing apart, to minimise an A-optimal (weighted variance of the "
                    "estimated z), D-optimal or condition-number criterion of G(l_c), eq. (28), "
                    "optionally the worst over the loss of any one sensor; compare with 1000 "
                    "random feasible placements and a baseline suite. Exit 0 placed (not worse "
                    "than the random ones), 1 failed, 2 bad input.")
    sub.add_argument("problem", metavar="PROBLEM",
                     help="a shipped problem (ads-hull) or a placement TOML file")
    _add_report_arguments(sub, "the result", "top and side views with the regions")
    sub.set_defaults(handler=sensors_place)

    sub = commands.add_parser(
        "estimate", help="open-loop load estimate (68) from a log",
        description="Estimate the external load in the body frame from a CSV log of "
                    "accelerations (or accelerometer readings near CO), the gyro rate and the "
                    "measured thrust, by the filter (68) of Section V-B, and compare it with "
                    "the actuation (and with the true load of a synthetic log). The log "
                    "format is in the README. Exit 0 done, 2 bad input.")
    sub.add_argument("log", metavar="LOG.csv", help="the log (header 'name [unit]' per column)")
    sub.add_argument("--vessel", default="ads", help="vessel preset for M (default: ads)")
    sub.add_argument("--mu", default="1.0", help="filter gain [1/s] (default: 1, as in V-B)")
    sub.add_argument("--gaps", choices=("error", "hold"), default="error",
                     help="a row with an empty or non-finite cell: an error (default), or "
                          "dropped and held across")
    _add_report_arguments(sub, "the report", "the Figure 8 style plot")
    sub.set_defaults(handler=estimate)

    sub = commands.add_parser(
        "make-log", help="write a synthetic log with a known load",
        description="Simulate the model-scale ADS held by ads-npid in the ice-like load and "
                    "write the log aff estimate reads, with sensor errors (accelerometer noise "
                    "and bias, gyro noise, load-cell noise) and the true load (d_x, d_y, d_n).")
    sub.add_argument("out", metavar="OUT.csv", help="where to write the log")
    sub.add_argument("--duration", default="120", help="simulated time [s] (default: 120)")
    sub.add_argument("--seed", default="0", help="seed of the load and the errors (default: 0)")
    sub.set_defaults(handler=make_log)

    sub = commands.add_parser(
        "faults", help="the single-failure table: every sensor x every fault kind",
        description="Run the design in the default scenario without a fault and once per "
                    "single sensor failure: every sensor its DP computer reads (each "
                    "accelerometer, each gyro, each compass, each position reference) with each "
                    "fault kind (dropout, stuck, bias, drift, noise, spike; a 50 m jump of the "
                    "position reference), sized from the noise model, from 20 s on. Reports "
                    "per run when the DP computer flagged it and the largest position and "
                    "heading errors from then on, PASS or FAIL against the design's [footprint] "
                    "(default: twice the fault-free errors plus 2 cm and 0.5 deg). Runs are "
                    "Dask tasks, on the local cores or a scheduler's workers. Exit 0 every "
                    "single failure within the footprint, 1 not, 2 bad input.")
    _add_design_argument(sub)
    sub.add_argument("--backend", choices=("python", "c"), default="python",
                     help="DP computer: the Python reference (default) or the generated C step")
    sub.add_argument("--duration", metavar="S",
                     help="length of each run [s] (default: 60)")
    _add_engine_arguments(sub)
    sub.add_argument("--references", metavar="N", default="3",
                     help="position references of the scenario, 1 to 3 (default: 3, as DP "
                          "class 2/3 vessels run; each one gets every fault)")
    sub.add_argument("--compasses", metavar="N", default="3",
                     help="compasses of the scenario, 1 to 3 (default: 3, as DP class 2/3 "
                          "vessels carry; each one gets every fault)")
    sub.add_argument("--gyros", metavar="N", default="3",
                     help="rate gyros of the scenario (AFF designs), 1 to 3 (default: 3; each "
                          "one gets every fault)")
    _add_report_arguments(sub, "the table", "one panel per fault kind")
    sub.set_defaults(handler=faults)

    cases = commands.add_parser("case-study", help="the paper's case studies",
                                description="The case studies of Section V.")
    case_commands = cases.add_subparsers(dest="case_command", required=True, metavar="CASE")
    sub = case_commands.add_parser(
        "ice", help="DP in managed ice: AFF against the ice-adapted nPID (Section V-C)",
        description="Hold the model-scale ADS in a 2-D numerical ice tank (Chipmunk rigid "
                    "floes, Table 7 ice drifting at 0.047 m/s, the Table 5 headings 0, 5 and "
                    "10 deg for 17 m of ice each) with the AFF design and with the ice-adapted "
                    "nPID, on the same ice field and sensor noise for each seed, through the "
                    "generated C DP computers. Reports per seed and as medians [min, max]: "
                    "position and heading errors, thrust, the ice load, and how Delta tracks "
                    "the load low-passed at the filter bandwidth. Runs are Dask tasks, on "
                    "the local cores or a scheduler's workers. Exit 0 done, 1 a run failed, "
                    "2 bad input.")
    sub.add_argument("--seeds", default="8", metavar="N",
                     help="number of ice fields (default: %(default)s)")
    sub.add_argument("--first-seed", metavar="S",
                     help="seed of the first field (default: the scenario's seed, 0)")
    sub.add_argument("--scenario", metavar="FILE.toml",
                     help="tank, ice, hull, segments and noise (see "
                          "verify/studies/ice_scenario.py; default: the paper's case)")
    sub.add_argument("--segment-length", metavar="M",
                     help="metres of ice per heading setpoint (default: the scenario's, 17 m "
                          "as in Table 5; 1 m makes a run of about a minute)")
    sub.add_argument("--aff", default="ads-aff", metavar="DESIGN",
                     help="the AFF design (default: %(default)s)")
    sub.add_argument("--npid", default="ads-npid", metavar="DESIGN",
                     help="the nPID baseline (default: %(default)s)")
    sub.add_argument("--backend", choices=("c", "python"), default="c",
                     help="DP computers: the generated C steps (default) or the Python "
                          "references")
    _add_engine_arguments(sub)
    _add_report_arguments(sub, "the report", "Figure 10's panels for the first seed")
    sub.set_defaults(handler=case_study_ice)

    examples = commands.add_parser("example", help="examples from the paper",
                                   description="Examples from the paper.")
    example_commands = examples.add_subparsers(dest="example_command", required=True,
                                               metavar="EXAMPLE")
    sub = example_commands.add_parser(
        "scalar", help="the motivating example (Section I-A, Figure 2)",
        description="Run direct AFF (high/low delay), filtered AFF (high/low mu) and PID "
                    "(low/high integral gain) on the scalar plant x'' + x'^3 = u + d(t), eq. (1), "
                    "with k = (2, 5), from rest at x = 0.")
    _add_report_arguments(sub, "the results", "the Figure 2 style plot")
    sub.add_argument("--disturbance", metavar="FILE.csv",
                     help="use d(t) from a CSV of t [s], d [N] rows (header optional, "
                          "and its units honoured, e.g. 't [min],d [kN]'; "
                          "linearly interpolated; its time span is simulated) instead of the "
                          f"default profile of increasing severity over {SEVERITY_DURATION:g} s: "
                          f"{describe_profile()}")
    sub.set_defaults(handler=example_scalar)
    return parser


INTERNAL_ERROR = 3
"""The exit status of a command that met an unexpected exception: a bug in aff, not a verdict."""

OUTPUT_CLOSED = 141
"""The exit status when the reader of the output stops early (128 + SIGPIPE, as a shell
reports a process the signal ended); nothing more is printed."""

TRACEBACK_VARIABLE = "AFF_TRACEBACK"
"""Set (to anything but empty) in the environment, an unexpected exception propagates."""


def internal_error_line(error):
    """The one line an unexpected exception becomes (at most 300 characters of its message)."""
    message = " ".join(str(error).split())
    message = message if len(message) <= 300 else message[:297] + "..."
    return (f"aff: internal error: {type(error).__name__}: {message} (a bug in aff: please "
            f"report it with the command line; {TRACEBACK_VARIABLE}=1 shows the traceback)")


def main(argv=None):
    """Entry point of the ``aff`` console script; returns the exit status.

    0 success; 1 a result that failed (not certified, singular, a failed
    simulation or build, a table with a failure); 2 bad input; 3 an internal
    error (an exception aff did not expect), so that a script can tell a crash
    from a verdict; 130 interrupted; 141 (``OUTPUT_CLOSED``) the reader of its
    output stopped reading, as the shell reports a process ended by SIGPIPE.
    """
    single_threaded_blas()
    args = build_parser().parse_args(argv)
    try:
        status = args.handler(args)
        sys.stdout.flush()                   # a reader gone shows here, not at exit
        return status
    except AffError as error:            # bad input: exit 2; a failed result: exit 1
        print(f"aff: {error.verdict}: {error}", file=sys.stderr)
        return error.exit_status
    except BrokenPipeError:              # whoever read the output stopped (aff ... | head):
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no error at exit
        return OUTPUT_CLOSED
    except OSError as error:
        print(f"aff: error: {error.filename or ''}: {error.strerror or error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("aff: interrupted", file=sys.stderr)
        return 130
    except Exception as error:           # the last resort: one line, exit 3
        if os.environ.get(TRACEBACK_VARIABLE):
            raise
        print(internal_error_line(error), file=sys.stderr)
        return INTERNAL_ERROR


if __name__ == "__main__":
    sys.exit(main())
