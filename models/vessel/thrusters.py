"""Thrusters and thrust allocation: from a commanded tau to thruster forces, and back.

Extended thrust formulation: thruster i contributes the body-frame force
f_i = (F_xi, F_yi) at (x_i, y_i), so that

    tau = B f,   B = [... [1, 0; 0, 1; -y_i, x_i] ...]

is linear in the stacked f. An azimuth thruster owns both components (its
thrust F_i = |f_i| and angle alpha_i = atan2(F_yi, F_xi) follow); a fixed
thruster (a tunnel) owns one column along its fixed direction.
"""

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ThrusterDynamics:
    """First-order thrust response and azimuth slew of every thruster."""

    time_constant: float   # T of F' = (F_cmd - F) / T [s], > 0
    slew_rate: float       # largest |alpha'| [rad/s], > 0


def configuration_matrix(thrusters):
    """B of the extended thrust formulation, 3 x (columns), and the column owners.

    Returns
    -------
    (3, m) ndarray
        Columns per azimuth: (1, 0, -y), (0, 1, x); per fixed thruster:
        (cos a, sin a, x sin a - y cos a).
    list of int
        For each column, the index of its thruster.
    """
    columns, owners = [], []
    for index, thruster in enumerate(thrusters):
        x, y = thruster.position
        if thruster.azimuth:
            columns += [(1.0, 0.0, -y), (0.0, 1.0, x)]
            owners += [index, index]
        else:
            c, s = math.cos(thruster.angle), math.sin(thruster.angle)
            columns.append((c, s, x * s - y * c))
            owners.append(index)
    return np.array(columns).T, owners


def generalized_force(thrusters, thrust, angle):
    """tau produced by actual thrusts F_i [N] at angles alpha_i [rad] (fixed: their own angle)."""
    tau = np.zeros(3)
    for thruster, force, alpha in zip(thrusters, thrust, angle):
        direction = alpha if thruster.azimuth else thruster.angle
        fx, fy = force * math.cos(direction), force * math.sin(direction)
        x, y = thruster.position
        tau += (fx, fy, x * fy - y * fx)
    return tau


def _thrust_and_angle(thrusters, owners, columns_force, previous_angle):
    thrust, angle = np.zeros(len(thrusters)), np.array(previous_angle, dtype=float)
    position = 0
    for index, thruster in enumerate(thrusters):
        if thruster.azimuth:
            fx, fy = columns_force[position], columns_force[position + 1]
            thrust[index] = math.hypot(fx, fy)
            if thrust[index] > 1e-9 * thruster.max_thrust:
                angle[index] = math.atan2(fy, fx)
            position += 2
        else:
            thrust[index] = columns_force[position]
            angle[index] = thruster.angle
            position += 1
    return thrust, angle


def _largest_step(start, step, limit):
    """Largest s in [0, 1] with |start + s step| <= limit (start inside the limit)."""
    a, b, c = step @ step, 2.0 * start @ step, start @ start - limit ** 2
    if a <= 0.0:
        return 1.0
    root = (-b + math.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a)
    return min(1.0, max(0.0, root))


SPAN_TOLERANCE = 1e-10
"""Smallest det / (trace / 3)^3 of the scaled B W^-1 B^T at which free thrusters span 3 DOF."""


def allocation_scale(thrusters):
    """D = diag(1, 1, L^2), L the largest lever arm of a thruster [m] (1 m if all sit at CO).

    It puts the yaw row of B W^-1 B^T, in (N m)^2, on the scale of the force rows.
    """
    arm = max((math.hypot(*t.position) for t in thrusters), default=0.0)
    return np.array([1.0, 1.0, arm ** 2 if arm > 0.0 else 1.0])


def spans_three_dof(matrix, scale):
    """Whether M = B W^-1 B^T of the free columns is invertible with room to spare.

    The test is det(M') >= SPAN_TOLERANCE (trace(M') / 3)^3 on the scaled
    M' = D^-1/2 M D^-1/2 (D of :func:`allocation_scale`), which is 1 for a
    multiple of the identity and 0 when the free thrusters miss a direction.
    """
    root = np.sqrt(scale)
    scaled = matrix / np.outer(root, root)
    return bool(np.linalg.det(scaled) >= SPAN_TOLERANCE * (np.trace(scaled) / 3.0) ** 3)


