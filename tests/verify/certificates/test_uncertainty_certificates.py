"""Certificates over a box of plants ([uncertainty]): its corners, the re-check, refusals."""

import copy
import json
from dataclasses import replace

import numpy as np
import pytest
from loop_runs import ramp_run

from aff.design.design_file import design_from_dict, load_design
from aff.design.vessel.closed_loop import error_system
from aff.models.errors import ConfigError
from aff.models.vessel.mismatch import PlantScale
from aff.verify.bench import TOO_FAST
from aff.verify.certificates.certificate import certify
from aff.verify.certificates.recheck import check_certificate


def _boxed(document, **box):
    return design_from_dict({**copy.deepcopy(document), "uncertainty": box}, "boxed.toml")


@pytest.fixture(scope="module")
def boxed():
    """ads-aff over +-20 % mass and +-50 % damping, and its certificate."""
    design = _boxed(load_design("ads-aff").document, mass=0.2, damping=0.5)
    return design, certify(design)


def test_a_box_is_certified_at_each_corner_and_every_yaw_rate(boxed):
    design, document = boxed
    assert document["certified"], document.get("reason")
    corners = document["uncertainty"]["corners"]
    assert sorted((c["mass_scale"], c["damping_scale"]) for c in corners) == [
        (0.8, 0.5), (0.8, 1.5), (1.2, 0.5), (1.2, 1.5)]
    # r = 0 is a vertex: the plant's quadratic damping leaves a term in |r| (a kink there)
    assert document["yaw_rates"] == [-0.05, 0.0, 0.05]
    corner = error_system(design, None, PlantScale((0.8,) * 3, (1.5,) * 3))
    chord = 0.5 * sum(np.asarray(corner.full(r)[0]) for r in (-0.05, 0.05))
    assert np.abs(np.asarray(corner.full(0.0)[0]) - chord).max() > 1.0
    stored = [np.asarray(a) for a in document["systems"]["full"]["A_vertices"]]
    assert len(stored) == 4 * len(document["yaw_rates"])
    for index, corner in enumerate(corners):                  # corners outer, rates inner
        system = error_system(design, None, PlantScale((corner["mass_scale"],) * 3,
                                                       (corner["damping_scale"],) * 3))
        for offset, r in enumerate(document["yaw_rates"]):
            a = stored[index * len(document["yaw_rates"]) + offset]
            assert np.allclose(a, np.asarray(system.full(r)[0]), rtol=1e-12, atol=0.0)
    nominal = certify(load_design("ads-aff"))
    assert document["decay_rate"] <= nominal["decay_rate"]          # more plants, less room
    assert document["dense_check"]["plants"] == 9
    assert document["dense_check"]["largest_scaled_eigenvalue"] < 0.0


def test_the_box_is_a_claim_the_re_check_confirms_with_the_design(boxed):
    design, document = boxed
    document = json.loads(json.dumps(document))
    assert check_certificate(document, design)[0]
    claimed = copy.deepcopy(document)
    claimed["uncertainty"]["mass"] = 0.3
    valid, reasons, _ = check_certificate(claimed, design)
    assert not valid and any(reason.startswith("uncertainty:") for reason in reasons)
    fewer = copy.deepcopy(document)
    for kind in ("nominal", "full"):                  # one corner's vertices dropped
        for key in ("A_vertices", "B_vertices"):
            del fewer["systems"][kind][key][:2]
    fewer["A_vertices"] = fewer["systems"]["full"]["A_vertices"]
    valid, reasons, _ = check_certificate(fewer, design)
    assert not valid and any("vertex matrices differ" in reason for reason in reasons)
    model = load_design("ads-aff")                   # the same loop claimed for no box
    assert not check_certificate(document, model)[0]


def test_a_box_a_corner_destabilises_is_refused_and_a_smaller_one_certifies():
    """Gains fast for the thrust lag: the plant 1.9 times heavier is unstable, so +-90 % is
    refused at once; +-2 % certifies."""
    fast = {**TOO_FAST, "law": {**TOO_FAST["law"], "C1": [3.5] * 3,
                                "C2": [59500.0, 98000.0, 252000.0]}}
    heavy = error_system(design_from_dict(fast, "fast"), 0.3, PlantScale((1.9,) * 3))
    assert max(np.linalg.eigvals(np.asarray(heavy.full(r)[0])).real.max()
               for r in (-0.05, 0.0, 0.05)) > 0.0
    refusal = certify(_boxed(fast, mass=0.9), with_actuators=True)
    assert not refusal["certified"] and "[uncertainty] box (mass +-0.9" in refusal["reason"]
    assert certify(_boxed(fast, mass=0.02), with_actuators=True)["certified"]


