"""The DP computer's step as one CasADi function: what ``aff export`` turns into C.

One call is one sample of ``aff.design.dp.computer.DpComputer``: the front end
(the observer of eqs. (30)-(32) with its local origin, or the nPID's held
eta), the controller (Gamma - Delta with the filter (58), (61) or (65), or
the nPID with its passive observer), the weighted pseudo-inverse allocation
with saturation, and the lost-signal policy, with every state passed in and
out as one vector whose layout :func:`state_layout` gives.

The function is built from scalar expressions (CasADi SX), so the generated
code is straight-line arithmetic on the nonzeros that matter:

- the observer's transition matrix is never a general matrix exponential:
  it is the closed form of ``aff.design.sensing.observer.transition_blocks``
  (rounding-exact for |omega| h <= ``GYRO_RANGE``), applied as Phi = T L, so
  Phi P Phi^T costs two sparse products and three 3 x 3 rotations per block;
- the covariance is symmetric: it travels as its 171 lower-triangle entries,
  and only those are computed;
- the output matrix of eq. (32) selects six states, so C P is six rows of P.
  With the Cholesky factor S = F F^T of the innovation covariance and
  U = P C^T F^-T, the gain is K = U F^-1 and the update P - K C P is
  P - U U^T (``aff.design.sensing.observer`` computes P - K C P with a solve);
- a lost position or rate drops its rows from the update by zeroing them
  (a mask), which leaves the other rows' update exactly as if they alone
  were measured.

Branches (a lost signal, a rebase of the origin, the allocation's saturation
steps) are selections between values that are all finite, so a NaN input
never reaches the arithmetic.
"""

import functools
import sys
from dataclasses import dataclass

import casadi as ca
import numpy as np

from aff.design.dp.computer import (GYRO_GATE, GYRO_RANGE, GYRO_REACQUIRE, HEADING_GATE,
                                    POSITION_GATE, RANGES, REACQUIRE_FIXES, REBASE_DISTANCE, STATUS,
                                    TAU_LIMIT, DpComputer, ObserverFrontEnd, PositionFrontEnd,
                                    accelerometer_bit, compass_bit, gyro_bit, reference_bit)
from aff.design.dp.expressions import all_finite, all_within, select
from aff.design.dp.gate_expressions import gate_fresh, gate_held, gate_judge
from aff.design.dp.monitor_expressions import monitor_sizes, monitor_step, monitor_values
from aff.design.sensing.observer import (COVARIANCE_LIMIT, OUTPUT_MATRIX, STATE_LIMIT,
                                         transition_blocks)
from aff.design.vessel.controllers import aff_law_function, npid_function
from aff.models.kinematics import rotation_yaw, skew
from aff.models.sensors.compasses import MAX_COMPASSES
from aff.models.sensors.gyros import MAX_GYROS
from aff.models.sensors.position_references import MAX_REFERENCES
from aff.models.vessel.thrusters import SPAN_TOLERANCE, allocation_scale, configuration_matrix

INPUTS = ("state", "accelerations", "position", "heading", "gyro", "reference",
          "thrust_feedback", "engaged", "references", "compasses", "gyros")
OUTPUTS = ("state_next", "tau", "thrust", "angle", "status", "estimate")

FUNCTION_OPTIONS = {"cse": True}
"""Options of the step's CasADi function: common subexpressions computed once (the pieces
build some of the same expressions apart: 19 582 operations become 17 892 for ads-aff)."""

COVARIANCE_ENTRIES = 18 * 19 // 2
_MEASURED_STATES = [int(i) for i in np.flatnonzero(OUTPUT_MATRIX.any(axis=0))]


@dataclass(frozen=True)
class Field:
    """One named block of a vector of the step: where it sits, its size and unit."""

    name: str
    size: int
    unit: str
    description: str


class Layout:
    """The blocks of a vector, in order."""

    def __init__(self, fields):
        self.fields = tuple(f for f in fields if f.size > 0)
        self.offsets, offset = {}, 0
        for f in self.fields:
            self.offsets[f.name] = offset
            offset += f.size
        self.size = offset

    def slice(self, name):
        """The entries of block ``name``."""
        size = next(f.size for f in self.fields if f.name == name)
        return slice(self.offsets[name], self.offsets[name] + size)

    def as_json(self):
        """[{name, offset, size, unit, description}, ...]."""
        return [{"name": f.name, "offset": self.offsets[f.name], "size": f.size, "unit": f.unit,
                 "description": f.description} for f in self.fields]


def _thruster_count(design):
    return len(design.vessel.thrusters)


def _gate_fields(name, size, unit, slots=1):
    """The state blocks of ``slots`` MeasurementGates (``aff.design.sensing.measurement_gate``)
    of sensors whose readings have ``size`` entries."""
    each = " (per slot)" if slots > 1 else ""
    return [Field(f"{name}_previous", size * slots, unit, f"{name}: last finite reading{each}"),
            Field(f"{name}_stale", slots, "-",
                  f"{name}: readings in a row identical to the last{each}"),
            Field(f"{name}_wild", slots, "-",
                  f"{name}: decaying count of readings beyond the gate{each}"),
            Field(f"{name}_excluded", slots, "-", f"{name}: 1 while excluded{each}"),
            Field(f"{name}_agreeing", slots, "-", f"{name}: readings within the gate in a row, "
                                                  f"excluded{each}")]


def _reference_fields():
    """The state blocks every DP computer keeps per position reference slot."""
    return [Field("previous_fix", 2 * MAX_REFERENCES, "m", "last finite fix of each reference"),
            Field("fix_stale", MAX_REFERENCES, "-", "fixes in a row identical to the one before")]


def state_layout(design):
    """The layout of the step's state vector for a design.

    It depends on the thruster count, the law's kind, the suite's size and
    the rejection filter's state; layouts are built once per such set
    (``pack_state`` asks for one every sample).
    """
    if not design.law_family.feedforward:
        return _npid_state_layout(_thruster_count(design))
    rejection = design.rejection_filter
    return _aff_state_layout(_thruster_count(design), len(design.suite.sensors),
                             Field(rejection.state_name, rejection.order, rejection.state_unit,
                                   rejection.state_description))


def _common_fields(n):
    """The state blocks of every DP computer with ``n`` thrusters: what stands in for lost
    inputs."""
    return [Field("reference", 9, "m, rad; m/s, rad/s; m/s^2, rad/s^2",
                  "last good (eta_d, eta_d', eta_d'')"),
            Field("tau", 3, "N, N, N m", "last command (stands in for lost thrust feedback)"),
            Field("angle", n, "rad", "last commanded thruster angles")]


