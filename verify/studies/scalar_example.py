"""The motivating example of Section I-A, Figure 2: AFF against PID on eq. (1).

Six sampled-data controllers hold x at x_d = 0 under the same disturbance:
direct AFF (4)+(7) with a short and a long delay, filtered AFF (4)+(13) with a
high and a low filter gain, and the PID baseline with a low and a high integral
gain, all with the nominal gains k = (2, 5) of the paper.

How the PID integral gains are chosen (k_i = (ki1, 0); the second entry would
only add proportional gain): the linearised PID loop has the characteristic
polynomial s^3 + k2 s^2 + k1 s + ki1. The low gain is the largest for which all
poles stay real (damping ratio 1: no oscillation at all). Past it the poles are
complex, but on the default load the ringing stays invisible in u down to a
damping ratio of about 0.2 (u varies no more than under strong AFF); the high
gain is where the least-damped pair reaches 0.1, the first round value at
which the integral action's oscillation shows plainly in u, as in Figure 2
(see ``aff.design.scalar.laws.pid_integral_gain``).
"""

from dataclasses import dataclass, field

import numpy as np

from aff.design.scalar.controllers import PID, DirectAFF, FilteredAFF, delay_in_samples
from aff.design.scalar.laws import pid_integral_gain
from aff.models.errors import ConfigError
from aff.models.scalar.disturbances import increasing_severity
from aff.models.scalar.plant import scalar_plant
from aff.models.scalar.severity import SEVERITY_DURATION, describe_profile
from aff.verify.simulation.metrics import max_abs, rms, total_variation_per_second
from aff.verify.simulation.sampled_data import simulate

GAINS = (2.0, 5.0)
"""Nominal gains k = (k1, k2) common to all variants, as in the paper."""

SAMPLE_TIME = 1e-3
"""Controller sample time h [s]; the plant is integrated by RK4 at the same step."""

DELAYS = {"low": 0.01, "high": 1.0}
"""Direct-AFF measurement delays delta [s]."""

FILTER_GAINS = {"high": 50.0, "low": 0.5}
"""Filtered-AFF gains mu [1/s]."""

PID_DAMPING = {"low": 1.0, "high": 0.1}
"""Least damping ratio of the linearised PID loop that fixes each integral gain."""

MIN_DURATION = 1.0
"""Shortest disturbance record the comparison accepts [s]."""

MAX_DURATION = 1800.0
"""Longest disturbance record the comparison accepts [s] (about 3 min of computing)."""

MAX_LOAD = 1000.0
"""Largest |d| accepted [N]: beyond it x' ~ 10 m/s and the cubic damping makes RK4 at h
stiff, and the comparison says nothing about AFF any more."""


@dataclass(frozen=True)
class Variant:
    """One of the six controllers of Figure 2."""

    name: str        # key in the JSON output
    label: str       # legend entry
    law: str         # "direct" | "filtered" | "pid"
    parameters: dict = field(default_factory=dict)

    def controller(self, dt):
        """A fresh sampled controller for this variant."""
        if self.law == "direct":
            return DirectAFF(GAINS, delay_in_samples(self.parameters["delta"], dt), dt)
        if self.law == "filtered":
            return FilteredAFF(GAINS, self.parameters["mu"], dt)
        return PID(GAINS, self.parameters["ki"], dt)


def figure2_variants():
    """The six variants, in the order the JSON and the legend list them."""
    ki_low = pid_integral_gain(GAINS, PID_DAMPING["low"])
    ki_high = pid_integral_gain(GAINS, PID_DAMPING["high"])
    return (
        Variant("direct_low_delta", f"direct AFF, δ = {DELAYS['low']} s", "direct",
                {"delta": DELAYS["low"]}),
        Variant("direct_high_delta", f"direct AFF, δ = {DELAYS['high']} s", "direct",
                {"delta": DELAYS["high"]}),
        Variant("filtered_high_mu", f"filtered AFF, μ = {FILTER_GAINS['high']:g}/s", "filtered",
                {"mu": FILTER_GAINS["high"]}),
        Variant("filtered_low_mu", f"filtered AFF, μ = {FILTER_GAINS['low']:g}/s", "filtered",
                {"mu": FILTER_GAINS["low"]}),
        Variant("pid_low_ki", f"PID, k_i = {ki_low:.3g}", "pid",
                {"ki": [ki_low, 0.0], "damping_ratio": PID_DAMPING["low"]}),
        Variant("pid_high_ki", f"PID, k_i = {ki_high:.3g}", "pid",
                {"ki": [ki_high, 0.0], "damping_ratio": PID_DAMPING["high"]}),
    )


@dataclass(frozen=True)
class ExampleRun:
    """The six trajectories and what they were run on."""

    variants: tuple
    trajectories: list
    source: str       # "default" or the CSV path
    duration: float   # [s]
    dt: float         # sample time [s]