@pytest.fixture(scope="module")
def sampled_boxed(boxed):
    """The certificate of the box for the sampled loop with the thrust lag, as a user's file."""
    design, _ = boxed
    return json.loads(json.dumps(certify(design, with_actuators=True, sample_time=0.02)))


def test_the_sampled_loop_with_its_lag_certifies_over_the_box(boxed, sampled_boxed):
    """Every corner's sampled loop (SampledLoop of that plant) at every vertex yaw rate,
    checked at 201 rates on the box's grid of nine plants, and re-checked from the design."""
    from aff.design.vessel.sampled_loop import SampledLoop

    design, _ = boxed
    document = sampled_boxed
    assert document["certified"], document.get("reason")
    assert document["sample_time"] == 0.02 and document["thrust_time_constant"] == 0.3
    rates, corners = document["yaw_rates"], document["uncertainty"]["corners"]
    stored = [np.asarray(a) for a in document["systems"]["full"]["A_vertices"]]
    assert len(stored) == len(corners) * len(rates) == 12
    for index, corner in enumerate(corners):
        loop = SampledLoop(design, 0.02, 0.3, PlantScale((corner["mass_scale"],) * 3,
                                                         (corner["damping_scale"],) * 3))
        for offset, r in enumerate(rates):
            assert np.array_equal(stored[index * len(rates) + offset], loop.full(r).a)
    assert document["dense_check"] == {**document["dense_check"], "yaw_rates": 201, "plants": 9}
    assert document["dense_check"]["largest_scaled_eigenvalue"] < 0.0
    assert check_certificate(document, design)[0]
    model = certify(load_design("ads-aff"), with_actuators=True, sample_time=0.02)
    assert document["decay_rate"] <= model["decay_rate"]
    forged = copy.deepcopy(document)
    forged["dense_check"]["largest_scaled_eigenvalue"] = -1.0
    valid, reasons, _ = check_certificate(forged, design)
    assert not valid and any(reason.startswith("dense_check:") for reason in reasons)
    for key, claim in (("yaw_rates", 100001), ("plants", 1000)):   # a denser check claimed
        counted = copy.deepcopy(document)
        counted["dense_check"][key] = claim
        valid, reasons, _ = check_certificate(counted, design)
        assert not valid and any(reason.startswith("dense_check:") for reason in reasons)


@pytest.mark.slow
def test_simulations_at_the_corners_stay_within_the_certified_bound(boxed, sampled_boxed,
                                                                     monkeypatch):
    """The controller code at h = 20 ms with first-order thrust (T_t = 0.3 s) on the nonlinear
    vessel at each corner of the box, under a load ramp along the direction its sampled loop
    amplifies most: |x~(t)| never exceeds the certified ultimate bound gamma |d'|, and comes
    near it (the bound is no formality)."""
    from aff.design.vessel.sampled_loop import SampledLoop

    design, _ = boxed
    bound = sampled_boxed["iss_gain_d_dot"]                  # per unit sup |d'| [N/s]
    peaks = []
    for corner in sampled_boxed["uncertainty"]["corners"]:
        plant = PlantScale((corner["mass_scale"],) * 3, (corner["damping_scale"],) * 3)
        system = SampledLoop(design, 0.02, 0.3, plant).full(0.0)
        steady = np.linalg.solve(np.eye(len(system.a)) - system.a, system.b)[:6]
        direction = np.linalg.svd(steady)[2][0]              # the ramp x~ grows most under
        load_rate = 50.0 * direction / np.linalg.norm(direction)     # |d'| = 50 N/s
        run = ramp_run(design, 0.3, monkeypatch, 0.02, load_rate, 120.0, 4, plant)
        tracking = np.hstack([run.eta - run.eta_d, run.nu])  # at rest at psi ~ 0: x~
        peaks.append(np.linalg.norm(tracking, axis=1).max() / (bound * 50.0))
    assert max(peaks) < 1.0
    assert min(peaks) > 0.5                                 # 0.86 at every corner


