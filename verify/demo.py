"""``aff demo``: the whole pipeline on the built-in default design.

The sensor check of every preset suite (models -> design), the motivating
example of Section I-A, the AFF design against the nPID baseline on the
vessel with thrusters, the LMI certificates of the AFF design (instant
thrust, thrust lag, and the sampled loop with the lag), and its export as C:
generated, compiled, self-tested and run in the loop against the plant, side
by side with the Python run, and a short run of both designs in the
numerical ice tank of Section V-C (models -> design -> verify). Each stage writes
its figures and JSON into one folder, and ``summary.json`` collects all, with
the provenance of the run (``aff.verify.provenance``: the sources and library
versions that made it).

The stages are independent but for the last two (the loop with the C step
needs the export and the Python run; the ice tank both exports), so they go
to a pool of worker processes: on two cores the demo takes about four fifths
of the time it takes with one worker (50 s against 63 s).
"""

import tempfile
import time
from pathlib import Path

from aff.design.design_file import load_design
from aff.models.sensors.suite_presets import preset_names
from aff.models.sensors.suites import load_suite
from aff.verify.certificates.certificate import certify
from aff.verify.figures import (plot_ice_case_study, plot_scalar_example, plot_suite,
                                plot_vessel_runs)
from aff.verify.provenance import provenance
from aff.verify.reports import suite_report
from aff.verify.result_files import atomic_path, read_json, write_json
from aff.verify.runtime import available_cores, worker_pool
from aff.verify.simulation.scenario_file import step_and_impulse_scenario
from aff.verify.simulation.software_in_loop import CStepComputer, compare_runs, export_and_build
from aff.verify.simulation.vessel import run_metrics, simulate_design
from aff.verify.studies.ice_case_study import run_case_study
from aff.verify.studies.ice_scenario import IceScenario
from aff.verify.studies.scalar_example import run_example, summarize

DEMO_ICE_SEGMENTS = ((0.0, 1.0), (5.0, 1.0), (10.0, 1.0))
"""The demo's ice run: the Table 5 headings, 1 m of ice each (about 64 s)."""

DESIGNS = ("ads-aff", "ads-npid")
"""The AFF design and its nPID baseline."""


def vessel_run(name):
    """The step-and-impulse run of the shipped design ``name`` (Python reference)."""
    design = load_design(name)
    return simulate_design(design, step_and_impulse_scenario(design.vessel))


def continuous_certificates(name):
    """The certificates of design ``name`` with instant thrust and with its thrust lag."""
    design = load_design(name)
    return {"instant_thrust": certify(design),
            "with_actuators": certify(design, with_actuators=True)}


def certified_export(name, sample_time, directory):
    """The sampled certificate (with the lag) of ``name`` and its C export, built in ``directory``.

    Returns (certificate, what ``export_and_build`` reports); the manifest
    carries the certificate's figures when it certified.
    """
    design = load_design(name)
    certificate = certify(design, with_actuators=True, sample_time=sample_time)
    return certificate, export_and_build(design, sample_time, directory, certificate=(
        certificate if certificate["certified"] else None))


def built_export(name, sample_time, directory):
    """Export and build ``name`` in ``directory``: what the case study takes as a build."""
    report = export_and_build(load_design(name), sample_time, directory)
    return {"library": report["library"], "manifest": read_json(Path(directory) / "manifest.json")}


