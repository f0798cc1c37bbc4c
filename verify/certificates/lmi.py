"""Linear matrix inequalities for polytopic linear systems, solved by Clarabel (SCS as fallback).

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
  sup|w|; the bound is minimised over Q = P^-1, or in discrete time over P
  and rho (:class:`EllipsoidProblem`),
  and over alpha by a line search that starts where the worst vertex alone
  is least bounded (:func:`vertex_ellipsoid_bound`);
- L2 gain by the bounded-real lemma: the least gamma with
  [[A_i^T P + P A_i + C^T C, P B], [B^T P, -gamma^2 I]] <= 0 (discrete: the
  l2 gain of the sample sequences).

Discrete time in delta form: with A = I + h F and B = h G, each discrete
inequality divided by h is the continuous one in (F, G) plus h [F G]^T P [F G]
(P scaled by h for the gains). Written so, a loop sampled fast, A close to I,
is as well conditioned as its continuous limit, which it becomes as h -> 0.
The extra term is linear in P, so every problem is an LMI of the size of
the continuous one; and since it is convex in (F, G) for P > 0, an
inequality that holds at the vertices holds on their whole convex hull, as
an affine one would. Each LMI is posed by ``lmi_matrix`` of
``aff.verify.certificates.inequalities``, the numpy matrix the independent
re-check evaluates at the solver's P, and handed to the solver as a conic
program assembled from it (``aff.verify.certificates.conic_program``): a few
milliseconds, where a modelling layer (cvxpy, before) took 50-70 ms to
canonicalise each problem and 1.3 s to import.

Only a solver status of ``optimal`` counts. Clarabel is tried first; SCS
after it when Clarabel fails or is inaccurate (not when it proves the LMIs
infeasible). The decay-rate bisection keeps to the solver that certified
lambda = 0: near the largest rate a step that solver cannot settle counts
as a no (SCS, capped, would spend seconds on each such step); the
ellipsoid's alpha search likewise runs on Clarabel, and tries SCS once, at
its start, if Clarabel settles no alpha near it. If no solver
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

import numpy as np
from scipy.linalg import matrix_balance, solve_continuous_lyapunov, solve_discrete_lyapunov

from aff.models.errors import CertificationError
from aff.verify.certificates.conic_program import ConicProgram
from aff.verify.certificates.inequalities import (decay_weight, delta_form, lmi_matrix,
                                                  lyapunov_decay, spectral_decay)

SOLVERS = ("CLARABEL", "SCS")
"""Solvers in the order they are tried (see :func:`solvers_tried`)."""

SOLVER_OPTIONS = {"SCS": {"max_iters": 20000, "eps_abs": 1e-5, "eps_rel": 1e-5},
                  "CLARABEL": {"max_threads": 1}}
"""Per-solver options, by the solvers' own names. SCS, a first-order method, is capped so that
a problem it cannot settle (near the edge of feasibility) costs about a second, not minutes,
and asked for 1e-5 (its default is 1e-4). Clarabel runs on one thread: on these LMIs (a
hundred variables, cones of order 15) two threads took twice as long."""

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


def _solve(program, options=None):
    """(P, s, solver, status) from the first solver that reports optimal.

    ``program`` is a :class:`ConicProgram`; ``options`` maps a solver to options of this
    program, over ``SOLVER_OPTIONS``.
    """
    statuses = []
    for solver in _order:
        settings = {**SOLVER_OPTIONS.get(solver, {}), **(options or {}).get(solver, {})}
        status, p, scalars = program.solve(solver, settings)
        for calls in _solve_counters:
            calls.append((solver, status))
        if status == "optimal":
            return p, scalars, solver, status
        statuses.append(f"{solver}: {status}")
        if status in ("infeasible", "unbounded"):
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


def _vertex_inequality(kind, f, sample_time, variable=None, **fixed):
    """One vertex's matrix of :func:`lmi_matrix` as a function of (P, s) for a
    :class:`ConicProgram`: ``fixed`` holds its other arguments, ``variable`` names the one the
    scalar s_0 stands for, ``rho``, or ``gain``, whose square s_0 is (the program evaluates
    s_0 at 0 and 1 only, where the square root is exact)."""
    def matrix(p, scalars):
        free = {}
        if variable == "rho":
            free["rho"] = scalars[..., 0, :, :]
        elif variable == "gain":
            free["gain"] = np.sqrt(scalars[..., 0, :, :])
        return lmi_matrix(kind, f, p, sample_time, **fixed, **free)
    return matrix


def _at_least(floor):
    """The inequality floor - P <= 0, i.e. P >= floor (a constant matrix)."""
    return lambda p, scalars: floor - p


class DecayProblem:
    """The decay LMIs of a set of vertices, for any rate.

    P >= I and, at every vertex, the decay matrix of :func:`lmi_matrix` (delta form in
    discrete time) <= 0, in scaled coordinates: a feasibility problem, whose solver
    returns a central point, which stays well conditioned closer to the largest rate than
    a minimal-trace P would.
    """

    def __init__(self, vertices, sample_time=None):
        self.sample_time = sample_time
        vertices, _ = delta_form(vertices, None, sample_time)
        self.scaling = Scaling(vertices)
        self.vertices = [self.scaling.system(a) for a in vertices]

    def solve(self, rate):
        """(P in user coordinates, solver, status) certifying ``rate`` [1/s], or None."""
        n = self.vertices[0].shape[0]
        inequalities = [_at_least(np.eye(n))] + [
            _vertex_inequality("decay", f_bar, self.sample_time, rate=rate)
            for f_bar in self.vertices]
        try:
            p, _, solver, status = _solve(ConicProgram(n, 0, inequalities))
        except CertificationError:
            return None
        return self.scaling.lyapunov_back(p), solver, status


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


GAIN_OPTIONS = {"CLARABEL": {"tol_feas": 1e-5, "tol_gap_rel": 1e-6}}
"""Solver options of the gain problems (the ellipsoid of :class:`EllipsoidProblem` and the L2
gain of :func:`l2_gain`). Their optimum lies on the boundary of the feasible set, where
Clarabel's dual residual stalls above its default tolerance of 1e-8 while the primal one is
1e-9 or less, and it reports AlmostSolved: on some sampled loops, for the L2 gain over every
corner of an [uncertainty] box (5e-8), and for the sampled loops of a box (1e-7 to 1e-5, the
most without the thrust lag, whose loop carries the thrust of the sample before). Clarabel has
one tolerance, ``tol_feas``, for both residuals, so these problems accept 1e-5 for both and a
relative gap of 1e-6. A point so accepted may miss the strictness ``STRICT`` of its LMIs; that
does not make a certificate: every P and gain a certificate states is re-checked with a margin
at the stated gain (``aff.verify.certificates.recheck``), independently of the solver, so the
worst a loose solve can do is a refusal. A gain stated backs off the solver's by ``SLACK``
(1e-3). The gains used in a search without a certificate (``aff.verify.studies.tuning``) are
the solver's figures."""


