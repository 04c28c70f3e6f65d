"""Known-answer tests of the boundary study (active learning, AK-MCS in batches), without JSBSim.

Analytic limit states g(u) in u-space, flown through a FunctionEvaluator as FPI = FPM - g(u)
(poor where g < 0), with P(poor) known exactly:

* the four-branch series system (Echard et al. 2011, k = 6) in 2-D: the pitch observation error
  and the elevator motor error are random (Table 1), the other four factors constant;
  P = 4.4573e-3 by quadrature (P(|b| > 3) + E[2 Phi(-(3 + 0.2 b^2)); |b| < 3], b ~ N(0, 1));
* a linear limit state g = beta - a.u in 6-D (the full Table 1 population, Rayleigh factors
  included, through their own CDFs): P = Phi(-beta), at P = 0.2 and P = 0.5;
* the same linear limit state where flights with a long reaction time depart (u_RT > 1.5,
  FPI NaN), as on the paper's flights: P = 1 - BVN(beta, 1.5; rho = a_RT).

The targets are those of issue 13: balanced accuracy >= 0.90 on an independent 4000-point
reference sample with at most 100 flights; |P - exact| <= 0.02 with the 95 % interval covering
the exact value with at most 150 flights. Everything is seeded, so the tests are deterministic;
a known-answer run is one seed of a method whose result varies with the seed, so a failure after
a change of the algorithm is a reason to look at several seeds, not to pick another. Measured on
the departure problem, seeds 1-5 with 1e5 candidates and 1-3 with 5e4: P(poor) 0.2424-0.2447
(exact 0.2448), balanced accuracy >= 0.999, every interval covering, its upper end 0.43-0.96
(the departure classifier's uncertainty; see :mod:`hfsim.studies.boundary.surrogate`). The known-answer runs take 5-25 s each (a GP fit and
a 1e5-candidate prediction per round); ``pytest --log-cli-level=INFO`` prints what each measured.
"""

from __future__ import annotations

import json
import logging
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from hfsim.errors import ConfigError, UnknownNameError
from hfsim.factors import FACTOR_NAMES, parse_distribution, table1_population
from hfsim.studies.batch import Evaluated, FunctionEvaluator
from hfsim.studies.boundary import (
    BoundaryResult,
    balanced_accuracy,
    learn_boundary,
    rebuild_surrogate,
    sample_good_region,
)
from hfsim.studies.transform import FactorSpace

log = logging.getLogger(__name__)

FPM_M = 30.0
REFERENCE_SIZE = 4000
REFERENCE_SEED = 20_240_613
FOUR_BRANCH_P = 4.4573314906264875e-3
"""k = 6, by scipy.integrate.quad of the expression in the module docstring."""
DIRECTION = np.array([1.0, -0.5, 0.3, 0.8, 0.4, 1.2])
DIRECTION = DIRECTION / np.linalg.norm(DIRECTION)
RT_AXIS = FACTOR_NAMES.index("reaction_time_s")
RT_DEPART_U = 1.5


def space_2d() -> FactorSpace:
    specs = table1_population()
    constants = {"dwell_time_s": 0.3, "altitude_observation_error_m": 0.0, "altitude_threshold_m": 4.0,
                 "reaction_time_s": 0.2}
    for name, value in constants.items():
        specs[name] = parse_distribution(name, {"distribution": "constant", "value": value})
    return FactorSpace(specs)


def space_6d() -> FactorSpace:
    return FactorSpace(table1_population())


def four_branch(u: np.ndarray, k: float = 6.0) -> np.ndarray:
    x1, x2 = u[:, 0], u[:, 1]
    s = math.sqrt(2.0)
    return np.minimum.reduce([
        3 + 0.1 * (x1 - x2) ** 2 - (x1 + x2) / s,
        3 + 0.1 * (x1 - x2) ** 2 + (x1 + x2) / s,
        (x1 - x2) + k / s,
        (x2 - x1) + k / s,
    ])


