"""Feature scores of the good/poor labels by extra trees: a second opinion on the factor ranking.

Method (EMA Workbench's ``get_ex_feature_scores``, Jaxa-Rozen & Kwakkel 2018): an
``ExtraTreesClassifier`` (scikit-learn) is fitted to the good/poor label of every usable run
(:class:`hfsim.analysis.labels.Labels`), with ``max_features = round(n_factors / 3)`` (at least
1: two of the six factors drawn at each split), ``min_samples_leaf = max(1, round(sqrt(n_runs /
1000)))`` and each tree on a bootstrap sample of the runs. A factor's score is its mean decrease
in Gini impurity (``feature_importances_``): the scores of a fit sum to 1.

Uncertainty: `repeats` fits, each on a bootstrap resample of the runs with its own tree seed,
both from child stream ``(FEATURE_STREAM, r)`` of `seed` (derived, not spawned); the score is their mean and ``[score_low, score_high]`` the
percentile interval at `confidence` of the repeats (widened to contain the mean, which it almost
always does). The interval therefore holds both the sampling error of the runs and the forest's
own randomness. Impurity scores are not zero for an inert factor (trees split on noise too: about
``1 / n_factors`` shrunk by how much the others explain), so read them as a ranking, the inert
factor last, not against 0. Ranks follow the score, largest first.

This module is analysis: it reads labels, nothing else.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from sklearn.ensemble import ExtraTreesClassifier

from .. import files
from ..errors import check_integer, check_number, unknown_name
from ..seeds import check_seed
from .knn_boundary import stratified_subsample
from .labels import Labels

__all__ = ["FEATURE_SCORES_COLUMNS", "FEATURE_SCORES_CSV", "FeatureScores", "feature_scores"]

log = logging.getLogger(__name__)

FEATURE_SCORES_COLUMNS = ["factor", "score", "score_low", "score_high", "rank"]
"""The columns of ``feature_scores.csv``, in order."""
FEATURE_SCORES_CSV = files.FEATURE_SCORES_CSV
FEATURE_STREAM = 0x657874
"""First spawn-key word of the repeats' streams (ASCII 'ext'), apart from any run's ``(run_id,)``."""


@dataclass(frozen=True, eq=False)
class FeatureScores:
    """Extra-trees feature scores of the factors for the good/poor labels."""

    factors: tuple[str, ...]
    """Factors scored, canonical order."""
    scores: np.ndarray = field(repr=False)
    """Mean impurity decrease per factor over the repeats. [1]"""
    score_low: np.ndarray = field(repr=False)
    score_high: np.ndarray = field(repr=False)
    repeat_scores: np.ndarray = field(repr=False)
    """Scores of each repeat, shape (repeats, factors)."""
    n_estimators: int
    max_features: int
    min_samples_leaf: int
    confidence: float
    n_good: int
    n_poor: int
    fpm_m: float
    """The margin of the labels. [m]"""

    @property
    def repeats(self) -> int:
        return int(self.repeat_scores.shape[0])

    @property
    def ranked_factors(self) -> tuple[str, ...]:
        """Factors from the highest score to the lowest (ties in canonical order)."""
        order = sorted(range(len(self.factors)), key=lambda i: -self.scores[i])
        return tuple(self.factors[i] for i in order)

    def top(self, n: int) -> tuple[str, ...]:
        return self.ranked_factors[: check_integer("n", n, minimum=0)]

    def to_frame(self):
        """One row per factor, highest score first: factor, score, score_low, score_high, rank."""
        ranked = self.ranked_factors
        index = {f: i for i, f in enumerate(self.factors)}
        rows = [
            {"factor": f, "score": float(self.scores[index[f]]), "score_low": float(self.score_low[index[f]]),
             "score_high": float(self.score_high[index[f]]), "rank": r}
            for r, f in enumerate(ranked, start=1)
        ]
        return pd.DataFrame(rows, columns=FEATURE_SCORES_COLUMNS)

    def to_dict(self) -> dict:
        """Plain JSON-ready data."""
        return {
            "method": "extra trees (impurity decrease)",
            "n_estimators": self.n_estimators,
            "max_features": self.max_features,
            "min_samples_leaf": self.min_samples_leaf,
            "repeats": self.repeats,
            "confidence": self.confidence,
            "n_good": self.n_good,
            "n_poor": self.n_poor,
            "fpm_m": self.fpm_m,
            "scores": self.to_frame().to_dict(orient="records"),
        }


def _seed_sequence(seed) -> np.random.SeedSequence:
    return check_seed("seed", seed)


def feature_scores(
    labels: Labels,
    *,
    n_estimators: int = 100,
    seed: int | np.random.SeedSequence = 0,
    repeats: int = 10,
    confidence: float = 0.95,
    factors: tuple[str, ...] | list[str] | None = None,
    max_runs: int = 10_000,
) -> FeatureScores:
    """Extra-trees feature scores of `factors` (default: the labels' factors) for good/poor.

    `repeats` fits (>= 2) of `n_estimators` trees (>= 10), each on a bootstrap resample of the
    runs; see the module docstring. Deterministic for a given `seed` (fixed ``random_state``s).
    Above `max_runs` runs a stratified subsample of that many is scored (the scores of six
    factors are well resolved by 10,000 runs). Cost: about 0.4 s per fit of 100 trees on 2000
    runs (4 s for the default 10 repeats).
    """
    n_estimators = check_integer("n_estimators", n_estimators, minimum=10)
    repeats = check_integer("repeats", repeats, minimum=2)
    confidence = check_number("confidence", confidence, low=0.0, high=1.0, low_open=True, high_open=True)
    factors = tuple(factors or labels.factors)
    for name in factors:
        if name not in labels.factors:
            raise unknown_name("factor", str(name), labels.factors)

    x = labels.values(factors)
    y = labels.good.astype(int)
    if len(y) > max_runs:
        keep = stratified_subsample(labels.good, max_runs, np.random.default_rng(_seed_sequence(seed).spawn(1)[0]))
        x, y = x[keep], y[keep]
    n = len(y)
    max_features = max(1, int(round(len(factors) / 3)))
    min_leaf = max(1, int(round(math.sqrt(n / 1000.0))))
    ss = _seed_sequence(seed)
    scores = np.empty((repeats, len(factors)))
    for r in range(repeats):
        child = np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, FEATURE_STREAM, r))
        rng = np.random.default_rng(child)
        pick = rng.integers(0, n, n)
        while np.unique(y[pick]).size < 2:  # a resample with one class has no split to score
            pick = rng.integers(0, n, n)
        model = ExtraTreesClassifier(
            n_estimators=n_estimators, max_features=max_features, min_samples_leaf=min_leaf,
            bootstrap=True, random_state=int(rng.integers(0, 2**31 - 1)), n_jobs=1,
        )
        model.fit(x[pick], y[pick])
        scores[r] = model.feature_importances_
    mean = scores.mean(axis=0)
    tail = 100.0 * (1.0 - confidence) / 2.0
    low, high = np.percentile(scores, [tail, 100.0 - tail], axis=0)
    low, high = np.minimum(low, mean), np.maximum(high, mean)
    log.info("extra trees: %d repeats of %d trees, max_features=%d", repeats, n_estimators, max_features)
    return FeatureScores(
        factors, mean, low, high, scores, n_estimators, max_features, min_leaf, float(confidence),
        labels.n_good, labels.n_poor, float(labels.fpm_m),
    )
