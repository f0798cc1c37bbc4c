"""The workbench's figures, drawn with matplotlib's non-interactive Agg backend."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib import patches, pyplot  # noqa: E402

from aff.models.scalar.severity import SEVERITY_EVENTS  # noqa: E402
from aff.verify.simulation.metrics import max_abs  # noqa: E402

_LOAD_COLOUR = "lightskyblue"
_STYLES = {"direct": "-", "filtered": "--", "pid": ":"}
_COLOURS = {"direct_low_delta": "tab:blue", "direct_high_delta": "tab:purple",
            "filtered_high_mu": "tab:green", "filtered_low_mu": "tab:olive",
            "pid_low_ki": "tab:orange", "pid_high_ki": "tab:red"}


def _close_up_window(run):
    """The 20 s around the steepest load change: where the PID's u rings."""
    trajectory = run.trajectories[0]
    if run.source == "default":
        centre = SEVERITY_EVENTS[-2].start + 7.0
    else:
        slope = np.abs(np.gradient(trajectory.d[:, 0], trajectory.t))
        centre = trajectory.t[int(np.argmax(slope))] + 7.0
    low = max(trajectory.t[0], centre - 10.0)
    return low, min(trajectory.t[-1], low + 20.0)


def plot_scalar_example(run, path):
    """Figure 2 again: x for all six controllers and d on top; close-ups of u below.

    The bottom left shows the two PIDs, the bottom right the four AFF
    variants, over the same window around the steepest load change.

    Parameters
    ----------
    run : aff.verify.studies.scalar_example.ExampleRun
    path : str or Path
        Where to write the PNG.
    """
    figure = pyplot.figure(figsize=(11, 7.5), layout="constrained")
    grid = figure.add_gridspec(2, 2, height_ratios=(1.3, 1))
    top = figure.add_subplot(grid[0, :])
    t = run.trajectories[0].t
    d = run.trajectories[0].d[:, 0]
    load = top.twinx()
    load.plot(t, d, color=_LOAD_COLOUR, lw=3, alpha=0.6)
    load.set_ylabel("disturbance d [N]", color="steelblue")
    top.set_zorder(load.get_zorder() + 1)
    top.patch.set_visible(False)
    for variant, trajectory in zip(run.variants, run.trajectories):
        top.plot(t, trajectory.state[:, 0], _STYLES[variant.law], color=_COLOURS[variant.name],
                 label=variant.label, lw=1.4)
    x_range = 1.1 * max(float(max_abs(tr.state[:, 0])) for tr in run.trajectories)
    d_range = 1.1 * float(max_abs(d))
    top.set_ylim(-x_range or -1.0, x_range or 1.0)
    load.set_ylim(-d_range or -1.0, d_range or 1.0)
    top.set_ylabel("position x [m]")
    top.set_xlabel("time [s]")
    top.set_title("State under each controller (disturbance in light blue, right axis)")
    top.legend(ncol=3, fontsize=8, loc="upper left")
    top.grid(alpha=0.3)

    low, high = _close_up_window(run)
    window = (t[:-1] >= low) & (t[:-1] <= high)
    for column, laws in ((0, ("pid",)), (1, ("direct", "filtered"))):
        axes = figure.add_subplot(grid[1, column])
        axes.plot(t[:-1][window], -d[:-1][window], color=_LOAD_COLOUR, lw=3, alpha=0.6,
                  label="-d (ideal u)")
        for variant, trajectory in zip(run.variants, run.trajectories):
            if variant.law in laws:
                axes.plot(t[:-1][window], trajectory.u[window, 0], _STYLES[variant.law],
                          color=_COLOURS[variant.name], label=variant.label, lw=1.2)
        axes.set_xlabel("time [s]")
        axes.set_ylabel("control u [N]")
        axes.set_title("Close-up of u: PID" if column == 0 else "Close-up of u: AFF")
        axes.legend(fontsize=8)
        axes.grid(alpha=0.3)
    figure.savefig(path, dpi=110)
    pyplot.close(figure)


