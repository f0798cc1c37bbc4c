"""The vessel with its thrusters as an FMI 2.0 co-simulation FMU (``aff export-plant``).

So that a user can run a DP controller of their own against this plant, or
this workbench's controller (``aff export --fmu``) against it, in any FMI
master. The model is ``aff.models.vessel.plant``: the state x = (eta, nu,
F, alpha), one sample h of which is the thrusters in closed form and
``substeps`` RK4 steps of eq. (18), generated as C by CasADi (``NAME.c``:
``NAME_step`` and ``NAME_outputs``). ``export_plant`` writes, into one
folder (staged beside it and moved into place, as the DP export is):
``NAME.c``, ``NAME.h``, the FMI wrapper ``NAME_fmi2.c`` (the shared head and
tail of ``templates/fmu`` around ``templates/plant/plant.c.in``),
``modelDescription.xml``, ``buildDescription.xml``, a ``Makefile`` whose
``fmu`` target builds the binary with the export's strict flags, a README and
``manifest.json``.

Variables. The Real inputs are each thruster's commanded thrust, then each
one's commanded angle (held over a step; a thrust beyond F_max saturates),
and the load d on the hull (held too); the outputs are eta, nu, the force tau the thrusters
produce now, nu' of eq. (18) under tau and the load input (the one output
that depends on an input directly: it is what an accelerometer reads), and
each thruster's actual thrust and angle; ``eta_start`` (fixed parameters)
is the pose at the start, which eta is from initialisation on (its
``initial`` is calculated from it). Every input must be finite; a sample
that leaves the state not finite fails the step. Value references number the Reals from 0 in that
order. ``fmi2DoStep(t, h)`` advances the plant from t to t + h, h a multiple
of the sample time. The load is held over each sample, where ``aff
simulate`` evaluates it at every RK4 stage: the two agree exactly for a
load that is constant over each sample.
"""

import hashlib
import json
import uuid
from importlib.metadata import version

import casadi as ca
import numpy as np

from aff.design.export import fmu as fmu_export
from aff.design.export.c_code import (FLOATING_POINT, GENERATED_EXCEPTION, OPTIMISE, WARNINGS,
                                      c_name, check_name, check_target, generate_c, staged,
                                      write_files)
from aff.design.export.rendering import render_templates
from aff.models.errors import ExportError
from aff.models.vessel.plant import plant_outputs, plant_state_size, plant_step
from aff.models.vessel.presets import PRESETS

PLANT_TEMPLATES = (("Makefile.in", "Makefile"), ("README.md.in", "README.md"))
"""The plant export's templates in ``templates/plant/`` besides the FMI wrapper's part."""

AXES = {"eta": (("x", "m"), ("y", "m"), ("psi", "rad")),
        "nu": (("u", "m/s"), ("v", "m/s"), ("r", "rad/s")),
        "nu_dot": (("u", "m/s2"), ("v", "m/s2"), ("r", "rad/s2")),
        "force": (("X", "N"), ("Y", "N"), ("N", "N.m"))}


def check_vessel(vessel):
    """Refuse a vessel without thrusters, which the plant FMU cannot model.

    Raises
    ------
    ExportError
    """
    if not vessel.thrusters:
        raise ExportError(f"the vessel {vessel.name!r} has no thrusters (a design's own [vessel] "
                          "matrices come without any; the presets "
                          f"{', '.join(sorted(PRESETS))} have them): the plant FMU models them")


def plant_sources(name):
    """The C files of the plant FMU's binary, and the headers they include besides FMI's."""
    return [f"{name}.c", f"{name}_fmi2.c"], [f"{name}.h"]


def plant_variables(vessel):
    """The plant FMU's variables, Real value references in the module docstring's order.

    Returns
    -------
    list of aff.design.export.fmu.Variable
    """
    thrusters = list(enumerate(vessel.thrusters, start=1))
    rows = [("input", f"thruster[{index}].thrust_command", "N",
             f"commanded thrust of {thruster.name!r} (signed for a tunnel)", 0.0)
            for index, thruster in thrusters]
    rows += [("input", f"thruster[{index}].angle_command", "rad",
              f"commanded angle of {thruster.name!r} (an azimuth; a tunnel keeps its own)",
              float(thruster.angle)) for index, thruster in thrusters]
    rows += [("input", f"load.{axis}", unit, f"load on the hull, body frame, {axis}", 0.0)
             for axis, unit in AXES["force"]]
    for block, text in (("eta", "pose"), ("nu", "velocity"), ("force", "tau")):
        name = {"force": "tau"}.get(block, block)
        rows += [("output", f"{name}.{axis}", unit, (
            f"{text} {axis}" if block != "force" else
            f"generalized force the thrusters produce now, {axis}"), 0.0)
            for axis, unit in AXES[block]]
    rows += [("derived", f"nu_dot.{axis}", unit, f"acceleration of eq. (18) now, {axis}", None)
             for axis, unit in AXES["nu_dot"]]
    for index, thruster in enumerate(vessel.thrusters, start=1):
        rows += [("output", f"thruster[{index}].thrust", "N",
                  f"actual thrust of {thruster.name!r}", 0.0),
                 ("output", f"thruster[{index}].angle", "rad",
                  f"actual angle of {thruster.name!r}", float(thruster.angle))]
    rows += [("parameter", f"eta_start.{axis}", unit, f"pose at the start, {axis}", 0.0)
             for axis, unit in AXES["eta"]]
    loads = tuple(f"load.{axis}" for axis, _ in AXES["force"])
    starts = {f"eta.{axis}": (f"eta_start.{axis}",) for axis, _ in AXES["eta"]}
    variables = []
    for reference, (role, name, unit, text, start) in enumerate(rows):
        causality = {"derived": "output"}.get(role, role)
        variables.append(fmu_export.Variable(
            name, "Real", reference, causality,
            "fixed" if role == "parameter" else "discrete", text, unit, start,
            dependencies=loads if role == "derived" else (),
            initial=loads if role == "derived" else starts.get(name, ())))
    return variables


