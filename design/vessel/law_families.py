"""The families of DP laws a design may name: one class per ``[law] kind``.

A :class:`LawFamily` is the one place that knows a kind of law: the keys of
its ``[law]`` table and how they become gains, whether it is an AFF law
(tau = Gamma - Delta with a rejection filter of ``aff.design.vessel.rejection``
fed by the measured acceleration) and then its nominal law Gamma and its
analytic ISS constants, which gains a tuning may move, and what a design
report shows of it. A new law is one subclass and one entry in
:data:`LAW_FAMILIES` (:func:`register_law`).
"""

from abc import ABC, abstractmethod

import numpy as np

from aff.design.vessel.laws import iss_constants, prop1_law, prop2_gains, prop2_law
from aff.design.vessel.npid import tuned_gains
from aff.models.config import entries_at_most, positive_float, symmetric_positive_definite
from aff.models.errors import ConfigError
from aff.models.file_format import REQUIRED, Key

LAW_FAMILIES = {}
"""The laws a design's ``[law] kind`` may name: kind -> :class:`LawFamily` class."""


def register_law(cls):
    """Add a :class:`LawFamily` subclass to :data:`LAW_FAMILIES` under its ``kind``."""
    LAW_FAMILIES[cls.kind] = cls
    return cls


def _matrix_list(value):
    return None if value is None else np.asarray(value, dtype=float).tolist()


class LawFamily(ABC):
    """One kind of DP law."""

    kind = None
    """The ``[law] kind`` of a design file."""
    fields = ()
    """The keys of the ``[law]`` table besides ``kind``, all required, as
    ``aff.models.file_format.Key``s (the design file's reference)."""
    keys = ()
    """Their names."""
    feedforward = False
    """True for an AFF law: tau = Gamma - Delta, with a rejection filter and the accelerometer
    observer; False for a law that measures the position alone."""

    @abstractmethod
    def gains(self, table, vessel, where):
        """The ``Design`` fields of a validated ``[law]`` table.

        Raises
        ------
        ConfigError
            Naming the key and the reason.
        """

    @abstractmethod
    def report(self, design):
        """The fields ``aff design`` reports for this law (gains and analytic constants)."""


class _BacksteppingLaw(LawFamily):
    """Propositions 1 and 2: backstepping on the VP errors, with AFF."""

    feedforward = True
    tuned_gains = ()
    """The diagonal gains a tuning moves, by their ``[law]`` keys."""
    tuned_scalars = ()
    """The scalar ``[law]`` keys a tuning moves."""

    @abstractmethod
    def nominal(self, design, position_error, velocity_error, yaw_rate, rho,
                reference_acceleration):
        """Gamma of the law [N, N, N m]; arguments as ``aff.design.vessel.laws.prop1_law``."""

    @abstractmethod
    def iss_constants(self, design):
        """The analytic constants k, lambda, gamma of (38) (``aff.design.vessel.laws``)."""

    def report(self, design):
        constants = self.iss_constants(design)
        return {"analytic": {"k": constants.k, "lambda": constants.lam,
                             "lambda_with_input": constants.lam_with_input,
                             "gamma": constants.gamma, "c1": constants.c1, "c2": constants.c2,
                             "c3": constants.c3, "sigma1": constants.sigma1,
                             "sigma2": constants.sigma2}}


GAIN_LIMITS = {"K1": ("1/s", 1e3), "C1": ("1/s", 1e3),
               "K2": ("N s/m, N m s/rad", 1e14), "C2": ("N s/m, N m s/rad", 1e14)}
"""Unit and largest |entry| of each gain matrix: K_1 and C_1 are rates (a position error
corrected in a millisecond), K_2 and C_2 scale with the vessel's mass."""

MAX_BANDWIDTH = 1e3
"""Largest nPID bandwidth [rad/s]."""


def _gain(table, key, where):
    """The gain matrix ``key``: symmetric positive definite, within ``GAIN_LIMITS``."""
    unit, largest = GAIN_LIMITS[key]
    return entries_at_most(symmetric_positive_definite(table[key], f"{where}: {key}"),
                           f"{where}: {key}", largest, unit)


def _gain_key(name, meaning):
    """The design file's key of the gain matrix ``name`` (``GAIN_LIMITS``)."""
    unit, largest = GAIN_LIMITS[name]
    return Key(name, "[3 floats] or 3x3", unit, REQUIRED,
               f"symmetric positive definite, |entries| at most {largest:g}", meaning)


