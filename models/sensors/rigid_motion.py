"""A smooth 6-DOF rigid-body motion with exact derivatives, to feed the sensor models.

Position p(t) (NED) and attitude Theta(t) = (phi, theta, psi) (zyx Euler
angles) are sums of sinusoids plus a constant drift; CasADi differentiates
them exactly, so the body velocity v = R^T p', its body-frame derivative v',
the angular rate omega = T(Theta)^-1 Theta' and alpha = omega' are exact to
rounding. The accelerometer model (``aff.models.sensors.accelerometers``) then gives the
readings a vessel with this motion would see.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from aff.models.kinematics import rotation_zyx


def euler_rate_matrix(attitude):
    """T(Theta) with Theta' = T(Theta) omega (zyx Euler angles), as a CasADi expression."""
    phi, theta = attitude[0], attitude[1]
    return ca.vertcat(
        ca.horzcat(1, ca.sin(phi) * ca.tan(theta), ca.cos(phi) * ca.tan(theta)),
        ca.horzcat(0, ca.cos(phi), -ca.sin(phi)),
        ca.horzcat(0, ca.sin(phi) / ca.cos(theta), ca.cos(phi) / ca.cos(theta)))


@dataclass(frozen=True)
class RigidMotion:
    """p(t) = drift t + sum a sin(w t + phase), likewise Theta(t), per axis.

    Each of ``position`` and ``attitude`` is a tuple of (amplitude (3,),
    frequency [rad/s], phase (3,)) terms; amplitudes in m and rad.
    """

    position: tuple = (((0.3, 0.2, 0.0), 0.3, (0.0, 1.0, 0.0)),)
    attitude: tuple = (((0.05, 0.035, 0.1), 0.5, (0.0, 1.3, 0.4)),)
    drift: tuple = (0.0, 0.0, 0.0)      # [m/s], NED

    def function(self):
        """t -> (p, Theta, v, v', omega, alpha) as a CasADi function."""
        t = ca.SX.sym("t")

        def signal(terms, offset):
            value = ca.DM(offset) * t
            for amplitude, frequency, phase in terms:
                value = value + ca.DM(amplitude) * ca.sin(frequency * t + ca.DM(phase))
            return value

        p = signal(self.position, self.drift)
        attitude = signal(self.attitude, (0.0, 0.0, 0.0))
        rotation = rotation_zyx(attitude)
        v = rotation.T @ ca.jacobian(p, t)
        omega = ca.solve(euler_rate_matrix(attitude), ca.jacobian(attitude, t))
        return ca.Function("rigid_motion", [t],
                           [p, attitude, v, ca.jacobian(v, t), omega, ca.jacobian(omega, t)],
                           ["t"], ["p", "Theta", "v", "v_dot", "omega", "alpha"])

    def sample(self, times):
        """The motion at ``times`` [s]: a dict of (n, 3) arrays, keys as :meth:`function`."""
        motion = self.function()
        names = ("p", "Theta", "v", "v_dot", "omega", "alpha")
        columns = {name: [] for name in names}
        for t in np.asarray(times, dtype=float):
            for name, value in zip(names, motion(t)):
                columns[name].append(np.asarray(value).ravel())
        return {name: np.array(rows) for name, rows in columns.items()}
