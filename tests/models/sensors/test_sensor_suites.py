"""Sensor suites from presets and TOML files, and what bad files are told."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from aff.models.errors import ConfigError
from aff.models.sensors.suite_presets import preset_names
from aff.models.sensors.suites import load_suite

TABLE_1 = [[0.358, 0.804, -4.321], [14.978, 0.039, 0.568],
           [-7.454, 4.123, -0.012], [-7.545, -4.251, -0.730]]
TABLE_6 = [[3.0, 0.0, 0.3], [0.0, 0.6, 0.0], [-3.0, 0.0, 0.3], [0.0, -0.6, 0.0]]


def test_presets_hold_tables_1_and_6():
    assert {"gunnerus", "ads"} <= set(preset_names())
    assert_allclose(load_suite("gunnerus").levers, TABLE_1)
    assert_allclose(load_suite("ads").levers, TABLE_6)


def write(tmp_path, text, name="suite.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_user_file_loads_like_the_preset(tmp_path):
    text = "".join(f'[[sensor]]\nname = "s{i}"\nposition = {p}\n\n' for i, p in enumerate(TABLE_6))
    suite = load_suite(write(tmp_path, text))
    assert_allclose(suite.levers, load_suite("ads").levers)
    assert [s.name for s in suite.sensors] == ["s0", "s1", "s2", "s3"]


@pytest.mark.parametrize("text, expected", [
    ("[[sensor]\nposition = [1, 2, 3]\n", "malformed TOML"),
    ('[[sensor]]\nname = "bow"\nposition = [3.0, 0.0]\n', "position has 2 entries; expected 3"),
    ('[[sensor]]\nname = "bow"\nposition = [3.0, nan, 0.3]\n', "position[1]: expected a finite"),
    ('[[sensor]]\nname = "bow"\nposition = [inf, 0.0, 0.3]\n', "position[0]: expected a finite"),
    ('[[sensor]]\nname = "bow"\nposition = [3.0, "0", 0.3]\n', "position[1]: expected a number"),
    ('[[sensor]]\nname = "bow"\nposition = [3, 0, 0]\nmass = 2\n',
     "unknown key 'mass'; allowed: name, position, note"),
    ('vessel = "x"\n[[sensor]]\nposition = [3, 0, 0]\n',
     "unknown key 'vessel'; allowed: name, description, sensor"),
    ('[[sensor]]\nname = "bow"\n', "missing key 'position'"),
    ('name = "empty"\n', "missing key 'sensor'"),
    ('[[sensor]]\nname = "a"\nposition = [1, 0, 0]\n[[sensor]]\nname = "a"\nposition = [0, 1, 0]\n',
     "name used twice"),
])
def test_bad_files_name_the_field_and_the_reason(tmp_path, text, expected):
    with pytest.raises(ConfigError) as error:
        load_suite(write(tmp_path, text))
    message = str(error.value)
    assert expected in message
    assert "\n" not in message


def test_unknown_preset_lists_the_presets():
    with pytest.raises(ConfigError, match="presets: ads, gunnerus"):
        load_suite("no-such-suite")


def test_too_few_sensors_is_a_valid_file(tmp_path):
    suite = load_suite(write(tmp_path, '[[sensor]]\nposition = [1, 2, 3]\n'))
    assert suite.levers.shape == (1, 3)
    assert np.all(np.isfinite(suite.levers))
