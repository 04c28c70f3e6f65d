"""Labels on any metric column (`hfsim analyze --label-column`), by the column's direction."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from hfsim.analysis.labels import label_runs
from hfsim.analysis.regions import Region, read_region
from hfsim.dataset import Dataset
from hfsim.errors import ConfigError
from hfsim.factors import FACTOR_NAMES


def _dataset(metrics=None):
    rng = np.random.default_rng(1)
    n = 40
    frame = pd.DataFrame({name: rng.uniform(0.1, 1.0, n) for name in FACTOR_NAMES})
    frame.insert(0, "run_id", np.arange(n))
    frame["fpi_m"] = rng.uniform(0, 10, n)
    frame["nz_min_g"] = np.linspace(-2.0, 0.9, n)
    frame["glideslope_rms_dots"] = np.linspace(0.0, 1.0, n)
    frame["status"] = ["ok"] * (n - 2) + ["departed", "failed"]
    manifest = {"format": "hfsim-dataset", **({"metrics": metrics} if metrics else {})}
    return Dataset.from_frame(frame, manifest=manifest)


def test_a_lower_is_worse_column_labels_high_values_good():
    lab = label_runs(_dataset(), fpm_m=0.0, column="nz_min_g")
    values = lab.runs["nz_min_g"].to_numpy()
    assert lab.column == "nz_min_g" and lab.worse == "lower" and lab.unit == "g"
    ok = (lab.runs["status"] == "ok").to_numpy()
    assert np.array_equal(lab.good, ok & (values >= 0.0))
    assert not lab.runs.loc[lab.runs["status"] == "departed", "good"].any()


def test_a_recorded_metric_by_its_manifest_direction_and_poor_fraction():
    ds = _dataset({"glideslope_rms_dots": {"worse": "higher", "unit": "dots"}})
    lab = label_runs(ds, poor_fraction=0.5, column="glideslope_rms_dots")
    assert lab.unit == "dots" and lab.poor_fraction == 0.5
    assert lab.n_poor == pytest.approx(0.5 * 39, abs=1)  # failed runs are left out
    good_values = lab.runs.loc[lab.good, "glideslope_rms_dots"]
    assert good_values.max() <= lab.fpm_m < lab.runs.loc[~lab.good & (lab.runs["status"] == "ok"),
                                                           "glideslope_rms_dots"].min()


def test_a_column_that_is_no_metric_is_one_line():
    with pytest.raises(ConfigError) as info:
        label_runs(_dataset(), fpm_m=1.0, column="glideslope_rms_dots")  # not recorded as a metric
    assert str(info.value).startswith("--label-column must be a metric column of the runs table (fpi_m, ")
    assert str(info.value).endswith("got 'glideslope_rms_dots'")


def test_region_files_carry_the_column(tmp_path):
    region = Region("prim", {"dwell_time_s": (0.1, 0.5)}, fpm_m=0.3, label_column="glideslope_rms_dots")
    for fmt in ("hfsim-region", "hfsim-box"):
        back = read_region(region.write(tmp_path / f"{fmt}.json", format=fmt))
        assert back.label_column == "glideslope_rms_dots"
    plain = Region("prim", {"dwell_time_s": (0.1, 0.5)}, fpm_m=3.0)
    assert "label_column" not in plain.to_dict()  # files of FPI labels stay as they were


@pytest.mark.slow
def test_analyze_on_a_recorded_metric_then_validate_on_the_same_column(tmp_path):
    """A real approach campaign (JSBSim, Parquet): analyze on glideslope_rms_dots; hfsim validate
    labels its campaign on the same column (here the original dataset, --analyze-only)."""
    import json

    from cli_helpers import assert_one_line_error, run_hfsim

    from hfsim.campaign.config import load_campaign
    from hfsim.campaign.run import run_campaign
    from hfsim.dataset import read_runs

    data = tmp_path / "approach"
    run_campaign(load_campaign("approach").replace(runs=40), data, quiet=True)
    out = tmp_path / "analysis"
    proc = run_hfsim("analyze", data, "--out", out, "--label-column", "glideslope_rms_dots", "--bootstrap", 50,
                     "--permutations", 50, "--feature-repeats", 0, "--no-figures", "--quiet")
    assert proc.returncode == 0, proc.stderr
    recorded = json.loads((out / "analysis.json").read_text())
    assert (recorded["label_column"], recorded["worse"], recorded["unit"]) == ("glideslope_rms_dots", "higher", "dots")
    box = json.loads((out / "box.json").read_text())
    assert box["label_column"] == "glideslope_rms_dots"
    proc = run_hfsim("validate", data, "--region", out / "box.json", "--out", data, "--analyze-only",
                     "--report", tmp_path / "report", "--quiet")
    assert proc.returncode == 0, proc.stderr
    row = pd.read_csv(tmp_path / "report" / "validations.csv").iloc[0]
    runs = read_runs(data).to_pandas()
    region = read_region(out / "box.json")
    inside = runs[region.contains(runs)]
    good = (inside["status"] == "ok") & (inside["glideslope_rms_dots"] <= box["fpm_m"])
    assert (int(row["runs"]), int(row["good"])) == (len(inside), int(good.sum()))
    assert_one_line_error(run_hfsim("analyze", data, "--out", tmp_path / "bad", "--label-column", "run_id"),
                          "--label-column must be a metric column of the runs table", "got 'run_id'")
