"""What produced a result: the workbench's version, a digest of its sources, the libraries.

A result file that carries its provenance can be told apart from one made
by other code: two runs with equal provenance ran the same sources (every
file of the three layers, presets and templates included) on the same
versions of the libraries that compute and of the C compiler.
"""

import hashlib
import platform
import subprocess
from importlib.metadata import version
from pathlib import Path

import aff.design
import aff.models
import aff.verify
from aff.models.errors import BuildError
from aff.verify.simulation.software_in_loop import compiler

LIBRARIES = ("numpy", "scipy", "casadi", "cvxpy", "clarabel", "scs", "pymunk")
"""The libraries whose versions can move a figure."""


def source_digest():
    """SHA-256 [hex] of the path and content of every file of aff.models, .design and .verify.

    Compiled bytecode (``__pycache__``) is left out: it follows from the sources.
    """
    digest = hashlib.sha256()
    for package in (aff.models, aff.design, aff.verify):
        for root in map(Path, package.__path__):
            for path in sorted(root.rglob("*")):
                if path.is_file() and "__pycache__" not in path.parts:
                    digest.update(f"{package.__name__}/{path.relative_to(root).as_posix()}\n"
                                  .encode())
                    digest.update(path.read_bytes())
    return digest.hexdigest()


def compiler_version():
    """The first line of ``$CC --version`` (``aff.verify.simulation.software_in_loop.compiler``),
    or None without a compiler: it makes the generated C's objects."""
    try:
        result = subprocess.run([*compiler(), "--version"], capture_output=True, text=True,
                                timeout=60)
    except (BuildError, OSError, subprocess.TimeoutExpired):
        return None
    lines = result.stdout.splitlines()
    return lines[0].strip() if result.returncode == 0 and lines else None


def provenance():
    """``aff`` (its version), ``source`` (:func:`source_digest`), ``python``, each of
    LIBRARIES and ``compiler`` (:func:`compiler_version`)."""
    return {"aff": version("aff"), "source": source_digest(),
            "python": platform.python_version(), **{name: version(name) for name in LIBRARIES},
            "compiler": compiler_version()}
