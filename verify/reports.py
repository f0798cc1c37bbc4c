"""Reports of the workbench's runs: the JSON documents and their text renderings."""

import math

import numpy as np

from aff.design.sensing.accelerometer_monitor import WINDOW_TIME, window_variance
from aff.design.sensing.geometry import UNIT_NOTE, assess_suite
from aff.design.sensing.observer_noise import ObserverNoise
from aff.design.sensing.placement import is_feasible, objective_value, random_placements
from aff.design.vessel.closed_loop import closed_loop_poles, fallback_matrix
from aff.design.vessel.rejection import fallback_gain
from aff.models.errors import GeometryError
from aff.models.sensors.accelerometers import QUANTITIES, QUANTITY_UNITS
from aff.models.sensors.parity import (DETECTION_PROBABILITY, FALSE_ALARMS_PER_HOUR,
                                       minimum_detectable_bias)
from aff.models.sensors.sampling import SAMPLE_TIME


def suite_report(suite):
    """The ``aff sensors check`` document for a :class:`aff.models.sensors.suites.SensorSuite`."""
    assessment = assess_suite(suite.levers)
    finite = not assessment.singular
    return {
        "suite": suite.name,
        "description": suite.description,
        "sensors": [{"name": s.name, "position": list(s.position)} for s in suite.sensors],
        "rank": assessment.rank,
        "singular": assessment.singular,
        "reason": assessment.reason,
        "singular_values": list(assessment.singular_values),
        "condition_number": assessment.condition_number if finite else None,
        "max_abs_eig_G_inv": assessment.max_abs_eig_G_inv,
        "abs_eig_G_inv": list(assessment.eig_abs_G_inv),
        "noise_gain": assessment.noise_gain,
        "noise_gain_units": assessment.noise_gain_units,
        "enclosed_volume": assessment.enclosed_volume,
        "length_unit": "m",
        "unit_note": UNIT_NOTE,
        "fault_detection": fault_detection_report(suite),
    }


def fault_detection_report(suite):
    """The smallest bias per sensor the DP computer's accelerometer monitor detects.

    Both tests of ``aff.design.sensing.accelerometer_monitor`` on the
    gyro-aided parity residual (``aff.models.sensors.parity``), at the
    observer's default accelerometer noise and the DP sample time:
    ``min_detectable_bias`` in one sample (a wild point), and
    ``min_detectable_step`` by the change-of-mean test once its
    ``window_time`` average has settled on the bias (a few window times).
    Entries are None for a sensor with a direction of bias no test can see,
    and the whole report is None for collinear sensors.
    """
    noise = ObserverNoise().accelerometer
    try:
        bias = minimum_detectable_bias(suite.levers, noise, SAMPLE_TIME)
        step = minimum_detectable_bias(suite.levers, noise, SAMPLE_TIME,
                                       variance=window_variance(SAMPLE_TIME))
    except GeometryError:
        return None

    def by_sensor(values):
        return {sensor.name: (float(b) if np.isfinite(b) else None)
                for sensor, b in zip(suite.sensors, values)}
    return {"min_detectable_bias": by_sensor(bias), "min_detectable_step": by_sensor(step),
            "window_time": WINDOW_TIME, "unit": "m/s^2", "noise": noise,
            "sample_time": SAMPLE_TIME, "false_alarms_per_hour": FALSE_ALARMS_PER_HOUR,
            "detection_probability": DETECTION_PROBABILITY,
            "parity_dimension": 3 * len(suite.sensors) - 6}


def format_suite_report(report):
    """Render a :func:`suite_report` document for a person."""
    lines = [f"suite {report['suite']}: {report['description'] or '(no description)'}",
             f"  sensors: {len(report['sensors'])}"]
    for sensor in report["sensors"]:
        x, y, z = sensor["position"]
        lines.append(f"    {sensor['name']:<20} l = ({x:8.3f}, {y:8.3f}, {z:8.3f}) m")
    lines.append(f"  rank of G(l_c): {report['rank']} of 12")
    lines.append(f"  enclosed volume: {report['enclosed_volume']:.4g} m^3")
    if report["singular"]:
        lines.append(f"  SINGULAR: {report['reason']}")
        return "\n".join(lines)
    sigma = ", ".join(f"{s:.4g}" for s in report["singular_values"])
    lines.append(f"  singular values: {sigma}")
    lines.append(f"  condition number: {report['condition_number']:.4g}")
    if report["max_abs_eig_G_inv"] is not None:
        verdict = "< 1" if report["max_abs_eig_G_inv"] < 1.0 else ">= 1"
        lines.append(f"  max |eig(G^-1)|: {report['max_abs_eig_G_inv']:.4g} ({verdict}; "
                     "the test of Section III-B)")
    else:
        lines.append("  max |eig(G^-1)|: n/a (G is not square for N > 4)")
    lines.append("  noise gain (std of the estimate per unit sensor noise std):")
    for name, gain in report["noise_gain"].items():
        lines.append(f"    {name:<8} {gain:10.4g} {report['noise_gain_units'][name]}")
    detection = report["fault_detection"]
    if detection is not None:
        lines.append(f"  smallest bias the accelerometer monitor detects (gyro-aided parity, "
                     f"{detection['parity_dimension']} dof; noise {detection['noise']:g} m/s^2, "
                     f"{detection['false_alarms_per_hour']:g} false alarms per hour at "
                     f"{1 / detection['sample_time']:g} Hz, detected with probability "
                     f"{detection['detection_probability']:g}):")
        settled = f"a step, once the {detection['window_time']:g} s window settles"
        lines.append(f"    {'sensor':<20} {'one sample':>12} {settled:>40}")
        for name, bias in detection["min_detectable_bias"].items():
            step = detection["min_detectable_step"][name]
            lines.append(f"    {name:<20} " + (f"{bias:>8.3g} m/s^2 {step:>34.3g} m/s^2"
                                               if bias is not None else
                                               "a direction no test can see"))
    lines.append(f"  note: {report['unit_note']}")
    return "\n".join(lines)


