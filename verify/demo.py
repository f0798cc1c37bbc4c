"""``aff demo``: the whole pipeline on the built-in default design.

For now: the sensor check of every preset suite (models -> design) and the
motivating example of Section I-A (models -> design -> verify). Each stage
writes its figures and JSON into one folder, and ``summary.json`` collects all.
"""

from pathlib import Path

from models.sensor_suites import load_suite, preset_names
from verify.figures import plot_scalar_example, plot_suite
from verify.files import atomic_path, write_json
from verify.reports import suite_report
from verify.scalar_example import run_example, summarize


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
    progress(f"[1/2] sensor suites: checking the presets {', '.join(presets)}")
    sensors = {name: suite_report(load_suite(name)) for name in presets}
    files = []
    for name, report in sensors.items():
        with atomic_path(out / f"sensors_{name}.png") as temporary:
            plot_suite(report, temporary)
        files.append(f"sensors_{name}.png")
    write_json(out / "sensors.json", sensors)

    run = run_example(progress=lambda line: progress(f"[2/2] motivating example: {line}"))
    example = summarize(run)
    with atomic_path(out / "scalar_example.png") as temporary:
        plot_scalar_example(run, temporary)
    write_json(out / "scalar_example.json", example)

    summary = {"sensors": sensors, "scalar_example": example,
               "files": files + ["sensors.json", "scalar_example.json", "scalar_example.png"]}
    write_json(out / "summary.json", summary)
    return summary
