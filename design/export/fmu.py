"""The DP computer as an FMI 2.0 co-simulation FMU, around the same generated step and wrapper.

An FMU is a zip archive: ``modelDescription.xml`` (every variable with its
value reference, unit and description), ``binaries/linux64/NAME.so``,
``sources/`` to build it elsewhere and ``documentation/index.html``. This
module writes the sources an export gains for it (the FMI wrapper
``NAME_fmi2.c`` from ``templates/fmu``, the model and build descriptions)
and packs a built binary into the archive; the build itself is the export
Makefile's ``fmu`` target, with the FMI headers of fmpy (a maintained FMI
library that ships the standard's headers), not copies of our own.

Variables. The Real inputs are the step's: accelerometer readings, the fixes
of each position reference slot, each compass's heading, each gyro's rate,
the reference (eta_d, eta_d', eta_d'') and the thrust feedback; ``engaged``
is a Boolean input; ``references``, ``compasses`` and ``gyros`` (how many
slots are connected) are fixed Integer parameters. The outputs are tau, each
thruster's force and angle, the estimate (eta, nu, Delta) and the status
bits (an Integer). Value references number each type from 0 in that order.
The communication step must be a multiple of the sample time (the FMU runs
that many updates on the inputs held); ``canHandleVariableCommunicationStepSize``
is false.

Timing. ``fmi2DoStep(t, h)`` updates the controller with the inputs set at t;
its outputs are then those of that update, and FMI's co-simulation masters
apply them from t + h. That is one sample of delay more than the loop
``aff simulate`` verifies, whose command acts from the sample it was computed
at (the FMU's own loop test, ``aff.verify.simulation.fmu_in_loop``, applies
them at t, as the C step in the loop does). The outputs therefore declare no
direct dependency on the inputs (``dependencies=""``): they change only in
``fmi2DoStep``, so a master sees no algebraic loop through the plant.
"""

import hashlib
import html
import sys
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from string import Template
from xml.etree import ElementTree

from aff.design.export.rendering import template_text
from aff.models.errors import ExportError
from aff.models.sensors.accelerometers import GRAVITY
from aff.models.sensors.compasses import MAX_COMPASSES
from aff.models.sensors.gyros import MAX_GYROS
from aff.models.sensors.position_references import MAX_REFERENCES

PLATFORMS = {("linux", True): "linux64"}
"""FMI platform folders by (sys.platform, 64-bit): where the binary built here goes. Only
Linux's is built for now; elsewhere an FMU can be compiled from its sources/."""


def fmu_platform():
    """The FMI platform folder of a binary built on this machine ("linux64").

    Raises
    ------
    ExportError
        On a platform this export does not build FMU binaries for.
    """
    key = (sys.platform if sys.platform != "linux2" else "linux", sys.maxsize > 2 ** 32)
    if key not in PLATFORMS:
        raise ExportError(f"--fmu: builds the binary of {', '.join(PLATFORMS.values())} only; "
                          f"this is {sys.platform} ({'64' if key[1] else '32'}-bit)")
    return PLATFORMS[key]

UNITS = {"m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
         "rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "rad/s2": {"rad": 1, "s": -2},
         "N": {"kg": 1, "m": 1, "s": -2}, "N.m": {"kg": 1, "m": 2, "s": -2}}
"""The units the variables use, as exponents of SI base units (FMI's UnitDefinitions)."""

_AXES = {"eta": (("x", "m"), ("y", "m"), ("psi", "rad")),
         "eta_dot": (("x", "m/s"), ("y", "m/s"), ("psi", "rad/s")),
         "eta_ddot": (("x", "m/s2"), ("y", "m/s2"), ("psi", "rad/s2")),
         "nu": (("u", "m/s"), ("v", "m/s"), ("r", "rad/s")),
         "force": (("X", "N"), ("Y", "N"), ("N", "N.m"))}


@dataclass(frozen=True)
class Variable:
    """One scalar variable of the model description."""

    name: str
    kind: str                  # Real, Integer or Boolean
    reference: int             # value reference, per kind
    causality: str             # input, output or parameter
    variability: str           # discrete, or fixed for a parameter
    description: str
    unit: str = ""
    start: object = None
    most: int = 0              # a parameter's largest value
    dependencies: tuple = ()   # an output's direct dependencies: names of inputs
    initial: tuple = ()        # what an output is computed from at initialisation, if not
                               # its start: names of inputs or parameters


LOG_CATEGORIES = {"logStatusError": "a call refused, with the reason",
                  "logAll": "everything (with fmi2SetDebugLogging on)"}
"""The categories the FMU logs under (the wrapper's ``say``)."""


