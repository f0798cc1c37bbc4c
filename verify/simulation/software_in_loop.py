"""Software in the loop: the exported C step, compiled and loaded with ctypes, runs the plant.

``build_export`` compiles an export directory (``aff.design.export.c_code``)
into a shared library by running the export's own Makefile; :class:`CStepComputer`
calls that library's ``NAME_update`` through ctypes, with the interface of
``aff.design.dp.computer.DpComputer``, so ``aff.verify.simulation.vessel`` runs the
very code a DP computer would run. :func:`compare_runs` puts a C run beside
the Python reference's.
"""

import ctypes
import json
import os
import shlex
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np

from aff.design.dp.computer import ThrusterCommand
from aff.design.export.c_code import (check_target, export_design, move_into_place, staging_folder,
                                      validate_export)
from aff.design.export.fmu import fmi_headers, pack_fmu
from aff.design.export.plant import export_plant, plant_sources
from aff.models.errors import BuildError
from aff.verify.runtime import available_cores

SANITIZERS = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g", "-O0",
              "-fno-omit-frame-pointer")
"""Flags of a sanitized build (AddressSanitizer and UndefinedBehaviorSanitizer).

-O0 checks every load and store as written, and compiles the step five
times faster than -O1, whose variable tracking of the long step function
GCC gives up on and redoes.
"""


def compiler():
    """The C compiler command, as a list of words: ``$CC`` when set, else cc, gcc or clang.

    ``$CC`` may put a compiler cache before the compiler (``CC="ccache cc"``),
    as Make's own convention allows; the test suite builds through sccache
    this way.
    """
    words = shlex.split(os.environ.get("CC", ""))
    if words:
        if shutil.which(words[0]) is None:
            raise BuildError(f"CC={os.environ['CC']!r}: {words[0]} is not on PATH (or export "
                             "with --no-build and build elsewhere)")
        return words
    for candidate in ("cc", "gcc", "clang"):
        path = shutil.which(candidate)
        if path:
            return [path]
    raise BuildError("no C compiler (cc, gcc or clang) on PATH: set CC to one, or export "
                     "with --no-build and build elsewhere")


def make(directory, targets, flags=None, always=False):
    """Run the export's own Makefile: ``make CC=... [CFLAGS=...] TARGETS`` in ``directory``.

    Parameters
    ----------
    directory : path-like
        A directory written by ``aff.design.export.c_code.export_design``.
    targets : sequence of str
        Make targets (file names of the Makefile's rules, or PROGRAM for a PROGRAM.c).
    flags : sequence of str, optional
        Replace the Makefile's default CFLAGS (its optimisation level).
    always : bool
        Rebuild every target, even one Make thinks up to date (``make -B``).

    Raises
    ------
    BuildError
        If make or a compiler is missing, or the build fails (with make's output).
    """
    tool = shutil.which("make")
    if tool is None:
        raise BuildError("no make on PATH (the export builds with its Makefile)")
    command = [tool, f"-j{available_cores()}", f"CC={shlex.join(compiler())}"]
    if always:
        command.append("-B")
    if flags is not None:
        command.append(f"CFLAGS={' '.join(flags)}")
    result = subprocess.run(command + list(targets), cwd=directory, capture_output=True,
                            text=True)
    if result.returncode != 0:
        raise BuildError(f"make {' '.join(targets)} in {directory}: exit {result.returncode}\n"
                         f"{result.stdout}{result.stderr}")


def build_export(directory, flags=None, programs=()):
    """Compile an export into ``lib<NAME>.so`` (and ``programs``: "example", "selftest").

    Everything is rebuilt by the export's own Makefile, so these are the
    very objects an integrator's ``make`` produces.

    Parameters
    ----------
    directory : path-like
        A directory written by ``aff.design.export.c_code.export_design``.
    flags : sequence of str, optional
        CFLAGS replacing the Makefile's -O2 (``SANITIZERS``, say); the
        warning flags always apply.
    programs : sequence of str
        Which executables to link besides the library.

    Returns
    -------
    Path
        The shared library.

    Raises
    ------
    BuildError
    """
    directory = Path(directory)
    name = json.loads((directory / "manifest.json").read_text())["name"]
    library = directory / f"lib{name}.so"
    make(directory, [library.name, *(f"{name}_{program}" for program in programs)], flags,
         always=True)
    return library