def run_demo(out_dir, progress=print, workers=None):
    """Run every stage and write its results to ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
        Output folder, created if missing.
    progress : callable
        Receives one line as each stage is queued and one as its result comes in.
    workers : int, optional
        Worker processes for the stages; default: the cores available.

    Returns
    -------
    dict
        The summary document, as written to ``summary.json``.
    """
    out = Path(out_dir)
    made_by = provenance()                 # of the code as the run starts
    workers = workers or available_cores()
    designs = [load_design(name) for name in DESIGNS]
    scenario = step_and_impulse_scenario(designs[0].vessel)
    h = scenario.sample_time
    with tempfile.TemporaryDirectory(prefix="aff-demo-") as scratch, \
            _Stages(workers, progress) as stages:
        stages.start("certified_export", f"C export, {DESIGNS[0]}: certified as the loop sampled "
                     f"at {h:g} s with the thrust lag, then generated, compiled and self-tested",
                     certified_export, DESIGNS[0], h, out / "c-export")
        for name in DESIGNS:
            stages.start(name, f"vessel, {name}: a step and ice impacts, "
                         f"{scenario.duration:g} s at {1 / h:g} Hz", vessel_run, name)
        stages.start("example", "motivating example: the six controllers of Figure 2",
                     run_example)
        stages.start("npid_build", f"C export, {DESIGNS[1]}: for the ice tank", built_export,
                     DESIGNS[1], h, Path(scratch) / DESIGNS[1])
        stages.start("certificates", f"certificates, {DESIGNS[0]}: by LMIs with instant thrust "
                     "and with its thrust lag", continuous_certificates, DESIGNS[0])

        presets = preset_names()
        progress(f"sensor suites: checking the presets {', '.join(presets)}")
        sensors = {name: suite_report(load_suite(name)) for name in presets}
        files = []
        for name, report in sensors.items():
            with atomic_path(out / f"sensors_{name}.png") as temporary:
                plot_suite(report, temporary)
            files.append(f"sensors_{name}.png")
        write_json(out / "sensors.json", sensors)

        runs = {name: stages.result(name) for name in DESIGNS}
        comparison = {name: run_metrics(run) for name, run in runs.items()}
        with atomic_path(out / "vessel_comparison.png") as temporary:
            plot_vessel_runs(runs, temporary, "AFF (Prop. 2 + direct filter) against the "
                             "ice-adapted nPID: step at 20 s and ice impacts")
        write_json(out / "vessel_comparison.json", comparison)

        sampled, export = stages.result("certified_export")
        progress(f"software in the loop: the C step of {DESIGNS[0]} against the plant, "
                 "beside the Python run")
        manifest = read_json(out / "c-export" / "manifest.json")
        c_run = simulate_design(designs[0], scenario,
                                computer=CStepComputer(export["library"], manifest))
        software_in_the_loop = {**{key: export[key] for key in
                                   ("name", "export_s", "compile_s", "operations", "selftest")},
                                **compare_runs(c_run, runs[DESIGNS[0]]),
                                "metrics": run_metrics(c_run)}
        write_json(out / "software_in_the_loop.json", software_in_the_loop)

        run = stages.result("example")
        example = summarize(run)
        with atomic_path(out / "scalar_example.png") as temporary:
            plot_scalar_example(run, temporary)
        write_json(out / "scalar_example.json", example)

        certificates = {**stages.result("certificates"), "sampled_with_actuators": sampled}
        write_json(out / "ads-aff-certificate.json", certificates["instant_thrust"])
        certified = {kind: {key: document.get(key) for key in
                            ("certified", "reason", "decay_rate", "iss_gain", "l2_gain",
                             "analytic")}
                     for kind, document in certificates.items()}

        ice = IceScenario(segments=DEMO_ICE_SEGMENTS)
        builds = {"aff": {"library": export["library"], "manifest": manifest},
                  "npid": stages.result("npid_build")}
        stages.close()
        progress(f"DP in ice: {DESIGNS[0]} and {DESIGNS[1]} (generated C) in the numerical "
                 f"ice tank, seed 0, {ice.duration:.0f} s (1 m of ice per heading; aff "
                 "case-study ice runs the paper's 17 m)")
        ice_report = run_case_study(dict(zip(("aff", "npid"), designs)), ice, [0],
                                    workers=workers, builds=builds,
                                    progress=lambda line: progress(f"DP in ice: {line}"))
    with atomic_path(out / "ice_case_study.png") as temporary:
        plot_ice_case_study(ice_report, temporary, "DP in ice (short run, seed 0): ads-aff "
                            "and ads-npid")
    del ice_report["series"]
    write_json(out / "ice_case_study.json", ice_report)

    summary = {"provenance": made_by, "sensors": sensors, "scalar_example": example,
               "vessel_comparison": comparison,
               "certificate": certified, "software_in_the_loop": software_in_the_loop,
               "ice_case_study": {label: ice_report[label]["per_seed"][0]
                                  for label in ("aff", "npid")},
               "files": files + ["sensors.json", "scalar_example.json", "scalar_example.png",
                                 "vessel_comparison.json", "vessel_comparison.png",
                                 "ads-aff-certificate.json", "software_in_the_loop.json",
                                 "c-export", "ice_case_study.json", "ice_case_study.png"]}
    write_json(out / "summary.json", summary)
    return summary


def _timed(function, *arguments):
    """(function(*arguments), its wall time [s]): a stage as a worker runs it."""
    started = time.perf_counter()
    return function(*arguments), time.perf_counter() - started


class _Stages:
    """The demo's stages in a pool of worker processes, by name.

    The pool takes the stages in the order they are queued; each reports
    its end, with its own wall time, when its result is first asked for.
    """

    def __init__(self, workers, progress):
        self._pool = worker_pool(workers)
        self._progress = progress
        self._pending, self._results, self._labels = {}, {}, {}

    def __enter__(self):
        return self

    def __exit__(self, kind, error, trace):
        self._pool.shutdown(wait=error is None, cancel_futures=error is not None)

    def start(self, name, line, function, *arguments):
        """Queue ``function(*arguments)`` as stage ``name``; ``line`` is "label: what it does"."""
        self._progress(f"{line} (queued)")
        self._labels[name] = line.split(": ")[0]
        self._pending[name] = self._pool.submit(_timed, function, *arguments)

    def result(self, name):
        """What stage ``name`` returned (waiting for it)."""
        if name not in self._results:
            self._results[name], seconds = self._pending.pop(name).result()
            self._progress(f"{self._labels[name]}: done in {seconds:.0f} s")
        return self._results[name]

    def close(self):
        """Shut the pool down (every stage has been asked for)."""
        self._pool.shutdown()