def linear(beta: float):
    return lambda u: beta - u @ DIRECTION


def flights(space: FactorSpace, g, departs=None) -> FunctionEvaluator:
    def fpi(x):
        u = space.to_normal(x)
        out = FPM_M - g(u)
        if departs is not None:
            out[departs(u)] = np.nan
        return out
    return FunctionEvaluator(fpi)


def reference_score(result: BoundaryResult, space: FactorSpace, poor) -> float:
    """Balanced accuracy of the result's labels on an independent reference sample."""
    u = np.random.default_rng(REFERENCE_SEED).standard_normal((REFERENCE_SIZE, space.dim))
    _, label = result.predict(space.to_factors(u))
    return balanced_accuracy(label == "good", ~poor(u))


def check_targets(result: BoundaryResult, exact: float, accuracy: float, calls: int, name: str) -> None:
    """The issue's targets; the measured numbers are logged (``pytest --log-cli-level=INFO``)."""
    log.info(
        "%s: %d flights (%s), balanced accuracy %.4f, P(poor) %.5f [%.5f, %.5f], exact %.5f, "
        "fit %.2f s + selection %.2f s", name, result.flights, result.stopped, accuracy, result.p_poor,
        result.ci_low, result.ci_high, exact, sum(result.fit_s), sum(result.select_s),
    )
    assert calls == result.flights
    assert accuracy >= 0.90, accuracy
    assert abs(result.p_poor - exact) <= 0.02, (result.p_poor, exact)
    assert result.ci_low <= exact <= result.ci_high, (result.ci_low, exact, result.ci_high)


# --- known answers ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def four_branch_100():
    space = space_2d()
    ev = flights(space, four_branch)
    return learn_boundary(ev, space, FPM_M, budget=100, seed=1), ev, space


@pytest.mark.slow  # tens of seconds (CI runs it; `-m "not slow"` skips it)
def test_four_branch_within_100_flights(four_branch_100):
    result, ev, space = four_branch_100
    accuracy = reference_score(result, space, lambda u: four_branch(u) < 0)
    check_targets(result, FOUR_BRANCH_P, accuracy, ev.calls, "four-branch, budget 100")
    assert abs(result.p_poor - FOUR_BRANCH_P) <= 0.1 * FOUR_BRANCH_P  # a rare event: 10 % relative
    # AK-MCS's own rule ends it before the budget: min U >= 2 on the pool
    assert result.stopped == "u" and result.flights < 100 and result.last.min_u >= 2.0
    # the interval narrows as the boundary is learned, and covers the answer from the first round
    widths = [r.ci_high - r.ci_low for r in result.history]
    assert widths[-1] < 0.05 * widths[0]
    assert all(r.ci_low <= FOUR_BRANCH_P <= r.ci_high for r in result.history)


@pytest.mark.slow  # tens of seconds (CI runs it; `-m "not slow"` skips it)
@pytest.mark.parametrize("p_exact", [0.2, 0.5])
def test_linear_6d_within_100_flights(p_exact):
    beta = float(stats.norm.isf(p_exact))
    space = space_6d()
    ev = flights(space, linear(beta))
    result = learn_boundary(ev, space, FPM_M, budget=100, seed=1)
    accuracy = reference_score(result, space, lambda u: linear(beta)(u) < 0)
    check_targets(result, p_exact, accuracy, ev.calls, f"linear 6-D P = {p_exact}, budget 100")
    assert result.rounds == 1 + math.ceil((100 - 18) / 8)  # 18 = 3 x 6 initial flights, then batches of 8