COINCIDENT = 0.03
"""Points closer than this fraction of a view's span, on both of its axes, share one label."""


def shared_labels(points, labels, first, second):
    """[(point, label)]: the points of one view, those that (nearly) coincide in it grouped.

    In a side view a port and a starboard sensor at the same x and z fall on
    one spot; their labels are joined ("starboard, port") instead of printed
    over each other. Points within ``COINCIDENT`` of the view's span of each
    other, on both axes, count as one spot.

    Parameters
    ----------
    points : (N, 3) array_like
    labels : sequence of str
    first, second : int
        The coordinates the view shows (0, 1 top view; 0, 2 side view).
    """
    points = np.asarray(points, dtype=float)
    span = max(np.ptp(points[:, first]), np.ptp(points[:, second]), 1e-9)
    groups = []
    for point, label in zip(points, labels):
        for spot, names in groups:
            if (abs(spot[first] - point[first]) <= COINCIDENT * span
                    and abs(spot[second] - point[second]) <= COINCIDENT * span):
                names.append(label)
                break
        else:
            groups.append((point, [label]))
    return [(point, ", ".join(names)) for point, names in groups]


def _annotate(view, points, labels, first, second):
    for point, label in shared_labels(points, labels, first, second):
        view.annotate(label, (point[first], point[second]), textcoords="offset points",
                      xytext=(5, 5), fontsize=8)


def _body_views(draw, top_title):
    """A top and a side view in body axes; ``draw(view, first, second)`` fills each.

    x forward to the right; the top view has y (starboard) pointing down the
    page, the side view z (down) pointing down; CO is marked.
    """
    figure, axes = pyplot.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    for view, (second, label) in zip(axes, ((1, "y (starboard) [m]"), (2, "z (down) [m]"))):
        draw(view, 0, second)
        view.scatter([0.0], [0.0], marker="+", s=120, color="tab:red", zorder=4, label="CO")
        view.set_xlabel("x (forward) [m]")
        view.set_ylabel(label)
        view.invert_yaxis()
        view.set_aspect("equal", adjustable="datalim")
        view.grid(alpha=0.3)
        view.legend(loc="best", fontsize=8)
    axes[0].set_title(top_title)
    axes[1].set_title("side view (from starboard)")
    return figure


def plot_suite(report, path):
    """Top and side views of a sensor suite relative to CO.

    Body axes as on board: x forward to the right; the top view has y
    (starboard) pointing down the page, the side view z (down) pointing down.

    Parameters
    ----------
    report : dict
        A :func:`aff.verify.reports.suite_report` document.
    path : str or Path
        Where to write the PNG.
    """
    names = [sensor["name"] for sensor in report["sensors"]]
    levers = np.array([sensor["position"] for sensor in report["sensors"]], dtype=float)

    def draw(view, first, second):
        for i in range(len(levers)):
            for j in range(i + 1, len(levers)):
                view.plot(levers[[i, j], first], levers[[i, j], second], color="0.8", lw=0.8,
                          zorder=1)
        view.scatter(levers[:, first], levers[:, second], s=45, color="tab:blue", zorder=3)
        _annotate(view, levers, names, first, second)

    figure = _body_views(draw, "top view")
    state = ("SINGULAR: " + report["reason"]) if report["singular"] else (
        f"condition number {report['condition_number']:.3g}, "
        f"volume {report['enclosed_volume']:.3g} m³")
    figure.suptitle(f"sensor suite {report['suite']}: {state}", fontsize=10)
    figure.savefig(path, dpi=110)
    pyplot.close(figure)


_RUN_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:orange")


