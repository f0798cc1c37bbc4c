"""Gain tuning: the gains and mu that minimise a certified gain of the sampled loop, within limits.

The problem. For a ``prop1`` or ``prop2`` design with the direct or CLF
filter, choose the diagonal gains (C_1, C_2 and kappa_1 of Proposition 2, or
K_1 and K_2 of Proposition 1) and the filter gain mu to minimise gamma, the
certified l2 gain from the load rate d' to the position and heading error
eta~ of the loop the controller really runs: sampled at h with the
acceleration a sample late, and with first-order thrusters
(``aff.design.vessel.sampled_loop``; gamma from the bounded-real LMI of
``aff.verify.certificates.lmi`` over the yaw-rate vertices). Subject to

- bandwidth: the largest |pole| of the nominal loop (53) at r = 0;
- noise: the RMS commanded thrust that white measurement noise on eta, nu
  and the acceleration causes (the discrete Lyapunov equation of the
  sampled loop, per axis);
- thrust: the feedback thrust sum_j |K_p,ij| e_j at the corner e of the
  expected error range, K_p = dGamma/deta~, within the thrust available;
- h mu <= 1 (the forward-Euler filter, ``check_filter_step``), and every
  parameter within a factor of 10 of the starting design;
- optionally, a smallest certified decay rate of the same loop: of the
  points that meet the other limits, the one with the lowest gain whose
  decay LMI is feasible at that rate (one solve per point tried) is chosen.

A design with an ``[uncertainty]`` box (``aff.design.vessel.uncertainty``) is a
requirement: gamma and the decay rate are then certified at every corner of
the box (``aff.verify.certificates.recheck.box_corners``) times the yaw-rate
vertices, one Lyapunov function for all, so the tuned gains minimise the
worst certified gain over the box and the tuned design's certificate (``aff
certify --sampled --with-actuators``) holds over it. The bandwidth and the
noise limits stay those of the model's loop.

The decay rate of start and answer is reported either way (a bisection
each), since a lower l2 gain may come with a slower decay. A limit on the
peak heading error is a simulated figure: ``compare_in_simulation`` checks
it on the seeds it runs.

The limits come from the design's [limits] table; without one, the start's
own bandwidth and noise thrust are the limits (no faster and no noisier than
the start), and the thrust limit applies only when stated. The noise model
is the scenario's white-noise one (its eta, nu and nu' levels, as the
``truth`` motion source draws them); with the observer in the loop the
estimation errors are coloured instead, which is one reason the tuned design
is simulated against the start before it is offered.

Why COBYLA. gamma(p) is the optimal value of a semidefinite program whose
matrices are matrix exponentials of the parameters: its gradient exists only
almost everywhere (it is a maximum-eigenvalue-type function) and would need
the SDP's dual variables and the derivatives of the exponentials. With at
most eight parameters and one SDP (about half a second) per evaluation, a
derivative-free trust-region method that builds linear models of the
objective and of each constraint (COBYLA, Powell 1994, as in SciPy) is the
fitting tool; IPOPT would work on finite differences of a non-smooth
function. Parameters are searched in logarithms, so that they stay positive
and a step means a ratio. The answer is the best evaluated point that meets
every limit exactly, never an infeasible last iterate.
"""

import copy
import math
from dataclasses import replace

import numpy as np
from scipy.linalg import solve_discrete_lyapunov
from scipy.optimize import minimize

from aff.design.design_file import design_from_dict
from aff.design.vessel.closed_loop import nominal_matrices
from aff.design.vessel.sampled_loop import SampledLoop
from aff.models.errors import CertificationError, DesignError
from aff.verify.certificates.lmi import decay_feasible, decay_rate, l2_gain
from aff.verify.certificates.recheck import box_corners
from aff.verify.simulation.vessel import run_metrics, simulate_design

SEARCH_FACTOR = 10.0
"""Each parameter stays within this factor of its starting value."""

STEP_TOLERANCE = 0.01
"""COBYLA stops when its trust region is this small in log-parameters (1 % steps)."""

MAX_EVALUATIONS = 150
"""COBYLA's budget of evaluations (each one loop's certified figures)."""


