"""The reliability study as a dataset (`run_reliability`, ``hfsim reliability run``).

Analytic fake flights (tests/studies/analytic.py: FPI = fpm - g(u), u the factors mapped through
the Table 1 population's CDFs) fly through the real machinery: FlightsEvaluator, fly_tasks and
the dataset writer. Fixed seeds keep every check deterministic; a statistical check states how
often it fails over other seeds.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import assert_one_line_error, run_hfsim

from hfsim.analysis.regions import HalfSpace, Region
from hfsim.campaign import InlineExecutor, LocalExecutor
from hfsim.dataset import read_manifest, read_runs
from hfsim.errors import ConfigError
from hfsim.files import SUMMARY_JSON
from hfsim.studies.reliability import RELIABILITY_KIND, run_reliability
from hfsim.studies.reliability.study import (
    CONVERGENCE_PNG,
    DEFAULT_AK_BATCH,
    DEFAULT_AK_TARGET_COV,
    DEFAULT_MAX_FLIGHTS,
    LEVELS_PNG,
    RESULTS_DIR,
    STUDY_COLUMNS,
    combine_repeats,
)

from . import analytic
from .analytic import AnalyticFactory, paper_flown_by

TESTS = Path(__file__).resolve().parent.parent


def _phi(x: float) -> float:
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def _summary(folder) -> dict:
    data = json.loads((Path(folder) / RESULTS_DIR / SUMMARY_JSON).read_text())
    for key in ("wall_time_s", "dataset"):
        data.pop(key)
    for run in data["runs"]:
        for key in ("fit_time_s", "select_time_s"):
            run.pop(key, None)
    return data


def _rows(folder):
    return read_runs(folder).to_pandas().drop(columns="wall_time_s").sort_values("run_id").reset_index(drop=True)


def _within_3_sigma(result, exact: float) -> bool:
    return abs(result.p_failure - exact) <= 3.0 * result.cov * result.p_failure


# --- known answers ------------------------------------------------------------------------------


def test_linear_limit_state_within_3_sigma(tmp_path):
    """P(FPI > FPM) = Phi(-2) = 0.0228 through the dataset: within 3 reported sigma (misses over
    300 other seeds of this setting, N = 300: below 1 %; at N = 200, 0.3 %)."""
    beta = 2.0
    result = run_reliability(paper_flown_by(AnalyticFactory("linear", fpm_m=10.0, beta=beta)), tmp_path / "s",
                             InlineExecutor(), fpm_m=10.0, per_level=300, seed=0)
    exact = _phi(-beta)
    assert _within_3_sigma(result, exact), (result.p_failure, result.cov, exact)
    assert result.levels == 2 and len(result.thresholds_m) == 1 and result.thresholds_m[0] < 10.0
    assert result.runs[0].to_frame()["gamma"].iloc[1] > 0, "the chain correlation is estimated"

    runs = _rows(tmp_path / "s")
    manifest = read_manifest(tmp_path / "s")
    assert manifest["kind"] == RELIABILITY_KIND and manifest["complete"]
    assert manifest["columns"] == STUDY_COLUMNS["subset"]
    assert len(runs) == result.flights == manifest["runs_done"]
    assert runs["run_id"].tolist() == list(range(result.flights))
    level0 = runs[runs["level"] == 0]
    assert len(level0) == 300 and (level0["chain"] == -1).all() and (level0["step"] == 0).all()
    chains = runs[runs["level"] == 1]
    assert chains["chain"].between(0, 29).all() and chains["step"].between(1, 9).all()
    assert (runs["repeat"] == 0).all()
    assert (runs["seed_spawn_key"] == runs["run_id"]).all()

    summary = _summary(tmp_path / "s")
    for key in ("p_failure", "cov", "ci_low", "ci_high", "flights", "levels", "thresholds", "fpm_m"):
        assert key in summary, key
    assert summary["p_failure"] == result.p_failure and summary["flights"] == result.flights
    assert summary["gammas"][1] > 0
    assert summary["region"] is None and "departed" in summary["departed_rule"]
    for name in (LEVELS_PNG, CONVERGENCE_PNG, "levels.csv", "convergence.csv"):
        assert (tmp_path / "s" / RESULTS_DIR / name).stat().st_size > 0


def test_ak_subset_through_the_dataset(tmp_path):
    """AK subset at P = Phi(-4.5) = 3.4e-6 with a few dozen flights, within 3 sigma and inside its
    interval (seen on 8 seeds of ak_subset at this per_level: 21-31 flights, all inside)."""
    beta = 4.5
    result = run_reliability(paper_flown_by(AnalyticFactory("linear", fpm_m=10.0, beta=beta)), tmp_path / "a",
                             InlineExecutor(), fpm_m=10.0, method="ak-subset",
                             per_level=10_000, seed=0)
    exact = _phi(-beta)
    assert _within_3_sigma(result, exact) and result.ci_low <= exact <= result.ci_high, (result.p_failure, result.cov)
    assert result.flights <= 60 and result.runs[0].converged
    assert result.target_cov == DEFAULT_AK_TARGET_COV and result.runs[0].cov_surrogate <= DEFAULT_AK_TARGET_COV / 2
    assert result.max_flights == DEFAULT_MAX_FLIGHTS["ak-subset"]
    runs = _rows(tmp_path / "a")
    assert set(STUDY_COLUMNS["ak-subset"]) <= set(runs.columns) and "step" not in runs.columns
    assert len(runs) == result.flights
    assert (runs["round"].iloc[:14] == 0).all() and runs["round"].iloc[14:].min() >= 1
    summary = _summary(tmp_path / "a")
    assert summary["cov_surrogate"] == result.runs[0].cov_surrogate and summary["rounds"] == result.runs[0].rounds


def test_target_cov_repeats_subset_runs_until_the_mean_reaches_it(tmp_path):
    """With a target, independent runs are averaged until the CoV of their mean reaches it."""
    result = run_reliability(paper_flown_by(AnalyticFactory("linear", fpm_m=10.0, beta=1.5)), tmp_path / "t",
                             InlineExecutor(), fpm_m=10.0, per_level=100, seed=3,
                             target_cov=0.25)
    covs = [r.cov for r in result.runs]
    assert result.repeats >= 2 and result.target_reached and result.cov <= 0.25
    assert combine_repeats(result.runs[:-1])[1] > 0.25, "it stops at the first repeat that reaches it"
    assert result.cov == pytest.approx(math.sqrt(sum(c * c for c in covs)) / len(covs))
    assert result.p_failure == pytest.approx(np.mean([r.p_failure for r in result.runs]))
    assert abs(result.p_failure - _phi(-1.5)) <= 3 * result.cov * result.p_failure
    runs = _rows(tmp_path / "t")
    assert sorted(runs["repeat"].unique()) == list(range(result.repeats))
    assert len(runs) == result.flights
    assert len(result.to_frame()["repeat"].unique()) == result.repeats


# --- the same flights on any executor, and after a kill -----------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("method, per_level", [("subset", 100), ("ak-subset", 2000)])
def test_one_or_two_workers_give_the_same_rows_and_summary(tmp_path, method, per_level):
    factory = AnalyticFactory("linear", fpm_m=10.0, beta=2.5)
    paper = paper_flown_by(factory)
    kw = {"fpm_m": 10.0, "method": method, "per_level": per_level, "seed": 7}
    run_reliability(paper, tmp_path / "one", InlineExecutor(), **kw)
    with LocalExecutor(2) as executor:
        run_reliability(paper, tmp_path / "two", executor, **kw)
    assert _rows(tmp_path / "one").equals(_rows(tmp_path / "two"))
    assert _summary(tmp_path / "one") == _summary(tmp_path / "two")


def _interrupt_after(monkeypatch, flights: int, how):
    real = analytic._AnalyticFlyer.fly
    count = {"n": 0}

    def fly(self, factors, seed):
        count["n"] += 1
        if count["n"] > flights:
            how()
        return real(self, factors, seed)

    monkeypatch.setattr(analytic._AnalyticFlyer, "fly", fly)


def _keyboard_interrupt():
    raise KeyboardInterrupt


@pytest.mark.slow
def test_an_interrupted_study_resumes_flying_only_the_missing_runs(tmp_path, monkeypatch):
    """Ctrl-C in the middle of level 1; the same call again flies only the rest and gives the
    same rows and summary as a study never stopped."""
    paper = paper_flown_by(AnalyticFactory("linear", fpm_m=10.0, beta=2.5))
    kw = {"fpm_m": 10.0, "per_level": 200, "seed": 4}
    whole = run_reliability(paper, tmp_path / "whole", InlineExecutor(), **kw)
    with monkeypatch.context() as patch:
        _interrupt_after(patch, 290, _keyboard_interrupt)
        with pytest.raises(KeyboardInterrupt):
            run_reliability(paper, tmp_path / "cut", InlineExecutor(), **kw)
    manifest = read_manifest(tmp_path / "cut")
    assert manifest["runs_done"] == 290 and not manifest["complete"]
    assert not (tmp_path / "cut" / RESULTS_DIR).exists()
    again = run_reliability(paper, tmp_path / "cut", InlineExecutor(), **kw)
    sessions = read_manifest(tmp_path / "cut")["sessions"]
    assert [s["runs_flown"] for s in sessions] == [290, whole.flights - 290]
    assert again.flights == whole.flights
    assert _rows(tmp_path / "cut").equals(_rows(tmp_path / "whole"))
    assert _summary(tmp_path / "cut") == _summary(tmp_path / "whole")
    # a complete study called again flies nothing and writes the same summary
    run_reliability(paper, tmp_path / "cut", InlineExecutor(), **kw)
    assert read_manifest(tmp_path / "cut")["sessions"] == sessions
    assert _summary(tmp_path / "cut") == _summary(tmp_path / "whole")


_KILLED = textwrap.dedent("""
    import os, signal, sys
    sys.path.insert(0, {tests!r})
    from hfsim.campaign import InlineExecutor
    from hfsim.studies.reliability import run_reliability
    from studies import analytic
    real = analytic._AnalyticFlyer.fly
    count = [0]
    def fly(self, factors, seed):
        count[0] += 1
        if count[0] > {kill_after}:
            os.kill(os.getpid(), signal.SIGKILL)
        return real(self, factors, seed)
    analytic._AnalyticFlyer.fly = fly
    run_reliability(analytic.paper_flown_by(analytic.AnalyticFactory("linear", fpm_m=10.0, beta=3.0)), {folder!r},
                    InlineExecutor(), fpm_m=10.0, method="ak-subset", per_level=2000,
                    seed=2)
