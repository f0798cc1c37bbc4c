"""Campaign files: the grid of runs they expand to, their keys, and the refusals."""

import copy
from importlib.resources import files

import numpy as np
import pytest

from aff.design.design_file import design_from_dict, load_design
from aff.models.errors import ConfigError
from aff.verify.studies.campaign_file import (MAX_RUNS, campaign_from_dict, campaign_runs,
                                              load_campaign)

SMOKE = {"name": "smoke", "seeds": [0, 1], "backend": "python",
         "design": [{"source": "ads-aff", "family": "aff",
                     "sweep": [{"key": "law.C2", "scale": [0.5, 1.0, 2.0]},
                               {"key": "rejection.mu", "values": [1.0, 4.0]}]},
                    {"source": "ads-npid", "family": "npid"}],
         "scenario": [{"kind": "vessel", "duration": 10.0, "name": "short"},
                      {"kind": "vessel", "name": "default"}]}


def test_a_grid_is_every_combination_of_its_sweeps_and_each_design_is_validated():
    campaign = campaign_from_dict(copy.deepcopy(SMOKE), "smoke.toml")
    assert len(campaign.designs) == 3 * 2 + 1
    runs = campaign_runs(campaign)
    assert len(runs) == 7 * 2 * 2 and [run.index for run in runs] == list(range(28))
    base = load_design("ads-aff")
    seen = set()
    for variant in campaign.designs[:6]:
        (_, factor, scaled), (_, mu, set_) = variant.swept
        assert scaled and not set_
        design = design_from_dict(variant.document, variant.source)
        assert np.allclose(variant.document["law"]["C2"],
                           factor * np.asarray(base.document["law"]["C2"]))
        assert design.mu == mu and variant.family == "aff"
        seen.add((factor, mu))
    assert seen == {(f, m) for f in (0.5, 1.0, 2.0) for m in (1.0, 4.0)}
    assert campaign.designs[6].name == "ads-npid" and campaign.designs[6].swept == ()
    assert campaign.designs[6].family == "npid"


def test_a_run_s_key_names_what_it_depends_on_and_nothing_else():
    runs = campaign_runs(campaign_from_dict(copy.deepcopy(SMOKE), "smoke.toml"))
    keys = [run.key for run in runs]
    assert len(set(keys)) == len(keys)                          # every run its own
    again = campaign_runs(campaign_from_dict(copy.deepcopy(SMOKE), "other-name.toml"))
    assert [run.key for run in again] == keys                   # the file's name is not in it
    reordered = copy.deepcopy(SMOKE)
    reordered["design"].reverse()
    reordered["seeds"] = [1, 0]
    assert {run.key for run in campaign_runs(campaign_from_dict(reordered, "x.toml"))} == set(keys)
    other = copy.deepcopy(SMOKE)
    other["scenario"][0]["duration"] = 11.0
    changed = {run.key for run in campaign_runs(campaign_from_dict(other, "x.toml"))}
    assert len(changed - set(keys)) == 7 * 2                    # the runs of that scenario


def test_the_shipped_campaigns_are_smoke_aff_vs_npid_ice_and_mismatch_corners():
    runs = campaign_runs(load_campaign("smoke"))
    assert len(runs) == 8 and {run.design.family for run in runs} == {"aff", "npid"}
    with pytest.raises(ConfigError, match="campaigns: aff-vs-npid-ice, mismatch-corners, smoke"):
        load_campaign("smoek")
    ice = load_campaign("aff-vs-npid-ice")
    assert len(campaign_runs(ice)) == (3 * 3 + 5) * 4 and ice.backend == "c"
    assert [spec.kind for spec in ice.scenarios] == ["ice"]
    corners = load_campaign("mismatch-corners")
    assert len(campaign_runs(corners)) == 2 * 10 * 4
    vessel = load_design("ads-aff").vessel
    plants = {(spec.kind, (spec.scenario(vessel).plant if spec.kind == "vessel"
                           else spec.scenario(vessel).loop.plant)) for spec in corners.scenarios}
    assert {(kind, plant.mass[0], plant.damping[0]) for kind, plant in plants} == {
        (kind, m, d) for kind in ("vessel", "ice")
        for m, d in ((1.0, 1.0), (0.8, 0.5), (0.8, 1.5), (1.2, 0.5), (1.2, 1.5))}
    assert len({spec.digest() for spec in corners.scenarios}) == 10


