"""The vessel with its thrusters over one sample, as CasADi functions: the plant of a DP loop.

What ``aff.verify.simulation.vessel`` integrates in numpy, written as CasADi
expressions so that it can be generated as C (``aff.design.export.plant``).
The plant's state is x = (eta, nu, F, alpha): the pose and velocity of
eq. (18) and each thruster's actual thrust and angle. Over a sample h the
thrusters' commands (F_c, alpha_c) and the load d are held. Each thruster
moves in closed form (``aff.models.vessel.thrusters.ThrusterBank``): the
thrust approaches the saturated command by e^{-t/T}, an azimuth turns the
short way round at most at the slew rate; the force they produce at the
RK4 stage instants drives eq. (18) over ``substeps`` RK4 steps
(``aff.models.vessel.dynamics.vessel_interval``).
"""

import math

import casadi as ca

from aff.models.vessel.dynamics import vessel_dynamics, vessel_interval


def plant_state_size(vessel):
    """Entries of x = (eta, nu, F, alpha): 6 and two per thruster."""
    return 6 + 2 * len(vessel.thrusters)


def _short_way(turning):
    """turning wrapped to [-pi, pi): numpy's remainder(turning + pi, 2 pi) - pi, exactly."""
    rest = ca.fmod(turning + math.pi, 2.0 * math.pi)
    return ca.if_else(rest < 0.0, rest + 2.0 * math.pi, rest) - math.pi


def _generalized_force(thrusters, thrust, angle):
    """tau [N, N, N m] of the thrusts and angles, thruster by thruster (each a CasADi scalar)."""
    tau = ca.SX.zeros(3)
    for thruster, force, heading in zip(thrusters, thrust, angle):
        x, y = thruster.position
        force_x, force_y = force * ca.cos(heading), force * ca.sin(heading)
        tau += ca.vertcat(force_x, force_y, -y * force_x + x * force_y)
    return tau


def thruster_stages(thrusters, dynamics, stages):
    """The thrusters over ``stages`` steps of dt with their commands held, as a CasADi function.

    (F, alpha, F_c, alpha_c, dt) -> (tau at t, t + dt, ..., t + stages dt as 3 x (stages + 1),
    F and alpha at the end), the closed form of
    ``aff.models.vessel.thrusters.ThrusterBank.stage_forces``.

    Parameters
    ----------
    thrusters : sequence of aff.models.vessel.dynamics.Thruster
    dynamics : aff.models.vessel.thrusters.ThrusterDynamics
    stages : int
    """
    n = len(thrusters)
    thrust, angle = ca.SX.sym("F", n), ca.SX.sym("alpha", n)
    thrust_command, angle_command = ca.SX.sym("F_c", n), ca.SX.sym("alpha_c", n)
    dt = ca.SX.sym("dt")
    forces = []
    for j in range(stages + 1):
        elapsed = dt * j
        thrust_end, angle_end = [], []
        for i, thruster in enumerate(thrusters):
            target = ca.fmin(ca.fmax(thrust_command[i], -thruster.max_thrust),
                             thruster.max_thrust)
            now = target + (thrust[i] - target) * ca.exp(-elapsed / dynamics.time_constant)
            if thruster.azimuth:
                turn = dynamics.slew_rate * elapsed
                heading = angle[i] + ca.fmin(ca.fmax(_short_way(angle_command[i] - angle[i]),
                                                     -turn), turn)
            else:
                heading = angle[i]
            thrust_end.append(now)
            angle_end.append(heading)
        forces.append(_generalized_force(thrusters, thrust_end, angle_end))
    return ca.Function("thruster_stages", [thrust, angle, thrust_command, angle_command, dt],
                       [ca.horzcat(*forces), ca.vertcat(*thrust_end), ca.vertcat(*angle_end)],
                       ["F", "alpha", "F_c", "alpha_c", "dt"], ["tau_stages", "F_end",
                                                                "alpha_end"])


def plant_step(vessel, dynamics, sample_time, substeps, name="plant_step"):
    """One sample of the plant as a CasADi function ``(x, F_c, alpha_c, d) -> x_next``.

    Parameters
    ----------
    vessel : aff.models.vessel.dynamics.Vessel
        With thrusters.
    dynamics : aff.models.vessel.thrusters.ThrusterDynamics
    sample_time : float
        h [s].
    substeps : int
        RK4 steps per sample.
    name : str
        The function's name (that of its C code).
    """
    n = len(vessel.thrusters)
    state = ca.SX.sym("x", plant_state_size(vessel))
    thrust_command, angle_command, load = (ca.SX.sym("F_c", n), ca.SX.sym("alpha_c", n),
                                           ca.SX.sym("d", 3))
    taus, thrust, angle = thruster_stages(vessel.thrusters, dynamics, 2 * substeps)(
        state[6:6 + n], state[6 + n:], thrust_command, angle_command,
        sample_time / (2 * substeps))
    eta, nu = vessel_interval(vessel, substeps)(state[:3], state[3:6], taus,
                                                ca.repmat(load, 1, 2 * substeps + 1), sample_time)
    return ca.Function(name, [state, thrust_command, angle_command, load],
                       [ca.vertcat(eta, nu, thrust, angle)], ["x", "F_c", "alpha_c", "d"],
                       ["x_next"])


def plant_outputs(vessel, name="plant_outputs"):
    """What the plant shows now, as a CasADi function ``(x, d) -> (tau, nu_dot)``: the force its
    thrusters produce [N, N, N m] and eq. (18)'s acceleration under it and the load d; ``name``
    is the function's."""
    n = len(vessel.thrusters)
    state, load = ca.SX.sym("x", plant_state_size(vessel)), ca.SX.sym("d", 3)
    tau = _generalized_force(vessel.thrusters, ca.vertsplit(state[6:6 + n]),
                             ca.vertsplit(state[6 + n:]))
    nu_dot = vessel_dynamics(vessel)(state[:3], state[3:6], tau, load)[1]
    return ca.Function(name, [state, load], [tau, nu_dot], ["x", "d"],
                       ["tau", "nu_dot"])