def noise_variances(scenario):
    """Variances of (n_eta, n_nu, n_a) of a simulation scenario, in the order of
    ``SampledLoop.measurement_noise``."""
    return np.concatenate([scenario.eta_noise, scenario.nu_noise, scenario.nu_dot_noise]) ** 2


def loop_figures(design, sample_time, variances, error_range=None):
    """The tuning figures of a design: certified objective and the limited quantities.

    Returns
    -------
    dict
        ``l2_gain`` (d' -> eta~, certified at the vertices r = -r_max, 0, r_max,
        at every corner of the design's [uncertainty] box; inf if the LMI is
        infeasible; the tuned design's full certificate adds the check between
        the vertices),
        ``bandwidth`` [rad/s], ``noise_thrust`` [N, N, N m], ``mu_h``, and
        ``feedback_thrust`` [N, N, N m] when ``error_range`` is given.
    """
    loop, systems = _vertex_loops(design, sample_time)
    position = np.eye(3, systems[0].a.shape[0])
    try:
        gain = l2_gain([s.a for s in systems], [s.b for s in systems], position,
                       sample_time=sample_time)["gain"]
    except CertificationError:
        gain = math.inf
    noise, c_thrust, d_thrust = loop.measurement_noise(0.0)
    covariance = np.diag(variances)
    frozen = loop.full(0.0).a
    figures = {"l2_gain": gain,
               "bandwidth": float(np.max(np.abs(np.linalg.eigvals(nominal_matrices(design)[0])))),
               "mu_h": design.mu * sample_time}
    if np.max(np.abs(np.linalg.eigvals(frozen))) < 1.0:
        state = solve_discrete_lyapunov(frozen, noise @ covariance @ noise.T)
        variance = np.diag(c_thrust @ state @ c_thrust.T + d_thrust @ covariance @ d_thrust.T)
        figures["noise_thrust"] = np.sqrt(variance)
    else:
        figures["noise_thrust"] = np.full(3, math.inf)
    if error_range is not None:
        position_gain = loop.plant_step(0.0)[3][:, :3]
        figures["feedback_thrust"] = np.abs(position_gain) @ np.asarray(error_range)
    return figures


def _vertex_loops(design, sample_time):
    """The model's sampled loop with thrust lag, and the systems its certificate is stated at:
    r = -r_max, 0, r_max, at every corner of the design's [uncertainty] box if it has one."""
    lag = design.thrust_time_constant
    rates = [-design.r_max, 0.0, design.r_max] if design.r_max > 0.0 else [0.0]
    loops = [SampledLoop(design, sample_time, corner_lag, plant)
             for plant, corner_lag in box_corners(design, lag)]
    model = loops[0] if design.uncertainty is None else SampledLoop(design, sample_time, lag)
    return model, [loop.full(r) for loop in loops for r in rates]


def loop_decay_rate(design, sample_time):
    """The certified decay rate [1/s] of the loop of :func:`loop_figures` at its vertices.

    The figure ``aff certify --sampled --with-actuators`` states (which also
    checks between the vertices); None if no rate > 0 certifies.
    """
    vertices = [system.a for system in _vertex_loops(design, sample_time)[1]]
    try:
        return decay_rate(vertices, sample_time=sample_time)[0]
    except CertificationError:
        return None


def _decays_at_least(design, sample_time, rate):
    """Whether the decay LMI of the loop of :func:`loop_figures` is feasible at ``rate`` [1/s]."""
    vertices = [system.a for system in _vertex_loops(design, sample_time)[1]]
    return decay_feasible(vertices, rate, sample_time) is not None


def check_tunable(design):
    """Refuse, with the reason, a design this tuning does not cover.

    Raises
    ------
    DesignError
        For a law without AFF, a filter without a sampled loop, or full gains.
    """
    if not design.law_family.feedforward or not design.rejection_filter.sampled_loop:
        raise DesignError(f"{design.name}: gain tuning covers Prop. 1-2 designs with the direct "
                          "or CLF filter")
    parameters(design)


def parameter_names(design):
    """Names of the tuned parameters, in the order of :func:`parameters`."""
    family = design.law_family
    names = [f"{gain}_{axis}" for gain in family.tuned_gains for axis in ("x", "y", "psi")]
    return names + list(family.tuned_scalars) + ["mu"]


