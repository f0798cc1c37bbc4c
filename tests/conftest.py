"""Fixtures shared by the test modules: compiled exports, built once per run.

Compiling an exported DP step takes several seconds; the tests of the C
export, the software in the loop and new filters need the same builds. They
are kept in one folder that every xdist worker of a run shares, keyed by the
design digest, the sample time, the compiler flags and the digest of the
workbench's sources (``aff.verify.provenance``), and built under a file lock
by whichever worker asks first.

Every C build of the run, in-process or by an ``aff`` subprocess, goes
through sccache (a test dependency, Mozilla's compiler cache) in front of the
real compiler: the controller process puts it in ``$CC`` (which
``aff.verify.simulation.software_in_loop.compiler`` honours) with a cache
and a server port of the run's own, so an export that several tests build
(the demo's, the README's, the case study's) compiles once, and a miss is an
ordinary compile. The server stops when the run ends.

The studies' C builds (``aff.verify.simulation.export_cache``) go to a
folder of the run's own, not to the user's cache, removed when the run ends.

The tests run BLAS single-threaded, as the ``aff`` command does
(``aff.verify.runtime``): with two workers on two cores, spinning BLAS
threads would take the other worker's core.
"""

import fcntl
import hashlib
import json
import os
import shlex
import shutil
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from aff.design.export.c_code import FLOATING_POINT, OPTIMISE, WARNINGS, export_design
from aff.models.errors import BuildError
from aff.verify.provenance import source_digest
from aff.verify.runtime import single_threaded_blas
from aff.verify.simulation.export_cache import CACHE_VARIABLE
from aff.verify.simulation.software_in_loop import build_export, compiler

single_threaded_blas()

_SCCACHE = pytest.StashKey()
_EXPORT_CACHE = pytest.StashKey()


def _free_port():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def pytest_configure(config):
    """In the controller process: the studies' builds in a folder of the run's own, and
    builds through sccache, with this run's own cache and server.

    xdist workers, Dask workers and ``aff`` subprocesses inherit the environment. A
    ``$CC`` or ``$AFF_EXPORT_CACHE`` set by the developer is left alone.
    """
    if hasattr(config, "workerinput"):
        return
    if CACHE_VARIABLE not in os.environ:
        config.stash[_EXPORT_CACHE] = tempfile.mkdtemp(prefix="aff-export-cache-")
        os.environ[CACHE_VARIABLE] = config.stash[_EXPORT_CACHE]
    if "CC" in os.environ:
        return
    sccache = shutil.which("sccache", path=str(Path(sys.executable).parent))
    if sccache is None:
        return
    try:
        command = [sccache, *compiler()]
    except BuildError:                      # no compiler: the C tests say so themselves
        return
    cache = tempfile.mkdtemp(prefix="aff-sccache-")
    os.environ.update(CC=shlex.join(command), SCCACHE_DIR=cache,
                      SCCACHE_SERVER_PORT=str(_free_port()), SCCACHE_IDLE_TIMEOUT="600")
    config.stash[_SCCACHE] = (sccache, cache)


def pytest_collection_modifyitems(config, items):
    """The slow end-to-end tests first, the rest in their order.

    With ``--dist load`` the workers then start on the long runs, and the
    many short tests left at the end even out the workers' finishing times.
    """
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


def pytest_unconfigure(config):
    """Stop this run's sccache server and remove its cache and the studies' builds."""
    if _EXPORT_CACHE in config.stash:
        shutil.rmtree(config.stash[_EXPORT_CACHE], ignore_errors=True)
        os.environ.pop(CACHE_VARIABLE, None)
    if _SCCACHE in config.stash:
        sccache, cache = config.stash[_SCCACHE]
        subprocess.run([sccache, "--stop-server"], capture_output=True)
        shutil.rmtree(cache, ignore_errors=True)
        for name in ("CC", "SCCACHE_DIR", "SCCACHE_SERVER_PORT", "SCCACHE_IDLE_TIMEOUT"):
            os.environ.pop(name, None)



@pytest.fixture(scope="session")
def built_export(tmp_path_factory):
    """``built_export(design, sample_time)`` -> (directory, library, manifest), built once per run.

    Keyed by the design digest, the sample time, the compiler flags and the
    digest of the workbench's sources (without xdist the folder is shared by
    every run). The directory is shared: a test that changes files copies it first.
    """
    cache = tmp_path_factory.getbasetemp().parent / "aff-exports"
    cache.mkdir(exist_ok=True)

    sources = source_digest()       # the folder outlives a run without xdist: not across code

    def build(design, sample_time):
        key = hashlib.sha256(json.dumps([design.digest, sample_time, sources,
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
