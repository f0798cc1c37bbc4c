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

The demo's stages go to a :func:`worker_pool` of fresh interpreters that
end with the process that started them (the studies' runs are Dask tasks:
``aff.verify.task_engine``). The process machinery is imported when a pool
starts (35-55 ms that every command would otherwise wait for at start-up).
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
