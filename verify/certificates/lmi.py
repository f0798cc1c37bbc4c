"""Linear matrix inequalities for polytopic linear systems, solved with cvxpy.

Three figures, each with a common quadratic Lyapunov function V = x^T P x
over all vertices, for x' = A_i x + B w (continuous time) or, given a sample
time h, for x_{k+1} = A_i x_k + B w_k (discrete time):

- decay rate: the largest lambda with P > 0 and A_i^T P + P A_i + 2 lambda P <= 0
  (discrete: V_{k+1} <= e^{-2 lambda h} V_k), each try an SDP feasibility
  problem: first at the vertices' spectral bound, which no common P can beat,
  then, if that fails, by bisection below it;
- ultimate-bound (ISS) gain by an invariant ellipsoid: for a fixed alpha > 0,
  P > 0 with [[A_i^T P + P A_i + alpha P, P B], [B^T P, -alpha rho I]] <= 0
  gives V' <= -alpha (V - rho |w|^2) (discrete: V_{k+1} <= (1 - alpha h) V_k
  + alpha h rho |w_k|^2), so |C x| ends up below sqrt(rho lambda_max(C P^-1 C^T))
  sup|w|; the bound is minimised over Q = P^-1 (:class:`EllipsoidProblem`)
  and over alpha by a line search (SciPy's bounded Brent), for a sampled
  loop along the equivalent P form (:class:`EllipsoidSearch`);
- L2 gain by the bounded-real lemma: the least gamma with
  [[A_i^T P + P A_i + C^T C, P B], [B^T P, -gamma^2 I]] <= 0 (discrete: the
  l2 gain of the sample sequences).

Discrete time in delta form: with A = I + h F and B = h G, each discrete
inequality divided by h is the continuous one in (F, G) plus h [F G]^T P [F G]
(P scaled by h for the gains). Written so, a loop sampled fast, A close to I,
is as well conditioned as its continuous limit, which it becomes as h -> 0.
The extra term is linear in P, so the decay and L2 problems are LMIs of
the size of the continuous ones (the ellipsoid's, in Q = P^-1, take it as a
Schur complement); and since it is convex in (F, G) for P > 0, an
inequality that holds at the vertices holds on their whole convex hull, as
an affine one would. ``lmi_matrix`` of ``aff.verify.certificates.inequalities``
builds the very same matrices in numpy, for the independent re-check. The
decay and ellipsoid problems are built once with the rate or alpha as a
cvxpy ``Parameter`` and re-solved along their searches; the L2 problem once
per shape, with its vertex matrices as Parameters (:class:`L2Problem`), so
that a tuning re-solves it for each candidate loop without canonicalising.

Only a solver status of ``optimal`` counts. Clarabel is tried first; SCS
after it when Clarabel fails or is inaccurate (not when it proves the LMIs
infeasible). The decay-rate bisection keeps to the solver that certified
lambda = 0: near the largest rate a step that solver cannot settle counts
as a no (SCS, capped, would spend seconds on each such step). If no solver
reports optimal the figure is refused with the reason
(:class:`CertificationError`), never returned. Every figure handed back is a little
worse than the solver's optimum (by ``SLACK``), so that its LMIs hold with a
margin that the independent check (``aff.verify.certificates.recheck``) can see.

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
from scipy.optimize import minimize_scalar

from aff.models.errors import CertificationError
from aff.verify.certificates.inequalities import (decay_weight, delta_form, lyapunov_decay,
                                                  spectral_decay)

SOLVERS = ("CLARABEL", "SCS")
"""Solvers in the order they are tried (see :func:`solvers_tried`)."""

SOLVER_OPTIONS = {"SCS": {"max_iters": 20000}, "CLARABEL": {"input_sparse_dropzeros": True}}
"""Per-solver options: SCS, a first-order method, is capped so that a problem it
cannot settle (near the edge of feasibility) costs about a second, not minutes; Clarabel
drops the explicit zeros a parametrised problem's data carries (:class:`L2Problem`), which
would otherwise change its factorisation, and near the edge of feasibility its status."""

_order = list(SOLVERS)


@contextlib.contextmanager
def solvers_tried(names):
    """Within the block, try only ``names`` (in that order): for benchmarks, tests, and
    searches where a failed solve may simply count as a no."""
    saved = list(_order)
    _order[:] = list(names)
    try:
        yield
    finally:
        _order[:] = saved


_solve_counters = []


@contextlib.contextmanager
def counted_solves():
    """Within the block, count the solver calls: yields a list whose length is the count.

    Each entry is (solver, status) of one call, failures included: what a
    certificate costs, for the benchmark.
    """
    calls = []
    _solve_counters.append(calls)
    try:
        yield calls
    finally:
        _solve_counters.remove(calls)


SLACK = 1e-3
"""Relative amount by which a reported figure backs off the solver's optimum."""

