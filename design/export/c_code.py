"""Export a design's DP computer step as C: CasADi's generated code plus a small wrapper.

``export_design`` writes, into one directory (built in a temporary sibling
and renamed into place, so a failed export leaves nothing behind; of an
earlier export there only the files it wrote are replaced, and anything
else in the folder is kept):

- ``NAME.c``, ``NAME.h``: CasADi's code of the step of ``aff.design.dp.step``,
  entry point ``NAME_step`` with its ``_work``, sparsity and name queries;
  every external symbol starts with ``NAME_``, so two controllers link into
  one binary;
- ``NAME_controller.h``, ``NAME_controller.c``: the wrapper, a struct that
  holds the state, the outputs and the step's work arrays (all static: the
  code allocates nothing), ``NAME_init``, ``NAME_update`` and
  ``NAME_status_name``;
- ``main.c``: an example loop; ``selftest.c``: random and adversarial inputs
  (NaN, infinities, huge values), checking every output stays finite;
- ``Makefile`` and ``CMakeLists.txt``; ``manifest.json`` (design and its
  hash, certificate figures when given one, sample time, the layouts with
  units, status bits, input limits, operation counts, generator versions,
  the files written);
  ``README.md``.

Every file but CasADi's two and the manifest is a template of
``templates/c/`` (listed in ``C_TEMPLATES``) rendered from the manifest by
``aff.design.export.rendering``; a new export target (an FMU, say) is a
new template folder and its list beside this one.
"""

import contextlib
import json
import os
import platform
import re
import shutil
import tempfile
from importlib.metadata import version
from pathlib import Path

import casadi as ca
import numpy as np

from aff.design.dp.computer import (GYRO_GATE, GYRO_RANGE, GYRO_REACQUIRE, HEADING_GATE,
                                    POSITION_GATE, RANGES, REACQUIRE_FIXES, TAU_LIMIT, status_bits)
from aff.design.dp.step import (input_layout, output_layout, pack_state, reference_computer,
                                state_layout, step_function)
from aff.design.export import fmu as fmu_export
from aff.design.export.rendering import render_templates
from aff.design.sensing import accelerometer_monitor
from aff.design.sensing.measurement_gate import STALE_TIME
from aff.models.errors import ExportError
from aff.models.sensors.compasses import MAX_COMPASSES
from aff.models.sensors.gyros import MAX_GYROS
from aff.models.sensors.position_references import MAX_REFERENCES

WARNINGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
"""Warning flags every file compiles with."""

GENERATED_EXCEPTION = ("-Wno-unused-parameter",)
"""The one exception, for CasADi's generated file alone (its unused ``iw``/``mem``)."""

FLOATING_POINT = ("-ffp-contract=off",)
"""No fused multiply-add: the C rounds as numpy does, so the two agree to the last bits."""

OPTIMISE = ("-O2",)

CODEGEN_OPTIONS = {"with_header": True, "static_aux": True}
"""CasADi's code generator options. ``static_aux`` makes its helpers (casadi_sq,
casadi_fmax, ...) static: compiled -fPIC for the shared library, a global helper
may be interposed, so the compiler calls each of the ~1400 uses instead of
inlining it, and every call spills the xmm registers (the step took about 1.4 times
as long)."""

FLOATING_OPERATIONS = ("OP_ADD", "OP_SUB", "OP_MUL", "OP_DIV", "OP_SQ", "OP_TWICE", "OP_NEG",
                       "OP_SQRT", "OP_SIN", "OP_COS", "OP_ATAN2", "OP_FABS", "OP_FMIN",
                       "OP_FMAX")
"""CasADi operations counted as floating-point operations of the step."""

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


NAME_LIMIT = 40
"""Longest export name [characters]; symbols and files add suffixes of up to 18 to it."""

C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while _Bool _Complex _Imaginary".split())
"""The keywords of C99: a name the generated function cannot take."""


