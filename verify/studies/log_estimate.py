"""``aff estimate`` and ``aff make-log``: the open-loop load estimate of Section V-B on a log.

``synthetic_log`` makes a log with a known answer: the model-scale ADS held
by the nPID baseline (a conventional DP system, as in the DYPIC experiment)
in the default ice-like load, logged at 50 Hz with sensor errors (white
noise and a constant bias on the accelerations, gyro noise, noise on the
load-cell thrust), and the true load in ``d_x``, ``d_y``, ``d_n``.
``estimate_report`` runs eq. (68) on a log and, when the true load is in it,
reports the error per axis twice: against the load itself, and against the
load passed through the same first-order filter, which leaves out the lag
that mu sets and shows what the sensor errors cost.
"""

import math
from dataclasses import replace

import numpy as np

from aff.design.design_file import load_design
from aff.design.sensing.load_estimator import (open_loop_estimate,
                                               planar_bias_corrected_acceleration, yaw_acceleration)
from aff.models.vessel.dynamics import vessel_dynamics
from aff.verify.simulation.vessel import Scenario, simulate_design

AXES = ("x", "y", "n")


def synthetic_log(duration=120.0, seed=0, accelerometer_noise=0.01, accelerometer_bias=0.003,
                  gyro_noise=math.radians(0.05), thrust_noise=0.5):
    """A log of the ADS in a known ice-like load.

    SI units, in the columns of ``aff.models.sensors.motion_log``.

    Parameters
    ----------
    duration : float
        [s].
    seed : int
        Seeds the load and every sensor error.
    accelerometer_noise, accelerometer_bias : float
        Standard deviations of the white noise and of the constant bias of
        u' and v' [m/s^2].
    gyro_noise : float
        [rad/s].
    thrust_noise : float
        Load-cell noise on each thrust component [N, N m].
    """
    design = load_design("ads-npid")
    run = simulate_design(design, replace(Scenario(), duration=duration, seed=seed))
    dynamics = vessel_dynamics(design.vessel)
    acceleration = np.array([np.asarray(dynamics(eta, nu, tau, d)[1]).ravel() for eta, nu, tau, d
                             in zip(run.eta, run.nu, run.tau_applied, run.d)])
    rng = np.random.default_rng(seed + 100)
    n = len(run.t)
    linear = (acceleration[:, :2] + rng.normal(0.0, accelerometer_bias, 2)
              + rng.normal(0.0, accelerometer_noise, (n, 2)))
    return {"t": run.t, "u_dot": linear[:, 0], "v_dot": linear[:, 1],
            "r": run.nu[:, 2] + rng.normal(0.0, gyro_noise, n),
            "tau_x": run.tau_applied[:, 0] + rng.normal(0.0, thrust_noise, n),
            "tau_y": run.tau_applied[:, 1] + rng.normal(0.0, thrust_noise, n),
            "tau_n": run.tau_applied[:, 2] + rng.normal(0.0, thrust_noise, n),
            "x": run.eta[:, 0], "y": run.eta[:, 1], "psi": run.eta[:, 2],
            "d_x": run.d[:, 0], "d_y": run.d[:, 1], "d_n": run.d[:, 2]}


def log_inputs(log):
    """(acceleration (n, 3), thrust (n, 3), how u', v' were found) of a log.

    r' is differentiated from the gyro when not logged; u', v' are corrected
    for the accelerometer bias when the log holds the position and heading
    (and the gyro rate), else taken as logged.
    """
    linear = np.column_stack([log["u_dot"], log["v_dot"]] if "u_dot" in log
                             else [log["a_x"], log["a_y"]])
    yaw_rate = log.get("r")
    how = "as logged"
    if all(key in log for key in ("x", "y", "psi")) and yaw_rate is not None:
        linear = planar_bias_corrected_acceleration(
            log["t"], np.column_stack([log["x"], log["y"]]), log["psi"], yaw_rate, linear,
            specific_force="u_dot" not in log)
        how = "bias-corrected by the Kalman filter of (30a)-(30d) on the logged position"
    yaw = log["r_dot"] if "r_dot" in log else yaw_acceleration(log["t"], yaw_rate)
    return (np.column_stack([linear, yaw]),
            np.column_stack([log["tau_x"], log["tau_y"], log["tau_n"]]), how)