@functools.lru_cache(maxsize=None)
def _npid_state_layout(n):
    """The nPID's state layout with ``n`` thrusters."""
    return Layout([Field("eta", 3, "m, m, rad", "last good measured eta"),
                   *_reference_fields(),
                   Field("compass_previous", MAX_COMPASSES, "rad",
                         "last finite reading of each compass"),
                   Field("compass_stale", MAX_COMPASSES, "-",
                         "readings in a row identical to the one before, per compass"),
                   Field("fixed", 1, "-", "1 once a position fix was used"),
                   Field("jumps", 1, "-", "position fixes rejected in a row as jumps"),
                   Field("started", 1, "-", "1 once the nPID observer is initialised"),
                   Field("eta_hat", 3, "m, m, rad", "passive observer position"),
                   Field("nu_hat", 3, "m/s, m/s, rad/s", "passive observer velocity"),
                   Field("b_hat", 3, "N, N, N m", "passive observer bias (NED)"),
                   Field("integral", 3, "m s, m s, rad s", "integral of eta_hat - eta_d"),
                   *_common_fields(n)])


@functools.lru_cache(maxsize=None)
def _aff_state_layout(n, sensors, filter_state):
    """An AFF design's state layout: ``n`` thrusters, ``sensors`` accelerometers, the rejection
    filter's ``filter_state`` block."""
    return Layout([
        Field("x", 18, "m, m/s, m/s^2, m/s^2, rad/s, rad/s^2",
              "observer state (p_v, v, b_l, g, omega, b_omega) of eq. (30)"),
        Field("P", COVARIANCE_ENTRIES, "(units of x)^2",
              "observer covariance, lower triangle by columns"),
        Field("origin", 2, "m", "local position origin in NED"),
        Field("started", 1, "-", "1 once a position fix set the origin"),
        *_reference_fields(),
        Field("fix_wild", MAX_REFERENCES, "-", "decaying count of fixes beyond the NIS gate"),
        Field("fix_excluded", MAX_REFERENCES, "-", "1 while the position reference is excluded"),
        Field("fix_agreeing", MAX_REFERENCES, "-", "samples since fixes began to pass the "
              "gate, excluded"),
        Field("fix_used", MAX_REFERENCES, "-", "1 if the reference's last new fix was used"),
        *monitor_fields(sensors),
        Field("heading", 1, "rad", "last good heading"),
        Field("gyro", 3, "rad/s", "last good angular rate"),
        Field("heading_x", 3, "rad, rad/s, rad/s", "heading filter state (psi, r, gyro bias)"),
        Field("heading_P", 6, "(units of heading_x)^2", "its covariance, lower triangle"),
        Field("heading_started", 1, "-", "1 once a compass heading set psi"),
        *_gate_fields("compass", 1, "rad", MAX_COMPASSES),
        Field("compass_used", MAX_COMPASSES, "-", "1 if the compass's last new reading was used"),
        *_gate_fields("gyro_gate", 3, "rad/s"),
        *_gate_fields("gyro_vote", 3, "rad/s", MAX_GYROS),
        Field("gyro_healthy_bias", 1, "rad/s", "heading filter's gyro bias when last used "
              "unflagged"),
        Field("gyro_jumps", 1, "-", "gyro readings gated in a row as wild points"),
        Field("nu_dot", 3, "m/s^2, m/s^2, rad/s^2", "acceleration of the previous sample"),
        Field("nu_dot_valid", 1, "-", "1 if the previous sample's readings were good"),
        filter_state,
        Field("rho", 3, "N, N, N m", "rho of the previous sample"),
        Field("z2", 3, "m/s, m/s, rad/s", "z_2 of the previous sample"),
        Field("thrust_previous", 3, "N, N, N m", "thrust feedback of the previous sample"),
        Field("has_previous", 1, "-", "1 once a sample has been controlled"),
        *_common_fields(n)])


_MONITOR_DESCRIPTIONS = {
    "u": ("m/s^2, rad/s^2", "last (a_co, alpha) the accelerometers gave"),
    "mu": ("m/s^2", "baseline of the parity residual (calibration biases)"),
    "s": ("m/s^2", "short average of the parity residual less its baseline"),
    "baseline_variance": ("-", "variance of the baseline per unit noise variance"),
    "baseline_count": ("-", "samples in the baseline (capped)"),
    "excluded": ("-", "the excluded accelerometer (from 0), or -1"),
    "wild": ("-", "decaying count of wild points per accelerometer"),
    "stale": ("-", "stale readings in a row per accelerometer"),
    "agreeing": ("-", "samples the excluded accelerometer has agreed in a row"),
    "previous": ("m/s^2", "last good reading of each accelerometer"),
}


def monitor_fields(sensors):
    """The state blocks of the accelerometer monitor of a suite of ``sensors`` accelerometers."""
    sizes = monitor_sizes(sensors)
    return [Field(name, sizes[name], *_MONITOR_DESCRIPTIONS[name]) for name in sizes]


def input_layout(design):
    """The step's inputs other than the state, with sizes and units."""
    sensors = design.suite.levers.size if design.law_family.feedforward else 0
    n_x = state_layout(design).size
    return Layout([
        Field("state", n_x, "see state_layout", "the state after the last call"),
        Field("accelerations", sensors, "m/s^2", "stacked accelerometer readings a_mc"),
        Field("position", 2 * MAX_REFERENCES, "m",
              "(x, y) in NED of each position reference (slots past the count unused)"),
        Field("heading", MAX_COMPASSES, "rad",
              "psi from each compass (slots past the count unused)"),
        Field("gyro", 3 * MAX_GYROS, "rad/s",
              "angular rate (p, q, r) of each gyro (slots past the count unused); unused by "
              "the nPID"),
        Field("reference", 9, "m, rad; m/s, rad/s; m/s^2, rad/s^2", "(eta_d, eta_d', eta_d'')"),
        Field("thrust_feedback", 3, "N, N, N m", "tau_o the thrusters produce now"),
        Field("engaged", 1, "-", "> 0.5: DP engaged; else only the front end runs"),
        Field("references", 1, "-", f"position references connected, 1 to {MAX_REFERENCES}"),
        Field("compasses", 1, "-", f"compasses connected, 1 to {MAX_COMPASSES}"),
        Field("gyros", 1, "-", f"rate gyros connected, 1 to {MAX_GYROS}; unused by the nPID"),
    ])


def output_layout(design):
    """The step's outputs, with sizes and units."""
    n = _thruster_count(design)
    return Layout([
        Field("state_next", state_layout(design).size, "see state_layout", "the new state"),
        Field("tau", 3, "N, N, N m", "commanded generalized force"),
        Field("thrust", n, "N", "thruster forces"),
        Field("angle", n, "rad", "thruster angles"),
        Field("status", 1, "-", "sum of the STATUS bits of replaced inputs"),
        Field("estimate", 9, "m, m, rad; m/s, m/s, rad/s; N, N, N m", "eta, nu and Delta"),
    ])


