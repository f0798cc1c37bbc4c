"""The engine of the studies: independent runs as tasks of Dask (``dask.distributed``).

A study (a campaign's runs, the ice case study's seeds, the single-failure
table's faults) is a list of independent runs. :func:`task_client` gives
the Dask client they run on: a LocalCluster of worker processes on this
machine (one thread each: every run is single-threaded numpy), or the
workers of an existing scheduler (started with ``dask scheduler`` and
``dask worker``, or by dask-jobqueue or dask-kubernetes), once they are
known to run this very workbench (the digest of its sources).
:func:`completed` submits the runs and yields each as it finishes, in
whatever order; :func:`run_tasks` gathers them in the tasks' order.
Without a scheduler and with one worker the runs go one after another in
this process, and Dask is not even imported (it takes about a second).

A worker that dies mid-run (killed, out of memory) costs only its runs:
the scheduler hands them to another worker, and a run that killed more
workers than the scheduler allows (``distributed.scheduler.allowed-failures``)
is reported as lost (``KilledWorker``), not retried for ever.
"""

import contextlib
import uuid

from aff.models.errors import ConfigError, SimulationError
from aff.verify.provenance import source_digest
from aff.verify.runtime import available_cores

WORKER_TIMEOUT = 30.0
"""How long an existing scheduler is given to have a worker [s]."""


@contextlib.contextmanager
def task_client(scheduler=None, workers=1, progress=lambda line: None):
    """The Dask client of a study, closed (with its LocalCluster) with the block.

    Parameters
    ----------
    scheduler : str, optional
        The address of an existing scheduler (``tcp://host:8786``): its workers run the
        tasks.
    workers : int
        Without ``scheduler``: the worker processes of a LocalCluster on this machine. 1
        yields None: the tasks run here, one after another.
    progress : callable
        Receives a line naming the workers and the dashboard's address (if it has one:
        the dashboard needs bokeh).

    Raises
    ------
    ConfigError
        If the scheduler cannot be reached, has no worker within ``WORKER_TIMEOUT``, or
        a worker runs other workbench sources than this process (a different aff).
    """
    if not scheduler and workers <= 1:
        yield None
        return
    from distributed import Client

    _quiet()
    if scheduler:
        try:
            client = Client(scheduler, timeout=10)
        except (OSError, TimeoutError, ValueError) as error:     # ValueError: no address
            raise ConfigError(f"--scheduler: {scheduler}: cannot reach it ({error})") from None
        with client:
            _check_workers(client, scheduler)
            _announce(client, f"the scheduler {scheduler}", progress)
            yield client
        return
    with local_client(workers) as client:
        _announce(client, "a LocalCluster", progress)
        yield client


WORKER_CONFIG = {"distributed.worker.profile.enabled": False}
"""Dask settings of the LocalCluster's workers. Dask's statistical profiler samples the
task's thread every 10 ms; on these runs (pure Python stepping) it cost 0.39 s a task,
35 % of a 60 s nPID run (``aff bench --only campaign``), and about 0.06 s without it.
For the workers of a scheduler, set it where they start:
``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False dask worker ...``."""


@contextlib.contextmanager
def local_client(workers):
    """A client of a new LocalCluster of ``workers`` one-thread worker processes (even one),
    closed with the block; its dashboard on a free port, so two studies at once do not
    collide, and its workers with ``WORKER_CONFIG``."""
    import dask
    from distributed import Client, LocalCluster

    _quiet()
    with dask.config.set(WORKER_CONFIG), LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True,
            dashboard_address=":0") as cluster, Client(cluster) as client:
        yield client


def _announce(client, what, progress):
    workers = len(client.scheduler_info()["workers"])
    link = client.dashboard_link
    progress(f"Dask: {workers} worker{'s' * (workers != 1)} of {what}"
             + (f"; dashboard {link}" if link else ""))


def _quiet():
    """Dask's log to errors only: the study's progress lines say the rest."""
    import logging

    logging.getLogger("distributed").setLevel(logging.ERROR)


def _check_workers(client, scheduler):
    """Refuse a scheduler without workers, or with workers running other aff sources."""
    try:
        client.wait_for_workers(1, timeout=WORKER_TIMEOUT)
    except TimeoutError:
        raise ConfigError(f"--scheduler: {scheduler}: no worker within {WORKER_TIMEOUT:g} s "
                          f"(start one with: dask worker {scheduler})") from None
    mine = source_digest()
    try:
        digests = client.run(source_digest)
    except (ImportError, AttributeError) as error:      # no aff there, or an older one
        raise ConfigError(f"--scheduler: {scheduler}: a worker cannot import aff ({error}); "
                          "install this aff there") from None
    others = sorted(worker for worker, digest in digests.items() if digest != mine)
    if others:
        raise ConfigError(f"--scheduler: {scheduler}: the workers {', '.join(others)} run "
                          "other aff sources than this process; install this aff there")


def completed(function, tasks, client=None):
    """Run ``function(task)`` for every task; yield ``(index, result, lost)`` as each ends.

    Parameters
    ----------
    function : callable
        A module-level function (a worker imports it by name).
    tasks : sequence
        Its arguments, one per call (picklable).
    client : distributed.Client, optional
        Whose workers run the tasks, in the order they finish; default: here, in order.

    Yields
    ------
    (int, object, str)
        The task's index, its result (None if lost) and, for a task whose workers
        died more often than the scheduler allows, why it was lost (else None).
        Any other exception of a task is raised here, and the tasks not yet run
        are cancelled; so are they when the caller stops iterating.
    """
    if client is None:
        for index, task in enumerate(tasks):
            yield index, function(task), None
        return
    from distributed import KilledWorker, as_completed

    token = uuid.uuid4().hex[:8]
    futures = {client.submit(function, task, key=f"{function.__name__}-{index}-{token}"): index
               for index, task in enumerate(tasks)}
    try:
        for future in as_completed(futures):
            try:
                result = future.result()
            except KilledWorker as error:
                yield futures[future], None, f"KilledWorker: {error}"
            else:
                yield futures[future], result, None
    finally:
        client.cancel(list(futures))


def run_tasks(function, tasks, workers=None, on_result=lambda done, total, result: None,
              scheduler=None, progress=lambda line: None):
    """``[function(task) for task in tasks]`` as tasks of :func:`task_client`.

    Parameters
    ----------
    function : callable
        A module-level function.
    tasks : sequence
        Its arguments (picklable).
    workers : int, optional
        Worker processes of a LocalCluster; default: the cores available, at most
        one per task. 1 (and no scheduler) runs every task here.
    on_result : callable
        ``on_result(done, total, result)`` as each result comes in.
    scheduler : str, optional
        An existing scheduler's address, whose workers run the tasks instead.
    progress : callable
        Receives :func:`task_client`'s line.

    Returns
    -------
    list
        The results, in the order of ``tasks``.

    Raises
    ------
    SimulationError
        If a task was lost with its workers (:func:`completed`).
    """
    tasks = list(tasks)
    workers = max(1, min(workers or available_cores(), len(tasks)))
    results = [None] * len(tasks)
    with task_client(scheduler, workers, progress) as client:
        for done, (index, result, lost) in enumerate(completed(function, tasks, client), 1):
            if lost:
                raise SimulationError(f"task {index + 1} of {len(tasks)} was lost: {lost}")
            results[index] = result
            on_result(done, len(tasks), result)
    return results