def estimate_report(log, vessel, mu, source):
    """Run eq. (68) on a log; the ``aff estimate`` document and the series for the plot."""
    acceleration, thrust, how = log_inputs(log)
    delta = open_loop_estimate(log["t"], acceleration, thrust, vessel.mass, mu)
    t = log["t"]
    report = {"log": source, "vessel": vessel.name, "mu": mu, "samples": int(len(t)),
              "duration": float(t[-1] - t[0]), "dropped_rows": list(log["dropped_rows"]),
              "yaw_acceleration": "logged" if "r_dot" in log else "differentiated gyro rate",
              "linear_acceleration": how,
              "mean_estimate": dict(zip(AXES, np.mean(delta, axis=0).tolist())),
              "mean_actuation": dict(zip(AXES, np.mean(thrust, axis=0).tolist())),
              "truth": None}
    series = {"t": t, "delta": delta, "thrust": thrust, "truth": None,
              "position": (np.column_stack([log["x"], log["y"], log["psi"]])
                           if all(k in log for k in ("x", "y", "psi")) else None)}
    if all(f"d_{axis}" in log for axis in AXES):
        truth = np.column_stack([log[f"d_{axis}"] for axis in AXES])
        filtered = open_loop_estimate(t, np.zeros_like(truth), -truth, np.eye(3), mu,
                                      initial=truth[0])
        settled = t >= t[0] + 5.0 / mu
        error = (delta - truth)[settled]
        sensor_error = (delta - filtered)[settled]
        report["truth"] = {
            "rms_error": dict(zip(AXES, np.sqrt(np.mean(error ** 2, axis=0)).tolist())),
            "rms_error_after_the_filter": dict(zip(AXES, np.sqrt(np.mean(
                sensor_error ** 2, axis=0)).tolist())),
            "rms_load": dict(zip(AXES, np.sqrt(np.mean(truth[settled] ** 2, axis=0)).tolist())),
            "correlation": dict(zip(AXES, [float(np.corrcoef(delta[settled, i],
                                                             truth[settled, i])[0, 1])
                                           for i in range(3)])),
            "settled_after": 5.0 / mu}
        series["truth"] = truth
    return report, series


def format_estimate_report(report):
    """Render an ``aff estimate`` document for a person."""
    lines = [f"open-loop load estimate (68) of {report['log']}: vessel {report['vessel']}, "
             f"mu = {report['mu']:g} 1/s, {report['samples']} samples over "
             f"{report['duration']:.4g} s; u', v' {report['linear_acceleration']}; r' from "
             f"the {report['yaw_acceleration']}"]
    if report["dropped_rows"]:
        lines.append(f"  gaps held across: {len(report['dropped_rows'])} rows dropped (lines "
                     f"{', '.join(map(str, report['dropped_rows'][:10]))}"
                     + (", ..." if len(report["dropped_rows"]) > 10 else "") + ")")
    mean, actuation = report["mean_estimate"], report["mean_actuation"]
    lines.append("  mean estimate " + ", ".join(f"{mean[a]:.4g}" for a in AXES)
                 + " against mean actuation (opposite sign) "
                 + ", ".join(f"{-actuation[a]:.4g}" for a in AXES) + " [N, N, N m]")
    truth = report["truth"]
    if truth:
        for axis, unit in zip(AXES, ("N", "N", "N m")):
            lines.append(f"  {axis}: RMS error {truth['rms_error'][axis]:.4g} {unit} "
                         f"({truth['rms_error_after_the_filter'][axis]:.4g} after the filter's "
                         f"lag; load RMS {truth['rms_load'][axis]:.4g}), correlation "
                         f"{truth['correlation'][axis]:.3f}")
    return "\n".join(lines)