def parameters(design):
    """The tuned parameters of a design, positive floats.

    Raises
    ------
    DesignError
        For non-diagonal gains, which this tuning does not cover.
    """
    family = design.law_family
    gains = [getattr(design, name.lower()) for name in family.tuned_gains]
    for gain in gains:
        if np.any(np.abs(gain - np.diag(np.diag(gain))) > 0.0):
            raise DesignError(f"{design.name}: gain tuning works on diagonal gains; the design's "
                              "are full matrices")
    values = [float(v) for gain in gains for v in np.diag(gain)]
    return values + [getattr(design, name) for name in family.tuned_scalars] + [design.mu]


def design_with(design, values, name=None):
    """The design with the tuned parameters ``values`` (as :func:`parameters`), re-validated."""
    family = design.law_family
    document = copy.deepcopy(design.document)
    values = [float(v) for v in values]
    for index, gain in enumerate(family.tuned_gains):
        document["law"][gain] = values[3 * index:3 * index + 3]
    for index, scalar in enumerate(family.tuned_scalars):
        document["law"][scalar] = values[3 * len(family.tuned_gains) + index]
    document["rejection"]["mu"] = values[-1]
    if name is not None:
        document["name"] = name
    return design_from_dict(document, document.get("name", design.name))


def _limits(design, start_figures):
    limits = dict(design.limits)
    limits.setdefault("bandwidth", start_figures["bandwidth"])
    limits.setdefault("noise_thrust", start_figures["noise_thrust"])
    return limits


def _violations(figures, limits):
    """Constraint values c >= 0 when met (relative), one per limited quantity."""
    values = [1.0 - figures["bandwidth"] / limits["bandwidth"], 1.0 - figures["mu_h"]]
    values += list(1.0 - figures["noise_thrust"] / limits["noise_thrust"])
    if "thrust" in limits:
        values += list(1.0 - figures["feedback_thrust"] / limits["thrust"])
    return np.asarray(values, dtype=float)


def tune(design, scenario, max_evaluations=MAX_EVALUATIONS, progress=None):
    """Minimise the certified l2 gain over the design's parameters within its limits.

    Parameters
    ----------
    design : aff.design.design_file.Design
    scenario : aff.verify.simulation.vessel.Scenario
        Sample time and measurement noise.
    max_evaluations : int
        Budget of COBYLA.
    progress : callable, optional
        Called with a line of text every ten evaluations.

    Returns
    -------
    dict
        ``start`` and ``tuned`` (``parameters`` by name, the figures of
        :func:`loop_figures` and ``decay_rate`` of :func:`loop_decay_rate`),
        ``limits``, ``evaluations``, ``message``, and ``design`` (the tuned Design).

    Raises
    ------
    DesignError
        For a design the tuning does not cover (nPID, model filter, full gains).
    CertificationError
        If the start is not certified (tuning improves a certified design), or
        no evaluated point is certified within the limits.
    """
    check_tunable(design)
    h, variances = scenario.sample_time, noise_variances(scenario)
    error_range = design.limits.get("error_range")
    start_values = np.asarray(parameters(design))
    start = loop_figures(design, h, variances, error_range)
    if not (math.isfinite(start["l2_gain"]) and np.all(np.isfinite(start["noise_thrust"]))):
        raise CertificationError("the starting design is not certified in the sampled loop "
                                 "with thrust lag (aff certify --sampled --with-actuators says "
                                 "why); tuning starts from a certified design")
    limits = _limits(design, start)
    evaluated = {}

    x0 = np.log(start_values)
    bounds = [(v - math.log(SEARCH_FACTOR), v + math.log(SEARCH_FACTOR)) for v in x0]

    def evaluate(log_values):
        key = tuple(np.round(log_values, 12))
        if key not in evaluated:
            try:
                candidate = design_with(design, np.exp(log_values))
                figures = loop_figures(candidate, h, variances, error_range)
            except ValueError:          # a candidate the design file refuses
                figures = None
            evaluated[key] = figures
            if progress and len(evaluated) % 10 == 0:
                best = _best(evaluated, limits, bounds)
                progress(f"  {len(evaluated)} evaluations, best certified l2 gain "
                         f"{best[1]['l2_gain']:.4g}" if best else
                         f"  {len(evaluated)} evaluations, none feasible yet")
        return evaluated[key]

    def objective(log_values):
        figures = evaluate(log_values)
        if figures is None or not math.isfinite(figures["l2_gain"]):
            return 10.0
        return math.log(figures["l2_gain"] / start["l2_gain"])

    def constraints(log_values):
        figures = evaluate(log_values)
        if figures is None:
            return -np.ones(len(_violations(start, limits)))
        return _violations(figures, limits)

    evaluated[tuple(np.round(x0, 12))] = start      # the start as it is, not re-rounded
    result = minimize(objective, x0, method="COBYLA", bounds=bounds,
                      constraints=[{"type": "ineq", "fun": constraints}],
                      tol=STEP_TOLERANCE, options={"maxiter": max_evaluations, "rhobeg": 0.5})
    ranked = _ranked(evaluated, limits, bounds)
    if "decay_rate" in limits:
        ranked = (entry for entry in ranked if _decays_at_least(
            design_with(design, np.exp(entry[0])), h, limits["decay_rate"]))
    best = next(iter(ranked), None)
    if best is None:
        raise CertificationError("no parameters tried, the start included, are certified "
                                 "within the limits")
    log_values, tuned = best
    tuned_design = design_with(design, np.exp(log_values), f"{design.name}-tuned")
    names = parameter_names(design)
    return {"start": {"parameters": dict(zip(names, start_values.tolist())), **start,
                      "decay_rate": loop_decay_rate(design, h)},
            "tuned": {"parameters": dict(zip(names, np.exp(log_values).tolist())), **tuned,
                      "decay_rate": loop_decay_rate(tuned_design, h)},
            "limits": limits, "evaluations": len(evaluated), "message": str(result.message),
            "design": tuned_design}


