"""The reference of every input file the workbench reads: ``aff formats`` and
``docs/input-files.md``.

Each format is stated beside the reader that validates it
(``aff.models.file_format``); this module only gathers them, in the order a
user meets them.
"""

import dataclasses

from aff.design.design_file import DESIGN_FORMAT
from aff.design.sensing.placement_file import PLACEMENT_FORMAT
from aff.models.scalar.disturbances import DISTURBANCE_FORMAT
from aff.models.sensors.motion_log import MOTION_LOG_FORMAT
from aff.models.sensors.suites import SUITE_FORMAT
from aff.verify.certificates.polytope import SYSTEM_FILE_FORMAT
from aff.verify.certificates.recheck import CERTIFICATE_FORMAT
from aff.verify.simulation.scenario_file import SCENARIO_FORMAT
from aff.verify.studies.campaign_file import CAMPAIGN_FORMAT
from aff.verify.studies.ice_scenario import ICE_SCENARIO_FORMAT

FORMATS = {file_format.kind: file_format for file_format in (
    DESIGN_FORMAT, SUITE_FORMAT, PLACEMENT_FORMAT, SCENARIO_FORMAT, ICE_SCENARIO_FORMAT,
    CAMPAIGN_FORMAT, MOTION_LOG_FORMAT, DISTURBANCE_FORMAT, CERTIFICATE_FORMAT,
    SYSTEM_FILE_FORMAT)}
"""Every input file's format, by kind."""

INTRODUCTION = """# Input files

Every file the workbench reads, table by table and key by key: its type, the
unit of its value in the file, its default, the values the reader accepts and
what it sets. This page is what `aff formats` prints from the formats the
readers validate against (`models/file_format.py`); a test fails when it
differs from them. A unit is that of the value as the file writes it: an
angle whose unit says deg is in degrees there.
"""


def reference(kinds=None):
    """The Markdown reference of the formats ``kinds`` (default: all), with the
    introduction when all are given."""
    chosen = list(FORMATS) if kinds is None else list(kinds)
    sections = [FORMATS[kind].markdown() for kind in chosen]
    return "\n".join(([INTRODUCTION] if kinds is None else []) + sections).rstrip() + "\n"


def reference_document(kinds=None):
    """The formats ``kinds`` (default: all) as plain data, for ``--json``."""
    return {kind: dataclasses.asdict(FORMATS[kind])
            for kind in (list(FORMATS) if kinds is None else kinds)}
