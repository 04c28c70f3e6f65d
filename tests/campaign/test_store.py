"""The dataset on disk, with a fake flight: columns, manifest, shards, resume, lock, refusals."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from hfsim.campaign import DatasetWriter, InlineExecutor, LocalExecutor, fly_tasks
from hfsim.campaign.config import CampaignConfig, load_campaign
from hfsim.campaign.run import campaign_spec, campaign_tasks, run_campaign
from hfsim.campaign.store import DatasetLock
from hfsim.campaign.worker import decimate, fly_task, flyer_path
from hfsim.cli import main
from hfsim.dataset import dataset_status, load_run, read_runs, read_trajectories, row_seed
from hfsim.errors import ConfigError, DatasetError, HfsimError
from hfsim.factors import FACTOR_NAMES
from hfsim.schema import MERGED_FROM_KEY, RUN_COLUMNS, SCHEMA_HASH_KEY, TRAJECTORY_COLUMNS

from .fakes import FAKE, KillingFactory, RaisingFakeFactory

INLINE = InlineExecutor()


@pytest.fixture
def config():
    return load_campaign("paper").replace(runs=30, name="fake", flyer=FAKE)


def _fly(config, out, executor=INLINE, *, flyer=None, **kwargs):
    """Fly `config` (the fake flight, or the factory `flyer`) into `out`."""
    config = config if flyer is None else config.replace(flyer=flyer_path(flyer))
    return run_campaign(config, out, executor, quiet=True, **kwargs)


def test_dataset_layout_columns_and_manifest(tmp_path, config):
    out = _fly(config, tmp_path / "d", shard_runs=8, merge=False)
    runs = read_runs(out)
    assert runs.column_names == list(RUN_COLUMNS)
    assert runs.schema.types == [getattr(pa, t)() for t, _, _ in RUN_COLUMNS.values()]
    assert runs.column("run_id").to_pylist() == list(range(30))
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["kind"] == "campaign" and manifest["format_version"] == 2
    assert manifest["config_hash"] == campaign_spec(config).config_hash
    assert manifest["config"] == config.to_dict() and manifest["seed"] == 2014
    assert set(manifest["sessions"][0]["versions"]) >= {"hfsim", "jsbsim", "numpy", "python"}
    assert manifest["complete"] and manifest["ended_at"] and manifest["runs_done"] == 30
    assert sum(manifest["counts"].values()) == 30
    shards = sorted((out / "runs").glob("part-*.parquet"))
    assert len(shards) == 4  # 8 + 8 + 8 + 6
    for shard in shards:
        assert pq.read_schema(shard).metadata[SCHEMA_HASH_KEY] == manifest["config_hash"].encode()
        assert (out / "trajectories" / shard.name).exists()
    row = runs.to_pylist()[4]
    assert row["seed_entropy"] == "2014" and row["seed_spawn_key"] == 4 and row["attempt"] == 1
    traj = read_trajectories(out).to_pandas()
    assert list(traj.columns) == list(TRAJECTORY_COLUMNS)
    assert sorted(traj.run_id.unique()) == list(range(30))
    one = traj[traj.run_id == 4].time_s.to_numpy()
    assert np.allclose(np.diff(one)[:-1], 0.5)  # 10 Hz decimated to 2 Hz, plus the last sample


def test_a_session_merges_its_shards_and_keeps_every_row(tmp_path, config):
    unmerged = _fly(config, tmp_path / "a", shard_runs=4, merge=False)
    merged = _fly(config, tmp_path / "b", shard_runs=4)
    assert len(list((merged / "runs").glob("part-*"))) == 1
    assert len(list((merged / "trajectories").glob("part-*"))) == 1
    pd.testing.assert_frame_equal(read_runs(merged).to_pandas().drop(columns="wall_time_s"),
                                  read_runs(unmerged).to_pandas().drop(columns="wall_time_s"))
    assert read_trajectories(merged).equals(read_trajectories(unmerged))


def _legacy(out):
    """Make `out` look written before the merge journal (its manifest lacks the key)."""
    manifest = json.loads((out / "manifest.json").read_text())
    del manifest["merge_journal"]
    (out / "manifest.json").write_text(json.dumps(manifest))


def _fake_merge(out, names, subs=("trajectories", "runs"), merged="part-zz-m0001.parquet", listed=None):
    for sub in subs:  # the merged shards landed; the sources were not removed
        table = pa.concat_tables([pq.read_table(out / sub / n) for n in names])
        meta = {**table.schema.metadata, MERGED_FROM_KEY: json.dumps(listed or names).encode()}
        pq.write_table(table.replace_schema_metadata(meta), out / sub / merged)


def test_a_legacy_merge_cut_short_is_finished_on_the_next_start(tmp_path, config):
    out = _fly(config, tmp_path / "d", shard_runs=10, merge=False)
    names = sorted(p.name for p in (out / "runs").glob("part-*"))
    _legacy(out)
    _fake_merge(out, names)
    _fly(config, out)  # opens, cleans, finds every run done
    assert [p.name for p in (out / "runs").glob("part-*")] == ["part-zz-m0001.parquet"]
    assert read_runs(out).column("run_id").to_pylist() == list(range(30))


def test_a_legacy_kill_between_the_merged_shards_keeps_every_trajectory(tmp_path, config):
    """Issue 19's data loss: killed after the merged trajectories shard, before the runs one."""
    out = _fly(config, tmp_path / "d", shard_runs=10, merge=False)
    before = read_trajectories(out)
    names = sorted(p.name for p in (out / "runs").glob("part-*"))
    _legacy(out)
    _fake_merge(out, names, subs=("trajectories",))
    _fly(config, out)
    assert read_trajectories(out).equals(before)
    assert sorted(read_trajectories(out).to_pandas().run_id.unique()) == list(range(30))


