"""Optimal accelerometer placement: where N triaxial sensors estimate z best, eqs. (27)-(29).

With independent white noise of standard deviation s on every sensor axis,
the least-squares estimate z = G^+ a_mc of eq. (29) has the covariance
s^2 F^-1, F = G^T G the information matrix of G = G(l_c), eq. (28). The
criteria, all minimised over the sensor positions l_c:

- ``a-optimal``: s^2 trace(W F^-1), the weighted sum of the variances of the
  estimated z; by default W weights a_co,x, a_co,y and alpha_z, the
  accelerations (u', v', r') that DP feeds forward;
- ``d-optimal``: log det(s^2 F^-1), the log volume of the confidence
  ellipsoid of z;
- ``condition``: cond G(l_c), for lever arms in metres (a unit-dependent
  figure, see ``aff.design.sensing.geometry``).

Every sensor stays in its region (one box for all, or one per sensor) and at
least ``min_spacing`` from every other. Fault-tolerant placement (N > 4)
minimises the worst criterion over the loss of any one sensor, as the
epigraph problem min t subject to c(G without sensor j) <= t for every j.

The problem is solved with CasADi's ``nlpsol`` (IPOPT) from several random
feasible starts; the best start that IPOPT reports as solved wins. The
condition number is not smooth where singular values cross, so IPOPT works
on the bound k_p = (tr F^p tr F^-p)^(1/(2p)), which lies between cond G and
12^(1/p) cond G, with p raised from 4 to 16 in a continuation; the figure
reported is the exact condition number.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from aff.models.errors import ConfigError, PlacementError
from aff.models.sensors.accelerometers import QUANTITIES, config_matrix, config_rank

CRITERIA = ("a-optimal", "d-optimal", "condition")

DP_WEIGHTS = tuple(1.0 if name in ("a_co_x", "a_co_y", "alpha_z") else 0.01
                   for name in QUANTITIES)
"""Default A-optimal weights: 1 on a_co,x, a_co,y and alpha_z, the accelerations DP feeds
forward; 0.01 on the rest, which keeps every component estimable (those three alone are
best served by a flat layout, which loses alpha_x, alpha_y and part of omega_bar)."""

CONDITION_POWERS = (4, 16)
"""Powers p of the smooth condition-number bound, in the order IPOPT uses them."""

IPOPT_OPTIONS = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                 "ipopt.max_iter": 1000, "ipopt.tol": 1e-10}


@dataclass(frozen=True)
class PlacementProblem:
    """What a placement asks for (see ``aff.design.sensing.placement_file`` for the TOML form).

    ``lower`` and ``upper`` are (N, 3) region corners per sensor [m], body
    frame relative to CO.
    """

    sensors: int
    lower: np.ndarray
    upper: np.ndarray
    min_spacing: float              # [m]
    noise_std: float                # [m/s^2] per axis
    criterion: str                  # one of CRITERIA
    weights: tuple = DP_WEIGHTS     # a-optimal weights on z, in the order of QUANTITIES
    fault_tolerant: bool = False
    starts: int = 12
    seed: int = 0


def information_matrix(levers):
    """F = G(l_c)^T G(l_c) for (N, 3) lever arms (numbers or a CasADi matrix) [m]."""
    g = config_matrix(levers)
    return g.T @ g


def condition_bound(information, power):
    """(tr F^p tr F^-p)^(1/(2p)) of a CasADi F: at least cond G, at most 12^(1/p) cond G."""
    scaled = information / (ca.trace(information) / 12.0)      # eigenvalues of order one
    inverse = ca.solve(scaled, ca.SX.eye(12))
    for _ in range(int(round(np.log2(power)))):
        scaled, inverse = scaled @ scaled, inverse @ inverse
    return (ca.log(ca.trace(scaled)) + ca.log(ca.trace(inverse))) / (2.0 * power)


def symbolic_criterion(problem, information, power=None):
    """The criterion of ``problem`` as a CasADi expression of F (the log bound for condition)."""
    variance = problem.noise_std ** 2
    if problem.criterion == "a-optimal":
        selected = [i for i, w in enumerate(problem.weights) if w > 0.0]
        columns = ca.solve(information, ca.DM.eye(12)[:, selected])
        return variance * sum(problem.weights[i] * columns[i, k] for k, i in enumerate(selected))
    if problem.criterion == "d-optimal":
        factor = ca.chol(information)
        return 12.0 * np.log(variance) - 2.0 * ca.sum1(ca.log(ca.diag(factor)))
    return condition_bound(information, power)


def criterion_value(problem, levers):
    """The exact criterion of a placement (numpy); inf if G(l_c) is rank deficient."""
    levers = np.asarray(levers, dtype=float).reshape(-1, 3)
    g = config_matrix(levers)
    if config_rank(g) < 12:
        return np.inf
    if problem.criterion == "condition":
        return float(np.linalg.cond(g))
    information = g.T @ g
    if problem.criterion == "a-optimal":
        covariance = problem.noise_std ** 2 * np.linalg.inv(information)
        return float(np.dot(problem.weights, np.diag(covariance)))
    sign, log_det = np.linalg.slogdet(information)
    return float(12.0 * np.log(problem.noise_std ** 2) - log_det)


def objective_value(problem, levers):
    """What the placement minimises: the criterion, or its worst over one sensor lost."""
    levers = np.asarray(levers, dtype=float).reshape(-1, 3)
    if not problem.fault_tolerant:
        return criterion_value(problem, levers)
    return max(criterion_value(problem, np.delete(levers, j, axis=0))
               for j in range(len(levers)))


def is_feasible(problem, levers, tolerance=1e-7):
    """Every sensor in its box and every pair at least min_spacing apart (with ``tolerance`` m)."""
    levers = np.asarray(levers, dtype=float).reshape(-1, 3)
    inside = np.all(levers >= problem.lower - tolerance) and np.all(levers <= problem.upper
                                                                    + tolerance)
    return bool(inside and _smallest_spacing(levers) >= problem.min_spacing - tolerance)


def _smallest_spacing(levers):
    distances = [np.linalg.norm(levers[i] - levers[j]) for i in range(len(levers))
                 for j in range(i + 1, len(levers))]
    return min(distances) if distances else np.inf


def random_placements(problem, count, rng, attempts=1000):
    """``count`` random feasible placements: uniform in the boxes, spacing by rejection.

    Raises
    ------
    ConfigError
        If ``attempts`` draws in a row fail the spacing (the regions are too
        small for it).
    """
    placements = []
    failures = 0
    while len(placements) < count:
        levers = rng.uniform(problem.lower, problem.upper)
        if _smallest_spacing(levers) >= problem.min_spacing:
            placements.append(levers)
            failures = 0
        else:
            failures += 1
            if failures >= attempts:
                raise ConfigError(f"min_spacing: no placement keeps {problem.min_spacing:g} m "
                                  f"in {attempts} random draws; the regions are too small")
    return placements


def _solver(problem, power):
    """IPOPT on the placement NLP; returns (solver, bounds on g)."""
    n = problem.sensors
    x = ca.SX.sym("l", 3 * n)
    levers = ca.reshape(x, 3, n).T
    rows = [config_matrix(levers[i, :]).T for i in range(n)]   # W(l_i)^T, 12 x 3 each
    information = sum((row @ row.T for row in rows), ca.SX.zeros(12, 12))
    spacing = [ca.sumsqr(levers[i, :] - levers[j, :]) for i in range(n) for j in range(i + 1, n)]
    if problem.fault_tolerant:
        t = ca.SX.sym("t")
        losses = [symbolic_criterion(problem, information - rows[j] @ rows[j].T, power) - t
                  for j in range(n)]
        variables, objective, constraints = ca.vertcat(x, t), t, spacing + losses
        upper = [np.inf] * len(spacing) + [0.0] * n
        lower = [problem.min_spacing ** 2] * len(spacing) + [-np.inf] * n
    else:
        variables, objective, constraints = x, symbolic_criterion(problem, information, power), \
            spacing
        lower, upper = [problem.min_spacing ** 2] * len(spacing), [np.inf] * len(spacing)
    nlp = {"x": variables, "f": objective, "g": ca.vertcat(*constraints)}
    return ca.nlpsol("placement", "ipopt", nlp, IPOPT_OPTIONS), lower, upper


def _bounds(problem):
    lower, upper = problem.lower.ravel(), problem.upper.ravel()
    if problem.fault_tolerant:
        return np.append(lower, -np.inf), np.append(upper, np.inf)
    return lower, upper


def optimise_placement(problem, progress=None):
    """Solve the placement problem from ``problem.starts`` random feasible starts.

    Returns
    -------
    dict
        ``positions`` (N, 3) [m], ``objective`` (the exact criterion, or its
        worst over one sensor lost), ``starts``, ``solved`` (starts IPOPT
        solved), ``statuses`` (IPOPT's return status per start).

    Raises
    ------
    PlacementError
        If IPOPT solves from no start to a feasible, full-rank placement.
    """
    rng = np.random.default_rng(problem.seed)
    starts = random_placements(problem, problem.starts, rng)
    powers = CONDITION_POWERS if problem.criterion == "condition" else (None,)
    solvers = [(power,) + _solver(problem, power) for power in powers]
    lbx, ubx = _bounds(problem)
    best, statuses = None, []
    for index, start in enumerate(starts):
        levers = start
        for power, solver, lbg, ubg in solvers:
            guess = levers.ravel()
            if problem.fault_tolerant:
                guess = np.append(guess, _epigraph_start(problem, levers, power))
            solution = solver(x0=guess, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
            levers = np.asarray(solution["x"]).ravel()[:3 * problem.sensors].reshape(-1, 3)
        status = solver.stats()["return_status"]
        statuses.append(status)
        if solver.stats()["success"] and is_feasible(problem, levers):
            value = objective_value(problem, levers)
            if np.isfinite(value) and (best is None or value < best[1]):
                best = (levers, value)
        if progress:
            progress(f"  start {index + 1}/{len(starts)}: {status}"
                     + (f", best {best[1]:.6g}" if best else ""))
    if best is None:
        raise PlacementError("IPOPT reached no feasible full-rank placement from any of "
                             f"{len(starts)} starts (statuses: {sorted(set(statuses))})")
    solved = sum(status == "Solve_Succeeded" for status in statuses)
    return {"positions": best[0], "objective": best[1], "starts": len(starts), "solved": solved,
            "statuses": statuses}


def _epigraph_start(problem, levers, power):
    """A t above every one-sensor-lost criterion of the placement (for the epigraph NLP).

    For the condition number t bounds the log of k_p, which exceeds
    log cond by at most log(12) / p.
    """
    value = objective_value(problem, levers)
    if not np.isfinite(value):
        return 1e6
    if problem.criterion == "condition":
        return float(np.log(value) + np.log(12.0) / power + 0.1)
    return float(value + 0.1 * abs(value) + 1e-12)
