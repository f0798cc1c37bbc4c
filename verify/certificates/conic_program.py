"""Linear matrix inequalities in one symmetric matrix P, posed to Clarabel and SCS directly.

Every LMI of a certificate (``aff.verify.certificates.lmi``) is a matrix
function M(P, s), affine in a symmetric n x n matrix P and in a few scalars
s, that must be negative semidefinite; the program minimises one of the
scalars, or nothing (a feasibility problem). Its variables are

    x = (P_11, P_12, P_22, P_13, ..., P_nn; s),

the upper triangle of P column by column, then the scalars, so that
M(x) = M_0 + sum_k x_k M_k with M_0 = M(0, 0) and M_k the change of M for
the k-th basis matrix of the symmetric matrices (ones at (i, j) and (j, i))
or the k-th scalar. As M is affine, its coefficients come from evaluating M
at those basis points, all at once: the callables take a stack of P's and
of scalar vectors, so the numpy matrix of an inequality, written once, both
poses it and (``aff.verify.certificates.recheck``) re-checks it.

Both solvers take the standard form min c^T x subject to A x + s = b,
s in K, with one positive semidefinite cone per inequality for the slack
S = -M(x), vectorised by svec: the triangle of a symmetric matrix stacked
column by column, its off-diagonal entries scaled by sqrt(2) so that inner
products are kept (Clarabel's ``PSDTriangleConeT`` takes the upper
triangle, SCS's ``s`` cone the lower). So b = -svec(M_0) and the k-th column
of A is svec(M_k). Assembling A costs a few milliseconds; what a solve
costs is the solver's.
"""

import math

import clarabel
import numpy as np
import scs
from scipy import sparse

SOLVER_STATUSES = {
    "CLARABEL": {"Solved": "optimal", "AlmostSolved": "optimal_inaccurate",
                 "PrimalInfeasible": "infeasible", "AlmostPrimalInfeasible":
                 "infeasible_inaccurate", "DualInfeasible": "unbounded",
                 "AlmostDualInfeasible": "unbounded_inaccurate", "MaxIterations": "user_limit",
                 "MaxTime": "user_limit"},
    "SCS": {1: "optimal", 2: "optimal_inaccurate", -2: "infeasible",
            -7: "infeasible_inaccurate", -1: "unbounded", -6: "unbounded_inaccurate"},
}
"""Each solver's own statuses in the words a certificate uses (cvxpy's): only ``optimal``
(Clarabel's Solved, SCS's solved) counts; a status not listed is a ``solver_error``."""


def symmetric_basis(n):
    """The basis matrices E_k of the symmetric n x n matrices, in the order of x: (k, n, n)."""
    rows, columns = _triangle(n)
    basis = np.zeros((rows.size, n, n))
    basis[np.arange(rows.size), rows, columns] = 1.0
    basis[np.arange(rows.size), columns, rows] = 1.0
    return basis


def _triangle(n, triangle="upper"):
    """(rows, columns) of the upper or lower triangle of an n x n matrix, column by column."""
    if triangle == "upper":
        columns, rows = np.tril_indices(n)       # the lower triangle row by row, transposed
    else:
        columns, rows = np.triu_indices(n)
    return rows, columns


def svec(matrices, triangle="upper"):
    """The svec of each symmetric matrix of a stack (..., k, k): its upper (Clarabel) or lower
    (SCS) triangle column by column, off-diagonal entries times sqrt(2)."""
    rows, columns = _triangle(matrices.shape[-1], triangle)
    weights = np.where(rows == columns, 1.0, math.sqrt(2.0))
    return matrices[..., rows, columns] * weights


class ConicProgram:
    """min c^T x subject to M_j(x) <= 0 (negative semidefinite) for every inequality j.

    Parameters
    ----------
    n : int
        Order of P.
    scalars : int
        Number of scalar variables s.
    inequalities : list of callable
        M_j(p, s): p of shape (..., n, n), s of shape (..., scalars, 1, 1); returns (..., k_j, k_j),
        affine in (p, s), symmetric (its symmetric part is taken, so that the two solvers,
        which read different triangles, see one matrix).
    objective : int, optional
        Index of the scalar to minimise; None for a feasibility problem.
    """

    def __init__(self, n, scalars, inequalities, objective=None):
        self.n, self.scalars = n, scalars
        basis = symmetric_basis(n)
        count = basis.shape[0] + scalars
        points = np.concatenate([np.zeros((1, n, n)), basis, np.zeros((scalars, n, n))])
        values = np.zeros((count + 1, scalars, 1, 1))
        values[1 + basis.shape[0]:, :, 0, 0] = np.eye(scalars)
        self.blocks = []                        # per inequality: M_0 and the stack of M_k
        for inequality in inequalities:
            evaluated = inequality(points, values)
            evaluated = 0.5 * (evaluated + np.swapaxes(evaluated, -1, -2))   # one triangle each
            self.blocks.append((evaluated[0], evaluated[1:] - evaluated[0]))
        self.cost = np.zeros(count)
        if objective is not None:
            self.cost[basis.shape[0] + objective] = 1.0

    def standard_form(self, triangle):
        """(A (sparse CSC), b, cone orders) of A x + s = b, s in the PSD cones, for a triangle."""
        columns = [svec(coefficients, triangle) for _, coefficients in self.blocks]
        a = sparse.csc_matrix(np.concatenate(columns, axis=1).T)
        b = -np.concatenate([svec(constant, triangle) for constant, _ in self.blocks])
        return a, b, [constant.shape[0] for constant, _ in self.blocks]

    def solve(self, solver, options):
        """(status, P, s) of one solver's run: P (n, n) and s (scalars,) are None unless the
        status is ``optimal`` (``SOLVER_STATUSES``).

        Parameters
        ----------
        solver : {"CLARABEL", "SCS"}
        options : dict
            The solver's settings, by its own names.
        """
        status, x = (_clarabel if solver == "CLARABEL" else _scs)(self, options)
        if status != "optimal" or not np.all(np.isfinite(x)):
            return (status if status != "optimal" else "solver_error"), None, None
        count = self.n * (self.n + 1) // 2
        p = np.zeros((self.n, self.n))
        rows, columns = _triangle(self.n)
        p[rows, columns] = x[:count]
        p[columns, rows] = x[:count]
        return status, p, x[count:]


def _clarabel(program, options):
    a, b, orders = program.standard_form("upper")
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    for name, value in options.items():
        setattr(settings, name, value)
    quadratic = sparse.csc_matrix((a.shape[1], a.shape[1]))
    try:
        solver = clarabel.DefaultSolver(quadratic, program.cost, a, b,
                                        [clarabel.PSDTriangleConeT(k) for k in orders], settings)
        solution = solver.solve()
    except (ValueError, RuntimeError):
        return "solver_error", None
    status = SOLVER_STATUSES["CLARABEL"].get(str(solution.status), "solver_error")
    return status, np.asarray(solution.x)


def _scs(program, options):
    a, b, orders = program.standard_form("lower")
    try:
        solution = scs.SCS({"A": a, "b": b, "c": program.cost}, {"s": orders}, verbose=False,
                           **options).solve()
    except (ValueError, RuntimeError):
        return "solver_error", None
    status = SOLVER_STATUSES["SCS"].get(solution["info"]["status_val"], "solver_error")
    return status, np.asarray(solution["x"])