def c_name(text):
    """A C identifier from a design name: "ads-aff" -> "ads_aff" (and "9lives" -> "aff_9lives")."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", text)
    return name if _IDENTIFIER.match(name) and not name.startswith("_") else "aff_" + name


def check_name(name):
    """Raise ExportError unless ``name`` can prefix every symbol and file of an export.

    A C identifier of at most ``NAME_LIMIT`` characters that is no C keyword and
    does not start with an underscore (reserved to the C implementation) or
    ``casadi_`` (the prefix of CasADi's own helpers in the generated file).
    """
    if not _IDENTIFIER.match(name):
        raise ExportError(f"--name: expected a C identifier (letters, digits, _), got {name!r}")
    if len(name) > NAME_LIMIT:
        raise ExportError(f"--name: expected at most {NAME_LIMIT} characters, got {len(name)} "
                          f"({name[:20]}...)")
    if name in C_KEYWORDS:
        raise ExportError(f"--name: {name!r} is a C keyword; choose another")
    if name.startswith(("_", "casadi_")):
        raise ExportError(f"--name: {name!r} starts with a reserved prefix (_ belongs to the C "
                          "implementation, casadi_ to CasADi's helpers); choose another")
    return name


def operation_counts(function):
    """(floating-point operations, all instructions) of one call of an SX function."""
    names = {getattr(ca, op) for op in FLOATING_OPERATIONS}
    flops = sum(1 for k in range(function.n_instructions()) if function.instruction_id(k) in names)
    return flops, function.n_instructions()


C_TEMPLATES = (("controller.h.in", "{name}_controller.h"),
               ("controller.c.in", "{name}_controller.c"),
               ("main.c.in", "main.c"), ("selftest.c.in", "selftest.c"),
               ("Makefile.in", "Makefile"), ("CMakeLists.txt.in", "CMakeLists.txt"),
               ("README.md.in", "README.md"))
"""The C target's templates (``templates/c/``) and the files they become."""

STATUS_TEXT = {
    "accelerometers": "the suite gives no acceleration (two accelerometers out, or a second "
                      "fault the others cannot isolate): the last (a_co, alpha) is reused, and "
                      "AFF falls back to integral action: Delta advances by K_I z_2 instead of "
                      "the rejection filter's injection (bumpless; the filter takes over again "
                      "from the Delta reached)",
    "accelerometer:": "this accelerometer is left out of the sample: its reading is lost, stale "
                     "(identical to the last), a wild point, or it is excluded as faulty (until "
                     "it has agreed with the others for the return time); (a_co, alpha) come "
                     "from the others and the gyro",
    "position": "no position reference is good in this sample (AFF: none gives a new fix "
                "that is used, or holds one that was): the observer predicts without a fix "
                "(it dead-reckons on the accelerometers), the nPID holds the last fix (its "
                "median of the references jumped more than the position gate per NED axis from "
                "the last fix used; after the reacquire count of such fixes in a row, the next "
                "one is used)",
    "position:": "this position reference is not good: its fix is lost, frozen (repeated "
                 "for the stale time; a repeat before then is held, and keeps this bit as "
                 "the last new fix left it), beyond the observer's NIS gate against its "
                 "prediction "
                 "(four such fixes in a row exclude the reference until its "
                 "fixes have passed the gate for the return time), or, for the nPID, more "
                 "than the position gate from the median of the references",
    "heading": "no compass is good in this sample (AFF: the heading filter's heading stands "
               "in; nPID: the last good heading); else the heading is the mean of the good "
               "compasses' headings: those the heading filter takes, and those held after a "
               "reading it took (AFF), or the median of the usable compasses (nPID)",
    "compass:": "this compass is not good: its heading is lost, frozen (repeated for the "
                "stale time; AFF: a repeat before then is held, and keeps this bit as the "
                "last new reading left it), beyond the heading filter's gate against "
                "its prediction (four such readings in a row exclude the compass until it has "
                "agreed for the return time), or, for the nPID, more than the heading gate from "
                "the median of the compasses",
    "gyro": "no gyro is voted (AFF: the median of the gyros the vote takes is the rate), its "
            "norm times h exceeds the gyro range, or it differs more "
            "than the gyro gate from the observer's predicted rate on some axis: the last good "
            "rate is used, with no rate update (after the gyro reacquire count of gated readings "
            "in a row, the next one is used); or the heading filter does not take its yaw rate "
            "(beyond its gate, or the gyro excluded until it agrees again at its pre-fault "
            "bias: the filter's rate is used), or takes it less a drift it has found",
    "gyro:": "this gyro is left out of the vote: lost, beyond the gyro range, frozen "
             "(identical to its last reading), more than the vote's gate from the median of "
             "the gyros, or excluded (four such readings in a row, until it has agreed for "
             "the return time)",
    "reference": "the reference is lost: the last good reference is used",
    "thrust_feedback": "the thrust feedback is lost: the last command stands in for it",
    "output": "the command came out non-finite: the last good command is repeated",
    "observer": "the observer's state or covariance held a non-finite value or one beyond "
                "any vessel's motion (both restarted from their initial values), or its "
                "innovation covariance was not positive definite (its covariance restarted "
                "from the initial one, and this sample's update was skipped)",
}
"""What the step does when each status bit is set, for the export's README."""


def macro_key(text):
    """The macro spelling of a layout block's name: "delta_previous" -> "DELTA_PREVIOUS"."""
    return re.sub(r"\W", "_", text).upper()


def limits():
    """The input ranges and limits of ``aff.design.dp.computer``, by macro suffix."""
    values = {f"range_{group}": value for group, value in RANGES.items()}
    values.update(gyro_range=GYRO_RANGE, gyro_gate=GYRO_GATE, gyro_reacquire=GYRO_REACQUIRE,
                  position_gate=POSITION_GATE, reacquire_fixes=REACQUIRE_FIXES,
                  heading_gate=HEADING_GATE,
                  tau_limit=TAU_LIMIT)
    values.update(stale_time=STALE_TIME)
    values.update({f"monitor_{key.lower()}": getattr(accelerometer_monitor, key) for key in (
        "BASELINE_TIME", "WINDOW_TIME", "WILD_MEMORY", "WILD_LIMIT", "STALE_LIMIT",
        "RETURN_TIME")})
    return values


def template_fields(manifest, initial_state):
    """The values the C templates refer to: an export's manifest and this module's flags.

    Parameters
    ----------
    manifest : dict
        As :func:`export_design` writes it to manifest.json.
    initial_state : sequence of float
        The step's state at rest, for ``NAME_init``.

    Returns
    -------
    dict
        Field name -> text, for ``aff.design.export.rendering.render_templates``.
    """
    name = manifest["name"]
    upper = name.upper()
    sizes = {f["name"]: f["size"] for f in manifest["inputs"] + manifest["outputs"]}
    accelerations, thrusters = sizes.get("accelerations", 0), sizes.get("thrust", 0)
    bits = manifest["status_bits"]
    return {
        "name": name, "NAME": upper, "design_name": manifest["design"]["name"],
        "design_digest": manifest["design"]["digest"],
        "aff_version": manifest["generator"]["aff"],
        "casadi_version": manifest["generator"]["casadi"],
        "sample_time": repr(manifest["sample_time"]),
        "state_size": str(sum(f["size"] for f in manifest["state"])),
        "acceleration_count": str(accelerations), "thruster_count": str(thrusters),
        "max_references": str(MAX_REFERENCES), "max_compasses": str(MAX_COMPASSES),
        "max_gyros": str(MAX_GYROS),
        "acceleration_slots": str(max(accelerations, 1)),
        "thruster_slots": str(max(thrusters, 1)),
        "state_offsets": "\n".join(
            f"#define {upper}_{macro_key(f['name'])}_OFFSET {f['offset']}  "
            f"/* {f['size']} x [{f['unit']}]: {f['description']} */" for f in manifest["state"]),
        "status_macros": "\n".join(f"#define {upper}_STATUS_{macro_key(key)} {bit}"
                                    for key, bit in bits.items()),
        "status_cases": "\n".join(f'    case {bit}: return "{key}";' for key, bit in bits.items()),
        "status_table": "\n".join(f"| {bit} | `{upper}_STATUS_{macro_key(key)}` | "
                                   f"{STATUS_TEXT[key.split(':')[0] + ':' * (':' in key)]} |"
                                   for key, bit in bits.items()),
        "last_status_bit": str(max(bits.values())),
        "limit_macros": "\n".join(f"#define {upper}_{key.upper()} {value!r}"
                                   for key, value in manifest["limits"].items()),
        "work_arg": str(manifest["work"]["arg"]), "work_res": str(manifest["work"]["res"]),
        "work_iw": str(max(manifest["work"]["iw"], 1)),
        "work_w": str(max(manifest["work"]["w"], 1)),
        "initial_state": ",\n  ".join(", ".join(repr(float(v)) for v in initial_state[i:i + 4])
                                       for i in range(0, len(initial_state), 4)),
        "accelerations_argument": "input->accelerations" if accelerations else "0",
        "thrust_result": "controller->thrust" if thrusters else "0",
        "angle_result": "controller->angle" if thrusters else "0",
        "controller_bytes": str(manifest["controller_bytes"]),
        "warning_flags": " ".join(WARNINGS + FLOATING_POINT),
        "cmake_warning_flags": " ".join(WARNINGS[1:] + FLOATING_POINT),
        "optimise_flags": " ".join(OPTIMISE),
        "generated_file_flags": " ".join(GENERATED_EXCEPTION),
    }


RESERVED_NAMES = ("main", "selftest", "loop_timer", "all", "clean", "help", "install", "test",
                  "package", "m", "fmu")
"""Names that collide with a file the export or the bench writes, or with a Make or CMake target."""


def check_target(directory):
    """Refuse a folder that an export may not replace: only an empty one or an earlier export.

    Raises
    ------
    ExportError
        If ``directory`` is a file, or a non-empty folder without an aff manifest.json.
    """
    target = Path(directory)
    if not target.exists():
        return
    if not target.is_dir():
        raise ExportError(f"{target}: exists and is not a folder")
    if not any(target.iterdir()):
        return
    try:
        manifest = json.loads((target / "manifest.json").read_text())
    except (OSError, ValueError):
        manifest = None
    if not (isinstance(manifest, dict) and "entry_point" in manifest
            and "aff" in (manifest.get("generator") or {})):
        raise ExportError(f"{target}: is a non-empty folder that holds no aff export (no "
                          "manifest.json written by aff export); choose another --out")


def staging_folder(directory):
    """A new empty folder beside ``directory``, to build in before :func:`move_into_place`."""
    target = Path(directory).resolve()
    target.parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))