STRICT = 1e-6
"""Strictness of the gain LMIs in scaled coordinates: block <= -STRICT I, Q or P >= STRICT I."""


def _solve(problem, options=None):
    """Solve with the first solver that reports optimal; return its name and status.

    ``options`` maps a solver to options of this problem, over ``SOLVER_OPTIONS``.
    """
    statuses = []
    for solver in _order:
        settings = {**SOLVER_OPTIONS.get(solver, {}), **(options or {}).get(solver, {})}
        try:
            with warnings.catch_warnings():   # the status is judged below, not by warnings
                warnings.simplefilter("ignore")
                problem.solve(solver=solver, **settings)
        except cp.SolverError as error:
            statuses.append(f"{solver}: {error}")
            for calls in _solve_counters:
                calls.append((solver, "error"))
            continue
        for calls in _solve_counters:
            calls.append((solver, problem.status))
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


def _sampling_term(stacked, p, sample_time):
    """h [F G]^T P [F G] of the delta form (zero in continuous time): linear in P."""
    if sample_time is None:
        return 0.0
    return sample_time * (stacked.T @ p @ stacked)


class DecayProblem:
    """The decay LMIs of a set of vertices, built once and solved for any rate.

    The rate enters through a cvxpy ``Parameter`` (the weight of P,
    :func:`decay_weight`), so a bisection re-solves without rebuilding.
    """

    def __init__(self, vertices, sample_time=None):
        self.sample_time = sample_time
        vertices, _ = delta_form(vertices, None, sample_time)
        self.scaling = Scaling(vertices)
        n = vertices[0].shape[0]
        self.p = _symmetric(n)
        self.weight = cp.Parameter(nonneg=True)
        constraints = [self.p >> np.eye(n)]
        for a in vertices:
            f_bar = self.scaling.system(a)
            constraints.append(f_bar.T @ self.p + self.p @ f_bar + self.weight * self.p
                               + _sampling_term(f_bar, self.p, sample_time) << 0)
        # a pure feasibility problem: the solver returns a central point, which stays
        # well conditioned closer to the largest rate than a minimal-trace P would
        self.problem = cp.Problem(cp.Minimize(0), constraints)

    def solve(self, rate):
        """(P in user coordinates, solver, status) certifying ``rate`` [1/s], or None."""
        self.weight.value = decay_weight(rate, self.sample_time)
        try:
            solver, status = _solve(self.problem)
        except CertificationError:
            return None
        p = self.p.value
        return self.scaling.lyapunov_back(0.5 * (p + p.T)), solver, status


def decay_feasible(vertices, rate, sample_time=None):
    """P (user coordinates) with P >= I (scaled) certifying the decay ``rate`` [1/s], or None.

    Continuous: A_i^T P + P A_i + 2 rate P <= 0. Discrete (``sample_time`` h):
    A_i^T P A_i - e^{-2 rate h} P <= 0, i.e. V_{k+1} <= e^{-2 rate h} V_k.
    """
    return DecayProblem(vertices, sample_time).solve(rate)


