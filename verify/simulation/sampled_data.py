"""Fixed-step sampled-data simulation of plants under digital controllers.

The controller runs at the sample time h and its output is held over each
sample interval (zero-order hold). Between samples the plant is integrated
with classical RK4 in ``substeps`` steps, with the disturbance d(t) evaluated
at every stage time, so the only approximation is RK4's own. Measurement
delays are whole samples and live in the controllers (see
``aff.design.scalar.controllers``), so they are exact.

Several controllers can run in lockstep against identical copies of the plant
and the same disturbance: one CasADi call then advances all of them.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from aff.models.buffered_function import BufferedFunction


@dataclass(frozen=True)
class Trajectory:
    """One closed-loop run on the sample grid.

    Attributes
    ----------
    t : (n + 1,) ndarray
        Sample times t_k [s].
    state : (n + 1, nx) ndarray
        Plant state at t_k.
    u : (n, nu) ndarray
        Control held over [t_k, t_k + h).
    d : (n + 1, nd) ndarray
        Disturbance at t_k.
    """

    t: np.ndarray
    state: np.ndarray
    u: np.ndarray
    d: np.ndarray


def rk4_step(plant, substeps=1):
    """One sample interval of ``plant`` under a held input, as a CasADi function.

    Parameters
    ----------
    plant : casadi.Function
        ``(state, u, d) -> state_dot``.
    substeps : int
        RK4 steps per sample interval, >= 1.

    Returns
    -------
    casadi.Function
        ``(state, u, d_stages, h) -> (state_next, state_dot)`` where
        ``d_stages`` (nd x (2 substeps + 1)) holds d at t, t + h/(2 m), ...,
        t + h, and ``state_dot`` is the plant rate just after the sample
        instant (what rate sensors and accelerometers read there).
    """
    nx, nu, nd = plant.size1_in(0), plant.size1_in(1), plant.size1_in(2)
    state, u = ca.SX.sym("state", nx), ca.SX.sym("u", nu)
    stages, h = ca.SX.sym("d_stages", nd, 2 * substeps + 1), ca.SX.sym("h")
    step = h / substeps
    x = state
    for j in range(substeps):
        d0, dm, d1 = stages[:, 2 * j], stages[:, 2 * j + 1], stages[:, 2 * j + 2]
        k1 = plant(x, u, d0)
        k2 = plant(x + step / 2 * k1, u, dm)
        k3 = plant(x + step / 2 * k2, u, dm)
        k4 = plant(x + step * k3, u, d1)
        x = x + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("rk4_step", [state, u, stages, h], [x, plant(state, u, stages[:, 0])],
                       ["state", "u", "d_stages", "h"], ["state_next", "state_dot"])


def _sample_disturbance(disturbance, times, nd):
    values = np.asarray(disturbance(times), dtype=float)
    if values.shape == times.shape:
        values = values[..., np.newaxis]
    if values.shape != times.shape + (nd,) or not np.all(np.isfinite(values)):
        raise ValueError(f"disturbance: expected finite values of shape {times.shape + (nd,)}, "
                         f"got shape {values.shape}")
    return values


def simulate(plant, controllers, disturbance, initial_state, duration, dt, start=0.0,
             substeps=1):
    """Run each controller in closed loop with its own copy of ``plant``.

    Parameters
    ----------
    plant : casadi.Function
        ``(state, u, d) -> state_dot``.
    controllers : sequence
        Objects with ``step(t, state, previous_rates) -> u``; ``previous_rates``
        is the plant's ``state_dot`` at the previous sample (NaN at the first).
    disturbance : callable
        d(t) for an array of times [s]; returns an array of that shape
        (scalar d) or with a trailing axis of length nd.
    initial_state : (nx,) array_like
        State at ``start``, the same for every run.
    duration : float
        Simulated time [s]; rounded to whole samples.
    dt : float
        Sample time h [s], > 0.
    start : float
        Initial time [s].
    substeps : int
        RK4 steps per sample.

    Returns
    -------
    list of Trajectory
        One per controller, in order.
    """
    if not dt > 0.0 or not duration > 0.0:
        raise ValueError(f"expected dt > 0 and duration > 0, got dt = {dt}, duration = {duration}")
    nx, nu, nd = plant.size1_in(0), plant.size1_in(1), plant.size1_in(2)
    runs = len(controllers)
    samples = int(round(duration / dt))
    times = start + dt * np.arange(samples + 1)
    fractions = np.arange(2 * substeps + 1) / (2 * substeps)
    stage_d = _sample_disturbance(disturbance, times[:-1, None] + dt * fractions, nd)
    sample_d = _sample_disturbance(disturbance, times, nd)
    # the disturbance is shared by all runs: map over the others only
    advance = BufferedFunction(rk4_step(plant, substeps).map("rk4_batch", "serial", runs,
                                                             [2, 3], []))

    state = np.empty((samples + 1, runs, nx))
    control = np.empty((samples, runs, nu))
    state[0] = np.asarray(initial_state, dtype=float).reshape(nx)
    rates = np.full((runs, nx), np.nan)
    for k in range(samples):
        for i, controller in enumerate(controllers):
            control[k, i] = controller.step(times[k], state[k, i], rates[i])
        next_state, state_dot = advance(state[k].T, control[k].T, stage_d[k].T, dt)
        state[k + 1] = next_state.reshape(nx, runs).T
        rates = state_dot.reshape(nx, runs).T
    return [Trajectory(times, state[:, i], control[:, i], sample_d) for i in range(runs)]