@pytest.mark.slow  # tens of seconds (CI runs it; `-m "not slow"` skips it)
def test_departures_in_a_region_of_long_reaction_times():
    beta = float(stats.norm.isf(0.2))
    space = space_6d()
    departs = lambda u: u[:, RT_AXIS] > RT_DEPART_U
    ev = flights(space, linear(beta), departs)
    result = learn_boundary(ev, space, FPM_M, budget=150, seed=1)
    rho = DIRECTION[RT_AXIS]
    exact = 1.0 - stats.multivariate_normal(mean=[0, 0], cov=[[1, rho], [rho, 1]]).cdf([beta, RT_DEPART_U])
    accuracy = reference_score(result, space, lambda u: (linear(beta)(u) < 0) | departs(u))
    check_targets(result, exact, accuracy, ev.calls, "linear 6-D P = 0.2 with departures, budget 150")
    assert result.last.n_departed > 0 and result.surrogate.departure_model.kind == "classification"
    # a departed flight is poor whatever its other factors: the region's core is labelled poor
    u = np.zeros((1, 6))
    u[0, RT_AXIS] = 2.5
    assert result.predict(space.to_factors(u))[1][0] == "poor"
    u[0, RT_AXIS] = 0.0
    assert result.predict(space.to_factors(u))[1][0] == "good"  # g(0) = beta > 0


# --- determinism, the model file, the result -----------------------------------------------------

@pytest.fixture(scope="module")
def small_study():
    """A short study on the 6-D linear limit state with a departure region (both models)."""
    space = space_6d()
    beta = float(stats.norm.isf(0.3))
    ev = flights(space, linear(beta), lambda u: u[:, RT_AXIS] > 1.0)
    result = learn_boundary(ev, space, FPM_M, budget=42, batch=12, candidates=20_000, seed=7)
    return result, ev, space, beta


def test_replay_gives_the_same_batches_and_history(small_study):
    result, ev, space, beta = small_study
    ev2 = flights(space, linear(beta), lambda u: u[:, RT_AXIS] > 1.0)
    again = learn_boundary(ev2, space, FPM_M, budget=42, batch=12, candidates=20_000,
                           seed=np.random.SeedSequence(7))
    assert len(ev.history) == len(ev2.history) == result.rounds
    for a, b in zip(ev.history, ev2.history):
        assert np.array_equal(a["factors"], b["factors"])
        assert np.array_equal(a["columns"]["round"], b["columns"]["round"])
    assert again.history == result.history  # every float bit for bit
    assert again.model_dict() == result.model_dict()
    assert [int(h["columns"]["round"][0]) for h in ev.history] == list(range(result.rounds))


def _runs_table(ev: FunctionEvaluator) -> pd.DataFrame:
    """The evaluator's flights as a dataset's runs table would hold them."""
    x = np.concatenate([h["factors"] for h in ev.history])
    fpi = np.concatenate([h["fpi_m"] for h in ev.history])
    table = pd.DataFrame(x, columns=list(FACTOR_NAMES))
    table.insert(0, "run_id", np.arange(len(x), dtype=np.int64))
    table["fpi_m"] = fpi
    table["status"] = np.where(np.isfinite(fpi), "ok", "departed")
    return table.sample(frac=1.0, random_state=0)  # a dataset's row order is not the study's


def test_model_json_rebuilds_the_same_predictions(small_study):
    result, ev, space, _ = small_study
    model = json.loads(json.dumps(result.model_dict()))  # through JSON, as model.json
    assert model["training_run_ids"] == list(range(result.flights))
    assert model["departed_run_ids"] and model["departure_model"] is not None
    assert set(model["fpi_model"]) >= {"constant", "length_scale", "noise", "target"}
    assert model["study"]["candidates"]["n"] == 20_000
    rebuilt = rebuild_surrogate(model, _runs_table(ev))
    x = space.sample(500, np.random.default_rng(3))
    p_a, label_a = result.predict(x)
    p_b, label_b = rebuilt.predict(x)
    assert np.array_equal(p_a, p_b) and np.array_equal(label_a, label_b)
    assert rebuilt.to_dict()["fpi_model"]["length_scale"] == model["fpi_model"]["length_scale"]


