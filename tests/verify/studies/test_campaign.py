"""Running a campaign: its rows against direct runs, a failed run, the journal and resume,
the C backend's builds."""

import copy
import json
from dataclasses import replace

import pyarrow.parquet as pq
import pytest
import tomli_w

from aff.design.design_file import load_design
from aff.models.errors import ConfigError
from aff.verify.cli import main
from aff.verify.simulation.export_cache import CACHE_VARIABLE, c_step_computer
from aff.verify.simulation.scenario_file import load_scenario
from aff.verify.simulation.vessel import Scenario, fault_report, run_metrics, simulate_design
from aff.verify.studies.campaign import (JOURNAL, LOST, PROVENANCE, TABLE, campaign_summary,
                                         flat_figures, read_journal, run_campaign)
from aff.verify.studies.campaign_file import (FIGURES, SUMMARY_FIGURES, campaign_from_dict,
                                              campaign_runs, load_campaign)
from aff.verify.studies.ice_case_study import ice_metrics, run_ice
from aff.verify.studies.ice_scenario import TABLE_5, IceScenario
from aff.verify.task_engine import task_client

SMALL = {"name": "small", "seeds": [0, 3],
         "design": [{"source": "ads-aff", "family": "aff",
                     "sweep": [{"key": "rejection.mu", "values": [1.0, 150.0]}]},
                    {"source": "ads-npid", "family": "npid"}],
         "scenario": [{"name": "short", "duration": 3.0}]}
"""Six runs, two of which fail: mu = 150 1/s is too fast a filter for the 0.02 s sample."""

CHANGING = ("aff", "host", "wall_s")


def small_campaign():
    return campaign_from_dict(copy.deepcopy(SMALL), "small.toml")


def figures_of(rows):
    """The rows without provenance, and without the nulls a table gives a row's missing
    columns."""
    return [{k: v for k, v in row.items() if k not in CHANGING and v is not None}
            for row in rows]


def test_each_row_is_the_run_s_own_figures_and_a_failed_run_is_a_row(tmp_path):
    rows = run_campaign(small_campaign(), tmp_path / "out")
    assert [row["run"] for row in rows] == list(range(6))
    failed = [row for row in rows if row["error"] is not None]
    assert [row["design"] for row in failed] == ["ads-aff[mu=150]"] * 2
    assert "too fast for the sample time" in failed[0]["error"]
    row = next(r for r in rows if r["design"] == "ads-npid" and r["seed"] == 3)
    expected = run_metrics(simulate_design(load_design("ads-npid"),
                                           replace(Scenario(), seed=3, duration=3.0)))
    assert row["rms_position_error"] == expected["rms_position_error"]      # bit for bit
    assert [row[f"mean_abs_thrust.{a}"] for a in "XYN"] == expected["mean_abs_thrust"]
    table = pq.read_table(tmp_path / "out" / TABLE).to_pylist()
    assert figures_of(table) == figures_of(rows)
    assert len((tmp_path / "out" / JOURNAL).read_text().splitlines()) == 6
    assert [row[f"plant.mass_scale.{a}"] for a in "XYN"] == [1.0, 1.0, 1.0]   # the model


def test_an_interrupted_campaign_resumed_gives_the_rows_of_an_uninterrupted_one(tmp_path):
    whole = run_campaign(small_campaign(), tmp_path / "whole")

    def interrupt(line):
        if line.startswith("campaign small: 2 of"):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(small_campaign(), tmp_path / "part", progress=interrupt)
    journal = tmp_path / "part" / JOURNAL
    journal.write_text(journal.read_text() + '{"key": "torn')      # a write cut short
    assert not (tmp_path / "part" / TABLE).exists()
    with pytest.raises(ConfigError, match="--resume"):
        run_campaign(small_campaign(), tmp_path / "part")
    ran = []
    resumed = run_campaign(small_campaign(), tmp_path / "part", resume=True, progress=ran.append)
    assert len(ran) == 4                                          # only the runs it lacked
    assert figures_of(resumed) == figures_of(whole)
    lines = journal.read_text().splitlines()
    assert len(lines) == 7 and lines[2] == '{"key": "torn'       # the next row on its own line
    assert len(read_journal(tmp_path / "part")) == 6