def decay_rate(vertices, tolerance=1e-3, sample_time=None):
    """The certified decay rate over the vertices: the spectral bound if it certifies, else
    by bisection.

    No common P can certify more than the vertices' own spectral bound (the
    least decay rate of a single vertex). Often one certifies nearly that
    much, as every vertex of the shipped loops decays at the rate of one
    shared mode; so that rate, less ``tolerance``, is tried first, by the
    first solver alone (Clarabel), and if it is certified the search is over after one
    solve (the bisection below took five to eight, every step of which was
    certified on its way up). Otherwise the bisection runs between 0 and
    it; each P found moves the lower end up to the rate that P itself
    certifies (``lyapunov_decay``, a generalised eigenvalue), often well
    above the rate it was solved for, as the solver returns a central point.

    Parameters
    ----------
    vertices : list of ndarray
    tolerance : float
        Relative width at which the search stops.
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
        common P exists), or no rate above 0 is.
    """
    upper = min(spectral_decay(a, sample_time) for a in vertices)
    if upper <= 0.0:
        kind = "Hurwitz" if sample_time is None else "Schur stable"
        raise CertificationError(f"a vertex is not {kind} (its decay rate {upper:.3g} 1/s <= 0)")
    problem = DecayProblem(vertices, sample_time)
    top = upper * (1.0 - tolerance)
    with solvers_tried(_order[:1]):      # a failure here only means: search below
        best = problem.solve(top)
    if best is not None:
        low = min(upper, max(top, lyapunov_decay(vertices, best[0], sample_time)))
        return _reported_rate(low, *best)
    low, high = 0.0, top
    best = problem.solve(low)
    if best is None:
        raise CertificationError("no common quadratic Lyapunov function at lambda = 0")
    low = min(upper, max(low, lyapunov_decay(vertices, best[0], sample_time)))
    with solvers_tried(best[1:2]):       # the solver that certified lambda = 0, alone
        while high - low > tolerance * upper:
            middle = 0.5 * (low + high)
            found = problem.solve(middle)
            if found is None:
                high = middle
            else:                        # a central P often certifies more than it was asked
                low = min(upper, max(middle, lyapunov_decay(vertices, found[0],
                                                            sample_time)))
                best = found
    if low <= 0.0:
        raise CertificationError("a common quadratic Lyapunov function exists at lambda = 0 "
                                 "only: no positive decay rate is certified (the loop is "
                                 "marginal between its vertices)")
    return _reported_rate(low, *best)


def _reported_rate(rate, p, solver, status):
    """(rate backed off by ``SLACK``, P, solver, status): what :func:`decay_rate` returns."""
    return rate * (1.0 - SLACK), p, solver, status


class EllipsoidProblem:
    """The invariant-ellipsoid LMIs in Q = P^-1, built once and solved for any alpha.

    For a fixed alpha, minimise t subject to Q >= STRICT I, C Q C^T <= t I and,
    at every vertex, [[F Q + Q F^T + alpha Q, G], [G^T, -alpha I]] < 0 (the
    P-form LMI of the module docstring with rho = 1, by the congruence
    diag(Q, I)); in discrete time its extra term h [F Q, G]^T Q^-1 [F Q, G]
    enters as the Schur complement [[X, Y^T], [Y, -Q/h]], Y = [F Q, G].
    In Q the bound is linear: the continuous loops' search over alpha and
    their certificate. (A sampled loop's Q form is twice the size of its P
    form, :class:`EllipsoidSearch`, which solves the same bound.) alpha is a
    cvxpy ``Parameter``.
    """

    def __init__(self, vertices, b, c, scaling, sample_time):
        n = vertices[0].shape[0]
        self.q, self.t = _symmetric(n), cp.Variable()
        self.alpha = cp.Parameter(nonneg=True)
        c_bar = scaling.output_matrix(c)
        constraints = [self.q >> STRICT * np.eye(n),
                       c_bar @ self.q @ c_bar.T << self.t * np.eye(c.shape[0])]
        for a, b_i in zip(vertices, b):
            f_bar, g_bar = scaling.system(a), scaling.input_matrix(b_i)
            block = cp.bmat([[f_bar @ self.q + self.q @ f_bar.T + self.alpha * self.q, g_bar],
                             [g_bar.T, -self.alpha * np.eye(g_bar.shape[1])]])
            if sample_time is not None:
                rows = cp.hstack([f_bar @ self.q, g_bar])
                block = cp.bmat([[block, rows.T], [rows, -self.q / sample_time]])
            constraints.append(block << -STRICT * np.eye(block.shape[0]))
        self.problem = cp.Problem(cp.Minimize(self.t), constraints)

    def solve(self, alpha):
        """(t, Q, solver, status) for this alpha, in scaled coordinates.

        Raises
        ------
        CertificationError
            If no solver reports optimal, or the bound is not positive.
        """
        self.alpha.value = alpha
        solver, status = _solve(self.problem)
        if not self.t.value > 0.0:
            raise CertificationError(f"alpha = {alpha:.3g}: the solver returned a bound "
                                     f"t = {self.t.value}")
        q = self.q.value
        return float(self.t.value), 0.5 * (q + q.T), solver, status


