"""The example scripts in examples/ run as printed and show what they say they show."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).parents[1] / "examples"


def _run(script, *arguments):
    result = subprocess.run([sys.executable, str(EXAMPLES / script), *map(str, arguments)],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    return result.stdout


def _numbers(pattern, text):
    return [float(value) for value in re.findall(pattern, text)]


@pytest.mark.slow
def test_a_vessel_of_ones_own_is_designed_certified_and_simulated():
    text = _run("design_a_vessel.py")
    norm, = _numbers(r"H-infinity norm d' -> eta~ ([0-9.e-]+)", text)
    gain, = _numbers(r"L2 gain d' -> x~ ([0-9.e-]+)", text)
    assert norm <= gain                                    # the certificate bounds the norm
    rms, = _numbers(r"RMS position error ([0-9.]+) m", text)
    assert 0.0 < rms < 0.05


@pytest.mark.slow
def test_the_placed_sensors_beat_the_table_6_layout_on_every_dp_quantity():
    text = _run("place_sensors.py")
    assert len(re.findall(r"sensor \d: x", text)) == 4
    for placed, table6 in re.findall(r"([0-9.]+) placed, ([0-9.]+) Table 6", text):
        assert float(placed) < float(table6)


@pytest.mark.slow
def test_the_certified_export_runs_as_an_fmu_beside_the_python_reference(tmp_path):
    text = _run("certify_export_and_run_the_fmu.py", tmp_path / "fmu")
    assert "certified: True" in text and "no problems" in text
    difference, = _numbers(r"max_rel_difference ([0-9.e+-]+)", text)
    assert difference < 1e-9
    assert (tmp_path / "fmu" / "ads_aff.fmu").is_file()


DESIGNS = ("ads-aff-uncertain.toml",)
"""The example files that are designs; the other TOML examples are scenarios."""


@pytest.mark.parametrize("name", sorted(p.name for p in EXAMPLES.glob("*.toml")))
def test_the_example_files_are_valid_scenarios_and_designs(name):
    from aff.design.design_file import load_design
    from aff.verify.simulation.scenario_file import load_scenario

    if name in DESIGNS:
        design = load_design(EXAMPLES / name)
        assert design.uncertainty.mass == 0.2 and design.uncertainty.damping == 0.5
        return
    scenario = load_scenario(EXAMPLES / name, load_design("ads-aff").vessel)
    if name == "mismatched-plant.toml":
        assert scenario.plant.mass == (1.2,) * 3 and scenario.plant.damping == (0.5, 0.5, 1.0)