# ---------------------------------------------------------------- small blocks

def _good(vector, group):
    """1 if ``vector`` is a good input of its group (finite, within RANGES[group])."""
    return all_within(vector, RANGES[group])


def _cholesky(matrix):
    """(F, definite): the lower-triangular F with F F^T = matrix (small), and 1 if it exists.

    ``definite`` is 1 when every pivot is positive and finite (NaN is not);
    otherwise F holds garbage and must not be used.
    """
    n = matrix.shape[0]
    factor = [[ca.SX(0)] * n for _ in range(n)]
    definite = ca.SX(1)
    for j in range(n):
        pivot = matrix[j, j] - sum(factor[j][k] ** 2 for k in range(j))
        usable = ca.logic_and(pivot > 0, pivot <= sys.float_info.max)
        definite = ca.logic_and(definite, usable)
        factor[j][j] = ca.sqrt(select(usable, pivot, 1))
        for i in range(j + 1, n):
            factor[i][j] = (matrix[i, j] - sum(factor[i][k] * factor[j][k]
                                               for k in range(j))) / factor[j][j]
    return factor, definite


def _forward_substitution(factor, right):
    """X with X F^T = right (each row of ``right`` solved against the lower-triangular F)."""
    n = len(factor)
    rows = []
    for r in range(right.shape[0]):
        solved = []
        for i in range(n):
            solved.append((right[r, i] - sum(factor[i][k] * solved[k] for k in range(i)))
                          / factor[i][i])
        rows.append(ca.horzcat(*solved))
    return ca.vertcat(*rows)


def symmetric_from_lower(packed, n=18):
    """The symmetric matrix whose lower triangle, by columns, is ``packed``."""
    lower = ca.SX(ca.Sparsity.lower(n), packed)
    return ca.tril2symm(lower)


def lower_entries(matrix):
    """The lower triangle of a square matrix, by columns (the packing of the state's P)."""
    n = matrix.shape[0]
    return ca.vertcat(*[matrix[i, j] for j in range(n) for i in range(j, n)])


def _solve3(matrix, right):
    """matrix^-1 right for a 3 x 3 matrix, by the adjugate."""
    a = matrix
    cofactor = ca.vertcat(
        ca.horzcat(a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1], a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2],
                   a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]),
        ca.horzcat(a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2], a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0],
                   a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]),
        ca.horzcat(a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0], a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1],
                   a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]))
    determinant = a[0, 0] * cofactor[0, 0] + a[0, 1] * cofactor[1, 0] + a[0, 2] * cofactor[2, 0]
    return (cofactor @ right) / determinant


# ---------------------------------------------------------------- the pieces

def observer_step(front, x, p, u, input_covariance, position_body, omega, measured_position,
                  measured_rate, position_count=1):
    """Measurement update, the estimate, and the exact prediction of one sample.

    ``u`` is the input (a_co, alpha) of eq. (31) and ``input_covariance`` its
    covariance, both from the accelerometer monitor; ``position_body`` averages
    ``position_count`` fixes (its noise variance is divided by it).

    Returns (x_updated, v_dot, alpha, x_next, P_next, Q, reset): P_next as a
    full matrix, Q = e^{-S h} (the p_v block of Phi), and reset = 1 when x or
    P held a non-finite value or one beyond STATE_LIMIT or COVARIANCE_LIMIT
    (both restart from their initial values) or the innovation covariance was
    not positive definite (the update is skipped and P restarts from the
    initial covariance).
    """
    observer, h = front.observer, front.observer.h
    healthy = ca.logic_and(all_within(x, STATE_LIMIT),
                           all_within(lower_entries(p), COVARIANCE_LIMIT))
    x = select(healthy, x, ca.DM(observer.initial_state))
    p = symmetric_from_lower(select(healthy, lower_entries(p),
                           lower_entries(ca.DM(observer.initial_covariance))))
    mask = ca.vertcat(*([measured_position] * 3 + [measured_rate] * 3))
    output = ca.sparsify(ca.DM(OUTPUT_MATRIX))
    noise = ca.DM(np.diag(observer.measurement_covariance)) * ca.vertcat(
        *([1.0 / position_count] * 3 + [1.0] * 3))
    rows = p[_MEASURED_STATES, :]                                     # C P
    innovation_covariance = (rows[:, _MEASURED_STATES] * (mask @ mask.T)
                             + ca.diag(mask * noise + (1 - mask)))
    factor, definite = _cholesky(innovation_covariance)               # S = F F^T
    reset = ca.logic_or(ca.logic_not(healthy), ca.logic_not(definite))
    factor = [[select(definite, entry, float(i == j)) for j, entry in enumerate(row)]
              for i, row in enumerate(factor)]
    mask = select(definite, mask, 0)
    scaled = _forward_substitution(factor, rows.T * ca.repmat(mask.T, 18, 1))   # U = P C^T F^-T
    measurement = ca.vertcat(position_body, omega)
    innovation = mask * (measurement - output @ x)
    x = x + scaled @ _forward_substitution(factor, innovation.T).T   # K = U F^-1
    p = symmetric_from_lower(select(definite, lower_entries(p - scaled @ scaled.T),   # P - K C P
                           lower_entries(ca.DM(observer.initial_covariance))))

    v, b_l, g, b_omega = x[3:6], x[6:9], x[9:12], x[15:18]
    v_dot = u[:3] - b_l - g - skew(omega) @ v
    alpha = u[3:] + b_omega

    turn, shear, input_gain, gyro_gain, rotation = transition_blocks(omega, x, h)
    x_next = turn @ (shear @ x) + input_gain @ u
    sheared = symmetric_from_lower(lower_entries(shear @ p @ shear.T))
    p_next = (turn @ sheared @ turn.T
              + input_gain @ input_covariance @ input_gain.T
              + observer.noise.gyro ** 2 * (gyro_gain @ gyro_gain.T)
              + ca.diag(ca.DM(observer.bias_walk)))
    return x, v_dot, alpha, x_next, p_next, rotation, reset


