"""Global sensitivity designs and indices (hfsim.studies.gsa) on problems with known answers.

* Sobol': the Ishigami function (a = 7, b = 0.1) of three factors uniform on [-pi, pi] (the other
  three constant), flown through the design and the batch contract (FunctionEvaluator, no JSBSim):
  the analytic S1, ST (and S2) lie inside the intervals.
* Morris: a linear function, whose elementary effects per unit probability are known exactly, and
  a function of five Table 1 factors with the altitude perception threshold inert.
* Given data: the planted box model of hfsim.analysis.synthetic (pitch observation error the top
  factor, altitude perception threshold inert), and a graded planted model where every other factor matters.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pandas as pd
import pytest

from hfsim.analysis.synthetic import synthetic_runs
from hfsim.errors import ConfigError, DatasetError, HfsimError
from hfsim.factors import FACTOR_NAMES, FACTORS, parse_distribution, table1_population
from hfsim.studies.batch import FunctionEvaluator
from hfsim.studies.gsa import (
    FROM_DATA_METHODS,
    INDICES_COLUMNS,
    GsaDesign,
    GsaResult,
    from_data_indices,
    morris_design,
    morris_indices,
    sobol_design,
    sobol_indices,
    sobol_runs,
    write_indices,
)
from hfsim.studies.gsa.plots import plot_indices

DWELL, PITCH, ALT_ERR, THRESHOLD, REACTION, ELEVATOR = FACTOR_NAMES
A, B = 7.0, 0.1


def _uniform_specs(low, high, names=FACTOR_NAMES[:3], constant=1.0):
    return {
        n: parse_distribution(n, {"distribution": "uniform", "low": low, "high": high}) if n in names
        else parse_distribution(n, {"distribution": "constant", "value": constant})
        for n in FACTOR_NAMES
    }


ISHIGAMI_SPECS = _uniform_specs(-math.pi, math.pi)
ISHIGAMI_NAMES = FACTOR_NAMES[:3]  # x1, x2, x3 of the Ishigami function, in this order


def ishigami(x: np.ndarray) -> np.ndarray:
    x1, x2, x3 = x[:, 0], x[:, 1], x[:, 2]
    return np.sin(x1) + A * np.sin(x2) ** 2 + B * x3**4 * np.sin(x1)


def ishigami_indices():
    """Analytic S1, ST and S2 (Sobol' & Levitan 1999; Saltelli et al. 2008, Primer §4.7)."""
    v = A**2 / 8 + B * math.pi**4 / 5 + B**2 * math.pi**8 / 18 + 0.5
    v1 = 0.5 * (1 + B * math.pi**4 / 5) ** 2
    v2 = A**2 / 8
    v13 = B**2 * math.pi**8 * (1 / 18 - 1 / 50)
    s1 = dict(zip(ISHIGAMI_NAMES, (v1 / v, v2 / v, 0.0)))
    st = dict(zip(ISHIGAMI_NAMES, ((v1 + v13) / v, v2 / v, v13 / v)))
    s2 = {(ISHIGAMI_NAMES[0], ISHIGAMI_NAMES[1]): 0.0, (ISHIGAMI_NAMES[0], ISHIGAMI_NAMES[2]): v13 / v,
          (ISHIGAMI_NAMES[1], ISHIGAMI_NAMES[2]): 0.0}
    return s1, st, s2


def fly(design: GsaDesign, fn):
    """Fly a design through the batch contract, one run per row, in order, with its columns."""
    evaluator = FunctionEvaluator(fn)
    out = evaluator(design.factors, design.columns())
    assert np.array_equal(out.run_id, np.arange(design.n_runs))
    assert np.array_equal(evaluator.history[0]["columns"]["design_row"], np.arange(design.n_runs))
    return out


def _row(result: GsaResult, factor: str, index: str) -> pd.Series:
    f = result.to_frame()
    return f[(f["factor"] == factor) & (f["index"] == index)].iloc[0]


def _check_rows(result: GsaResult):
    f = result.to_frame()
    assert list(f.columns) == INDICES_COLUMNS
    assert len(f) > 0
    assert (f["conf_low"] <= f["value"]).all() and (f["value"] <= f["conf_high"]).all()
    assert np.isfinite(f[["value", "conf_low", "conf_high"]].to_numpy()).all()
    assert (f["method"] == result.method).all()
    json.dumps(result.to_dict())


def graded_fpi_m(runs: pd.DataFrame, rng: np.random.Generator) -> np.ndarray:
    """Every factor but the altitude perception threshold matters: pitch most, then dwell, the rest alike."""
    def z(name, origin, scale):
        return np.abs(runs[name].to_numpy(float) - origin) / scale

    p, d = z(PITCH, 0.0, 0.02), z(DWELL, 0.05, 0.2)
    return (1.0 + 1.5 * p + 1.2 * d + z(ELEVATOR, 0.0, 2.0) + z(ALT_ERR, 0.0, 2.0) + z(REACTION, 0.05, 0.1369)
            + 0.4 * p * d + rng.normal(0.0, 0.05, len(runs)))


# --- Sobol' -----------------------------------------------------------------------------------------


def test_sobol_ishigami_analytic_indices_inside_intervals():
    design = sobol_design(ISHIGAMI_SPECS, 1024, seed=0)
    assert design.names == ISHIGAMI_NAMES and design.dim == 3
    assert design.n_runs == 1024 * (3 + 2) == sobol_runs(1024, 3)
    out = fly(design, ishigami)
    result = sobol_indices(design, out.fpi_m, status=out.status, seed=0)
    _check_rows(result)
    s1, st, _ = ishigami_indices()
    for name in ISHIGAMI_NAMES:
        for index, truth in (("S1", s1), ("ST", st)):
            row = _row(result, name, index)
            assert row.conf_low <= truth[name] <= row.conf_high, (name, index, row.to_dict(), truth[name])
            assert row.conf_high - row.conf_low < 0.25  # meaningful, not a vacuous interval
    assert result.top(2) == (ISHIGAMI_NAMES[0], ISHIGAMI_NAMES[1])  # ST: x1 0.558, x2 0.442, x3 0.244
    assert (result.n_runs, result.n_ok, result.n_departed, result.n_failed) == (design.n_runs, design.n_runs, 0, 0)


def test_sobol_interval_coverage_over_seeds():
    """20 independent Ishigami designs at n = 256: of the 120 nominal-95 % intervals, at least 100
    contain their analytic index. With exact 95 % coverage this fails with probability ~1e-6; it
    fails with ~1 % probability if SALib's normal-approximation intervals cover only 90 %."""
    s1, st, _ = ishigami_indices()
    inside = 0
    for seed in range(20):
        design = sobol_design(ISHIGAMI_SPECS, 256, seed=seed)
        result = sobol_indices(design, ishigami(design.factors), seed=seed)
        for name in ISHIGAMI_NAMES:
            for index, truth in (("S1", s1), ("ST", st)):
                row = _row(result, name, index)
                inside += row.conf_low <= truth[name] <= row.conf_high
    assert inside >= 100, inside


def test_sobol_second_order_ishigami():
    design = sobol_design(ISHIGAMI_SPECS, 1024, second_order=True, seed=1)
    assert design.n_runs == 1024 * (2 * 3 + 2) and design.block_size == 8
    result = sobol_indices(design, ishigami(design.factors), seed=1)
    _check_rows(result)
    _, _, s2 = ishigami_indices()
    f = result.to_frame()
    pairs = f[f["index"] == "S2"]
    assert len(pairs) == 3
    for (a, b), truth in s2.items():
        row = _row(result, f"{a}:{b}", "S2")
        assert row.conf_low <= truth <= row.conf_high, (a, b, row.to_dict(), truth)
    assert set(result.values("ST")) == set(ISHIGAMI_NAMES)  # S2 rows are not factors


def test_sobol_cost_of_the_six_table1_factors():
    pop = table1_population()
    assert sobol_design(pop, 64, seed=0).n_runs == 64 * 8 == sobol_runs(64, 6)
    assert sobol_design(pop, 64, second_order=True, seed=0).n_runs == 64 * 14


def test_failed_runs_leave_out_their_whole_sobol_block():
    design = sobol_design(ISHIGAMI_SPECS, 512, seed=2)
    y = ishigami(design.factors)
    status = np.full(design.n_runs, "ok", dtype=object)
    status[[3, 7, 5 * 40 + 1, 5 * 40 + 2]] = "failed"  # blocks 0, 1 and 40
    y[status == "failed"] = np.nan
    result = sobol_indices(design, y, status=status, seed=2)
    _check_rows(result)
    assert result.n_failed == 4
    assert result.n_left_out == 3 * design.block_size
    assert result.n_runs == design.n_runs - 3 * design.block_size
    assert result.settings["n_used"] == 512 - 3
    s1, _, _ = ishigami_indices()
    row = _row(result, ISHIGAMI_NAMES[1], "S1")
    assert row.conf_low <= s1[ISHIGAMI_NAMES[1]] <= row.conf_high


def test_departed_runs_are_capped_not_dropped():
    """y = x1 (uniform on [0, 2]) departs above 1.8: capped at the largest ok FPI, x1 still
    explains everything (S1 = ST ~ 1) and the inert factors ~ 0."""
    specs = _uniform_specs(0.0, 2.0)
    design = sobol_design(specs, 512, seed=3)

    def fn(x):
        return np.where(x[:, 0] > 1.8, np.nan, x[:, 0])

    out = fly(design, fn)
    assert out.departed.sum() > 0
    result = sobol_indices(design, out.fpi_m, status=out.status, seed=3)
    _check_rows(result)
    assert result.n_departed == int(out.departed.sum()) and result.n_failed == 0
    assert result.departed_fpi_m == pytest.approx(np.nanmax(out.fpi_m))
    assert result.departed_fpi_m <= 1.8
    assert _row(result, FACTOR_NAMES[0], "S1").value > 0.9
    for name in FACTOR_NAMES[1:3]:
        assert abs(_row(result, name, "ST").value) < 0.05
    # without a status, a NaN FPI is a departed run too
    again = sobol_indices(design, out.fpi_m, seed=3)
    assert again.n_departed == result.n_departed
    ranked = sobol_indices(design, out.fpi_m, seed=3, departed="rank")
    _check_rows(ranked)
    assert ranked.departed_fpi_m is None and ranked.top(1) == (FACTOR_NAMES[0],)


def test_sobol_same_seed_same_indices():
    d1 = sobol_design(ISHIGAMI_SPECS, 128, seed=5)
    d2 = sobol_design(ISHIGAMI_SPECS, 128, seed=5)
    assert np.array_equal(d1.factors, d2.factors)
    assert not np.array_equal(d1.factors, sobol_design(ISHIGAMI_SPECS, 128, seed=6).factors)
    y = ishigami(d1.factors)
    pd.testing.assert_frame_equal(sobol_indices(d1, y, seed=1).to_frame(), sobol_indices(d2, y, seed=1).to_frame())
    ss = np.random.SeedSequence(42)
    assert np.array_equal(sobol_design(ISHIGAMI_SPECS, 64, seed=ss).factors,
                          sobol_design(ISHIGAMI_SPECS, 64, seed=ss).factors)


# --- designs as data ------------------------------------------------------------------------------


@pytest.mark.parametrize("make", [
    lambda pop: sobol_design(pop, 64, seed=7),
    lambda pop: sobol_design(pop, 64, second_order=True, seed=np.random.SeedSequence(9, spawn_key=(2,))),
    lambda pop: morris_design(pop, 12, levels=6, seed=8),
])
def test_design_to_dict_round_trips(make):
    pop = table1_population()
    pop[THRESHOLD] = parse_distribution("x", {"distribution": "constant", "value": 4.0})
    design = make(pop)
    data = json.loads(json.dumps(design.to_dict()))
    back = GsaDesign.from_dict(data)
    assert back.method == design.method and back.names == design.names
    assert dict(back.settings) == dict(json.loads(json.dumps(dict(design.settings))))
    assert np.array_equal(back.unit, design.unit) and np.array_equal(back.factors, design.factors)
    assert back.specs == design.specs
    for key, col in design.columns().items():
        assert np.array_equal(back.columns()[key], col)


def test_design_maps_through_the_factors_own_inverse_cdfs():
    pop = table1_population()
    pop[ELEVATOR] = parse_distribution("x", {"distribution": "constant", "value": 1.5})
    design = sobol_design(pop, 64, seed=0)
    assert design.names == tuple(n for n in FACTOR_NAMES if n != ELEVATOR)
    assert design.unit.shape == (design.n_runs, 5)
    assert ((design.unit > 0) & (design.unit < 1)).all()
    assert np.isfinite(design.factors).all()
    assert (design.factors[:, FACTOR_NAMES.index(ELEVATOR)] == 1.5).all()
    for k, name in enumerate(design.names):
        np.testing.assert_allclose(pop[name].cdf(design.factors[:, FACTOR_NAMES.index(name)]), design.unit[:, k],
                                   rtol=0, atol=1e-9)
    # Rayleigh factors keep their Table 1 form: the shifted ones start at their shift
    assert design.factors[:, FACTOR_NAMES.index(DWELL)].min() > 0.05
    cols = design.columns()
    assert np.array_equal(cols["design_row"], np.arange(design.n_runs))
    assert np.array_equal(cols["design_block"], np.arange(design.n_runs) // 7)
    with pytest.raises(ValueError):
        design.factors[0, 0] = 1.0  # the design is data: read-only


def test_morris_levels_are_stratum_midpoints():
    design = morris_design(table1_population(), 10, levels=4, seed=0)
    assert design.n_runs == 10 * 7
    assert set(np.unique(design.unit)) <= {0.125, 0.375, 0.625, 0.875}
    steps = np.abs(np.diff(design.unit.reshape(10, 7, 6), axis=1))
    assert np.allclose(steps.max(axis=2), 0.5) and ((steps > 0).sum(axis=2) == 1).all()


# --- Morris -------------------------------------------------------------------------------------


def test_morris_linear_function_known_effects():
    """y = 3 x1 - 0.5 x2 on factors uniform on [0, 2]: per unit probability the effects are
    exactly 6 and -1 (slope times range), so mu_star = 6, 1, 0; sigma = 0."""
    design = morris_design(_uniform_specs(0.0, 2.0), 20, seed=1)
    result = morris_indices(design, 3 * design.factors[:, 0] - 0.5 * design.factors[:, 1], seed=1)
    _check_rows(result)
    names = FACTOR_NAMES[:3]
    np.testing.assert_allclose([_row(result, n, "mu_star").value for n in names], [6.0, 1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose([_row(result, n, "mu").value for n in names], [6.0, -1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose([_row(result, n, "sigma").value for n in names], [0.0, 0.0, 0.0], atol=1e-9)
    assert result.ranked_factors == names


def test_morris_planted_inert_factor_ranks_last():
    pop = table1_population()
    design = morris_design(pop, 20, seed=2)
    x = {n: design.factors[:, j] for j, n in enumerate(FACTOR_NAMES)}
    y = (100 * np.abs(x[PITCH]) + 5 * x[DWELL] + 3 * np.abs(x[ELEVATOR]) * x[REACTION]
         + 0.3 * np.abs(x[ALT_ERR]))
    result = morris_indices(design, y, seed=2)
    _check_rows(result)
    assert result.ranked_factors[-1] == THRESHOLD
    inert = _row(result, THRESHOLD, "mu_star")
    assert inert.value == pytest.approx(0.0, abs=1e-12) and inert.conf_high == pytest.approx(0.0, abs=1e-12)
    assert _row(result, THRESHOLD, "sigma").value == pytest.approx(0.0, abs=1e-12)
    assert result.top(1) == (PITCH,)
    others = [_row(result, n, "mu_star").conf_low for n in FACTOR_NAMES if n != THRESHOLD]
    assert min(others) > 0.1
    assert result.settings["effect_unit"] == "m per unit probability"


def test_failed_runs_leave_out_their_morris_trajectory():
    design = morris_design(_uniform_specs(0.0, 2.0), 12, seed=3)
    y = 3 * design.factors[:, 0]
    status = np.full(design.n_runs, "ok", dtype=object)
    status[[0, 5]] = "failed"  # trajectories 0 and 1 (4 rows each)
    result = morris_indices(design, np.where(status == "failed", np.nan, y), status=status, seed=3)
    assert result.n_failed == 2 and result.n_left_out == 8 and result.settings["n_used"] == 10
    assert _row(result, FACTOR_NAMES[0], "mu_star").value == pytest.approx(6.0)


# --- given data -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def planted_runs():
    """The default planted box model: 2000 runs, the tail above 8 m departed, 1 % failed.

    At 2000 runs every method put the planted three first on each of 6 other seeds tried (at 1000
    runs, 15 of 20 method-seed pairs: the weak factors e_h, T_RT sit near the inert one)."""
    return synthetic_runs(2000, seed=3, failed_fraction=0.01)


@pytest.fixture(scope="module")
def graded_runs():
    return synthetic_runs(1000, seed=1, fpi=graded_fpi_m, departed_above_m=12.0, failed_fraction=0.01)


@pytest.fixture(scope="module")
def planted_results(planted_runs):
    return {m: from_data_indices(planted_runs, m, seed=0, n_resamples=10) for m in FROM_DATA_METHODS}


@pytest.fixture(scope="module")
def graded_results(graded_runs):
    return {m: from_data_indices(graded_runs, m, seed=0, n_resamples=10) for m in FROM_DATA_METHODS}


@pytest.mark.slow
@pytest.mark.parametrize("method", ["delta", "pawn", "rbd-fast", "hdmr"])
def test_from_data_planted_box_model(method, planted_runs, planted_results):
    result = planted_results[method]
    _check_rows(result)
    assert result.top(1) == (PITCH,)
    counts = planted_runs["status"].value_counts()
    assert result.n_failed == counts["failed"] and result.n_departed == counts["departed"]
    assert result.n_runs == len(planted_runs) - counts["failed"]
    assert set(result.top(3)) == {PITCH, DWELL, ELEVATOR}
    if method in ("rbd-fast", "hdmr"):  # variance-based first order of the inert factor: 0
        row = _row(result, THRESHOLD, "S1")
        assert row.conf_low <= 0.0 <= row.conf_high


@pytest.mark.parametrize("method", ["delta", "pawn", "rbd-fast", "hdmr"])
def test_from_data_graded_model_ranks_inert_last(method, graded_results):
    result = graded_results[method]
    _check_rows(result)
    assert set(result.top(2)) == {PITCH, DWELL}  # close for delta: the order of the two is seed-dependent
    assert result.ranked_factors[-1] == THRESHOLD


@pytest.mark.parametrize("method", ["rbd-fast", "hdmr"])
def test_from_data_null_fpi_gives_zero_first_order_indices(method):
    """An FPI that no factor affects: every first-order index is 0 within its interval."""
    runs = synthetic_runs(1000, seed=2, fpi=lambda r, g: g.normal(5.0, 1.0, len(r)), departed_above_m=None)
    result = from_data_indices(runs, method, seed=0, n_resamples=20)
    _check_rows(result)
    first = result.to_frame().query("index == 'S1'")
    assert (first["conf_low"] <= 0).all() and (first["conf_high"] >= 0).all()
    assert first["value"].abs().max() < 0.02


def test_from_data_rows_per_method(planted_results):
    delta = planted_results["delta"].to_frame()
    assert set(delta["index"]) == {"delta", "S1"}
    assert set(planted_results["pawn"].to_frame()["index"]) == {"pawn_median", "pawn_max"}
    hdmr = planted_results["hdmr"].to_frame()
    assert set(hdmr["index"]) == {"S1", "ST", "S2"}
    assert len(hdmr[hdmr["index"] == "S2"]) == 15 and f"{DWELL}:{PITCH}" in set(hdmr["factor"])
    assert planted_results["rbd-fast"].main_index == "S1"


def test_from_data_is_deterministic_and_leaves_global_state_alone(planted_runs):
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    formatwarning = warnings.formatwarning
    filters = list(warnings.filters)
    a = from_data_indices(planted_runs, "pawn", seed=4, n_resamples=10)
    assert np.array_equal(np.random.get_state()[1], before)
    assert warnings.formatwarning is formatwarning and list(warnings.filters) == filters
    b = from_data_indices(planted_runs, "pawn", seed=4, n_resamples=10)
    pd.testing.assert_frame_equal(a.to_frame(), b.to_frame())


def test_from_data_factors_argument_and_constant_columns(planted_runs):
    runs = planted_runs.copy()
    runs[REACTION] = 0.3  # constant: left out by default
    result = from_data_indices(runs, "rbd-fast", seed=0, n_resamples=10)
    assert REACTION not in result.factors and len(result.factors) == 5
    two = from_data_indices(planted_runs, "rbd-fast", seed=0, n_resamples=10, factors=[THRESHOLD, PITCH])
    assert two.factors == (PITCH, THRESHOLD)


def test_pawn_bootstrap_statistics_equal_salibs_with_ties(planted_runs):
    """The one-pass KS distances of the PAWN bootstrap are SALib's, also on a resample full of
    duplicated runs and tied (capped) FPI values."""
    from SALib.analyze import pawn

    from hfsim.studies.gsa.indices import _pawn_ks

    usable = planted_runs[planted_runs["status"] != "failed"]
    x = usable[list(FACTOR_NAMES)].to_numpy(float)
    y = np.minimum(usable["fpi_m"].to_numpy(float), 4.0)  # a tie block at the top
    pick = np.random.default_rng(0).integers(0, len(y), len(y))
    problem = {"num_vars": 6, "names": list(FACTOR_NAMES), "bounds": [[0.0, 1.0]] * 6}
    for xs, ys in ((x, y), (x[pick], y[pick])):
        ks = _pawn_ks(xs, ys, 10)
        si = pawn.analyze(problem, xs, ys, S=10)
        np.testing.assert_allclose(np.nanmedian(ks, axis=0), si["median"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.nanmax(ks, axis=0), si["maximum"], rtol=0, atol=1e-12)


def test_moment_independent_indices_see_only_ranks(planted_runs, planted_results):
    """PAWN compares CDFs: replacing the FPI by its rank (departures tied on top) changes it only
    through the tie of the worst ok run with the departed ones."""
    ranked = from_data_indices(planted_runs, "pawn", seed=0, n_resamples=10, departed="rank")
    capped = planted_results["pawn"]
    assert ranked.departed_fpi_m is None and capped.departed_fpi_m == pytest.approx(
        planted_runs.loc[planted_runs["status"] == "ok", "fpi_m"].max())
    for name in capped.factors:
        assert ranked.values()[name] == pytest.approx(capped.values()[name], abs=0.01)


def test_from_data_reads_a_dataset(tmp_path, planted_runs):
    from hfsim.analysis.synthetic import write_synthetic_dataset
    from hfsim.dataset import load_dataset

    dataset = load_dataset(write_synthetic_dataset(tmp_path / "d", planted_runs))
    a = from_data_indices(dataset, "rbd-fast", seed=0, n_resamples=10)
    b = from_data_indices(dataset.runs, "rbd-fast", seed=0, n_resamples=10)
    c = from_data_indices(planted_runs, "rbd-fast", seed=0, n_resamples=10)
    pd.testing.assert_frame_equal(a.to_frame(), b.to_frame())
    pd.testing.assert_frame_equal(a.to_frame(), c.to_frame())


# --- output ------------------------------------------------------------------------------------


def test_write_indices_and_figure(tmp_path, planted_results):
    result = planted_results["hdmr"]
    paths = write_indices(result, tmp_path / "gsa")
    table = pd.read_csv(paths["csv"])
    assert list(table.columns) == INDICES_COLUMNS
    assert len(table) == len(result.to_frame())
    assert paths["figure"].stat().st_size > 1000
    assert json.loads(paths["json"].read_text())["method"] == "hdmr"
    fig = plot_indices(result)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "S1, ST [1]" and ax.get_ylabel() == "factor"
    assert any(FACTORS[PITCH].symbol in t.get_text() for t in ax.get_yticklabels())


def test_morris_figure_axis_has_the_unit():
    design = morris_design(_uniform_specs(0.0, 2.0), 10, seed=0)
    fig = plot_indices(morris_indices(design, design.factors[:, 0], seed=0))
    assert fig.axes[0].get_xlabel() == "mu_star, sigma [m]"


# --- errors ------------------------------------------------------------------------------------


@pytest.mark.parametrize("call, message", [
    (lambda: sobol_design(ISHIGAMI_SPECS, 1000, seed=0),
     "n must be a power of two (Sobol' points balance only there), e.g. 512 or 1024; got 1000"),
    (lambda: sobol_design(ISHIGAMI_SPECS, 32, seed=0), "n must be an integer >= 64; got 32"),
    (lambda: sobol_design(ISHIGAMI_SPECS, 64.5, seed=0), "n must be an integer >= 64; got 64.5"),
    (lambda: sobol_design(ISHIGAMI_SPECS, 64, seed=-1),
     "seed must be an integer >= 0 and <= 9223372036854775807 or a numpy.random.SeedSequence; got -1"),
    (lambda: sobol_design({**ISHIGAMI_SPECS, "dwell_time": ISHIGAMI_SPECS[DWELL]}, 64, seed=0),
     "unknown factor 'dwell_time'; did you mean 'dwell_time_s'?"),
    (lambda: sobol_design(_uniform_specs(0, 1, names=()), 64, seed=0),
     "specs must be a population with at least 1 random factor; got 'all constant'"),
    (lambda: morris_design(ISHIGAMI_SPECS, 3, seed=0), "trajectories must be an integer >= 10 and <= 1000000; got 3"),
    (lambda: morris_design(ISHIGAMI_SPECS, 10, levels=5, seed=0),
     "levels must be an even integer (Morris steps of levels/(2(levels-1)) need it); got 5"),
    (lambda: from_data_indices(synthetic_runs(200, seed=0), "rbdfast", seed=0),
     "unknown given-data method 'rbdfast'; did you mean 'rbd-fast'?"),
    (lambda: from_data_indices(synthetic_runs(200, seed=0), "hdmr", seed=0),
     "usable runs for hdmr must be at least 300; got 200"),
    (lambda: from_data_indices(synthetic_runs(50, seed=0), "delta", seed=0),
     "usable runs for delta must be at least 100; got 50"),
    (lambda: from_data_indices(synthetic_runs(200, seed=0), "pawn", seed=0, departed="drop"),
     "unknown departed rule 'drop'; known: 'cap', 'rank'"),
    (lambda: from_data_indices(synthetic_runs(200, seed=0), "pawn", seed=0, factors=["pitch_error_rad"]),
     "unknown factor 'pitch_error_rad'; did you mean 'pitch_observation_error_rad'?"),
    (lambda: from_data_indices(synthetic_runs(200, seed=0), "pawn", seed=0, n_resamples=5),
     "n_resamples must be an integer >= 10; got 5"),
    (lambda: from_data_indices(synthetic_runs(300, seed=0), "hdmr", seed=0, n_resamples=200),
     "n_resamples must be an integer <= 100 for hdmr (SALib's bootstrap limit); got 200"),
    (lambda: from_data_indices(synthetic_runs(200, seed=0, fpi=lambda r, g: np.full(len(r), 1.5)), "pawn", seed=0),
     "fpi_m in the runs table must be varying across the runs (no index of a constant); got 1.5"),
    (lambda: sobol_indices(sobol_design(ISHIGAMI_SPECS, 64, seed=0), np.zeros(10), seed=0),
     "fpi_m must be an array of 320 values (one per design row, in order); got 10"),
    (lambda: sobol_indices(morris_design(ISHIGAMI_SPECS, 10, seed=0), np.zeros(40), seed=0),
     "design must be a sobol design; got 'a morris design'"),
    (lambda: sobol_indices(sobol_design(ISHIGAMI_SPECS, 64, seed=0), np.full(320, np.nan), seed=0),
     "ok runs in the sobol design must be at least 2 (flights with an FPI); got 0"),
    (lambda: sobol_indices(sobol_design(ISHIGAMI_SPECS, 64, seed=0), np.ones(320), seed=0,
                           status=np.full(320, "faild")),
     "unknown status 'faild'; did you mean 'failed'?"),
])
def test_errors_are_one_named_line(call, message):
    with pytest.raises(HfsimError) as info:
        call()
    assert str(info.value) == message
    assert "\n" not in str(info.value)
    assert isinstance(info.value, (ConfigError, DatasetError))


def test_morris_design_from_python_refuses_an_impossible_size_at_once():
    """The library bounds trajectories like the CLI does (it once spun on 10**12 from Python)."""
    from hfsim.cli_args import SIZE_LIMITS
    from hfsim.studies.gsa.designs import MORRIS_MAX_TRAJECTORIES

    assert SIZE_LIMITS["trajectories"].maximum == MORRIS_MAX_TRAJECTORIES
    with pytest.raises(ConfigError, match=r"^trajectories must be an integer >= 10 and <= 1000000; got 1000000000000$"):
        morris_design(table1_population(), 10**12, seed=0)
