"""How the workbench runs on a machine: one BLAS thread per process, pools of worker processes.

Every matrix the workbench multiplies or factors is small (the observer's
18 x 18 covariance, LMIs of a few dozen rows). OpenBLAS's worker threads
then only spin: measured on a 2-core machine, a closed-loop test ran 9 %
slower and used 68 % more CPU with them, CPU that a second process (a case
study's other worker, a parallel test) needs. So
the ``aff`` command and the test suite run BLAS single-threaded, in their
own process through threadpoolctl and in the processes they start through
``OPENBLAS_NUM_THREADS``, unless the user has set that variable.

Independent runs (a case study's seeds, the demo's stages) go to a
:func:`worker_pool` of fresh interpreters that end with the process that
started them.
"""

import ctypes
import multiprocessing
import os
import signal
import sys
from concurrent.futures import ProcessPoolExecutor

from threadpoolctl import threadpool_limits

PR_SET_PDEATHSIG = 1
"""prctl(2) option: the signal a process gets when its parent ends (Linux)."""


def single_threaded_blas():
    """Limit BLAS to one thread here and in child processes, unless the user chose otherwise."""
    if "OPENBLAS_NUM_THREADS" in os.environ:
        return
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    threadpool_limits(limits=1, user_api="blas")


def available_cores():
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0))


def worker_pool(workers):
    """A pool of ``workers`` processes, each a new interpreter (spawned, not forked).

    On Linux each worker ends when the process that started it ends, so an
    interrupted study does not run its queue on.
    """
    return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_die_with_the_parent)


def _die_with_the_parent():
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
