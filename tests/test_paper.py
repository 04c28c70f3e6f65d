"""`hfsim paper`: the whole study, small, as a user runs it."""

from __future__ import annotations

import json
import re

import pytest

from cli_helpers import assert_one_line_error, run_hfsim
from hfsim.studies.paper import STAGES


@pytest.mark.slow
@pytest.mark.jsbsim
def test_paper_runs_every_stage_and_reuses_them(tmp_path):
    out = tmp_path / "paper"
    args = ["paper", "--out", out, "--runs", 40, "--validation-runs", 30, "--workers", 2]
    first = run_hfsim(*args)
    assert first.returncode == 0, first.stderr[-2000:]
    n = len(STAGES)
    for i, stage in enumerate(STAGES, 1):
        assert re.search(rf"\[{i}/{n}\] running", first.stderr), (stage, first.stderr[-2000:])

    index = out / "report" / "index.html"
    page = index.read_text()
    images = re.findall(r'<img src="([^"]+)"', page)
    assert len(images) >= 9
    for src in images:
        assert "/" not in src and (index.parent / src).is_file(), src  # self-contained folder
    for heading in ("Monte Carlo campaign", "Sensitivity tornado", "Analysis", "k-NN boundary",
                    "Good regions", "Validation campaigns", "Beside the paper", "stage times"):
        assert heading in page, heading
    stages = json.loads((out / "stages.json").read_text())
    assert list(stages) == list(STAGES)
    for stage in STAGES:  # every stage is named in the page's table of stage times
        assert f"<td>{stage}</td>" in page

    again = run_hfsim(*args)
    assert again.returncode == 0, again.stderr[-2000:]
    for i, stage in enumerate(STAGES[:-1], 1):  # every stage but the report, which is always written
        assert f"[{i}/{n}] reusing" in again.stderr, again.stderr
    table = (out / "report" / "validations.csv").read_text().splitlines()
    assert table[0].startswith("region,restrictions,runs,good,good_ratio,ci_low,ci_high,density_in_sample,"
                               "density_held_out,coverage")
    assert {line.split(",")[0] for line in table[1:]} <= {"prim", "paper", "oblique"} and len(table) >= 2
    assert json.loads((out / "stages.json").read_text())["campaign"] == stages["campaign"]


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--runs", "5"], "argument --runs: must be an integer >= 20 and <= 1000000; got '5'"),
        (["--fpm", "-1"], "argument --fpm: must be a finite number > 0 [m]; got '-1'"),
        (["--poor-fraction", "1.5"], "argument --poor-fraction: must be a number in (0, 1); got '1.5'"),
        (["--workers", "0"], "argument --workers: must be an integer >= 1 and <= 4096; got '0'"),
    ],
)
def test_bad_input(tmp_path, args, fragment):
    assert_one_line_error(run_hfsim("paper", "--out", tmp_path, *args), fragment)
