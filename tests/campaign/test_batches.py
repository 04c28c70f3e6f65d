"""Runs in batches per task (``--runs-per-task K``): the same rows for any K on any executor, and a
worker that dies loses at most its batch."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow.dataset as pads
import pytest

from cli_helpers import assert_one_line_error, run_hfsim
from hfsim.campaign import DaskExecutor, LocalExecutor, make_executor
from hfsim.campaign.config import load_campaign
from hfsim.campaign.executors import DEFAULT_RUN_COST_S, TARGET_TASK_S, runs_per_task
from hfsim.campaign.run import run_campaign
from hfsim.campaign.worker import flyer_path
from hfsim.dataset import read_runs
from hfsim.errors import ConfigError

from .fakes import JSBSIM, KillingFactory


def test_the_default_lasts_the_target_and_spreads_a_batch_over_the_workers():
    assert runs_per_task(10**6, 2, 0.1) == round(TARGET_TASK_S / 0.1)
    assert runs_per_task(10**6, 2, None) == round(TARGET_TASK_S / DEFAULT_RUN_COST_S)
    assert runs_per_task(10**6, 2, 100.0) == 1
    # a round of 8 flights on 4 workers: tasks of 1, so that every worker gets two
    assert runs_per_task(8, 4, 0.01) == 1
    assert runs_per_task(8, 2, 0.01) == 2
    assert runs_per_task(9, 2, 0.01) == 3
    assert runs_per_task(8, 2, 0.01, fixed=7) == 7  # asked for: kept


def test_zero_runs_per_task_is_refused_in_one_line():
    with pytest.raises(ConfigError, match=r"^runs_per_task must be an integer >= 1 .*got 0$"):
        make_executor(workers=1, runs_per_task=0)
    proc = run_hfsim("campaign", "run", "paper", "--out", "unused", "--runs-per-task", "0")
    assert_one_line_error(proc, "--runs-per-task", "got '0'")


@pytest.fixture(scope="module")
def config():
    return load_campaign("paper").replace(name="batches", runs=12, seed=5)


def _flown(config, folder, executor, **kwargs) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Fly `config` into `folder`; its runs (by run_id, without wall_time_s) and trajectories."""
    with executor:
        out = run_campaign(config, folder, executor, quiet=True, **kwargs)
    runs = read_runs(out).to_pandas().drop(columns=["wall_time_s"]).set_index("run_id").sort_index()
    trajectories = pads.dataset(str(out / "trajectories"), format="parquet").to_table().to_pandas()
    return runs, trajectories.sort_values(["run_id", "time_s"], ignore_index=True)


@pytest.fixture(scope="module")
def reference(config, tmp_path_factory):
    """One local worker, one run per task."""
    return _flown(config, tmp_path_factory.mktemp("ref") / "d", LocalExecutor(1, runs_per_task=1))


@pytest.mark.slow
@pytest.mark.jsbsim
@pytest.mark.parametrize("k", [1, 7, 100])
@pytest.mark.parametrize("where", ["local", "dask"])
def test_rows_and_trajectories_are_bit_identical_for_any_k(where, k, config, reference, tmp_path):
    executor = LocalExecutor(2, runs_per_task=k) if where == "local" else DaskExecutor(local_workers=2, runs_per_task=k)
    runs, trajectories = _flown(config, tmp_path / "d", executor)
    pd.testing.assert_frame_equal(runs, reference[0], check_exact=True)
    pd.testing.assert_frame_equal(trajectories, reference[1], check_exact=True)


def _values(frame: pd.DataFrame) -> pd.DataFrame:
    return frame.drop(columns=["attempt"])


@pytest.mark.slow
@pytest.mark.jsbsim
def test_a_local_worker_that_dies_loses_only_the_run_it_was_flying(config, reference, tmp_path):
    factory = KillingFactory(inner=JSBSIM, marker_dir=str(tmp_path), kill_once=(2,), kill_always=(5,))
    runs, _ = _flown(config.replace(runs=8, flyer=flyer_path(factory)), tmp_path / "d", LocalExecutor(2, runs_per_task=4))
    expected = reference[0].loc[:7]
    assert runs.index.tolist() == list(range(8))
    assert runs["attempt"].to_dict() == {0: 1, 1: 1, 2: 2, 3: 1, 4: 1, 5: 2, 6: 1, 7: 1}
    assert runs.loc[5, "status"] == "failed"
    assert runs.loc[5, "error"] == "worker process died (exit code -9) on each of 2 attempts"
    same = [0, 1, 2, 3, 4, 6, 7]
    pd.testing.assert_frame_equal(_values(runs.loc[same]), _values(expected.loc[same]), check_dtype=False)


@pytest.mark.slow
@pytest.mark.jsbsim
def test_a_dask_worker_that_dies_loses_its_batch_which_flies_again_one_run_per_task(config, reference, tmp_path):
    # tasks [0..3] and [4..7]: each dies once (run 2's first attempt, run 5's every attempt); their
    # runs fly again alone with attempt 2, and run 5, which kills its worker again, fails alone
    factory = KillingFactory(inner=JSBSIM, marker_dir=str(tmp_path), kill_once=(2,), kill_always=(5,))
    executor = DaskExecutor(local_workers=2, runs_per_task=4)
    runs, _ = _flown(config.replace(runs=8, flyer=flyer_path(factory)), tmp_path / "d", executor)
    expected = reference[0].loc[:7]
    assert runs.index.tolist() == list(range(8))
    assert (runs["attempt"] == 2).all()
    assert runs.loc[5, "status"] == "failed"
    assert runs.loc[5, "error"].endswith("on each of 2 attempts")
    same = [0, 1, 2, 3, 4, 6, 7]
    pd.testing.assert_frame_equal(_values(runs.loc[same]), _values(expected.loc[same]), check_dtype=False)
    assert np.array_equal(runs.loc[same, "fpi_m"].to_numpy(float), expected.loc[same, "fpi_m"].to_numpy(float),
                          equal_nan=True)