def _strictly(inequality):
    """The inequality M + STRICT I <= 0, i.e. M <= -STRICT I."""
    def strict(p, scalars):
        matrix = inequality(p, scalars)
        return matrix + STRICT * np.eye(matrix.shape[-1])
    return strict


def _q_form_inequality(f, g, alpha):
    """[[F Q + Q F^T + alpha Q, G], [G^T, -alpha I]] as a function of (Q, s): the ellipsoid LMI
    of :func:`lmi_matrix` with rho = 1 in Q = P^-1, by the congruence diag(Q, I)."""
    def matrix(q, scalars):
        batch = np.shape(q)[:-2]
        m = g.shape[1]
        return np.block([[f @ q + q @ f.T + alpha * q, np.broadcast_to(g, batch + g.shape)],
                         [np.broadcast_to(g.T, batch + g.T.shape),
                          np.broadcast_to(-alpha * np.eye(m), batch + (m, m))]])
    return matrix


class EllipsoidProblem:
    """The invariant-ellipsoid bound of a set of vertices at a fixed alpha, in scaled coordinates.

    The bound is on |C x|^2 per unit sup|w|^2, and the ellipsoid's shape the P of the LMI of
    :func:`lmi_matrix` with rho = 1. In continuous time, in Q = P^-1, where the bound is
    linear: minimise t subject to Q >= STRICT I, C Q C^T <= t I and, at every vertex,
    [[F Q + Q F^T + alpha Q, G], [G^T, -alpha I]] <= -STRICT I. In discrete time, whose
    delta-form term is linear in P and would double the LMIs in Q (a Schur complement), in P:
    minimise rho subject to P >= STRICT I, P >= C^T C (then lambda_max(C P^-1 C^T) <= 1) and,
    at every vertex, the ellipsoid matrix of :func:`lmi_matrix` <= -STRICT I; divided by rho,
    P is the shape, and the bound rho lambda_max(C P^-1 C^T). (Near the edge of stability the
    Q form is the better conditioned: on a loop with thrust lag whose gains are 0.95 of the
    largest that keep it stable, Clarabel settled the P form only to AlmostSolved, the Q form
    to Solved.)

    Parameters
    ----------
    f_bar, g_bar : list of ndarray
        The vertices' F_i and G_i (delta form), scaled (:class:`Scaling`).
    c_bar : ndarray
        The output matrix, scaled.
    sample_time : float, optional
        h [s] for a discrete-time system.
    """

    def __init__(self, f_bar, g_bar, c_bar, sample_time):
        self.f_bar, self.g_bar, self.c_bar = f_bar, g_bar, c_bar
        self.sample_time = sample_time

    def solve(self, alpha):
        """(t, P, solver, status) for this alpha: the bound t and the shape P.

        Raises
        ------
        CertificationError
            If no solver reports optimal, or the bound is not positive.
        """
        n, outputs = self.f_bar[0].shape[0], self.c_bar.shape[0]
        if self.sample_time is None:
            inequalities = [_at_least(STRICT * np.eye(n)),
                            lambda q, scalars: (self.c_bar @ q @ self.c_bar.T
                                                - scalars[..., 0, :, :] * np.eye(outputs))]
            inequalities += [_strictly(_q_form_inequality(f, g, alpha))
                             for f, g in zip(self.f_bar, self.g_bar)]
            q, scalars, solver, status = _solve(ConicProgram(n, 1, inequalities, objective=0),
                                                GAIN_OPTIONS)
            bound = float(scalars[0])
            if not bound > 0.0:
                raise CertificationError(f"alpha = {alpha:.3g}: the solver returned a bound "
                                         f"t = {bound}")
            return bound, np.linalg.inv(q), solver, status
        inequalities = [_at_least(STRICT * np.eye(n)), _at_least(self.c_bar.T @ self.c_bar)]
        inequalities += [
            _strictly(_vertex_inequality("ellipsoid", f, self.sample_time, "rho", g=g,
                                         alpha=alpha))
            for f, g in zip(self.f_bar, self.g_bar)]
        p, scalars, solver, status = _solve(ConicProgram(n, 1, inequalities, objective=0),
                                            GAIN_OPTIONS)
        rho = float(scalars[0])
        if not rho > 0.0:
            raise CertificationError(f"alpha = {alpha:.3g}: the solver returned rho = {rho}")
        shape = p / rho
        bound = float(np.linalg.eigvalsh(self.c_bar @ np.linalg.solve(shape, self.c_bar.T))[-1])
        return bound, shape, solver, status