SEARCH_OPTIONS = {"CLARABEL": {"tol_feas": 1e-7}}
"""Solver options of :class:`EllipsoidSearch`: near the best alpha Clarabel stops with a dual
residual just above its default 1e-8 (status AlmostSolved) on some sampled loops. What the
certificate states is re-checked with a margin (``aff.verify.certificates.recheck``), not taken
from the solver's tolerances."""


class EllipsoidSearch:
    """The same bound in P, for a sampled loop: its search over alpha and its certificate.

    For a fixed alpha, minimise rho subject to P >= STRICT I, P >= C^T C
    (then lambda_max(C P^-1 C^T) <= 1) and, at every vertex, the ellipsoid
    LMI of ``aff.verify.certificates.inequalities.lmi_matrix`` <= -STRICT I.
    In discrete time its delta-form term is linear in P, so the LMIs keep the
    size of the continuous ones where the Q form doubles them (for the
    sampled ads-aff loop with thrust lag a solve takes a fifth of the time).
    Divided by rho, its P is a Q form's P = Q^-1 with rho = 1, so the best
    alpha's solution is the certificate, with no further solve; it re-checks
    with margins of the Q form's (scaled, for ads-aff sampled with the lag:
    P 0.045, the LMI blocks 1.1e-5).
    """

    def __init__(self, vertices, b, c, scaling, sample_time):
        n = vertices[0].shape[0]
        self.p, self.rho = _symmetric(n), cp.Variable()
        self.alpha = cp.Parameter(nonneg=True)
        self.c_bar = scaling.output_matrix(c)
        constraints = [self.p >> STRICT * np.eye(n), self.p >> self.c_bar.T @ self.c_bar]
        for a, b_i in zip(vertices, b):
            f_bar, g_bar = scaling.system(a), scaling.input_matrix(b_i)
            m = g_bar.shape[1]
            block = cp.bmat([[f_bar.T @ self.p + self.p @ f_bar + self.alpha * self.p,
                              self.p @ g_bar],
                             [g_bar.T @ self.p, -self.alpha * self.rho * np.eye(m)]])
            block = block + _sampling_term(np.hstack([f_bar, g_bar]), self.p, sample_time)
            constraints.append(block << -STRICT * np.eye(n + m))
        self.problem = cp.Problem(cp.Minimize(self.rho), constraints)

    def solve(self, alpha):
        """(t, Q, solver, status) for this alpha, in scaled coordinates, as the Q form's:
        t = rho lambda_max(C P^-1 C^T) and Q = rho P^-1.

        Raises
        ------
        CertificationError
            If no solver reports optimal, or rho is not positive.
        """
        self.alpha.value = alpha
        solver, status = _solve(self.problem, SEARCH_OPTIONS)
        rho = self.rho.value
        if not rho > 0.0:
            raise CertificationError(f"alpha = {alpha:.3g}: the solver returned rho = {rho}")
        q = rho * np.linalg.inv(0.5 * (self.p.value + self.p.value.T))
        q = 0.5 * (q + q.T)
        return float(np.linalg.eigvalsh(self.c_bar @ q @ self.c_bar.T)[-1]), q, solver, status


