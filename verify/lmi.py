"""Linear matrix inequalities for polytopic linear systems x' = A_i x + B w, solved with cvxpy.

Three figures, each with a common quadratic Lyapunov function over all vertices:

- decay rate: the largest lambda with P > 0 and A_i^T P + P A_i + 2 lambda P <= 0,
  found by bisection (each step an SDP feasibility problem);
- ultimate-bound (ISS) gain by an invariant ellipsoid: for a fixed alpha > 0,
  Q = P^-1 > 0 with [[A_i Q + Q A_i^T + alpha Q, B], [B^T, -alpha I]] <= 0 gives
  V' <= -alpha (V - |w|^2), so |C x| ends up below sqrt(lambda_max(C Q C^T)) sup|w|;
  the bound is minimised over Q and then over alpha by a golden-section search;
- L2 gain by the bounded-real lemma: the least gamma with
  [[A_i^T P + P A_i + C^T C, P B], [B^T P, -gamma^2 I]] <= 0.

Only a solver status of ``optimal`` counts. Clarabel is tried first; SCS
after it when Clarabel fails or is inaccurate (not when it proves the LMIs
infeasible). If no solver reports optimal the figure is refused with the
reason (:class:`NotCertified`), never returned. Every figure handed back is a little
worse than the solver's optimum (by ``SLACK``), so that its LMIs hold with a
margin that the independent check (``verify.certificate``) can see.

Numerics: the states are scaled by a diagonal similarity x = T x_bar and the
input so that the scaled problem is well conditioned (see :class:`Scaling`);
P is mapped back, so every matrix returned is in the user's coordinates.
"""

import contextlib
import math
import warnings

import cvxpy as cp
import numpy as np
from scipy.linalg import matrix_balance, solve_continuous_lyapunov

SOLVERS = ("CLARABEL", "SCS")
"""Solvers in the order they are tried (see :func:`solvers_tried`)."""

SOLVER_OPTIONS = {"SCS": {"max_iters": 20000}}
"""Per-solver options: SCS, a first-order method, is capped so that a problem it
cannot settle (near the edge of feasibility) costs about a second, not minutes."""

_order = list(SOLVERS)


@contextlib.contextmanager
def solvers_tried(names):
    """Within the block, try only ``names`` (in that order): for benchmarks and tests."""
    saved = list(_order)
    _order[:] = list(names)
    try:
        yield
    finally:
        _order[:] = saved

SLACK = 1e-3
"""Relative amount by which a reported figure backs off the solver's optimum."""

STRICT = 1e-6
"""Strictness of the gain LMIs in scaled coordinates: block <= -STRICT I, Q or P >= STRICT I."""


class NotCertified(RuntimeError):
    """No certificate: the LMIs are infeasible, or no solver reported an optimal solution."""


def _solve(problem):
    """Solve with the first solver that reports optimal; return its name and status."""
    statuses = []
    for solver in _order:
        try:
            with warnings.catch_warnings():   # the status is judged below, not by warnings
                warnings.simplefilter("ignore")
                problem.solve(solver=solver, **SOLVER_OPTIONS.get(solver, {}))
        except cp.SolverError as error:
            statuses.append(f"{solver}: {error}")
            continue
        if problem.status == cp.OPTIMAL:
            return solver, problem.status
        statuses.append(f"{solver}: {problem.status}")
        if problem.status in (cp.INFEASIBLE, cp.UNBOUNDED):
            break          # a definite answer: the fallback is for failures and inaccuracy
    raise NotCertified("no solver reported an optimal solution (" + "; ".join(statuses) + ")")


