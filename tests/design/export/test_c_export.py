"""The exported C step: strict compilation, no allocation, sanitizers, the loop with the plant."""

import json
import re
import shutil
import subprocess
from pathlib import Path
from string import Template

import numpy as np
import pytest
from numpy.testing import assert_allclose

from aff.design.design_file import load_design
from aff.design.dp.computer import (REACQUIRE_FIXES, STATUS, TAU_LIMIT, compass_bit, gyro_bit,
                                    reference_bit)
from aff.design.dp.step import reference_computer
from aff.design.export.c_code import C_TEMPLATES, export_design, template_fields
from aff.design.export.rendering import template_text
from aff.models.errors import BuildError, ExportError
from aff.models.sensors.compasses import Compass
from aff.models.sensors.dp_sensors import DpMeasurement
from aff.models.sensors.faults import SensorFault
from aff.models.sensors.position_references import PositionReference
from aff.verify.cli import main
from aff.verify.simulation.software_in_loop import (SANITIZERS, CStepComputer, build_export,
                                                    compare_runs, compiler, make)
from aff.verify.simulation.vessel import Scenario, simulate_design

H = 0.02


@pytest.fixture(scope="module")
def exports(built_export):
    """ads-aff and ads-npid exported and built: name -> (directory, library, manifest)."""
    return {name: built_export(load_design(name), H) for name in ("ads-aff", "ads-npid")}


def _symbols(path):
    listing = subprocess.run(["nm", str(path)], capture_output=True, text=True, check=True)
    return [line.split() for line in listing.stdout.splitlines()]


@pytest.mark.parametrize("design_name", ["ads-aff", "ads-npid"])
def test_objects_allocate_nothing_and_export_only_prefixed_symbols(exports, design_name):
    directory, _, manifest = exports[design_name]
    name = manifest["name"]
    for source in (f"{name}.o", f"{name}_controller.o"):
        symbols = _symbols(directory / source)
        undefined = {entry[-1] for entry in symbols if entry[-2] == "U"}
        assert not undefined & {"malloc", "calloc", "realloc", "free", "aligned_alloc"}
        defined = [entry[-1] for entry in symbols if entry[-2] in ("T", "D", "B", "R")]
        assert defined and all(symbol.startswith(f"{name}_") for symbol in defined)


@pytest.mark.parametrize("design_name", ["ads-aff", "ads-npid"])
def test_the_generated_helpers_are_internal_so_the_compiler_inlines_them(exports, design_name):
    """A global casadi_sq or casadi_fmax is a call per use under -fPIC (it may be interposed)."""
    directory, _, manifest = exports[design_name]
    name = manifest["name"]
    symbols = _symbols(directory / f"{name}.o")
    defined = [entry[-1] for entry in symbols if entry[-2] == "T"]
    assert f"{name}_step" in defined
    assert all(symbol.startswith((f"{name}_step", f"{name}_casadi_")) for symbol in defined)
    called = {entry[-1] for entry in symbols if entry[-2] == "U"}
    assert not {f"{name}_{helper}" for helper in ("sq", "fabs", "fmin", "fmax")} & called


def test_header_and_manifest_agree_on_the_layout(exports):
    directory, _, manifest = exports["ads-aff"]
    header = (directory / "ads_aff_controller.h").read_text()
    state_size = sum(f["size"] for f in manifest["state"])
    assert f"#define ADS_AFF_STATE_SIZE {state_size}" in header
    for block in manifest["state"]:
        macro = re.search(rf"#define ADS_AFF_{block['name'].upper()}_OFFSET (\d+)", header)
        assert int(macro.group(1)) == block["offset"]
    assert manifest["design"]["digest"] == load_design("ads-aff").digest
    assert {f["name"] for f in manifest["inputs"]} >= {"state", "accelerations", "gyro"}


def test_every_template_field_is_given_and_every_given_field_is_used(exports):
    directory, _, manifest = exports["ads-aff"]
    fields = template_fields(manifest, [0.0])
    named = set()
    for template, _ in C_TEMPLATES:
        text = template_text("c", template)
        named |= {m.group("named") or m.group("braced")
                  for m in Template.pattern.finditer(text) if not m.group("escaped")}
    assert named == set(fields)