def _written_files(directory):
    """The files the export in ``directory`` wrote: its manifest's ``files`` (none if it
    lists none)."""
    try:
        listed = json.loads((Path(directory) / "manifest.json").read_text()).get("files", [])
    except (OSError, ValueError, AttributeError):
        return set()
    return {name for name in listed if isinstance(name, str)} if isinstance(listed, list) else set()


def move_into_place(staging, directory):
    """Put a finished folder at ``directory``, replacing an earlier export there.

    Only what the earlier export wrote (its manifest's ``files``) goes with
    it: anything else in its folder (a user's notes, a build's products) is
    moved into the new one, unless the new export writes a file of that
    name. Nothing the export did not write is deleted.
    """
    target = Path(directory).resolve()
    check_target(target)
    os.chmod(staging, 0o755)
    if not target.exists():
        Path(staging).rename(target)
        return
    written = _written_files(target)
    retired = Path(tempfile.mkdtemp(prefix=f".{target.name}.old.", dir=target.parent))
    target.rename(retired / "export")          # the earlier export is out of the way ...
    Path(staging).rename(target)               # ... for as short a time as two renames take
    for entry in (retired / "export").iterdir():
        if entry.name not in written and not (target / entry.name).exists():
            entry.rename(target / entry.name)
    shutil.rmtree(retired)


