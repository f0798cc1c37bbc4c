"""R(psi), S(r), the 3-D skew matrix and R(Theta): eqs. (19)-(21)."""

import casadi as ca
import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from aff.models.kinematics import rotation_yaw, rotation_zyx, skew, yaw_skew

angles = st.floats(-10.0, 10.0, allow_nan=False)
vectors = st.lists(st.floats(-100.0, 100.0, allow_nan=False), min_size=3, max_size=3)


@given(angles)
def test_yaw_rotation_is_orthogonal_eq19(psi):
    matrix = np.asarray(rotation_yaw(psi))
    assert_allclose(matrix.T @ matrix, np.eye(3), atol=1e-12)
    assert_allclose(matrix @ matrix.T, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(matrix), 1.0)
    assert_allclose(matrix[2], [0.0, 0.0, 1.0])


def test_rotation_derivative_is_R_S_eq20():
    """dR/dt = R(psi) S(r) with psi' = r, by CasADi's derivative of R."""
    psi, r = ca.SX.sym("psi"), ca.SX.sym("r")
    matrix = rotation_yaw(psi)
    derivative = ca.reshape(ca.jacobian(ca.vec(matrix), psi) * r, 3, 3)
    residual = ca.Function("residual", [psi, r], [derivative - matrix @ yaw_skew(r)])
    rng = np.random.default_rng(1)
    for psi_value, r_value in rng.uniform(-4.0, 4.0, (20, 2)):
        assert np.max(np.abs(np.asarray(residual(psi_value, r_value)))) < 1e-12
    # and the check can fail: the transpose (S^T = -S) does not satisfy it
    wrong = ca.Function("wrong", [psi, r], [derivative - matrix @ yaw_skew(r).T])
    assert np.max(np.abs(np.asarray(wrong(0.3, 0.7)))) > 0.1


@given(st.floats(-5.0, 5.0, allow_nan=False))
def test_yaw_skew_is_skew_eq21(r):
    matrix = np.asarray(yaw_skew(r))
    assert_allclose(matrix, -matrix.T)
    assert_allclose(matrix @ [1.0, 2.0, 3.0], np.cross([0.0, 0.0, r], [1.0, 2.0, 3.0]))


@given(vectors, vectors)
def test_skew_is_the_cross_product(l, x):
    assert_allclose(np.asarray(skew(l)) @ x, np.cross(l, x), atol=1e-9)


@given(angles, angles, angles)
def test_zyx_rotation_is_orthogonal_and_reduces_to_yaw(phi, theta, psi):
    matrix = np.asarray(rotation_zyx([phi, theta, psi]))
    assert_allclose(matrix.T @ matrix, np.eye(3), atol=1e-12)
    assert_allclose(np.asarray(rotation_zyx([0.0, 0.0, psi])), np.asarray(rotation_yaw(psi)),
                    atol=1e-15)


def test_functions_accept_sx_mx_and_numbers():
    for kind in (ca.SX, ca.MX):
        assert isinstance(rotation_yaw(kind.sym("psi")), kind)
        assert isinstance(skew(kind.sym("l", 3)), kind)
    assert isinstance(yaw_skew(0.5), ca.DM)


@given(angles, angles, angles)
def test_zyx_rotation_is_the_product_of_elementary_rotations(phi, theta, psi):
    """R(Theta) = R_z(psi) R_y(theta) R_x(phi), each a right-handed rotation."""
    c, s = np.cos, np.sin
    r_x = np.array([[1, 0, 0], [0, c(phi), -s(phi)], [0, s(phi), c(phi)]])
    r_y = np.array([[c(theta), 0, s(theta)], [0, 1, 0], [-s(theta), 0, c(theta)]])
    r_z = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    assert_allclose(np.asarray(rotation_zyx([phi, theta, psi])), r_z @ r_y @ r_x, atol=1e-12)