def allocation_expressions(thrusters, tau, previous_angle):
    """The allocation of ``aff.models.vessel.thrusters.PseudoInverseAllocation`` as expressions.

    Returns (thrust, angle).
    """
    b, owners = configuration_matrix(thrusters)
    owners = np.array(owners)
    n, columns = len(thrusters), b.shape[1]
    weights = np.array([t.max_thrust ** 2 for t in thrusters])       # W^-1 per thruster
    limits = np.array([t.max_thrust for t in thrusters])
    scale = allocation_scale(thrusters)
    b_sx = ca.DM(b)
    forces, remaining = ca.SX.zeros(columns), tau
    tolerance = 1e-12 * (1.0 + ca.mmax(ca.fabs(tau)))
    free = [ca.SX(1)] * n
    done = ca.SX(0)
    root = np.sqrt(scale)
    for _ in range(n):
        column_gain = ca.vertcat(*[free[i] * weights[i] for i in owners])    # W^-1 diag(free)
        weighted = b_sx * ca.repmat(column_gain.T, 3, 1)
        matrix = weighted @ b_sx.T
        scaled = matrix / ca.DM(np.outer(root, root))
        spans = ca.det(scaled) >= SPAN_TOLERANCE * (ca.trace(scaled) / 3.0) ** 3
        go = ca.logic_and(ca.logic_not(done), spans)
        direction = weighted.T @ _solve3(select(go, matrix, ca.DM.eye(3)), remaining)
        step = ca.SX(1)
        for i in range(n):
            own = np.flatnonzero(owners == i)
            start, move = forces[own], direction[own]
            a, half_b = ca.dot(move, move), ca.dot(start, move)
            c = ca.dot(start, start) - limits[i] ** 2
            root_ = (-2 * half_b + ca.sqrt(ca.fmax(4 * half_b ** 2 - 4 * a * c, 0))) \
                / select(a <= 0, 1, 2 * a)
            largest = select(a <= 0, 1, ca.fmin(1, ca.fmax(0, root_)))
            step = select(free[i], ca.fmin(step, largest), step)
        forces = select(go, forces + step * direction, forces)
        remaining = select(go, remaining - step * (b_sx @ direction), remaining)
        finished = ca.logic_or(step >= 1, ca.mmax(ca.fabs(remaining)) <= tolerance)
        freezing = ca.logic_and(go, ca.logic_not(finished))
        for i in range(n):
            own = np.flatnonzero(owners == i)
            saturated = ca.norm_2(forces[own]) >= limits[i] * (1 - 1e-9)
            free[i] = select(ca.logic_and(freezing, saturated), 0, free[i])
        nothing_free = ca.logic_not(functools.reduce(ca.logic_or, free))
        done = ca.logic_or(ca.logic_or(done, ca.logic_not(spans)),
                           ca.logic_or(ca.logic_and(go, finished), nothing_free))
    thrust, angle, position = [], [], 0
    for i, thruster in enumerate(thrusters):
        if thruster.azimuth:
            fx, fy = forces[position], forces[position + 1]
            magnitude = ca.sqrt(fx ** 2 + fy ** 2)
            thrust.append(magnitude)
            angle.append(select(magnitude > 1e-9 * thruster.max_thrust, ca.atan2(fy, fx),
                                 previous_angle[i]))
            position += 2
        else:
            thrust.append(forces[position])
            angle.append(ca.SX(thruster.angle))
            position += 1
    return ca.vertcat(*thrust), ca.vertcat(*angle)


def _rotation(heading):
    return ca.SX(rotation_yaw(heading))


def _compass_inputs(heading, compasses):
    """Per compass slot: (the heading, 0 where it is not good; 1 if it is good): finite,
    within range and the slot connected."""
    good = [ca.logic_and(k < compasses, _good(heading[k], "heading")) for k in range(MAX_COMPASSES)]
    return [select(g, heading[k], 0) for k, g in enumerate(good)], good


def _aff_front_end(computer, state, accelerations, position, heading, rates, references,
                   compasses, gyros):
    """The observer front end: (state updates, eta, nu, nu_dot, nu_dot valid, status)."""
    front, new, status = computer.front_end, {}, ca.SX(0)
    h = front.observer.h
    headings, headings_good = _compass_inputs(heading, compasses)
    gyro, voted, gyros_used = _gyro_vote(front.gyro_vote, state, rates, gyros, new)
    gyro_checked, reacquired = _accept_gyro(state, gyro, voted, h, new)
    filtered, compasses_good, gyro_good = _heading_update(
        front.heading_filter, state, headings, headings_good, compasses,
        select(gyro_checked, gyro, 0), gyro_checked, new)
    good_count = sum(compasses_good)
    good_heading = sum(g * y for g, y in zip(compasses_good, headings)) / ca.fmax(good_count, 1)
    new["heading"] = select(good_count > 0, good_heading, select(
        new["heading_started"], filtered[0], state["heading"]))
    biased = filtered[2] ** 2 > front.heading_filter.gate * new["heading_P"][5]
    new["gyro"] = select(gyro_good, ca.vertcat(gyro[0:2], gyro[2] - select(
        biased, filtered[2], 0)), ca.vertcat(state["gyro"][0:2], filtered[1]))
    monitored, u, config, out = monitor_step(front.monitor, state, accelerations, new["gyro"])
    new.update(monitored)
    readings_good = config >= 0
    covariance = ca.DM(front.input_covariances[0])
    for k in range(1, len(front.input_covariances)):
        covariance = select(config == k, ca.DM(front.input_covariances[k]), covariance)
    rotation = _rotation(new["heading"])
    used, references_good, fixes, origin, x = _accept_fixes(front, state, position, references,
                                                            rotation, new)
    count = sum(used)
    position_good = count > 0
    fused = sum(u_k * fix for u_k, fix in zip(used, fixes)) / ca.fmax(count, 1)
    x = ca.vertcat(x[0:12], select(reacquired, gyro, x[12:15]), x[15:])         # the reading
    x_updated, v_dot, alpha, x_next, p_next, turn, reset = observer_step(
        front, x, symmetric_from_lower(state["P"]), u, covariance,
        rotation.T @ ca.vertcat(select(position_good, fused - origin, 0), 0),
        new["gyro"], position_good, gyro_good, ca.fmax(count, 1))
    status += (STATUS["accelerometers"] * (1 - readings_good) + STATUS["heading"] * (
        good_count == 0) + STATUS["gyro"] * ca.logic_or(
            1 - gyro_good, ca.logic_and(gyro_good, biased)) + STATUS["position"] * (
        1 - functools.reduce(ca.logic_or, references_good)) + STATUS["observer"] * reset
        + sum(accelerometer_bit(i) * left_out for i, left_out in enumerate(out))
        + sum(reference_bit(k) * ca.logic_and(k < references, 1 - g_k)
              for k, g_k in enumerate(references_good))
        + sum(compass_bit(k) * ca.logic_and(k < compasses, 1 - g_k)
              for k, g_k in enumerate(compasses_good))
        + sum(gyro_bit(k) * ca.logic_and(k < gyros, 1 - u_k) for k, u_k in enumerate(gyros_used)))
    planar = (rotation @ x_updated[0:3])[0:2]
    rebase = ca.norm_2(planar) > REBASE_DISTANCE                    # p_v moved on by Q
    x_next[0:3] = x_next[0:3] - select(rebase, turn @ rotation.T @ ca.vertcat(planar, 0), 0)
    new["origin"] = select(rebase, origin + planar, origin)
    here = new["origin"] + select(rebase, 0, planar)
    new["x"], new["P"] = x_next, lower_entries(p_next)
    _heading_predict(front.heading_filter, new, alpha[2], covariance[5, 5])
    eta = ca.vertcat(here, new["heading"])
    nu = ca.vertcat(x_updated[3:5], new["gyro"][2])
    new["nu_dot"] = select(readings_good, ca.vertcat(v_dot[0:2], alpha[2]), 0)
    new["nu_dot_valid"] = readings_good
    return new, eta, nu, state["nu_dot"], state["nu_dot_valid"], status


