"""What we check: simulations, certificates and the paper's case studies, and the command line.

Subpackages: ``simulation`` (sampled-data simulators, the vessel closed
loop, scenarios, metrics, software in the loop), ``certificates`` (LMIs and
the certificates anyone can re-check), ``studies`` (the motivating example,
DP in ice, gain tuning, the load estimate on a log, the single-failure
table, campaigns and their Pareto fronts). The shell around them: ``cli`` (the ``aff``
command), ``demo``, ``bench``, ``reports``, ``figures``, ``progress``, ``result_files``,
``runtime`` (BLAS threads, worker processes), ``task_engine`` (the studies' runs as Dask
tasks), ``provenance``.
"""

from aff.models.public_api import lazy_names

_LOCATIONS = {
    "certify": "aff.verify.certificates.certificate",
    "check_certificate": "aff.verify.certificates.recheck",
    "certify_polytope": "aff.verify.certificates.polytope",
    "Scenario": "aff.verify.simulation.vessel",
    "simulate_design": "aff.verify.simulation.vessel",
    "run_metrics": "aff.verify.simulation.vessel",
    "export_and_build": "aff.verify.simulation.software_in_loop",
    "CStepComputer": "aff.verify.simulation.software_in_loop",
    "FmuStepComputer": "aff.verify.simulation.fmu_in_loop",
    "FmuPlant": "aff.verify.simulation.fmu_in_loop",
    "export_plant_fmu": "aff.verify.simulation.software_in_loop",
    "IceScenario": "aff.verify.studies.ice_scenario",
    "run_case_study": "aff.verify.studies.ice_case_study",
    "run_single_failure_table": "aff.verify.studies.single_failure",
    "tune": "aff.verify.studies.tuning",
}
__all__ = sorted(_LOCATIONS)
__getattr__, __dir__ = lazy_names(__name__, _LOCATIONS)
