"""A campaign and the ice case study on a real Dask cluster: `dask scheduler` and two
`dask worker` processes on 127.0.0.1, against the same runs made here, one after another."""

import json
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import tomli_w
from distributed import Client
from test_campaign import SMALL, figures_of, small_campaign
from test_ice_case_study import SHORT

from aff.design.design_file import load_design
from aff.verify.cli import main
from aff.verify.studies.campaign import run_campaign
from aff.verify.studies.ice_case_study import run_case_study
from aff.verify.studies.ice_scenario import load_ice_scenario

DASK = str(Path(sys.executable).parent / "dask")


def _port():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture
def cluster():
    """(address, worker processes) of a scheduler and two one-thread workers, ended after."""
    address = f"tcp://127.0.0.1:{_port()}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    processes = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port",
                                   address.rsplit(":", 1)[1], "--no-dashboard"], **quiet)]
    workers = [subprocess.Popen([DASK, "worker", address, "--nthreads", "1", "--nworkers", "1",
                                 "--host", "127.0.0.1", "--no-dashboard", "--name", f"w{k}"],
                                **quiet) for k in range(2)]
    processes += workers
    try:
        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
        yield address, workers
    finally:
        for process in reversed(processes):
            process.terminate()
        for process in processes:
            process.wait(timeout=60)


@pytest.mark.slow
def test_the_cluster_s_table_is_the_serial_one_even_when_a_worker_is_killed(cluster, tmp_path,
                                                                            capsys):
    """A worker killed after the first row: every run has its row, and the figures are those
    of the runs made here one after another; aff campaign --scheduler gives them too."""
    address, workers = cluster
    serial = run_campaign(small_campaign(), tmp_path / "serial")
    killed = []

    def kill_one(line):
        if not killed:
            workers[0].send_signal(signal.SIGKILL)
            killed.append(line)

    with Client(address, timeout=60) as client:
        rows = run_campaign(small_campaign(), tmp_path / "cluster", progress=kill_one,
                            client=client)
    assert killed and workers[0].wait(timeout=60) == -signal.SIGKILL
    assert figures_of(rows) == figures_of(serial)
    path = tmp_path / "small.toml"
    path.write_text(tomli_w.dumps(SMALL))
    capsys.readouterr()
    assert main(["campaign", str(path), "--scheduler", address, "--out", str(tmp_path / "cli"),
                 "--json"]) == 1                                  # two runs fail, as planned
    summary = json.loads(capsys.readouterr().out)
    assert figures_of(sorted(summary["runs"], key=lambda row: row["run"])) == figures_of(serial)


@pytest.mark.slow
def test_the_ice_case_study_on_a_scheduler_gives_the_figures_of_a_run_here(cluster, tmp_path,
                                                                           capsys):
    address, _ = cluster
    scenario = tmp_path / "short.toml"
    scenario.write_text(SHORT)
    assert main(["case-study", "ice", "--scenario", str(scenario), "--seeds", "1",
                 "--backend", "python", "--scheduler", address, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    designs = {"aff": load_design("ads-aff"), "npid": load_design("ads-npid")}
    here = run_case_study(designs, load_ice_scenario(scenario, designs["aff"].vessel), [3],
                          "python", workers=1)
    assert report["scheduler"] == address
    for label in designs:
        (theirs,), (ours,) = report[label]["per_seed"], here[label]["per_seed"]
        theirs.pop("real_time_factor"), ours.pop("real_time_factor")
        assert theirs == json.loads(json.dumps(ours))                      # bit for bit
