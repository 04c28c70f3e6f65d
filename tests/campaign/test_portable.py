"""Portable study folders (paths read from the config's folder) and extending a campaign (issue 23)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from hfsim.campaign import InlineExecutor
from hfsim.campaign.config import CampaignConfig, config_path, load_campaign
from hfsim.campaign.run import run_campaign
from hfsim.cli import main
from hfsim.dataset import config_identity, read_manifest, read_runs
from hfsim.errors import ConfigError
from hfsim.resources import resolve
from hfsim.schema import SCHEMA_IDENTITY_KEY

from .fakes import FAKE

INLINE = InlineExecutor()
AIRCRAFT_DIR = resolve("aircraft", "f16").parent


def _study(folder: Path, runs: int = 3, design: str = "mc") -> Path:
    """A study folder: its campaign config names a scenario and an aircraft beside it."""
    folder.mkdir(parents=True)
    shutil.copy(resolve("scenario", "paper"), folder / "approach.toml")
    (folder / "plane").mkdir()
    shutil.copy(AIRCRAFT_DIR / "f16.toml", folder / "plane" / "jet.toml")
    shutil.copytree(AIRCRAFT_DIR / "systems", folder / "plane" / "systems")
    (folder / "campaign.toml").write_text(
        f'[campaign]\nname = "study"\nscenario = "approach.toml"\naircraft = "plane/jet.toml"\n'
        f'runs = {runs}\nseed = 5\ndesign = "{design}"\n\n[output]\ntrajectories = false\n')
    return folder / "campaign.toml"


def _rows(folder: Path) -> pd.DataFrame:
    return read_runs(folder).to_pandas().drop(columns=["wall_time_s"])


def test_config_path_reads_a_relative_path_from_the_config_folder(tmp_path):
    assert config_path("scen.toml", tmp_path) == str(tmp_path / "scen.toml")
    assert config_path("sub/a.toml", tmp_path) == str(tmp_path / "sub" / "a.toml")
    assert config_path("paper", tmp_path) == "paper"  # a shipped name stays a name
    assert config_path("/abs/a.toml", tmp_path) == "/abs/a.toml"
    assert config_path("points.csv", tmp_path, always_path=True) == str(tmp_path / "points.csv")


def test_a_config_in_another_folder_reads_its_paths_from_there(tmp_path, monkeypatch):
    path = _study(tmp_path / "study")
    monkeypatch.chdir("/")
    config = load_campaign(path)
    assert config.scenario == str(tmp_path / "study" / "approach.toml")
    assert config.aircraft == str(tmp_path / "study" / "plane" / "jet.toml")
    # the config, its hash and its identity hold the paths as written, not where the folder lies
    assert config.to_dict()["campaign"]["scenario"] == "approach.toml"
    assert config.to_dict()["campaign"]["aircraft"] == "plane/jet.toml"
    moved = tmp_path / "moved"
    shutil.copytree(tmp_path / "study", moved)
    again = load_campaign(moved / "campaign.toml")
    assert again.config_hash() == config.config_hash() and again.identity_hash() == config.identity_hash()
    assert again.scenario == str(moved / "approach.toml")
    # replace() keeps the config's folder; a path given to it is read from the current folder
    assert config.replace(runs=9).scenario == config.scenario
    monkeypatch.chdir(tmp_path)
    assert config.replace(scenario="x.toml").scenario == str(tmp_path / "x.toml")


def test_a_design_file_is_read_from_the_config_folder(tmp_path, monkeypatch):
    from hfsim.design import factor_matrix
    from hfsim.factors import FACTOR_NAMES, table1_population

    folder = tmp_path / "study"
    folder.mkdir()
    points = factor_matrix(table1_population(), 6, "mc", 1)
    pd.DataFrame(points, columns=FACTOR_NAMES).to_csv(folder / "points.csv", index=False)
    (folder / "c.toml").write_text('[campaign]\ndesign = "file"\ndesign_file = "points.csv"\nruns = 4\nseed = 1\n')
    monkeypatch.chdir("/")
    config = load_campaign(folder / "c.toml")
    assert config.design_file == str(folder / "points.csv")
    assert config.to_dict()["campaign"]["design_file"] == "points.csv"


def test_extending_an_mc_campaign_keeps_its_rows_and_appends(tmp_path):
    config = load_campaign("paper").replace(runs=20, name="ext", flyer=FAKE)
    out = run_campaign(config, tmp_path / "d", INLINE, quiet=True)
    before = _rows(out)
    run_campaign(config.replace(runs=30), out, INLINE, quiet=True)
    after = _rows(out)
    assert len(after) == 30 and list(after["run_id"]) == list(range(30))
    pd.testing.assert_frame_equal(after.iloc[:20].reset_index(drop=True), before, check_exact=True)
    fresh = run_campaign(config.replace(runs=30), tmp_path / "fresh", INLINE, quiet=True)
    pd.testing.assert_frame_equal(after, _rows(fresh), check_exact=True)
    manifest = read_manifest(out)
    assert manifest["runs_total"] == 30 and manifest["complete"] and manifest["config"]["campaign"]["runs"] == 30
    assert manifest["identity_hash"] == config.identity_hash() == config_identity(manifest["config"])
    for shard in sorted((out / "runs").glob("part-*.parquet")):  # every session's shards carry one identity
        assert pq.read_schema(shard).metadata[SCHEMA_IDENTITY_KEY] == config.identity_hash().encode()


def test_fewer_runs_than_a_dataset_holds_are_refused(tmp_path):
    config = load_campaign("paper").replace(runs=6, name="ext", flyer=FAKE)
    out = run_campaign(config, tmp_path / "d", INLINE, quiet=True)
    with pytest.raises(ConfigError) as info:
        run_campaign(config.replace(runs=4), out, INLINE, quiet=True)
    assert str(info.value) == f"campaign.runs must be >= 6, the runs {str(out)!r} holds already; got 4"
    assert read_manifest(out)["runs_total"] == 6


@pytest.mark.parametrize("design", ["lhs", "sobol"])
def test_extending_an_lhs_or_sobol_campaign_is_refused_in_one_line(tmp_path, design, capsys):
    config = load_campaign("paper").replace(runs=8, name="ext", design=design, flyer=FAKE)
    out = run_campaign(config, tmp_path / "d", INLINE, quiet=True)
    with pytest.raises(ConfigError) as info:
        run_campaign(config.replace(runs=12), out, INLINE, quiet=True)
    assert str(info.value) == (
        f"{str(out)!r} holds 8 runs of an {design} design, which cannot be extended to 12: its points depend on "
        "the number of runs (the first runs would not be the same); use another --out")
    assert read_manifest(out)["runs_total"] == 8


def test_a_dataset_written_before_identities_resumes_when_only_runs_differ(tmp_path):
    """A manifest without identity_hash (written before it) gets the identity of its config."""
    config = load_campaign("paper").replace(runs=4, name="old", flyer=FAKE)
    out = run_campaign(config, tmp_path / "d", INLINE, quiet=True)
    path = out / "manifest.json"
    manifest = json.loads(path.read_text())
    manifest.pop("identity_hash")
    path.write_text(json.dumps(manifest))
    run_campaign(config.replace(runs=6), out, INLINE, quiet=True)
    assert len(read_runs(out)) == 6 and read_manifest(out)["identity_hash"] == config.identity_hash()


@pytest.mark.slow
@pytest.mark.jsbsim
def test_a_study_folder_runs_from_root_and_resumes_after_a_move(tmp_path, monkeypatch, capsys):
    """Real flights: the config names its scenario and aircraft beside it; run from `/`, then moved."""
    path = _study(tmp_path / "study", runs=2)
    monkeypatch.chdir("/")
    out = tmp_path / "study" / "data"
    assert main(["campaign", "run", str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    first = _rows(out)
    assert len(first) == 2 and set(first["status"]) <= {"ok", "departed"}
    assert read_manifest(out)["config_dir"] == str(tmp_path / "study")
    moved = tmp_path / "elsewhere" / "study"
    moved.parent.mkdir()
    shutil.move(tmp_path / "study", moved)
    # the moved dataset resumes (here: extended by one run) with the moved config, from `/` again
    assert main(["campaign", "run", str(moved / "campaign.toml"), "--out", str(moved / "data"), "--runs", "3",
                 "--workers", "1", "--quiet"]) == 0
    rows = _rows(moved / "data")
    assert len(rows) == 3
    pd.testing.assert_frame_equal(rows.iloc[:2].reset_index(drop=True), first, check_exact=True)
    manifest = read_manifest(moved / "data")
    assert manifest["config_dir"] == str(moved) and manifest["flight"]["scenario"] == str(moved / "approach.toml")
    assert CampaignConfig.from_dict(manifest["config"], base_dir=manifest["config_dir"]).scenario == str(
        moved / "approach.toml")


@pytest.mark.slow
@pytest.mark.jsbsim
def test_extending_a_20_run_mc_campaign_to_30_keeps_the_first_20_rows_bit_for_bit(tmp_path):
    """Real flights: 20 runs, extended to 30, against 30 runs flown at once."""
    config = load_campaign("paper").replace(runs=20, name="ext", output={"trajectories": True})
    out = run_campaign(config, tmp_path / "d", INLINE, quiet=True)
    before = _rows(out)
    run_campaign(config.replace(runs=30), out, INLINE, quiet=True)
    after = _rows(out)
    pd.testing.assert_frame_equal(after.iloc[:20].reset_index(drop=True), before, check_exact=True)
    fresh = run_campaign(config.replace(runs=30), tmp_path / "fresh", INLINE, quiet=True)
    pd.testing.assert_frame_equal(after, _rows(fresh), check_exact=True)
