"""The conic programs handed to Clarabel and SCS: svec, coefficients, closed-form solutions."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aff.verify.certificates.conic_program import ConicProgram, svec, symmetric_basis
from aff.verify.certificates.lmi import SOLVER_OPTIONS


def random_symmetric(rng, n):
    matrix = rng.normal(size=(n, n))
    return matrix + matrix.T


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 7), st.sampled_from(["upper", "lower"]))
def test_svec_keeps_the_inner_product_of_symmetric_matrices(seed, n, triangle):
    rng = np.random.default_rng(seed)
    x, y = random_symmetric(rng, n), random_symmetric(rng, n)
    assert svec(x, triangle) @ svec(y, triangle) == pytest.approx(np.trace(x @ y))


def test_svec_orders_the_triangles_as_the_solvers_read_them():
    """Clarabel: the upper triangle by columns (00, 01, 11, 02, ...); SCS: the lower (00, 10)."""
    matrix = np.array([[1.0, 2.0, 4.0], [2.0, 3.0, 5.0], [4.0, 5.0, 6.0]])
    root = np.sqrt(2.0)
    assert svec(matrix, "upper") == pytest.approx([1, 2 * root, 3, 4 * root, 5 * root, 6])
    assert svec(matrix, "lower") == pytest.approx([1, 2 * root, 4 * root, 3, 5 * root, 6])


def test_the_basis_spans_the_symmetric_matrices_in_the_order_of_x():
    basis = symmetric_basis(3)
    weights = np.arange(1.0, 7.0)
    p = np.einsum("k,kij->ij", weights, basis)
    assert p == pytest.approx(np.array([[1, 2, 4], [2, 3, 5], [4, 5, 6]]))


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 5))
def test_the_coefficients_rebuild_the_inequality_at_any_point(seed, n):
    """M(x) = M_0 + sum_k x_k M_k equals the callable at a random P and s (it is affine)."""
    rng = np.random.default_rng(seed)
    f, g = rng.normal(size=(n, n)), rng.normal(size=(n, 2))

    def inequality(p, s):
        top = f.T @ p + p @ f + s[..., 0, :, :] * np.eye(n)
        corner = -s[..., 1, :, :] * np.eye(2) + np.zeros(np.shape(p)[:-2] + (2, 2))
        return np.block([[top, p @ g], [np.swapaxes(p @ g, -1, -2), corner]])

    program = ConicProgram(n, 2, [inequality])
    constant, coefficients = program.blocks[0]
    p, s = random_symmetric(rng, n), rng.normal(size=2)
    columns, rows = np.tril_indices(n)             # the upper triangle, column by column
    x = np.concatenate([p[rows, columns], s])
    rebuilt = constant + np.einsum("k,kij->ij", x, coefficients)
    assert rebuilt == pytest.approx(inequality(p[None], s[None, :, None, None])[0])


@pytest.mark.parametrize("solver", ["CLARABEL", "SCS"])
def test_the_least_upper_bound_of_a_matrix_is_its_largest_eigenvalue(solver):
    """min t with M - t I <= 0 and P = 0 (through P >= 0 and -P >= 0): t = lambda_max(M)."""
    rng = np.random.default_rng(4)
    matrix = random_symmetric(rng, 4)
    program = ConicProgram(2, 1, [lambda p, s: -p, lambda p, s: p,
                                  lambda p, s: matrix - s[..., 0, :, :] * np.eye(4)
                                  + np.zeros(np.shape(p)[:-2] + (4, 4))], objective=0)
    status, p, s = program.solve(solver, SOLVER_OPTIONS[solver])
    assert status == "optimal"
    assert s[0] == pytest.approx(np.linalg.eigvalsh(matrix)[-1], rel=1e-4)
    assert np.abs(p).max() < 1e-4


@pytest.mark.parametrize("solver", ["CLARABEL", "SCS"])
def test_the_least_lyapunov_matrix_above_a_bound_is_found_by_both_triangles(solver):
    """min t with A^T P + P A + I <= 0 and P <= t I: P is the Lyapunov solution for a normal A,
    t its largest eigenvalue, 1 / (2 min |Re lambda|) for A = diag(-1, -2, -4)."""
    a = np.diag([-1.0, -2.0, -4.0])
    basis_change = np.linalg.qr(np.random.default_rng(2).normal(size=(3, 3)))[0]
    a = basis_change @ a @ basis_change.T             # normal, not diagonal: every entry counts
    program = ConicProgram(3, 1, [lambda p, s: a.T @ p + p @ a + np.eye(3),
                                  lambda p, s: p - s[..., 0, :, :] * np.eye(3)], objective=0)
    status, p, s = program.solve(solver, SOLVER_OPTIONS[solver])
    assert status == "optimal"
    assert s[0] == pytest.approx(0.5, rel=1e-4)
    assert np.linalg.eigvalsh(a.T @ p + p @ a + np.eye(3))[-1] <= 1e-5


@pytest.mark.parametrize("solver", ["CLARABEL", "SCS"])
def test_an_unstable_matrix_has_no_lyapunov_matrix(solver):
    a = np.array([[0.1, 1.0], [0.0, -1.0]])
    program = ConicProgram(2, 0, [lambda p, s: np.eye(2) - p, lambda p, s: a.T @ p + p @ a])
    status, p, s = program.solve(solver, SOLVER_OPTIONS[solver])
    assert status.startswith("infeasible") and p is None