class Scaling:
    """x = T x_bar and w = s w_bar, chosen so the scaled problem is well conditioned.

    With an input matrix B, each state is scaled by its RMS response to unit
    white noise on every input, T_i = sqrt(W_ii) with A W + W A^T + B B^T = 0
    (the controllability Gramian, averaged over the vertices), so that all
    scaled states are of one size; s makes |T^-1 B s| = 1 and the output
    scale o makes |o C T| = 1, so a gain of the scaled problem is of order
    one. Without B, T balances |A| (LAPACK's gebal).
    """

    def __init__(self, vertices, b=None, c=None):
        self.output = 1.0
        if b is None or not np.any(b):
            _, t = matrix_balance(sum(np.abs(a) for a in vertices), permute=False,
                                  separate=True)
            self.t = np.asarray(t[0] if isinstance(t, tuple) else t, dtype=float)
            self.input = 1.0
            return
        variance = sum(np.diag(solve_continuous_lyapunov(a, -b @ b.T)) for a in vertices)
        rms = np.sqrt(np.maximum(variance / len(vertices), 0.0))
        self.t = np.maximum(rms, 1e-9 * rms.max())
        self.input = 1.0 / np.linalg.norm(b / self.t[:, None], 2)
        if c is not None:
            self.output = 1.0 / np.linalg.norm(c * self.t[None, :], 2)

    def system(self, a):
        return (a * self.t[None, :]) / self.t[:, None]          # T^-1 A T

    def input_matrix(self, b):
        return b * self.input / self.t[:, None]                  # T^-1 B s

    def output_matrix(self, c):
        return c * self.t[None, :] * self.output                 # o C T

    def lyapunov_back(self, p_bar):
        inverse = 1.0 / self.t
        return p_bar * inverse[:, None] * inverse[None, :]       # T^-T P_bar T^-1


def _symmetric(n):
    return cp.Variable((n, n), symmetric=True)


def decay_feasible(vertices, rate):
    """P (user coordinates) with P >= I (scaled) and A_i^T P + P A_i + 2 rate P <= 0, or None."""
    scaling = Scaling(vertices)
    n = vertices[0].shape[0]
    p = _symmetric(n)
    constraints = [p >> np.eye(n)]
    for a in vertices:
        a_bar = scaling.system(a)
        constraints.append(a_bar.T @ p + p @ a_bar + 2.0 * rate * p << 0)
    # a pure feasibility problem: the solver returns a central point, which stays
    # well conditioned closer to the largest rate than a minimal-trace P would
    problem = cp.Problem(cp.Minimize(0), constraints)
    try:
        solver, status = _solve(problem)
    except NotCertified:
        return None
    return scaling.lyapunov_back(0.5 * (p.value + p.value.T)), solver, status


def decay_rate(vertices, tolerance=1e-4):
    """The certified decay rate of x' = A_i x over the vertices, by bisection.

    Returns
    -------
    rate : float
        lambda [1/s], reported ``SLACK`` below the largest feasible value found.
    p : ndarray
        The Lyapunov matrix certifying it, in user coordinates.
    solver, status : str

    Raises
    ------
    NotCertified
        If not even lambda = 0 is feasible (some vertex is not Hurwitz, or no
        common P exists).
    """
    upper = min(-np.max(np.linalg.eigvals(a).real) for a in vertices)
    if upper <= 0.0:
        raise NotCertified(f"a vertex is not Hurwitz (spectral abscissa {-upper:.3g} >= 0)")
    low, high = 0.0, upper
    best = decay_feasible(vertices, low)
    if best is None:
        raise NotCertified("no common quadratic Lyapunov function at lambda = 0")
    while high - low > tolerance * upper:
        middle = 0.5 * (low + high)
        found = decay_feasible(vertices, middle)
        if found is None:
            high = middle
        else:
            low, best = middle, found
    p, solver, status = best
    return low * (1.0 - SLACK), p, solver, status


def _ellipsoid_bound(vertices, b, c, alpha, scaling):
    n, m = vertices[0].shape[0], b.shape[1]
    q, t = _symmetric(n), cp.Variable()
    b_bar, c_bar = scaling.input_matrix(b), scaling.output_matrix(c)
    constraints = [q >> STRICT * np.eye(n), c_bar @ q @ c_bar.T << t * np.eye(c.shape[0])]
    for a in vertices:
        a_bar = scaling.system(a)
        constraints.append(cp.bmat([[a_bar @ q + q @ a_bar.T + alpha * q, b_bar],
                                    [b_bar.T, -alpha * np.eye(m)]]) << -STRICT * np.eye(n + m))
    problem = cp.Problem(cp.Minimize(t), constraints)
    solver, status = _solve(problem)
    if not t.value > 0.0:
        raise NotCertified(f"alpha = {alpha:.3g}: the solver returned a bound t = {t.value}")
    return float(t.value), 0.5 * (q.value + q.value.T), solver, status