def plot_vessel_runs(runs, path, title):
    """Errors of one or more closed-loop runs, each controller's Delta against d, and thrust.

    Per axis (rows): x and y position error [m] and heading error [deg]
    (left); the true load d (grey) and each controller's estimate Delta (for
    the nPID, its observer bias R^T b_hat), as Figure 10 shows (middle); the
    thrust tau each controller commanded (right).

    Parameters
    ----------
    runs : dict
        Label -> aff.verify.simulation.vessel.VesselRun, sharing a time grid.
    path : str or Path
        Where to write the figure.
    title : str
    """
    figure, axes = pyplot.subplots(3, 3, figsize=(16, 8.5), sharex=True, layout="constrained")
    first = next(iter(runs.values()))
    for row, (name, unit) in enumerate((("surge X", "N"), ("sway Y", "N"), ("yaw N", "N m"))):
        axes[row, 1].plot(first.t, first.d[:, row], color="0.6", lw=2.5, label="true load d")
        axes[row, 1].set_ylabel(f"{name} [{unit}]")
        axes[row, 2].set_ylabel(f"commanded {name} [{unit}]")
    for colour, (label, run) in zip(_RUN_COLOURS, runs.items()):
        error = run.eta - run.eta_d
        heading = np.degrees(np.angle(np.exp(1j * error[:, 2])))
        for row, values in enumerate((error[:, 0], error[:, 1], heading)):
            axes[row, 0].plot(run.t, values, color=colour, lw=1.0, label=label)
        for row in range(3):
            axes[row, 1].plot(run.t[:-1], run.delta[:, row], color=colour, lw=1.0,
                              label=f"{label}: estimate")
            axes[row, 2].plot(run.t[:-1], run.tau_command[:, row], color=colour, lw=0.8,
                              label=label)
    _finish_error_and_load_columns(figure, axes, ("tracking errors (NED)",
                                                  "disturbance and its estimate (body frame)",
                                                  "commanded thrust tau (body frame)"),
                                   title, path)


def plot_placement(report, regions, path):
    """Top and side views of an optimised placement, its region boxes and the baseline.

    Parameters
    ----------
    report : dict
        A :func:`aff.verify.reports.placement_report` document.
    regions : (lower, upper)
        The (N, 3) region corners of the problem [m]; each distinct box is drawn.
    path : str or Path
        Where to write the PNG.
    """
    levers = np.asarray(report["positions"], dtype=float)
    boxes = sorted({(tuple(low), tuple(high)) for low, high in zip(*regions)})
    baseline = report["baseline"]

    def draw(view, first, second):
        for low, high in boxes:
            view.add_patch(patches.Rectangle((low[first], low[second]), high[first] - low[first],
                                             high[second] - low[second], fill=False,
                                             edgecolor="0.4", linestyle="--", lw=1.0))
        view.scatter(levers[:, first], levers[:, second], s=50, color="tab:blue", zorder=3,
                     label=f"optimum ({report['criterion']})")
        _annotate(view, levers, [str(index + 1) for index in range(len(levers))], first,
                  second)
        if baseline:
            base = np.asarray(baseline["positions"], dtype=float)
            view.scatter(base[:, first], base[:, second], s=60, facecolors="none",
                         edgecolors="tab:orange", zorder=3, label=f"baseline {baseline['suite']}")

    figure = _body_views(draw, "top view (dashed: mounting regions)")
    figure.suptitle(f"placement {report['problem']}: criterion {report['criterion_value']:.4g}, "
                    f"condition number {report['condition_number']:.3g}", fontsize=10)
    figure.savefig(path, dpi=110)
    pyplot.close(figure)