class CStepComputer:
    """A DP computer backed by the exported C step (``NAME_update`` via ctypes).

    Parameters
    ----------
    library : path-like
        ``lib<NAME>.so`` from :func:`build_export`.
    manifest : dict
        The export's manifest.json.
    """

    def __init__(self, library, manifest):
        self.manifest = manifest
        name = manifest["name"]
        self._library = ctypes.CDLL(str(Path(library).resolve()))
        sizes = {f["name"]: f["size"] for f in manifest["inputs"]}
        outputs = {f["name"]: f["size"] for f in manifest["outputs"]}
        self.thrusters = outputs.get("thrust", 0)
        slots = max(self.thrusters, 1)

        class Input(ctypes.Structure):
            _fields_ = [("accelerations", ctypes.c_double * max(sizes.get("accelerations", 0), 1)),
                        ("position", ctypes.c_double * sizes["position"]),
                        ("heading", ctypes.c_double * sizes["heading"]),
                        ("gyro", ctypes.c_double * sizes["gyro"]),
                        ("reference", ctypes.c_double * 9),
                        ("thrust_feedback", ctypes.c_double * 3), ("engaged", ctypes.c_int),
                        ("references", ctypes.c_int), ("compasses", ctypes.c_int),
                        ("gyros", ctypes.c_int)]

        class Controller(ctypes.Structure):        # the leading members of NAME_controller
            _fields_ = [("state", ctypes.c_double * sizes["state"]),
                        ("tau", ctypes.c_double * 3), ("thrust", ctypes.c_double * slots),
                        ("angle", ctypes.c_double * slots), ("estimate", ctypes.c_double * 9),
                        ("status", ctypes.c_int)]

        size = getattr(self._library, f"{name}_controller_size")
        size.restype = ctypes.c_ulong
        self._memory = (ctypes.c_double * (size() // 8 + 1))()       # 8-byte aligned
        self._controller = ctypes.cast(self._memory, ctypes.POINTER(Controller)).contents
        self._input = Input()
        self._update = getattr(self._library, f"{name}_update")
        self._update.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        self._update.restype = ctypes.c_int
        getattr(self._library, f"{name}_init")(ctypes.byref(self._memory))
        view = np.ctypeslib.as_array
        self._views = {key: view(getattr(self._input, key)) for key in
                       ("accelerations", "position", "heading", "gyro", "reference",
                        "thrust_feedback")}
        self._outputs = {key: view(getattr(self._controller, key)) for key in
                         ("state", "tau", "thrust", "angle", "estimate")}
        self._has_accelerations = sizes.get("accelerations", 0) > 0

    @property
    def state(self):
        """The C state vector now (a copy)."""
        return self._outputs["state"].copy()

    @property
    def delta(self):
        """The controller's disturbance estimate [N, N, N m]."""
        return self._outputs["estimate"][6:9].copy()

    def step(self, measurement, reference, thrust_feedback, engaged=True):
        """One sample through the C step; the interface of ``DpComputer.step``."""
        views = self._views
        if self._has_accelerations:
            views["accelerations"][:] = measurement.accelerations
        fixes = np.asarray(measurement.position, dtype=float)
        views["position"][:fixes.size] = fixes
        self._input.references = fixes.size // 2
        headings = np.atleast_1d(np.asarray(measurement.heading, dtype=float))
        views["heading"][:headings.size] = headings
        self._input.compasses = headings.size
        rates = np.asarray(measurement.gyro, dtype=float)
        views["gyro"][:rates.size] = rates
        self._input.gyros = rates.size // 3
        views["reference"][:] = np.asarray(reference, dtype=float).ravel()
        views["thrust_feedback"][:] = thrust_feedback
        self._input.engaged = int(bool(engaged))
        status = self._update(ctypes.byref(self._memory), ctypes.byref(self._input))
        if status < 0:
            raise RuntimeError(f"{self.manifest['name']}_update failed")
        n, out = self.thrusters, self._outputs
        return ThrusterCommand(out["tau"].copy(), out["thrust"][:n].copy(),
                               out["angle"][:n].copy(), status)


RUN_SIGNALS = ("eta", "nu", "tau_command", "tau_applied", "delta")
"""The trajectories of a run that :func:`compare_runs` compares."""


def compare_runs(run, reference):
    """How far a run is from the reference run, signal by signal.

    For each signal of ``RUN_SIGNALS`` and each of its columns, the largest
    difference over the run divided by the largest magnitude of the
    reference's column (so a value crossing zero does not blow the ratio up).

    Returns
    -------
    dict
        ``max_rel_difference`` (the largest of all) and ``by_signal``.
    """
    by_signal = {}
    for signal in RUN_SIGNALS:
        ours, theirs = getattr(run, signal), getattr(reference, signal)
        scale = np.maximum(np.max(np.abs(theirs), axis=0), np.finfo(float).tiny)
        by_signal[signal] = float(np.max(np.max(np.abs(ours - theirs), axis=0) / scale))
    return {"max_rel_difference": max(by_signal.values()), "by_signal": by_signal}


def export_and_build(design, sample_time, directory, name=None, certificate=None, build=True,
                     flags=None, fmu=False):
    """Export a design, compile it and run its self test; report what was made and how fast.

    Everything happens in a staging folder beside ``directory``, which is
    moved into place only when complete: with ``build``, only when the
    export compiled and passed its self test. ``flags`` replace the
    Makefile's CFLAGS (-O2), as in :func:`build_export`. With ``fmu`` the
    export also holds NAME.fmu (``aff.design.export.fmu``), its binary built
    by the Makefile's ``fmu`` target.

    Returns
    -------
    dict
        ``directory``, ``name``, ``files``, ``export_s`` and the manifest's
        ``operations``; with ``build``, also ``compile_s`` (library, example
        and self test, at -O2 or ``flags``), the ``compiler`` command that took it (a
        compiler cache in ``$CC`` makes a repeated build quick), ``library``
        and the self test's last line; with ``fmu`` and ``build``, ``fmu`` (its path).

    Raises
    ------
    aff.design.export.c_code.ExportError, BuildError
    """
    validate_export(design, sample_time, name, certificate)
    check_target(directory)
    staging = staging_folder(directory)
    try:
        started = time.perf_counter()
        manifest = export_design(design, sample_time, staging / "export", name, certificate,
                                 fmu=fmu)
        report = {"directory": str(directory), "name": manifest["name"],
                  "export_s": time.perf_counter() - started,
                  "operations": manifest["operations"], "sample_time": manifest["sample_time"],
                  "certificate": manifest["certificate"]}
        if build:
            started = time.perf_counter()
            library = build_export(staging / "export", flags, programs=("example", "selftest"))
            report["compile_s"] = time.perf_counter() - started
            report["compiler"] = shlex.join(compiler())
            result = subprocess.run([str(staging / "export" / f"{manifest['name']}_selftest")],
                                    capture_output=True, text=True)
            if result.returncode != 0:
                raise BuildError(f"the self test failed: {result.stderr.strip()}")
            report["selftest"] = result.stdout.strip()
            report["library"] = str(Path(directory) / library.name)
            if fmu:
                report["fmu"] = str(Path(directory) / _build_fmu(staging / "export",
                                                                 manifest["name"]).name)
        report["files"] = sorted(p.name for p in (staging / "export").iterdir()
                                 if p.is_file() and p.suffix not in (".o", ".so", ".fmu")
                                 and not p.name.endswith(("_example", "_selftest")))
        move_into_place(staging / "export", directory)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return report


def _build_fmu(directory, name, sources=None):
    """Compile the FMU's binary with the export's Makefile and pack NAME.fmu; its path.

    ``sources``: the files the archive's ``sources/`` holds (default the DP computer's)."""
    headers = fmi_headers()
    make(directory, [f"FMI_INCLUDE={headers}", "fmu"])
    return pack_fmu(directory, name, Path(directory) / f"{name}_fmu.so", headers, sources)


def export_plant_fmu(vessel, dynamics, sample_time, substeps, directory, name=None):
    """Export the plant FMU (``aff.design.export.plant``), build its binary and pack NAME.fmu.

    As :func:`export_and_build`, everything happens in a staging folder beside
    ``directory``, moved into place only when the FMU is packed.

    Returns
    -------
    dict
        ``directory``, ``name``, ``fmu`` (its path), ``export_s`` and ``compile_s``.

    Raises
    ------
    aff.design.export.c_code.ExportError, BuildError
    """
    check_target(directory)
    staging = staging_folder(directory)
    try:
        started = time.perf_counter()
        manifest = export_plant(vessel, dynamics, sample_time, substeps, staging / "export",
                                name)
        exported = time.perf_counter()
        sources, headers = plant_sources(manifest["name"])
        packed = _build_fmu(staging / "export", manifest["name"], [*sources, *headers])
        report = {"directory": str(directory), "name": manifest["name"],
                  "fmu": str(Path(directory) / packed.name), "export_s": exported - started,
                  "compile_s": time.perf_counter() - exported}
        move_into_place(staging / "export", directory)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return report


def loop_timer_source(name, inputs, steps):
    """C source that times ``steps`` calls of NAME_update on fixed inputs; prints us per step.

    ``inputs`` maps the fields of NAME_input to their values (lists of floats;
    ``engaged`` an int). The state evolves from call to call as in a run.
    """
    fields = ", ".join(
        f".{key} = {{{', '.join(repr(float(v)) for v in np.ravel(value))}}}"
        if np.ndim(value) else f".{key} = {value!r}" for key, value in inputs.items())
    return f"""#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>

#include "{name}_controller.h"

static {name}_controller controller;

int main(void) {{
  const {name}_input input = {{{fields}}};
  struct timespec start, stop;
  long k;
  double seconds;
  {name}_init(&controller);
  for (k = 0; k < {steps} / 10; ++k) {name}_update(&controller, &input);
  clock_gettime(CLOCK_MONOTONIC, &start);
  for (k = 0; k < {steps}; ++k) {name}_update(&controller, &input);
  clock_gettime(CLOCK_MONOTONIC, &stop);
  seconds = (double) (stop.tv_sec - start.tv_sec) + 1e-9 * (double) (stop.tv_nsec - start.tv_nsec);
  printf("%.6f\\n", 1e6 * seconds / {steps});
  return controller.status < 0;
}}
"""


def time_c_loop(directory, inputs, steps=50000):
    """Microseconds per step of the built export called from a C loop (its Makefile's -O2)."""
    directory = Path(directory)
    name = json.loads((directory / "manifest.json").read_text())["name"]
    (directory / "loop_timer.c").write_text(loop_timer_source(name, inputs, steps))
    make(directory, ["loop_timer"])
    result = subprocess.run([str(directory / "loop_timer")], capture_output=True, text=True,
                            check=True)
    return float(result.stdout)
