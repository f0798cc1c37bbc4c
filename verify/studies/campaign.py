"""Running a campaign: every run of a campaign file, one row each, into one table.

Each run (``aff.verify.studies.campaign_file``) is a design variant in a
scenario with a seed; :func:`campaign_row` runs it and makes its row: its
swept values, the figures of merit of ``aff.verify.simulation.vessel.run_metrics``
(a vector figure as one column per axis), its false alarms and, where the
scenario file injects faults, how many were detected and isolated
(:func:`fault_figures`); in the ice tank also the ice load and, for an AFF
design, how Delta tracks it (``ice_metrics``); its
provenance (run key, aff's version, host, wall time) and, for a run that
failed, the error, so that one failure is a row and not the end of the
campaign. With the C backend the run's DP computer is the design's
generated C step, built once per machine (``aff.verify.simulation.export_cache``).

The runs are tasks of Dask (``aff.verify.task_engine``: a LocalCluster's
worker processes, or an existing scheduler's workers), or run here one after
another. Rows stream into ``runs.jsonl`` in the campaign's folder as the runs
finish, in whatever order, each line flushed to disk. ``--resume`` reads it
and runs only the runs whose key it lacks; so an interrupted campaign
resumed gives the same rows. The table ``runs.parquet`` (pyarrow) is written
from the journal when the campaign ends, one row per run in run order,
through a temporary file.
"""

import json
import math
import os
import socket
import time
from dataclasses import replace
from importlib.metadata import version
from pathlib import Path

from aff.design.design_file import design_from_dict
from aff.models.errors import ConfigError
from aff.verify.result_files import atomic_path, prepare_folder
from aff.verify.simulation.export_cache import c_step_computer
from aff.verify.simulation.vessel import (compass_names, fault_report, gyro_names,
                                          plant_description, reference_names, run_metrics,
                                          simulate_design)
from aff.verify.studies.campaign_file import campaign_runs
from aff.verify.studies.ice_case_study import ice_metrics, run_ice
from aff.verify.studies.pareto import pareto_front
from aff.verify.task_engine import completed

JOURNAL = "runs.jsonl"
"""The rows as the runs finish, one JSON object a line."""

TABLE = "runs.parquet"
"""The campaign's table, written when it ends."""

AXES = ("X", "Y", "N")
"""The columns of a figure given per axis (thrust, its variation, the load estimate's error)."""

LOST = "lost"
"""How the error of a run lost with its workers begins: ``--resume`` runs it again."""

PROVENANCE = ("run", "key", "family", "design", "design_digest", "scenario", "scenario_digest",
              "seed", "backend", "error", "aff", "host", "wall_s")
"""The columns of a row that say what it is and where it ran, not what it measured."""


def _row_of(run, error):
    """The fields of a run's row that say what it is, and its ``error`` (None: none yet).

    A swept value is ``scale:KEY`` (the factor on the design's own value) or
    ``set:KEY`` (the value, a list as JSON text).
    """
    swept = {f"{'scale' if scale else 'set'}:{key}":
             value if isinstance(value, (int, float)) else json.dumps(value)
             for key, value, scale in run.design.swept}
    return {"run": run.index, "key": run.key, "family": run.design.family,
            "design": run.design.name, "design_digest": run.design.digest,
            "scenario": run.scenario.name, "scenario_digest": run.scenario_digest,
            "seed": run.seed, "backend": run.backend, **swept, "error": error}


def flat_figures(figures, prefix=""):
    """A row's columns of a figures dict: a list per axis (``name.X``, ...), a dict per key
    (``name.key``), a number as a float."""
    columns = {}
    for name, value in figures.items():
        if isinstance(value, dict):
            columns.update(flat_figures(value, f"{prefix}{name}."))
        elif isinstance(value, list):
            columns.update({f"{prefix}{name}.{axis}": float(v) for axis, v in zip(AXES, value)})
        else:
            columns[f"{prefix}{name}"] = float(value)
    return columns


def run_figures(run):
    """Simulate one campaign run; its figures of merit (nested, JSON-ready), and ``plant``:
    the vessel it drove against the design's model (``plant_description``)."""
    design = design_from_dict(run.design.document, run.design.source)
    scenario = run.scenario.scenario(design.vessel)
    computer = (c_step_computer(design, run.scenario.sample_time(design.vessel))
                if run.backend == "c" else None)
    if run.scenario.kind == "ice":
        bandwidth = design.mu if design.law_family.feedforward else None
        return {**ice_metrics(run_ice(design, scenario, run.seed, computer), bandwidth),
                "plant": plant_description(scenario.loop)}
    scenario = replace(scenario, seed=run.seed)
    simulated = simulate_design(design, scenario, computer=computer)
    return {**run_metrics(simulated), **fault_figures(simulated, scenario),
            "plant": plant_description(scenario)}