def _ranked(evaluated, limits, bounds):
    """(log parameters, figures) of every certified point meeting the loop's limits, lowest
    gain first.

    Points outside the search box (COBYLA may step a little beyond it) are left out.
    """
    low, high = (np.array(side) for side in zip(*bounds))
    feasible = [(key, figures) for key, figures in evaluated.items()
                if figures is not None and math.isfinite(figures["l2_gain"])
                and np.all(_violations(figures, limits) >= 0.0)
                and np.all(np.asarray(key) >= low) and np.all(np.asarray(key) <= high)]
    return [(np.asarray(key), figures)
            for key, figures in sorted(feasible, key=lambda item: item[1]["l2_gain"])]


def _best(evaluated, limits, bounds):
    """The first of :func:`_ranked`, or None."""
    return next(iter(_ranked(evaluated, limits, bounds)), None)


def compare_in_simulation(start, tuned, scenario, seeds, progress=None, limits=None):
    """Simulate both designs on the same scenarios (seeds 0..seeds-1); medians of their metrics.

    Parameters
    ----------
    start, tuned : aff.design.design_file.Design
    scenario : aff.verify.simulation.vessel.Scenario
    seeds : int
    progress : callable, optional
    limits : dict, optional
        The tuning's limits; a ``max_heading_error`` [deg] there bounds the
        tuned design's median peak heading error.

    Returns
    -------
    dict
        ``seeds``; ``start`` and ``tuned``: the median of each scalar metric
        of ``run_metrics``; ``confirms``: the tuned design has the lower
        median RMS position error. The l2 gain bounds the energy of the error
        per unit energy of d', so the RMS error is what it promises to lower;
        the peak error is reported alongside, but it answers to the
        ultimate-bound (ISS) gain instead. ``within_limits``: the median peak
        heading error is within ``max_heading_error`` (True without one).
    """
    runs = {"start": [], "tuned": []}
    for seed in range(seeds):
        for label, design in (("start", start), ("tuned", tuned)):
            if progress:
                progress(f"  simulating {label} ({design.name}), seed {seed}")
            runs[label].append(run_metrics(simulate_design(design, replace(scenario, seed=seed))))
    medians = {label: {key: float(np.median([m[key] for m in metrics]))
                       for key, value in metrics[0].items() if isinstance(value, float)}
               for label, metrics in runs.items()}
    confirms = medians["tuned"]["rms_position_error"] < medians["start"]["rms_position_error"]
    heading_limit = (limits or {}).get("max_heading_error", math.inf)
    return {"seeds": list(range(seeds)), **medians, "confirms": confirms,
            "within_limits": medians["tuned"]["max_heading_error"] <= heading_limit}
