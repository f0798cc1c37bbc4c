"""``aff demo``: the whole pipeline on the built-in default design.

The sensor check of every preset suite (models -> design), the motivating
example of Section I-A, the AFF design against the nPID baseline on the
vessel with thrusters, the LMI certificates of the AFF design (instant
thrust, thrust lag, and the sampled loop with the lag), and its export as C:
generated, compiled, self-tested and run in the loop against the plant, side
by side with the Python run, and a short run of both designs in the
numerical ice tank of Section V-C (models -> design -> verify). Each stage writes
its figures and JSON into one folder, and ``summary.json`` collects all.
"""

from pathlib import Path

from aff.design.design_file import load_design
from aff.models.sensors.suites import load_suite, preset_names
from aff.verify.certificates.certificate import certify
from aff.verify.figures import (plot_ice_case_study, plot_scalar_example, plot_suite,
                                plot_vessel_runs)
from aff.verify.reports import suite_report
from aff.verify.result_files import atomic_path, read_json, write_json
from aff.verify.simulation.scenario_file import step_and_impulse_scenario
from aff.verify.simulation.software_in_loop import CStepComputer, compare_runs, export_and_build
from aff.verify.simulation.vessel import run_metrics, simulate_design
from aff.verify.studies.ice_case_study import run_case_study
from aff.verify.studies.ice_scenario import IceScenario
from aff.verify.studies.scalar_example import run_example, summarize

DEMO_ICE_SEGMENTS = ((0.0, 1.0), (5.0, 1.0), (10.0, 1.0))
"""The demo's ice run: the Table 5 headings, 1 m of ice each (about 64 s)."""


def run_demo(out_dir, progress=print):
    """Run every stage and write its results to ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
        Output folder, created if missing.
    progress : callable
        Receives one line per stage as it starts.

    Returns
    -------
    dict
        The summary document, as written to ``summary.json``.
    """
    out = Path(out_dir)
    presets = preset_names()
    progress(f"[1/6] sensor suites: checking the presets {', '.join(presets)}")
    sensors = {name: suite_report(load_suite(name)) for name in presets}
    files = []
    for name, report in sensors.items():
        with atomic_path(out / f"sensors_{name}.png") as temporary:
            plot_suite(report, temporary)
        files.append(f"sensors_{name}.png")
    write_json(out / "sensors.json", sensors)

    run = run_example(progress=lambda line: progress(f"[2/6] motivating example: {line}"))
    example = summarize(run)
    with atomic_path(out / "scalar_example.png") as temporary:
        plot_scalar_example(run, temporary)
    write_json(out / "scalar_example.json", example)

    designs = [load_design(name) for name in ("ads-aff", "ads-npid")]
    scenario = step_and_impulse_scenario(designs[0].vessel)
    runs = {}
    for design in designs:
        progress(f"[3/6] vessel: {design.name} on a step and ice impacts, "
                 f"{scenario.duration:g} s at 50 Hz")
        runs[design.name] = simulate_design(design, scenario)
    comparison = {name: run_metrics(run) for name, run in runs.items()}
    with atomic_path(out / "vessel_comparison.png") as temporary:
        plot_vessel_runs(runs, temporary, "AFF (Prop. 2 + direct filter) against the "
                         "ice-adapted nPID: step at 20 s and ice impacts")
    write_json(out / "vessel_comparison.json", comparison)

    progress("[4/6] certificate: ads-aff by LMIs, without and with its thruster lag, and "
             f"sampled at {scenario.sample_time:g} s with the lag")
    certificates = {"instant_thrust": certify(designs[0]),
                    "with_actuators": certify(designs[0], with_actuators=True),
                    "sampled_with_actuators": certify(designs[0], with_actuators=True,
                                                      sample_time=scenario.sample_time)}
    write_json(out / "ads-aff-certificate.json", certificates["instant_thrust"])
    certified = {kind: {key: document.get(key) for key in
                        ("certified", "reason", "decay_rate", "iss_gain", "l2_gain", "analytic")}
                 for kind, document in certificates.items()}

    progress("[5/6] C export: ads-aff generated, compiled and self-tested, then run in the "
             "loop against the plant and compared with the Python run")
    sampled = certificates["sampled_with_actuators"]
    export = export_and_build(designs[0], scenario.sample_time, out / "c-export",
                              certificate=sampled if sampled["certified"] else None)
    manifest = read_json(out / "c-export" / "manifest.json")
    c_run = simulate_design(designs[0], scenario,
                            computer=CStepComputer(export["library"], manifest))
    software_in_the_loop = {**{key: export[key] for key in
                               ("name", "export_s", "compile_s", "operations", "selftest")},
                            **compare_runs(c_run, runs["ads-aff"]),
                            "metrics": run_metrics(c_run)}
    write_json(out / "software_in_the_loop.json", software_in_the_loop)

    ice = IceScenario(segments=DEMO_ICE_SEGMENTS)
    progress(f"[6/6] DP in ice: ads-aff and ads-npid (generated C) in the numerical ice tank, "
             f"seed 0, {ice.duration:.0f} s (1 m of ice per heading; aff case-study ice runs "
             "the paper's 17 m)")
    ice_report = run_case_study(dict(zip(("aff", "npid"), designs)), ice, [0],
                                progress=lambda line: progress(f"[6/6] {line}"),
                                builds={"aff": {"library": export["library"],
                                                "manifest": manifest}})
    with atomic_path(out / "ice_case_study.png") as temporary:
        plot_ice_case_study(ice_report, temporary, "DP in ice (short run, seed 0): ads-aff "
                            "and ads-npid")
    del ice_report["series"]
    write_json(out / "ice_case_study.json", ice_report)

    summary = {"sensors": sensors, "scalar_example": example, "vessel_comparison": comparison,
               "certificate": certified, "software_in_the_loop": software_in_the_loop,
               "ice_case_study": {label: ice_report[label]["per_seed"][0]
                                  for label in ("aff", "npid")},
               "files": files + ["sensors.json", "scalar_example.json", "scalar_example.png",
                                 "vessel_comparison.json", "vessel_comparison.png",
                                 "ads-aff-certificate.json", "software_in_the_loop.json",
                                 "c-export", "ice_case_study.json", "ice_case_study.png"]}
    write_json(out / "summary.json", summary)
    return summary