def fault_figures(run, scenario):
    """A vessel run's fault figures (``fault_report``): its ``false_alarms`` and, when its
    scenario injects faults (its file's [[fault]] tables), how many the DP computer
    detected and isolated and, if it detected every one, the longest delay [s] from a
    fault's start to its detection."""
    report = fault_report(run, scenario.faults, reference_names(scenario),
                          compass_names(scenario), gyro_names(scenario))
    figures = {"false_alarms": report["false_alarms"]}
    faults = report["faults"]
    if faults:
        figures.update(faults=len(faults),
                       faults_detected=sum(f["detected_at"] is not None for f in faults),
                       faults_isolated=sum(f["isolated"] for f in faults))
        if all(f["detected_at"] is not None for f in faults):
            figures["longest_detection_delay"] = max(f["detected_at"] - f["start"]
                                                     for f in faults)
    return figures


def campaign_row(run):
    """Run one campaign run; its row (JSON-ready): what it is, its figures or its error."""
    started = time.perf_counter()
    row = _row_of(run, None)
    try:
        figures = run_figures(run)
        row.update(flat_figures({name: value for name, value in figures.items()
                                 if run.metrics is None or name in (*run.metrics, "plant")}))
    except Exception as error:         # any failure of one run is its row's, not the campaign's
        row["error"] = f"{type(error).__name__}: {error}"
    row.update(aff=version("aff"), host=socket.gethostname(),
               wall_s=time.perf_counter() - started)
    return row


def read_journal(folder):
    """The rows already in a campaign folder's journal, by run key (a torn last line is
    ignored: the run it was writing counts as not run)."""
    path = Path(folder) / JOURNAL
    rows = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                row = json.loads(line)
            except ValueError:
                continue
            rows[row["key"]] = row
    return rows


def _torn(path):
    """Whether a journal's last line lacks its end (a write cut short)."""
    with open(path, "rb") as journal:
        if journal.seek(0, os.SEEK_END) == 0:
            return False
        journal.seek(-1, os.SEEK_END)
        return journal.read(1) != b"\n"


def run_campaign(campaign, folder, resume=False, progress=lambda line: None, client=None):
    """Run every run of ``campaign`` not yet in ``folder``'s journal; the rows in run order.

    Parameters
    ----------
    campaign : aff.verify.studies.campaign_file.Campaign
    folder : path-like
        Where the journal and the table go.
    resume : bool
        Continue the campaign whose journal ``folder`` holds (its runs lost with
        their workers are run again); without it, such a folder is refused.
    progress : callable
        Called with a line after each run: runs done, failed, time left.
    client : distributed.Client, optional
        Run the runs as its tasks (a LocalCluster's or a scheduler's workers), in the
        order they finish; default: here, one after another.

    Raises
    ------
    ConfigError
        If ``folder`` holds another campaign's journal, or one without ``resume``.
    """
    folder = prepare_folder(folder)
    runs = campaign_runs(campaign)
    done = read_journal(folder)
    if done and not resume:
        raise ConfigError(f"{folder}: holds the runs of a campaign already ({JOURNAL}); "
                          "--resume continues it, or choose another --out")
    keys = {run.key for run in runs}
    foreign = set(done) - keys
    if foreign:
        raise ConfigError(f"{folder}: its {JOURNAL} holds {len(foreign)} runs of another "
                          "campaign (or of this one before its file changed); choose another "
                          "--out")
    # seeds outermost: free workers start on different designs, so with the C backend the
    # builds of a machine's workers overlap instead of waiting on one another's lock; a run
    # lost with its workers (not its own failure) is run again
    pending = sorted((run for run in runs if run.key not in done
                      or (done[run.key]["error"] or "").startswith(LOST)),
                     key=lambda run: (campaign.seeds.index(run.seed), run.index))
    again = {run.key for run in pending}
    failed = sum(row["error"] is not None for key, row in done.items() if key not in again)
    started = time.perf_counter()
    with open(folder / JOURNAL, "a") as journal:
        if _torn(folder / JOURNAL):
            journal.write("\n")                 # end the line a write cut short
        for count, (index, row, lost) in enumerate(completed(campaign_row, pending, client),
                                                   start=1):
            row = row if lost is None else _row_of(pending[index], f"{LOST}: {lost}")
            journal.write(json.dumps(row) + "\n")
            journal.flush()
            os.fsync(journal.fileno())
            done[row["key"]] = row
            failed += row["error"] is not None
            left = (time.perf_counter() - started) / count * (len(pending) - count)
            progress(f"campaign {campaign.name}: {len(runs) - len(pending) + count} of "
                     f"{len(runs)} runs done, {failed} failed, about {left:.0f} s left")
    rows = [done[run.key] for run in runs]
    write_table(folder / TABLE, rows)
    return rows