def test_a_legacy_merged_shard_without_its_sources_rows_is_dropped(tmp_path, config):
    out = _fly(config, tmp_path / "d", shard_runs=10, merge=False)
    names = sorted(p.name for p in (out / "runs").glob("part-*"))
    _legacy(out)
    _fake_merge(out, names[:2], listed=names)  # claims three sources, holds two
    _fly(config, out, merge=False)
    assert sorted(p.name for p in (out / "runs").glob("part-*")) == names  # the sources stay
    assert read_runs(out).column("run_id").to_pylist() == list(range(30))


@pytest.mark.parametrize("bad", ["../../victim.txt", "/VICTIM", "sub/x.parquet", "..", "a\\b"])
@pytest.mark.parametrize("legacy", [True, False])
def test_merged_from_naming_a_path_is_refused_and_touches_nothing(tmp_path, config, bad, legacy):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    out = _fly(config, tmp_path / "d", shard_runs=10, merge=False)
    names = sorted(p.name for p in (out / "runs").glob("part-*"))
    if legacy:
        _legacy(out)
    bad = bad.replace("/VICTIM", str(victim))
    (out / "sub").mkdir()
    (out / "sub" / "x.parquet").write_text("also mine")
    _fake_merge(out, names, listed=[names[0], bad])
    files = sorted(p for p in tmp_path.rglob("*") if p.is_file() and p.name != ".lock")
    with pytest.raises(DatasetError, match="must be a file name .*nothing was removed"):
        _fly(config, out)
    assert sorted(p for p in tmp_path.rglob("*") if p.is_file() and p.name != ".lock") == files
    assert victim.read_text() == "keep me"


def test_a_merge_journal_is_completed_or_undone_on_the_next_start(tmp_path, config):
    for state in ("writing", "committed"):
        out = _fly(config, tmp_path / state, shard_runs=10, merge=False)
        reference = read_runs(out).to_pandas()
        names = sorted(p.name for p in (out / "runs").glob("part-*"))
        _fake_merge(out, names)
        journal = {"state": state, "merged": "part-zz-m0001.parquet", "sources": names}
        (out / ".merge-journal.json").write_text(json.dumps(journal))
        # readers already see each run once, in the middle of the merge
        pd.testing.assert_frame_equal(read_runs(out).to_pandas(), reference)
        assert dataset_status(out)["runs_done"] == 30
        _fly(config, out, merge=False)
        left = sorted(p.name for p in (out / "runs").glob("part-*"))
        assert left == (names if state == "writing" else ["part-zz-m0001.parquet"])
        assert not (out / ".merge-journal.json").exists()
        pd.testing.assert_frame_equal(read_runs(out).to_pandas(), reference)