@pytest.mark.slow
def test_a_lag_range_is_certified_at_both_ends_of_it(boxed):
    """thrust_time_constant = [0.2, 0.4] s: eight corners (four plants, two lags), each at
    three yaw rates, checked on 27 plants and lags, and re-checked from the design."""
    design, _ = boxed
    ranged = _boxed(design.document, mass=0.2, damping=0.5, thrust_time_constant=[0.2, 0.4])
    document = json.loads(json.dumps(certify(ranged, with_actuators=True)))
    assert document["certified"], document.get("reason")
    corners = document["uncertainty"]["corners"]
    assert sorted({c["thrust_time_constant"] for c in corners}) == [0.2, 0.4]
    assert len(corners) == 8 and len(document["systems"]["full"]["A_vertices"]) == 24
    assert document["dense_check"]["plants"] == 27
    assert check_certificate(document, ranged)[0]
    single = certify(design, with_actuators=True)              # the design's own 0.3 s only
    assert document["decay_rate"] < single["decay_rate"]


@pytest.mark.parametrize("box, fragment", [
    ({"mass": [0.1, 0.2, 0.1]}, "one relative error for every DOF"),
    ({"mass": 1.0}, "expected 0 to below 1"), ({"damping": -0.1}, "damping"),
    ({"thrust_time_constant": [0.4, 0.2]}, "min <= max"),
    ({"thrust_time_constant": 0.3}, "[min, max]"), ({"masses": 0.1}, "unknown key 'masses'"),
    ({"thrust_time_constant": [0.4, 0.6]}, "does not hold the design's")])
def test_a_bad_uncertainty_table_is_refused_naming_the_key(box, fragment):
    with pytest.raises(ConfigError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        _boxed(load_design("ads-aff").document, **box)
    with pytest.raises(ConfigError, match=r"\[uncertainty\]"):
        _boxed(load_design("ads-npid").document, mass=0.1)


@pytest.mark.slow
def test_the_margins_are_errors_that_certify_next_to_ones_that_do_not(monkeypatch):
    from aff.design.vessel.uncertainty import ModelUncertainty
    from aff.verify.certificates import margins

    monkeypatch.setattr(margins, "BISECTIONS", 3)
    design = load_design("ads-aff")
    report = margins.certified_margins(design)
    uniform = report["uniform"]
    assert 0.0 < uniform["margin"] < uniform["failed_at"] <= margins.LARGEST_ERROR
    assert uniform["failed_at"] - uniform["margin"] == pytest.approx(margins.LARGEST_ERROR / 8)
    for error, certifies in ((uniform["margin"], True), (uniform["failed_at"], False)):
        box = ModelUncertainty(mass=error, damping=error)
        document = certify(replace(design, uncertainty=box))
        assert document["certified"] is certifies
    # a box of both errors holds a box of either alone, so it cannot certify further
    assert uniform["margin"] <= min(report["mass"]["margin"], report["damping"]["margin"])


def test_the_npid_stability_margin_is_an_error_stable_next_to_one_that_is_not(capsys):
    """No certificate, so stability on the box's grid: each plant's loop at rest
    (npid_matrix), all Hurwitz at the margin, one not at the error beyond it."""
    from aff.design.vessel.closed_loop import npid_matrix
    from aff.design.vessel.uncertainty import ModelUncertainty
    from aff.verify.certificates.margins import STABILITY_GRID
    from aff.verify.cli import main

    assert main(["certify", "ads-npid", "--margins", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["certified"] is None and "no LMI certificate here" in report["reason"]
    mass = report["stability"]["mass"]
    assert 0.0 < mass["margin"] < mass["failed_at"] < 0.95
    design = load_design("ads-npid")
    for error, stable in ((mass["margin"], True), (mass["failed_at"], False)):
        abscissae = [np.linalg.eigvals(npid_matrix(design, plant)).real.max()
                     for plant in ModelUncertainty(mass=error).plants(STABILITY_GRID)]
        assert bool(max(abscissae) < 0.0) is stable
    assert -max(np.linalg.eigvals(npid_matrix(design, plant)).real.max() for plant in
                ModelUncertainty(mass=mass["margin"]).plants(STABILITY_GRID)) == pytest.approx(
        mass["spectral_decay"], rel=1e-12)
    assert main(["certify", "ads-npid", "--margins", "--sampled"]) == 2
    assert "analysed at rest in continuous time" in capsys.readouterr().err
