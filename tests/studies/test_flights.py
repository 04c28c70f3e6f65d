"""The flights evaluator: batches of an adaptive study flown into a dataset, resumable, the same on
any executor. Analytic fake flights (tests/studies/analytic.py), no JSBSim."""

from __future__ import annotations

import numpy as np
import pytest

from hfsim.campaign import InlineExecutor, LocalExecutor
from hfsim.campaign.store import DatasetSpec
from hfsim.campaign.worker import FlightSpec, flyer_path
from hfsim.dataset import read_manifest, read_runs
from hfsim.errors import DatasetError
from hfsim.factors import table1_population
from hfsim.studies.flights import open_study
from hfsim.studies.transform import FactorSpace

from .analytic import AnalyticFactory

FACTORY = AnalyticFactory("linear", fpm_m=10.0, beta=2.0)


def _spec(seed=5):
    flight = FlightSpec("paper", "f16", trajectories=False, flyer=flyer_path(FACTORY))
    return DatasetSpec.for_flight("boundary", "toy", {"toy": {"seed": seed}}, flight, seed=seed,
                                  columns={"round": "int64"})


def toy_study(evaluate, seed=5, rounds=3, batch=6):
    """A deterministic 'adaptive' study: each round samples around the worst point so far."""
    space = FactorSpace(table1_population())
    rng = np.random.default_rng(seed)
    x = space.sample(batch, rng)
    out = [evaluate(x, {"round": 0})]
    for r in range(1, rounds):
        worst = x[np.nanargmax(out[-1].fpi_m)]
        x = np.clip(worst + 0.01 * rng.standard_normal((batch, 6)), space.to_factors(np.full((1, 6), -6))[0],
                    space.to_factors(np.full((1, 6), 6))[0])
        out.append(evaluate(x, {"round": r}))
    return np.concatenate([o.fpi_m for o in out])


def test_batches_are_runs_with_their_columns(tmp_path):
    with open_study(tmp_path / "s", _spec(), InlineExecutor(), quiet=True) as (evaluate, store):
        fpi = toy_study(evaluate)
    runs = read_runs(tmp_path / "s").to_pandas()
    assert runs["run_id"].tolist() == list(range(18))
    assert runs["round"].tolist() == [0] * 6 + [1] * 6 + [2] * 6
    assert np.array_equal(runs["fpi_m"].to_numpy(), fpi)
    assert (runs["seed_spawn_key"] == runs["run_id"]).all()


def test_a_resumed_study_flies_nothing_twice_and_gets_the_same_answers(tmp_path):
    with open_study(tmp_path / "s", _spec(), InlineExecutor(), quiet=True) as (evaluate, _):
        toy_study(evaluate, rounds=2)  # "killed" after two rounds
    with open_study(tmp_path / "s", _spec(), InlineExecutor(), quiet=True) as (evaluate, _):
        again = toy_study(evaluate, rounds=3)
    sessions = read_manifest(tmp_path / "s")["sessions"]
    assert [s["runs_flown"] for s in sessions] == [12, 6]
    with open_study(tmp_path / "fresh", _spec(), InlineExecutor(), quiet=True) as (evaluate, _):
        assert np.array_equal(toy_study(evaluate, rounds=3), again)


def test_one_or_two_workers_give_the_same_flights(tmp_path):
    with open_study(tmp_path / "a", _spec(), InlineExecutor(), quiet=True) as (evaluate, _):
        a = toy_study(evaluate)
    with LocalExecutor(2) as executor, open_study(tmp_path / "b", _spec(), executor, quiet=True) as (evaluate, _):
        b = toy_study(evaluate)
    assert np.array_equal(a, b)
    ra, rb = (read_runs(tmp_path / d).to_pandas().drop(columns="wall_time_s") for d in ("a", "b"))
    assert ra.equals(rb)


def test_a_study_whose_proposals_changed_is_refused(tmp_path):
    with open_study(tmp_path / "s", _spec(), InlineExecutor(), quiet=True) as (evaluate, _):
        toy_study(evaluate, seed=5)
    with pytest.raises(DatasetError, match="was flown with other factor values or another seed"):
        with open_study(tmp_path / "s", _spec(), InlineExecutor(), quiet=True) as (evaluate, _):
            toy_study(evaluate, seed=6)