ALPHA_RANGE = (1e-4, 1.0 - 1e-6)
"""The alphas :func:`ultimate_bound_gain` considers, as fractions of the decay LMI's weight w:
every alpha in (0, w) gives a valid bound."""

ALPHA_START = 1.0 / 3.0
"""Where the search of :func:`ultimate_bound_gain` for the vertex bound's best alpha starts, as
a fraction of w: the best alpha of one first-order mode is w / 2, that of the shipped loops
0.30-0.35 w."""

ALPHA_STEP = 0.1
"""Spacing in log(alpha) of the first solves of :func:`ultimate_bound_gain` around its start.

The bound is flat near its best alpha: on the shipped loops a tenth off in log(alpha) costs
about 1 % of the gain, and the parabola through the three least values then lands within
about 1e-4 of the best gain (a test compares a fine search over the whole range)."""


PARABOLA_GAIN = 1e-4
"""The least relative decrease of the bound t for which :func:`ultimate_bound_gain` solves at
the vertex of its parabola: t is the squared gain, so 1e-4 is 5e-5 of the gain, a twentieth of
the back-off ``SLACK``. On the shipped loops the search's start lies so close to the best
alpha that the parabola promises less in most searches, and three solves suffice."""


def vertex_ellipsoid_bound(f_vertices, g_vertices, c, alpha, sample_time=None):
    """The least ellipsoid bound t of the worst vertex taken alone: a lower bound of the common
    one at this alpha, and the bound itself for one vertex.

    For one vertex, the LMI of :class:`EllipsoidProblem` with rho = 1 reads, in Q = P^-1,
    (F + alpha/2 I) Q + Q (F + alpha/2 I)^T + G G^T / alpha <= 0 in continuous time and
    Q >= A Q A^T / (1 - alpha h) + B B^T / (alpha h) in discrete time (A = I + h F, B = h G:
    [A B]^T P [A B] <= diag((1 - alpha h) P, alpha h I), by a Schur complement). Every Q that
    meets it is at least Q_0, the solution of the Lyapunov (Stein) equation with equality, which
    meets it too. So the least t of that vertex is lambda_max(C Q_0 C^T), and a Q common to all
    vertices is at least each one's Q_0.
    No solver: :func:`ultimate_bound_gain` starts its search at this bound's best alpha.

    Parameters
    ----------
    f_vertices, g_vertices : list of ndarray
        F_i and G_i in delta form (``delta_form``), scaled or not.
    c : ndarray
        Output matrix, in the same coordinates.
    alpha : float
        [1/s], 0 < alpha < w (:func:`decay_weight` of a rate the vertices share).
    sample_time : float, optional
        h [s] for a discrete-time system.

    Returns
    -------
    float
        max_i lambda_max(C Q_0,i C^T) [units of C x, squared, per unit sup|w| squared].
    """
    worst = 0.0
    for f, g in zip(f_vertices, g_vertices):
        if sample_time is None:
            shifted = f + 0.5 * alpha * np.eye(f.shape[0])
            q = solve_continuous_lyapunov(shifted, -(g @ g.T) / alpha)
        else:
            h = sample_time
            a = (np.eye(f.shape[0]) + h * f) / math.sqrt(1.0 - alpha * h)
            q = solve_discrete_lyapunov(a, h * (g @ g.T) / alpha)
        worst = max(worst, float(np.linalg.eigvalsh(c @ (0.5 * (q + q.T)) @ c.T)[-1]))
    return worst