def ultimate_bound_gain(vertices, b, c, decay, evaluations=24):
    """The invariant-ellipsoid gain from sup|w| to the ultimate |C x|.

    alpha is searched in (0, 2 decay) by golden sections on log(alpha).

    Returns
    -------
    dict
        ``gain`` (ultimate |Cx| per unit sup|w|, in user units), ``alpha``,
        ``P`` (user coordinates), ``rho`` (the LMI reads
        [[A^T P + P A + alpha P, P B], [B^T P, -alpha rho I]] <= 0 in user
        units, and the gain is sqrt(rho lambda_max(C P^-1 C^T))), ``solver``, ``status``.

    Raises
    ------
    NotCertified
        If no alpha gives an optimal solve.
    """
    scaling = Scaling(vertices, b, c)
    results = {}

    def bound(log_alpha):
        alpha = math.exp(log_alpha)
        try:
            results[log_alpha] = _ellipsoid_bound(vertices, b, c, alpha, scaling) + (alpha,)
            return results[log_alpha][0]
        except NotCertified:
            return math.inf

    low, high = math.log(2.0 * decay * 1e-4), math.log(2.0 * decay * (1.0 - 1e-6))
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = high - ratio * (high - low), low + ratio * (high - low)
    f1, f2 = bound(x1), bound(x2)
    for _ in range(evaluations):
        if f1 <= f2:
            high, x2, f2 = x2, x1, f1
            x1 = high - ratio * (high - low)
            f1 = bound(x1)
        else:
            low, x1, f1 = x1, x2, f2
            x2 = low + ratio * (high - low)
            f2 = bound(x2)
    finite = {k: v for k, v in results.items() if math.isfinite(v[0])}
    if not finite:
        raise NotCertified("no invariant ellipsoid found for any alpha in (0, 2 lambda)")
    t_bar, q_bar, solver, status, alpha = min(finite.values(), key=lambda item: item[0])
    p = scaling.lyapunov_back(np.linalg.inv(q_bar))
    rho = 1.0 / scaling.input ** 2
    # back off: a smaller alpha and a larger rho make both diagonal blocks strictly negative
    gain = math.sqrt(t_bar) / (scaling.input * scaling.output) * (1.0 + SLACK) ** 2
    return {"gain": gain, "alpha": alpha * (1.0 - SLACK), "P": p,
            "rho": rho * (1.0 + SLACK) ** 2, "solver": solver, "status": status}


def l2_gain(vertices, b, c):
    """The bounded-real-lemma L2 gain from w to C x over the vertices.

    Returns
    -------
    dict
        ``gain`` (user units, ``SLACK`` above the optimum), ``P`` (user
        coordinates), ``solver``, ``status``.

    Raises
    ------
    NotCertified
    """
    scaling = Scaling(vertices, b, c)
    n, m = vertices[0].shape[0], b.shape[1]
    p, gamma_squared = _symmetric(n), cp.Variable()
    b_bar, c_bar = scaling.input_matrix(b), scaling.output_matrix(c)
    constraints = [p >> STRICT * np.eye(n)]
    for a in vertices:
        a_bar = scaling.system(a)
        constraints.append(cp.bmat([[a_bar.T @ p + p @ a_bar + c_bar.T @ c_bar, p @ b_bar],
                                    [b_bar.T @ p, -gamma_squared * np.eye(m)]])
                           << -STRICT * np.eye(n + m))
    problem = cp.Problem(cp.Minimize(gamma_squared), constraints)
    solver, status = _solve(problem)
    scale = scaling.input * scaling.output
    gain = math.sqrt(max(float(gamma_squared.value), 0.0)) / scale * (1.0 + SLACK)
    # (1 + SLACK) P with (1 + SLACK) gamma adds -SLACK C^T C and -SLACK gamma^2 I to the LMI
    p_user = ((1.0 + SLACK) / scaling.output ** 2
              * scaling.lyapunov_back(0.5 * (p.value + p.value.T)))
    return {"gain": gain, "P": p_user, "solver": solver, "status": status}