def _heading_update(heading_filter, state, headings, headings_good, compasses, gyro, gyro_good,
                    new):
    """HeadingFilter.update: (x after the updates, each compass slot good, gyro used); the
    filter's and its gates' new state go into ``new`` (the covariance as its lower
    triangle)."""
    h = heading_filter.h
    x, p, good = _compass_updates(heading_filter, state, headings, headings_good, compasses,
                                  new)
    gyro_fresh, new["gyro_gate_previous"], new["gyro_gate_stale"], gyro_frozen = gate_fresh(
        state["gyro_gate_previous"], state["gyro_gate_stale"], gyro, gyro_good, h,
        heading_filter.gyro.stale_time)
    excluded, healthy = state["gyro_gate_excluded"], state["gyro_healthy_bias"]
    measured = gyro[2] - select(excluded, healthy - x[2], 0)
    x, p, gyro_used, new["gyro_gate_wild"], new["gyro_gate_excluded"], new[
        "gyro_gate_agreeing"] = _heading_take(
        heading_filter, x, p, ca.DM([0.0, 1.0, 1.0]), measured, heading_filter.gyro_noise, state,
        "gyro_gate", gyro_fresh, gyro_frozen)
    returned = ca.logic_and(excluded, ca.logic_not(new["gyro_gate_excluded"]))
    x = ca.vertcat(x[0:2], select(returned, healthy, x[2]))
    biased = x[2] ** 2 > heading_filter.gate * p[2, 2]
    new["gyro_healthy_bias"] = select(ca.logic_and(gyro_used, ca.logic_not(biased)), x[2],
                                      healthy)
    new["heading_x"], new["heading_P"] = x, lower_entries(p)
    return x, good, gyro_used


def _compass_updates(heading_filter, state, headings, headings_good, compasses, new):
    """The compasses' part of HeadingFilter.update: (x, P, each slot good); their gates' and
    the filter's started flag go into ``new``."""
    h = heading_filter.h
    x = state["heading_x"]
    p = symmetric_from_lower(state["heading_P"], 3)
    started = state["heading_started"]
    variance = p[0, 0] + heading_filter.compass_noise
    used, good = [], []
    blocks = {key: [] for key in ("previous", "stale", "wild", "excluded", "agreeing", "used")}
    for k in range(MAX_COMPASSES):
        fresh, previous, stale, frozen = gate_fresh(
            state["compass_previous"][k], state["compass_stale"][k], headings[k],
            headings_good[k], h, heading_filter.compasses[0].stale_time)
        held = gate_held(fresh, stale)
        arrived = ca.logic_and(fresh, ca.logic_not(held))
        innovation = headings[k] - x[0]
        judged, wild, excluded, agreeing = gate_judge(
            state["compass_wild"][k], state["compass_excluded"][k], state["compass_agreeing"][k],
            ca.logic_and(arrived, started), innovation * innovation <= heading_filter.gate
            * variance, frozen, h, k < compasses, held)
        used.append(ca.logic_or(ca.logic_and(arrived, ca.logic_not(started)), judged))
        last = state["compass_used"][k]
        good.append(select(held, last, used[-1]))
        for key, value in zip(blocks, (previous, stale, wild, excluded, agreeing,
                                       select(arrived, used[-1], last))):
            blocks[key].append(value)
    new.update({f"compass_{key}": ca.vertcat(*values) for key, values in blocks.items()})
    count = sum(used)
    noise = heading_filter.compass_noise / ca.fmax(count, 1)
    heading = sum(u * y for u, y in zip(used, headings)) / ca.fmax(count, 1)
    corrected, updated = _heading_correct(x, p, ca.DM([1.0, 0.0, 0.0]), heading, noise)
    taken = ca.logic_and(started, count > 0)
    x, p = select(taken, corrected, x), select(taken, updated, p)
    first = ca.logic_and(count > 0, ca.logic_not(started))
    seeded = p * ca.DM([[0, 0, 0], [0, 1, 1], [0, 1, 1]])
    seeded[0, 0] = noise
    new["heading_started"] = ca.logic_or(started, count > 0)
    return select(first, ca.vertcat(heading, x[1:]), x), select(first, seeded, p), good


def _heading_take(heading_filter, x, p, row, measured, noise, state, gate, checked, frozen):
    """HeadingFilter._take: (x, P, used, the gate's wild, excluded and agreeing)."""
    innovation = measured - ca.dot(row, x)
    variance = ca.dot(row, p @ row) + noise
    used, wild, excluded, agreeing = gate_judge(
        state[f"{gate}_wild"], state[f"{gate}_excluded"], state[f"{gate}_agreeing"], checked,
        innovation * innovation <= heading_filter.gate * variance, frozen, heading_filter.h)
    corrected, updated = _heading_correct(x, p, row, measured, noise)
    return select(used, corrected, x), select(used, updated, p), used, wild, excluded, agreeing


def _heading_correct(x, p, row, measured, noise):
    """HeadingFilter._update: (x, P) after the scalar measurement row x + noise (variance)."""
    innovation = measured - ca.dot(row, x)
    shared = p @ row
    gain = shared / (ca.dot(row, shared) + noise)
    return x + gain * innovation, p - gain @ shared.T


def _heading_predict(heading_filter, new, alpha, alpha_variance):
    """HeadingFilter.predict on the filter's state in ``new``."""
    transition, given = ca.DM(heading_filter.transition), ca.DM(heading_filter.input)
    x = transition @ new["heading_x"] + given * alpha
    p = (transition @ symmetric_from_lower(new["heading_P"], 3) @ transition.T
         + alpha_variance * (given @ given.T))
    p[2, 2] = p[2, 2] + heading_filter.bias_walk
    new["heading_x"], new["heading_P"] = x, lower_entries(p)


