"""Place four accelerometers in your hull and compare them with the layout you have.

The shipped problem ``ads-hull`` asks for four sensors anywhere in the
model-scale drillship's hull box, 0.5 m apart, minimising the noise of the
DP quantities (a_co x, y and alpha_z; A-optimal). The script solves it with
IPOPT from random starts and prints the positions and how the noise gains
compare with the paper's Table 6 layout.

    python examples/place_sensors.py
"""

from aff.design import assess_suite, load_placement, optimise_placement
from aff.models import load_suite

placement = load_placement("ads-hull")
result = optimise_placement(placement.problem)
print(f"{result['solved']} of {result['starts']} starts solved")
for index, position in enumerate(result["positions"], start=1):
    print(f"  sensor {index}: x {position[0]:+.3f} m, y {position[1]:+.3f} m, "
          f"z {position[2]:+.3f} m")
placed, table6 = assess_suite(result["positions"]), assess_suite(load_suite("ads").levers)
for quantity in ("a_co_x", "a_co_y", "alpha_z"):
    print(f"  noise gain {quantity}: {placed.noise_gain[quantity]:.3f} placed, "
          f"{table6.noise_gain[quantity]:.3f} Table 6")