def _local_minimum(value, start, step, low, high, gain=PARABOLA_GAIN):
    """x in [low, high] with the least value(x) found near ``start``, and the values found.

    value is evaluated at start and start +/- step; while the least value found lies at an end
    of the points evaluated, one more point beyond it, each twice as far as the last; then at
    the vertex of the parabola through the least value and its two neighbours, if the parabola
    promises it to be less by more than ``gain`` (relative). If value is infinite at all three
    first points, nothing more is evaluated.
    """
    values = {}

    def evaluate(x):
        x = min(max(x, low), high)
        if x not in values:
            values[x] = value(x)

    for x in (start - step, start, start + step):
        evaluate(x)
    reach = step
    while True:
        points = sorted(values)
        best = min(points, key=values.get)
        if not math.isfinite(values[best]):
            break                              # no value near start: nothing to go down
        if best == points[0] and best > low:
            reach *= 2.0
            evaluate(best - reach)
        elif best == points[-1] and best < high:
            reach *= 2.0
            evaluate(best + reach)
        else:
            break
    index = points.index(best)
    if 0 < index < len(points) - 1:
        (a, f_a), (b, f_b), (c, f_c) = ((x, values[x]) for x in points[index - 1:index + 2])
        curvature = ((f_c - f_b) / (c - b) - (f_b - f_a) / (b - a)) / (c - a)    # half f''
        if math.isfinite(f_a + f_c) and curvature > 0.0:
            slope = (f_b - f_a) / (b - a) + curvature * (b - a)    # f' at b
            vertex = b - slope / (2.0 * curvature)
            if a < vertex < c and slope ** 2 / (4.0 * curvature) > gain * abs(f_b):
                evaluate(vertex)
    return min(values, key=values.get), values


