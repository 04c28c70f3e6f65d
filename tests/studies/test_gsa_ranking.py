"""GSA rankings with bootstrap rank intervals and ties (GsaResult.ranking), on known answers.

* Planted effects are resolved: the Ishigami function's ST order (x1 0.558 > x2 0.442 > x3 0.244)
  at n = 1024, Morris on a linear function, and the planted box model's top factor (e_theta) in
  every given-data method.
* Equal indices with overlapping intervals (the 200-run delta case of issue 24, every factor
  0.10-0.12) are "unresolved", and the summary line says so.
* Null data (an FPI no factor affects, 200 runs) read "unresolved": 40 datasets each for PAWN and
  RBD-FAST (slow).
"""

from __future__ import annotations

import pytest

from hfsim.analysis.synthetic import null_fpi_m, synthetic_runs
from hfsim.factors import FACTOR_NAMES
from hfsim.studies.gsa import FROM_DATA_METHODS, GsaResult, from_data_indices, sobol_design, sobol_indices
from hfsim.studies.gsa.indices import MAIN_INDEX, METHODS, RANKING_COLUMNS

from .test_gsa import ISHIGAMI_NAMES, ISHIGAMI_SPECS, fly, ishigami

PITCH, THRESHOLD = "pitch_observation_error_rad", "altitude_threshold_m"


def _result(method, values, half_widths, confidence=0.95):
    index = MAIN_INDEX[method]
    rows = tuple({"factor": f, "method": method, "index": index, "value": v, "conf_low": v - h, "conf_high": v + h}
                 for f, v, h in zip(FACTOR_NAMES, values, half_widths))
    return GsaResult(method, index, FACTOR_NAMES, rows, confidence, 200, 200, 0, 0, 0, "cap", None)


@pytest.mark.parametrize("method", METHODS)
def test_the_200_run_delta_case_reads_unresolved(method):
    # issue 24: delta from 200 runs gives every factor 0.10-0.12 with overlapping intervals and
    # put PCT_h first without a word
    result = _result(method, [0.10, 0.11, 0.105, 0.12, 0.115, 0.10], [0.04] * 6)
    table = result.ranking()
    assert list(table.columns) == RANKING_COLUMNS
    assert table.iloc[0].factor == THRESHOLD and table["tie_group"].eq(1).all()
    assert (table.rank_low <= table["rank"]).all() and (table["rank"] <= table.rank_high).all()
    assert result.ranking_resolution() == "unresolved"
    line = result.ranking_line()
    assert line.startswith(f"ranking by {MAIN_INDEX[method]} not resolved: all 6 factors are tied"), line
    assert "PCT_h 1-" in line  # each factor's rank interval is on the line
    assert result.to_dict()["ranking_resolution"] == "unresolved"
    assert result.ranking().equals(table)  # deterministic


def test_separated_indices_read_resolved_and_ties_are_named():
    result = _result("sobol", [0.05, 0.6, 0.02, 0.0, 0.3, 0.03], [0.02] * 6)
    assert result.ranking_resolution() == "partly"
    line = result.ranking_line()
    assert line.startswith("ranking by ST (95 % bootstrap rank intervals): e_theta > T_RT > "), line
    assert line.endswith("resolved except where '=' (tied)")
    assert "t_d = e_de = e_h = PCT_h" in line
    apart = _result("sobol", [0.1, 0.6, 0.2, 0.0, 0.3, 0.4], [0.01] * 6)
    assert apart.ranking_resolution() == "resolved"
    assert apart.ranking_line().endswith("e_theta > e_de > T_RT > e_h > t_d > PCT_h; resolved")
    top = _result("sobol", [0.0, 0.6, 0.0, 0.0, 0.59, 0.0], [0.02] * 6)
    assert top.ranking_resolution() == "top unresolved"
    assert "e_theta = T_RT > " in top.ranking_line()


def test_ishigami_sobol_order_is_resolved():
    design = sobol_design(ISHIGAMI_SPECS, 1024, seed=0)
    out = fly(design, ishigami)
    result = sobol_indices(design, out.fpi_m, status=out.status, seed=0)
    table = result.ranking()
    assert list(table.factor) == list(ISHIGAMI_NAMES)  # ST: x1 0.558, x2 0.442, x3 0.244
    assert (table.rank_low == table["rank"]).all() and (table.rank_high == table["rank"]).all()
    assert result.ranking_resolution() == "resolved"


@pytest.fixture(scope="module")
def planted_runs():
    return synthetic_runs(2000, seed=3)


@pytest.mark.parametrize("method", [m for m in FROM_DATA_METHODS if m != "delta"])  # delta: the slow test
def test_the_planted_top_factor_is_resolved_first(planted_runs, method):
    result = from_data_indices(planted_runs, method, seed=0)
    table = result.ranking()
    first = table.iloc[0]
    assert first.factor == PITCH and first.rank_low == first.rank_high == 1, table
    assert result.ranking_resolution() in ("resolved", "partly")
    assert THRESHOLD in set(table.factor[table.tie_group == table.tie_group.max()])  # the inert factor last


@pytest.mark.slow
def test_delta_resolves_the_planted_top_factor(planted_runs):
    result = from_data_indices(planted_runs, "delta", seed=0)
    first = result.ranking().iloc[0]
    assert first.factor == PITCH and first.rank_low == first.rank_high == 1


NULL_DATASETS = 40


@pytest.mark.slow
@pytest.mark.parametrize("method", ["pawn", "rbd-fast"])
def test_null_data_read_unresolved(method):
    # 40 independent null datasets of 200 runs. Pass band: at most 2 read anything but "unresolved".
    # A ranking whose false-resolution rate is 1 % fails it with probability
    # P(Binomial(40, 0.01) >= 3) = 0.8 % (<= 1 %). Measured: 0 of 60 for each method (seeds 1000..1059);
    # for correct normal intervals the rate is 0.4 % (2000 simulated null rankings of 6 factors).
    resolved = 0
    for s in range(NULL_DATASETS):
        runs = synthetic_runs(200, seed=1000 + s, fpi=null_fpi_m, departed_above_m=None)
        resolved += from_data_indices(runs, method, seed=s).ranking_resolution() != "unresolved"
    assert resolved <= 2, f"{method}: {resolved} of {NULL_DATASETS} null datasets read as ordered"