def test_rebuild_needs_the_training_rows(small_study):
    result, ev, _, _ = small_study
    table = _runs_table(ev)
    from hfsim.errors import DatasetError

    with pytest.raises(DatasetError, match=r"^runs table must be one with all 42 training runs of the model; got 'run 5 missing'$"):
        rebuild_surrogate(result.model_dict(), table[table["run_id"] != 5])
    with pytest.raises(ConfigError, match="model.format must be"):
        rebuild_surrogate({"format": "pickle"}, table)


def test_result_summary_frame_predict_and_region(small_study):
    result, _, space, _ = small_study
    summary = json.loads(json.dumps(result.to_dict(), allow_nan=False))
    for key in ("p_poor", "ci_low", "ci_high", "flights", "rounds", "fpm_m"):
        assert key in summary
    assert summary["flights"] == 42 and summary["rounds"] == 3 and summary["fpm_m"] == FPM_M
    assert summary["ci_low"] <= summary["p_poor"] <= summary["ci_high"]
    frame = result.to_frame()
    assert list(frame["flights"]) == [18, 30, 42] and list(frame["round"]) == [0, 1, 2]
    assert {"round", "flights", "p_poor", "ci_low", "ci_high", "min_u", "fit_s", "select_s"} <= set(frame.columns)
    assert (frame["fit_s"] > 0).all() and result.surrogate_s > 0
    x = space.sample(200, np.random.default_rng(5))
    p_good, label = result.predict(x)
    assert p_good.shape == (200,) and set(label) <= {"good", "poor"}
    assert (p_good[label == "poor"] <= 0.5).all()  # poor: a model's mean on the poor side
    p_rev, _ = result.predict(x[::-1])
    assert np.allclose(p_rev[::-1], p_good)  # row for row, in input order
    inside = result.contains(x, level=0.9)
    assert inside.dtype == bool and np.array_equal(inside, p_good >= 0.9)
    with pytest.raises(ConfigError, match=r"level must be a finite number > 0 and < 1; got 1.5"):
        result.contains(x, level=1.5)
    design = sample_good_region(result, 50, seed=1)
    assert design.shape == (50, 6) and result.contains(design).all()
    assert np.array_equal(design, sample_good_region(result, 50, seed=1))
    with pytest.raises(ConfigError, match=r"^the good region at p_good >= 0.9 must be large enough to sample 50 runs"):
        sample_good_region(result, 50, seed=1, max_draws=10)
    with pytest.raises(ConfigError, match=r"factors must be an array of shape \(n, 6\)"):
        result.predict(x[:, :3])


def test_failed_flights_are_left_out_and_counted():
    space = space_6d()
    inner = flights(space, linear(0.0))

    def evaluate(factors, columns=None):  # every fifth run is a program error
        out = inner(factors, columns)
        status = out.status.copy()
        status[out.run_id % 5 == 4] = "failed"
        return Evaluated(out.run_id, np.where(status == "ok", out.fpi_m, np.nan), status)

    result = learn_boundary(evaluate, space, FPM_M, budget=34, candidates=5_000, seed=3)
    assert result.last.n_failed == sum(1 for i in range(34) if i % 5 == 4) == 6
    assert result.flights == 34 and result.surrogate.n_train == 28
    assert all(i % 5 != 4 for i in result.model_dict()["training_run_ids"])
    assert result.to_dict()["n_failed"] == 6


def test_eff_learning_function_learns_the_linear_boundary():
    space = space_6d()
    ev = flights(space, linear(0.0))
    result = learn_boundary(ev, space, FPM_M, budget=58, learning="EFF", candidates=30_000, seed=2)
    accuracy = reference_score(result, space, lambda u: linear(0.0)(u) < 0)
    check_targets(result, 0.5, accuracy, ev.calls, "linear 6-D P = 0.5, EFF, budget 58")


# --- errors --------------------------------------------------------------------------------------