def _gyro_vote(vote, state, rates, gyros, new):
    """GyroVote.vote: (the median of the gyros used, 0 if none was; 1 if any was; each slot
    used); the gates' new state goes into ``new``."""
    h = vote.h
    readings, candidates, frozen = [], [], []
    blocks = {key: [] for key in ("previous", "stale", "wild", "excluded", "agreeing")}
    for k in range(MAX_GYROS):
        raw = rates[3 * k:3 * k + 3]
        finite = all_finite(raw)
        in_range = ca.logic_and(ca.logic_and(k < gyros, finite),
                                ca.norm_2(select(finite, raw, 0)) * h <= vote.rate_range)
        readings.append(select(in_range, raw, 0))
        fresh, previous, stale, repeated = gate_fresh(
            state["gyro_vote_previous"][3 * k:3 * k + 3], state["gyro_vote_stale"][k],
            readings[-1], in_range, h, vote.gates[0].stale_time)
        candidates.append(fresh)
        frozen.append(repeated)
        blocks["previous"].append(previous)
        blocks["stale"].append(stale)
    excluded = state["gyro_vote_excluded"]
    trusted = [ca.logic_and(c, ca.logic_not(excluded[k])) for k, c in enumerate(candidates)]
    any_trusted = functools.reduce(ca.logic_or, trusted)
    pool = [select(any_trusted, t, c) for t, c in zip(trusted, candidates)]
    median = ca.vertcat(*[_median_of_usable([r[axis] for r in readings], pool)
                          for axis in range(3)])
    used = []
    for k, reading in enumerate(readings):
        difference = reading - median
        judged, wild, out, agreeing = gate_judge(
            state["gyro_vote_wild"][k], excluded[k], state["gyro_vote_agreeing"][k],
            candidates[k], ca.dot(difference, difference) <= vote.gate, frozen[k], h, k < gyros)
        used.append(judged)
        for key, value in (("wild", wild), ("excluded", out), ("agreeing", agreeing)):
            blocks[key].append(value)
    new.update({f"gyro_vote_{key}": ca.vertcat(*values) for key, values in blocks.items()})
    rate = ca.vertcat(*[_median_of_usable([r[axis] for r in readings], used)
                        for axis in range(3)])
    return rate, functools.reduce(ca.logic_or, used), used


def _accept_gyro(state, gyro, voted, h, new):
    """ObserverFrontEnd._accept_gyro of the voted rate (``voted`` is 1 if there is one):
    (reading used, rate estimate restarts at it).

    The count of gated readings goes into ``new``.
    """
    finite = ca.logic_and(voted, all_finite(gyro))
    in_range = ca.logic_and(finite, ca.norm_2(select(finite, gyro, 0)) * h <= GYRO_RANGE)
    close = all_within(select(finite, gyro, 0) - state["x"][12:15], GYRO_GATE)
    far = ca.logic_and(in_range, ca.logic_not(close))
    rejected = ca.logic_and(far, state["gyro_jumps"] < GYRO_REACQUIRE)
    new["gyro_jumps"] = select(rejected, state["gyro_jumps"] + 1,
                                select(in_range, 0, state["gyro_jumps"]))
    return ca.logic_and(in_range, ca.logic_not(rejected)), ca.logic_and(far, ca.logic_not(rejected))


def _reference_fresh(state, k, fix, in_range, h, new):
    """gate_fresh for reference slot k: (fresh, frozen); the slot's last fix and stale count
    are appended to ``new``."""
    fresh, previous, stale, frozen = gate_fresh(state["previous_fix"][2 * k:2 * k + 2],
                                                state["fix_stale"][k], fix, in_range, h)
    new.setdefault("previous_fix", []).append(previous)
    new.setdefault("fix_stale", []).append(stale)
    return fresh, frozen


def _accept_fixes(front, state, position, references, rotation, new):
    """ObserverFrontEnd._accept_fixes: (used per slot, good per slot, the fixes (finite: 0
    where lost), origin, observer state before the update). Slots at or past ``references``
    are left as they are."""
    h, observer = front.observer.h, front.observer
    started, origin, x = state["started"], state["origin"], state["x"]
    p_planar = rotation[0:2, :] @ symmetric_from_lower(state["P"])[0:3, 0:3] @ rotation[0:2, :].T
    covariance = p_planar + observer.noise.position ** 2 * ca.DM.eye(2)
    determinant = covariance[0, 0] * covariance[1, 1] - covariance[0, 1] ** 2
    used, good, fixes, wilds, excludeds, agreeings, lasts = [], [], [], [], [], [], []
    for k in range(MAX_REFERENCES):
        connected = k < references
        raw = position[2 * k:2 * k + 2]
        in_range = ca.logic_and(connected, _good(raw, "position"))
        fix = select(in_range, raw, 0)
        fixes.append(fix)
        fresh, frozen = _reference_fresh(state, k, fix, in_range, h, new)
        held = gate_held(fresh, new["fix_stale"][k])
        arrived = ca.logic_and(fresh, ca.logic_not(held))
        first = ca.logic_and(arrived, ca.logic_not(started))
        innovation = fix - origin - (rotation @ x[0:3])[0:2]
        nis = (covariance[1, 1] * innovation[0] ** 2 + covariance[0, 0] * innovation[1] ** 2
               - 2.0 * covariance[0, 1] * innovation[0] * innovation[1]) / determinant
        judged, wild, excluded, agreeing = gate_judge(
            state["fix_wild"][k], state["fix_excluded"][k], state["fix_agreeing"][k],
            ca.logic_and(arrived, started), nis <= front.position_gate, frozen, h, connected,
            held)
        used.append(ca.logic_or(first, judged))
        good.append(select(held, state["fix_used"][k], used[-1]))
        lasts.append(select(arrived, used[-1], state["fix_used"][k]))
        wilds.append(wild)
        excludeds.append(excluded)
        agreeings.append(agreeing)
        origin = select(first, fix, origin)             # the first fix of all: a new origin
        x = ca.vertcat(select(first, 0, x[0:3]), x[3:])
        started = ca.logic_or(started, arrived)
    new["previous_fix"] = ca.vertcat(*new["previous_fix"])
    new["fix_stale"] = ca.vertcat(*new["fix_stale"])
    new["fix_wild"], new["fix_excluded"] = ca.vertcat(*wilds), ca.vertcat(*excludeds)
    new["fix_agreeing"], new["started"] = ca.vertcat(*agreeings), started
    new["fix_used"] = ca.vertcat(*lasts)
    return used, good, fixes, origin, x


