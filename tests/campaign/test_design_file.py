"""design = "file": a campaign flies exactly the rows of a Parquet or CSV file, in file order;
a file with a missing column, a non-finite value or a value outside a factor's range is refused in
one line naming the column and the row, before any flight."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from cli_helpers import assert_one_line_error, run_hfsim

from hfsim.campaign import InlineExecutor, load_campaign, run_campaign
from hfsim.dataset import read_runs
from hfsim.design import read_design_file
from hfsim.errors import ConfigError
from hfsim.factors import FACTOR_NAMES, table1_population, table2_baseline

from .fakes import FAKE


def _points(n=7, seed=4) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    return pd.DataFrame({name: spec.ppf(rng.random(n)) for name, spec in table1_population().items()})


def _config(tmp_path, points: pd.DataFrame, suffix=".parquet", extra=""):
    path = tmp_path / f"points{suffix}"
    if suffix == ".parquet":
        points.to_parquet(path, index=False)
    else:
        points.to_csv(path, index=False)
    toml = tmp_path / "c.toml"
    toml.write_text(f'[campaign]\nname = "f"\nseed = 3\ndesign = "file"\ndesign_file = "{path.name}"\n'
                    f'flyer = "{FAKE}"\n{extra}')
    return toml


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_a_file_design_flies_exactly_its_rows_in_file_order(tmp_path, suffix):
    points = _points()[list(reversed(FACTOR_NAMES))].assign(note="ignored")  # any column order, extra columns
    config = load_campaign(_config(tmp_path, points, suffix))
    assert config.runs == 7 and config.design == "file"
    out = run_campaign(config, tmp_path / "d", InlineExecutor(), quiet=True)
    runs = read_runs(out).to_pandas()
    assert runs["run_id"].tolist() == list(range(7))
    np.testing.assert_array_equal(runs[list(FACTOR_NAMES)].to_numpy(), points[list(FACTOR_NAMES)].to_numpy())


def test_runs_takes_the_first_rows_and_may_not_exceed_the_file(tmp_path):
    toml = _config(tmp_path, _points(), extra="runs = 3\n")
    assert load_campaign(toml).runs == 3
    toml.write_text(toml.read_text().replace("runs = 3", "runs = 9"))
    with pytest.raises(ConfigError, match=r"^campaign.runs must be an integer >= 1 and <= 7; got 9$"):
        load_campaign(toml)


def test_an_edited_design_file_is_refused_on_resume(tmp_path):
    points = _points()
    toml = _config(tmp_path, points)
    out = run_campaign(load_campaign(toml), tmp_path / "d", InlineExecutor(), quiet=True)
    points.iloc[2, 0] = 0.3
    points.to_parquet(tmp_path / "points.parquet", index=False)
    with pytest.raises(ConfigError, match=r"was flown with other inputs than these \(design file points.parquet was"):
        run_campaign(load_campaign(toml), out, InlineExecutor(), quiet=True)


@pytest.mark.parametrize("damage, fragment", [
    (lambda p: p.drop(columns="reaction_time_s"), "must have a column 'reaction_time_s'"),
    (lambda p: p.rename(columns={"reaction_time_s": "reaction_time"}),
     "must have a column 'reaction_time_s' (is 'reaction_time' a misspelling?)"),
    (lambda p: p.assign(altitude_threshold_m=[1.0, 2.0, np.nan, 3.0, 4.0, 5.0, 6.0]),
     "row 2, column altitude_threshold_m must be a finite number; got nan"),
    (lambda p: p.assign(dwell_time_s=[0.3, 0.3, 0.3, 0.3, -0.2, 0.3, 0.3]),
     "row 4, column dwell_time_s must be >= 0.01 and <= 10 [s]; got -0.2"),
    (lambda p: p.assign(pitch_observation_error_rad=np.inf), "row 0, column pitch_observation_error_rad must be a finite number"),
    (lambda p: p.iloc[:0], "must have at least one row; got none"),
])
@pytest.mark.slow
def test_a_bad_design_file_is_one_line_through_the_cli(tmp_path, damage, fragment):
    toml = _config(tmp_path, damage(_points()), ".csv")
    assert_one_line_error(run_hfsim("campaign", "run", toml, "--out", tmp_path / "d"), "points.csv", fragment)
    assert not (tmp_path / "d").exists()  # refused before anything was written


def test_design_file_needs_design_file_and_the_other_way_round(tmp_path):
    toml = tmp_path / "c.toml"
    toml.write_text('[campaign]\nname = "f"\nseed = 3\nruns = 4\ndesign_file = "x.csv"\n')
    with pytest.raises(ConfigError, match='campaign.design_file must be given only with design = "file"'):
        load_campaign(toml)
    toml.write_text('[campaign]\nname = "f"\nseed = 3\ndesign = "file"\n')
    with pytest.raises(ConfigError, match="campaign.design_file must be given"):
        load_campaign(toml)
    toml.write_text('[campaign]\nname = "f"\nseed = 3\ndesign = "file"\ndesign_file = "nowhere.csv"\n')
    with pytest.raises(ConfigError, match="campaign.design_file .*nowhere.csv' does not exist"):
        load_campaign(toml)
    assert table2_baseline()  # (the baseline is unrelated: a design file needs no baseline)


def test_a_duplicated_column_is_refused_naming_it(tmp_path):
    """pandas renames a CSV's second 'x' to 'x.1' and pyarrow cannot pick one: both refused, by name."""
    points = _points()
    toml = _config(tmp_path, points, ".csv")
    csv = tmp_path / "points.csv"
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join([lines[0] + ",dwell_time_s"] + [line + ",9.0" for line in lines[1:]]) + "\n")
    assert_one_line_error(run_hfsim("campaign", "run", toml, "--out", tmp_path / "d"), "points.csv",
                          "must name each column once; got the column 'dwell_time_s' 2 times")
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(points, preserve_index=False)
    pq.write_table(table.append_column("reaction_time_s", pa.array([0.3] * len(points))), tmp_path / "twice.parquet")
    with pytest.raises(ConfigError, match=r"^design_file 'twice.parquet' must name each column once; got the column "
                       r"'reaction_time_s' 2 times$"):
        read_design_file(tmp_path / "twice.parquet")


@pytest.mark.slow
@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_a_boolean_column_is_not_a_number(tmp_path, suffix):
    """True was flown as a dwell of 1.0 s."""
    points = _points().assign(dwell_time_s=[True, False] * 3 + [True])
    toml = _config(tmp_path, points, suffix)
    assert_one_line_error(run_hfsim("campaign", "run", toml, "--out", tmp_path / "d"), f"points{suffix}",
                          "column dwell_time_s must be numbers, not booleans; got True")
    assert not (tmp_path / "d").exists()


def test_a_text_column_is_refused_even_when_it_reads_as_numbers(tmp_path):
    points = _points()
    points["reaction_time_s"] = points["reaction_time_s"].map(repr)
    points.to_parquet(tmp_path / "text.parquet", index=False)
    with pytest.raises(ConfigError, match=r"^design_file 'text.parquet', column reaction_time_s must be a numeric "
                       r"column, not text; got "):
        read_design_file(tmp_path / "text.parquet")