def write_table(path, rows):
    """The rows as a Parquet table at ``path`` (through a temporary file): one column per
    field, missing values null."""
    import pyarrow as pa  # the table's format: loaded when a table is written
    import pyarrow.parquet as pq

    columns = {name: [row.get(name) for row in rows]
               for name in dict.fromkeys(name for row in rows for name in row)}
    for name, values in columns.items():        # a column of mixed kinds: all as JSON text
        if len({float if type(v) is int else type(v) for v in values if v is not None}) > 1:
            columns[name] = [None if v is None else json.dumps(v) for v in values]
    table = pa.table(columns)
    with atomic_path(path) as temporary:
        pq.write_table(table, temporary)


COSTS = ("mean_abs_thrust", "thrust_variation_per_s")
"""The thrust costs of the fronts, each summed over the axes: the mean |tau| [N, N, N m],
and the thrust variation, sum |tau_k+1 - tau_k| over the run's length [N/s, N/s, N m/s]
(the wear of the thrusters)."""

ERROR = "rms_position_error"
"""The error of a front [m]."""


def _median(values):
    values = sorted(values)
    middle = len(values) // 2
    return values[middle] if len(values) % 2 else 0.5 * (values[middle - 1] + values[middle])


def row_cost(row, cost):
    """A row's thrust cost ``cost`` (one of COSTS), summed over the axes (NaN if it lacks
    one)."""
    return sum(row.get(f"{cost}.{axis}", math.nan) for axis in AXES)


def campaign_summary(campaign, rows):
    """Per design, the median and spread over the seeds of each figure, and each family's
    Pareto fronts of (thrust cost, RMS position error) over its designs' medians.

    Returns
    -------
    dict
        ``run_count``, ``failed``; ``designs``: per (design, scenario) the family, the
        swept values, the ``plant`` it drove (the ``plant.*`` columns of its rows), the
        seeds that ran, ``medians`` and ``spread`` ([min, max]) of
        each figure and of each cost of COSTS; ``fronts``: per cost, scenario and
        family the designs on the front with their median cost and error.
    """
    designs = {}
    for row in rows:
        if row["error"] is not None:
            continue
        entry = designs.setdefault((row["design"], row["scenario"]), {
            "design": row["design"], "scenario": row["scenario"], "family": row["family"],
            "swept": {name: value for name, value in row.items()
                      if name.startswith(("scale:", "set:"))},
            "plant": {name: value for name, value in row.items() if name.startswith("plant.")},
            "seeds": [], "samples": []})
        entry["seeds"].append(row["seed"])
        entry["samples"].append({**{name: value for name, value in row.items()
                                    if name not in PROVENANCE and name not in entry["swept"]
                                    and name not in entry["plant"]},
                                 **{cost: row_cost(row, cost) for cost in COSTS}})
    for entry in designs.values():
        samples = entry.pop("samples")
        names = [name for name in samples[0] if all(name in s for s in samples)]
        entry["medians"] = {name: _median([s[name] for s in samples]) for name in names}
        entry["spread"] = {name: [min(s[name] for s in samples), max(s[name] for s in samples)]
                           for name in names}
    fronts = {cost: {} for cost in COSTS}
    for cost in COSTS:
        for (_, scenario), entry in designs.items():
            medians = entry["medians"]
            fronts[cost].setdefault(scenario, {}).setdefault(
                entry["family"], []).append((entry["design"], medians[cost],
                                             medians.get(ERROR, math.nan)))
        for families in fronts[cost].values():
            for family, points in families.items():
                chosen = pareto_front([(c, error) for _, c, error in points])
                families[family] = [{"design": points[i][0], "cost": points[i][1],
                                     "error": points[i][2]} for i in chosen]
    return {"campaign": campaign.name, "run_count": len(rows),
            "failed": sum(row["error"] is not None for row in rows),
            "designs": list(designs.values()), "fronts": fronts}
