"""Validation campaigns inside a region, through the real machinery with analytic fake flights (and
one real `hfsim validate` run): the pilots are drawn inside the region, the good ratio is judged
against the region's claimed densities, the dataset resumes, bad input is one line."""

from __future__ import annotations

import numpy as np
import pytest
from cli_helpers import assert_one_line_error, run_hfsim

from hfsim.analysis import Box, as_region, paper_region
from hfsim.campaign import InlineExecutor, load_campaign, run_campaign
from hfsim.campaign.worker import flyer_path
from hfsim.dataset import read_manifest, read_runs
from hfsim.errors import ConfigError
from hfsim.studies.validation import run_region_validation

from .analytic import AnalyticFactory

FACTORY = AnalyticFactory("linear", fpm_m=10.0, beta=0.5)  # poor where u_1 (e_theta) > 0.5


@pytest.fixture
def original(tmp_path):
    config = load_campaign("paper").replace(name="orig", runs=60, output={"trajectories": False},
                                            flyer=flyer_path(FACTORY))
    return run_campaign(config, tmp_path / "orig", InlineExecutor(), quiet=True)


def _validate(original, region, out, **kwargs):
    """The validation flies the original's flight: its config names the analytic flyer."""
    return run_region_validation(original, region, out, InlineExecutor(), quiet=True, **kwargs)


def test_pilots_are_drawn_inside_the_region_and_judged_against_its_claims(original, tmp_path):
    box = as_region(Box({"pitch_observation_error_rad": (-0.05, 0.0)}, fpm_m=10.0), name="safe")
    result = _validate(original, box, tmp_path / "v", runs=40, seed=3)
    runs = read_runs(tmp_path / "v").to_pandas()
    assert len(runs) == 40 and (runs["pitch_observation_error_rad"] <= 0.0).all()
    assert result.runs == 40 and result.good == 40 and result.good_ratio == 1.0  # u_1 <= 0 < 0.5: all good
    assert result.ci_low < 1.0 == result.ci_high
    assert read_manifest(tmp_path / "v")["kind"] == "validation"


def test_a_validation_resumes_and_its_region_is_pinned(original, tmp_path):
    box = as_region(Box({"pitch_observation_error_rad": (-0.05, 0.01)}, fpm_m=10.0), name="b")
    first = _validate(original, box, tmp_path / "v", runs=30, seed=3)
    again = _validate(original, box, tmp_path / "v", runs=30, seed=3)  # everything on disk
    import pandas as pd

    pd.testing.assert_frame_equal(again.to_frame(), first.to_frame())
    assert len(read_manifest(tmp_path / "v")["sessions"]) == 1
    other = as_region(Box({"pitch_observation_error_rad": (-0.05, 0.02)}, fpm_m=10.0), name="b")
    with pytest.raises(ConfigError, match="holds a validation with another config"):
        _validate(original, other, tmp_path / "v", runs=30, seed=3)


def test_the_paper_region_needs_an_fpm(original, tmp_path):
    with pytest.raises(ConfigError, match=r"--fpm must be given: region 'paper' carries no FPM"):
        _validate(original, paper_region(), tmp_path / "v", runs=10)
    result = _validate(original, paper_region(), tmp_path / "v", runs=10, fpm_m=10.0)
    x = read_runs(tmp_path / "v").to_pandas()
    assert x["pitch_observation_error_rad"].between(0.0, 0.02).all()
    assert x["elevator_motor_error_deg"].between(-0.08, 0.08).all()
    assert result.runs == 10


@pytest.mark.slow
def test_bad_input_is_one_line(tmp_path, original):
    assert_one_line_error(run_hfsim("validate", original, "--region", tmp_path / "nope.json", "--out", tmp_path / "v"),
                          "nope.json")
    paper_region().write(tmp_path / "r.json")
    assert_one_line_error(run_hfsim("validate", original, "--region", tmp_path / "r.json", "--out", tmp_path / "v",
                                    "--runs", "0"), "argument --runs: must be an integer >= 1 and <= 1000000; got '0'")


@pytest.mark.slow
@pytest.mark.jsbsim
def test_hfsim_validate_flies_a_region_file(tmp_path):
    orig = tmp_path / "orig"
    assert run_hfsim("campaign", "run", "paper", "--runs", "40", "--workers", "2", "--out", orig, "--quiet").returncode == 0
    region = tmp_path / "region_paper.json"
    paper_region().write(region)
    proc = run_hfsim("validate", orig, "--region", region, "--out", tmp_path / "v", "--runs", "20", "--fpm", "25",
                     "--workers", "2", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert "region paper:" in proc.stdout and "good =" in proc.stdout
    table = (tmp_path / "v" / "report" / "validations.csv").read_text()
    assert table.splitlines()[0].startswith("region,restrictions,runs,good,good_ratio,ci_low,ci_high,"
                                            "density_in_sample,density_held_out,coverage")
    assert np.isfinite(read_runs(tmp_path / "v").to_pandas()["fpi_m"]).sum() >= 15