def _aff_controller(computer, state, eta, nu, nu_dot, nu_dot_valid, reference, feedback,
                    engaged):
    """Gamma - Delta and the filter update: (state updates, tau before the output guard)."""
    design, controller, new = computer.design, computer.controller, {}
    rejection = controller.rejection
    law = aff_law_function(design)
    filter_state = state[rejection.state_name]
    delta = rejection.delta(filter_state)
    paired = ca.logic_and(engaged, state["has_previous"])
    update = ca.logic_and(paired, nu_dot_valid)
    eps = (ca.DM(controller.mass) @ select(update, nu_dot, 0) - state["thrust_previous"]
           - state["rho"] - delta)
    fallback = rejection.fallback_step(filter_state, state["z2"], controller.fallback_gain,
                                       controller.dt)
    new[rejection.state_name] = select(
        update, rejection.step(filter_state, eps, state["z2"], controller.dt),
        select(paired, fallback, filter_state))
    delta = rejection.delta(new[rejection.state_name])
    gamma, rho, z2 = law(eta, nu, reference[0:3], reference[3:6], reference[6:9])
    new["rho"], new["z2"] = select(engaged, rho, 0), select(engaged, z2, 0)
    new["thrust_previous"] = select(engaged, feedback, 0)
    new["has_previous"] = engaged               # a pause forgets the sample to pair with
    return new, gamma - delta, delta


def _npid_controller(computer, state, position, heading, reference, feedback, engaged,
                     references, compasses):
    """The nPID front end and controller: (state updates, tau, status, estimate)."""
    design, controller, new = computer.design, computer.controller, {}
    h = computer.front_end.h
    fixes, usable = [], []
    for k in range(MAX_REFERENCES):
        raw = position[2 * k:2 * k + 2]
        in_range = ca.logic_and(k < references, _good(raw, "position"))
        fixes.append(select(in_range, raw, 0))
        usable.append(_reference_fresh(state, k, fixes[-1], in_range, h, new)[0])
    new["previous_fix"] = ca.vertcat(*new["previous_fix"])
    new["fix_stale"] = ca.vertcat(*new["fix_stale"])
    available = functools.reduce(ca.logic_or, usable)
    fix = ca.vertcat(*[_median_of_usable([f[axis] for f in fixes], usable) for axis in (0, 1)])
    status = sum(reference_bit(k) * ca.logic_and(k < references, ca.logic_not(
        usable[k])) for k in range(MAX_REFERENCES))
    status += sum(reference_bit(k) * ca.logic_and(usable[k], ca.mmax(ca.fabs(
        fixes[k] - fix)) > POSITION_GATE) for k in range(MAX_REFERENCES))
    position_good = _npid_accept_fix(state, fix, available, new)
    voted, heading_good, compass_status = _npid_vote_heading(state, heading, compasses, h, new)
    eta = ca.vertcat(select(position_good, fix, state["eta"][0:2]),
                     select(heading_good, voted, state["eta"][2]))
    status += (STATUS["position"] * (1 - position_good) + STATUS["heading"] * (1 - heading_good)
               + compass_status)
    new["eta"] = eta
    eta_hat = select(state["started"], state["eta_hat"], eta)
    step = npid_function(design, controller.dt)
    tau, eta_hat_next, nu_hat_next, b_hat_next, integral_next = step(
        eta_hat, state["nu_hat"], state["b_hat"], eta, feedback, reference[0:3], reference[3:6],
        state["integral"])
    for name, value in (("eta_hat", eta_hat_next), ("nu_hat", nu_hat_next),
                        ("b_hat", b_hat_next), ("integral", integral_next)):
        new[name] = select(engaged, value, 0)          # afresh at the next engagement
    new["started"] = engaged
    delta = _rotation(new["eta_hat"][2]).T @ new["b_hat"]
    estimate = ca.vertcat(new["eta_hat"], new["nu_hat"], delta)
    return new, tau, status, estimate


def _npid_vote_heading(state, heading, compasses, h, new):
    """PositionFrontEnd._vote_heading: (the median of the usable compasses, 1 if any is usable,
    the compasses' status bits); their last readings and stale counts go into ``new``."""
    headings, good = _compass_inputs(heading, compasses)
    usable, previous, stale = [], [], []
    for k in range(MAX_COMPASSES):
        fresh, last, count, _ = gate_fresh(state["compass_previous"][k], state["compass_stale"][k],
                                           headings[k], good[k], h)
        usable.append(fresh)
        previous.append(last)
        stale.append(count)
    new["compass_previous"], new["compass_stale"] = ca.vertcat(*previous), ca.vertcat(*stale)
    voted = _median_of_usable(headings, usable)
    status = sum(compass_bit(k) * ca.logic_and(k < compasses, ca.logic_not(usable[k]))
                 + compass_bit(k) * ca.logic_and(usable[k], ca.fabs(headings[k] - voted)
                                                 > HEADING_GATE) for k in range(MAX_COMPASSES))
    return voted, functools.reduce(ca.logic_or, usable), status


def _median_of_usable(values, usable):
    """numpy's median of the three ``values`` whose ``usable`` flag is 1 (one, two or all)."""
    a, b, c = values
    count = sum(usable)
    total = sum(u * v for u, v in zip(usable, values))
    middle = ca.fmax(ca.fmin(a, b), ca.fmin(ca.fmax(a, b), c))
    return select(count == 3, middle, select(count == 2, total / 2, total))


def _npid_accept_fix(state, fix, available, new):
    """PositionFrontEnd._accept_fix: 1 if the fix is used (state updates into ``new``)."""
    jump = fix - state["eta"][0:2]
    close = ca.mmax(ca.fabs(jump)) <= POSITION_GATE
    rejected = ca.logic_and(ca.logic_and(available, state["fixed"]), ca.logic_and(
        ca.logic_not(close), state["jumps"] < REACQUIRE_FIXES))
    new["fixed"] = ca.logic_or(state["fixed"], available)
    new["jumps"] = select(rejected, state["jumps"] + 1, select(available, 0, state["jumps"]))
    return ca.logic_and(available, ca.logic_not(rejected))


