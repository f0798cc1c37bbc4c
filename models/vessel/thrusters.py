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


def _thrust_and_angle(thrusters, columns_force, previous_angle):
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


class PseudoInverseAllocation:
    """Weighted pseudo-inverse allocation with saturation handling, for one set of thrusters.

    Solves min f^T W f subject to B f = tau. If that asks more than F_max of
    some thruster, the allocation moves from zero towards it only as far as
    every thruster allows, freezes the thrusters that reached F_max, and
    allocates what is still missing over the others; it repeats until tau is
    met, or the thrusters still free no longer span the three DOF (the test of
    :func:`spans_three_dof`; at least one more has to saturate first). What
    is then missing of tau is unmet.

    B, W and the limits are set up once, and the weighted pseudo-inverse
    W^-1 B^T (B W^-1 B^T)^-1 of each set of free thrusters the first time
    that set is met; a call allocates one tau.

    Parameters
    ----------
    thrusters : sequence of aff.models.vessel.dynamics.Thruster
    weights : (n,) array_like, optional
        Cost per thruster (default 1 / F_max^2: use thrusters in proportion).
    """

    def __init__(self, thrusters, weights=None):
        self.thrusters = tuple(thrusters)
        self.b, owners = configuration_matrix(self.thrusters)
        self.owners = np.array(owners)
        self.summation = (self.owners == np.arange(len(self.thrusters))[:, None]).astype(float)
        if weights is None:
            weights = [1.0 / t.max_thrust ** 2 for t in self.thrusters]
        self.column_gain = np.array([1.0 / weights[i] for i in owners])     # W^-1 per column
        self.limits = np.array([t.max_thrust for t in self.thrusters])
        self.limits_squared = self.limits ** 2
        self.scale = allocation_scale(self.thrusters)
        self.default_angle = [t.angle for t in self.thrusters]
        self.pseudo_inverses = {}

    def pseudo_inverse(self, free):
        """W^-1 B^T (B W^-1 B^T)^-1 over the columns of the ``free`` thrusters ((n,) bool):
        (m_free, 3) ndarray, or None if they do not span the three DOF (:func:`spans_three_dof`).
        """
        key = free.tobytes()
        if key not in self.pseudo_inverses:
            columns = free[self.owners]
            sub = self.b[:, columns]
            weighted = sub * self.column_gain[columns]          # B W^-1 of the free columns
            matrix = weighted @ sub.T
            self.pseudo_inverses[key] = (weighted.T @ np.linalg.inv(matrix)
                                         if spans_three_dof(matrix, self.scale) else None)
        return self.pseudo_inverses[key]

    def _largest_steps(self, start, step):
        """Per thruster, the largest s in [0, 1] with |f_i + s d_i| <= F_max,i (f_i inside).

        The positive root of |f_i + s d_i|^2 = F_max,i^2, a quadratic in s,
        clipped to [0, 1]; 1 for a thruster the step does not move. When the whole
        step ends inside every disk, s = 1 for all (the disks are convex), with no root taken.
        """
        end = start + step
        if (self.summation @ (end * end) <= self.limits_squared).all():
            return np.ones(len(self.limits))
        a = self.summation @ (step * step)
        half_b = self.summation @ (start * step)
        c = self.summation @ (start * start) - self.limits_squared
        moving = a > 0.0
        root = ((-half_b + np.sqrt(np.maximum(half_b ** 2 - a * c, 0.0)))
                / np.where(moving, a, 1.0))
        return np.where(moving, np.minimum(1.0, np.maximum(0.0, root)), 1.0)

    def __call__(self, tau, previous_angle=None):
        """Allocate a commanded tau [N, N, N m].

        Parameters
        ----------
        tau : (3,) array_like
        previous_angle : (n,) array_like, optional
            Angles kept by thrusters whose commanded force is zero [rad].

        Returns
        -------
        thrust, angle : (n,) ndarray
            Commanded thrust F_i >= 0 for azimuths (signed for fixed thrusters) and angles.
        """
        n = len(self.thrusters)
        forces = np.zeros(self.b.shape[1])
        free = np.ones(n, dtype=bool)
        remaining = np.array(tau, dtype=float)
        tolerance = 1e-12 * (1.0 + np.abs(remaining).max())
        for _ in range(n):
            pseudo_inverse = self.pseudo_inverse(free)
            if pseudo_inverse is None:
                break
            direction = np.zeros_like(forces)
            direction[free[self.owners]] = pseudo_inverse @ remaining
            step = float(self._largest_steps(forces, direction)[free].min())
            forces += step * direction
            remaining = remaining - step * (self.b @ direction)
            if step >= 1.0 or np.abs(remaining).max() <= tolerance:
                break
            magnitude = np.sqrt(self.summation @ forces ** 2)        # |f_i| per thruster
            free &= magnitude < self.limits * (1.0 - 1e-9)
            if not free.any():
                break
        return _thrust_and_angle(self.thrusters, forces,
                                 self.default_angle if previous_angle is None else previous_angle)


