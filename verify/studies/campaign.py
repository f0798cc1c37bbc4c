"""Running a campaign: every run of a campaign file, one row each, into one table.

Each run (``aff.verify.studies.campaign_file``) is a design variant in a
scenario with a seed; :func:`campaign_row` runs it and makes its row: its
swept values, the figures of merit of ``aff.verify.simulation.vessel.run_metrics``
(a vector figure as one column per axis), its provenance (run key, aff's
version, host, wall time) and, for a run that failed, the error, so that one
failure is a row and not the end of the campaign.

The runs are tasks of a Dask client (``dask.distributed``: a LocalCluster's
worker processes, or an existing scheduler's workers), or run here one after
another. Rows stream into ``runs.jsonl`` in the campaign's folder as the runs
finish, in whatever order, each line flushed to disk. ``--resume`` reads it
and runs only the runs whose key it lacks; so an interrupted campaign
resumed gives the same rows. The table ``runs.parquet`` (pyarrow) is written
from the journal when the campaign ends, one row per run in run order,
through a temporary file.
"""

import contextlib
import json
import math
import os
import socket
import time
from dataclasses import replace
from importlib.metadata import version
from pathlib import Path

from aff.design.design_file import design_from_dict
from aff.models.errors import AffError, ConfigError, SimulationError
from aff.verify.result_files import atomic_path, prepare_folder
from aff.verify.simulation.scenario_file import load_scenario
from aff.verify.simulation.vessel import Scenario, run_metrics, simulate_design
from aff.verify.studies.campaign_file import campaign_runs
from aff.verify.studies.pareto import pareto_front

JOURNAL = "runs.jsonl"
"""The rows as the runs finish, one JSON object a line."""

TABLE = "runs.parquet"
"""The campaign's table, written when it ends."""

AXES = ("X", "Y", "N")
"""The columns of a figure given per axis (thrust, its variation, the load estimate's error)."""


def _scenario(run, vessel):
    spec = run.scenario
    scenario = load_scenario(spec.file, vessel) if spec.file else Scenario()
    return replace(scenario, seed=run.seed,
                   duration=spec.duration if spec.duration else scenario.duration)


def _row_of(run, error):
    """The fields of a run's row that say what it is, and its ``error`` (None: none yet)."""
    return {"run": run.index, "key": run.key, "family": run.design.family,
            "design": run.design.name, "scenario": run.scenario.name, "seed": run.seed,
            "backend": run.backend,
            **{f"sweep:{key}": json.dumps(value) for key, value in run.design.swept},
            "error": error}


def campaign_row(run):
    """Run one campaign run; its row (JSON-ready): what it is, its figures or its error."""
    started = time.perf_counter()
    row = _row_of(run, None)
    try:
        design = design_from_dict(run.design.document, run.design.source)
        metrics = run_metrics(simulate_design(design, _scenario(run, design.vessel)))
    except (AffError, SimulationError, FloatingPointError, ValueError) as error:
        row["error"] = f"{type(error).__name__}: {error}"
    else:
        for name, value in metrics.items():
            if isinstance(value, list):
                row.update({f"{name}.{axis}": float(v) for axis, v in zip(AXES, value)})
            else:
                row[name] = float(value)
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


def _finished_rows(runs, client):
    """The rows of ``runs`` as they finish: here, one after another, or as tasks of a Dask
    ``client``. A run whose worker was lost more often than the scheduler allows
    (``KilledWorker``) is a row with that error; any other exception of a task is raised."""
    if client is None:
        for run in runs:
            yield campaign_row(run)
        return
    from distributed import KilledWorker, as_completed

    futures = {client.submit(campaign_row, run, key=f"aff-run-{run.key}", pure=False): run
               for run in runs}
    for future in as_completed(futures):
        try:
            yield future.result()
        except KilledWorker as error:
            yield _row_of(futures[future], f"KilledWorker: {error}")


@contextlib.contextmanager
def campaign_client(scheduler=None, workers=1):
    """The Dask client a campaign runs on: the scheduler's at ``scheduler`` (an address), else
    a LocalCluster of ``workers`` processes of one thread each, else (one worker) None: the
    runs go one after another in this process. The cluster is closed with the block.

    Raises
    ------
    ConfigError
        If the scheduler cannot be reached.
    """
    if scheduler is None and workers <= 1:
        yield None
        return
    import logging

    from distributed import Client, LocalCluster

    logging.getLogger("distributed").setLevel(logging.ERROR)   # the progress lines say it all
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=10)
        except (OSError, TimeoutError) as error:
            raise ConfigError(f"--scheduler: {scheduler}: cannot reach it ({error})") from None
        with client:
            yield client
        return
    # the scheduler's HTTP server on a free port: two campaigns at once do not collide
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        yield client


