"""The designs that ship with the workbench: their folder and their names.

Apart from the design reader (``aff.design.design_file``), which loads numpy
and the models, so that the command line can name them in its ``--help``
without loading anything.
"""

from pathlib import Path

DESIGN_DIR = Path(__file__).parent / "designs"
"""The folder of the shipped design files, NAME.toml."""


def design_names():
    """Names of the shipped designs."""
    return sorted(path.stem for path in DESIGN_DIR.glob("*.toml"))