def allocate_pseudo_inverse(thrusters, tau, previous_angle=None, weights=None):
    """Allocate one tau by :class:`PseudoInverseAllocation` (which see).

    Returns
    -------
    thrust, angle : (n,) ndarray
    """
    return PseudoInverseAllocation(thrusters, weights)(tau, previous_angle)


def allocate_qp(thrusters, tau, slack_weight=1e6):
    """Constrained allocation by a second-order cone program (reference solution).

    min sum_i |f_i|^2 / F_max,i^2 + slack_weight |s / tau_scale|^2
    subject to B f = tau + s and |f_i| <= F_max,i (a disk for azimuths, an
    interval for fixed thrusters), solved by Clarabel through cvxpy.

    Returns
    -------
    thrust, angle : (n,) ndarray
        As :class:`PseudoInverseAllocation`.

    Raises
    ------
    RuntimeError
        If the solver does not report an optimal solution.
    """
    import cvxpy as cp  # a reference for tests and studies: the DP loop never loads it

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
    return _thrust_and_angle(thrusters, f.value, [t.angle for t in thrusters])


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
        x, y = np.array([t.position for t in self.thrusters], dtype=float).reshape(-1, 2).T
        # tau = F_x @ (1, 0, -y_i) rows + F_y @ (0, 1, x_i) rows, summed over the thrusters
        self._x_rows = np.column_stack([np.ones_like(x), np.zeros_like(x), -y])
        self._y_rows = np.column_stack([np.zeros_like(x), np.ones_like(x), x])

    def advance(self, thrust_command, angle_command, dt):
        """Move the actual thrusts and angles over ``dt`` [s] towards the commands.

        The thrust follows the saturated command with the exact first-order
        step; each azimuth turns the short way round at no more than the slew rate.
        """
        self.stage_forces(thrust_command, angle_command, dt, 1)

    def stage_forces(self, thrust_command, angle_command, dt, stages):
        """tau at t, t + dt, ..., t + stages dt with the commands held; the bank moves to the end.

        With the command held, j steps of :meth:`advance` are one closed-form
        step: the thrust error decays by e^{-j dt / T}, and an azimuth has
        turned by its short-way error clipped to +-j dt times the slew rate.

        Returns
        -------
        (3, stages + 1) ndarray
            The generalized force [N, N, N m] at each of the instants.
        """
        target = np.minimum(np.maximum(thrust_command, -self.max_thrust), self.max_thrust)
        elapsed = dt * np.arange(stages + 1)[:, None]
        thrust = target + (self.thrust - target) * np.exp(-elapsed / self.dynamics.time_constant)
        turning = np.asarray(angle_command) - self.angle
        error = np.remainder(turning + math.pi, 2 * math.pi) - math.pi      # the short way
        turn = self.dynamics.slew_rate * elapsed
        angle = np.where(self.azimuth, self.angle + np.minimum(np.maximum(error, -turn), turn),
                         self.angle)
        self.thrust, self.angle = thrust[-1], angle[-1]
        return self._force(thrust, angle).T

    def force(self):
        """The generalized force tau [N, N, N m] the thrusters produce now.

        What :func:`generalized_force` gives, with the thrusters' sums as array operations.
        """
        return self._force(self.thrust, self.angle)

    def _force(self, thrust, angle):
        """tau of thrusts and angles (..., n): the last axis summed over the thrusters."""
        return (thrust * np.cos(angle)) @ self._x_rows + (thrust * np.sin(angle)) @ self._y_rows