def plot_load_estimate(series, title, path):
    """Figure 8's layout: position and heading (left), each load estimate against -tau_o (right).

    Parameters
    ----------
    series : dict
        From :func:`aff.verify.studies.log_estimate.estimate_report`: ``t``, ``delta``,
        ``thrust``, and optionally ``position`` (x, y, psi) and ``truth``.
    title : str
    path : str or Path
    """
    t, delta, thrust = series["t"], series["delta"], series["thrust"]
    figure, axes = pyplot.subplots(3, 2, figsize=(12, 7.5), sharex=True, layout="constrained")
    position = series["position"]
    for row, (label, scale) in enumerate((("x [m]", 1.0), ("y [m]", 1.0),
                                          ("psi [deg]", 180.0 / np.pi))):
        view = axes[row, 0]
        if position is not None:
            view.plot(t, scale * position[:, row], color="tab:blue", lw=0.9)
        else:
            view.text(0.5, 0.5, "no position in the log", ha="center", va="center",
                      transform=view.transAxes, color="0.5")
        view.set_ylabel(label)
        view.grid(alpha=0.3)
    for row, label in enumerate(("X [N]", "Y [N]", "N [N m]")):
        view = axes[row, 1]
        view.plot(t, -thrust[:, row], color="0.6", lw=0.7, label="-tau_o (actuation)")
        if series["truth"] is not None:
            view.plot(t, series["truth"][:, row], color="tab:green", lw=0.8, label="true load")
        view.plot(t, delta[:, row], color="tab:red", lw=1.0, label="Delta, eq. (68)")
        view.set_ylabel(label)
        view.grid(alpha=0.3)
    axes[0, 1].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)   # off the data
    _finish_time_columns(figure, axes, ("position and heading",
                                        "body-frame load estimate against the actuation"),
                         title, path)


def _finish_error_and_load_columns(figure, axes, column_titles, title, path):
    """Figure 10's layout: errors on the left, loads (and thrust) to the right; label, grid,
    legends, write."""
    for row, label in enumerate(("x error [m]", "y error [m]", "heading error [deg]")):
        axes[row, 0].set_ylabel(label)
    for axis in axes.ravel():
        axis.grid(alpha=0.3)
    for column in range(len(column_titles)):
        axes[0, column].legend(fontsize=8)
    _finish_time_columns(figure, axes, column_titles, title, path)


def _finish_time_columns(figure, axes, column_titles, title, path):
    """Label the time axes and the two columns of a 3 x 2 figure; write it to ``path``."""
    for column, column_title in enumerate(column_titles):
        axes[-1, column].set_xlabel("time [s]")
        axes[0, column].set_title(column_title)
    figure.suptitle(title, fontsize=11)
    figure.savefig(path, dpi=100)
    pyplot.close(figure)


def setpoint_steps(t, setpoint):
    """[(time a change of the setpoint starts, the value it goes to)]: one per slew or step;
    the value is None for a change still under way at the end.

    Parameters
    ----------
    t : (n,) array_like
        Times [s].
    setpoint : (n,) array_like
        The setpoint at those times; it is constant between its changes.
    """
    t, setpoint = np.asarray(t, dtype=float), np.asarray(setpoint, dtype=float)
    moving = np.abs(np.diff(setpoint)) > 1e-9
    starts = np.flatnonzero(moving & ~np.r_[False, moving[:-1]])
    ends = np.flatnonzero(moving & ~np.r_[moving[1:], False])
    return [(float(t[start]), float(setpoint[end + 1]) if end + 2 < len(setpoint) else None)
            for start, end in zip(starts, ends)]