def step_function(design, sample_time, name="dp_step"):
    """One sample of the design's DP computer as a CasADi function (SX).

    Parameters
    ----------
    design : aff.design.design_file.Design
        A prop1/prop2 design with a [sensors] suite, or an npid design.
    sample_time : float
        h [s].
    name : str
        The function's name (the C entry point).

    Returns
    -------
    casadi.Function
        Inputs ``INPUTS`` and outputs ``OUTPUTS`` with the layouts of
        :func:`input_layout` and :func:`output_layout`.

    Raises
    ------
    ValueError
        If an AFF design names no accelerometer suite.
    """
    computer = reference_computer(design, sample_time)
    layout, inputs = state_layout(design), input_layout(design)
    sizes = {f.name: f.size for f in inputs.fields}      # the nPID reads no accelerometers
    symbols = {key: ca.SX.sym(key, sizes.get(key, 0)) for key in INPUTS}
    state = {f.name: symbols["state"][layout.slice(f.name)] for f in layout.fields}
    engaged = symbols["engaged"] > 0.5
    reference_good = _good(symbols["reference"], "reference")
    reference = select(reference_good, symbols["reference"], state["reference"])
    feedback_good = _good(symbols["thrust_feedback"], "thrust_feedback")
    feedback = select(feedback_good, symbols["thrust_feedback"], state["tau"])
    guards = engaged * (STATUS["reference"] * (1 - reference_good)
                        + STATUS["thrust_feedback"] * (1 - feedback_good))
    if not design.law_family.feedforward:
        new, tau, status, estimate = _npid_controller(
            computer, state, symbols["position"], symbols["heading"], reference, feedback,
            engaged, symbols["references"], symbols["compasses"])
    else:
        new, eta, nu, nu_dot, nu_dot_valid, status = _aff_front_end(
            computer, state, symbols["accelerations"], symbols["position"],
            symbols["heading"], symbols["gyro"], symbols["references"], symbols["compasses"],
            symbols["gyros"])
        control, tau, delta = _aff_controller(computer, state, eta, nu, nu_dot, nu_dot_valid,
                                              reference, feedback, engaged)
        new.update(control)
        estimate = ca.vertcat(eta, nu, delta)
    tau_good = all_finite(tau)
    status += guards + engaged * STATUS["output"] * (1 - tau_good)
    largest = ca.mmax(ca.fabs(select(tau_good, tau, 0)))
    tau = tau * select(largest > TAU_LIMIT, TAU_LIMIT / select(largest > 0, largest, 1), 1)
    tau = select(engaged, select(tau_good, tau, state["tau"]), 0)
    new["reference"] = select(engaged, reference, state["reference"])
    new["tau"] = tau
    thrusters = design.vessel.thrusters
    if thrusters:
        thrust, angle = allocation_expressions(thrusters, tau, state["angle"])
        new["angle"] = angle
    else:
        thrust, angle = ca.SX(0, 1), ca.SX(0, 1)
    state_next = ca.vertcat(*[new[f.name] for f in layout.fields])
    arguments = [symbols[n] for n in INPUTS]
    return ca.Function(name, arguments, [state_next, tau, thrust, angle, status, estimate],
                       list(INPUTS), list(OUTPUTS), FUNCTION_OPTIONS)


def reference_computer(design, sample_time, references=1, compasses=1, gyros=1):
    """The Python DP computer the step reproduces (``aff.design.dp.computer``), reading
    ``references`` position references, ``compasses`` compasses and (AFF) ``gyros`` gyros.

    Raises
    ------
    ValueError
        If an AFF design names no accelerometer suite.
    """
    if not design.law_family.feedforward:
        return DpComputer(design, sample_time,
                          PositionFrontEnd(references, sample_time, compasses))
    if design.suite is None:
        raise ValueError(f"{design.name}: the exported step needs the design's accelerometer "
                         "suite ([sensors] suite = ...)")
    return DpComputer(design, sample_time,
                      ObserverFrontEnd(design.suite.levers, sample_time, design.observer_noise,
                                       references, compasses, gyros))


def pack_state(computer):
    """The state vector of :func:`step_function` that a Python DP computer is in."""
    design = computer.design
    layout = state_layout(design)
    values = {"reference": computer.reference.ravel(), "tau": computer.tau,
              "angle": computer.angle}
    controller = computer.controller
    if not design.law_family.feedforward:
        started = controller.eta_hat is not None
        front = computer.front_end
        values.update(_reference_values(front.references))
        values.update(compass_previous=_padded([g.previous for g in front.compasses],
                                               MAX_COMPASSES),
                      compass_stale=_padded([g.stale for g in front.compasses], MAX_COMPASSES))
        values.update(eta=front.eta, fixed=[float(front.started)], jumps=[float(front.jumps)],
                      started=[float(started)],
                      eta_hat=controller.eta_hat if started else np.zeros(3),
                      nu_hat=controller.nu_hat, b_hat=controller.b_hat,
                      integral=controller.integral)
    else:
        front = computer.front_end
        valid = bool(np.all(np.isfinite(front.previous_nu_dot)))
        previous = controller.previous
        values.update(
            x=front.observer.x, P=front.observer.p[np.triu_indices(18)], origin=front.origin,
            started=[float(front.started)], **_reference_values(front.references),
            fix_used=_padded([g.used for g in front.references.gates], MAX_REFERENCES),
            **monitor_values(front.monitor), heading=[front.heading], gyro=front.gyro,
            **_heading_values(front.heading_filter),
            **_gate_values("gyro_vote", front.gyro_vote.gates, MAX_GYROS),
            gyro_jumps=[float(front.gyro_jumps)],
            nu_dot=front.previous_nu_dot if valid else np.zeros(3), nu_dot_valid=[float(valid)],
            rho=previous[0] if previous else np.zeros(3),
            z2=previous[1] if previous else np.zeros(3),
            thrust_previous=previous[2] if previous else np.zeros(3),
            has_previous=[float(previous is not None)])
        values[controller.rejection.state_name] = controller.filter_state
    return np.concatenate([np.asarray(values[f.name], dtype=float).ravel()
                           for f in layout.fields])


def _padded(values, size):
    """The values, flattened, with zeros up to ``size`` entries (the unused slots)."""
    values = np.asarray(values, dtype=float).ravel()
    return np.concatenate([values, np.zeros(size - values.size)])


def _reference_values(references):
    """The state blocks of the reference gates (``aff.design.dp.computer.References``), padded
    to MAX_REFERENCES."""
    gates = references.gates
    return {"previous_fix": _padded([g.previous for g in gates], 2 * MAX_REFERENCES),
            "fix_stale": _padded([g.stale for g in gates], MAX_REFERENCES),
            "fix_wild": _padded([g.wild for g in gates], MAX_REFERENCES),
            "fix_excluded": _padded([g.excluded for g in gates], MAX_REFERENCES),
            "fix_agreeing": _padded([g.agreeing for g in gates], MAX_REFERENCES)}


def _gate_values(name, gates, slots):
    """The state blocks of ``_gate_fields(name, ..., slots)`` for these gates, padded."""
    size = gates[0].previous.size
    return {f"{name}_previous": _padded([g.previous for g in gates], size * slots),
            f"{name}_stale": _padded([g.stale for g in gates], slots),
            f"{name}_wild": _padded([g.wild for g in gates], slots),
            f"{name}_excluded": _padded([g.excluded for g in gates], slots),
            f"{name}_agreeing": _padded([g.agreeing for g in gates], slots)}


def _heading_values(heading_filter):
    """The state blocks of ``aff.design.sensing.heading_filter.HeadingFilter`` and its gates."""
    return {"heading_x": heading_filter.x, "heading_P": heading_filter.p[np.triu_indices(3)],
            "heading_started": [float(heading_filter.started)],
            "gyro_healthy_bias": [heading_filter.healthy_bias],
            **_gate_values("compass", heading_filter.compasses, MAX_COMPASSES),
            "compass_used": _padded([g.used for g in heading_filter.compasses], MAX_COMPASSES),
            **_gate_values("gyro_gate", [heading_filter.gyro], 1)}
