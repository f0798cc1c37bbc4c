"""Vessel presets, with the source of every number.

No mass or damping matrices are published for the Arctic Drillship (ADS). We
take the standard route of rescaling a non-dimensional DP model: the
"bis" model of the 76.2 m supply vessel in Fossen's MSS toolbox (``supply.m``,
after Fossen, Sagatun & Sorensen 1996, Control Eng. Practice 4(3)), whose
dimensional matrices are

    M = m S M'' S,    D = m sqrt(g/L) S D'' S,    S = diag(1, 1, L),

with the ADS's own mass and length. Bis scaling keeps Froude similarity, so
the ADS gets the supply vessel's non-dimensional dynamics at its own size.

The split of M into rigid body and added mass, which only the Coriolis terms
need, uses the centre of gravity x_g ahead of CO (the ADS: Table 2; the supply
vessel: 0) and a yaw radius of gyration of 0.25 L about it. The quadratic
damping is cross-flow drag, X = -1/2 rho_w C_x B T |u| u, Y = -1/2 rho_w C_y L
T |v| v and N = -1/2 rho_w C_y T L^4 / 32 |r| r (strip integral of the sway
drag over the hull length), with C_x = 0.5 and C_y = 1.0: order-of-magnitude
drag coefficients of a blunt hull, not identified values.
"""

import math

import numpy as np

from aff.models.vessel.dynamics import Thruster, Vessel

GRAVITY = 9.81  # m/s^2

SUPPLY_M_BIS = np.array([[1.1274, 0.0, 0.0], [0.0, 1.8902, -0.0744], [0.0, -0.0744, 0.1278]])
"""Non-dimensional mass matrix M'' of MSS ``supply.m``."""

SUPPLY_D_BIS = np.array([[0.0358, 0.0, 0.0], [0.0, 0.1183, -0.0124], [0.0, -0.0041, 0.0308]])
"""Non-dimensional linear damping D'' of MSS ``supply.m``."""

RADIUS_OF_GYRATION = 0.25   # R_66 / L, assumed
SURGE_DRAG = 0.5            # C_x, assumed
CROSS_FLOW_DRAG = 1.0       # C_y, assumed


def bis_vessel(name, mass, length, beam, draught, water_density, thrusters, source,
               centre_of_gravity=0.0):
    """A vessel from the supply-vessel bis model rescaled to ``mass`` [kg] and ``length`` [m].

    ``centre_of_gravity`` is x_g [m], positive ahead of CO.
    """
    scale = np.diag([1.0, 1.0, length])
    total = mass * scale @ SUPPLY_M_BIS @ scale
    x_g = centre_of_gravity
    yaw_inertia = mass * ((RADIUS_OF_GYRATION * length) ** 2 + x_g ** 2)
    rigid = np.array([[mass, 0.0, 0.0], [0.0, mass, mass * x_g], [0.0, mass * x_g, yaw_inertia]])
    damping = mass * math.sqrt(GRAVITY / length) * scale @ SUPPLY_D_BIS @ scale
    half_rho = 0.5 * water_density
    quadratic = (half_rho * SURGE_DRAG * beam * draught,
                 half_rho * CROSS_FLOW_DRAG * length * draught,
                 half_rho * CROSS_FLOW_DRAG * draught * length ** 4 / 32.0)
    return Vessel(name, rigid, total - rigid, damping, quadratic, tuple(thrusters), length, source)


def ads():
    """The Arctic Drillship at model scale (Tables 2-3).

    Mass: displacement 2.535 m^3 (Table 2, MS) in fresh water of 1000 kg/m^3
    (Table 7) gives 2535 kg. L_pp 6.13 m, beam 1.37 m, draught 0.4 m (Table 2,
    MS). The centre of gravity lies 3.18 m from the aft perpendicular (Table
    2), 0.115 m ahead of CO taken at mid-length. Six azimuth thrusters of 45 N
    at the positions of Table 3 (given there in mm), together the 270 N of
    Table 2. Table 3 lists the port thrusters at positive y, while Table 6 puts
    the starboard sensor at positive y (the body-frame convention used here);
    the numbers are kept as printed, and since the layout is symmetric only the
    names may be mirrored.
    """
    table_3 = [("port bow", 2272, 316), ("centre bow", 2644, 0), ("starboard bow", 2272, -316),
               ("centre stern", -3102, 0), ("port stern", -2664, 190),
               ("starboard stern", -2664, -190)]
    thrusters = [Thruster(name, (x_mm / 1000.0, y_mm / 1000.0), 45.0)
                 for name, x_mm, y_mm in table_3]
    return bis_vessel("ads", mass=2.535 * 1000.0, length=6.13, beam=1.37, draught=0.4,
                      water_density=1000.0, thrusters=thrusters,
                      centre_of_gravity=3.18 - 6.13 / 2.0,
                      source="Kjerstad & Skjetne (2016) Tables 2, 3 and 7; M and D from MSS "
                             "supply.m rescaled (bis) to the ADS mass and length")


def supply():
    """The MSS supply vessel at full scale: L = 76.2 m, m = 6000 t (``supply.m``).

    Beam 18.8 m and draught 6.0 m (typical of a 76 m platform supply vessel;
    ``supply.m`` does not give them) enter only the quadratic damping. The
    thruster layout is illustrative, not from a published source: two stern
    azimuths of 400 kN and two bow tunnel thrusters of 150 kN.
    """
    thrusters = [Thruster("port stern azimuth", (-33.0, 5.0), 400e3),
                 Thruster("starboard stern azimuth", (-33.0, -5.0), 400e3),
                 Thruster("forward tunnel", (32.0, 0.0), 150e3, azimuth=False, angle=math.pi / 2),
                 Thruster("aft tunnel", (27.0, 0.0), 150e3, azimuth=False, angle=math.pi / 2)]
    return bis_vessel("supply", mass=6000e3, length=76.2, beam=18.8, draught=6.0,
                      water_density=1025.0, thrusters=thrusters,
                      source="MSS supply.m (Fossen, Sagatun & Sorensen 1996); beam, draught "
                             "and thrusters illustrative")


PRESETS = {"ads": ads, "supply": supply}
"""Vessel presets by name."""
