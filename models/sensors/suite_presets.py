"""The accelerometer suites that ship with the workbench: their folder and their names.

Apart from the suite reader (``aff.models.sensors.suites``), which loads
numpy, so that the command line can name them in its ``--help`` without
loading anything.
"""

from pathlib import Path

PRESET_DIR = Path(__file__).parent / "suites"
"""The folder of the preset suite files, NAME.toml (Tables 1 and 6 of the paper)."""


def preset_names():
    """Names of the built-in suites."""
    return sorted(path.stem for path in PRESET_DIR.glob("*.toml"))