def test_a_program_of_ones_own_builds_with_the_export_makefile(exports, tmp_path):
    """``make PROGRAM``: the manifest's controller size is the compiler's sizeof."""
    directory = tmp_path / "own"
    shutil.copytree(exports["ads-aff"][0], directory)
    (directory / "probe.c").write_text("""#include <stdio.h>
#include "ads_aff_controller.h"
int main(void) {
  printf("%lu %d\\n", ads_aff_controller_size(), ADS_AFF_STATE_SIZE);
  return 0;
}
""")
    make(directory, ["probe"])
    size, state = subprocess.run([str(directory / "probe")], capture_output=True, text=True,
                                 check=True).stdout.split()
    manifest = exports["ads-aff"][2]
    assert int(size) == manifest["controller_bytes"]
    assert int(state) == sum(f["size"] for f in manifest["state"])


def test_example_holds_a_vessel_at_rest_on_its_setpoint(exports):
    directory, _, manifest = exports["ads-aff"]
    result = subprocess.run([str(directory / "ads_aff_example")], capture_output=True,
                            text=True, check=True)
    tau = [float(v) for v in re.findall(r"(-?[\d.]+(?:e[-+]?\d+)?) N", result.stdout)]
    assert len(tau) == 3 and max(abs(v) for v in tau) < 1e-5    # the readings' 1e-9 flicker
    assert "lost" not in result.stdout


