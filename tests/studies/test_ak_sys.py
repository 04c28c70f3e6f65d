"""AK-SYS (``--method ak-sys``): one GP per failure mode of the margin score (hfsim.studies.reliability.ak_sys).

The estimator on the analytic island problem (no flights), through the dataset with fake island
flights, and on real JSBSim flights through the command line.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hfsim.campaign import InlineExecutor
from hfsim.dataset import read_manifest, read_runs
from hfsim.files import SUMMARY_JSON
from hfsim.studies.batch import Evaluated, FunctionEvaluator
from hfsim.studies.reliability import run_reliability
from hfsim.studies.reliability.ak_sys import ak_sys, mode_targets
from hfsim.studies.reliability.problems import ISLAND_ENVELOPE, island_problem
from hfsim.studies.reliability.study import RESULTS_DIR, STUDY_COLUMNS

from cli_helpers import assert_one_line_error, run_hfsim
from studies.analytic import paper_flown_by
from studies.test_rare_events import _island_factory

PART_KEYS = [f"p_{part}{suffix}" for part in ("departure", "poor_no_departure")
             for suffix in ("", "_cov", "_ci_low", "_ci_high")]


def _island(p, seed, **kw):
    pr = island_problem(p)
    ev = FunctionEvaluator(pr.fpi_m)
    return ak_sys(ev, pr.space, pr.fpm_m, ISLAND_ENVELOPE, seed=seed, **kw), pr.p_failure, ev


def test_mode_targets_of_a_batch():
    """z = asinh(term - 1) per mode; a departure's FPI is missing, a departure without margin is
    the FPI mode's worst (+inf, capped when fitted), a failed run is out of every mode."""
    out = Evaluated(np.arange(4), np.array([5.0, np.nan, np.nan, np.nan]),
                    np.array(["ok", "departed", "departed", "failed"], dtype=object),
                    {"nz_min_g": np.array([-1.5, -4.5, -1.0, -1.0]), "nz_max_g": np.array([2.0, 2.0, 2.0, 2.0])})
    z, failed = mode_targets(out, ISLAND_ENVELOPE, 10.0)
    assert list(z) == ["fpi", "nz_min", "nz_max"] and failed.tolist() == [False, False, False, True]
    assert z["fpi"][0] == pytest.approx(math.asinh(-0.5)) and math.isnan(z["fpi"][1]) and z["fpi"][2] == math.inf
    assert z["nz_min"][1] == pytest.approx(math.asinh(0.5)) and z["nz_min"][1] > 0
    assert all(math.isnan(v[3]) for v in z.values())


@pytest.mark.slow
def test_each_mode_is_learned_and_a_mode_not_yet_seen_is_explored():
    """The island problem at P = 2e-2 (half departures), 54 evaluations: the initial design sees
    no departure, the exploration quota flies points for that mode, both modes are learned, the
    inactive nz_max term (always 1/9 of its limit) gets no flight, the parts add up, the
    columns say the mode each point was flown for, and the same seed asks the same batches."""
    kw = {"per_level": 2000, "batch_size": 10, "max_flights": 80, "surrogate_cov": 0.1}
    run, exact, ev = _island(2e-2, 3, **kw)
    nz = ev.fn(ev.history[0]["factors"])["nz_min_g"]
    assert (nz >= ISLAND_ENVELOPE["nz_min_g"]).all(), "the initial design saw no departure"
    assert {r["mode"]: r["explored"] for r in run.mode_rows}["nz_min"] >= 1
    assert run.modes == ("fpi", "nz_min", "nz_max")
    per_mode = run.evaluations_per_mode
    assert per_mode["initial"] == 14 and per_mode["nz_max"] == 0
    assert per_mode["fpi"] > 0 and per_mode["nz_min"] > 0
    assert sum(per_mode.values()) == run.flights == ev.calls <= 80
    dep, poor = run.parts["departure"][0], run.parts["poor_no_departure"][0]
    assert dep + poor == pytest.approx(run.p_failure, rel=1e-12)
    # seed 3: 0.96 of the exact answer, 0.45 of it departures (exact: 0.5); one seed, so a loose band
    assert 0.7 < run.p_failure / exact < 1.3 and 0.3 < dep / run.p_failure < 0.7
    modes = np.concatenate([h["columns"]["mode"] for h in ev.history])
    assert set(modes[:14]) == {-1} and set(modes[14:]) <= {0, 1}
    again, _, ev2 = _island(2e-2, 3, **kw)
    assert again.p_failure == run.p_failure
    assert all(np.array_equal(a["factors"], b["factors"]) for a, b in zip(ev.history, ev2.history))