@register_law
class Proposition1(_BacksteppingLaw):
    """Proposition 1, eq. (37): gains K_1, K_2."""

    kind = "prop1"
    fields = (_gain_key("K1", "K_1 of eq. (37) (three numbers: a diagonal matrix)"),
              _gain_key("K2", "K_2 of eq. (37)"))
    keys = tuple(key.name for key in fields)
    tuned_gains = ("K1", "K2")

    def gains(self, table, vessel, where):
        return {"k1": _gain(table, "K1", where), "k2": _gain(table, "K2", where)}

    def nominal(self, design, position_error, velocity_error, yaw_rate, rho,
                reference_acceleration):
        return prop1_law(design.vessel.mass, design.k1, design.k2, position_error,
                         velocity_error, yaw_rate, rho, reference_acceleration)

    def iss_constants(self, design):
        return iss_constants(design.vessel.mass, design.k1, design.k2, "prop1")


@register_law
class Proposition2(_BacksteppingLaw):
    """Proposition 2, eq. (49): K_1 = C_1 + kappa_1 I, K_2 = C_2 + I / (4 kappa_1)."""

    kind = "prop2"
    fields = (
        _gain_key("C1", "C_1 of eq. (49): K_1 = C_1 + kappa_1 I (three numbers: a diagonal "
                  "matrix)"),
        _gain_key("C2", "C_2 of eq. (49): K_2 = C_2 + I / (4 kappa_1)"),
        Key("kappa1", "float", "1/s", REQUIRED, "1e-6 to 1e6", "kappa_1 of eq. (49)",
            (1e-6, 1e6)))
    keys = tuple(key.name for key in fields)
    tuned_gains = ("C1", "C2")
    tuned_scalars = ("kappa1",)

    def gains(self, table, vessel, where):
        fields = {"c1": _gain(table, "C1", where), "c2": _gain(table, "C2", where),
                  "kappa1": positive_float(table["kappa1"], f"{where}: kappa1", "1/s")}
        if not 1e-6 <= fields["kappa1"] <= 1e6:
            raise ConfigError(f"{where}: kappa1: expected 1e-6 to 1e6 1/s, got "
                              f"{fields['kappa1']:g} (K2 holds I / (4 kappa1))")
        fields["k1"], fields["k2"] = prop2_gains(fields["c1"], fields["c2"], fields["kappa1"])
        return fields

    def nominal(self, design, position_error, velocity_error, yaw_rate, rho,
                reference_acceleration):
        return prop2_law(design.vessel.mass, design.k1, design.k2, position_error,
                         velocity_error, yaw_rate, rho, reference_acceleration)

    def iss_constants(self, design):
        return iss_constants(design.vessel.mass, design.k1, design.k2, "prop2", design.c1,
                             design.c2)

    def report(self, design):
        return {"C1": _matrix_list(design.c1), "C2": _matrix_list(design.c2),
                "kappa1": design.kappa1, **super().report(design)}


@register_law
class NonlinearPid(LawFamily):
    """The ice-adapted nPID baseline with its passive observer (``aff.design.vessel.npid``)."""

    kind = "npid"
    fields = (
        Key("bandwidth", "float", "rad/s", REQUIRED, f"> 0, at most {MAX_BANDWIDTH:g}",
            "closed-loop bandwidth of the tuning rule", (0.0, MAX_BANDWIDTH)),
        Key("damping_ratio", "float", "-", REQUIRED, "> 0, at most 100",
            "relative damping of the tuning rule", (0.0, 100.0)),
        Key("observer_bandwidth", "float", "rad/s", REQUIRED, f"> 0, at most {MAX_BANDWIDTH:g}",
            "bandwidth of the passive observer", (0.0, MAX_BANDWIDTH)))
    keys = tuple(key.name for key in fields)

    def gains(self, table, vessel, where):
        tuning = {key: positive_float(table[key], f"{where}: {key}",
                                      "" if key == "damping_ratio" else "rad/s",
                                      100.0 if key == "damping_ratio" else MAX_BANDWIDTH)
                  for key in self.keys}
        try:
            gains = tuned_gains(vessel.mass, vessel.linear_damping, **tuning)
        except ValueError as error:
            raise ConfigError(f"{where}: {error}") from None
        return {"npid": gains, "npid_tuning": tuning}

    def report(self, design):
        gains = design.npid
        return {"Kp": _matrix_list(gains.kp), "Kd": _matrix_list(gains.kd),
                "Ki": _matrix_list(gains.ki),
                "observer": {"K1": _matrix_list(gains.k1), "K3": _matrix_list(gains.k3),
                             "K4": _matrix_list(gains.k4)},
                "tuning": design.npid_tuning, "analytic": None}