def test_a_campaign_scenario_s_plant_is_checked_as_a_scenario_s(tmp_path):
    text = 'seeds = [0]\n[[design]]\nsource = "ads-aff"\n[[scenario]]\n'
    for entry, fragment in (("mass_scale = 0.0", "mass_scale: expected factors > 0"),
                            ("damping_scale = [1.0, 2.0]", "damping_scale"),
                            ("mass_scale = 11.0", "at most 10")):
        (tmp_path / "c.toml").write_text(text + entry + "\n")
        with pytest.raises(ConfigError, match=fragment):
            load_campaign(tmp_path / "c.toml")


def test_relative_paths_are_taken_from_the_campaign_file_s_folder(tmp_path):
    folder = tmp_path / "study"
    folder.mkdir()
    shipped = files("aff.design") / "designs" / "ads-aff.toml"
    (folder / "mine.toml").write_text(shipped.read_text().replace('name = "ads-aff"',
                                                                  'name = "mine"'))
    (folder / "calm.toml").write_text("duration = 20.0\n")
    (folder / "campaign.toml").write_text(
        'seeds = [3]\n[[design]]\nsource = "mine.toml"\n'
        '[[scenario]]\nfile = "calm.toml"\n')
    campaign = load_campaign(folder / "campaign.toml")
    assert campaign.name == "campaign" and campaign.designs[0].name == "mine"
    assert campaign.scenarios[0].name == "calm" and campaign.seeds == (3,)
    before = campaign_runs(campaign)[0].key
    (folder / "calm.toml").write_text("duration = 30.0\n")         # the scenario's text counts
    assert campaign_runs(load_campaign(folder / "campaign.toml"))[0].key != before


@pytest.mark.parametrize("change, message", [
    (lambda c: c["design"][0]["sweep"][1].update(values=[-1.0]), "mu"),
    (lambda c: c["design"][0]["sweep"][0].update(values=[1.0]), "one of scale, values"),
    (lambda c: c["design"][0]["sweep"].append({"key": "law.K9", "scale": [2.0]}),
     "does not set it"),
    (lambda c: c["design"][0]["sweep"].append({"key": "C2", "scale": [2.0]}), "table.key"),
    (lambda c: c.update(backend="fortran"), "backend"),
    (lambda c: c.update(metrics=["rms_position_eror"]), "unknown figure 'rms_position_eror'"),
    (lambda c: c.update(metrics=[]), "metrics"),
    (lambda c: c.update(seeds=[1, 1]), "listed twice"),
    (lambda c: c.update(seeds=[-1]), "seeds"),
    (lambda c: c["scenario"][0].update(kind="storm"), "kind"),
    (lambda c: c["scenario"][0].update(duration=0.0), "duration"),
    (lambda c: c["scenario"][0].update(segment_length=2.0), "segment_length: only for ice"),
    (lambda c: c["scenario"].append({"kind": "ice", "duration": 9.0}), "duration: only for"),
    (lambda c: c["scenario"].append({"kind": "ice", "segment_length": 30.0}), "leaves the"),
    (lambda c: c["design"][0]["sweep"].append({"key": "law.kappa1", "range": [0.1, 0.2]}),
     "samples: a sweep gives a range"),
    (lambda c: c["design"][0].update(samples=4), "samples: a sampled design's sweeps"),
    (lambda c: c["design"][1].update(sample_seed=4), "sample_seed: only with samples"),
    (lambda c: c["design"][1].update(samples=2, sweep=[{"key": "law.bandwidth",
                                                         "scale_range": [0.0, 2.0]}]),
     "scale_range: expected 0 < low"),
    (lambda c: c["design"][1].update(samples=2, sampling="sobol", sweep=[
        {"key": "law.bandwidth", "range": [0.2, 0.4]}]), "sampling"),
    (lambda c: c["design"][1].update(samples=2, sweep=[{"key": "law.bandwidth",
                                                         "range": [0.4, 0.2]}]), "low <= high"),
    (lambda c: c["scenario"][1].update(name="short"), "two scenarios"),
    (lambda c: c["scenario"].append({"duration": 10.0, "name": "again"}), "are the same"),
    (lambda c: c["design"].append(copy.deepcopy(c["design"][1])), "one name"),
    (lambda c: c["design"][0]["sweep"].append(
        {"key": "envelope.r_max", "values": [0.01 * k for k in range(1, 101)]})
     or c["design"][0]["sweep"].append({"key": "law.kappa1", "scale": [1.0 + k / 100
                                                                        for k in range(100)]}),
     f"at most {MAX_RUNS}"),
])
def test_a_bad_campaign_is_refused_naming_the_field(change, message):
    document = copy.deepcopy(SMOKE)
    change(document)
    with pytest.raises(ConfigError, match=message):
        campaign_from_dict(document, "smoke.toml")