def run_example(disturbance=None, source="default", dt=SAMPLE_TIME, progress=lambda line: None):
    """Simulate the six variants from rest on one disturbance.

    Parameters
    ----------
    disturbance : SampledDisturbance, optional
        A user's d(t); it sets the time span. The default profile
        :func:`aff.models.scalar.disturbances.increasing_severity` over
        :data:`aff.models.scalar.severity.SEVERITY_DURATION` when omitted.
    source : str
        How to name the disturbance in the report.
    dt : float
        Sample time [s].
    progress : callable, optional
        Told in one line what is being simulated, once the input is checked.

    Raises
    ------
    ConfigError
        If the user's disturbance spans less than :data:`MIN_DURATION`.
    """
    if disturbance is None:
        signal, start, duration = increasing_severity, 0.0, SEVERITY_DURATION
    else:
        signal = disturbance
        start, duration = disturbance.times[0], disturbance.times[-1] - disturbance.times[0]
        if not MIN_DURATION <= duration <= MAX_DURATION:
            raise ConfigError(f"{source}: spans {duration:g} s; expected {MIN_DURATION:g} s "
                              f"to {MAX_DURATION:g} s of disturbance")
        if np.max(np.abs(disturbance.values)) > MAX_LOAD:
            raise ConfigError(f"{source}: |d| reaches {np.max(np.abs(disturbance.values)):g} N; "
                              f"expected at most {MAX_LOAD:g} N on the unit mass of eq. (1)")
    progress(f"simulating the six controllers of Figure 2 over {duration:g} s ...")
    variants = figure2_variants()
    trajectories = simulate(scalar_plant, [v.controller(dt) for v in variants], signal,
                            [0.0, 0.0], duration, dt, start=start)
    return ExampleRun(variants, trajectories, source, trajectories[0].t[-1] - start, dt)


def variant_metrics(trajectory, duration):
    """RMS and max |x| [m], and the variation of u per second [N/s].

    ``u_excess_variation_per_s`` subtracts the disturbance's own variation:
    about 0 for a u that follows the load, positive for one that rings.
    """
    x, u, d = trajectory.state[:, 0], trajectory.u[:, 0], trajectory.d[:, 0]
    variation = float(total_variation_per_second(u, duration))
    return {"rms_x": float(rms(x)), "max_abs_x": float(max_abs(x)),
            "u_total_variation_per_s": variation,
            "u_excess_variation_per_s": variation - float(total_variation_per_second(d, duration))}


def figure2_conclusions(variants):
    """Check the four claims of Section I-A-3 on a run's metrics.

    Parameters
    ----------
    variants : dict
        Name -> metrics, as in :func:`summarize`.

    Returns
    -------
    dict
        Claim name -> {"holds": bool, "statement": str}.
    """
    best_pid = min(variants["pid_low_ki"]["rms_x"], variants["pid_high_ki"]["rms_x"])
    strong = ("direct_low_delta", "filtered_high_mu")
    weak = ("direct_high_delta", "filtered_low_mu")
    excess = {name: variants[name]["u_excess_variation_per_s"] for name in variants}
    claims = {
        "strong_aff_recovers_nominal": (
            all(variants[name]["rms_x"] < 0.1 * best_pid for name in strong),
            "AFF with low delta / high mu has under a tenth of the better PID's RMS error"),
        "weak_aff_comparable_to_pid": (
            all(best_pid / 3.0 <= variants[name]["rms_x"] <= 3.0 * best_pid for name in weak),
            "AFF with high delta / low mu is within a factor 3 of the better PID's RMS error"),
        "more_integral_action_rejects_better": (
            variants["pid_high_ki"]["rms_x"] < variants["pid_low_ki"]["rms_x"],
            "the high-k_i PID has a smaller RMS error than the low-k_i PID"),
        "more_integral_action_oscillates": (
            all(excess["pid_high_ki"] > 2.0 * max(excess[name], 0.0)
                for name in ("pid_low_ki",) + strong),
            "the high-k_i PID's u varies more than twice as much beyond the load's own "
            "variation as the low-k_i PID's and the strong AFF variants'"),
    }
    return {name: {"holds": bool(holds), "statement": statement}
            for name, (holds, statement) in claims.items()}


def summarize(run):
    """The JSON report of a run: per-variant metrics and parameters, and the claims."""
    variants = {}
    for variant, trajectory in zip(run.variants, run.trajectories):
        variants[variant.name] = {"law": variant.law, **variant.parameters,
                                  **variant_metrics(trajectory, run.duration)}
    d = run.trajectories[0].d[:, 0]
    return {
        "variants": variants,
        "conclusions": figure2_conclusions(variants),
        "gains": list(GAINS),
        "sample_time": run.dt,
        "duration": run.duration,
        "disturbance": {
            "source": run.source,
            "profile": (describe_profile() if run.source == "default"
                        else "samples of the CSV, linearly interpolated"),
            "rms": float(rms(d)), "max_abs": float(max_abs(d)),
            "total_variation_per_s": float(total_variation_per_second(d, run.duration))},
    }