def plot_ice_case_study(report, path, title):
    """Figure 10's panels from a case-study report, one seed, both designs, and their thrust.

    Per axis (rows X, Y, N): the position or heading error of AFF and the
    nPID (left); the ice load each design met on the same field, low-passed at
    the filter bandwidth mu (what Delta is judged against; AFF's also averaged
    over each series interval, faint), and AFF's Delta (middle); the thrust
    each design commanded (right). Dotted lines mark the heading setpoint's
    steps.

    Parameters
    ----------
    report : dict
        From ``aff.verify.studies.ice_case_study.run_case_study``; its ``series``.
    path : str or Path
    title : str
    """
    figure, axes = pyplot.subplots(3, 3, figsize=(16, 8.5), sharex=True, layout="constrained")
    series, mu = report["series"], report["filter_bandwidth"]
    axis_names = (("surge X", "N"), ("sway Y", "N"), ("yaw N", "N m"))
    for colour, label in zip(_RUN_COLOURS, ("aff", "npid")):
        run, design = series[label], report[label]["design"]
        t = np.array(run["t"])
        for row, key in enumerate(("x_error", "y_error", "heading_error")):
            axes[row, 0].plot(t, run[key], color=colour, lw=0.9, label=design)
        smooth, thrust = np.array(run["load_filtered"]), np.array(run["thrust"])
        for row in range(3):
            axes[row, 1].plot(t, smooth[:, row], color=colour, lw=1.3,
                              linestyle="-" if label == "aff" else "--",
                              label=f"ice load on {design}, low-passed at mu = {mu:g} 1/s")
            axes[row, 2].plot(t, thrust[:, row], color=colour, lw=0.8, label=design)
    aff = series["aff"]
    t, load, delta = np.array(aff["t"]), np.array(aff["load"]), np.array(aff["delta"])
    for row, (name, unit) in enumerate(axis_names):
        axes[row, 1].plot(t, load[:, row], color="0.8", lw=0.6, zorder=0,
                          label=f"ice load on {report['aff']['design']}")
        axes[row, 1].plot(t, delta[:, row], color="k", lw=0.8,
                          label=f"{report['aff']['design']}: Delta")
        axes[row, 1].set_ylabel(f"load {name} [{unit}]")
        axes[row, 2].set_ylabel(f"commanded {name} [{unit}]")
    for start, heading in setpoint_steps(t, aff["heading_setpoint"]):
        for view in axes.ravel():
            view.axvline(start, color="0.5", lw=0.8, linestyle=":")
        axes[2, 0].annotate("psi_d changes" if heading is None else f"psi_d to {heading:.0f} deg",
                            (start, 1.0),
                            xycoords=("data", "axes fraction"), xytext=(3, -12),
                            textcoords="offset points", fontsize=8, color="0.4")
    for view in axes.ravel():
        view.grid(alpha=0.3)
    for row, label in enumerate(("x error [m]", "y error [m]", "heading error [deg]")):
        axes[row, 0].set_ylabel(label)
    for column in range(3):
        axes[0, column].legend(fontsize=7)
    _finish_time_columns(figure, axes, ("position and heading error in the drifting frame",
                                        "ice load and AFF's estimate (body frame)",
                                        "commanded thrust tau (body frame)"), title, path)


