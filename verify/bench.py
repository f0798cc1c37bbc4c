"""``aff bench``: speed figures measured in one run, so that their ratios are meaningful.

Absolute timings on a shared machine are noisy; what a change should be
judged by is the ratio of two figures taken side by side in the same run.
"""

import time

from design.design_file import load_design
from verify.vessel_simulation import Scenario, simulate_design

BENCH_DURATION = 30.0
"""Simulated time of each closed-loop benchmark run [s]."""


def _real_time_factor(design, scenario):
    started = time.perf_counter()
    simulate_design(design, scenario)
    return scenario.duration / (time.perf_counter() - started)


def run_bench(progress=lambda line: None):
    """Simulated seconds per wall-clock second of ``aff simulate`` for the shipped designs.

    Returns
    -------
    dict
        ``simulate_real_time_factor``: design -> factor; ``aff_over_npid_cost``:
        how much longer an AFF run takes than an nPID run of the same scenario.
    """
    scenario = Scenario(duration=BENCH_DURATION)
    factors = {}
    for name in ("ads-aff", "ads-npid"):
        progress(f"bench: aff simulate {name}, {BENCH_DURATION:g} s simulated ...")
        factors[name] = _real_time_factor(load_design(name), scenario)
    return {"simulate_real_time_factor": factors,
            "aff_over_npid_cost": factors["ads-npid"] / factors["ads-aff"],
            "simulated_seconds": BENCH_DURATION, "sample_rate_hz": 1.0 / scenario.sample_time}
