"""The top-level Python API: `hfsim.experiments` and the names `hfsim` exports on first use."""

from __future__ import annotations

import subprocess
import tempfile
import sys

import pandas as pd
import pytest

import hfsim
from hfsim.errors import ConfigError
from hfsim.factors import FACTOR_NAMES


def test_top_level_exports_are_the_modules_names():
    from hfsim.api import experiments
    from hfsim.campaign.config import load_campaign
    from hfsim.campaign.run import run_campaign
    from hfsim.dataset import load_dataset
    from hfsim.flight import Flyer

    assert (hfsim.experiments, hfsim.load_campaign, hfsim.run_campaign, hfsim.load_dataset, hfsim.Flyer) == (
        experiments, load_campaign, run_campaign, load_dataset, Flyer)
    with pytest.raises(AttributeError, match="has no attribute 'nonesuch'"):
        hfsim.nonesuch  # noqa: B018


def test_import_hfsim_loads_nothing_heavy():
    code = "import sys, hfsim\nprint(sorted(m for m in ('numpy', 'pandas', 'pyarrow', 'jsbsim') if m in sys.modules))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "[]"


@pytest.mark.parametrize("overrides, message", [
    ({"rnus": 4}, "unknown campaign field 'rnus'; did you mean 'runs'?"),
    ({"runs": 0}, "campaign.runs must be an integer >= 1 and <= 10000000; got 0"),
    ({"runs": 4, "seed": "x"}, "campaign.seed must be"),
    ({"runs": 4, "workers": 0}, "workers must be an integer >= 1 and <= 4096; got 0"),
    ({"runs": 4, "config": "papr"}, "unknown campaign 'papr'; did you mean 'paper'?"),
])
def test_bad_arguments_are_one_line_naming_the_field(overrides, message, tmp_path):
    with pytest.raises(ConfigError) as err:
        hfsim.experiments(out=tmp_path / "never", **overrides)
    text = str(err.value)
    assert text.startswith(message) and "\n" not in text
    assert not (tmp_path / "never").exists()  # refused before any flight


@pytest.mark.slow
@pytest.mark.jsbsim
def test_experiments_returns_the_runs(tmp_path, monkeypatch):
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temporary))
    frame = hfsim.experiments("paper", runs=4)
    assert not any(temporary.iterdir())  # the temporary dataset is removed
    assert isinstance(frame, pd.DataFrame) and len(frame) == 4
    assert {"fpi_m", "status", *FACTOR_NAMES} <= set(frame.columns)
    assert frame["run_id"].tolist() == [0, 1, 2, 3]
    assert set(frame["status"]) <= {"ok", "departed", "failed"}
    # kept in `out` and read back: the same rows, flown on two local processes
    kept = hfsim.experiments("paper", runs=4, out=tmp_path / "ds", workers=2)
    flight = [c for c in frame.columns if c not in ("wall_time_s", "attempt")]
    pd.testing.assert_frame_equal(kept[flight], frame[flight])
    assert hfsim.load_dataset(tmp_path / "ds").runs["run_id"].tolist() == [0, 1, 2, 3]
