"""The c172p and b737 fly their golden rows bit for bit (tests/golden/README.md, "Other airframes").

Recorded with one worker, flown here with two: the same config and seed give the same rows and
trajectories on any worker count."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from hfsim.campaign import LocalExecutor, load_campaign, run_campaign
from hfsim.dataset import read_runs, read_trajectories

pytestmark = [pytest.mark.slow, pytest.mark.jsbsim]

GOLDEN = Path(__file__).parent / "golden"


@pytest.mark.parametrize("name", ["c172p", "b737"])
def test_the_new_airframes_fly_their_golden_rows_bit_for_bit(name, tmp_path):
    config = load_campaign(GOLDEN / f"{name}.toml")
    assert config.scenario == f"{name}_cruise"  # the aircraft's default_scenario
    with LocalExecutor(2) as executor:
        out = run_campaign(config, tmp_path / name, executor, quiet=True)
    golden_runs = pq.read_table(GOLDEN / f"{name}-runs.parquet").to_pandas()
    golden_traj = pq.read_table(GOLDEN / f"{name}-trajectories.parquet").to_pandas()
    runs = read_runs(out).to_pandas().sort_values("run_id").reset_index(drop=True)
    pd.testing.assert_frame_equal(runs[golden_runs.columns], golden_runs, check_exact=True)
    traj = read_trajectories(out).to_pandas().sort_values(["run_id", "time_s"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(traj[golden_traj.columns], golden_traj, check_exact=True)
