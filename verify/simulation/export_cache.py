"""Compiled DP computers kept by design digest: each machine builds a design's C step once.

A study runs one design's generated C on many seeds, faults or scenarios,
as tasks on whichever worker is free. Compiling the export takes seconds
to tens of seconds, so the builds are kept in a folder of this machine
(:func:`export_cache_folder`), one sub-folder per key: the design digest,
the sample time, the digest of the workbench's sources, the machine's
architecture, the compiler command, its version and ``$CFLAGS`` (which the
export's Makefile honours), so that a cache shared by machines (a home
folder on NFS) only hands a build to a machine that would build the same
one. Whichever worker process of the machine needs a key first builds
it (``export_and_build``, self test included) under a file lock; the others
wait for it and load the same library. A build is moved into place only
when it is complete, so an interrupted one is built again, not used.
"""

import fcntl
import functools
import hashlib
import json
import os
import platform
import shlex
import shutil
from pathlib import Path

from aff.design.export.c_code import c_name
from aff.verify.provenance import compiler_version, source_digest
from aff.verify.result_files import read_json
from aff.verify.simulation.software_in_loop import CStepComputer, compiler, export_and_build

CACHE_VARIABLE = "AFF_EXPORT_CACHE"
"""The environment variable that names the cache folder, in place of the default."""


def export_cache_folder():
    """Where the builds are kept: ``$AFF_EXPORT_CACHE``, else ``$XDG_CACHE_HOME/aff/exports``
    (``~/.cache/aff/exports``)."""
    if os.environ.get(CACHE_VARIABLE):
        return Path(os.environ[CACHE_VARIABLE])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "aff" / "exports"


@functools.cache
def _toolchain():
    """What a build depends on besides the design: the workbench's sources, the machine's
    architecture, the compiler command and version, $CFLAGS (none change while a process
    runs)."""
    return [source_digest(), platform.machine(), shlex.join(compiler()), compiler_version(),
            os.environ.get("CFLAGS")]


def export_key(design, sample_time):
    """The cache key of a design's build [hex]: design digest, sample time [s] and the
    toolchain (the module docstring)."""
    return hashlib.sha256(json.dumps([design.digest, float(sample_time), *_toolchain()])
                          .encode()).hexdigest()


def cached_export(design, sample_time):
    """The built export of ``design`` at ``sample_time`` [s], built here if no process of
    this machine has built it yet.

    Returns
    -------
    (Path, dict)
        The shared library and the export's manifest.

    Raises
    ------
    aff.design.export.c_code.ExportError, aff.models.errors.BuildError
        If the design cannot be exported or its build fails (nothing is kept).
    """
    folder = export_cache_folder()
    folder.mkdir(parents=True, exist_ok=True)
    key = export_key(design, sample_time)
    directory = folder / f"{c_name(design.name)[:40]}-{key[:24]}"
    with open(folder / f"{directory.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)           # released when the file closes
        if not (directory / "manifest.json").is_file():
            shutil.rmtree(directory, ignore_errors=True)       # what a cleaner left of one
            # a name of the key's: a swept variant's design name may be no C identifier
            export_and_build(design, sample_time, directory, name=f"dp_{key[:16]}")
    manifest = read_json(directory / "manifest.json")
    return directory / f"lib{manifest['name']}.so", manifest


def c_step_computer(design, sample_time):
    """A fresh DP computer running the design's generated C step (:func:`cached_export`)."""
    library, manifest = cached_export(design, sample_time)
    return CStepComputer(library, manifest)