def test_a_run_lost_with_its_workers_is_run_again_on_resume(tmp_path):
    whole = run_campaign(small_campaign(), tmp_path / "out")
    journal = tmp_path / "out" / JOURNAL
    rows = [json.loads(line) for line in journal.read_text().splitlines()]
    lost = next(row for row in rows if row["error"] is None)
    journal.write_text("".join(json.dumps(row if row is not lost else {
        key: value for key, value in row.items() if key in ("run", "key", "design", "seed")}
        | {"error": f"{LOST}: KilledWorker: the workers died"}) + "\n" for row in rows))
    ran = []
    resumed = run_campaign(small_campaign(), tmp_path / "out", resume=True, progress=ran.append)
    assert len(ran) == 1 and ran[0].startswith("campaign small: 6 of 6 runs done, 2 failed")
    assert figures_of(resumed) == figures_of(whole)


def test_a_campaign_whose_every_run_failed_has_a_summary_without_fronts(tmp_path, capsys):
    document = copy.deepcopy(SMALL)
    document["design"] = [{"source": "ads-aff", "sweep": [{"key": "rejection.mu",
                                                           "values": [150.0]}]}]
    campaign = campaign_from_dict(document, "small.toml")
    rows = run_campaign(campaign, tmp_path / "out")
    summary = campaign_summary(campaign, rows)
    assert summary["failed"] == 2 and summary["designs"] == []
    assert summary["fronts"] == {"mean_abs_thrust": {}, "thrust_variation_per_s": {}}
    path = tmp_path / "failing.toml"
    path.write_text(tomli_w.dumps(document))
    assert main(["campaign", str(path), "--out", str(tmp_path / "cli"), "--plot",
                 str(tmp_path / "fronts.png")]) == 1
    assert "2 runs, 2 failed" in capsys.readouterr().out
    assert (tmp_path / "fronts.png").stat().st_size > 0


def test_a_journal_of_another_campaign_is_refused(tmp_path):
    run_campaign(small_campaign(), tmp_path / "out")
    other = copy.deepcopy(SMALL)
    other["scenario"][0]["duration"] = 4.0
    with pytest.raises(ConfigError, match="another campaign"):
        run_campaign(campaign_from_dict(other, "small.toml"), tmp_path / "out", resume=True)


def test_the_summary_gives_medians_over_seeds_and_each_family_s_front(tmp_path):
    campaign = small_campaign()
    rows = run_campaign(campaign, tmp_path / "out")
    summary = campaign_summary(campaign, rows)
    assert summary["run_count"] == 6 and summary["failed"] == 2
    aff = next(d for d in summary["designs"] if d["design"] == "ads-aff[mu=1]")
    errors = sorted(r["rms_position_error"] for r in rows if r["design"] == "ads-aff[mu=1]")
    assert aff["seeds"] == [0, 3] and aff["medians"]["rms_position_error"] == (
        pytest.approx(0.5 * sum(errors)))
    assert aff["spread"]["rms_position_error"] == [errors[0], errors[1]]
    variation = sorted(sum(r[f"thrust_variation_per_s.{a}"] for a in "XYN") for r in rows
                       if r["design"] == "ads-aff[mu=1]")
    assert aff["spread"]["thrust_variation_per_s"] == pytest.approx(variation)
    assert aff["swept"] == {"set:rejection.mu": 1.0}
    for cost in ("mean_abs_thrust", "thrust_variation_per_s"):
        assert [p["design"] for p in summary["fronts"][cost]["short"]["aff"]] == [
            "ads-aff[mu=1]"]
    assert len(campaign_runs(campaign)) == 6