def format_example_summary(summary):
    """Render the ``aff example scalar`` document for a person."""
    lines = [f"motivating example, eq. (1): k = {summary['gains']}, "
             f"h = {summary['sample_time']} s, {summary['duration']:g} s on the "
             f"{summary['disturbance']['source']} disturbance",
             f"  {'variant':<20} {'RMS x [m]':>11} {'max|x| [m]':>11} {'TV(u) [N/s]':>12} "
             f"{'excess [N/s]':>13}"]
    for name, metrics in summary["variants"].items():
        lines.append(f"  {name:<20} {metrics['rms_x']:11.4g} {metrics['max_abs_x']:11.4g} "
                     f"{metrics['u_total_variation_per_s']:12.4g} "
                     f"{metrics['u_excess_variation_per_s']:13.4g}")
    pid = {name: summary["variants"][name] for name in ("pid_low_ki", "pid_high_ki")}
    lines.append("  PID integral gains k_i1 set by the least damping of the linearised loop: "
                 + ", ".join(f"{m['ki'][0]:.3g} (damping {m['damping_ratio']:g})"
                             for m in pid.values()))
    lines.append("  claims of Section I-A-3:")
    for claim in summary["conclusions"].values():
        mark = "holds" if claim["holds"] else "FAILS"
        lines.append(f"    [{mark}] {claim['statement']}")
    return "\n".join(lines)


def _matrix(value):
    return None if value is None else np.asarray(value, dtype=float).tolist()


def design_report(design):
    """The ``aff design`` document: derived gains, analytic ISS constants, poles at r = 0."""
    poles = closed_loop_poles(design)
    report = {
        "name": design.name, "description": design.description, "digest": design.digest,
        "law": design.law, "vessel": design.vessel.name, "vessel_source": design.vessel.source,
        "M": _matrix(design.vessel.mass), "D": _matrix(design.vessel.linear_damping),
        "K1": _matrix(design.k1), "K2": _matrix(design.k2),
        "rejection": design.rejection, "mu": design.mu, "r_max": design.r_max,
        "poles_r0": [{"re": float(p.real), "im": float(p.imag)} for p in poles],
        "slowest_pole_r0": float(poles[0].real),
    }
    if design.law_family.feedforward:
        fallback = np.linalg.eigvals(fallback_matrix(design))
        report["fallback"] = {
            "K_I": _matrix(fallback_gain(design.vessel.mass, design.k2)),
            "poles_r0": [{"re": float(p.real), "im": float(p.imag)}
                         for p in fallback[np.argsort(-fallback.real)]]}
    report.update(design.law_family.report(design))
    return report


def _format_matrix(name, matrix):
    rows = np.asarray(matrix)
    if np.count_nonzero(rows - np.diag(np.diag(rows))) == 0:
        return f"  {name} = diag({', '.join(f'{v:.4g}' for v in np.diag(rows))})"
    return f"  {name} = [" + "; ".join(", ".join(f"{v:.4g}" for v in row) for row in rows) + "]"


def _format_poles(poles):
    """Poles as text; an imaginary part below 1e-6 of the modulus (a double real pole's
    rounding) is left out."""
    return ", ".join(f"{p['re']:.3g}" + (f"{p['im']:+.3g}j"
                                         if abs(p["im"]) > 1e-6 * abs(complex(p["re"], p["im"]))
                                         else "") for p in poles)


def format_design_report(report):
    """Render a :func:`design_report` document for a person."""
    lines = [f"design {report['name']}: {report['description'] or '(no description)'}",
             f"  law {report['law']} on vessel {report['vessel']} ({report['vessel_source']})",
             _format_matrix("M", report["M"])]
    for key in ("C1", "C2", "K1", "K2", "Kp", "Kd", "Ki"):
        if report.get(key) is not None:
            lines.append(_format_matrix(key, report[key]))
    if report.get("kappa1") is not None:
        lines.append(f"  kappa1 = {report['kappa1']:g} 1/s")
    if report["rejection"]:
        lines.append(f"  rejection: {report['rejection']} filter, mu = {report['mu']:g} 1/s")
    if report["analytic"]:
        a = report["analytic"]
        lines.append(f"  analytic ISS constants (38): k = {a['k']:.4g}, lambda = {a['lambda']:.4g}"
                     f" 1/s, gamma = {a['gamma']:.4g} (|x~| per unit |eps|)")
    lines.append(f"  closed-loop poles at r = 0 [1/s]: {_format_poles(report['poles_r0'])}")
    if report.get("fallback"):
        lines.append(_format_matrix("K_I", report["fallback"]["K_I"])
                     + " (integral fallback without acceleration: Delta' = K_I z_2)")
        lines.append("  fallback poles at r = 0 [1/s]: "
                     f"{_format_poles(report['fallback']['poles_r0'])}")
    lines.append(f"  digest: {report['digest']}")
    return "\n".join(lines)


