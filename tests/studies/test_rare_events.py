"""The margin score, NAIS, repeats, diagnostics and the screen (analytic problems, no JSBSim).

Pass bands: each says the probability that a correct method fails it, measured on other seeds.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pytest

from hfsim.campaign import InlineExecutor
from hfsim.dataset import read_manifest, read_runs
from hfsim.factors import FACTOR_NAMES, table1_population
from hfsim.files import SUMMARY_JSON
from hfsim.studies.batch import FunctionEvaluator
from hfsim.studies.reliability import run_reliability
from hfsim.studies.reliability.nais import nais
from hfsim.studies.reliability.problems import ISLAND_ENVELOPE, island_problem, rp111_problem
from hfsim.studies.reliability.score import margin_scorer
from hfsim.studies.reliability.study import RESULTS_DIR, STUDY_COLUMNS, spread_interval
from hfsim.studies.reliability.subset import subset_simulation
from hfsim.studies.transform import FactorSpace

from cli_helpers import assert_one_line_error, run_hfsim

from .analytic import paper_flown_by


@dataclass(frozen=True)
class IslandFactory:
    """Fake flights of the island problem on the Table 1 population: an FPI from |u_1 + u_2| and a
    load-factor margin from min(u_3, u_4); departed (FPI NaN) below -3 g."""

    b: float
    c: float
    fpm_m: float = 10.0

    def __call__(self, scenario, aircraft, pilot, **_):
        return _IslandFlyer(self)


class _IslandFlyer:
    def __init__(self, spec):
        self.spec = spec
        self.space = FactorSpace(table1_population())

    def fly(self, factors, seed):
        u = self.space.to_normal(np.array([[factors[n] for n in FACTOR_NAMES]]))[0]
        nz = -3.0 * min(u[2], u[3]) / self.spec.c
        fpi = self.spec.fpm_m * abs(u[0] + u[1]) / (math.sqrt(2.0) * self.spec.b)
        departed = nz < -3.0
        return SimpleNamespace(status="departed" if departed else "ok", fpi_m=math.nan if departed else fpi,
                               reason="load factor" if departed else None, n_actions=1, n_readings=1,
                               flight_time_s=1.0, max_abs_altitude_error_m=1.0, nz_min_g=nz, nz_max_g=1.0,
                               trajectory={})


def _island_factory(p: float) -> tuple[IslandFactory, float]:
    from scipy.stats import norm

    half = 1.0 - math.sqrt(1.0 - p)
    b, c = float(norm.isf(half / 2.0)), float(norm.isf(math.sqrt(half)))
    return IslandFactory(b, c), 1.0 - (1.0 - 2.0 * norm.sf(b)) * (1.0 - norm.sf(c) ** 2)


def _summary(folder):
    return json.loads((folder / RESULTS_DIR / SUMMARY_JSON).read_text())


@pytest.mark.slow
def test_nais_through_the_dataset_with_repeats_a_screen_and_a_resume(tmp_path):
    """NAIS on the island problem (P = 2e-2) through the dataset, two repeats of 300 per
    iteration: the summary's keys, the two disjoint parts adding up to p_failure, one batch per
    iteration, the interval from the repeats' spread (Student's t: wide with two), the screen, the
    return levels, and a resume that flies nothing."""
    import pandas as pd

    factory, exact = _island_factory(2e-2)
    out = tmp_path / "n"
    kwargs = dict(fpm_m=10.0, method="nais", seed=2, repeats=2, per_level=300, screen="reaction_time_s")
    paper = paper_flown_by(factory)
    result = run_reliability(paper, out, InlineExecutor(), **kwargs)
    assert result.ci_low <= exact <= result.ci_high, (result.p_failure, result.cov, exact)
    s = _summary(out)
    for part in ("p_departure", "p_poor_no_departure"):
        for suffix in ("", "_cov", "_ci_low", "_ci_high"):
            assert s[part + suffix] is not None, part + suffix
    for run in s["runs"]:
        assert run["p_departure"] + run["p_poor_no_departure"] == pytest.approx(run["p_failure"], rel=1e-12)
        assert run["p_departure"] > 0 and run["p_poor_no_departure"] > 0, "both modes are found"
    assert s["p_departure"] + s["p_poor_no_departure"] == pytest.approx(s["p_failure"], rel=1e-12)
    diag = s["diagnostics"]
    assert {"ess", "largest_weight_share", "failure_clusters", "cluster_method", "poor"} <= set(diag)
    assert isinstance(diag["failure_clusters"], int)

    p = [r.p_failure for r in result.runs]
    assert result.repeats == 2 and result.interval_from_spread
    assert (result.p_failure, result.cov, result.ci_low, result.ci_high) == spread_interval(p)
    runs = read_runs(out).to_pandas()
    assert read_manifest(out)["columns"] == STUDY_COLUMNS["nais"]
    assert sorted(set(runs["repeat"])) == [0, 1] and len(runs) == result.flights
    assert (runs.groupby(["repeat", "iteration"]).size() == 300).all(), "one batch per iteration"

    screen = pd.read_csv(out / RESULTS_DIR / "screen_risk.csv")
    assert list(screen.columns[:3]) == ["reaction_time_s_max", "population_share", "p_departure_given_screen"]
    assert screen["population_share"].iloc[-1] == 1.0
    assert screen["p_departure_given_screen"].iloc[-1] == pytest.approx(
        np.mean([r.parts["departure"][0] for r in result.runs]), rel=1e-9)
    assert (out / RESULTS_DIR / "screen_risk.png").stat().st_size > 0
    assert set(s["fpi_return_levels_m"]) == {"1e-02", "1e-03"}

    again = run_reliability(paper, out, InlineExecutor(), **kwargs)
    assert again.p_failure == result.p_failure and len(read_runs(out)) == len(runs)


def test_one_nais_run_writes_its_summary(tmp_path):
    factory, exact = _island_factory(2e-2)
    result = run_reliability(paper_flown_by(factory), tmp_path / "one", InlineExecutor(), fpm_m=10.0, method="nais", seed=3,
                             per_level=200)
    s = _summary(tmp_path / "one")
    assert s["method"] == "nais" and s["repeats"] == 1 and s["p_failure"] == result.p_failure
    assert s["p_departure"] + s["p_poor_no_departure"] == pytest.approx(s["p_failure"], rel=1e-12)


def test_spread_interval_uses_student_t():
    p, cov, lo, hi = spread_interval([1.0, 3.0])
    assert p == 2.0 and cov == pytest.approx(math.sqrt(2.0) / (2.0 * math.sqrt(2.0)))
    assert hi / p == pytest.approx(math.exp(12.706 * math.sqrt(math.log1p(cov * cov))))


@pytest.mark.parametrize("args, fragments", [
    (["--repeats", "0"], ["--repeats", "must be an integer >= 1", "got '0'"]),
    (["--method", "nais", "--screen", "pilot_age_s"], ["unknown --screen factor 'pilot_age_s'"]),
    (["--screen", "reaction_time_s"], ["--screen must be used with method nais"]),
])
@pytest.mark.slow
def test_cli_errors_are_one_line(tmp_path, args, fragments):
    proc = run_hfsim("reliability", "run", "paper", "--fpm", "120", "--out", str(tmp_path / "out"), *args,
                     cwd=tmp_path)
    assert_one_line_error(proc, *fragments)
    assert not (tmp_path / "out").exists()


# --- the estimators on analytic problems (no dataset) ---------------------------------------------

def _island(p, method, seed, margin=True):
    pr = island_problem(p)
    score = margin_scorer(ISLAND_ENVELOPE, pr.fpm_m) if margin else None
    ev = FunctionEvaluator(pr.fpi_m)
    run = (nais if method == "nais" else subset_simulation)(ev, pr.space, pr.fpm_m, seed=seed, score=score)
    return run, pr.p_failure, ev.calls


def test_todays_formulation_is_flagged_by_its_diagnostics():
    """Subset simulation on the FPI alone (a departure +inf) climbs the FPI's mode: the island's
    departures in its last level descend from those level 0 found (80-98 % on seeds 1, 5, 7, the
    seeds of 0-7 whose level 0 saw a departure), and its diagnostics say so; on the margin score
    the levels reach the island from safe samples (25-54 %), and nothing is flagged."""
    for seed in (1, 5, 7):
        today, _, _ = _island(2e-3, "subset", seed, margin=False)
        assert today.diagnostics["level0_failure_share"] > 0.75
        assert any("level 0" in why for why in today.diagnostics["poor"])
        margin, _, _ = _island(2e-3, "subset", seed)
        assert not any("level 0" in why for why in margin.diagnostics["poor"])