def run_campaign(campaign, folder, resume=False, progress=lambda line: None, client=None):
    """Run every run of ``campaign`` not yet in ``folder``'s journal; the rows in run order.

    Parameters
    ----------
    campaign : aff.verify.studies.campaign_file.Campaign
    folder : path-like
        Where the journal and the table go.
    resume : bool
        Continue the campaign whose journal ``folder`` holds; without it, such a
        folder is refused.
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
    pending = [run for run in runs if run.key not in done]
    started = time.perf_counter()
    with open(folder / JOURNAL, "a") as journal:
        for count, row in enumerate(_finished_rows(pending, client), start=1):
            journal.write(json.dumps(row) + "\n")
            journal.flush()
            os.fsync(journal.fileno())
            done[row["key"]] = row
            left = (time.perf_counter() - started) / count * (len(pending) - count)
            failed = sum(r["error"] is not None for r in done.values())
            progress(f"campaign {campaign.name}: {len(done)} of {len(runs)} runs done, "
                     f"{failed} failed, about {left:.0f} s left")
    rows = [done[run.key] for run in runs]
    write_table(folder / TABLE, rows)
    return rows


def write_table(path, rows):
    """The rows as a Parquet table at ``path`` (through a temporary file): one column per
    field, missing values null."""
    import pyarrow as pa  # the table's format: loaded when a table is written
    import pyarrow.parquet as pq

    columns = list(dict.fromkeys(name for row in rows for name in row))
    table = pa.table({name: [row.get(name) for row in rows] for name in columns})
    with atomic_path(path) as temporary:
        pq.write_table(table, temporary)


COST = "mean_abs_thrust"
"""The thrust cost of a front: the sum over the axes of the mean |tau| [N, N, N m]."""

ERROR = "rms_position_error"
"""The error of a front [m]."""


def _median(values):
    values = sorted(values)
    middle = len(values) // 2
    return values[middle] if len(values) % 2 else 0.5 * (values[middle - 1] + values[middle])


def campaign_summary(campaign, rows):
    """Per design, the median over the seeds of each figure, and each family's Pareto front of
    (thrust cost, RMS position error) over its designs' medians (JSON-ready).

    Returns
    -------
    dict
        ``runs``, ``failed``; ``designs``: per (design, scenario) the family, the seeds
        that ran and the medians; ``fronts``: per scenario and family the designs on
        the front with their cost and error.
    """
    figures = [name for name in rows[0] if name not in (
        "run", "key", "family", "design", "scenario", "seed", "backend", "error", "aff",
        "host", "wall_s") and not name.startswith("sweep:")] if rows else []
    designs = {}
    for row in rows:
        if row["error"] is not None:
            continue
        entry = designs.setdefault((row["design"], row["scenario"]), {
            "design": row["design"], "scenario": row["scenario"], "family": row["family"],
            "seeds": [], "samples": []})
        entry["seeds"].append(row["seed"])
        entry["samples"].append(row)
    for entry in designs.values():
        samples = entry.pop("samples")
        entry["medians"] = {name: _median([s[name] for s in samples]) for name in figures
                            if all(name in s for s in samples)}
    fronts = {}
    for (_, scenario), entry in designs.items():
        medians = entry["medians"]
        cost = sum(medians.get(f"{COST}.{axis}", math.nan) for axis in AXES)
        fronts.setdefault(scenario, {}).setdefault(entry["family"], []).append(
            (entry["design"], cost, medians.get(ERROR, math.nan)))
    for families in fronts.values():
        for family, points in families.items():
            chosen = pareto_front([(cost, error) for _, cost, error in points])
            families[family] = [{"design": points[i][0], "cost": points[i][1],
                                 "error": points[i][2]} for i in chosen]
    return {"campaign": campaign.name, "runs": len(rows),
            "failed": sum(row["error"] is not None for row in rows),
            "designs": list(designs.values()), "fronts": fronts}
