"""Certify a design, export it as C and as an FMU, and run the FMU in the loop with fmpy.

The shipped ads-aff design: its sampled certificate with the thrust lag goes
into the export's manifest; the export is compiled with the strict flags and
self-tested, and its FMI 2.0 FMU is validated by fmpy and run against the
plant for 10 s beside the Python reference.

    python examples/certify_export_and_run_the_fmu.py [OUT_DIR]
"""

import sys
from pathlib import Path

from fmpy.validation import validate_fmu

from aff.design import load_design
from aff.verify import FmuStepComputer, Scenario, certify, export_and_build, simulate_design
from aff.verify.simulation.software_in_loop import compare_runs

out = Path(sys.argv[1] if len(sys.argv) > 1 else "aff-out/ads-aff-fmu")
design = load_design("ads-aff")
certificate = certify(design, with_actuators=True, sample_time=0.02)
print(f"certified: {certificate['certified']}, decay rate {certificate['decay_rate']:.3f} 1/s")
report = export_and_build(design, 0.02, out, certificate=certificate, fmu=True)
print(f"exported to {out}; {report['selftest']}")
problems = validate_fmu(report["fmu"])
print(f"fmpy validation of {Path(report['fmu']).name}: {problems or 'no problems'}")
scenario = Scenario(duration=10.0)
fmu = FmuStepComputer(report["fmu"])
try:
    through_the_fmu = simulate_design(design, scenario, computer=fmu)
finally:
    fmu.close()
difference = compare_runs(through_the_fmu, simulate_design(design, scenario))
print(f"10 s through the FMU against the Python reference: max_rel_difference "
      f"{difference['max_rel_difference']:.2g}")
sys.exit(0 if certificate["certified"] and not problems else 1)