# A3. Pass band: the estimate within +-20 % of the exact answer (4.0e-5) in >= 18 of 20 fixed
# seeds, <= 500 evaluations each. Measured with scripts/bench_ak_sys.py (docs/benchmarks.md) on
# seeds other than these: 200-219: 20 of 20 within, mean 1.000, empirical CoV 0.063 of p / exact
# (the surrogate's error and the sampling of 40 000 surrogate samples per level together),
# 115-197 evaluations; 100-119: 20 of 20, mean 1.012, CoV 0.081, 114-200. A correct method with
# the wider spread (100-119) misses +-20 % with probability q = 0.016 per seed, and 3 or more
# misses of 20 have probability 0.4 % (with 200-219's spread, q = 0.0015 and 4e-6): below 1 %.
# (These seeds 0-19: 20 of 20, mean 0.993, CoV 0.062, 117-199 evaluations.) About 100 s of CPU,
# 3.3 min of wall time on the shared machine (scripts/time_test.py, docs/benchmarks.md): slow.
@pytest.mark.slow
def test_a3_island_within_20_percent_in_18_of_20_seeds():
    ratios, flights = [], []
    for seed in range(20):
        run, exact, ev = _island(4e-5, seed, per_level=A3_PER_LEVEL, batch_size=A3_BATCH, max_flights=500,
                                 surrogate_cov=A3_SURROGATE_COV)
        ratios.append(run.p_failure / exact)
        flights.append(ev.calls)
    ratios = np.array(ratios)
    assert max(flights) <= 500
    assert np.count_nonzero(np.abs(ratios - 1.0) <= 0.2) >= 18, ratios.round(3).tolist()


A3_PER_LEVEL = 40_000
A3_BATCH = 25
A3_SURROGATE_COV = 0.05


# --- the study: dataset, summary, resume, errors -------------------------------------------------

@pytest.mark.slow
def test_ak_sys_through_the_dataset_writes_its_summary_and_resumes(tmp_path):
    """Fake island flights (P = 2e-2) through the dataset: one executor batch per round, the
    summary's keys, and a second call answered from the dataset (no new flight)."""
    factory, exact = _island_factory(2e-2)
    out = tmp_path / "sys"
    kw = {"fpm_m": 10.0, "method": "ak-sys", "seed": 2, "per_level": 4000, "batch_size": 10, "max_flights": 60}
    paper = paper_flown_by(factory)
    result = run_reliability(paper, out, InlineExecutor(), **kw)
    s = json.loads((out / RESULTS_DIR / SUMMARY_JSON).read_text())
    for key in ("p_failure", "cov", "ci_low", "ci_high", "diagnostics", "evaluations_per_mode", *PART_KEYS):
        assert key in s, key
    assert s["method"] == "ak-sys" and s["flights"] == result.flights <= 60
    assert s["p_departure"] + s["p_poor_no_departure"] == pytest.approx(s["p_failure"], rel=1e-12)
    assert sum(s["evaluations_per_mode"].values()) == result.flights
    runs = read_runs(out).to_pandas()
    assert read_manifest(out)["columns"] == STUDY_COLUMNS["ak-sys"]
    assert runs.groupby("round").size().iloc[0] == 14 and (runs.groupby("round").size().iloc[1:] <= 10).all()
    again = run_reliability(paper, out, InlineExecutor(), **kw)
    assert again.p_failure == result.p_failure and len(read_runs(out)) == len(runs)


@pytest.mark.slow
def test_a_budget_below_the_initial_design_is_one_line(tmp_path):
    proc = run_hfsim("reliability", "run", "paper", "--fpm", "20", "--out", str(tmp_path / "out"), "--method",
                     "ak-sys", "--max-flights", "5", cwd=tmp_path)
    assert_one_line_error(proc, "--max-flights must be an integer >= 14; got 5")
    assert not (tmp_path / "out").exists()


@pytest.mark.jsbsim
@pytest.mark.slow
def test_a_tiny_ak_sys_study_on_real_flights_completes_and_resumes(tmp_path):
    """Real JSBSim flights: the initial design (14) and one round of 3, then a larger budget
    continues the same study, flying only the new round's points."""
    out = tmp_path / "real"
    base = ["reliability", "run", "paper", "--fpm", "120", "--out", str(out), "--method", "ak-sys",
            "--per-level", "1000", "--batch", "3", "--workers", "1", "--seed", "5"]
    first = run_hfsim(*base, "--max-flights", "17", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    assert "ak-sys, 17 flights" in first.stdout
    s = json.loads((out / RESULTS_DIR / SUMMARY_JSON).read_text())
    assert s["method"] == "ak-sys" and s["flights"] == 17 and "p_departure" in s
    assert s["evaluations_per_mode"]["initial"] == 14
    more = run_hfsim(*base, "--max-flights", "20", cwd=tmp_path)
    assert more.returncode == 0, more.stderr
    runs = read_runs(out).to_pandas()
    assert len(runs) == 20 and list(runs["run_id"]) == list(range(20))
    assert math.isfinite(json.loads((out / RESULTS_DIR / SUMMARY_JSON).read_text())["p_failure"])