def plant_guid(manifest):
    """The plant FMU's GUID: from the vessel, the thrusters' dynamics, the sample, the name and
    aff's version."""
    key = json.dumps([manifest["vessel"], manifest["thruster_dynamics"], manifest["sample_time"],
                      manifest["substeps"], manifest["name"], manifest["generator"]["aff"]],
                     sort_keys=True)
    return "{" + str(uuid.UUID(hex=hashlib.sha256(key.encode()).hexdigest()[:32])) + "}"


def _vessel_record(vessel):
    return {"name": vessel.name, "mass": np.asarray(vessel.mass).tolist(),
            "linear_damping": np.asarray(vessel.linear_damping).tolist(),
            "quadratic_damping": list(vessel.quadratic_damping),
            "thrusters": [{"name": t.name, "position": list(t.position),
                           "max_thrust": t.max_thrust, "azimuth": t.azimuth, "angle": t.angle}
                          for t in vessel.thrusters]}


def export_plant(vessel, dynamics, sample_time, substeps, directory, name=None):
    """Write the plant FMU's sources into ``directory`` (an earlier export there is replaced).

    ``vessel``, ``dynamics``, ``sample_time`` (the FMU's smallest communication step) and
    ``substeps`` are those of ``aff.models.vessel.plant.plant_step``; ``name`` prefixes every
    symbol and file (default: the vessel's name and ``_plant``). Returns the manifest; raises
    ``ExportError`` for a vessel without thrusters (:func:`check_vessel`), a name that is not a
    usable C identifier, or a ``directory`` that holds something else.
    """
    check_vessel(vessel)
    name = check_name(c_name(f"{vessel.name}_plant") if name is None else name)
    check_target(directory)
    fmu_export.fmu_platform()
    fmu_export.fmi_headers()                    # before any work: the binary needs them
    step = plant_step(vessel, dynamics, sample_time, substeps, f"{name}_step")
    outputs = plant_outputs(vessel, f"{name}_outputs")
    manifest = {
        "name": name, "entry_point": f"{name}_step", "kind": "plant",
        "vessel": _vessel_record(vessel),
        "thruster_dynamics": {"time_constant": dynamics.time_constant,
                              "slew_rate": dynamics.slew_rate},
        "sample_time": float(sample_time), "substeps": int(substeps),
        "state_size": plant_state_size(vessel),
        "generator": {"aff": version("aff"), "casadi": ca.__version__},
        "compile_flags": {"all": list(WARNINGS + FLOATING_POINT + OPTIMISE),
                          "generated_file_only": list(GENERATED_EXCEPTION)},
    }
    variables = plant_variables(vessel)
    manifest["fmu"] = {"fmi_version": "2.0", "kind": "co-simulation", "file": f"{name}.fmu",
                       "guid": plant_guid(manifest), "platform": fmu_export.fmu_platform(),
                       "variables": len(variables)}
    with staged(directory) as staging:
        generate_c(name, [step, outputs], staging)
        fields = _fields(manifest, vessel, variables, step, outputs)
        sources, _ = plant_sources(name)
        files = render_templates("plant", PLANT_TEMPLATES, fields)
        files[f"{name}_fmi2.c"] = fmu_export.fmi2_source(("plant", "plant.c.in"), fields)
        files["modelDescription.xml"] = fmu_export.describe_model(
            vessel.name, name, manifest["fmu"]["guid"],
            f"{vessel.name}: the 3-DOF vessel of eq. (18) with its thrusters",
            manifest["generator"], sample_time, sources, variables)
        files["buildDescription.xml"] = fmu_export.build_description(name, sources)
        write_files(staging, files, manifest, [f"{name}.fmu"])
    return manifest


def _fields(manifest, vessel, variables, step, outputs):
    """The values the plant's templates refer to."""
    name, n = manifest["name"], len(vessel.thrusters)
    inputs = [v for v in variables if v.causality == "input"]
    start_state = [0.0] * 6 + [0.0] * n + [float(t.angle) for t in vessel.thrusters]
    work = {kind: max(getattr(step, f"sz_{kind}")(), getattr(outputs, f"sz_{kind}")(), 1)
            for kind in ("arg", "res", "iw", "w")}
    return {
        "name": name, "NAME": name.upper(), "vessel_name": vessel.name,
        "summary": f"{name}: the vessel {vessel.name!r} with its thrusters",
        "guid": manifest["fmu"]["guid"], "aff_version": manifest["generator"]["aff"],
        "casadi_version": manifest["generator"]["casadi"],
        "sample_time": repr(manifest["sample_time"]), "substeps": str(manifest["substeps"]),
        "thrusters": str(n), "state_size": str(manifest["state_size"]),
        "real_inputs": str(len(inputs)),
        "real_outputs": str(sum(v.causality == "output" for v in variables)),
        "start_state": ", ".join(repr(v) for v in start_state),
        "start_inputs": ", ".join(repr(float(v.start)) for v in inputs),
        "work_arg": str(work["arg"]), "work_res": str(work["res"]), "work_iw": str(work["iw"]),
        "work_w": str(work["w"]),
        "warning_flags": " ".join(WARNINGS + FLOATING_POINT),
        "optimise_flags": " ".join(OPTIMISE), "generated_file_flags": " ".join(GENERATED_EXCEPTION),
        "time_constant": repr(manifest["thruster_dynamics"]["time_constant"]),
        "slew_rate": repr(manifest["thruster_dynamics"]["slew_rate"]),
    }