def format_run_report(report):
    """Render an ``aff simulate`` document for a person."""
    surge, sway, yaw = report["mean_abs_thrust"]
    estimation = report["rms_disturbance_estimation_error"]
    plant = report["plant"]
    differs = plant["mass_scale"] != [1.0] * 3 or plant["damping_scale"] != [1.0] * 3
    return "\n".join([
        f"simulation of {report['design']} ({report['law']}) on {report['scenario']}, "
        f"{report['duration']:g} s, seed {report['seed']}",
        *([f"  plant against the model: mass x{plant['mass_scale']}, damping "
           f"x{plant['damping_scale']}"] if differs else []),
        f"  position error: RMS {report['rms_position_error']:.4g} m, "
        f"max {report['max_position_error']:.4g} m",
        f"  heading error: RMS {report['rms_heading_error']:.4g} deg, "
        f"max {report['max_heading_error']:.4g} deg",
        f"  mean |tau|: {surge:.4g} N, {sway:.4g} N, {yaw:.4g} N m",
        f"  RMS of Delta - d: {estimation[0]:.4g} N, {estimation[1]:.4g} N, "
        f"{estimation[2]:.4g} N m",
        f"  speed: {report['real_time_factor']:.3g} x real time"]
        + ([f"  backend: generated C via ctypes (export {report['export_s']:.2g} s, "
            f"compile {report['compile_s']:.2g} s)"] if report.get("backend") == "c" else [])
        + ([f"  C against the Python reference: max_rel_difference "
            f"{report['max_rel_difference']:.3g}"] if "max_rel_difference" in report else [])
        + [f"  fault: {f['kind']} of {f['sensor']} at {f['start']:g} s: "
           + (f"flagged at {f['detected_at']:g} s"
              + (", the sensor named" if f["isolated"] else ", its group flagged")
              + f", excluded {f['excluded_for']:g} s" if f["detected_at"] is not None
              else "never flagged") for f in report.get("faults", [])]
        + ([f"  false alarms: {report['false_alarms']}"] if report.get("faults") else []))


def format_campaign_summary(summary):
    """Render an ``aff campaign`` summary for a person: medians [min, max] over the seeds per
    design, then each family's fronts."""
    lines = [f"campaign {summary['campaign']}: {summary['run_count']} runs, {summary['failed']} "
             f"failed; table {summary['table']}",
             "  design in scenario (family, seeds): RMS position error [m]; mean |tau| [N, N m]; "
             "thrust variation [N/s] (each summed over X, Y, N): median [min, max] over the seeds"]

    def spread(entry, name):
        low, high = entry["spread"].get(name, (math.nan, math.nan))
        return f"{entry['medians'].get(name, math.nan):.3g} [{low:.3g}, {high:.3g}]"

    for entry in summary["designs"]:
        lines.append(f"  {entry['design']} in {entry['scenario']} ({entry['family']}, "
                     f"{len(entry['seeds'])}): {spread(entry, 'rms_position_error')}; "
                     f"{spread(entry, 'mean_abs_thrust')}; "
                     f"{spread(entry, 'thrust_variation_per_s')}")
    for cost, scenarios in summary["fronts"].items():
        for scenario, families in scenarios.items():
            for family, front in families.items():
                lines.append(f"  front of {family} in {scenario}, ({cost}, error): " + "; ".join(
                    f"{point['design']} ({point['cost']:.3g}, {point['error']:.3g} m)"
                    for point in front))
    return "\n".join(lines)


def format_plant_export_report(report):
    """Render an ``aff export-plant`` report for a person."""
    return (f"exported the vessel {report['vessel']} of {report['design']} with its thrusters "
            f"as {report['name']} (h = {report['sample_time']:g} s, {report['substeps']} RK4 "
            f"steps a sample) in {report['export_s']:.2g} s, compiled in "
            f"{report['compile_s']:.2g} s\n  FMU (FMI 2.0 co-simulation): {report['fmu']}")


def format_export_report(report):
    """Render an ``aff export`` report for a person."""
    operations = report["operations"]
    lines = [f"exported {report['design']} as {report['name']} to {report['directory']} "
             f"(h = {report['sample_time']:g} s) in {report['export_s']:.2g} s",
             f"  one step: {operations['floating_point']} floating-point operations "
             f"({operations['instructions']} instructions)",
             f"  files: {', '.join(report['files'])}"]
    if report.get("certificate"):
        lines.append(f"  certificate: decay rate {report['certificate']['decay_rate']:.4g} 1/s")
    if "compile_s" in report:
        lines += [f"  compiled (-std=c99 -Wall -Wextra -Werror -pedantic) in "
                  f"{report['compile_s']:.2g} s: {report['library']}",
                  f"  {report['selftest']}"]
    if "fmu" in report:
        lines.append(f"  FMU (FMI 2.0 co-simulation): {report['fmu']}")
    return "\n".join(lines)


