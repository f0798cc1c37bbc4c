"""Linear matrix inequalities for polytopic linear systems, solved with cvxpy.

Three figures, each with a common quadratic Lyapunov function V = x^T P x
over all vertices, for x' = A_i x + B w (continuous time) or, given a sample
time h, for x_{k+1} = A_i x_k + B w_k (discrete time):

- decay rate: the largest lambda with P > 0 and A_i^T P + P A_i + 2 lambda P <= 0
  (discrete: V_{k+1} <= e^{-2 lambda h} V_k), found by bisection, each step an
  SDP feasibility problem;
- ultimate-bound (ISS) gain by an invariant ellipsoid: for a fixed alpha > 0,
  Q = P^-1 > 0 with [[A_i Q + Q A_i^T + alpha Q, B], [B^T, -alpha I]] <= 0 gives
  V' <= -alpha (V - |w|^2) (discrete: V_{k+1} <= (1 - alpha h) V_k + alpha h |w_k|^2),
  so |C x| ends up below sqrt(lambda_max(C Q C^T)) sup|w|; the bound is
  minimised over Q and then over alpha by a golden-section search;
- L2 gain by the bounded-real lemma: the least gamma with
  [[A_i^T P + P A_i + C^T C, P B], [B^T P, -gamma^2 I]] <= 0 (discrete: the
  l2 gain of the sample sequences).

Discrete time in delta form: with A = I + h F and B = h G, each discrete
inequality divided by h is the continuous one in (F, G) plus h [F G]^T P [F G]
(P scaled by h for the gains). Written so, a loop sampled fast, A close to I,
is as well conditioned as its continuous limit, which it becomes as h -> 0.
The solver sees the Schur complement of the extra term, [[X, Y^T], [Y, -P/h]]
with Y = P [F G], which is affine in (F, G): the LMIs then hold on the whole
convex hull of the vertices. :func:`lmi_matrix` builds the inequalities
themselves, for the independent re-check.

Only a solver status of ``optimal`` counts. Clarabel is tried first; SCS
after it when Clarabel fails or is inaccurate (not when it proves the LMIs
infeasible). If no solver reports optimal the figure is refused with the
reason (:class:`CertificationError`), never returned. Every figure handed back is a little
worse than the solver's optimum (by ``SLACK``), so that its LMIs hold with a
margin that the independent check (``aff.verify.certificates.certificate``) can see.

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

from aff.models.errors import CertificationError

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
    raise CertificationError("no solver reported an optimal solution (" + "; ".join(statuses) + ")")


class Scaling:
    """x = T x_bar and w = s w_bar, chosen so the scaled problem is well conditioned.

    With input matrices B (a list, one per vertex), each state is scaled by its RMS response to unit
    white noise on every input, T_i = sqrt(W_ii) with A W + W A^T + B B^T = 0
    (the controllability Gramian, averaged over the vertices), so that all
    scaled states are of one size; s makes |T^-1 B s| = 1 and the output
    scale o makes |o C T| = 1, so a gain of the scaled problem is of order
    one. Without B, T balances |A| (LAPACK's gebal).
    """

    def __init__(self, vertices, b=None, c=None):
        self.output = 1.0
        if b is None or not np.any(b[0]):
            _, t = matrix_balance(sum(np.abs(a) for a in vertices), permute=False,
                                  separate=True)
            self.t = np.asarray(t[0] if isinstance(t, tuple) else t, dtype=float)
            self.input = 1.0
            return
        variance = sum(np.diag(solve_continuous_lyapunov(a, -b_i @ b_i.T))
                       for a, b_i in zip(vertices, b))
        rms = np.sqrt(np.maximum(variance / len(vertices), 0.0))
        self.t = np.maximum(rms, 1e-9 * rms.max())
        self.input = 1.0 / max(np.linalg.norm(b_i / self.t[:, None], 2) for b_i in b)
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


def _vertex_inputs(vertices, b):
    """B as one matrix per vertex: ``b`` is one matrix shared by all, or a list."""
    return list(b) if isinstance(b, (list, tuple)) else [b] * len(vertices)


def delta_form(vertices, b, sample_time):
    """(F_i, G_i) with A_i = I + h F_i and B_i = h G_i (unchanged for continuous time).

    ``b`` is one input matrix or one per vertex; a list comes back.
    """
    inputs = None if b is None else _vertex_inputs(vertices, b)
    if sample_time is None:
        return vertices, inputs
    identity = np.eye(vertices[0].shape[0])
    return ([(a - identity) / sample_time for a in vertices],
            None if b is None else [b_i / sample_time for b_i in inputs])


def decay_weight(rate, sample_time):
    """The weight of P in the decay LMI: 2 lambda, or (1 - e^{-2 lambda h}) / h [1/s]."""
    if sample_time is None:
        return 2.0 * rate
    return -math.expm1(-2.0 * rate * sample_time) / sample_time


def lmi_matrix(kind, f, p, sample_time=None, g=None, c=None, rate=None, alpha=None, rho=None,
               gain=None):
    """The matrix that a certificate's LMI requires to be negative definite (numpy).

    In delta form (see the module docstring), F and G for discrete time:
    ``decay``: F^T P + P F + w P + h F^T P F, w = :func:`decay_weight`;
    ``ellipsoid``: [[F^T P + P F + alpha P, P G], [G^T P, -alpha rho I]] + h Y;
    ``l2``: [[F^T P + P F + C^T C, P G], [G^T P, -gain^2 I]] + h Y,
    with Y = [F G]^T P [F G]; h = 0 in continuous time.
    """
    h = 0.0 if sample_time is None else sample_time
    if kind == "decay":
        return f.T @ p + p @ f + decay_weight(rate, sample_time) * p + h * f.T @ p @ f
    m = g.shape[1]
    if kind == "ellipsoid":
        corner, weight = alpha * p, -alpha * rho * np.eye(m)
    else:
        corner, weight = c.T @ c, -gain ** 2 * np.eye(m)
    stacked = np.hstack([f, g])
    return (np.block([[f.T @ p + p @ f + corner, p @ g], [g.T @ p, weight]])
            + h * stacked.T @ p @ stacked)


def _with_sampling(block, rows, p, sample_time):
    """[[block, rows^T], [rows, -P/h]], the Schur form of block + h rows^T P^-1 rows.

    ``block`` itself in continuous time (``sample_time`` None).
    """
    if sample_time is None:
        return block
    return cp.bmat([[block, rows.T], [rows, -p / sample_time]])


def _decay_block(f_bar, p, rate, sample_time):
    block = f_bar.T @ p + p @ f_bar + decay_weight(rate, sample_time) * p
    return _with_sampling(block, p @ f_bar, p, sample_time)


def decay_feasible(vertices, rate, sample_time=None):
    """P (user coordinates) with P >= I (scaled) certifying the decay ``rate`` [1/s], or None.

    Continuous: A_i^T P + P A_i + 2 rate P <= 0. Discrete (``sample_time`` h):
    A_i^T P A_i - e^{-2 rate h} P <= 0, i.e. V_{k+1} <= e^{-2 rate h} V_k.
    """
    vertices, _ = delta_form(vertices, None, sample_time)
    scaling = Scaling(vertices)
    n = vertices[0].shape[0]
    p = _symmetric(n)
    constraints = [p >> np.eye(n)]
    for a in vertices:
        constraints.append(_decay_block(scaling.system(a), p, rate, sample_time) << 0)
    # a pure feasibility problem: the solver returns a central point, which stays
    # well conditioned closer to the largest rate than a minimal-trace P would
    problem = cp.Problem(cp.Minimize(0), constraints)
    try:
        solver, status = _solve(problem)
    except CertificationError:
        return None
    return scaling.lyapunov_back(0.5 * (p.value + p.value.T)), solver, status


def spectral_decay(a, sample_time=None):
    """The decay rate of one vertex alone [1/s]: -max Re eig(A), or -ln(max |eig(A)|) / h."""
    eigenvalues = np.linalg.eigvals(a)
    if sample_time is None:
        return -float(np.max(eigenvalues.real))
    radius = float(np.max(np.abs(eigenvalues)))
    return -math.log(radius) / sample_time if radius > 0.0 else math.inf


def decay_rate(vertices, tolerance=1e-3, sample_time=None):
    """The certified decay rate over the vertices, by bisection.

    Parameters
    ----------
    vertices : list of ndarray
    tolerance : float
        Relative width at which the bisection stops.
    sample_time : float, optional
        h [s] for a discrete-time system; None for continuous time.

    Returns
    -------
    rate : float
        lambda [1/s], reported ``SLACK`` below the largest feasible value found.
    p : ndarray
        The Lyapunov matrix certifying it, in user coordinates.
    solver, status : str

    Raises
    ------
    CertificationError
        If not even lambda = 0 is feasible (some vertex is unstable, or no
        common P exists).
    """
    upper = min(spectral_decay(a, sample_time) for a in vertices)
    if upper <= 0.0:
        kind = "Hurwitz" if sample_time is None else "Schur stable"
        raise CertificationError(f"a vertex is not {kind} (its decay rate {upper:.3g} 1/s <= 0)")
    low, high = 0.0, upper
    best = decay_feasible(vertices, low, sample_time)
    if best is None:
        raise CertificationError("no common quadratic Lyapunov function at lambda = 0")
    while high - low > tolerance * upper:
        middle = 0.5 * (low + high)
        found = decay_feasible(vertices, middle, sample_time)
        if found is None:
            high = middle
        else:
            low, best = middle, found
    p, solver, status = best
    return low * (1.0 - SLACK), p, solver, status


def _ellipsoid_block(f_bar, g_bar, q, alpha, sample_time):
    """The invariant-ellipsoid LMI in Q = P^-1 (congruent to the P form by diag(Q, I))."""
    block = cp.bmat([[f_bar @ q + q @ f_bar.T + alpha * q, g_bar],
                     [g_bar.T, -alpha * np.eye(g_bar.shape[1])]])
    return _with_sampling(block, cp.hstack([f_bar @ q, g_bar]), q, sample_time)


def _ellipsoid_bound(vertices, b, c, alpha, scaling, sample_time):
    n = vertices[0].shape[0]
    q, t = _symmetric(n), cp.Variable()
    c_bar = scaling.output_matrix(c)
    constraints = [q >> STRICT * np.eye(n), c_bar @ q @ c_bar.T << t * np.eye(c.shape[0])]
    for a, b_i in zip(vertices, b):
        block = _ellipsoid_block(scaling.system(a), scaling.input_matrix(b_i), q, alpha,
                                 sample_time)
        constraints.append(block << -STRICT * np.eye(block.shape[0]))
    problem = cp.Problem(cp.Minimize(t), constraints)
    solver, status = _solve(problem)
    if not t.value > 0.0:
        raise CertificationError(f"alpha = {alpha:.3g}: the solver returned a bound t = {t.value}")
    return float(t.value), 0.5 * (q.value + q.value.T), solver, status


def ultimate_bound_gain(vertices, b, c, decay, evaluations=14, sample_time=None):
    """The invariant-ellipsoid gain from sup|w| to the ultimate |C x|.

    alpha [1/s] is searched by golden sections on log(alpha) in (0, w), w the
    weight of P in the decay LMI (:func:`decay_weight`; 2 decay in continuous time).

    Parameters
    ----------
    vertices : list of ndarray
        A_i.
    b : ndarray or list of ndarray
        B, shared by the vertices or one per vertex (a sampled loop's input
        matrix depends on the vertex too).
    c : ndarray
        Output matrix C.
    decay : float
        A certified decay rate [1/s] of the vertices.
    evaluations : int
        Golden-section steps.
    sample_time : float, optional
        h [s] for a discrete-time system.

    Returns
    -------
    dict
        ``gain`` (ultimate |Cx| per unit sup|w|, in user units), ``alpha``,
        ``P`` (user coordinates), ``rho`` (the LMI reads
        [[A^T P + P A + alpha P, P B], [B^T P, -alpha rho I]] <= 0 in user
        units, delta form in discrete time (:func:`lmi_matrix`), and the gain is
        sqrt(rho lambda_max(C P^-1 C^T)), rounded up by a further 1 + SLACK),
        ``solver``, ``status``.

    Raises
    ------
    CertificationError
        If no alpha gives an optimal solve.
    """
    vertices, b = delta_form(vertices, b, sample_time)
    scaling = Scaling(vertices, b, c)
    results = {}

    def bound(log_alpha):
        alpha = math.exp(log_alpha)
        try:
            results[log_alpha] = _ellipsoid_bound(vertices, b, c, alpha, scaling,
                                                  sample_time) + (alpha,)
            return results[log_alpha][0]
        except CertificationError:
            return math.inf

    largest = decay_weight(decay, sample_time)
    low, high = math.log(largest * 1e-4), math.log(largest * (1.0 - 1e-6))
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
        raise CertificationError("no invariant ellipsoid found for any admissible alpha")
    t_bar, q_bar, solver, status, alpha = min(finite.values(), key=lambda item: item[0])
    p = scaling.lyapunov_back(np.linalg.inv(q_bar))
    rho = 1.0 / scaling.input ** 2
    # back off: a smaller alpha and a larger rho make both diagonal blocks strictly negative
    gain = math.sqrt(t_bar) / (scaling.input * scaling.output) * (1.0 + SLACK) ** 2
    return {"gain": gain, "alpha": alpha * (1.0 - SLACK), "P": p,
            "rho": rho * (1.0 + SLACK) ** 2, "solver": solver, "status": status}


def _l2_block(f_bar, g_bar, c_bar, p, gamma_squared, sample_time):
    block = cp.bmat([[f_bar.T @ p + p @ f_bar + c_bar.T @ c_bar, p @ g_bar],
                     [g_bar.T @ p, -gamma_squared * np.eye(g_bar.shape[1])]])
    return _with_sampling(block, p @ cp.hstack([f_bar, g_bar]), p, sample_time)


def l2_gain(vertices, b, c, sample_time=None):
    """The bounded-real-lemma L2 (discrete: l2) gain from w to C x over the vertices.

    The arguments are those of :func:`ultimate_bound_gain`, without ``decay``.

    Returns
    -------
    dict
        ``gain`` (user units, ``SLACK`` above the optimum), ``P`` (user
        coordinates), ``solver``, ``status``.

    Raises
    ------
    CertificationError
    """
    vertices, b = delta_form(vertices, b, sample_time)
    scaling = Scaling(vertices, b, c)
    n = vertices[0].shape[0]
    p, gamma_squared = _symmetric(n), cp.Variable()
    c_bar = scaling.output_matrix(c)
    constraints = [p >> STRICT * np.eye(n)]
    for a, b_i in zip(vertices, b):
        block = _l2_block(scaling.system(a), scaling.input_matrix(b_i), c_bar, p, gamma_squared,
                          sample_time)
        constraints.append(block << -STRICT * np.eye(block.shape[0]))
    problem = cp.Problem(cp.Minimize(gamma_squared), constraints)
    solver, status = _solve(problem)
    scale = scaling.input * scaling.output
    gain = math.sqrt(max(float(gamma_squared.value), 0.0)) / scale * (1.0 + SLACK)
    # (1 + SLACK) P with (1 + SLACK) gamma adds -SLACK C^T C and -SLACK gamma^2 I to the LMI
    p_user = ((1.0 + SLACK) / scaling.output ** 2
              * scaling.lyapunov_back(0.5 * (p.value + p.value.T)))
    return {"gain": gain, "P": p_user, "solver": solver, "status": status}
