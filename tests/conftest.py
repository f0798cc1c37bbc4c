"""Fixtures shared by the test modules: compiled exports, built once per run.

Compiling an exported DP step takes several seconds; the tests of the C
export, the software in the loop and new filters need the same builds. They
are kept in one folder that every xdist worker of a run shares, keyed by the
design digest, the sample time and the compiler flags, and built under a
file lock by whichever worker asks first.

The tests run BLAS single-threaded, as the ``aff`` command does
(``aff.verify.runtime``): with two workers on two cores, spinning BLAS
threads would take the other worker's core.
"""

import fcntl
import hashlib
import json
import shutil

import pytest

from aff.design.export.c_code import FLOATING_POINT, OPTIMISE, WARNINGS, export_design
from aff.verify.runtime import single_threaded_blas
from aff.verify.simulation.software_in_loop import build_export

single_threaded_blas()


@pytest.fixture(scope="session")
def built_export(tmp_path_factory):
    """``built_export(design, sample_time)`` -> (directory, library, manifest), built once per run.

    The directory is shared: a test that changes files copies it first.
    """
    cache = tmp_path_factory.getbasetemp().parent / "aff-exports"
    cache.mkdir(exist_ok=True)

    def build(design, sample_time):
        key = hashlib.sha256(json.dumps([design.digest, sample_time,
                                         WARNINGS + FLOATING_POINT + OPTIMISE]).encode())
        directory = cache / f"{design.name}-{key.hexdigest()[:16]}"
        with open(cache / f"{directory.name}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            done = cache / f"{directory.name}.json"
            if not done.exists():
                shutil.rmtree(directory, ignore_errors=True)
                manifest = export_design(design, sample_time, directory)
                library = build_export(directory, programs=("example", "selftest"))
                done.write_text(json.dumps({"library": str(library)}))
        manifest = json.loads((directory / "manifest.json").read_text())
        return directory, json.loads(done.read_text())["library"], manifest

    return build
