"""The ``aff`` command line: parses arguments and hands each command to its module.

Exit status: 0 success, 1 a result that fails its purpose (a singular sensor
suite), 2 bad input or an output that cannot be written
(one line on stderr, no traceback).
"""

import argparse
import json
import sys
import time

from design.design_file import design_names, load_design
from models.config import ConfigError
from models.disturbances import SEVERITY_DURATION, describe_profile, read_disturbance_csv
from models.sensor_suites import load_suite, preset_names
from verify.bench import run_bench
from verify.demo import run_demo
from verify.files import atomic_path, prepare_folder, prepare_output
from verify.figures import plot_scalar_example, plot_suite, plot_vessel_runs
from verify.reports import (design_report, format_comparison, format_design_report,
                            format_example_summary, format_run_report, format_suite_report,
                            suite_report)
from verify.scenario_file import load_scenario
from verify.vessel_simulation import Scenario, run_metrics, simulate_design
from verify.scalar_example import run_example, summarize


def _print_json(document):
    print(json.dumps(document, indent=2, allow_nan=False))


def _emit(args, report, render):
    """Print ``report`` as JSON with --json, else as ``render(report)`` (and the plot path)."""
    if args.json:
        _print_json(report)
        return
    print(render(report))
    if getattr(args, "plot", None):
        print(f"figure: {args.plot}")


def _progress(line):
    print(line, file=sys.stderr, flush=True)


def sensors_check(args):
    """``aff sensors check SUITE``."""
    if args.plot:
        prepare_output(args.plot, ".png")
    report = suite_report(load_suite(args.suite))
    if args.plot:
        with atomic_path(args.plot) as temporary:
            plot_suite(report, temporary)
        report["plot"] = args.plot
    _emit(args, report, format_suite_report)
    return 1 if report["singular"] else 0


def example_scalar(args):
    """``aff example scalar``."""
    if args.disturbance:
        disturbance = read_disturbance_csv(args.disturbance)
        source = args.disturbance
    else:
        disturbance, source = None, "default"
    if args.plot:
        prepare_output(args.plot, ".png")
    run = run_example(disturbance, source, progress=_progress)
    summary = summarize(run)
    if args.plot:
        with atomic_path(args.plot) as temporary:
            plot_scalar_example(run, temporary)
        summary["plot"] = args.plot
    _emit(args, summary, format_example_summary)
    return 0


def design(args):
    """``aff design DESIGN``."""
    _emit(args, design_report(load_design(args.design)), format_design_report)
    return 0


def simulate(args):
    """``aff simulate DESIGN``."""
    chosen = load_design(args.design)
    if args.plot:
        prepare_output(args.plot, ".png")
    scenario = (load_scenario(args.scenario, chosen.vessel) if args.scenario
                else Scenario())
    _progress(f"simulating {chosen.name} for {scenario.duration:g} s at "
              f"{1.0 / scenario.sample_time:g} Hz ...")
    started = time.perf_counter()
    run = simulate_design(chosen, scenario)
    wall = time.perf_counter() - started
    report = {"design": chosen.name, "digest": chosen.digest, "law": chosen.law,
              "scenario": args.scenario or "default (ice-like impacts on a varying mean)",
              "duration": scenario.duration, "seed": scenario.seed, **run_metrics(run),
              "real_time_factor": scenario.duration / wall}
    if args.plot:
        with atomic_path(args.plot) as temporary:
            plot_vessel_runs({chosen.name: run}, temporary,
                             f"{chosen.name} on {report['scenario']}")
        report["plot"] = args.plot
    _emit(args, report, format_run_report)
    return 0


def bench(args):
    """``aff bench``."""
    report = run_bench(_progress)
    if args.json:
        _print_json(report)
    else:
        for name, factor in report["simulate_real_time_factor"].items():
            print(f"aff simulate {name}: {factor:.3g} simulated s per wall s")
        print(f"AFF run / nPID run wall time: {report['aff_over_npid_cost']:.3g}")
    return 0


def demo(args):
    """``aff demo``."""
    prepare_folder(args.out)
    summary = run_demo(args.out, _progress)
    if args.json:
        _print_json(summary)
    else:
        for name, report in summary["sensors"].items():
            state = "SINGULAR" if report["singular"] else (
                f"usable, condition number {report['condition_number']:.3g}")
            print(f"sensor suite {name}: {state}")
        print(format_example_summary(summary["scalar_example"]))
        print(format_comparison(summary["vessel_comparison"]))
    print(f"results written to {args.out}/", file=sys.stderr if args.json else sys.stdout)
    return 0