def test_rows_match_the_design_and_seeds(tmp_path, config):
    with LocalExecutor(2) as executor:
        out = _fly(config, tmp_path / "d", executor)
    runs = read_runs(out).to_pylist()
    for task, row in zip(campaign_tasks(config), runs):
        assert tuple(row[n] for n in FACTOR_NAMES) == task.factors
        assert row_seed(row).spawn_key == task.seed().spawn_key
        assert row == {**fly_task(task).row, "wall_time_s": row["wall_time_s"]}


def test_a_flight_that_raises_is_a_failed_row(tmp_path, config):
    out = _fly(config.replace(runs=6), tmp_path / "d", flyer=RaisingFakeFactory((1, 4)))
    rows = {r["run_id"]: r for r in read_runs(out).to_pylist()}
    assert [i for i, r in rows.items() if r["status"] == "failed"] == [1, 4]
    assert rows[4]["error"] == "RuntimeError: planted failure in run 4"
    assert rows[4]["fpi_m"] is None and rows[3]["status"] in ("ok", "departed")
    assert sorted(read_trajectories(out).to_pandas().run_id.unique()) == [0, 2, 3, 5]


def test_resume_flies_only_missing_runs_and_drops_half_written_batches(tmp_path, config):
    out = _fly(config, tmp_path / "d", shard_runs=5, merge=False)
    reference = read_runs(out).drop_columns(["wall_time_s"])
    shards = sorted((out / "runs").glob("part-*.parquet"))
    lost = pq.read_table(shards[2]).column("run_id").to_pylist()
    shards[2].unlink()  # as if killed between the trajectory rename and the runs rename
    (out / "runs" / ".part-x.parquet.123.tmp").write_bytes(b"half a shard")
    (out / ".manifest.json.999.tmp").write_text("{")  # a dead session's manifest in the making
    assert dataset_status(out)["runs_done"] == 25 and not dataset_status(out)["complete"]
    _fly(config, out, shard_runs=5)
    runs = read_runs(out)
    assert runs.column("run_id").to_pylist() == list(range(30))
    pd.testing.assert_frame_equal(runs.drop_columns(["wall_time_s"]).to_pandas(), reference.to_pandas())
    traj = read_trajectories(out).to_pandas()
    assert sorted(traj.run_id.unique()) == list(range(30))
    assert not traj.duplicated(["run_id", "time_s"]).any()
    assert not list((out / "runs").glob(".*")) and not list(out.glob(".manifest*"))
    manifest = json.loads((out / "manifest.json").read_text())
    assert [s["runs_flown"] for s in manifest["sessions"]] == [30, len(lost)]
    assert all("versions" in s for s in manifest["sessions"])  # appended, not overwritten


def test_a_complete_dataset_is_left_alone(tmp_path, config):
    out = _fly(config, tmp_path / "d")
    before = sorted(p.name for p in (out / "runs").iterdir())
    _fly(config, out)
    assert sorted(p.name for p in (out / "runs").iterdir()) == before
    assert len(json.loads((out / "manifest.json").read_text())["sessions"]) == 1  # nothing flown: no session


def test_a_changed_config_is_refused(tmp_path, config):
    out = _fly(config.replace(runs=3), tmp_path / "d")
    with pytest.raises(ConfigError) as info:
        _fly(config.replace(runs=3, seed=5), out)
    assert str(info.value) == (
        f"{str(out)!r} holds a campaign with another config (campaign.seed is 2014 there, 5 here); "
        "use another --out, or the dataset's own config to resume it")