""")


@pytest.mark.slow
def test_a_killed_ak_study_resumes(tmp_path):
    """SIGKILL in the middle of AK subset's rounds (no clean close); the same call resumes and
    gives what a study never killed gives."""
    paper = paper_flown_by(AnalyticFactory("linear", fpm_m=10.0, beta=3.0))
    kw = {"fpm_m": 10.0, "method": "ak-subset", "per_level": 2000, "seed": 2}
    whole = run_reliability(paper, tmp_path / "whole", InlineExecutor(), **kw)
    assert whole.flights > 20
    script = _KILLED.format(tests=str(TESTS), kill_after=18, folder=str(tmp_path / "cut"))
    proc = subprocess.run([sys.executable, "-c", script], check=False, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-2000:]
    done = read_manifest(tmp_path / "cut")["runs_done"]
    assert done <= 18 and not (tmp_path / "cut" / RESULTS_DIR).exists()
    run_reliability(paper, tmp_path / "cut", InlineExecutor(), **kw)
    flown = [s["runs_flown"] for s in read_manifest(tmp_path / "cut")["sessions"]]
    assert flown[-1] == whole.flights - done
    assert _rows(tmp_path / "cut").equals(_rows(tmp_path / "whole"))
    assert _summary(tmp_path / "cut") == _summary(tmp_path / "whole")


def test_a_resume_with_other_settings_is_refused(tmp_path):
    paper = paper_flown_by(AnalyticFactory("linear", fpm_m=10.0, beta=2.0))
    kw = {"fpm_m": 10.0, "per_level": 100, "seed": 1}
    run_reliability(paper, tmp_path / "s", InlineExecutor(), **kw)
    with pytest.raises(ConfigError, match="reliability.per_level is 100 there, 200 here"):
        run_reliability(paper, tmp_path / "s", InlineExecutor(), **{**kw, "per_level": 200})
    with pytest.raises(ConfigError, match="reliability.fpm_m"):
        run_reliability(paper, tmp_path / "s", InlineExecutor(), **{**kw, "fpm_m": 11.0})


# --- regions ------------------------------------------------------------------------------------


def _region_file(tmp_path) -> tuple[Path, Region]:
    """A region on factors the linear limit state does not use (so P(fail | region) = Phi(-beta)):
    the altitude perception threshold in [2, 9] m and a half-space in (reaction time, altitude error)."""
    region = Region("test", {"altitude_threshold_m": (2.0, 9.0)},
                    halfspaces=(HalfSpace({"reaction_time_s": 10.0, "altitude_observation_error_m": 0.5}, 3.5),))
    return region.write(tmp_path / "region.json"), region


@pytest.mark.slow
def test_region_restricts_every_flight(tmp_path):
    """Every flown point is inside the region; the limit state ignores the region's factors, so
    the answer is still Phi(-2) (within 3 sigma; misses as for the whole population)."""
    path, region = _region_file(tmp_path)
    result = run_reliability(paper_flown_by(AnalyticFactory("linear", fpm_m=10.0, beta=2.0)), tmp_path / "r",
                             InlineExecutor(), fpm_m=10.0, per_level=300, seed=0, region=path)
    runs = _rows(tmp_path / "r")
    assert len(runs) == result.flights and region.contains(runs).all()
    assert result.runs[0].to_frame()["outside"].iloc[1] > 0, "chain moves left the region and were not flown"
    assert _within_3_sigma(result, _phi(-2.0)), (result.p_failure, result.cov)
    # the region's mass: P(2 <= Rayleigh(5) <= 9) times the half-space's share (about 0.78 by MC)
    rayleigh = math.exp(-2.0 ** 2 / 50) - math.exp(-9.0 ** 2 / 50)
    summary = _summary(tmp_path / "r")
    assert summary["region"]["name"] == "test" and "PCT_h in [2, 9] m" in summary["region"]["restrictions"]
    assert summary["region"]["mass_ci_low"] <= summary["region"]["mass"] <= summary["region"]["mass_ci_high"]
    assert 0.5 * rayleigh < summary["region"]["mass"] < rayleigh
    assert read_manifest(tmp_path / "r")["config"]["region"]["limits"] == {"altitude_threshold_m": [2.0, 9.0]}
    assert "region 'test'" in result.question


def test_a_region_of_almost_no_population_is_refused_before_any_flight(tmp_path):
    path = Region("tiny", {"altitude_threshold_m": (30.0, 31.0)}).write(tmp_path / "tiny.json")
    with pytest.raises(ConfigError, match="region 'tiny' must be holding at least 0.001 of the population"):
        run_reliability(paper_flown_by(AnalyticFactory("linear")), tmp_path / "x", InlineExecutor(), fpm_m=10.0,
                        region=path)
    assert not (tmp_path / "x").exists()


# --- the command line ---------------------------------------------------------------------------


@pytest.mark.parametrize("args, fragments", [
    (["--p0", "0.7"], ["--p0", "must be a number > 0 and <= 0.5", "0.7"]),
    (["--p0", "0"], ["--p0", "must be a number > 0 and <= 0.5"]),
    (["--per-level", "9"], ["--per-level", "must be an integer >= 10", "9"]),
    (["--per-level", "25"], ["--per-level must be such that p0 * per_level is a whole number of chains"]),
    (["--fpm", "0"], ["--fpm", "must be a finite number > 0 [m]"]),
    (["--fpm", "-3"], ["--fpm", "must be a finite number > 0 [m]"]),
    (["--method", "ak-subst"], ["unknown method 'ak-subst'; did you mean 'ak-subset'?"]),
    (["--region", "no-such-box.json"], ["region file must be an existing region or box JSON file", "no-such-box.json"]),
    (["--target-cov", "1.5"], ["--target-cov", "must be a number > 0 and < 1"]),
    (["--method", "ak-subset", "--max-flights", "5"], ["--max-flights must be an integer >= 14; got 5"]),
])
@pytest.mark.slow
def test_cli_errors_are_one_line(tmp_path, args, fragments):
    base = {"--fpm": "20", "--out": str(tmp_path / "out")}
    for flag, value in zip(args[::2], args[1::2]):
        base[flag] = value
    argv = [x for kv in base.items() for x in kv]
    proc = run_hfsim("reliability", "run", "paper", *argv, cwd=tmp_path)
    assert_one_line_error(proc, *fragments)
    assert not (tmp_path / "out").exists(), "nothing is written before the arguments are checked"


def test_cli_help_states_the_library_defaults():
    """The help is made from ReliabilitySettings, whose defaults the estimators use."""
    from hfsim.studies.reliability.ak_subset import DEFAULT_AK_PER_LEVEL
    from hfsim.studies.reliability.settings import DEFAULT_PER_LEVEL as BY_METHOD
    from hfsim.studies.reliability.subset import DEFAULT_PER_LEVEL

    assert (DEFAULT_PER_LEVEL, DEFAULT_AK_PER_LEVEL) == (BY_METHOD["subset"], BY_METHOD["ak-subset"])
    proc = run_hfsim("reliability", "run", "--help")
    assert proc.returncode == 0
    text = " ".join(proc.stdout.split())
    for fragment in ("--target-cov", "CoV of their mean", "T/2", "departed flight is the worst outcome",
                     "DIR/reliability/summary.json", "default 0.1", "default 500", "default 1000",
                     "default 150000"):
        assert fragment in text, fragment


def test_python_callers_get_the_flags_messages_and_the_documented_defaults():
    """reliability_study takes ReliabilitySettings' fields: a bad value is the CLI's one line (the
    flag named, never rewritten), and each method's default per-level N is the help's."""
    from hfsim.studies.reliability.settings import DEFAULT_PER_LEVEL as BY_METHOD
    from hfsim.studies.reliability.study import reliability_study

    paper = paper_flown_by(AnalyticFactory("linear"))
    with pytest.raises(ConfigError, match=r"^--fpm must be a finite number > 0 \[m\]; got -1$"):
        reliability_study(paper, fpm_m=-1)
    with pytest.raises(ConfigError, match=r"^--per-level must be such that p0 \* per_level is a whole number"):
        reliability_study(paper, fpm_m=10.0, per_level=25)
    with pytest.raises(ConfigError, match=r"^--batch must be an integer >= 1; got 0$"):
        reliability_study(paper, fpm_m=10.0, method="ak-subset", batch_size=0)
    for method in BY_METHOD:
        study = reliability_study(paper, fpm_m=10.0, method=method)
        assert study.per_level == BY_METHOD[method], method
    assert (BY_METHOD["subset"], BY_METHOD["nais"]) == (500, 1000)


@pytest.mark.jsbsim
@pytest.mark.slow
def test_fly_from_replays_a_run_of_a_reliability_dataset(tmp_path):
    """Ten real flights (level 0 only) as a reliability dataset; ``hfsim fly --from`` flies one of
    them again to the same FPI, and ``hfsim campaign status`` reads the dataset."""
    result = run_reliability("paper", tmp_path / "rel", InlineExecutor(), fpm_m=30.0, per_level=10, max_levels=1,
                             seed=11)
    assert result.flights == 10 and result.levels == 1
    proc = run_hfsim("fly", "--from", tmp_path / "rel", "--run-id", 3, "--out", tmp_path / "replay")
    assert proc.returncode == 0, proc.stderr
    assert "identical" in proc.stdout
    status = run_hfsim("campaign", "status", tmp_path / "rel")
    assert status.returncode == 0 and "10/" in status.stdout, status.stdout
