"""Design AFF for a vessel of your own: from its matrices to a certified, simulated loop.

A vessel twice as heavy as the model-scale drillship of the paper (Table 2),
with the same shape of damping; Proposition 2 gains and the direct filter
(58); the ADS accelerometer suite. The script prints the loop's slowest pole
and H-infinity norm (python-control), the certificate, and 30 s in closed loop
with the observer, and exits 1 if the design does not certify.

    python examples/design_a_vessel.py
"""

import sys

import control
import numpy as np

from aff.design import closed_loop_system, design_from_dict
from aff.verify import Scenario, certify, run_metrics, simulate_design

MASS = 2.0 * np.array([[2858.0, 0.0, 0.0], [0.0, 4792.0, -1156.0], [0.0, -1156.0, 12174.0]])
DAMPING = 2.0 * np.array([[114.8, 0.0, 0.0], [0.0, 379.4, -243.8], [0.0, -80.6, 3711.5]])

design = design_from_dict({
    "vessel": {"M": MASS.tolist(), "D": DAMPING.tolist()},
    "law": {"kind": "prop2", "C1": [0.3, 0.3, 0.3], "C2": [1700.0, 2800.0, 7200.0],
            "kappa1": 0.1},
    "rejection": {"kind": "direct", "mu": 2.0},
    "envelope": {"r_max": 0.05},
    "sensors": {"suite": "ads"},
}, "heavy-ads")

loop = closed_loop_system(design)
print(f"slowest pole {max(control.poles(loop).real):.3f} 1/s, H-infinity norm d' -> eta~ "
      f"{control.norm(loop, p='inf'):.3g}")
certificate = certify(design)
if not certificate["certified"]:
    print(f"not certified: {certificate['reason']}")
    sys.exit(1)
print(f"certified: decay rate {certificate['decay_rate']:.3f} 1/s, L2 gain d' -> x~ "
      f"{certificate['l2_gain_d_dot']:.3g}")
run = simulate_design(design, Scenario(duration=30.0))
metrics = run_metrics(run)
print(f"30 s in closed loop: RMS position error {metrics['rms_position_error']:.4f} m, "
      f"largest heading error {metrics['max_heading_error']:.3f} deg")