def _real_inputs(manifest, sensors):
    """(name, unit, description, start) of each Real input, in the step's order."""
    sizes = {field["name"]: field["size"] for field in manifest["inputs"]}
    rows = []
    for index in range(sizes.get("accelerations", 0) // 3):
        sensor = sensors[index] if index < len(sensors) else f"{index + 1}"
        rows += [(f"accelerometer[{index + 1}].{axis}", "m/s2",
                  f"specific force read by accelerometer {sensor!r}, body {axis}", start)
                 for axis, start in (("x", 0.0), ("y", 0.0), ("z", -GRAVITY))]
    for slot in range(sizes["position"] // 2):
        rows += [(f"position_reference[{slot + 1}].{axis}", "m",
                  f"{axis} in NED of position reference slot {slot + 1}", 0.0) for axis in "xy"]
    rows += [(f"compass[{slot + 1}].psi", "rad", f"heading from compass slot {slot + 1}", 0.0)
             for slot in range(sizes["heading"])]
    for slot in range(sizes["gyro"] // 3):
        rows += [(f"gyro[{slot + 1}].{axis}", "rad/s",
                  f"angular rate {axis} from rate gyro slot {slot + 1}", 0.0) for axis in "pqr"]
    for block, name, text in (("eta", "eta_d", "eta_d"), ("eta_dot", "eta_d_dot", "eta_d'"),
                              ("eta_ddot", "eta_d_ddot", "eta_d''")):
        rows += [(f"{name}.{axis}", unit, f"reference {text}, {axis}", 0.0)
                 for axis, unit in _AXES[block]]
    rows += [(f"thrust_feedback.{axis}", unit, f"tau_o the thrusters produce now, {axis}", 0.0)
             for axis, unit in _AXES["force"]]
    return rows


def _real_outputs(manifest):
    """(name, unit, description) of each Real output, in the order the wrapper writes them."""
    thrusters = {field["name"]: field["size"] for field in manifest["outputs"]}.get("thrust", 0)
    rows = [(f"tau.{axis}", unit, f"commanded generalized force, {axis}")
            for axis, unit in _AXES["force"]]
    for index in range(thrusters):
        rows += [(f"thruster[{index + 1}].thrust", "N", f"force of thruster {index + 1}"),
                 (f"thruster[{index + 1}].angle", "rad", f"angle of thruster {index + 1}")]
    for block, text in (("eta", "eta_hat"), ("nu", "nu_hat"), ("force", "delta_hat")):
        rows += [(f"{text}.{axis}", unit, f"estimate {text}, {axis}")
                 for axis, unit in _AXES[block]]
    return rows


def fmu_variables(manifest, sensors=()):
    """The FMU's variables for an export's manifest (module docstring).

    Parameters
    ----------
    manifest : dict
        As ``aff.design.export.c_code.export_design`` returns it.
    sensors : sequence of str
        The accelerometers' names, for the descriptions.

    Returns
    -------
    list of Variable
    """
    inputs, outputs = _real_inputs(manifest, list(sensors)), _real_outputs(manifest)
    variables = [Variable(name, "Real", k, "input", "discrete", text, unit, start)
                 for k, (name, unit, text, start) in enumerate(inputs)]
    variables += [Variable(name, "Real", len(inputs) + k, "output", "discrete", text, unit, 0.0)
                  for k, (name, unit, text) in enumerate(outputs)]
    variables += [Variable(name, "Integer", k, "parameter", "fixed",
                           f"{what} connected: the first 1 to {most} slots", start=1,
                           most=most)
                  for k, (name, what, most) in enumerate((
                      ("references", "position references", MAX_REFERENCES),
                      ("compasses", "compasses", MAX_COMPASSES),
                      ("gyros", "rate gyros", MAX_GYROS)))]
    variables.append(Variable("status", "Integer", 3, "output", "discrete",
                              "sum of the status bits of the last update (documentation)",
                              start=0))
    variables.append(Variable("engaged", "Boolean", 0, "input", "discrete",
                              "DP engaged; false: only the estimator runs", start=False))
    return variables


def guid(manifest):
    """The FMU's GUID: a UUID from the design digest, the sample time, the name and aff's version,
    so that any change of what the model description says gives another."""
    key = (f"{manifest['design']['digest']}:{manifest['sample_time']!r}:{manifest['name']}:"
           f"{manifest['generator']['aff']}")
    return "{" + str(uuid.UUID(hex=hashlib.sha256(key.encode()).hexdigest()[:32])) + "}"


def model_description(manifest, variables, design_description=""):
    """modelDescription.xml of the DP computer's FMU, as text (:func:`describe_model`)."""
    return describe_model(
        manifest["design"]["name"], manifest["name"], guid(manifest),
        design_description or f"DP computer of {manifest['design']['name']}",
        manifest["generator"], manifest["sample_time"], source_files(manifest["name"]),
        variables)


def describe_model(model_name, identifier, unique_id, description, generator, sample_time,
                   sources, variables):
    """modelDescription.xml of a co-simulation FMU, as text.

    Parameters
    ----------
    model_name, identifier, unique_id, description : str
        ``modelName``, ``modelIdentifier`` (the binary's name), ``guid``, ``description``.
    generator : dict
        With the versions of ``aff`` and ``casadi``.
    sample_time : float
        The default (and smallest) communication step [s].
    sources : sequence of str
        The C files of the binary.
    variables : sequence of Variable
        An output lists the inputs it depends on directly (``dependencies``), and what it is
        computed from at initialisation when that is not its start (``initial``).
    """
    root = ElementTree.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model_name, "guid": unique_id,
        "description": description,
        "generationTool": f"aff {generator['aff']} (CasADi {generator['casadi']})",
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0"})
    co_simulation = ElementTree.SubElement(root, "CoSimulation", {
        "modelIdentifier": identifier, "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "false", "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "false", "canGetAndSetFMUstate": "false",
        "canSerializeFMUstate": "false", "providesDirectionalDerivative": "false"})
    listed = ElementTree.SubElement(co_simulation, "SourceFiles")   # FMI 2's build list
    for source in sources:
        ElementTree.SubElement(listed, "File", {"name": source})
    units = ElementTree.SubElement(root, "UnitDefinitions")
    for name in sorted({v.unit for v in variables if v.unit}):
        unit = ElementTree.SubElement(units, "Unit", {"name": name})
        ElementTree.SubElement(unit, "BaseUnit", {key: str(value)
                                                  for key, value in UNITS[name].items()})
    categories = ElementTree.SubElement(root, "LogCategories")
    for category, text in LOG_CATEGORIES.items():
        ElementTree.SubElement(categories, "Category", {"name": category, "description": text})
    ElementTree.SubElement(root, "DefaultExperiment", {"startTime": "0.0",
                                                       "stepSize": repr(float(sample_time))})
    scalars = ElementTree.SubElement(root, "ModelVariables")
    for variable in variables:
        attributes = {"name": variable.name, "valueReference": str(variable.reference),
                      "description": variable.description, "causality": variable.causality,
                      "variability": variable.variability}
        calculated = bool(variable.dependencies or variable.initial)
        if variable.causality == "output":
            attributes["initial"] = "calculated" if calculated else "exact"
        scalar = ElementTree.SubElement(scalars, "ScalarVariable", attributes)
        typed = {} if calculated else {"start": _xml_value(variable.start)}
        if variable.unit:
            typed["unit"] = variable.unit
        if variable.causality == "parameter" and variable.kind == "Integer":
            typed.update(min="1", max=str(variable.most))
        ElementTree.SubElement(scalar, variable.kind, typed)
    structure = ElementTree.SubElement(root, "ModelStructure")
    outputs = ElementTree.SubElement(structure, "Outputs")
    index_of = {variable.name: index for index, variable in enumerate(variables, start=1)}
    for index, variable in enumerate(variables, start=1):
        if variable.causality == "output":           # "": set by fmi2DoStep only
            ElementTree.SubElement(outputs, "Unknown", {"index": str(index), "dependencies": (
                " ".join(str(index_of[name]) for name in variable.dependencies))})
    calculated = [(index, variable) for index, variable in enumerate(variables, start=1)
                  if variable.causality == "output" and (variable.dependencies
                                                          or variable.initial)]
    if calculated:                     # computed when asked, in initialisation mode too
        initial = ElementTree.SubElement(structure, "InitialUnknowns")
        for index, variable in calculated:
            ElementTree.SubElement(initial, "Unknown", {"index": str(index), "dependencies": (
                " ".join(str(index_of[name]) for name in (variable.initial
                                                          or variable.dependencies)))})
    ElementTree.indent(root)
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            + ElementTree.tostring(root, encoding="unicode") + "\n")


def _xml_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(float(value)) if isinstance(value, float) else str(value)


def build_description(name, sources=None):
    """sources/buildDescription.xml: the C files to compile into the FMU's binary elsewhere
    (default: the DP computer's, :func:`source_files`)."""
    root = ElementTree.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    configuration = ElementTree.SubElement(root, "BuildConfiguration", {"modelIdentifier": name})
    files = ElementTree.SubElement(configuration, "SourceFileSet", {"language": "C99"})
    for source in sources or source_files(name):
        ElementTree.SubElement(files, "SourceFile", {"name": source})
    ElementTree.SubElement(configuration, "Library", {"name": "m"})
    ElementTree.indent(root)
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            + ElementTree.tostring(root, encoding="unicode") + "\n")


def source_files(name):
    """The C files of the FMU's binary: the generated step, its wrapper and the FMI wrapper."""
    return [f"{name}.c", f"{name}_controller.c", f"{name}_fmi2.c"]


def fmi_headers():
    """The folder of the FMI 2 headers fmpy ships (fmi2Functions.h and the rest).

    Raises
    ------
    ExportError
        If fmpy is not installed.
    """
    try:
        import fmpy  # the FMI headers come with it; only an FMU export needs it
    except ImportError:
        raise ExportError("--fmu: the FMU needs the FMI headers that fmpy ships: "
                          "pip install 'aff[fmu]' (or fmpy)") from None
    folder = Path(fmpy.__file__).parent / "c-code"
    if not (folder / "fmi2Functions.h").is_file():
        raise ExportError(f"--fmu: fmpy at {folder.parent} has no c-code/fmi2Functions.h")
    return folder


def fmi2_source(model_part, fields):
    """An FMU's NAME_fmi2.c: the head every aff FMU shares, the model's part (a template named in
    ``templates/``) and the shared tail (``templates/fmu/fmi2_head.c.in``, ``fmi2_tail.c.in``),
    rendered with ``fields``: ``summary``, ``guid``, ``aff_version`` and the part's own."""
    folder, name = model_part
    return Template("\n".join((template_text("fmu", "fmi2_head.c.in"),
                               template_text(folder, name),
                               template_text("fmu", "fmi2_tail.c.in")))).substitute(fields)


def fmu_wrapper(manifest, fields, variables):
    """NAME_fmi2.c: the FMI 2 functions around NAME_update (``templates/fmu/fmi2.c.in``, within
    :func:`fmi2_source`).

    ``fields`` are the C templates' (``aff.design.export.c_code.template_fields``).
    """
    inputs = [v for v in variables if v.kind == "Real" and v.causality == "input"]
    outputs = [v for v in variables if v.kind == "Real" and v.causality == "output"]
    return fmi2_source(("fmu", "fmi2.c.in"), dict(
        fields, summary=f"{manifest['name']}: the DP computer of design "
                        f"\"{manifest['design']['name']}\"",
        real_inputs=str(len(inputs)), real_outputs=str(len(outputs)),
        guid=guid(manifest), start_inputs=",\n  ".join(repr(float(v.start)) for v in inputs),
        gather_input=_copy_lines(manifest["inputs"], "input->{name}[{k}] = real[{i}];",
                                 ("accelerations", "position", "heading", "gyro", "reference",
                                  "thrust_feedback")),
        scatter_output=_copy_lines(manifest["outputs"], "real[{i}] = controller->{name}[{k}];",
                                   ("tau", "thrust", "angle", "estimate"), interleave=True)))


def _copy_lines(layout, pattern, names, interleave=False):
    """C statements copying the fields ``names`` of ``layout`` to or from the flat array.

    With ``interleave``, thrust and angle alternate per thruster, as the
    variables list them."""
    sizes = {field["name"]: field["size"] for field in layout}
    order = []
    for name in names:
        if interleave and name == "angle":
            continue
        if interleave and name == "thrust":
            for k in range(sizes.get("thrust", 0)):
                order += [("thrust", k), ("angle", k)]
            continue
        order += [(name, k) for k in range(sizes.get(name, 0))]
    return "\n".join("  " + pattern.format(name=name, k=k, i=i)
                     for i, (name, k) in enumerate(order))


def documentation(readme):
    """documentation/index.html: the export's README, as preformatted text."""
    return ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>README</title></head>"
            f"<body><pre>{html.escape(readme)}</pre></body></html>\n")


def pack_fmu(directory, name, binary, headers, sources=None):
    """Write ``directory``/NAME.fmu from the export in ``directory`` and the built ``binary``.

    The archive holds modelDescription.xml, binaries/linux64/NAME.so, the
    ``sources`` (default the DP computer's C files and headers) with the FMI
    headers they include and buildDescription.xml, and
    documentation/index.html. It is written to a temporary file and renamed.

    Returns
    -------
    Path
        The FMU.
    """
    directory = Path(directory)
    target = directory / f"{name}.fmu"
    temporary = directory / f".{name}.fmu.partial"
    with zipfile.ZipFile(temporary, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.write(directory / "modelDescription.xml", "modelDescription.xml")
        archive.write(binary, f"binaries/{fmu_platform()}/{name}.so")
        for source in sources or [*source_files(name), f"{name}.h", f"{name}_controller.h"]:
            archive.write(directory / source, f"sources/{source}")
        for header in sorted(Path(headers).glob("fmi2*.h")):
            archive.write(header, f"sources/{header.name}")
        archive.write(directory / "buildDescription.xml", "sources/buildDescription.xml")
        archive.writestr("documentation/index.html",
                         documentation((directory / "README.md").read_text()))
    temporary.replace(target)
    return target
