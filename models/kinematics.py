"""Rotation matrices and skew-symmetric matrices, for symbols and numbers.

The rotations and S(r) are :class:`casadi.Function` objects, so one definition
serves symbolic work (call it with ``SX`` or ``MX`` and get an expression
back) and numbers (call it with floats and get a ``DM``; ``numpy.asarray``
turns that into an array). :func:`skew`, which observers call every sample,
is a plain function that returns an expression for symbols and an ndarray
for numbers; so is :func:`yaw_matrix`, R(psi) for a number.
"""

import math

import casadi as ca
import numpy as np


def _yaw_rotation():
    psi = ca.SX.sym("psi")
    c, s = ca.cos(psi), ca.sin(psi)
    matrix = ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))
    return ca.Function("rotation_yaw", [psi], [matrix], ["psi"], ["R"])


def _yaw_skew():
    r = ca.SX.sym("r")
    matrix = ca.vertcat(ca.horzcat(0, -r, 0), ca.horzcat(r, 0, 0), ca.horzcat(0, 0, 0))
    return ca.Function("yaw_skew", [r], [matrix], ["r"], ["S"])


def skew(l):
    """S(l), the 3-D cross-product matrix: ``skew(l) @ x == cross(l, x)``.

    This is the S(l) that eq. (24a) needs: the full 3-D skew matrix, not the
    yaw-only S(r) of eq. (21), which the paper's notation suggests there.

    Parameters
    ----------
    l : (3,) array_like or casadi SX/MX
        A lever arm [m] or an angular rate [rad/s].

    Returns
    -------
    (3, 3) ndarray, or a CasADi expression for a symbolic ``l``
    """
    if isinstance(l, (ca.SX, ca.MX)):
        return ca.vertcat(ca.horzcat(0, -l[2], l[1]), ca.horzcat(l[2], 0, -l[0]),
                          ca.horzcat(-l[1], l[0], 0))
    x, y, z = np.asarray(l, dtype=float).ravel()
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def yaw_matrix(psi):
    """R(psi) of eq. (18a) for a heading psi [rad], as a (3, 3) ndarray.

    The same matrix as ``rotation_yaw``, without a CasADi call: what code run
    once per sample uses.
    """
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rotation_zyx():
    theta = ca.SX.sym("Theta", 3)
    cphi, sphi = ca.cos(theta[0]), ca.sin(theta[0])
    cth, sth = ca.cos(theta[1]), ca.sin(theta[1])
    cpsi, spsi = ca.cos(theta[2]), ca.sin(theta[2])
    matrix = ca.vertcat(
        ca.horzcat(cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth),
        ca.horzcat(spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi),
        ca.horzcat(-sth, cth * sphi, cth * cphi))
    return ca.Function("rotation_zyx", [theta], [matrix], ["Theta"], ["R"])


rotation_yaw = _yaw_rotation()
"""R(psi) of eq. (18a): body-to-NED rotation in 3 DOF, third row (0, 0, 1).

Input ``psi`` is the heading [rad]; the output is 3x3 and orthogonal, eq. (19).
"""

yaw_skew = _yaw_skew()
"""S(r) of eq. (21): the skew matrix with dR/dt = R(psi) S(r), eq. (20).

Input ``r`` is the yaw rate [rad/s].
"""

rotation_zyx = _rotation_zyx()
"""Body-to-NED rotation R(Theta) for Theta = (phi, theta, psi) [rad], zyx convention.

Used by the accelerometer model to express gravity in the body frame; with
phi = theta = 0 it reduces to ``rotation_yaw``.
"""


def wrap_angle(angle):
    """The smallest signed angle equal to ``angle`` modulo 2 pi, in (-pi, pi] [rad].

    Works on CasADi expressions (and numbers, returning a DM); used for heading
    errors, so that 359 deg and 1 deg are 2 deg apart.
    """
    return ca.atan2(ca.sin(angle), ca.cos(angle))


def wrap_heading(eta):
    """``eta`` = (x, y, psi) with psi wrapped by :func:`wrap_angle`."""
    return ca.vertcat(eta[0], eta[1], wrap_angle(eta[2]))