def test_two_controllers_link_into_one_binary(exports, tmp_path):
    aff, npid = exports["ads-aff"][0], exports["ads-npid"][0]
    program = tmp_path / "both.c"
    program.write_text("""#include <stdio.h>
#include "ads_aff_controller.h"
#include "ads_npid_controller.h"
static ads_aff_controller a;
static ads_npid_controller b;
int main(void) {
  ads_aff_input x = {{0}, {0.1, 0}, {0}, {0}, {0}, {0}, 1, 1, 1, 1};
  ads_npid_input y = {{0}, {0.1, 0}, {0}, {0}, {0}, {0}, 1, 1, 1, 1};
  ads_aff_init(&a);
  ads_npid_init(&b);
  if (ads_aff_update(&a, &x) < 0 || ads_npid_update(&b, &y) < 0) return 1;
  printf("%g %g\\n", a.tau[0], b.tau[0]);
  return 0;
}
""")
    objects = [str(d / f"{n}{suffix}") for d, n in ((aff, "ads_aff"), (npid, "ads_npid"))
               for suffix in (".o", "_controller.o")]
    subprocess.run([*compiler(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic",
                    f"-I{aff}", f"-I{npid}", "-o", str(tmp_path / "both"), str(program),
                    *objects, "-lm"], check=True)
    surge = [float(v) for v in subprocess.run([str(tmp_path / "both")], capture_output=True,
                                               text=True, check=True).stdout.split()]
    assert surge[0] < 0.0 and surge[1] < 0.0      # both push back towards x = 0


def test_selftest_is_clean_under_address_and_undefined_behaviour_sanitizers(exports, tmp_path):
    source = exports["ads-aff"][0]
    directory = tmp_path / "sanitized"
    shutil.copytree(source, directory, ignore=shutil.ignore_patterns("*.o", "*.so", "*_*test",
                                                                     "*_example"))
    build_export(directory, flags=SANITIZERS, programs=("selftest",))
    result = subprocess.run([str(directory / "ads_aff_selftest"), "4000"], capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stderr
    assert "runtime error" not in result.stderr and "Sanitizer" not in result.stderr
    assert "all outputs finite" in result.stdout


def test_the_build_compiles_with_the_command_in_cc(exports, tmp_path, monkeypatch):
    """$CC, launcher words and all, is the compiler; one that is not on PATH is named, and
    without any the message says what to do."""
    directory = tmp_path / "copy"
    shutil.copytree(exports["ads-npid"][0], directory)
    monkeypatch.setenv("CC", "env -u NOTHING cc")
    assert compiler() == ["env", "-u", "NOTHING", "cc"]
    make(directory, ["ads_npid_controller.o"], always=True)
    monkeypatch.setenv("CC", "no-such-cc -O2")
    with pytest.raises(BuildError, match="CC='no-such-cc -O2': no-such-cc is not on PATH"):
        build_export(directory)
    monkeypatch.delenv("CC")
    monkeypatch.setenv("PATH", str(tmp_path))                   # no cc, gcc or clang at all
    with pytest.raises(BuildError, match="no C compiler .* set CC .* --no-build"):
        compiler()


# The issue asks for valgrind "where present"; the sanitizer test above always runs.
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
@pytest.mark.parametrize("design_name", ["ads-aff", "ads-npid"])
def test_selftest_is_clean_under_valgrind(exports, design_name):
    directory, _, manifest = exports[design_name]
    result = subprocess.run(["valgrind", "--error-exitcode=3", "--leak-check=full",
                             str(directory / f"{manifest['name']}_selftest"), "1500"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "ERROR SUMMARY: 0 errors" in result.stderr


@pytest.mark.parametrize("design_name", ["ads-aff", "ads-npid"])
def test_c_closed_loop_agrees_with_the_python_reference(exports, design_name):
    """20 s of ice-like loads at 50 Hz: every trajectory within 1e-9 of the Python run.

    The C is compiled with -ffp-contract=off, so each step rounds as numpy
    does up to the order of summation; the differences stay at 1e-11.
    """
    _, library, manifest = exports[design_name]
    design = load_design(design_name)
    scenario = Scenario(duration=20.0)
    c_run = simulate_design(design, scenario, computer=CStepComputer(library, manifest))
    python_run = simulate_design(design, scenario)
    comparison = compare_runs(c_run, python_run)
    assert comparison["max_rel_difference"] < 1e-9, comparison
    assert np.max(np.abs(c_run.eta[:, :2])) > 1e-3          # the load did move the vessel


@pytest.mark.parametrize("design_name", ["ads-aff", "ads-npid"])
def test_c_closed_loop_with_slow_sensors_and_faults_agrees_with_the_python_reference(
        exports, design_name):
    """References with a fix every 1 s, 0.5 s and 0.1 s and compasses every 0.1 s, 1 s and
    every sample; the 1 s reference jumps 20 m for 6 s, the 0.1 s compass freezes. The C and
    Python runs within 1e-9, their statuses equal at every sample; the jumping reference and
    the frozen compass named, the others never."""
    _, library, manifest = exports[design_name]
    design = load_design(design_name)
    scenario = Scenario(
        duration=20.0,
        position_references=tuple(PositionReference(f"position:{k}", (0.002, 0.002),
                                                    period=period)
                                  for k, period in ((1, 1.0), (2, 0.5), (3, 0.1))),
        compasses=tuple(Compass(f"compass:{k}", 0.002, period=period)
                        for k, period in ((1, 0.1), (2, 1.0), (3, 0.0))),
        faults=(SensorFault("position:1", "jump", 4.0, 6.0, (20.0, 20.0)),
                SensorFault("compass:1", "stuck", 12.0)))
    c_run = simulate_design(design, scenario, computer=CStepComputer(library, manifest))
    python_run = simulate_design(design, scenario)
    assert compare_runs(c_run, python_run)["max_rel_difference"] < 1e-9
    assert np.array_equal(c_run.status, python_run.status)
    references = np.array([[bool(s & reference_bit(r)) for r in range(3)]
                           for s in python_run.status])
    compasses = np.array([[bool(s & compass_bit(c)) for c in range(3)]
                          for s in python_run.status])
    assert references[round(4.0 / H):round(10.0 / H), 0].all()
    assert not references[:round(4.0 / H)].any() and not references[:, 1:].any()
    assert compasses[round(14.5 / H):, 0].all() and not compasses[:round(12.0 / H)].any()
    assert not compasses[:, 1:].any()


def test_c_step_replaces_lost_inputs_as_the_python_reference_does(exports):
    """Three compasses (the second lost now and then, the third a wild point), three gyros
    (the second lost now and then), and lost accelerometers, fixes, rates and thrust
    feedback: the C struct's status and command."""
    _, library, manifest = exports["ads-aff"]
    design = load_design("ads-aff")
    c_step = CStepComputer(library, manifest)
    python = reference_computer(design, H, compasses=3, gyros=3)
    count = design.suite.levers.size
    rng = np.random.default_rng(5)
    statuses = []
    for k in range(200):
        readings = np.tile([0.0, 0.0, -9.81], count // 3) + rng.normal(0.0, 0.01, count)
        position = rng.normal(0.0, 0.01, 2)
        gyro = np.tile([0.0, 0.0, 0.001], 3) + rng.normal(0.0, 1e-4, 9)
        heading = 0.01 + rng.normal(0.0, 1e-4, 3)
        if k % 10 == 3:
            readings[k % count] = np.nan
        if k % 10 == 4:
            heading[1] = np.nan
        if k % 50 == 25:
            heading[2] += 0.5
        if k % 10 == 6:
            position = np.array([np.nan, np.nan])
        if k % 10 == 8:
            gyro[2::3] = np.inf
        if k % 10 == 5:
            gyro[3:6] = np.nan
        measurement = DpMeasurement(readings, position, heading, gyro)
        feedback = np.array([np.inf, 0.0, 0.0]) if k % 17 == 0 else np.zeros(3)
        ours = c_step.step(measurement, np.zeros((3, 3)), feedback, engaged=k > 20)
        theirs = python.step(measurement, np.zeros((3, 3)), feedback, engaged=k > 20)
        assert ours.status == theirs.status
        assert np.all(np.isfinite(ours.thrust)) and np.all(np.isfinite(ours.tau))
        assert_allclose(ours.tau, theirs.tau, atol=1e-9 * (1.0 + np.max(np.abs(theirs.tau))))
        statuses.append(theirs.status)
    named = np.array([[bool(status & compass_bit(c)) for c in range(3)] for status in statuses])
    assert np.flatnonzero(named[:, 1]).tolist() == list(range(4, 200, 10))
    assert np.flatnonzero(named[:, 2]).tolist() == [25, 75, 125, 175]
    assert not named[:, 0].any()
    gyros = np.array([[bool(status & gyro_bit(g)) for g in range(3)] for status in statuses])
    assert np.flatnonzero(gyros[:, 1]).tolist() == sorted(set(range(5, 200, 10))
                                                          | set(range(8, 200, 10)))


def test_the_npid_step_gates_a_jumping_position_fix_as_the_python_reference_does(exports):
    """A fix 1000 m off for 300 samples: held for REACQUIRE_FIXES of them, then taken."""
    _, library, manifest = exports["ads-npid"]
    design = load_design("ads-npid")
    c_step, python = CStepComputer(library, manifest), reference_computer(design, H)
    rng = np.random.default_rng(6)
    statuses = []
    for k in range(400):
        fix = rng.normal(0.0, 0.01, 2) + (1000.0 if 50 <= k < 350 else 0.0)
        measurement = DpMeasurement(np.zeros(0), fix, 0.01, np.full(3, np.nan))
        ours = c_step.step(measurement, np.zeros((3, 3)), np.zeros(3), engaged=k > 20)
        theirs = python.step(measurement, np.zeros((3, 3)), np.zeros(3), engaged=k > 20)
        assert ours.status == theirs.status, f"sample {k}"
        assert_allclose(ours.tau, theirs.tau, atol=1e-9 * (1.0 + np.max(np.abs(theirs.tau))))
        statuses.append(theirs.status)
        if k == 50 + REACQUIRE_FIXES - 1:      # the last rejected fix: the command ignored them
            assert np.max(np.abs(theirs.tau)) < 0.1 * TAU_LIMIT
    rejected = [k for k, status in enumerate(statuses) if status & STATUS["position"]]
    assert 50 + REACQUIRE_FIXES < 350        # taken before the fix returns, then rejected again
    assert rejected == list(range(50, 50 + REACQUIRE_FIXES)) + list(range(350, 400))


def test_export_refuses_a_certificate_of_another_design(tmp_path):
    with pytest.raises(ExportError, match="another design"):
        export_design(load_design("ads-aff"), H, tmp_path / "x",
                      certificate={"design_digest": "0" * 64})
    assert not (tmp_path / "x").exists()


def test_manifest_carries_the_figures_of_a_rechecked_certificate(tmp_path, capsys):
    certificate = tmp_path / "certificate.json"
    assert main(["certify", "ads-aff", "--out", str(certificate)]) == 0
    assert main(["export", "ads-aff", "--out", str(tmp_path / "e"), "--no-build",
                 "--certificate", str(certificate)]) == 0
    assert main(["export", "ads-aff", "--out", str(tmp_path / "e"), "--no-build",
                 "--certificate", str(certificate)]) == 0           # replaces the earlier one
    assert sorted(p.name for p in tmp_path.iterdir()) == ["certificate.json", "e"]
    stated = json.loads(certificate.read_text())
    carried = json.loads((tmp_path / "e" / "manifest.json").read_text())["certificate"]
    assert carried["certified"] and carried["decay_rate"] == stated["decay_rate"]
    assert carried["iss_gain"] == stated["iss_gain"]
    stated["lmis"][0]["P"][0][0] *= -1.0                  # tampered: no longer a certificate
    certificate.write_text(json.dumps(stated))
    capsys.readouterr()
    assert main(["export", "ads-aff", "--out", str(tmp_path / "f"), "--no-build",
                 "--certificate", str(certificate)]) == 2
    assert "is not a valid certificate" in capsys.readouterr().err


def test_cli_export_rejects_bad_names_foreign_folders_and_designs_without_sensors(tmp_path,
                                                                                  capsys):
    assert main(["export", "ads-aff", "--out", str(tmp_path / "e"), "--name", "9lives"]) == 2
    assert "--name: expected a C identifier" in capsys.readouterr().err
    for name, message in (("", "expected a C identifier"), ("a" * 300, "at most 40 characters"),
                          ("int", "a C keyword"), ("_step", "reserved prefix"),
                          ("casadi_dp", "reserved prefix")):
        assert main(["export", "ads-npid", "--out", str(tmp_path / "n"), "--name", name,
                     "--no-build"]) == 2
        error = capsys.readouterr().err
        assert message in error and len(error.strip().splitlines()) == 1, error
    assert not (tmp_path / "n").exists()
    occupied = tmp_path / "occupied"
    occupied.mkdir()
    (occupied / "notes.txt").write_text("keep me")
    assert main(["export", "ads-aff", "--out", str(occupied), "--no-build"]) == 2
    assert "holds no aff export" in capsys.readouterr().err
    assert (occupied / "notes.txt").read_text() == "keep me"
    blind = tmp_path / "blind.toml"
    text = (Path(__file__).parents[3] / "design" / "designs" / "ads-aff.toml").read_text()
    blind.write_text(text[:text.index("[sensors]")])
    assert main(["export", str(blind), "--out", str(tmp_path / "b"), "--no-build"]) == 2
    assert "needs the design's accelerometer suite" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


def test_re_exporting_keeps_every_file_the_earlier_export_did_not_write(tmp_path):
    """A user's notes and a build's products stay; the earlier export's own files go."""
    folder, design = tmp_path / "npid", load_design("ads-npid")
    first = export_design(design, H, folder, name="first")
    assert sorted(p.name for p in folder.iterdir()) == first["files"]
    (folder / "NOTES.md").write_text("my notes")
    (folder / "build").mkdir()
    (folder / "build" / "first.o").write_bytes(b"\0")
    second = export_design(design, H, folder, name="second")
    assert (folder / "NOTES.md").read_text() == "my notes"
    assert (folder / "build" / "first.o").read_bytes() == b"\0"
    assert sorted(p.name for p in folder.iterdir()) == sorted(second["files"] + ["NOTES.md",
                                                                                  "build"])
    assert not any(name.startswith("first") for name in second["files"])
    assert [p.name for p in tmp_path.iterdir()] == ["npid"]       # no staging left behind


@pytest.mark.slow
def test_cli_export_builds_with_cmake_and_simulate_compares_backends(tmp_path, capsys):
    out = tmp_path / "export"
    assert main(["export", "ads-npid", "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert "all outputs finite" in report["selftest"]
    build = tmp_path / "cmake-build"
    # a Debug build (no optimisation): what is tested is that CMake builds it, in seconds
    subprocess.run(["cmake", "-S", str(out), "-B", str(build), "-DCMAKE_BUILD_TYPE=Debug"],
                   check=True, capture_output=True)
    subprocess.run(["cmake", "--build", str(build)], check=True, capture_output=True)
    assert subprocess.run([str(build / "ads_npid_example")], check=True).returncode == 0
    assert main(["simulate", "ads-npid", "--backend", "c", "--compare-python", "--json",
                 "--duration", "10"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["backend"] == "c" and document["max_rel_difference"] < 1e-9