@pytest.mark.jsbsim
def test_an_edited_scenario_file_is_refused_on_resume(tmp_path):
    """The config names the scenario by path; its content is what the dataset is tied to."""
    from hfsim.resources import resolve

    scenario = tmp_path / "mine.toml"
    shutil.copy(resolve("scenario", "paper"), scenario)
    config = load_campaign("paper").replace(runs=4, scenario=str(scenario))
    out = run_campaign(config, tmp_path / "d", INLINE, quiet=True)  # real flights
    scenario.write_text(scenario.read_text().replace("level_duration_s = 30.0", "level_duration_s = 1200.0"))
    with pytest.raises(ConfigError, match=r"was flown with other inputs than these \(scenario mine.toml was "
                                          r"[0-9a-f]{12}\.\.\., is [0-9a-f]{12}\.\.\.\)"):
        run_campaign(config, out, INLINE, quiet=True)


def test_a_second_writer_is_refused(tmp_path, config):
    folder = tmp_path / "d"
    folder.mkdir()
    lock = DatasetLock(folder)
    lock.acquire()
    try:
        with pytest.raises(DatasetError, match=r"is being written by another process \(pid \d+ on .*\)"):
            _fly(config, folder)
    finally:
        lock.release()
    _fly(config.replace(runs=2), folder)


def test_a_folder_that_is_not_a_dataset_is_refused(tmp_path, config):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(DatasetError, match="is not empty and is not an hfsim dataset"):
        _fly(config, tmp_path)


def test_a_new_folder_whose_first_write_failed_is_not_refused_later(tmp_path, config):
    """What a failed first write leaves (the lock, empty shard folders, a temporary manifest)
    does not make the folder 'not a dataset'."""
    folder = tmp_path / "d"
    (folder / "runs").mkdir(parents=True)
    (folder / "trajectories").mkdir()
    (folder / ".lock").write_text("pid 1")
    (folder / ".manifest.json.4242.tmp").write_text("{")
    _fly(config.replace(runs=3), folder)
    assert dataset_status(folder)["complete"]


def test_a_stored_run_with_other_factors_is_refused(tmp_path, config):
    out = _fly(config.replace(runs=4), tmp_path / "d")
    tasks = campaign_tasks(config.replace(runs=4))
    from dataclasses import replace

    tasks[2] = replace(tasks[2], factors=(0.5,) * 6)
    with DatasetWriter(out, campaign_spec(config.replace(runs=4))) as store:
        with pytest.raises(DatasetError, match="run 2 of .* was flown with other factor values or another seed"):
            fly_tasks(tasks, store, INLINE)


def test_load_run_gives_config_and_row(tmp_path, config):
    out = _fly(config.replace(runs=4), tmp_path / "d")
    manifest, row = load_run(out, 2)
    loaded = CampaignConfig.from_dict(manifest["config"])
    assert loaded == config.replace(runs=4)
    assert row["run_id"] == 2 and set(row) == set(RUN_COLUMNS)
    task = campaign_tasks(loaded, [2])[0]
    assert fly_task(task).row["fpi_m"] == row["fpi_m"]
    with pytest.raises(ConfigError, match=r"run_id must be in 0 \.\. 3; got 9"):
        load_run(out, 9)
    with pytest.raises(DatasetError, match="has no manifest.json"):
        load_run(tmp_path, 0)


def test_status_command(tmp_path, config, capsys):
    out = _fly(config.replace(runs=5), tmp_path / "d")
    assert main(["campaign", "status", str(out)]) == 0
    text = capsys.readouterr().out
    assert "runs      5/5 done: ok" in text and "state     complete" in text and "runs/s" in text


def test_status_shows_a_killed_session(tmp_path, config, capsys):
    out = _fly(config.replace(runs=5), tmp_path / "d")
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["sessions"][0]["ended"] = "running"  # what a SIGKILL leaves
    (out / "manifest.json").write_text(json.dumps(manifest))
    assert dataset_status(out)["session_endings"] == ["killed"]
    assert main(["campaign", "status", str(out)]) == 0
    assert "killed" in capsys.readouterr().out