def plot_single_failure_table(report, path):
    """One panel per fault kind: each sensor's largest position error against the footprint.

    Parameters
    ----------
    report : dict
        What ``aff.verify.studies.single_failure.run_single_failure_table`` returns.
    path : str or Path
        Where to write the PNG.

    Bars are green for a run within the footprint and red for one outside it
    in position or in heading (the title gives both limits; a run that
    diverged has no bar); a dot above a bar marks a fault the DP computer
    flagged. The dashed line is the footprint, the dotted one the fault-free
    run's largest error; the scale is logarithmic, as errors range from
    millimetres to metres.
    """
    kinds = list(dict.fromkeys(row["kind"] for row in report["runs"]))
    columns = min(4, len(kinds))
    figure, axes = pyplot.subplots(-(-len(kinds) // columns), columns, squeeze=False,
                                   figsize=(3.3 * columns, 3.0 * -(-len(kinds) // columns)),
                                   constrained_layout=True, sharey=True)
    limit, free = report["footprint"]["position"], report["fault_free"]["max_position_error"]
    for axis, kind in zip(axes.flat, kinds):
        rows = [row for row in report["runs"] if row["kind"] == kind]
        places = np.arange(len(rows))
        errors = np.array([row.get("max_position_error", np.nan) for row in rows])
        axis.bar(places, errors, color=["tab:green" if row["passed"] else "tab:red"
                                        for row in rows])
        flagged = [row.get("detected_at") is not None for row in rows]
        axis.scatter(places[flagged], 1.4 * errors[flagged], s=12, color="k", zorder=3)
        axis.axhline(limit, color="0.3", linestyle="--", lw=1.0, label="footprint")
        axis.axhline(free, color="0.5", linestyle=":", lw=1.0, label="fault-free")
        axis.set_yscale("log")
        axis.set_xticks(places, [row["sensor"].replace("accelerometer:", "acc ")
                                 for row in rows], rotation=45, ha="right", fontsize=7)
        axis.set_title(kind, fontsize=9)
    for axis in axes.flat[len(kinds):]:
        axis.axis("off")
    for axis in axes[:, 0]:
        axis.set_ylabel("largest position error [m]")
    axes[0, 0].legend(fontsize=7)
    figure.suptitle(f"single failures of {report['design']} ({report['backend']}): "
                    f"{report['passed']} of {len(report['runs'])} within "
                    f"{limit:.3g} m, {report['footprint']['heading']:.3g} deg", fontsize=10)
    figure.savefig(path, dpi=110)
    pyplot.close(figure)


_COST_LABELS = {"mean_abs_thrust": "mean |tau|, summed over X, Y, N [N, N m]",
                "thrust_variation_per_s": "thrust variation, summed over X, Y, N [N/s, N m/s]"}


def plot_campaign_fronts(summary, path):
    """Per scenario (rows) and thrust cost (columns): every design's median error against
    its median cost, the seed spread as bars, each family's Pareto front as a line.

    Parameters
    ----------
    summary : dict
        What ``aff.verify.studies.campaign.campaign_summary`` returns.
    path : str or Path
        Where to write the figure.

    Each point is one design (a grid or sample point) in one scenario; its
    bars span the smallest to the largest cost and error over the seeds. The
    front of a family joins, in order of cost, the designs no other design of
    the family beats in both cost and error; the error axis is logarithmic.
    """
    costs = list(summary["fronts"])
    scenarios = list(dict.fromkeys(entry["scenario"] for entry in summary["designs"]))
    families = list(dict.fromkeys(entry["family"] for entry in summary["designs"]))
    colours = {family: f"C{k % 10}" for k, family in enumerate(families)}
    figure, axes = pyplot.subplots(max(1, len(scenarios)), len(costs), squeeze=False,
                                   figsize=(5.2 * len(costs), 3.8 * max(1, len(scenarios))),
                                   constrained_layout=True)
    for row, scenario in enumerate(scenarios):
        for column, cost in enumerate(costs):
            axis = axes[row, column]
            for family in families:
                entries = [e for e in summary["designs"]
                           if e["scenario"] == scenario and e["family"] == family]
                x = np.array([e["medians"][cost] for e in entries])
                y = np.array([e["medians"]["rms_position_error"] for e in entries])
                x_spread = np.array([e["spread"][cost] for e in entries]).reshape(-1, 2)
                y_spread = np.array([e["spread"]["rms_position_error"]
                                     for e in entries]).reshape(-1, 2)
                axis.errorbar(x, y, xerr=np.abs(x_spread.T - x), yerr=np.abs(y_spread.T - y),
                              fmt="o", ms=4, color=colours[family], alpha=0.55, lw=0.8)
                front = summary["fronts"][cost][scenario].get(family, [])
                axis.plot([p["cost"] for p in front], [p["error"] for p in front], "-",
                          color=colours[family], lw=1.6, label=f"{family} front")
            axis.set_yscale("log")
            axis.set_xlabel(_COST_LABELS.get(cost, cost), fontsize=8)
            axis.set_ylabel("RMS position error [m]")
            axis.set_title(scenario, fontsize=9)
            axis.grid(True, which="both", lw=0.3)
    if families:
        axes[0, 0].legend(fontsize=8)
    else:
        axes[0, 0].text(0.5, 0.5, "no run succeeded", ha="center", transform=axes[0, 0].transAxes)
    figure.suptitle(f"campaign {summary['campaign']}: medians over the seeds, [min, max] "
                    "bars, Pareto fronts", fontsize=10)
    figure.savefig(path, dpi=110)
    pyplot.close(figure)
