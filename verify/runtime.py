"""How the workbench runs on a machine: one BLAS thread per process, pools of worker processes.

Every matrix the workbench multiplies or factors is small (the observer's
18 x 18 covariance, LMIs of a few dozen rows). OpenBLAS's worker threads
then only spin: measured on a 2-core machine, a closed-loop test ran 9 %
slower and used 68 % more CPU with them, CPU that a second process (a case
study's other worker, a parallel test) needs. So
the ``aff`` command and the test suite run BLAS single-threaded through
``OPENBLAS_NUM_THREADS``, in their own process (through threadpoolctl if
numpy is loaded already) and in the processes they start, unless the user
has set that variable.

Independent runs (a case study's seeds, the demo's stages) go to a
:func:`worker_pool` of fresh interpreters that end with the process that
started them; :func:`run_tasks` maps a function over such runs. The
process machinery is imported when a pool starts (35-55 ms that every
command would otherwise wait for at start-up).
"""

import os
import sys

PR_SET_PDEATHSIG = 1
"""prctl(2) option: the signal a process gets when its parent ends (Linux)."""


def single_threaded_blas():
    """Limit BLAS to one thread here and in child processes, unless the user chose otherwise.

    The environment variable reaches child processes, and this one too if
    numpy has not loaded its BLAS yet (the command line imports numpy after
    this call); a BLAS already loaded is limited through threadpoolctl.
    """
    if "OPENBLAS_NUM_THREADS" in os.environ:
        return
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    if "numpy" in sys.modules:
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=1, user_api="blas")


def available_cores():
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0))


def worker_pool(workers):
    """A pool of ``workers`` processes, each a new interpreter (spawned, not forked).

    On Linux each worker ends when the process that started it ends, so an
    interrupted study does not run its queue on.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_die_with_the_parent)


def _die_with_the_parent():
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def run_tasks(function, tasks, workers=None, on_result=lambda done, total, result: None):
    """``[function(task) for task in tasks]``: in this process for one worker, else on a pool.

    Parameters
    ----------
    function : callable
        A module-level function (a spawned worker imports it by name).
    tasks : sequence
        Its arguments, one per call (picklable).
    workers : int, optional
        Processes of the :func:`worker_pool`; default: the cores available, at
        most one per task. 1 runs every task here.
    on_result : callable
        ``on_result(done, total, result)`` as each result comes in.

    Returns
    -------
    list
        The results, in the order of ``tasks``. If a task raises, the tasks
        not yet started are cancelled and the exception propagates.
    """
    tasks = list(tasks)
    workers = max(1, min(workers or available_cores(), len(tasks)))
    results = [None] * len(tasks)
    if workers == 1:
        for index, task in enumerate(tasks):
            results[index] = function(task)
            on_result(index + 1, len(tasks), results[index])
        return results
    from concurrent.futures import as_completed

    with worker_pool(workers) as pool:
        futures = {pool.submit(function, task): index for index, task in enumerate(tasks)}
        try:
            for done, future in enumerate(as_completed(futures), start=1):
                results[futures[future]] = future.result()
                on_result(done, len(tasks), results[futures[future]])
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)        # not the whole queue
            raise
    return results
