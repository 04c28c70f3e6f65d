"""Real JSBSim flights in real processes: executors agree, kills resume, dead workers are retried.

Slow tests (a campaign of 24 runs takes a few seconds); ``-m 'not slow'`` skips them.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pandas as pd
import pyarrow.dataset as pads
import pyarrow.parquet as pq
import pytest

from hfsim.campaign import DaskExecutor, InlineExecutor, LocalExecutor
from hfsim.campaign.config import load_campaign
from hfsim.campaign.run import flight_spec, run_campaign
from hfsim.campaign.worker import flyer_path
from hfsim.dataset import dataset_status, load_dataset, read_runs

from .fakes import JSBSIM, KillingFactory, RaisingWrapper, fake_flyer

pytestmark = [pytest.mark.slow, pytest.mark.jsbsim]

RUNS = 24


@pytest.fixture(scope="module")
def config():
    return load_campaign("paper").replace(name="exec", runs=RUNS, seed=11)


def _run(config, out, executor, **kwargs):
    with executor:
        return run_campaign(config, out, executor, quiet=True, **kwargs)


@pytest.fixture(scope="module")
def reference(config, tmp_path_factory):
    """The campaign flown by one local worker."""
    return _run(config, tmp_path_factory.mktemp("one") / "d", LocalExecutor(1))


def _runs(folder) -> pd.DataFrame:
    return read_runs(folder).to_pandas().drop(columns=["wall_time_s"])


def _trajectories(folder) -> pd.DataFrame:
    table = pads.dataset(str(folder / "trajectories"), format="parquet").to_table()
    return table.to_pandas().sort_values(["run_id", "time_s"], ignore_index=True)


def test_reference_is_complete_and_flown(reference):
    runs = _runs(reference)
    assert runs.run_id.tolist() == list(range(RUNS))
    assert set(runs.status) <= {"ok", "departed"}
    assert runs[runs.status == "ok"].fpi_m.notna().all() and (runs.n_readings > 0).all()
    traj = _trajectories(reference)
    assert sorted(traj.run_id.unique()) == list(range(RUNS))


def test_two_workers_give_the_same_rows(config, reference, tmp_path):
    out = _run(config, tmp_path / "d", LocalExecutor(2))
    pd.testing.assert_frame_equal(_runs(out), _runs(reference))
    pd.testing.assert_frame_equal(_trajectories(out), _trajectories(reference))


def test_dask_local_cluster_gives_the_same_rows(config, reference, tmp_path):
    out = _run(config, tmp_path / "d", DaskExecutor(local_workers=2))
    pd.testing.assert_frame_equal(_runs(out), _runs(reference))
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["sessions"][0]["executor"] == "dask-local"


def test_an_existing_dask_cluster_gives_the_same_rows(config, reference, tmp_path):
    """`hfsim campaign run CONFIG --scheduler tcp://...`, to a cluster someone else started."""
    from dask.distributed import LocalCluster
    from cli_helpers import run_hfsim

    toml = tmp_path / "exec.toml"
    toml.write_text(config.to_toml())
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        proc = run_hfsim("campaign", "run", toml, "--out", tmp_path / "d", "--scheduler",
                         cluster.scheduler_address, "--quiet")
    assert proc.returncode == 0, proc.stderr
    pd.testing.assert_frame_equal(_runs(tmp_path / "d"), _runs(reference))
    manifest = json.loads((tmp_path / "d" / "manifest.json").read_text())
    assert manifest["sessions"][0]["executor"] == "dask"


def _start(script: str, tmp_path) -> subprocess.Popen:
    """Run `script` as a terminal's foreground job would: in its own process group, SIGINT not
    ignored (a job a script started in the background inherits SIGINT ignored, and Python then
    keeps ignoring it: Ctrl-C would not reach it either)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    return subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(script)], cwd=tmp_path, env=env,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def _wait_for_shards(folder, count: int, proc: subprocess.Popen, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while len(list((folder / "runs").glob("part-*.parquet"))) < count:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no shards written"
        time.sleep(0.05)


def test_sigkill_mid_way_resumes_to_exactly_n_unique_runs(config, reference, tmp_path):
    out = tmp_path / "d"
    proc = _start(f"""
        from hfsim.campaign import LocalExecutor, load_campaign, run_campaign
        from hfsim.campaign.store import DatasetWriter
        # shards of 3 runs each, however slow the machine: a time-triggered flush would write a
        # 1-run shard under load, and two shards would then hold fewer than 6 runs
        DatasetWriter.__init__.__kwdefaults__["flush_interval_s"] = 1e9
        config = load_campaign("paper").replace(name="exec", runs={RUNS}, seed=11)
        with LocalExecutor(2) as executor:
            run_campaign(config, {str(out)!r}, executor, quiet=True, shard_runs=3)
    """, tmp_path)
    try:
        _wait_for_shards(out, 2, proc)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its workers, at once
        proc.wait()
    done = len(read_runs(out))
    assert 6 <= done < RUNS
    _run(config, out, LocalExecutor(2))
    runs = _runs(out)
    assert runs.run_id.tolist() == list(range(RUNS))
    pd.testing.assert_frame_equal(runs, _runs(reference))
    traj = _trajectories(out)
    pd.testing.assert_frame_equal(traj, _trajectories(reference))


def _shard_rows(folder) -> int:
    """Rows in every runs shard on disk, read without hfsim's reader."""
    files = sorted((folder / "runs").glob("part-*.parquet"))
    return sum(pq.read_metadata(f).num_rows for f in files)


def _assert_counts_true(out) -> None:
    """What readers report equals the rows on disk, and so does the manifest's cache."""
    on_disk = _shard_rows(out)
    assert dataset_status(out)["runs_done"] == len(read_runs(out)) == on_disk
    if on_disk:  # load_dataset refuses a dataset without runs
        assert load_dataset(out).manifest["runs_done"] == on_disk
    assert json.loads((out / "manifest.json").read_text())["runs_done"] == on_disk


@pytest.mark.parametrize("signum, code, line", [
    (signal.SIGINT, 130, "hfsim campaign run: interrupted"),
    (signal.SIGTERM, 143, "hfsim campaign run: terminated (SIGTERM); what finished is kept: run the same "
                          "command to resume"),
])
def test_ctrl_c_stops_cleanly_and_resumes(config, reference, tmp_path, signum, code, line):
    """Ctrl-C (SIGINT to the terminal's process group) or a batch scheduler's SIGTERM to the group."""
    out = tmp_path / "d"
    proc = _start(f"""
        import sys
        from hfsim.campaign.store import DatasetWriter
        from hfsim.cli import main
        DatasetWriter.__init__.__kwdefaults__["shard_runs"] = 3  # shards early, so the test sees one
        DatasetWriter.__init__.__kwdefaults__["flush_interval_s"] = 1e9  # ... of 3 runs, however slow
        sys.exit(main(["campaign", "run", "paper", "--runs", "{RUNS}", "--seed", "11",
                       "--out", {str(out)!r}, "--workers", "2", "--quiet"]))
    """, tmp_path)
    _wait_for_shards(out, 1, proc)
    os.killpg(proc.pid, signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert err.decode().strip().splitlines() == [line]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["sessions"][-1]["ended"] == ("interrupted" if signum == signal.SIGINT else "terminated")
    assert manifest["runs_done"] == len(read_runs(out)) >= 3
    _assert_counts_true(out)
    cfg = config.replace(name="paper")
    _run(cfg, out, LocalExecutor(2))  # the lock was released
    pd.testing.assert_frame_equal(_runs(out), _runs(reference))


class _SleepyFlyer:
    def __init__(self):
        self.inner = fake_flyer(None, None, None)

    def fly(self, factors, seed):
        time.sleep(0.01)  # a flight that takes time, so that a signal lands mid-campaign
        return self.inner.fly(factors, seed)


def sleepy_fake(scenario, aircraft, pilot):
    """The fake flight, 10 ms each (named by import path in FlightSpec.flyer)."""
    return _SleepyFlyer()


SLEEPY = "campaign.test_executors:sleepy_fake"


@pytest.fixture
def sleepy(monkeypatch):
    """Campaigns of this process fly the sleepy fake (as the subprocess of the test does)."""
    import dataclasses

    import hfsim.campaign.run as run_module

    original = run_module.flight_spec
    monkeypatch.setattr(run_module, "flight_spec",
                        lambda c: dataclasses.replace(original(c), flyer=SLEEPY))


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_at_random_moments_leaves_true_counts_and_resumes_identically(tmp_path, signum, sleepy):
    """A stop at 10 seeded random moments of a 300-run campaign (the fake flight, 2 workers, a
    shard every 3 runs): each time what readers count equals the rows on disk, and the resume
    gives the rows of an uninterrupted campaign."""
    import random

    rng = random.Random(18 + signum)
    runs = 300
    config = load_campaign("paper").replace(name="paper", runs=runs, seed=11)
    reference = run_campaign(config, tmp_path / "ref", InlineExecutor(), quiet=True)
    stopped = 0
    for i in range(10):
        out = tmp_path / f"d{i}"
        proc = _start(f"""
            import dataclasses, sys
            import hfsim.campaign.run as run_module
            from hfsim.campaign.store import DatasetWriter
            from hfsim.cli import main
            DatasetWriter.__init__.__kwdefaults__["shard_runs"] = 3
            original = run_module.flight_spec
            run_module.flight_spec = lambda c: dataclasses.replace(original(c), flyer={SLEEPY!r})
            sys.exit(main(["campaign", "run", "paper", "--runs", "{runs}", "--seed", "11",
                           "--out", {str(out)!r}, "--workers", "2", "--quiet"]))
        """, tmp_path)
        deadline = time.monotonic() + 60
        while not (out / "manifest.json").exists():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.01)
        time.sleep(rng.uniform(0.0, 1.5))
        os.killpg(proc.pid, signum)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode in (0, 130 if signum == signal.SIGINT else 143), err
        assert "Traceback" not in err.decode() and len(err.decode().strip().splitlines()) <= 1, err
        stopped += proc.returncode != 0
        _assert_counts_true(out)
        run_campaign(config, out, InlineExecutor(), quiet=True)
        assert sorted(pq.read_table(out / "runs").column("run_id").to_pylist()) == list(range(runs))
        pd.testing.assert_frame_equal(_runs(out).drop(columns="attempt"), _runs(reference).drop(columns="attempt"))
        pd.testing.assert_frame_equal(_trajectories(out), _trajectories(reference))
    assert stopped >= 5  # most moments land mid-campaign


def test_raising_flights_fail_and_dead_workers_are_retried_once(config, reference, tmp_path):
    factory = KillingFactory(
        inner=flyer_path(RaisingWrapper(JSBSIM, raise_on=(1,))),
        marker_dir=str(tmp_path),
        kill_once=(2,),
        kill_always=(5,),
    )
    out = _run(config.replace(runs=8, flyer=flyer_path(factory)), tmp_path / "d", LocalExecutor(2))
    runs = _runs(out).set_index("run_id")
    expected = _runs(reference).set_index("run_id").loc[:7]
    assert runs.loc[1, "status"] == "failed" and runs.loc[1, "error"] == "RuntimeError: planted failure in run 1"
    assert runs.loc[2, "attempt"] == 2 and runs.loc[2, "error"] == expected.loc[2, "error"]
    assert np.array_equal(runs.loc[2, ["fpi_m", "nz_max_g"]].to_numpy(float), expected.loc[2, ["fpi_m", "nz_max_g"]].to_numpy(float), equal_nan=True)
    assert runs.loc[5, "status"] == "failed" and runs.loc[5, "attempt"] == 2
    assert runs.loc[5, "error"] == "worker process died (exit code -9) on each of 2 attempts"
    same = [0, 3, 4, 6, 7]
    pd.testing.assert_frame_equal(runs.loc[same], expected.loc[same], check_dtype=False)


def test_a_dask_worker_that_dies_is_retried_once_then_failed(config, reference, tmp_path):
    factory = KillingFactory(inner=JSBSIM, marker_dir=str(tmp_path), kill_once=(2,), kill_always=(5,))
    # one run per task, so that a death takes no other run with it (tests/campaign/test_batches.py
    # has the batches)
    executor = DaskExecutor(local_workers=2, runs_per_task=1)
    out = _run(config.replace(runs=8, flyer=flyer_path(factory)), tmp_path / "d", executor)
    runs = _runs(out).set_index("run_id")
    expected = _runs(reference).set_index("run_id").loc[:7]
    assert runs.index.tolist() == list(range(8))
    assert runs.loc[2, "attempt"] == 2 and runs.loc[2, "error"] == expected.loc[2, "error"]
    assert np.array_equal(runs.loc[2, ["fpi_m", "nz_max_g"]].to_numpy(float), expected.loc[2, ["fpi_m", "nz_max_g"]].to_numpy(float), equal_nan=True)
    assert runs.loc[5, "status"] == "failed" and runs.loc[5, "attempt"] == 2
    same = [0, 1, 3, 4, 6, 7]
    pd.testing.assert_frame_equal(runs.loc[same], expected.loc[same], check_dtype=False)


def test_a_local_dask_cluster_is_quiet_and_opens_no_dashboard(tmp_path):
    """No dashboard, nothing on port 8787, and not a line on stderr under --quiet."""
    import socket
    import threading

    from cli_helpers import run_hfsim

    free = []

    def probe():  # while the campaign's cluster is up, port 8787 must stay free
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (tmp_path / "d" / "manifest.json").exists():
            time.sleep(0.05)
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", 8787))
                free.append(True)
            except OSError:
                free.append(False)

    thread = threading.Thread(target=probe)
    thread.start()
    proc = run_hfsim("campaign", "run", "paper", "--runs", "6", "--dask-local", "1", "--out", tmp_path / "d", "--quiet")
    thread.join()
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == "", proc.stderr
    assert free == [True]


def test_a_local_dask_cluster_leaves_this_processs_environment_as_it_was(monkeypatch):
    """A Nanny writes its workers' pre-spawn environment (OPENBLAS_NUM_THREADS=1, ...) into the
    process that starts it: every process started afterwards (a `hfsim boundary predict`
    subprocess of a test, a user's own tools) then ran BLAS on one thread. It is put back."""
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "PYTHONHASHSEED"):
        monkeypatch.delenv(name, raising=False)
    before = dict(os.environ)
    with DaskExecutor(local_workers=1) as executor:
        executor.prepare(flight_spec(load_campaign("paper").replace(runs=1)))
        assert dict(os.environ) == before
    assert dict(os.environ) == before
