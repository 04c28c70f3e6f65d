"""A real multi-process Dask cluster: ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1
(random ports), started and stopped here, and campaigns run against it with ``--scheduler``.

Rows must equal those of a local one-worker run, for any runs per task; a worker killed with
SIGKILL mid-campaign costs no row; a scheduler killed mid-campaign ends the command with one
line and exit 2, and the same command on a new cluster resumes it.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pyarrow.dataset as pads
import pytest

from cli_helpers import assert_one_line_error, run_hfsim
from hfsim.dataset import read_runs

pytestmark = [pytest.mark.slow, pytest.mark.jsbsim]

RUNS = 12
CAMPAIGN = ("paper", "--runs", str(RUNS), "--seed", "3", "--quiet")
DASK = [str(Path(sys.executable).with_name("dask"))]


class Cluster:
    """A scheduler and `workers` single-thread workers without nannies, as separate processes."""

    def __init__(self, folder: Path, workers: int = 2) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.file = folder / "scheduler.json"
        env = {**os.environ, "PYTHONWARNINGS": "ignore"}
        log = open(folder / "cluster.log", "w")
        self.scheduler = subprocess.Popen(
            DASK + ["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                    "--scheduler-file", str(self.file)], stdout=log, stderr=log, env=env)
        deadline = time.monotonic() + 60
        while not self.file.exists() or not self.file.read_text().strip():
            assert time.monotonic() < deadline and self.scheduler.poll() is None, "the scheduler did not start"
            time.sleep(0.1)
        self.address = json.loads(self.file.read_text())["address"]
        self.workers = [
            subprocess.Popen(DASK + ["worker", "--scheduler-file", str(self.file), "--nthreads", "1",
                                     "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"],
                             stdout=log, stderr=log, env=env)
            for _ in range(workers)
        ]
        self.wait_for_workers(workers)

    def client(self):
        from distributed import Client

        return Client(self.address, timeout="10s")

    def wait_for_workers(self, n: int) -> None:
        with self.client() as client:
            client.wait_for_workers(n, timeout=120)

    def busy(self) -> bool:
        """Whether a worker is flying a run now."""
        with self.client() as client:
            return any(client.processing().values())

    def stop(self) -> None:
        for process in [*self.workers, self.scheduler]:
            if process.poll() is None:
                process.kill()
            process.wait(10)


@pytest.fixture
def cluster(tmp_path):
    c = Cluster(tmp_path / "cluster")
    yield c
    c.stop()


def _frames(folder: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    runs = read_runs(folder).to_pandas().drop(columns=["wall_time_s"]).set_index("run_id").sort_index()
    trajectories = pads.dataset(str(folder / "trajectories"), format="parquet").to_table().to_pandas()
    return runs, trajectories.sort_values(["run_id", "time_s"], ignore_index=True)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The campaign on one local worker process."""
    out = tmp_path_factory.mktemp("ref") / "d"
    proc = run_hfsim("campaign", "run", *CAMPAIGN, "--out", out, "--workers", "1")
    assert proc.returncode == 0, proc.stderr
    return _frames(out)


def _assert_same(out: Path, reference) -> None:
    runs, trajectories = _frames(out)
    pd.testing.assert_frame_equal(runs, reference[0], check_exact=True)
    pd.testing.assert_frame_equal(trajectories, reference[1], check_exact=True)


@pytest.mark.parametrize("k", [1, 7, 100])
def test_a_campaign_on_the_cluster_has_the_rows_of_one_local_worker(k, cluster, reference, tmp_path):
    out = tmp_path / "d"
    proc = run_hfsim("campaign", "run", *CAMPAIGN, "--out", out, "--scheduler", cluster.address,
                     "--runs-per-task", k)
    assert proc.returncode == 0, proc.stderr
    _assert_same(out, reference)


def _start_campaign(out: Path, address: str, *extra) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "hfsim", "campaign", "run", *CAMPAIGN, "--out", str(out), "--scheduler", address,
         *map(str, extra)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONWARNINGS": "ignore"})


def _when_flying(cluster: Cluster, campaign: subprocess.Popen) -> None:
    deadline = time.monotonic() + 120
    while not cluster.busy():
        assert campaign.poll() is None, campaign.communicate()
        assert time.monotonic() < deadline, "no run started"
        time.sleep(0.05)


def test_a_worker_killed_mid_campaign_costs_no_row(cluster, reference, tmp_path):
    out = tmp_path / "d"
    campaign = _start_campaign(out, cluster.address, "--runs-per-task", 1)
    _when_flying(cluster, campaign)
    cluster.workers[0].send_signal(signal.SIGKILL)  # the worker process itself: no nanny to restart it
    _, stderr = campaign.communicate(timeout=600)
    assert campaign.returncode == 0, stderr
    runs, _ = _frames(out)
    assert len(runs) == RUNS and runs.index.is_unique
    # a run the dead worker was flying is flown again (attempt 2, by this executor, or by the
    # scheduler itself at attempt 1): every other column is the same
    pd.testing.assert_frame_equal(runs.drop(columns=["attempt"]), reference[0].drop(columns=["attempt"]),
                                  check_exact=True)
    assert set(runs["attempt"]) <= {1, 2}


def test_a_scheduler_killed_mid_campaign_is_one_line_and_a_new_cluster_resumes(cluster, reference, tmp_path):
    out = tmp_path / "d"
    campaign = _start_campaign(out, cluster.address, "--runs-per-task", 1)
    _when_flying(cluster, campaign)
    time.sleep(1.0)  # let some runs come back
    cluster.scheduler.send_signal(signal.SIGKILL)
    start = time.monotonic()
    stdout, stderr = campaign.communicate(timeout=120)
    assert_one_line_error(subprocess.CompletedProcess([], campaign.returncode, stdout, stderr),
                          "lost the Dask scheduler", cluster.address)
    assert time.monotonic() - start < 60
    cluster.stop()
    again = Cluster(tmp_path / "cluster2")
    try:
        proc = run_hfsim("campaign", "run", *CAMPAIGN, "--out", out, "--scheduler", again.address)
        assert proc.returncode == 0, proc.stderr
    finally:
        again.stop()
    _assert_same(out, reference)


def test_an_unreachable_scheduler_fails_within_10_s_naming_the_address(tmp_path):
    import distributed  # noqa: F401  (imported before the clock starts)

    from hfsim.campaign import DaskExecutor
    from hfsim.errors import ConfigError

    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    proc = run_hfsim("campaign", "run", *CAMPAIGN, "--out", tmp_path / "d", "--scheduler", address)
    assert_one_line_error(proc, f"cannot reach the Dask scheduler at '{address}' within 4 s")
    # the connect itself gives up after Dask's connect timeout (4 s), not after Python's start-up
    # on a loaded machine: 10 s is the bound the issue sets, with room for a slow host
    start = time.monotonic()
    with pytest.raises(ConfigError, match="cannot reach the Dask scheduler"):
        DaskExecutor(address).__enter__()
    assert time.monotonic() - start < 10
