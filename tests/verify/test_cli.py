"""The aff command line: exit codes, JSON, bad input, and the README's commands."""

import json
import os
import re
import shlex
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from cli_helpers import aff_here, assert_bad_input

from aff.design.design_file import load_design
from aff.models.scalar.disturbances import SampledDisturbance, increasing_severity
from aff.models.scalar.severity import SEVERITY_DURATION
from aff.models.sensors.parity import minimum_detectable_bias
from aff.models.sensors.suites import load_suite
from aff.verify.cli import OUTPUT_CLOSED, main
from aff.verify.provenance import provenance
from aff.verify.reports import format_demo_summary
from aff.verify.studies.scalar_example import run_example, summarize

ROOT = Path(__file__).resolve().parents[2]


def aff(*args, cwd=None):
    """Run ``aff`` in a fresh interpreter, as a user would."""
    return subprocess.run([sys.executable, "-m", "aff.verify.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


HEAVY_MODULES = ("cvxpy", "clarabel", "scipy.stats", "scipy.optimize", "matplotlib", "control",
                 "pymunk")
"""Libraries that take a large share of a second to import: only the commands using them may."""


@pytest.mark.parametrize("command", [["--help"], ["design", "ads-aff"], ["sensors", "check", "ads"],
                                     ["check-certificate", "missing.json"]])
def test_quick_commands_do_not_import_the_heavy_libraries(command):
    script = ("import contextlib, io, sys\n"
              "from aff.verify.cli import main\n"
              "with contextlib.redirect_stdout(io.StringIO()), "
              "contextlib.redirect_stderr(io.StringIO()):\n"
              "    try:\n"
              f"        main({command!r})\n"
              "    except SystemExit:\n"
              "        pass\n"
              f"print([m for m in {HEAVY_MODULES!r} if m in sys.modules])\n")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


@pytest.mark.parametrize("command", [[], ["demo"], ["sensors"], ["sensors", "check"],
                                     ["example"], ["example", "scalar"], ["design"],
                                     ["simulate"], ["bench"], ["certify"],
                                     ["check-certificate"], ["export"], ["faults"]])
def test_every_command_explains_itself(command, capsys):
    with pytest.raises(SystemExit) as done:
        main([*command, "--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    assert "usage: aff" in text
    if command in (["sensors", "check"], ["example", "scalar"], ["design"], ["simulate"],
                   ["bench"], ["certify"], ["check-certificate"], ["faults"]):
        assert "--json" in text


def test_sensors_check_json_for_a_preset(capsys):
    assert main(["sensors", "check", "gunnerus", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    for key in ("rank", "singular_values", "condition_number", "max_abs_eig_G_inv",
                "noise_gain", "singular"):
        assert key in report
    assert report["rank"] == 12 and not report["singular"]
    assert report["max_abs_eig_G_inv"] < 1.0
    assert len(report["noise_gain"]) == 12
    sigma = report["singular_values"]
    assert np.isclose(report["condition_number"], sigma[0] / sigma[-1])
    detection = report["fault_detection"]          # what models/sensors/parity.py computes
    suite = load_suite("gunnerus")
    expected = minimum_detectable_bias(suite.levers, detection["noise"], detection["sample_time"],
                                       detection["false_alarms_per_hour"],
                                       detection["detection_probability"])
    assert list(detection["min_detectable_bias"]) == [s.name for s in suite.sensors]
    assert np.allclose(list(detection["min_detectable_bias"].values()), expected, rtol=1e-12)
    step = list(detection["min_detectable_step"].values())      # the monitor's window test
    assert np.all(np.array(step) < 0.2 * np.array(expected))
    assert detection["parity_dimension"] == 6


def test_sensors_check_text_warns_about_units(capsys):
    assert main(["sensors", "check", "ads"]) == 0
    text = capsys.readouterr().out
    assert "length unit" in text and "noise gain" in text


def test_coplanar_suite_exits_1_with_the_reason(tmp_path, capsys):
    suite = tmp_path / "flat.toml"
    suite.write_text("".join(f"[[sensor]]\nposition = [{x}, {y}, 0.2]\n"
                             for x, y in [(3, 0), (0, 1), (-3, 0), (0, -1), (1, 1)]))
    assert main(["sensors", "check", str(suite), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["singular"] and "coplanar" in report["reason"]
    assert report["noise_gain"] is None and report["condition_number"] is None


def test_three_sensors_exit_1(tmp_path, capsys):
    suite = tmp_path / "three.toml"
    suite.write_text("".join(f"[[sensor]]\nposition = {p}\n" for p in ([1, 0, 0], [0, 1, 0],
                                                                        [0, 0, 1])))
    assert main(["sensors", "check", str(suite)]) == 1
    assert "at least 4" in capsys.readouterr().out


@pytest.mark.parametrize("text, fragments", [
    ("[[sensor]\n", ("malformed TOML",)),
    ('[[sensor]]\nposition = [1.0, 2.0]\n', ("position has 2 entries",)),
    ('[[sensor]]\nposition = [1.0, nan, 2.0]\n', ("position[1]", "finite")),
    ('[[sensor]]\nposition = [1, 2, 3]\ncolour = "red"\n', ("unknown key 'colour'", "allowed:")),
])
def test_bad_suite_files_exit_2_in_one_line(tmp_path, text, fragments):
    suite = tmp_path / "bad.toml"
    suite.write_text(text)
    assert_bad_input(aff_here("sensors", "check", suite), *fragments)


HUGE_INTEGER = "9" * 5000
"""Beyond Python's limit on integer strings (4300 digits)."""


@pytest.mark.parametrize("kind, text, fragment", [
    ("toml", f"duration = {HUGE_INTEGER}\n", "an integer of more digits"),
    ("toml", "duration = " + "[" * 5000 + "]" * 5000 + "\n", "nested too deeply"),
    ("json", f'{{"lmis": {HUGE_INTEGER}}}', "an integer of more digits"),
    ("json", "[" * 100000 + "]" * 100000, "nested too deeply"),
    ("csv", "t,d\n" + "1" * 200000 + ",2\n", "field larger than field limit"),
])
def test_what_a_parser_cannot_take_is_bad_input_naming_the_file(tmp_path, kind, text, fragment):
    """The reader boundary: every command reading such a file refuses it in one line."""
    path = tmp_path / f"bad.{kind}"
    path.write_text(text)
    commands = {"toml": [["design", path], ["sensors", "check", path],
                         ["simulate", "ads-aff", "--scenario", path],
                         ["case-study", "ice", "--scenario", path]],
                "json": [["check-certificate", path]],
                "csv": [["example", "scalar", "--disturbance", path], ["estimate", path]]}[kind]
    for command in commands:
        assert_bad_input(aff_here(*command), f"{path}: malformed {kind.upper()}", fragment)


def test_a_value_of_the_wrong_type_is_refused_before_it_is_used(tmp_path):
    design = tmp_path / "preset.toml"
    document = load_design("ads-aff").document
    design.write_text(tomli_w.dumps({**document, "vessel": {"preset": ["ads"]}}))
    assert_bad_input(aff_here("design", design), "[vessel]: unknown preset ['ads']")


def test_bad_disturbance_files_exit_2_in_one_line(tmp_path):
    csv = tmp_path / "d.csv"
    csv.write_text("t,d\n0,0\n1,nan\n")
    # in a fresh interpreter once, as a user meets it; in this one for the rest
    assert_bad_input(aff("example", "scalar", "--disturbance", csv), "line 3", "finite")
    csv.write_text("t,d\n0,0\n2,1\n1,0\n")
    assert_bad_input(aff_here("example", "scalar", "--disturbance", csv), "increase strictly")
    csv.write_text("0,0\n0.5,1\n")
    assert_bad_input(aff_here("example", "scalar", "--disturbance", csv), "spans 0.5 s")
    csv.write_text("0,0\n1e9,1\n")
    assert_bad_input(aff_here("example", "scalar", "--disturbance", csv), "spans 1e+09 s")
    csv.write_text("0,0\n5,inf\n")
    assert_bad_input(aff_here("example", "scalar", "--disturbance", csv), "line 2", "finite")
    csv.write_text("0,0\n5,1,2\n")
    assert_bad_input(aff_here("example", "scalar", "--disturbance", csv), "line 2", "2 columns")
    csv.write_text("0,0\n5,1e300\n")
    assert_bad_input(aff_here("example", "scalar", "--disturbance", csv), "at most 1000 N")
    assert_bad_input(aff_here("example", "scalar", "--disturbance", tmp_path / "missing.csv"),
                     "cannot read")
    assert_bad_input(aff_here("sensors", "check", "no-such-preset"), "presets:")


@pytest.mark.parametrize("suffix, magic", [(".png", b"\x89PNG"), (".pdf", b"%PDF"),
                                           (".svg", b"<?xml")])
def test_a_figure_is_written_in_the_format_its_suffix_names(tmp_path, suffix, magic):
    figure = tmp_path / f"suite{suffix}"
    assert main(["sensors", "check", "ads", "--plot", str(figure)]) == 0
    assert figure.read_bytes().startswith(magic)
    assert [p.name for p in tmp_path.iterdir()] == [figure.name]      # no temporary left


def test_unwritable_outputs_are_refused_before_any_work(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert_bad_input(aff_here("example", "scalar", "--plot", tmp_path), "expected a .png")
    assert_bad_input(aff_here("example", "scalar", "--plot", tmp_path / "f.jpg"),
                     "expected a .png or .pdf or .svg")
    assert_bad_input(aff_here("sensors", "check", "ads", "--plot", afile / "x.png"),
                     "not a folder")
    assert_bad_input(aff_here("demo", "--out", afile), "not a folder")
    assert_bad_input(aff_here("demo", "--out", tmp_path / "out", "--workers", "0"),
                     "--workers: expected at least 1")
    # a run refused after its --plot was checked creates no folder for the plot
    assert_bad_input(aff_here("simulate", "ads-aff", "--plot", tmp_path / "new" / "run.png",
                              "--compare-python"), "--compare-python")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]
    locked = tmp_path / "locked.png"                  # a figure the user write-protected
    locked.write_bytes(b"kept")
    locked.chmod(0o444)
    assert_bad_input(aff_here("example", "scalar", "--plot", locked), "locked.png",
                     "write-protected")
    assert locked.read_bytes() == b"kept"


def test_far_away_or_huge_lever_arms_are_refused(tmp_path):
    suite = tmp_path / "far.toml"
    suite.write_text("[[sensor]]\nposition = [1e300, 0, 0]\n")
    assert_bad_input(aff_here("sensors", "check", suite), "more than 1000 m from CO")
    suite.write_text("[[sensor]]\nposition = [1" + "0" * 400 + ", 0, 0]\n")
    assert_bad_input(aff_here("sensors", "check", suite), "too large for a float")


@pytest.mark.slow
def test_example_scalar_on_a_csv_matches_the_default_profile(tmp_path):
    """The default d(t) written as a CSV gives its figures (linear interpolation).

    The first 20 s of the profile at 2 ms go through the command line; the
    reference is the same span sampled at the example's own 1 ms, in-process.
    """
    span = 20.0
    t = np.arange(0.0, span + 1e-9, 0.002)
    csv = tmp_path / "d.csv"
    np.savetxt(csv, np.column_stack([t, increasing_severity(t)]), delimiter=",",
               header="t,d", comments="")
    plot = tmp_path / "figure2.png"
    from_csv = aff("example", "scalar", "--disturbance", csv, "--json", "--plot", plot)
    assert from_csv.returncode == 0, from_csv.stderr
    fine = np.arange(0.0, span + 1e-9, 0.001)
    reference = summarize(run_example(SampledDisturbance(fine, increasing_severity(fine))))
    ours = json.loads(from_csv.stdout)
    assert ours["duration"] == pytest.approx(span) and span < SEVERITY_DURATION
    for name, metrics in reference["variants"].items():
        assert metrics["rms_x"] > 0.0
        assert np.isclose(ours["variants"][name]["rms_x"], metrics["rms_x"], rtol=0.02)
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def readme_blocks():
    """The command lines of the README's sh blocks, one list per block."""
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```sh\n(.*?)```", text, flags=re.S)
    return [[line.strip() for line in block.splitlines() if line.strip()] for block in blocks]


def readme_commands():
    """The command lines of the README's sh blocks, in order."""
    return [line for block in readme_blocks() for line in block]


def test_ci_runs_the_readme_install_and_test_commands():
    commands = readme_commands()
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert commands[0] in ci and commands[1] in ci
    assert commands[0].endswith("aff demo") and "pytest" in commands[1]


@pytest.mark.slow
@pytest.mark.parametrize("block", readme_blocks()[2:], ids=lambda block: block[0].split()[1])
def test_readme_aff_commands_run(tmp_path, block):
    """Every ``aff`` example in the README works as printed; a block runs in a scratch folder."""
    for line in block:
        words = shlex.split(line)
        assert words[0] == ".venv/bin/aff"
        result = aff(*words[1:], cwd=tmp_path)
        assert result.returncode == 0, f"{line}: {result.stderr}"
        outputs = [word for word in words if word.startswith("aff-out/")]
        for output in outputs:
            assert (tmp_path / output).stat().st_size > 0, f"{line}: no {output}"


def test_version_and_usage_errors_are_one_line():
    result = aff("--version")
    assert result.returncode == 0 and result.stdout.strip() == f"aff {version('aff')}"
    for words, fragment in ((["simulate", "ads-aff", "--backend", "fortran"], "--backend"),
                            (["warp"], "invalid choice: 'warp'"),
                            (["faults"], "the following arguments are required: DESIGN")):
        result = aff(*words)
        assert result.returncode == 2 and fragment in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1 and "--help" in result.stderr


def test_the_parser_loads_no_numerics_so_help_starts_at_once():
    """``aff --help`` builds the whole parser; numpy alone would double its start-up."""
    probe = ("import sys; from aff.verify.cli import build_parser; build_parser(); "
             "print(sorted({m.split('.')[0] for m in sys.modules} & {'numpy', 'casadi', "
             "'scipy', 'cvxpy', 'matplotlib', 'threadpoolctl', 'multiprocessing'}))")
    loaded = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                            check=True).stdout.strip()
    assert loaded == "[]"


def test_the_readme_shows_aff_examples():
    assert len(readme_blocks()) > 2 and all(block for block in readme_blocks())


def demo_results(tmp_path):
    """(summary, folder) of ``aff demo``: the README's install command's run when it left one.

    The README's first command runs ``aff demo`` into ``aff-out/`` of the clone
    (``.ci/run`` does, just before the tests). When that folder's summary has
    the provenance of the code under test (its source digest and library
    versions), it is this very demo's output and is checked as it stands;
    otherwise the demo runs here. One worker takes the stages through the
    same pool, without two more interpreters competing with the suite's other worker.
    """
    installed = ROOT / "aff-out"
    if (installed / "summary.json").exists():
        summary = json.loads((installed / "summary.json").read_text())
        if summary.get("provenance") == provenance():
            return summary, installed
    result = aff("demo", "--out", tmp_path / "out", "--json", "--workers", "1")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert json.loads((tmp_path / "out" / "summary.json").read_text()) == summary
    return summary, tmp_path / "out"


@pytest.mark.slow
def test_demo_writes_its_results(tmp_path):
    summary, out = demo_results(tmp_path)
    assert summary["provenance"] == provenance()
    assert set(summary["sensors"]) >= {"gunnerus", "ads"}
    assert summary["certificate"]["instant_thrust"]["certified"]
    assert summary["certificate"]["with_actuators"]["certified"]
    assert summary["certificate"]["sampled_with_actuators"]["certified"]
    comparison = summary["vessel_comparison"]
    assert (comparison["ads-aff"]["max_position_error"]
            < comparison["ads-npid"]["max_position_error"])
    assert all(claim["holds"] for claim in summary["scalar_example"]["conclusions"].values())
    assert summary["software_in_the_loop"]["max_rel_difference"] < 1e-9
    assert "all outputs finite" in summary["software_in_the_loop"]["selftest"]
    ice = summary["ice_case_study"]
    for label in ("aff", "npid"):
        assert ice[label]["mean_ice_load"][0] < 0.0                # the ice resists the drift
        assert ice[label]["max_position_error"] < 1.0
    text = format_demo_summary(summary)
    for name, metrics in comparison.items():             # sway and heading peaks, per design
        row = next(line.split() for line in text.splitlines() if line.split()[:1] == [name])
        assert float(row[3]) == pytest.approx(metrics["max_abs_y_error"], rel=1e-3)
        assert float(row[4]) == pytest.approx(metrics["max_heading_error"], rel=1e-3)
    assert (f"aff RMS position error {ice['aff']['rms_position_error']:.3g} m" in text
            and f"npid RMS position error {ice['npid']['rms_position_error']:.3g} m" in text)
    for name in summary["files"]:
        assert (out / name).stat().st_size > 0
    written = sorted(p.name for p in out.iterdir())
    assert not [name for name in written if name.startswith(".")]       # no temporary left
    if out.parent == tmp_path:          # a folder of its own: nothing else in it either
        assert written == sorted(summary["files"] + ["summary.json"])


def test_demo_json_prints_the_summary_it_returns(tmp_path, capsys, monkeypatch):
    """The command's --json prints run_demo's summary as it stands (the demo test may check
    the folder of the install command's run, whose printed output no test sees)."""
    import aff.verify.demo

    summary = {"provenance": provenance(), "files": [], "figure": 0.5}
    monkeypatch.setattr(aff.verify.demo, "run_demo", lambda out, progress, workers: summary)
    assert main(["demo", "--out", str(tmp_path / "out"), "--json", "--workers", "1"]) == 0
    assert json.loads(capsys.readouterr().out) == summary


def test_design_json_holds_the_derived_gains_and_constants(capsys):
    assert main(["design", "ads-aff", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    for key in ("law", "M", "K1", "K2", "C1", "C2", "kappa1", "mu", "analytic", "poles_r0"):
        assert key in report
    assert set(report["analytic"]) >= {"k", "lambda", "gamma"}
    assert np.allclose(np.array(report["K1"]), np.array(report["C1"]) + 0.1 * np.eye(3))
    assert max(p["re"] for p in report["poles_r0"]) < 0.0
    # the integral fallback: K_I = K_2 M^-1 K_2 / 4, its loop slower than AFF's and stable
    mass, k2 = np.array(report["M"]), np.array(report["K2"])
    assert np.allclose(report["fallback"]["K_I"], k2 @ np.linalg.solve(mass, k2) / 4.0)
    fallback = [p["re"] for p in report["fallback"]["poles_r0"]]
    assert report["poles_r0"][0]["re"] < max(fallback) < 0.0
    assert main(["design", "ads-npid"]) == 0
    text = capsys.readouterr().out
    assert "Kp" in text and "fallback" not in text


def test_an_unexpected_exception_is_one_line_and_exit_3(monkeypatch, capsys):
    """The last resort: a bug is told apart from a verdict (1) and from bad input (2); with
    AFF_TRACEBACK set it propagates with its traceback."""
    import aff.verify.reports

    def broken(design):
        raise IndexError("index 7 is out of bounds\nfor axis 0 with size 3")

    monkeypatch.setattr(aff.verify.reports, "design_report", broken)
    monkeypatch.delenv("AFF_TRACEBACK", raising=False)
    assert main(["design", "ads-aff"]) == 3
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("aff: internal error: IndexError: index 7")
    assert "report it" in lines[0] and "AFF_TRACEBACK=1" in lines[0]
    monkeypatch.setenv("AFF_TRACEBACK", "1")
    with pytest.raises(IndexError):
        main(["design", "ads-aff"])


def test_a_reader_that_stops_early_ends_the_command_silently_with_141():
    """``aff ... | head``: the output's reader is gone before the report is written. The
    command stops with 128 + SIGPIPE, as the shell reports it, and prints nothing more (it
    used to print "aff: error: : Broken pipe", or an ignored exception at exit)."""
    process = subprocess.Popen([sys.executable, "-m", "aff.verify.cli", "sensors", "check",
                                "ads", "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    process.stdout.close()                              # before aff has written a byte
    error = process.stderr.read().decode()
    assert process.wait() == OUTPUT_CLOSED == 141 and error == "", error


@pytest.mark.parametrize("flag", [[], ["--json"]])
def test_a_non_finite_result_fails_naming_the_quantity(monkeypatch, flag):
    """NaN or infinity never reaches the user as a number: exit 1, one line with its path."""
    import aff.verify.reports

    monkeypatch.setattr(aff.verify.reports, "design_report",
                        lambda design: {"name": "x", "poles_r0": [{"re": -1.0},
                                                                  {"re": float("nan")}]})
    result = aff_here("design", "ads-aff", *flag)
    assert result.returncode == 1 and result.stdout == ""
    assert result.stderr.strip() == "aff: failed: poles_r0[1].re: the result is not a finite number"


def test_design_options_of_the_optimiser_are_refused_without_it():
    assert_bad_input(aff_here("design", "ads-aff", "--duration", "60"),
                     "--duration: only with --optimise")
    assert_bad_input(aff_here("design", "ads-aff", "--optimise", "--duration", "0"),
                     "--duration")


def test_bad_design_exits_2(tmp_path):
    design = tmp_path / "bad.toml"
    design.write_text('[vessel]\npreset = "ads"\n[law]\nkind = "prop1"\nK1 = [1, 1, 1]\n'
                      'K2 = [[1, 2, 0], [0, 1, 0], [0, 0, 1]]\n[rejection]\nkind = "direct"\n'
                      'mu = 1.0\n')
    assert_bad_input(aff_here("design", design), "K2: expected a symmetric matrix")
    assert_bad_input(aff_here("design", "no-such-design"), "designs: ads-aff, ads-npid")


def test_simulate_json_and_plot(tmp_path):
    scenario = tmp_path / "short.toml"
    scenario.write_text("duration = 10.0\nseed = 2\n[[load]]\nkind = \"step\"\nstart = 1.0\n"
                        "value = [-20.0, 5.0, 2.0]\n")
    plot = tmp_path / "run.png"
    result = aff("simulate", "ads-aff", "--scenario", scenario, "--json", "--plot", plot)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    for key in ("rms_position_error", "max_position_error", "max_heading_error",
                "mean_abs_thrust", "real_time_factor"):
        assert key in report
    assert report["duration"] == 10.0 and report["seed"] == 2
    assert 0.0 < report["rms_position_error"] <= report["max_position_error"]
    assert plot.read_bytes()[:4] == b"\x89PNG"


def test_bad_scenario_exits_2(tmp_path):
    scenario = tmp_path / "bad.toml"
    scenario.write_text("duration = 10.0\n[[load]]\nkind = \"wave\"\n")
    assert_bad_input(aff_here("simulate", "ads-npid", "--scenario", scenario),
                     "unknown load 'wave'")


def _bench(*sections):
    """``aff bench --quick`` of some sections (the full runs only make the figures steadier)."""
    result = aff("bench", "--json", "--quick", "--only", ",".join(sections))
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["sections"] == list(sections)
    return report


@pytest.mark.slow
def test_bench_reports_simulation_certificates_and_start_up():
    report = _bench("simulate", "certificates", "placement", "startup", "campaign")
    assert "c_loop_us" not in report and "optimise" not in report      # sections not asked
    factors = report["simulate_real_time_factor"]
    assert set(factors) == {"ads-aff", "ads-npid"} and min(factors.values()) > 0.0
    assert np.isclose(report["aff_over_npid_cost"], factors["ads-npid"] / factors["ads-aff"])
    clarabel, scs = report["certificate"]["CLARABEL"], report["certificate"]["SCS"]
    assert clarabel["certified"] and clarabel["margin"] > 0.0
    if scs["certified"]:
        assert np.isclose(scs["decay_rate"], clarabel["decay_rate"], rtol=1e-3)
        assert np.isclose(report["scs_over_clarabel_time"],
                          scs["decay_search_s"] / clarabel["decay_search_s"])
    variants = report["certificate_variants"]
    assert set(variants) == {"continuous", "with_actuators", "sampled", "sampled_with_actuators"}
    assert all(v["certified"] and v["solves"] > 0 and v["seconds"] > 0.0
               for v in variants.values())
    # the thrust lag slows the loop: its certified decay is below the loop without it
    assert variants["with_actuators"]["decay_rate"] < variants["continuous"]["decay_rate"]
    boxed = report["box_certificate_variants"]
    assert set(boxed) == set(variants) and all(v["certified"] for v in boxed.values())
    for name, figures in boxed.items():       # more plants, less room, and more solves
        assert figures["decay_rate"] < variants[name]["decay_rate"]
        assert figures["solves"] > variants[name]["solves"]
        assert np.isclose(report["box_over_model_time"][name],
                          figures["seconds"] / variants[name]["seconds"])
    refusal = report["refusal"]
    assert set(refusal) == {"with_actuators", "sampled_with_actuators"}
    assert all(not r["certified"] and 0.0 < r["max_gain_scale"] < 1.0
               and r["named_scale_certifies"] and r["solves"] > 0 for r in refusal.values())
    placement = report["placement"]
    assert set(placement) == {"4", "6"} and all(p["solved"] > 0 for p in placement.values())
    assert np.isclose(report["placement_6_over_4"],
                      placement["6"]["per_start_s"] / placement["4"]["per_start_s"])
    # six sensors resolve z better than four in the same box
    assert placement["6"]["criterion_value"] < placement["4"]["criterion_value"]
    assert set(report["startup_s"]) == {"--help", "sensors check", "check-certificate",
                                        "design"}
    assert all(seconds > 0.0 for seconds in report["startup_s"].values())
    campaign = report["campaign"]
    assert campaign["runs"] == 2 and min(campaign[key] for key in (
        "serial_s", "one_worker_s", "two_workers_s")) > 0.0
    assert np.isclose(campaign["two_over_one"],
                      campaign["two_workers_s"] / campaign["one_worker_s"])
    assert np.isclose(campaign["overhead_share"], campaign["overhead_per_task_s"] * 2
                      / campaign["serial_s"])


@pytest.mark.slow
def test_bench_reports_the_exported_step_the_ice_tank_and_the_optimiser():
    report = _bench("observer", "export", "optimise")
    assert np.isclose(report["observer_share_of_sample"],
                      1e-6 * report["observer_step_us"] / 0.02)
    step = {key: report[key] for key in ("c_loop_us", "ctypes_us", "casadi_python_us",
                                         "numpy_us")}
    assert all(value > 0.0 for value in step.values())
    # the C loop is the floor: ctypes adds Python's call overhead to the same code
    assert step["ctypes_us"] > step["c_loop_us"]
    assert np.isclose(report["casadi_python_over_c_loop"],
                      step["casadi_python_us"] / step["c_loop_us"])
    assert np.isclose(report["step_gflops_per_s"],
                      report["step_flops"] / report["c_loop_us"] / 1e3)
    assert report["step_flops"] > 1000 and report["compile_s"] > 0.0
    assert report["simulate_real_time_factor_c"]["ads-aff"] > 0.0
    ice = report["ice_tank"]
    assert np.isclose(ice["ice_over_open_water_cost"],
                      ice["open_water_real_time_factor"] / ice["real_time_factor"])
    # the engine costs something, and holds still all but the floes near the hull
    assert ice["ice_over_open_water_cost"] > 1.0 and 0 < ice["active_floes"] < ice["floes"]
    assert ice["breaks"] >= ice["rubble"] > 0 and ice["engine_rate_hz"] == 100.0
    optimise = report["optimise"]
    assert optimise["certified"] and optimise["evaluations"] > 1 and optimise["solves"] > 1
    assert np.isclose(optimise["seconds"], optimise["tune_s"] + optimise["certify_s"])


def test_bench_refuses_an_unknown_section():
    assert_bad_input(aff("bench", "--only", "simulate,warp"), "--only: unknown section 'warp'")


def test_certify_writes_a_certificate_that_rechecks_and_detects_tampering(tmp_path):
    out = tmp_path / "cert.json"
    result = aff("certify", "ads-aff", "--json", "--out", out)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    for key in ("certified", "decay_rate", "iss_gain", "l2_gain", "analytic", "solver", "status",
                "min_eig_margin"):
        assert key in report
    assert report["certified"] and report["status"] == "optimal"
    assert set(report["analytic"]) >= {"k", "lambda", "gamma"}
    assert aff("check-certificate", out).returncode == 0
    forged = json.loads(out.read_text())
    forged["lmis"][0]["rate"] *= 3.0
    forged["decay_rate_nominal"] = forged["lmis"][0]["rate"]
    bad = tmp_path / "forged.json"
    bad.write_text(json.dumps(forged))
    checked = aff("check-certificate", bad, "--json")
    assert checked.returncode == 1 and not json.loads(checked.stdout)["valid"]
    bad.write_text("{not json")
    assert_bad_input(aff_here("check-certificate", bad), "malformed JSON")


def test_certify_sampled_rechecks_and_refuses_what_it_does_not_cover(tmp_path):
    out = tmp_path / "sampled.json"
    result = aff("certify", "ads-aff", "--sampled", "--sample-time", "0.05", "--json",
                 "--out", out)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["certified"] and report["sample_time"] == 0.05
    assert aff("check-certificate", out).returncode == 0
    design = tmp_path / "model.toml"
    design.write_text((ROOT / "design" / "designs" / "ads-aff.toml").read_text()
                      .replace('kind = "direct"', 'kind = "model"'))
    assert_bad_input(aff_here("certify", design, "--sampled"),
                     "the sampled loop covers the filters of a constant-load model")
    assert_bad_input(aff_here("certify", "ads-aff", "--sampled", "--sample-time", "2"),
                     "--sample-time: expected 1e-4 s to 1 s")


def test_certify_refuses_what_it_cannot_certify(tmp_path):
    assert aff("certify", "ads-npid").returncode == 1
    design = tmp_path / "indefinite.toml"
    design.write_text('[vessel]\npreset = "ads"\n[law]\nkind = "prop1"\nK1 = [0.3, -0.1, 0.3]\n'
                      'K2 = [800.0, 1400.0, 3600.0]\n[rejection]\nkind = "direct"\nmu = 1.0\n')
    assert_bad_input(aff_here("certify", design), "K1: expected a positive definite matrix")


def test_readme_design_script_runs(tmp_path):
    """The README's Python example works as printed."""
    text = (ROOT / "README.md").read_text()
    scripts = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert scripts, "the README shows no Python example"
    script = tmp_path / "design_script.py"
    script.write_text(scripts[0])
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                            cwd=tmp_path, timeout=600)
    assert result.returncode == 0, result.stderr
    assert "decay rate" in result.stdout and "rank 12" in result.stdout


def test_aff_design_optimise_refuses_what_it_does_not_cover(tmp_path):
    assert_bad_input(aff_here("design", "ads-npid", "--optimise"), "gain tuning covers")
    assert_bad_input(aff_here("design", "ads-aff", "--out", tmp_path / "x.toml"),
                     "--out: only with --optimise")
    assert_bad_input(aff_here("design", "ads-aff", "--optimise", "--seeds", "many"),
                     "--seeds: expected a whole number")


def test_sensors_place_reports_and_plots_a_placement_better_than_table_6(tmp_path):
    plot = tmp_path / "placement.png"
    result = aff("sensors", "place", "ads-hull", "--json", "--plot", plot)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    for key in ("positions", "criterion", "criterion_value", "condition_number", "noise_gain"):
        assert key in report
    assert np.shape(report["positions"]) == (4, 3) and report["beats_random"]
    assert report["criterion_value"] <= report["random_best"]
    assert report["baseline"]["suite"] == "ads" and report["baseline"]["improvement"] > 1.0
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    problem = tmp_path / "bad.toml"
    problem.write_text('sensors = 4\ncriterion = "a-optimal"\nmin_spacing = 0.5\n'
                       'noise_std = 0.01\n[[region]]\nlower = [0, 0, 0]\nupper = [1, 1, 0]\n')
    assert_bad_input(aff_here("sensors", "place", problem), "upper > lower")


def test_make_log_and_estimate_report_the_error_against_the_true_load(tmp_path):
    log, plot = tmp_path / "log.csv", tmp_path / "estimate.png"
    assert aff("make-log", log, "--duration", "30", "--seed", "4").returncode == 0
    result = aff("estimate", log, "--json", "--plot", plot, "--mu", "1.0")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert set(report["truth"]["rms_error"]) == {"x", "y", "n"}
    assert report["linear_acceleration"].startswith("bias-corrected")
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = log.read_text().splitlines()
    lines[5] = ",".join(["nan"] + lines[5].split(",")[1:])
    log.write_text("\n".join(lines) + "\n")
    assert_bad_input(aff_here("estimate", log), "line 6: column t: expected a finite number")
    assert_bad_input(aff_here("estimate", log, "--mu", "-1"), "--mu: expected a finite value > 0")
    assert_bad_input(aff_here("estimate", log, "--vessel", "titanic"), "--vessel: unknown preset")

