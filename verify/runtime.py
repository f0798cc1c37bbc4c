"""How the workbench runs on a machine: one BLAS thread per process.

Every matrix the workbench multiplies or factors is small (the observer's
18 x 18 covariance, LMIs of a few dozen rows). OpenBLAS's worker threads
then only spin: measured on a 2-core machine, a closed-loop test ran 9 %
slower and used 68 % more CPU with them, CPU that a second process (a case
study's other worker, a parallel test) needs. So
the ``aff`` command and the test suite run BLAS single-threaded, in their
own process through threadpoolctl and in the processes they start through
``OPENBLAS_NUM_THREADS``, unless the user has set that variable.
"""

import os

from threadpoolctl import threadpool_limits


def single_threaded_blas():
    """Limit BLAS to one thread here and in child processes, unless the user chose otherwise."""
    if "OPENBLAS_NUM_THREADS" in os.environ:
        return
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    threadpool_limits(limits=1, user_api="blas")