def build_parser():
    """The argument parser of ``aff`` and all its subcommands."""
    parser = argparse.ArgumentParser(
        prog="aff",
        description="Acceleration feedforward (AFF) design workbench for marine surface "
                    "vessels in dynamic positioning (Kjerstad & Skjetne, IEEE Access 2016).")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sub = commands.add_parser("demo", help="run the whole pipeline on the built-in design",
                              description="Check the preset sensor suites and run the "
                                          "motivating example; write figures and JSON to OUT.")
    sub.add_argument("--out", default="aff-out", help="output folder (default: aff-out)")
    sub.add_argument("--json", action="store_true", help="print the summary as JSON")
    sub.set_defaults(handler=demo)

    sub = commands.add_parser(
        "design", help="derived gains, ISS constants and poles of a design",
        description="Validate a design and print its derived gains (K1, K2 of Propositions "
                    "1-2, or the nPID gains of the tuning rule), the analytic ISS constants "
                    "k, lambda, gamma of eqs. (38), (47)-(48), and the closed-loop poles at "
                    "r = 0.")
    sub.add_argument("design", metavar="DESIGN",
                     help=f"a shipped design ({', '.join(design_names())}) or a design TOML file")
    sub.add_argument("--json", action="store_true", help="print the report as JSON")
    sub.set_defaults(handler=design)

    sub = commands.add_parser(
        "simulate", help="closed-loop simulation of a design with thrusters",
        description="Run a design's controller at 50 Hz on the 3-DOF vessel with thruster "
                    "dynamics, allocation and measurement noise, and report position, heading, "
                    "thrust and disturbance-estimation figures. The default scenario is 200 s "
                    "of ice-like impacts on a slowly varying load (seed 0).")
    sub.add_argument("design", metavar="DESIGN",
                     help=f"a shipped design ({', '.join(design_names())}) or a design TOML file")
    sub.add_argument("--scenario", metavar="FILE",
                     help="scenario TOML (duration, seed, setpoints, loads, noise, thrusters)")
    sub.add_argument("--json", action="store_true", help="print the metrics as JSON")
    sub.add_argument("--plot", metavar="FILE", help="write errors and Delta vs d (PNG) to FILE")
    sub.set_defaults(handler=simulate)

    sub = commands.add_parser("bench", help="speed figures, as ratios within one run",
                              description="Time the closed-loop simulation of the shipped "
                                          "designs in one run and report simulated seconds per "
                                          "wall-clock second and their ratio.")
    sub.add_argument("--json", action="store_true", help="print the figures as JSON")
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
    sub.add_argument("--json", action="store_true", help="print the report as JSON")
    sub.add_argument("--plot", metavar="FILE", help="write top and side views (PNG) to FILE")
    sub.set_defaults(handler=sensors_check)

    examples = commands.add_parser("example", help="examples from the paper",
                                   description="Examples from the paper.")
    example_commands = examples.add_subparsers(dest="example_command", required=True,
                                               metavar="EXAMPLE")
    sub = example_commands.add_parser(
        "scalar", help="the motivating example (Section I-A, Figure 2)",
        description="Run direct AFF (high/low delay), filtered AFF (high/low mu) and PID "
                    "(low/high integral gain) on the scalar plant x'' + x'^3 = u + d(t), eq. (1), "
                    "with k = (2, 5), from rest at x = 0.")
    sub.add_argument("--json", action="store_true", help="print the results as JSON")
    sub.add_argument("--plot", metavar="FILE", help="write the Figure 2 style plot (PNG) to FILE")
    sub.add_argument("--disturbance", metavar="FILE.csv",
                     help="use d(t) from a CSV of t [s], d [N] rows (header optional; "
                          "linearly interpolated; its time span is simulated) instead of the "
                          f"default profile of increasing severity over {SEVERITY_DURATION:g} s: "
                          f"{describe_profile()}")
    sub.set_defaults(handler=example_scalar)
    return parser


def main(argv=None):
    """Entry point of the ``aff`` console script; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return args.handler(args)
    except ConfigError as error:
        print(f"aff: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"aff: error: {error.filename or ''}: {error.strerror or error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
