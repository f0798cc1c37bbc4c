"""What the world is: the vessel, its sensors, the ice and the motivating example's plant.

Subpackages: ``vessel`` (the 3-DOF model of eq. (18), presets, thrusters,
loads, references), ``sensors`` (accelerometers of eqs. (22)-(29), suites,
the DP sensor package, motion logs), ``ice`` (managed-ice fields and the
numerical ice tank), ``scalar`` (the plant of eq. (1) and its loads). The
shared pieces sit beside them: ``errors`` (the one error hierarchy),
``config`` (reading input), ``kinematics`` (R(psi), S(r), S(l)).
"""

from aff.models.public_api import lazy_names

_LOCATIONS = {
    "AffError": "aff.models.errors",
    "ConfigError": "aff.models.errors",
    "Vessel": "aff.models.vessel.dynamics",
    "vessel_dynamics": "aff.models.vessel.dynamics",
    "plant_step": "aff.models.vessel.plant",
    "PRESETS": "aff.models.vessel.presets",
    "SensorSuite": "aff.models.sensors.suites",
    "load_suite": "aff.models.sensors.suites",
    "config_matrix": "aff.models.sensors.accelerometers",
    "AccelerometerArray": "aff.models.sensors.accelerometers",
    "managed_ice_field": "aff.models.ice.field",
    "IceTank": "aff.models.ice.tank",
}
__all__ = sorted(_LOCATIONS)
__getattr__, __dir__ = lazy_names(__name__, _LOCATIONS)
