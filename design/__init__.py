"""What we choose: laws, rejection filters, the observer, sensor placement, the DP computer.

Subpackages: ``vessel`` (error dynamics (33)-(35), the law families of
Props. 1-2 and the nPID, the rejection filters (58), (61), (65), the
closed and sampled loops and their python-control systems, the sampled
controllers), ``sensing`` (the
observer of eqs. (30)-(32), the figures of merit and placement of a
suite, the load estimator (68)), ``dp`` (the DP computer and its CasADi
step), ``export`` (the export targets), ``scalar`` (the motivating
example's laws). ``design_file`` reads a design; ``designs/`` ships two.
"""

from aff.models.public_api import lazy_names

_LOCATIONS = {
    "Design": "aff.design.design_file",
    "load_design": "aff.design.design_file",
    "design_from_dict": "aff.design.design_file",
    "assess_suite": "aff.design.sensing.geometry",
    "load_placement": "aff.design.sensing.placement_file",
    "optimise_placement": "aff.design.sensing.placement",
    "RejectionFilter": "aff.design.vessel.rejection",
    "register_filter": "aff.design.vessel.rejection",
    "LawFamily": "aff.design.vessel.law_families",
    "register_law": "aff.design.vessel.law_families",
    "DpComputer": "aff.design.dp.computer",
    "export_design": "aff.design.export.c_code",
    "export_plant": "aff.design.export.plant",
    "closed_loop_system": "aff.design.vessel.control_systems",
}
__all__ = sorted(_LOCATIONS)
__getattr__, __dir__ = lazy_names(__name__, _LOCATIONS)