def test_executor_arguments_are_checked():
    from hfsim.campaign import DaskExecutor, make_executor

    with pytest.raises(ConfigError, match="give one of workers, scheduler and dask_local; got workers and dask_local"):
        make_executor(workers=1, dask_local=2)
    with pytest.raises(ConfigError, match=r"^workers must be an integer >= 1 and <= 4096; got 0$"):
        LocalExecutor(0)
    with pytest.raises(ConfigError, match=r"^scheduler must be an address like 'tcp://HOST:PORT'; got 'localhost'$"):
        DaskExecutor("localhost")


def test_decimate_keeps_one_sample_per_period_and_the_last():
    t = np.arange(0.0, 10.05, 0.1)
    kept = decimate({"time_s": t, "x": t * 2}, 2.0)
    assert np.allclose(kept["time_s"], np.arange(0.0, 10.01, 0.5))
    assert np.allclose(kept["x"], kept["time_s"] * 2)
    assert len(decimate({"time_s": t}, 100.0)["time_s"]) == len(t)


def test_workers_that_die_before_any_run_stop_the_campaign(tmp_path, config):
    factory = KillingFactory(inner=FAKE, marker_dir=str(tmp_path), kill_always=tuple(range(30)))
    with LocalExecutor(2) as executor:
        with pytest.raises(HfsimError, match=r"^worker processes die before they return any run \(worker process died"):
            _fly(config, tmp_path / "d", executor, flyer=factory)
    assert len(read_runs(tmp_path / "d")) == 0


def test_one_executor_serves_several_datasets(tmp_path, config):
    """The processes start once and fly batch after batch (the stages of a study)."""
    with LocalExecutor(2) as executor:
        a = _fly(config.replace(runs=5), tmp_path / "a", executor)
        pids = [s.process.pid for s in executor._slots]
        b = _fly(config.replace(runs=7, seed=3), tmp_path / "b", executor)
        assert [s.process.pid for s in executor._slots] == pids and len(pids) == 2
    assert dataset_status(a)["complete"] and dataset_status(b)["complete"]


@pytest.mark.jsbsim
def test_trajectory_signals_round_trip_from_config_to_dataset(tmp_path):
    signals = ["altitude_m", "alpha_rad", "pitch_rate_rad_s", "nz_g", "throttle_norm", "elevator_deg"]
    config = load_campaign("paper").replace(runs=2, output={"trajectory_signals": signals})
    assert CampaignConfig.from_dict(config.to_dict()) == config
    assert config.to_dict()["output"]["trajectory_signals"] == signals
    out = run_campaign(config, tmp_path / "d", INLINE, quiet=True)
    traj = read_trajectories(out)
    assert traj.column_names == ["run_id", "time_s", "reference_altitude_m", *signals]
    assert json.loads((out / "manifest.json").read_text())["flight"]["signals"] == signals
    from hfsim.campaign.config import check_names

    with pytest.raises(ConfigError, match=r"unknown signal in campaign.output.trajectory_signals \(aircraft 'f16'\) 'nz'; did you mean 'nz_g'\?"):
        check_names(config.replace(output={"trajectory_signals": ["nz"]}))


def test_several_datasets_fly_at_once_to_the_same_rows(tmp_path, config):
    """fly_batches interleaves datasets on one executor; each gets exactly its own runs."""
    from hfsim.campaign import fly_batches

    a, b = config.replace(runs=7, name="a"), config.replace(runs=5, seed=9, name="b")
    alone = [_fly(c, tmp_path / f"alone-{c.name}") for c in (a, b)]
    with LocalExecutor(2) as executor, DatasetWriter(tmp_path / "a", campaign_spec(a)) as sa, \
            DatasetWriter(tmp_path / "b", campaign_spec(b)) as sb:
        fly_tasks(campaign_tasks(a, [0, 1]), sa, executor)  # a part of a first
        results = fly_batches([(campaign_tasks(a), sa),
                               (campaign_tasks(b), sb)], executor)
    for together, single in zip((tmp_path / "a", tmp_path / "b"), alone):
        pd.testing.assert_frame_equal(read_runs(together).to_pandas().drop(columns="wall_time_s"),
                                      read_runs(single).to_pandas().drop(columns="wall_time_s"))
    assert [len(r[0]) for r in results] == [7, 5]