def validate_export(design, sample_time, name=None, certificate=None):
    """Check what an export needs before anything is written: (name, reference computer).

    Raises
    ------
    ExportError
        If the name is not a usable C identifier, the design cannot be
        exported, or the certificate belongs to another design.
    """
    name = check_name(c_name(design.name) if name is None else name)
    if name in RESERVED_NAMES:
        raise ExportError(f"--name: {name!r} is taken by a file of the export; choose another")
    if certificate is not None and certificate.get("design_digest") != design.digest:
        raise ExportError("--certificate: it certifies another design (its design_digest "
                          "differs from this design's)")
    try:
        return name, reference_computer(design, sample_time)
    except ValueError as error:
        raise ExportError(str(error)) from None


def export_design(design, sample_time, directory, name=None, certificate=None, fmu=False):
    """Write the C export of a design into ``directory`` (an earlier export there is replaced).

    The files are written into a staging folder beside ``directory`` and
    moved into place when complete, so a failure leaves nothing behind.

    Parameters
    ----------
    design : aff.design.design_file.Design
    sample_time : float
        h [s] the step is generated for.
    directory : path-like
    name : str, optional
        Prefix of every symbol and file; default from the design's name.
    certificate : dict, optional
        A certificate of ``aff.verify.certificates.certificate`` for this design; its figures
        go into the manifest.
    fmu : bool
        Also write the sources of an FMI 2.0 co-simulation FMU (``aff.design.export.fmu``):
        NAME_fmi2.c, modelDescription.xml and buildDescription.xml; the manifest's ``fmu``
        says what its archive will be.

    Returns
    -------
    dict
        The manifest.

    Raises
    ------
    ExportError
        As :func:`validate_export`, or if ``directory`` holds something else
        (:func:`check_target`).
    """
    name, computer = validate_export(design, sample_time, name, certificate)
    check_target(directory)
    if fmu:                                      # before any work
        fmu_export.fmu_platform()
        fmu_export.fmi_headers()
    function = step_function(design, sample_time, f"{name}_step")
    flops, instructions = operation_counts(function)
    with staged(directory) as staging:
        generate_c(name, [function], staging)
        manifest = _manifest(name, design, sample_time, function, flops, instructions,
                             certificate)
        fields = template_fields(manifest, pack_state(computer))
        files = render_templates("c", C_TEMPLATES, fields)
        if fmu:
            files.update(_fmu_sources(manifest, fields, design))
        write_files(staging, files, manifest, [f"{name}.fmu"] if fmu else [])
    return manifest