def format_comparison(comparison):
    """Render design -> metrics as a table for a person: the position error (RMS and largest),
    the largest sway and heading errors apart (a design can be better on the whole and worse on
    an axis), and the mean surge thrust."""
    lines = [f"  {'design':<10} {'RMS pos [m]':>12} {'max pos [m]':>12} {'max |y| [m]':>12} "
             f"{'max hdg [deg]':>14} {'mean |X| [N]':>13}"]
    for name, m in comparison.items():
        lines.append(f"  {name:<10} {m['rms_position_error']:12.4g} {m['max_position_error']:12.4g}"
                     f" {m['max_abs_y_error']:12.4g} {m['max_heading_error']:14.4g}"
                     f" {m['mean_abs_thrust'][0]:13.4g}")
    return "vessel, step and ice impacts:\n" + "\n".join(lines)


def format_system_certificate(document):
    """Render an ``aff certify-system`` document for a person."""
    lines = [f"certificate for {document['name']}: "
             + ("CERTIFIED" if document["certified"] else "NOT CERTIFIED")]
    if not document["certified"]:
        return "\n".join(lines + [f"  reason: {document['reason']}"])
    h = document["sample_time"]
    vertices = len(document["systems"]["user"]["A_vertices"])
    return "\n".join(lines + [
        f"  {vertices} vertices, " + (f"discrete time, h = {h:g} s" if h else "continuous time")
        + f"; solver {document['solver']}, status {document['status']}",
        f"  decay rate: {document['decay_rate']:.4g} 1/s",
        f"  ISS gain w -> y: {document['iss_gain']:.4g}; L2 gain {document['l2_gain']:.4g}",
        f"  re-check margins (scaled eigenvalues): P {document['min_eig_margin']['P']:.3g}, "
        f"LMI blocks {document['min_eig_margin']['lmi']:.3g}"])


def format_certificate(document):
    """Render an ``aff certify`` document for a person."""
    lines = [f"certificate for {document['design']}: "
             + ("CERTIFIED" if document["certified"] else "NOT CERTIFIED")]
    if not document["certified"]:
        lines.append(f"  reason: {document['reason']}")
        return "\n".join(lines)
    analytic, comparison = document["analytic"], document["comparison"]
    loop = ", ".join(part for part in (
        f"sampled at h = {document['sample_time']:g} s" if document.get("sample_time") else "",
        f"thrust lag {document['thrust_time_constant']:g} s"
        if document.get("with_actuators") else "") if part)
    box = document.get("uncertainty")
    if box:
        lags = box["thrust_time_constant"]
        lines.append(f"  for every plant of the box: mass +-{100 * box['mass']:g} %, damping "
                     f"+-{100 * box['damping']:g} %"
                     + (f", thrust lag {lags[0]:g} to {lags[1]:g} s" if lags else "")
                     + f" ({len(box['corners'])} corners; inside, the worst scaled eigenvalue "
                     f"{document['dense_check']['largest_scaled_eigenvalue']:.3g} on a grid "
                     f"of {document['dense_check']['plants']} plants)")
    lines += [
        f"  loop: {loop or 'continuous time, thrust as commanded'}; vertices r = "
        f"{', '.join(f'{r:g}' for r in document['yaw_rates'])} rad/s; "
        f"solver {document['solver']}, status {document['status']}",
        f"  decay rate: {document['decay_rate']:.4g} 1/s with the {document['rejection']} filter, "
        f"{document['decay_rate_nominal']:.4g} 1/s for (53); analytic lambda "
        f"{analytic['lambda']:.3g} 1/s ({comparison['decay_rate_ratio']:.3g} x better)",
        f"  ISS gain eps -> x~: {document['iss_gain']:.4g} "
        f"(analytic gamma {analytic['gamma']:.3g}, "
        f"{comparison['iss_gain_ratio']:.3g} x better); L2 gain "
        f"{document['l2_gain']:.4g}",
        f"  from d': ISS gain {document['iss_gain_d_dot']:.4g}, L2 gain "
        f"{document['l2_gain_d_dot']:.4g}",
        f"  re-check margins (scaled eigenvalues): P {document['min_eig_margin']['P']:.3g}, "
        f"LMI blocks {document['min_eig_margin']['lmi']:.3g}"]
    if document.get("dense_check") and not box:
        lines.append(f"  between the vertices: worst scaled eigenvalue "
                     f"{document['dense_check']['largest_scaled_eigenvalue']:.3g} over "
                     f"{document['dense_check']['yaw_rates']} frozen yaw rates")
    if document.get("out"):
        lines.append(f"  written to {document['out']}")
    return "\n".join(lines)


