"""Sampled-data implementations of the motivating example's controllers.

A controller runs once per sample time h. At sample k it is handed the time
t_k, the measured state (x_k, x'_k) and the plant's rates at the previous
sample, (x', x'')_{k-1} (NaN at k = 0): the acceleration an accelerometer
read while u_{k-1} was applied. It returns u_k, held over [t_k, t_k + h).

Delays are whole samples, delta = n h with n >= 1: the direct feedforward uses
the acceleration, velocity and control of sample k - n, which is exact for a
sampled controller (the continuous law (7) with delta = 0 would be an
algebraic loop). Before the first delayed sample exists, Delta = 0. The
filter state of (13)/(17a) and the PID integrator advance by forward Euler
with step h.
"""

import math

from aff.design.scalar.laws import (direct_feedforward, direct_feedforward_model_free,
                                    filtered_feedforward_rate, filtered_feedforward_rate_model_free,
                                    lyapunov_matrix, nominal_term, nominal_term_model_free, pid_law)
from aff.models.config import whole_number
from aff.models.delay import DelayLine
from aff.models.scalar.plant import ACCELERATION_INDEX


def point_reference(t):
    """Point stabilisation x_d = 0: returns (x_d, x_d', x_d'') = (0, 0, 0)."""
    return 0.0, 0.0, 0.0


class _TrackingController:
    """Shared bookkeeping: the error e = (x - x_d, x' - x_d') and the reference."""

    def __init__(self, k, dt, reference):
        if not dt > 0.0:
            raise ValueError(f"dt: expected a sample time > 0 s, got {dt}")
        self.k = tuple(float(gain) for gain in k)
        self.dt = float(dt)
        self.reference = reference

    def _error(self, t, state):
        position, velocity, acceleration = self.reference(t)
        return (state[0] - position, state[1] - velocity), acceleration


class DirectAFF(_TrackingController):
    """u = Gamma - Delta with Gamma of (4) and the direct feedforward (7).

    With ``model_free=True``: Gamma of (10a) and Delta of (10b).

    Parameters
    ----------
    k : (2,) sequence
        Nominal gains (k1, k2), eq. (3).
    delay_samples : int
        The measurement delay delta / h, >= 1.
    dt : float
        Sample time h [s].
    model_free : bool
        Use (10a)-(10b) instead of (4)-(7).
    reference : callable, optional
        t -> (x_d, x_d', x_d''); point stabilisation by default.
    """

    def __init__(self, k, delay_samples, dt, model_free=False, reference=point_reference):
        super().__init__(k, dt, reference)
        whole_number(delay_samples, "delay_samples", low=1)
        self.model_free = model_free
        self.delta = 0.0
        self._line = DelayLine(delay_samples - 1, None)
        self._previous = None  # (x'_{k-1}, u_{k-1})

    def step(self, t, state, previous_rates):
        """Return u_k [N] for the measured state at t_k."""
        if self._previous is not None:
            sample = (previous_rates[ACCELERATION_INDEX],) + self._previous
            delayed = self._line.push(sample)
            if delayed is not None:
                acceleration, velocity, control = delayed
                self.delta = (direct_feedforward_model_free(acceleration, control)
                              if self.model_free
                              else direct_feedforward(acceleration, velocity, control))
        e, reference_acceleration = self._error(t, state)
        gamma = (nominal_term_model_free(self.k, e, reference_acceleration) if self.model_free
                 else nominal_term(self.k, e, state[1], reference_acceleration))
        u = gamma - self.delta
        self._previous = (state[1], u)
        return u


class FilteredAFF(_TrackingController):
    """u = Gamma - Delta with Gamma of (4) and the filter (13) for Delta.

    With ``model_free=True``: Gamma of (10a) and the filter (17a).

    Parameters
    ----------
    k : (2,) sequence
        Nominal gains (k1, k2), eq. (3).
    mu : float
        Filter gain [1/s], > 0, with mu h < 2 for the Euler step to be stable.
    dt : float
        Sample time h [s].
    q : float
        Weight of the Lyapunov equation that gives P.
    model_free : bool
        Use (10a)-(17a) instead of (4)-(13).
    reference : callable, optional
        t -> (x_d, x_d', x_d''); point stabilisation by default.
    """

    def __init__(self, k, mu, dt, q=1.0, model_free=False, reference=point_reference):
        super().__init__(k, dt, reference)
        if not 0.0 < mu * dt < 2.0:
            raise ValueError(f"mu: expected 0 < mu h < 2 for a stable filter step, "
                             f"got mu = {mu} 1/s with h = {dt} s")
        self.mu = float(mu)
        self.lyapunov = lyapunov_matrix(self.k, q)
        self.model_free = model_free
        self.delta = 0.0
        self._previous = None  # (e_{k-1}, Gamma_{k-1}, x'_{k-1})

    def step(self, t, state, previous_rates):
        """Return u_k [N] for the measured state at t_k."""
        if self._previous is not None:
            e, gamma, velocity = self._previous
            acceleration = previous_rates[ACCELERATION_INDEX]
            rate = (filtered_feedforward_rate_model_free(self.lyapunov, self.mu, e, gamma,
                                                         acceleration)
                    if self.model_free
                    else filtered_feedforward_rate(self.lyapunov, self.mu, e, gamma,
                                                   acceleration, velocity))
            self.delta += self.dt * rate
        e, reference_acceleration = self._error(t, state)
        gamma = (nominal_term_model_free(self.k, e, reference_acceleration) if self.model_free
                 else nominal_term(self.k, e, state[1], reference_acceleration))
        self._previous = (e, gamma, state[1])
        return gamma - self.delta


class PID(_TrackingController):
    """The baseline u = -k e - k_i int(e) dt of Section I-A-3, forward-Euler integral.

    Parameters
    ----------
    k : (2,) sequence
        Gains (k1, k2).
    ki : (2,) sequence
        Integral gains on (x - x_d, x' - x_d').
    dt : float
        Sample time h [s].
    reference : callable, optional
        t -> (x_d, x_d', x_d''); point stabilisation by default.
    """

    def __init__(self, k, ki, dt, reference=point_reference):
        super().__init__(k, dt, reference)
        self.ki = tuple(float(gain) for gain in ki)
        self._integral = [0.0, 0.0]
        self._previous_error = None

    def step(self, t, state, previous_rates):
        """Return u_k [N] for the measured state at t_k."""
        if self._previous_error is not None:
            self._integral = [total + self.dt * err
                              for total, err in zip(self._integral, self._previous_error)]
        e, _ = self._error(t, state)
        self._previous_error = e
        return pid_law(self.k, self.ki, e, self._integral)


def delay_in_samples(delay, dt):
    """delta / h as a whole number of samples >= 1.

    Raises
    ------
    ValueError
        If ``delay`` is not a positive whole multiple of ``dt`` (to 1e-9 relative).
    """
    samples = round(delay / dt)
    if samples < 1 or not math.isclose(samples * dt, delay, rel_tol=1e-9, abs_tol=1e-15):
        raise ValueError(f"delta: expected a whole multiple >= 1 of the sample time "
                         f"{dt} s, got {delay} s")
    return samples