ALPHA_LOWEST = 1.0 / 30.0
"""The smallest alpha :func:`ultimate_bound_gain` tries, as a fraction of the decay LMI's weight w.

Every alpha in (0, w) gives a valid bound; the best one of a single mode is w / 2, and that of
the shipped loops 0.30-0.35 w (continuous and sampled, with and without the thrust lag). On
(w 1e-4, w) the search took 2 to 5 more solves per certificate for the same gains (to 1e-5).
The bound need not be unimodal in alpha: on random loops either range's search can settle in
a local minimum a few per cent above the other's (a valid bound either way)."""

ALPHA_TOLERANCE = 0.05
"""Width in log(alpha) at which the line search of :func:`ultimate_bound_gain` stops.

The bound is flat near its best alpha: for ads-aff, stopping at 0.05 instead
of 0.01 moves the certified gains in their sixth digit and saves two solves
per search."""


def ultimate_bound_gain(vertices, b, c, decay, sample_time=None):
    """The invariant-ellipsoid gain from sup|w| to the ultimate |C x|.

    alpha [1/s] is searched on log(alpha) in (w / 30, w) (``ALPHA_LOWEST``), w
    the weight of P in the decay LMI (:func:`decay_weight`; 2 decay in
    continuous time), by SciPy's bounded Brent method (``minimize_scalar``),
    about seven solves of :class:`EllipsoidSearch` for a sampled loop and of
    the Q form (:class:`EllipsoidProblem`) in continuous time, where the two
    forms are of one size; the best alpha's solution is the certificate.
    Near w the LMIs approach infeasibility; an alpha whose solve fails counts
    as worse the larger it is, which keeps the search on the feasible side.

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
    # sampled: in P, whose LMIs keep their size; continuous: the Q form is as small
    problem = (EllipsoidSearch if sample_time is not None else EllipsoidProblem)(
        vertices, b, c, scaling, sample_time)
    largest = decay_weight(decay, sample_time)
    low, high = math.log(largest * ALPHA_LOWEST), math.log(largest * (1.0 - 1e-6))
    solved = {}

    def bound(log_alpha):
        alpha = math.exp(log_alpha)
        try:
            solved[alpha] = problem.solve(alpha)
        except CertificationError:
            return 1e300 * (1.0 + log_alpha - low)
        return solved[alpha][0]

    minimize_scalar(bound, bounds=(low, high), method="bounded",
                    options={"xatol": ALPHA_TOLERANCE})
    if not solved:
        raise CertificationError("no invariant ellipsoid found for any admissible alpha")
    alpha = min(solved, key=lambda tried: solved[tried][0])
    t_bar, q_bar, solver, status = solved[alpha]
    p = scaling.lyapunov_back(np.linalg.inv(q_bar))
    rho = 1.0 / scaling.input ** 2
    # back off: a smaller alpha and a larger rho make both diagonal blocks strictly negative
    gain = math.sqrt(t_bar) / (scaling.input * scaling.output) * (1.0 + SLACK) ** 2
    return {"gain": gain, "alpha": alpha * (1.0 - SLACK), "P": p,
            "rho": rho * (1.0 + SLACK) ** 2, "solver": solver, "status": status}


def _duplication(n):
    """D with vec(P) = D x for symmetric P (n, n): x its upper triangle, column by column
    (vec stacks columns, as Fortran order does)."""
    rows, columns = np.triu_indices(n)
    duplication = np.zeros((n * n, rows.size))
    entries = np.arange(rows.size)
    duplication[rows + n * columns, entries] = 1.0
    duplication[columns + n * rows, entries] = 1.0
    return duplication


class L2Problem:
    """The bounded-real LMIs of ``count`` vertices of one shape, built once for any matrices.

    For P and gamma^2, every vertex's block [[F^T P + P F + C^T C, P G],
    [G^T P, -gamma^2 I]] + h [F G]^T P [F G] is linear in P: with S = [F G]
    and E = [I 0], vec of its P part is (S^T (x) E^T + E^T (x) S^T + h S^T (x)
    S^T) vec(P) (Kronecker products; the last term only in discrete time). That
    operator on P's upper-triangle entries is a cvxpy ``Parameter`` per vertex,
    as is C^T C, so the problem is canonicalised once and a tuning that solves
    the same shape for many candidate loops re-solves it with new values.

    Parameters
    ----------
    n, m : int
        States and inputs of the loop.
    count : int
        Vertices.
    """

    def __init__(self, n, m, count):
        size = n + m
        self.n, self.m = n, m
        self.duplication = _duplication(n)
        self.x, self.gamma_squared = cp.Variable(self.duplication.shape[1]), cp.Variable()
        self.operators = [cp.Parameter((size * size, self.x.size)) for _ in range(count)]
        self.output = cp.Parameter((size, size))              # C^T C in the top-left corner
        corner = np.zeros((size, size))
        corner[n:, n:] = np.eye(m)
        p = cp.reshape(self.duplication @ self.x, (n, n), order="F")
        constraints = [p >> STRICT * np.eye(n)]
        for operator in self.operators:
            block = (cp.reshape(operator @ self.x, (size, size), order="F") + self.output
                     - self.gamma_squared * corner)
            constraints.append(block << -STRICT * np.eye(size))
        self.problem = cp.Problem(cp.Minimize(self.gamma_squared), constraints)

    def solve(self, f_vertices, g_vertices, c_bar, sample_time):
        """(gamma^2, P, solver, status), in scaled coordinates, for the delta-form vertices
        (F_i, G_i) and the output matrix C (scaled).

        Raises
        ------
        CertificationError
            If no solver reports optimal.
        """
        embedding = np.eye(self.n, self.n + self.m)                         # E = [I 0]
        for operator, f, g in zip(self.operators, f_vertices, g_vertices, strict=True):
            stacked = np.hstack([f, g])                                      # S = [F G]
            kronecker = np.kron(stacked.T, embedding.T) + np.kron(embedding.T, stacked.T)
            if sample_time is not None:
                kronecker += sample_time * np.kron(stacked.T, stacked.T)
            operator.value = kronecker @ self.duplication
        output = np.zeros((self.n + self.m,) * 2)
        output[:self.n, :self.n] = c_bar.T @ c_bar
        self.output.value = output
        solver, status = _solve(self.problem)
        p = (self.duplication @ self.x.value).reshape(self.n, self.n, order="F")
        return float(self.gamma_squared.value), p, solver, status


L2_PROBLEMS = {}
"""The :class:`L2Problem` of each shape (n, m, vertices) met so far."""


def l2_gain(vertices, b, c, sample_time=None):
    """The bounded-real-lemma L2 (discrete: l2) gain from w to C x over the vertices.

    The arguments are those of :func:`ultimate_bound_gain`, without ``decay``.
    The LMIs are those of :class:`L2Problem`, one per shape (``L2_PROBLEMS``).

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
    shape = (vertices[0].shape[0], b[0].shape[1], len(vertices))
    if shape not in L2_PROBLEMS:
        L2_PROBLEMS[shape] = L2Problem(*shape)
    gamma_squared, p_bar, solver, status = L2_PROBLEMS[shape].solve(
        [scaling.system(a) for a in vertices], [scaling.input_matrix(b_i) for b_i in b],
        scaling.output_matrix(c), sample_time)
    scale = scaling.input * scaling.output
    gain = math.sqrt(max(gamma_squared, 0.0)) / scale * (1.0 + SLACK)
    # (1 + SLACK) P with (1 + SLACK) gamma adds -SLACK C^T C and -SLACK gamma^2 I to the LMI
    p_user = (1.0 + SLACK) / scaling.output ** 2 * scaling.lyapunov_back(0.5 * (p_bar + p_bar.T))
    return {"gain": gain, "P": p_user, "solver": solver, "status": status}
