"""CasADi functions called through fixed buffers give what a plain call gives."""

import casadi as ca
import numpy as np
import pytest

from aff.models.buffered_function import BufferedFunction


def test_buffered_call_equals_the_plain_call_for_vectors_matrices_and_scalars():
    x, a, s = ca.SX.sym("x", 3), ca.SX.sym("A", 3, 4), ca.SX.sym("s")
    function = ca.Function("f", [x, a, s], [a.T @ x * s, ca.sin(a) + s, ca.sumsqr(x)])
    buffered = BufferedFunction(function)
    rng = np.random.default_rng(0)
    for _ in range(3):                                    # the buffers are reused
        args = rng.normal(size=3), rng.normal(size=(3, 4)), float(rng.normal())
        plain = [np.asarray(out) for out in function(*args)]
        got = buffered(*args)
        assert got[0].shape == (4,) and got[1].shape == (3, 4)
        np.testing.assert_array_equal(got[0], plain[0].ravel())
        np.testing.assert_array_equal(got[1], plain[1])
        np.testing.assert_array_equal(got[2], plain[2].ravel())


def test_results_are_copies_and_sparse_functions_are_refused():
    x = ca.SX.sym("x", 2)
    buffered = BufferedFunction(ca.Function("g", [x], [2 * x]))
    first = buffered(np.array([1.0, 2.0]))[0]
    buffered(np.array([5.0, 6.0]))
    np.testing.assert_array_equal(first, [2.0, 4.0])
    sparse = ca.Function("h", [x], [ca.diag(x)])          # off-diagonal entries structurally zero
    with pytest.raises(ValueError, match="dense"):
        BufferedFunction(sparse)