def allocate_pseudo_inverse(thrusters, tau, previous_angle=None, weights=None):
    """Weighted pseudo-inverse allocation with saturation handling.

    Solves min f^T W f subject to B f = tau. If that asks more than F_max of
    some thruster, the allocation moves from zero towards it only as far as
    every thruster allows, freezes the thrusters that reached F_max, and
    allocates what is still missing over the others; it repeats until tau is
    met, or the thrusters still free no longer span the three DOF (the test of
    :func:`spans_three_dof`; at least one more has to saturate first). What
    is then missing of tau is unmet.

    Parameters
    ----------
    thrusters : sequence of aff.models.vessel.dynamics.Thruster
    tau : (3,) array_like
        Commanded generalized force [N, N, N m].
    previous_angle : (n,) array_like, optional
        Angles kept by thrusters whose commanded force is zero [rad].
    weights : (n,) array_like, optional
        Cost per thruster (default 1 / F_max^2: use thrusters in proportion).

    Returns
    -------
    thrust, angle : (n,) ndarray
        Commanded thrust F_i >= 0 for azimuths (signed for fixed thrusters) and angles.
    """
    b, owners = configuration_matrix(thrusters)
    owners = np.array(owners)
    n = len(thrusters)
    if previous_angle is None:
        previous_angle = [t.angle for t in thrusters]
    if weights is None:
        weights = [1.0 / t.max_thrust ** 2 for t in thrusters]
    column_weight = np.array([weights[i] for i in owners])
    limits = np.array([t.max_thrust for t in thrusters])
    scale = allocation_scale(thrusters)
    forces = np.zeros(b.shape[1])
    free = np.ones(n, dtype=bool)
    remaining = np.asarray(tau, dtype=float).copy()
    tolerance = 1e-12 * (1.0 + np.abs(remaining).max())
    for _ in range(n):
        columns = free[owners]
        sub = b[:, columns]
        w_inv = np.diag(1.0 / column_weight[columns])
        direction = np.zeros_like(forces)
        matrix = sub @ w_inv @ sub.T
        if not spans_three_dof(matrix, scale):
            break
        direction[columns] = w_inv @ sub.T @ np.linalg.solve(matrix, remaining)
        step = min(_largest_step(forces[owners == i], direction[owners == i], limits[i])
                   for i in range(n) if free[i])
        forces += step * direction
        remaining = remaining - step * (b @ direction)
        if step >= 1.0 or np.abs(remaining).max() <= tolerance:
            break
        for i in range(n):
            if free[i] and np.linalg.norm(forces[owners == i]) >= limits[i] * (1.0 - 1e-9):
                free[i] = False
        if not free.any():
            break
    return _thrust_and_angle(thrusters, owners, forces, previous_angle)


def allocate_qp(thrusters, tau, slack_weight=1e6):
    """Constrained allocation by a second-order cone program (reference solution).

    min sum_i |f_i|^2 / F_max,i^2 + slack_weight |s / tau_scale|^2
    subject to B f = tau + s and |f_i| <= F_max,i (a disk for azimuths, an
    interval for fixed thrusters), solved by Clarabel through cvxpy.

    Returns
    -------
    thrust, angle : (n,) ndarray
        As :func:`allocate_pseudo_inverse`.

    Raises
    ------
    RuntimeError
        If the solver does not report an optimal solution.
    """
    import cvxpy as cp      # a reference for tests and studies: the DP loop never loads it

    b, owners = configuration_matrix(thrusters)
    owners = np.array(owners)
    f = cp.Variable(b.shape[1])
    slack = cp.Variable(3)
    scale = np.array([max(t.max_thrust for t in thrusters)] * 2
                     + [max(t.max_thrust * math.hypot(*t.position) for t in thrusters)])
    cost = sum(cp.sum_squares(f[owners == i]) / t.max_thrust ** 2
               for i, t in enumerate(thrusters)) + slack_weight * cp.sum_squares(slack / scale)
    constraints = [b @ f == np.asarray(tau, dtype=float) + slack]
    constraints += [cp.norm(f[owners == i], 2) <= t.max_thrust for i, t in enumerate(thrusters)]
    problem = cp.Problem(cp.Minimize(cost), constraints)
    problem.solve(solver=cp.CLARABEL)
    if problem.status != cp.OPTIMAL:
        raise RuntimeError(f"thrust allocation QP: solver status {problem.status}")
    return _thrust_and_angle(thrusters, owners, f.value, [t.angle for t in thrusters])


class ThrusterBank:
    """Actuator dynamics: first-order thrust, saturation at F_max, slew-limited azimuths.

    Parameters
    ----------
    thrusters : sequence of aff.models.vessel.dynamics.Thruster
    dynamics : ThrusterDynamics
    """

    def __init__(self, thrusters, dynamics):
        self.thrusters = tuple(thrusters)
        self.dynamics = dynamics
        self.thrust = np.zeros(len(self.thrusters))
        self.angle = np.array([t.angle for t in self.thrusters], dtype=float)
        self.max_thrust = np.array([t.max_thrust for t in self.thrusters])
        self.azimuth = np.array([t.azimuth for t in self.thrusters])
        self._x, self._y = np.array([t.position for t in self.thrusters], dtype=float).T

    def advance(self, thrust_command, angle_command, dt):
        """Move the actual thrusts and angles over ``dt`` [s] towards the commands.

        The thrust follows the saturated command with the exact first-order
        step; each azimuth turns the short way round at no more than the slew rate.
        """
        target = np.minimum(np.maximum(thrust_command, -self.max_thrust), self.max_thrust)
        decay = math.exp(-dt / self.dynamics.time_constant)
        self.thrust = target + (self.thrust - target) * decay
        turning = np.asarray(angle_command) - self.angle
        error = np.remainder(turning + math.pi, 2 * math.pi) - math.pi      # the short way
        turn = self.dynamics.slew_rate * dt
        step = np.minimum(np.maximum(error, -turn), turn)
        self.angle = np.where(self.azimuth, self.angle + step, self.angle)

    def force(self):
        """The generalized force tau [N, N, N m] the thrusters produce now.

        What :func:`generalized_force` gives, with the thrusters' sums as array operations.
        """
        fx, fy = self.thrust * np.cos(self.angle), self.thrust * np.sin(self.angle)
        return np.array([fx.sum(), fy.sum(), np.dot(self._x, fy) - np.dot(self._y, fx)])