def test_aff_campaign_runs_a_file_and_refuses_a_bad_one(tmp_path, capsys):
    path = tmp_path / "small.toml"
    path.write_text('name = "tiny"\nseeds = [0]\n[[design]]\nsource = "ads-npid"\n'
                    '[[scenario]]\nduration = 2.0\n')
    assert main(["campaign", str(path), "--out", str(tmp_path / "out"), "--json", "--plot",
                 str(tmp_path / "fronts.png")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["run_count"] == 1 and summary["failed"] == 0 and len(summary["runs"]) == 1
    assert (tmp_path / "fronts.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert summary["plot"] == str(tmp_path / "fronts.png")
    path.write_text('seeds = [0]\n[[design]]\nsource = "ads-npid"\nfamliy = "x"\n')
    assert main(["campaign", str(path), "--out", str(tmp_path / "bad")]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "unknown key 'famliy'" in error[0]
    assert not (tmp_path / "bad").exists()


@pytest.mark.slow
def test_ice_runs_on_the_c_backend_build_each_design_once_per_machine(tmp_path, monkeypatch):
    """Two LocalCluster workers, two seeds of one design in the ice tank through its C step:
    one build in the (fresh) export cache, and rows with the figures of the same runs made
    directly."""
    monkeypatch.setenv(CACHE_VARIABLE, str(tmp_path / "builds"))
    document = {"name": "ice", "seeds": [0, 1], "backend": "c",
                "design": [{"source": "ads-npid"}],
                "scenario": [{"kind": "ice", "segment_length": 0.3}]}
    campaign = campaign_from_dict(document, "ice.toml")
    with task_client(workers=2) as client:
        rows = run_campaign(campaign, tmp_path / "out", client=client)
    assert [row["error"] for row in rows] == [None, None]
    assert len([p for p in (tmp_path / "builds").iterdir() if p.is_dir()]) == 1
    design = load_design("ads-npid")
    scenario = replace(IceScenario(), segments=tuple((h, 0.3) for h, _ in TABLE_5))
    for row in rows:
        run = run_ice(design, scenario, row["seed"],
                      c_step_computer(design, scenario.loop.sample_time))
        direct = flat_figures(ice_metrics(run))
        assert {name: row[name] for name in direct} == direct                 # bit for bit
        assert {name.split(".")[0] for name in direct} <= set(FIGURES)
    assert len([p for p in (tmp_path / "builds").iterdir() if p.is_dir()]) == 1


def test_a_scenario_file_s_faults_give_their_detection_figures(tmp_path):
    """A bias on the bow accelerometer from 5 s: the row counts it detected as the fault
    report of the same run made directly does, and says when."""
    (tmp_path / "faulty.toml").write_text(
        'duration = 8.0\n[[fault]]\nsensor = "accelerometer:bow"\nkind = "bias"\n'
        'start = 5.0\nmagnitude = [0.5, 0.0, 0.0]\n')
    (tmp_path / "campaign.toml").write_text(
        'seeds = [2]\n[[design]]\nsource = "ads-aff"\n[[scenario]]\nfile = "faulty.toml"\n')
    (row,) = run_campaign(load_campaign(tmp_path / "campaign.toml"), tmp_path / "out")
    design = load_design("ads-aff")
    scenario = replace(load_scenario(tmp_path / "faulty.toml", design.vessel), seed=2)
    (fault,) = fault_report(simulate_design(design, scenario), scenario.faults)["faults"]
    assert fault["detected_at"] is not None                  # a fact of the run, checked here
    assert row["faults"] == 1 and row["faults_detected"] == 1
    assert row["faults_isolated"] == int(fault["isolated"])
    assert row["longest_detection_delay"] == fault["detected_at"] - 5.0
    assert {name.split(".")[0] for name in row if name not in PROVENANCE} <= {*FIGURES, "plant"}
    assert row["design_digest"] == design.digest


def test_a_campaign_s_metrics_choose_its_rows_figures(tmp_path):
    document = copy.deepcopy(SMALL)
    document.update(metrics=["max_heading_error"], seeds=[0])
    document["design"] = [document["design"][1]]
    campaign = campaign_from_dict(document, "small.toml")
    (row,) = run_campaign(campaign, tmp_path / "out")
    assert {name.split(".")[0] for name in row if name not in PROVENANCE} == {
        "max_heading_error", "plant", *SUMMARY_FIGURES}
    del document["metrics"]
    (whole,) = run_campaign(campaign_from_dict(document, "small.toml"), tmp_path / "whole")
    assert whole["key"] != row["key"]                # another row: another run
    assert all(whole[name] == row[name] for name in row if name not in PROVENANCE)
    assert row["scenario_digest"] == campaign.scenarios[0].digest()


def test_a_campaign_scenario_s_plant_drives_its_runs_and_names_itself(tmp_path):
    """mass_scale and damping_scale of a [[scenario]]: the run is aff simulate's with that
    [plant], bit for bit, and its row (and the summary) says which plant it drove."""
    from aff.models.vessel.mismatch import PlantScale

    document = copy.deepcopy(SMALL)
    document.update(seeds=[0], design=[document["design"][1]])
    document["scenario"] = [{"name": "heavy", "duration": 3.0, "mass_scale": 1.5,
                             "damping_scale": [0.5, 1.0, 2.0]}]
    campaign = campaign_from_dict(document, "small.toml")
    (row,) = run_campaign(campaign, tmp_path / "out")
    plant = PlantScale((1.5,) * 3, (0.5, 1.0, 2.0))
    expected = run_metrics(simulate_design(load_design("ads-npid"), replace(
        Scenario(), seed=0, duration=3.0, plant=plant)))
    assert row["rms_position_error"] == expected["rms_position_error"]
    assert [row[f"plant.damping_scale.{a}"] for a in "XYN"] == [0.5, 1.0, 2.0]
    (entry,) = campaign_summary(campaign, [row])["designs"]
    assert entry["plant"]["plant.mass_scale.X"] == 1.5
    assert not any(name.startswith("plant.") for name in entry["medians"])