@contextlib.contextmanager
def staged(directory):
    """A new folder to write an export into, moved into place at ``directory`` when the block
    ends (:func:`move_into_place`) and removed if it fails: nothing is left half-written."""
    staging = staging_folder(directory)
    try:
        yield staging
        move_into_place(staging, directory)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def generate_c(name, functions, folder):
    """CasADi's NAME.c and NAME.h of ``functions`` in ``folder`` (``CODEGEN_OPTIONS``)."""
    generator = ca.CodeGenerator(f"{name}.c", CODEGEN_OPTIONS)
    for function in functions:
        generator.add(function)
    generator.generate(str(folder) + "/")


def write_files(folder, files, manifest, products=()):
    """Write ``files`` ({name: text}) and manifest.json into ``folder``; the manifest's
    ``files`` lists them, CasADi's NAME.c and NAME.h and ``products`` (what a build adds)."""
    name = manifest["name"]
    manifest["files"] = sorted({*files, "manifest.json", f"{name}.c", f"{name}.h", *products})
    everything = {**files, "manifest.json": json.dumps(manifest, indent=2) + "\n"}
    for file_name, text in everything.items():
        (Path(folder) / file_name).write_text(text)


def _fmu_sources(manifest, fields, design):
    """The FMU's files of an export, {name: text}; notes the FMU in the manifest."""
    name = manifest["name"]
    variables = fmu_export.fmu_variables(manifest, [sensor.name for sensor in
                                                    design.suite.sensors] if design.suite else [])
    manifest["fmu"] = {"fmi_version": "2.0", "kind": "co-simulation", "file": f"{name}.fmu",
                       "guid": fmu_export.guid(manifest), "platform": fmu_export.fmu_platform(),
                       "variables": len(variables)}
    return {f"{name}_fmi2.c": fmu_export.fmu_wrapper(manifest, fields, variables),
            "modelDescription.xml": fmu_export.model_description(
                manifest, variables, design.description),
            "buildDescription.xml": fmu_export.build_description(name)}


def _controller_bytes(function, design):
    """sizeof(NAME_controller) on an LP64 machine (8-byte doubles, pointers, casadi_int)."""
    state = state_layout(design).size
    thrusters = max(len(design.vessel.thrusters), 1)
    doubles = 2 * state + 3 + 2 * thrusters + 9 + 1 + max(function.sz_w(), 1)
    return 8 * (doubles + function.sz_arg() + function.sz_res() + max(function.sz_iw(), 1) + 1)


def _manifest(name, design, sample_time, function, flops, instructions, certificate):
    figures = None
    if certificate is not None:
        figures = {key: certificate.get(key) for key in
                   ("certified", "decay_rate", "decay_rate_nominal", "iss_gain", "l2_gain",
                    "iss_gain_d_dot", "l2_gain_d_dot", "with_actuators", "sample_time")
                   if key in certificate}
    return {
        "name": name,
        "entry_point": f"{name}_step",
        "design": {"name": design.name, "description": design.description,
                   "digest": design.digest, "law": design.law,
                   "rejection": design.rejection, "document": design.document},
        "certificate": figures,
        "sample_time": float(sample_time),
        "inputs": input_layout(design).as_json(),
        "outputs": output_layout(design).as_json(),
        "state": state_layout(design).as_json(),
        "status_bits": status_bits(design),
        "limits": limits(),
        "operations": {"floating_point": flops, "instructions": instructions},
        "work": {"arg": function.sz_arg(), "res": function.sz_res(), "iw": function.sz_iw(),
                 "w": function.sz_w()},
        "controller_bytes": _controller_bytes(function, design),
        "compile_flags": {"all": list(WARNINGS + FLOATING_POINT + OPTIMISE),
                          "generated_file_only": list(GENERATED_EXCEPTION)},
        "generator": {"aff": version("aff"), "casadi": ca.__version__,
                      "numpy": np.__version__, "python": platform.python_version()},
    }
