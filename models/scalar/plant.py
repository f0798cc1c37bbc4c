"""The motivating example's plant, eq. (1): unit mass with cubic damping.

    x'' + x'^3 = u + d(t)

The state is (x, x') [m, m/s]; u and d are forces [N] on a unit mass [kg].
"""

import casadi as ca


def _scalar_plant():
    state = ca.SX.sym("state", 2)
    u, d = ca.SX.sym("u"), ca.SX.sym("d")
    velocity = state[1]
    acceleration = -velocity ** 3 + u + d
    return ca.Function("scalar_plant", [state, u, d], [ca.vertcat(velocity, acceleration)],
                       ["state", "u", "d"], ["state_dot"])


scalar_plant = _scalar_plant()
"""Right-hand side of eq. (1): ``(state, u, d) -> state_dot = (x', x'')``.

The disturbance is an input, so any d(t) plugs in: the simulator samples the
user's d(t) and passes it here.
"""

ACCELERATION_INDEX = 1
"""Index of the acceleration x'' in ``state_dot``: what an accelerometer sees."""