@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"budget": 10}, ConfigError, r"^budget must be >= the initial design \(18 flights\); got 10$"),
        ({"budget": 30, "initial": 40}, ConfigError, r"^budget must be >= the initial design \(40 flights\); got 30$"),
        ({"budget": 50, "fpm_m": 0.0}, ConfigError, r"^fpm_m must be a finite number > 0 \[m\]; got 0.0$"),
        ({"budget": 50, "fpm_m": -5}, ConfigError, r"^fpm_m must be a finite number > 0 \[m\]; got -5$"),
        ({"budget": 50, "batch": 0}, ConfigError, r"^batch must be an integer >= 1; got 0$"),
        ({"budget": 50, "learning": "EFFF"}, UnknownNameError, r"^unknown learning function 'EFFF'; did you mean 'EFF'\?$"),
        ({"budget": 50, "learning": "u"}, UnknownNameError, r"^unknown learning function 'u'; known: 'EFF', 'U'$"),
        ({"budget": 50, "stop_u": 0}, ConfigError, r"^stop_u must be a finite number > 0; got 0$"),
        ({"budget": 50, "candidates": 10}, ConfigError, r"^candidates must be an integer >= 100; got 10$"),
    ],
)
def test_one_line_errors(kwargs, error, message):
    space = space_6d()
    ev = flights(space, linear(0.0))
    args = {"fpm_m": FPM_M, **kwargs}
    with pytest.raises(error, match=message) as info:
        learn_boundary(ev, space, args.pop("fpm_m"), **args)
    assert "\n" not in str(info.value)
    assert ev.calls == 0  # nothing is flown before the arguments are checked


# --- figures -------------------------------------------------------------------------------------

@pytest.mark.slow
def test_figures(four_branch_100):
    from matplotlib.figure import Figure

    from hfsim.analysis.knn_boundary import knn_map
    from hfsim.analysis.labels import label_runs
    from hfsim.dataset import Dataset
    from hfsim.studies.boundary.maps import boundary_map
    from hfsim.studies.boundary.plots import plot_boundary_map, plot_convergence

    result, _, space = four_branch_100
    fig = plot_convergence(result, reference=FOUR_BRANCH_P)
    assert isinstance(fig, Figure)
    assert all(ax.get_xlabel() or ax.get_ylabel() for ax in fig.axes)

    # a Monte Carlo dataset of the same problem for the k-NN map beside the learned one
    x = space.sample(3000, np.random.default_rng(11))
    runs = pd.DataFrame(x, columns=list(FACTOR_NAMES))
    runs["fpi_m"] = FPM_M - four_branch(space.to_normal(x))
    runs["status"] = "ok"
    labels = label_runs(Dataset.from_frame(runs), fpm_m=FPM_M)
    pair = ("pitch_observation_error_rad", "elevator_motor_error_deg")
    kmap = knn_map(labels, pair, grid_points=30, seed=0)
    fig = plot_boundary_map(result, pair, knn_map=kmap)
    labelled = [ax for ax in fig.axes if ax.get_xlabel()]
    assert len(labelled) == 2 and all("[rad]" in ax.get_xlabel() for ax in labelled)
    assert all("[deg]" in ax.get_ylabel() for ax in labelled)
    bmap = boundary_map(result, pair, grid_points=20, others="median")
    assert bmap.probability_good.shape == (20, 20) and bmap.others == "median"
    # in 2-D (the other factors constant) the map is the classifier itself: the centre is good,
    # the far corner along the first branch (x1 + x2 large) is poor
    assert bmap.probability_good[10, 10] > 0.99 and bmap.probability_good[-1, -1] < 0.01
    assert isinstance(plot_boundary_map(result, pair, boundary=bmap), Figure)
    with pytest.raises(UnknownNameError, match="unknown random factor of the study 'dwell_time_s'"):
        boundary_map(result, ("dwell_time_s", "elevator_motor_error_deg"))