def _sampled(sampling, samples=8, seed=5):
    document = copy.deepcopy(SMOKE)
    document["design"] = [{"source": "ads-aff", "samples": samples, "sampling": sampling,
                           "sample_seed": seed, "sweep": [
                               {"key": "law.C2", "scale_range": [0.5, 2.0]},
                               {"key": "rejection.mu", "range": [1.0, 4.0]}]}]
    return campaign_from_dict(document, "sampled.toml")


def test_a_latin_hypercube_puts_one_point_in_each_slice_of_each_range():
    """Each axis's range cut in n equal slices (log-equal for a scale_range) holds exactly one
    of the n points, and the documents carry the drawn values."""
    campaign = _sampled("latin-hypercube")
    base = np.asarray(load_design("ads-aff").document["law"]["C2"])
    factors = np.array([variant.swept[0][1] for variant in campaign.designs])
    mus = np.array([variant.swept[1][1] for variant in campaign.designs])
    slices = np.floor(8 * np.log(factors / 0.5) / np.log(4.0)).astype(int)
    assert sorted(slices) == list(range(8))
    assert sorted(np.floor(8 * (mus - 1.0) / 3.0).astype(int)) == list(range(8))
    for variant, factor, mu in zip(campaign.designs, factors, mus):
        assert np.allclose(variant.document["law"]["C2"], factor * base)
        assert variant.document["rejection"]["mu"] == mu
    again = _sampled("latin-hypercube")
    assert [v.document for v in again.designs] == [v.document for v in campaign.designs]
    other = _sampled("latin-hypercube", seed=6)
    assert [v.document for v in other.designs] != [v.document for v in campaign.designs]


def test_random_sampling_stays_in_its_ranges_and_follows_its_seed():
    campaign = _sampled("random", samples=20)
    points = np.array([[value for _, value, _ in variant.swept] for variant in campaign.designs])
    assert ((0.5 <= points[:, 0]) & (points[:, 0] <= 2.0)).all()
    assert ((1.0 <= points[:, 1]) & (points[:, 1] <= 4.0)).all()
    expected = np.random.default_rng(5).random((20, 2))
    assert np.allclose(points[:, 1], 1.0 + 3.0 * expected[:, 1])
    assert np.allclose(np.log(points[:, 0]), np.log(0.5) + expected[:, 0] * np.log(4.0))
    assert len(campaign_runs(campaign)) == 20 * 2 * 2


def test_an_ice_scenario_takes_its_segment_length():
    document = copy.deepcopy(SMOKE)
    document["scenario"] = [{"kind": "ice", "segment_length": 2.0, "name": "tank"}]
    campaign = campaign_from_dict(document, "ice.toml")
    (spec,) = campaign.scenarios
    scenario = spec.scenario(load_design("ads-aff").vessel)
    assert [length for _, length in scenario.segments] == [2.0, 2.0, 2.0]
    assert scenario.duration == pytest.approx(6.0 / scenario.conditions.drift_speed)
    assert spec.sample_time(load_design("ads-aff").vessel) == scenario.loop.sample_time


def test_sampled_designs_are_named_by_their_number_so_rounding_cannot_merge_two():
    document = copy.deepcopy(SMOKE)
    document["design"] = [{"source": "ads-npid", "samples": 300, "sweep": [
        {"key": "law.bandwidth", "range": [0.3, 0.31]}]}]
    campaign = campaign_from_dict(document, "many.toml")
    names = [variant.name for variant in campaign.designs]
    assert len(set(names)) == 300 and names[0].startswith("ads-npid[#1,bandwidth=0.3")