def ultimate_bound_gain(vertices, b, c, decay, sample_time=None):
    """The invariant-ellipsoid gain from sup|w| to the ultimate |C x|.

    alpha [1/s] is searched on log(alpha) in (w 1e-4, w) (``ALPHA_RANGE``), w
    the weight of P in the decay LMI (:func:`decay_weight`; 2 decay in
    continuous time), twice by the same local search (``_local_minimum``:
    a step either side, downhill until the least value has a neighbour on
    each side, then the vertex of their parabola). First, from w / 3
    (``ALPHA_START``), for the alpha at which the worst vertex alone has its
    least bound (:func:`vertex_ellipsoid_bound`: Lyapunov equations, no
    solver), which on the shipped loops lies within 0.015 in log(alpha) of
    the alpha where the common bound is least. Then from there with the LMIs
    (:class:`EllipsoidProblem`), the parabola's vertex solved only if it
    promises more than ``PARABOLA_GAIN``: three or four solves on the
    shipped loops. The search runs on the first solver (Clarabel) alone: an
    alpha whose solve fails (near w the LMIs approach infeasibility) counts
    as no bound, and if all three first solves fail, the fallback (SCS) is
    tried once, at the start, before the bound is refused. The best alpha's
    solution is the certificate.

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
    f_bar = [scaling.system(a) for a in vertices]
    g_bar = [scaling.input_matrix(b_i) for b_i in b]
    c_bar = scaling.output_matrix(c)
    problem = EllipsoidProblem(f_bar, g_bar, c_bar, sample_time)
    largest = decay_weight(decay, sample_time)
    low, high = (math.log(largest * fraction) for fraction in ALPHA_RANGE)
    start, _ = _local_minimum(
        lambda log_alpha: vertex_ellipsoid_bound(f_bar, g_bar, c_bar, math.exp(log_alpha),
                                                 sample_time),
        math.log(largest * ALPHA_START), ALPHA_STEP, low, high, gain=0.0)
    solved = {}

    failures = []

    def bound(log_alpha):
        alpha = math.exp(log_alpha)
        try:
            solved[alpha] = problem.solve(alpha)
        except CertificationError as failure:
            failures.append(str(failure))
            return math.inf
        return solved[alpha][0]

    with solvers_tried(_order[:1]):        # a failed alpha only means: no bound there
        _local_minimum(bound, start, ALPHA_STEP, low, high)
    if not solved and len(_order) > 1:     # the fallback, once, at the start
        with solvers_tried(_order[1:]):
            bound(start)
    if not solved:
        raise CertificationError("no invariant ellipsoid found at the alpha where the vertices "
                                 f"alone are least bounded, nor beside it ({failures[-1]})")
    alpha = min(solved, key=lambda tried: solved[tried][0])
    t_bar, p_bar, solver, status = solved[alpha]
    p = scaling.lyapunov_back(p_bar)
    rho = 1.0 / scaling.input ** 2
    # back off: a smaller alpha and a larger rho make both diagonal blocks strictly negative
    gain = math.sqrt(t_bar) / (scaling.input * scaling.output) * (1.0 + SLACK) ** 2
    return {"gain": gain, "alpha": alpha * (1.0 - SLACK), "P": p,
            "rho": rho * (1.0 + SLACK) ** 2, "solver": solver, "status": status}


def l2_gain(vertices, b, c, sample_time=None):
    """The bounded-real-lemma L2 (discrete: l2) gain from w to C x over the vertices.

    The arguments are those of :func:`ultimate_bound_gain`, without ``decay``.
    Minimise gamma^2 subject to P >= STRICT I and, at every vertex, the l2 matrix of
    :func:`lmi_matrix` <= -STRICT I (delta form in discrete time), in scaled coordinates.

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
    c_bar = scaling.output_matrix(c)
    n = vertices[0].shape[0]
    inequalities = [_at_least(STRICT * np.eye(n))] + [
        _strictly(_vertex_inequality("l2", scaling.system(a), sample_time, "gain",
                                     g=scaling.input_matrix(b_i), c=c_bar))
        for a, b_i in zip(vertices, b)]
    p_bar, scalars, solver, status = _solve(ConicProgram(n, 1, inequalities, objective=0),
                                            GAIN_OPTIONS)
    gamma_squared = float(scalars[0])
    scale = scaling.input * scaling.output
    gain = math.sqrt(max(gamma_squared, 0.0)) / scale * (1.0 + SLACK)
    # (1 + SLACK) P with (1 + SLACK) gamma adds -SLACK C^T C and -SLACK gamma^2 I to the LMI
    p_user = (1.0 + SLACK) / scaling.output ** 2 * scaling.lyapunov_back(p_bar)
    return {"gain": gain, "P": p_user, "solver": solver, "status": status}