def _plain(value):
    """JSON-ready: arrays as lists, an infinite figure as None."""
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, (np.ndarray, list, tuple)):
        return [_plain(item) for item in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def tuning_report(design, result, certificate, simulation, sample_time):
    """The ``aff design --optimise`` document."""
    start, tuned = result["start"], result["tuned"]
    return _plain({
        "design": design.name, "digest": design.digest, "tuned_design": result["design"].name,
        "objective": "certified l2 gain from d' to eta~ of the loop sampled at h with the "
                     "thrust lag",
        "optimiser": "COBYLA (scipy.optimize)", "evaluations": result["evaluations"],
        "optimiser_message": result["message"], "sample_time": sample_time,
        "thrust_time_constant": design.thrust_time_constant,
        "limits": result["limits"],
        "start": start, "tuned": tuned,
        "improvement": start["l2_gain"] / tuned["l2_gain"],
        "certificate": {key: certificate.get(key) for key in
                        ("certified", "reason", "decay_rate", "iss_gain_d_dot", "l2_gain_d_dot",
                         "min_eig_margin", "max_gain_scale",
                         "stability_gain_scale")},
        "simulation": simulation,
    })


def _change(before, after, unit, lower=True):
    """'before -> after unit (+x %, better)': a figure of merit that moved, and which way."""
    if after == before:
        return f"{before:.4g} -> {after:.4g} {unit} (unchanged)"
    relative = f"{100.0 * (after - before) / before:+.1f} %" if before else "from 0"
    verdict = "better" if (after < before) == lower else "worse"
    return f"{before:.4g} -> {after:.4g} {unit} ({relative}, {verdict})"


def format_tuning_report(report):
    """Render an ``aff design --optimise`` document for a person."""
    start, tuned = report["start"], report["tuned"]
    lines = [f"tuning {report['design']} -> {report['tuned_design']}: {report['objective']} "
             f"(h = {report['sample_time']:g} s, T_t = {report['thrust_time_constant']:g} s); "
             f"{report['optimiser']}, {report['evaluations']} evaluations",
             "  parameter        start        tuned"]
    for name, value in start["parameters"].items():
        lines.append(f"  {name:<10} {value:12.5g} {tuned['parameters'][name]:12.5g}")
    limits = report["limits"]
    lines += [
        f"  certified l2 gain d' -> eta~: {start['l2_gain']:.4g} -> {tuned['l2_gain']:.4g} "
        f"({report['improvement']:.3g} x better)",
        f"  bandwidth: {start['bandwidth']:.3g} -> {tuned['bandwidth']:.3g} rad/s "
        f"(limit {limits['bandwidth']:.3g})",
        "  noise thrust RMS: " + ", ".join(f"{a:.3g} -> {b:.3g} (limit {c:.3g})" for a, b, c in
                                           zip(start["noise_thrust"], tuned["noise_thrust"],
                                               limits["noise_thrust"])) + " N, N, N m"]
    if "thrust" in limits:
        lines.append("  feedback thrust at the error range: " + ", ".join(
            f"{a:.3g} -> {b:.3g} (limit {c:.3g})" for a, b, c in
            zip(start["feedback_thrust"], tuned["feedback_thrust"], limits["thrust"])))
    decay = [figures["decay_rate"] for figures in (start, tuned)]
    if None not in decay:
        lines.append(f"  certified decay rate (vertices): {_change(*decay, '1/s', lower=False)}"
                     + (f" (limit {limits['decay_rate']:.3g})" if "decay_rate" in limits else ""))
    certificate = report["certificate"]
    lines.append("  certificate of the tuned design (sampled, thrust lag): " + (
        f"CERTIFIED, decay rate {certificate['decay_rate']:.3g} 1/s, l2 gain d' -> x~ "
        f"{certificate['l2_gain_d_dot']:.3g}" if certificate["certified"]
        else f"NOT CERTIFIED ({certificate['reason']})"))
    simulation = report["simulation"]
    if simulation:
        lines.append(f"  simulation, median over seeds {simulation['seeds']} (lower is better):")
        for key, value in simulation["start"].items():
            unit = "deg" if "heading" in key else "m"
            lines.append(f"    {key:<24} {_change(value, simulation['tuned'][key], unit)}")
        lines.append("  the simulation " + ("confirms" if simulation["confirms"]
                                            else "does NOT confirm")
                     + " the improvement of the RMS position error")
        if "max_heading_error" in limits:
            where = "within" if simulation["within_limits"] else "BEYOND"
            lines.append(f"  the peak heading error is {where} its limit of "
                         f"{limits['max_heading_error']:.3g} deg")
    if report.get("out"):
        lines.append(f"  tuned design written to {report['out']}")
    return "\n".join(lines)


RANDOM_PLACEMENTS = 1000
"""Random feasible placements an optimised placement must not be worse than."""


def _placement_figures(problem, levers):
    levers = np.asarray(levers, dtype=float)
    assessment = assess_suite(levers)
    return {"positions": levers.tolist(),
            "criterion_value": objective_value(problem, levers),
            "condition_number": assessment.condition_number,
            "noise_gain": assessment.noise_gain,
            "estimate_std": (None if assessment.noise_gain is None else
                             {name: problem.noise_std * gain
                              for name, gain in assessment.noise_gain.items()})}


def _improvement(criterion, baseline, optimum):
    """How much better the optimum is: the ratio of criteria (d-optimal: of ellipsoid volumes)."""
    if not (np.isfinite(baseline) and np.isfinite(optimum)):
        return None
    if criterion == "d-optimal":
        return float(np.exp((baseline - optimum) / 2.0))
    return baseline / optimum


def placement_report(placement, result, baseline=None):
    """The ``aff sensors place`` document, with the check against random placements.

    Parameters
    ----------
    placement : aff.design.sensing.placement_file.PlacementFile
    result : dict
        From ``aff.design.sensing.placement.optimise_placement``.
    baseline : aff.models.sensors.suites.SensorSuite, optional
    """
    problem = placement.problem
    rng = np.random.default_rng(problem.seed + 1)
    random_best = min(objective_value(problem, levers)
                      for levers in random_placements(problem, RANDOM_PLACEMENTS, rng))
    report = {"problem": placement.name, "sensors": problem.sensors,
              "criterion": problem.criterion, "fault_tolerant": problem.fault_tolerant,
              "noise_std": problem.noise_std, "min_spacing": problem.min_spacing,
              **_placement_figures(problem, result["positions"]),
              "noise_gain_units": {name: f"({unit})/(m/s^2)" if unit != "m/s^2"
                                   else "(m/s^2)/(m/s^2)"
                                   for name, unit in zip(QUANTITIES, QUANTITY_UNITS)},
              "starts": result["starts"], "solved": result["solved"],
              "random_placements": RANDOM_PLACEMENTS, "random_best": random_best,
              "baseline": None}
    report["beats_random"] = bool(report["criterion_value"] <= random_best)
    if baseline is not None:
        figures = _placement_figures(problem, baseline.levers)
        same_size = len(baseline.levers) == problem.sensors     # else no regions to compare
        report["baseline"] = {"suite": baseline.name, **figures,
                              "inside_regions": (is_feasible(problem, baseline.levers)
                                                 if same_size else None),
                              "improvement": _improvement(problem.criterion,
                                                          figures["criterion_value"],
                                                          report["criterion_value"])}
    return _plain(report)


def format_placement_report(report):
    """Render an ``aff sensors place`` document for a person."""
    kind = report["criterion"] + (", fault tolerant (worst over one sensor lost)"
                                  if report["fault_tolerant"] else "")
    lines = [f"placement {report['problem']}: {report['sensors']} accelerometers, {kind}",
             f"  IPOPT solved {report['solved']} of {report['starts']} starts"]
    for index, (x, y, z) in enumerate(report["positions"]):
        lines.append(f"    sensor {index + 1}: l = ({x:7.3f}, {y:7.3f}, {z:7.3f}) m")
    lines += [f"  criterion {report['criterion_value']:.6g}; condition number of G(l_c) "
              f"{report['condition_number']:.4g}",
              f"  best of {report['random_placements']} random feasible placements: "
              f"{report['random_best']:.6g} ("
              + ("not better than the optimum)" if report["beats_random"]
                 else "BETTER than the optimum: the solve failed)")]
    std = report["estimate_std"]
    lines.append("  estimate std at the sensor noise: " + ", ".join(
        f"{name} {std[name]:.3g}" for name in ("a_co_x", "a_co_y", "alpha_z")))
    baseline = report["baseline"]
    if baseline:
        improvement = baseline["improvement"]
        lines.append(f"  baseline {baseline['suite']}: criterion {baseline['criterion_value']:.6g},"
                     f" condition number {baseline['condition_number']:.4g}; the optimum is "
                     + (f"{improvement:.3g} x better" if improvement else "not comparable")
                     + {True: "", False: " (the baseline lies outside the regions or spacing)",
                        None: f" (the baseline has {len(baseline['positions'])} sensors, the "
                              f"problem {report['sensors']}: its regions do not apply)"}[
                         baseline["inside_regions"]])
    return "\n".join(lines)


_ICE_ROWS = (("RMS position error [m]", "rms_position_error", None),
             ("max position error [m]", "max_position_error", None),
             ("RMS heading error [deg]", "rms_heading_error", None),
             ("max heading error [deg]", "max_heading_error", None),
             ("mean |tau_X| [N]", "mean_abs_thrust", 0),
             ("mean |tau_Y| [N]", "mean_abs_thrust", 1),
             ("mean |tau_N| [N m]", "mean_abs_thrust", 2),
             ("mean ice load X [N]", "mean_ice_load", 0),
             ("RMS ice load X [N]", "rms_ice_load", 0),
             ("real time factor", "real_time_factor", None))


def format_ice_case_study(report):
    """Render an ``aff case-study ice`` report: medians [min, max] over seeds, and who wins."""
    def cell(design, key, index):
        median, (low, high) = design["median"][key], design["spread"][key]
        if index is not None:
            median, low, high = median[index], low[index], high[index]
        return f"{median:.4g} [{low:.3g}, {high:.3g}]"

    aff, npid, comparison = report["aff"], report["npid"], report["comparison"]
    seeds = comparison["seeds"]
    lines = [f"DP in ice (Section V-C): {aff['design']} against {npid['design']} on "
             f"{seeds} ice field{'s' * (seeds > 1)} (seeds {report['seeds'][0]}-"
             f"{report['seeds'][-1]}), {report['duration']:.0f} s each, "
             f"{'generated C' if report['backend'] == 'c' else 'Python'} DP computers",
             f"  {'median [min, max] over seeds':<26} {aff['design']:>28} {npid['design']:>28}"
             f"  AFF smaller"]
    for label, key, index in _ICE_ROWS:
        wins = comparison["aff_better"].get(key) if index is None else None
        lines.append(f"  {label:<26} {cell(aff, key, index):>28} {cell(npid, key, index):>28}"
                     + (f"  {wins}/{seeds}" if wins is not None else ""))
    lines.append(f"  AFF better on RMS and max position and max heading error together: "
                 f"{comparison['aff_better_on_all_three']}/{seeds} seeds; thrust "
                 f"(|tau_X| + |tau_Y|) AFF/nPID, median {comparison['thrust_ratio_median']:.3g}")
    for design, estimate in ((aff, "Delta"), (npid, "observer bias R^T b")):
        tracking = design["median"]["disturbance_tracking"]
        lines.append(f"  {design['design']}: {estimate} against the ice load low-passed at "
                     f"mu = {report['filter_bandwidth']:g} 1/s, median correlation X/Y/N "
                     + "/".join(f"{v:.2f}" for v in tracking["correlation"])
                     + ", RMS error " + "/".join(f"{v:.3g}" for v in tracking["rms_error"])
                     + " N, N, N m")
    hours = len(report["seeds"]) * report["duration"] / 3600.0
    lines.append(f"  false alarms (a status bit raised with no fault injected) in {hours:.2g} h "
                 f"of ice per design: {aff['design']} {aff['false_alarms']}, "
                 f"{npid['design']} {npid['false_alarms']}")
    where = (f"the workers of {report['scheduler']}" if report.get("scheduler") else
             f"{report['workers']} worker{'s' * (report['workers'] > 1)}")
    lines.append(f"  wall time {report['wall_s']:.0f} s on {where}")
    return "\n".join(lines)


def format_margins(report):
    """Text of ``aff certify --margins``: per parameter the largest relative error certified,
    and the largest for which every plant checked is stable."""
    loop = ", ".join(part for part in (
        "with its thrust lag" if report["with_actuators"] else "",
        f"sampled at h = {report['sample_time']:g} s" if report["sample_time"] else "")
        if part) or "continuous time"
    lines = [f"margins of {report['design']} ({loop}, to {100 * report['resolution']:.2g} %): "
             "the largest relative error of the plant, one factor for every DOF"]

    def add(entries, holds, figure, unit_name):
        for name in ("mass", "damping", "uniform"):
            entry = entries[name]
            label = "mass and damping" if name == "uniform" else name
            if entry["margin"] is None:
                lines.append(f"    {label:<17} none (the model itself fails)")
                continue
            beyond = (f"; {100 * entry['failed_at']:.3g} % does not" if entry["failed_at"]
                      is not None else " (the largest tried)")
            lines.append(f"    {label:<17} +-{100 * entry['margin']:.3g} % {holds} "
                         f"({unit_name} {entry[figure]:.4g} 1/s){beyond}")

    if report["certified"] is None:
        lines.append(f"  certified: none ({report['reason']})")
    else:
        lines.append(f"  certified ({report['certified']['certificates']} certificates):")
        add(report["certified"], "certifies", "decay_rate", "decay rate")
    rates = (f" at {report['stability_rates']} yaw rates" if report.get("stability_rates")
             else " at rest")
    lines.append(f"  stable (every one of {report['stability_grid']} plants of the box"
                 f"{rates}; not a certificate):")
    add(report["stability"], "is stable", "spectral_decay", "least decay")
    return "\n".join(lines)


def format_certificate_check(report, path):
    """Text of ``aff check-certificate``: the verdict on the file at ``path``, reasons, margins."""
    lines = [f"certificate {path}: {'VALID' if report['valid'] else 'INVALID'}"]
    lines += [f"  {reason}" for reason in report["reasons"]]
    margins = {key: value for key, value in report["margins"].items() if value is not None}
    if margins:
        lines.append("  smallest scaled margins: " + ", ".join(
            f"{label} {margins[key]:.3g}" for key, label in (("P", "P"), ("lmi", "LMI blocks"))
            if key in margins))
    return "\n".join(lines)


def format_bench_report(report):
    """Text of ``aff bench``: one line per figure, for the sections measured."""
    lines = []
    if "simulate_real_time_factor" in report:
        lines += [f"aff simulate {name}: {factor:.3g} simulated s per wall s (Python reference)"
                  for name, factor in report["simulate_real_time_factor"].items()]
        lines.append(f"AFF run / nPID run wall time: {report['aff_over_npid_cost']:.3g}")
    for solver, figures in report.get("certificate", {}).items():
        if figures["certified"]:
            lines.append(f"certificate with {solver}: one solve {figures['single_solve_s']:.3g} "
                         f"s, decay-rate search {figures['decay_search_s']:.3g} s, decay "
                         f"rate {figures['decay_rate']:.5g} 1/s, margin {figures['margin']:.2g}")
        else:
            lines.append(f"certificate with {solver}: refused ({figures['reason']})")
    for variant, figures in report.get("certificate_variants", {}).items():
        state = (f"decay rate {figures['decay_rate']:.3g} 1/s" if figures["certified"]
                 else "NOT certified")
        lines.append(f"aff certify ads-aff ({variant.replace('_', ' ')}): "
                     f"{figures['seconds']:.3g} s, {figures['solves']} solver calls, {state}")
    for variant, figures in report.get("box_certificate_variants", {}).items():
        state = (f"decay rate {figures['decay_rate']:.3g} 1/s" if figures["certified"]
                 else "NOT certified")
        lines.append(f"aff certify ads-aff over the box ({variant.replace('_', ' ')}): "
                     f"{figures['seconds']:.3g} s, {figures['solves']} solver calls, {state}; "
                     f"{report['box_over_model_time'][variant]:.3g} x the model's time")
    for variant, figures in report.get("refusal", {}).items():
        named = (f"names the gain scale {figures['max_gain_scale']:.3g}, which "
                 + ("certifies" if figures["named_scale_certifies"] else "does NOT certify")
                 if figures["max_gain_scale"] else "names no gain scale")
        lines.append(f"aff certify too-fast ({variant.replace('_', ' ')}): "
                     + ("certified" if figures["certified"] else "refused")
                     + f" in {figures['seconds']:.3g} s, {figures['solves']} solver calls; "
                     f"it {named}")
    for sensors, figures in report.get("placement", {}).items():
        lines.append(f"placement ads-hull, N = {sensors}: {figures['per_start_s']:.3g} s per "
                     f"IPOPT start, {figures['total_s']:.3g} s for {figures['starts']} starts")
    if "placement_6_over_4" in report:
        lines.append(f"placement N = 6 over N = 4: {report['placement_6_over_4']:.3g} x per start")
    if "observer_step_us" in report:
        lines.append(f"observer update: {report['observer_step_us']:.3g} us per step, "
                     f"{100.0 * report['observer_share_of_sample']:.2g} % of the sample time")
    if "c_loop_us" in report:
        lines.append(f"exported C step (observer + law + filter + allocation): "
                     f"{report['c_loop_us']:.3g} us from a C loop ({report['step_flops']} flops, "
                     f"{report['step_gflops_per_s']:.3g} GFLOP/s), {report['ctypes_us']:.3g} us "
                     f"via ctypes, {report['casadi_python_us']:.3g} us as a CasADi Function from "
                     f"Python ({report['casadi_python_over_c_loop']:.3g} x the C loop), "
                     f"{report['numpy_us']:.3g} us in numpy ({report['numpy_over_c_loop']:.3g} x)")
        lines.append(f"export {report['export_s']:.2g} s (CasADi code generation), compile "
                     f"{report['compile_s']:.2g} s ({report['compiler']})")
        lines += [f"aff simulate {name} --backend c: {factor:.3g} simulated s per wall s"
                  for name, factor in report["simulate_real_time_factor_c"].items()]
        ice = report["ice_tank"]
        lines.append(f"ice tank, ads-aff (generated C), {ice['simulated_s']:g} s: "
                     f"{ice['real_time_factor']:.3g} simulated s per wall s in ice, "
                     f"{ice['open_water_real_time_factor']:.3g} in open water "
                     f"({ice['ice_over_open_water_cost']:.3g} x: the contact engine at "
                     f"{ice['engine_rate_hz']:g} Hz); {ice['active_floes']} of {ice['floes']} "
                     f"floes active at the end, {ice['breaks']} breaks, {ice['rubble']} rubble")
    for command, seconds in report.get("startup_s", {}).items():
        lines.append(f"aff {command}: {seconds:.2g} s wall (a new interpreter)")
    if "optimise" in report:
        figures = report["optimise"]
        lines.append(f"aff design ads-aff --optimise --seeds 0: {figures['seconds']:.3g} s "
                     f"(tuning {figures['tune_s']:.3g} s, {figures['evaluations']} evaluations; "
                     f"certificate {figures['certify_s']:.3g} s; {figures['solves']} solver "
                     f"calls), " + ("certified" if figures["certified"] else "NOT certified"))
    if "campaign" in report:
        figures = report["campaign"]
        lines.append(f"aff campaign, {figures['runs']} runs of {figures['run_duration']:g} s: "
                     f"{figures['serial_s']:.3g} s here, {figures['one_worker_s']:.3g} s on one "
                     f"Dask worker, {figures['two_workers_s']:.3g} s on two (ratio "
                     f"{figures['two_over_one']:.3g}); the engine's overhead "
                     f"{figures['overhead_per_task_s']:.2g} s a run, "
                     f"{100 * figures['overhead_share']:.2g} % of a run's time")
    return "\n".join(lines)


def format_demo_summary(summary):
    """Text of ``aff demo``: what each stage of the pipeline found."""
    lines = []
    for name, report in summary["sensors"].items():
        state = "SINGULAR" if report["singular"] else (
            f"usable, condition number {report['condition_number']:.3g}")
        lines.append(f"sensor suite {name}: {state}")
    lines.append(format_example_summary(summary["scalar_example"]))
    lines.append(format_comparison(summary["vessel_comparison"]))
    for kind, figures in summary["certificate"].items():
        state = (f"certified, decay rate {figures['decay_rate']:.3g} 1/s, ISS gain "
                 f"{figures['iss_gain']:.3g}" if figures["certified"]
                 else f"not certified: {figures['reason']}")
        lines.append(f"certificate of ads-aff ({kind.replace('_', ' ')}): {state}")
    sil = summary["software_in_the_loop"]
    lines.append(f"C export {sil['name']}: {sil['operations']['floating_point']} flops per step, "
                 f"compiled in {sil['compile_s']:.2g} s; {sil['selftest']}")
    lines.append(f"software in the loop: C step against the Python run, max_rel_difference "
                 f"{sil['max_rel_difference']:.3g}")
    ice = summary["ice_case_study"]
    lines.append("DP in ice (generated C, short run, seed 0): " + "; ".join(
        f"{label} RMS position error {ice[label]['rms_position_error']:.3g} m, largest "
        f"{ice[label]['max_position_error']:.3g} m, largest heading error "
        f"{ice[label]['max_heading_error']:.3g} deg" for label in ("aff", "npid")))
    return "\n".join(lines)
