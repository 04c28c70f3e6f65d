"""k-NN classification of good against poor runs, and the 2-D k-NN maps of Figs 6-7.

The factors are standardized (zero mean, unit variance over the runs used), so that a distance
mixes radians, metres and seconds on an equal footing. k is chosen by stratified K-fold
cross-validation on balanced accuracy (the mean of the recall of good and of poor), which does
not reward always predicting the larger class. The class share among the k neighbours is
re-weighted to equal priors, ``P(good) = (g / pi_g) / (g / pi_g + (1 - g) / pi_p)`` with g the
share of good neighbours and pi the class shares of the training runs: its 0.5 contour is then
the boundary that maximizes balanced accuracy (with balanced classes, as at the default poor
fraction 0.5, it is the plain share of good neighbours). Candidates are the odd k in `K_CANDIDATES`
(odd, so a two-class vote never ties) below the training fold's size. Neighbour lists are
computed once per fold for the largest k and every smaller k is scored from their prefix, which
gives the same answer as fitting one classifier per k and is much faster.

Above `max_runs` runs a stratified random subsample is used (the boundary of a 2- or 3-factor
space is well resolved by 20 000 runs); the subsample size is reported.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from sklearn.model_selection import StratifiedKFold
from sklearn.neighbors import KNeighborsClassifier, NearestNeighbors

from ..errors import check_integer, check_number, must_be, unknown_name
from .labels import Labels

__all__ = ["K_CANDIDATES", "KnnResult", "KnnMap", "fit_knn", "knn_map", "stratified_subsample"]

log = logging.getLogger(__name__)

K_CANDIDATES = (1, 3, 5, 7, 9, 11, 15, 21, 31, 41, 51, 71, 101, 151, 201)
DEFAULT_MAX_RUNS = 20_000


def stratified_subsample(good: np.ndarray, max_runs: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of at most `max_runs` rows keeping the good/poor proportion (all rows if fewer)."""
    max_runs = check_integer("max_runs", max_runs, minimum=2)
    n = good.size
    if n <= max_runs:
        return np.arange(n)
    picks = []
    for cls in (True, False):
        idx = np.flatnonzero(good == cls)
        take = max(1, int(round(max_runs * idx.size / n)))
        picks.append(rng.choice(idx, size=min(take, idx.size), replace=False))
    return np.sort(np.concatenate(picks))


def check_factors(names, known) -> tuple[str, ...]:
    names = tuple(names)
    for name in names:
        if name not in known:
            raise unknown_name("factor", name, known)
    if not names:
        raise must_be("factors", "at least one factor name", names)
    return names


def _balanced_share(share_good: np.ndarray, prior_good: float) -> np.ndarray:
    """Share of good neighbours re-weighted to equal class priors."""
    a = share_good / prior_good
    b = (1.0 - share_good) / (1.0 - prior_good)
    return a / (a + b)


def _cv_balanced_accuracy(
    x: np.ndarray, y: np.ndarray, k_values: tuple[int, ...], folds: int, seed: int
) -> pd.DataFrame:
    splitter = StratifiedKFold(n_splits=folds, shuffle=True, random_state=seed)
    k_max = max(k_values)
    per_fold = []
    for train, test in splitter.split(x, y):
        nn = NearestNeighbors(n_neighbors=k_max).fit(x[train])
        neigh = nn.kneighbors(x[test], return_distance=False)
        votes = np.cumsum(y[train][neigh], axis=1)  # good votes among the first j+1 neighbours
        truth = y[test]
        prior = float(y[train].mean())
        row = []
        for k in k_values:
            pred = _balanced_share(votes[:, k - 1] / k, prior) > 0.5
            recall_good = np.mean(pred[truth]) if truth.any() else np.nan
            recall_poor = np.mean(~pred[~truth]) if (~truth).any() else np.nan
            row.append(0.5 * (recall_good + recall_poor))
        per_fold.append(row)
    scores = np.asarray(per_fold)
    return pd.DataFrame(
        {"k": k_values, "balanced_accuracy": scores.mean(axis=0), "balanced_accuracy_sd": scores.std(axis=0)}
    )


@dataclass(frozen=True)
class KnnResult:
    """A k-NN classifier of good against poor runs on standardized factors."""

    factors: tuple[str, ...]
    k: int
    """The k chosen by cross-validation."""
    cv_balanced_accuracy: float
    """Mean balanced accuracy of the chosen k over the folds."""
    cv_folds: int
    cv_table: pd.DataFrame = field(repr=False)
    """Balanced accuracy (mean, sd over folds) of every candidate k."""
    n_train: int
    """Runs used (after any subsampling)."""
    n_runs: int
    """Usable runs in the dataset."""
    mean: np.ndarray = field(repr=False)
    """Standardization centre of each factor. [factor unit]"""
    scale: np.ndarray = field(repr=False)
    """Standardization scale of each factor. [factor unit]"""
    train_values: np.ndarray = field(repr=False)
    """Factor values of the training runs. [factor units]"""
    train_good: np.ndarray = field(repr=False)
    prior_good: float
    """Share of good runs among the training runs."""
    model: object = field(repr=False)
    """The fitted sklearn KNeighborsClassifier (on standardized values)."""

    def probability_good(self, values: np.ndarray) -> np.ndarray:
        """Share of good runs among the k nearest neighbours of each row, at equal class priors."""
        z = (np.asarray(values, float) - self.mean) / self.scale
        proba = self.model.predict_proba(z)
        classes = list(self.model.classes_)
        share = proba[:, classes.index(True)] if True in classes else np.zeros(len(z))
        return _balanced_share(share, self.prior_good)

    def predict_good(self, values: np.ndarray) -> np.ndarray:
        """True where the k-NN classes a row good (balanced P(good) > 0.5)."""
        return self.probability_good(values) > 0.5

    def to_dict(self) -> dict:
        return {
            "factors": list(self.factors),
            "k": self.k,
            "cv_balanced_accuracy": self.cv_balanced_accuracy,
            "cv_folds": self.cv_folds,
            "n_train": self.n_train,
            "n_runs": self.n_runs,
            "cv_scores": {int(r.k): float(r.balanced_accuracy) for r in self.cv_table.itertuples()},
        }

    def to_frame(self) -> pd.DataFrame:
        return self.cv_table.assign(chosen=self.cv_table["k"] == self.k)


def fit_knn(
    labels: Labels,
    *,
    factors: tuple[str, ...] | list[str] | None = None,
    k_values: tuple[int, ...] = K_CANDIDATES,
    cv_folds: int = 5,
    max_runs: int = DEFAULT_MAX_RUNS,
    seed: int | np.random.SeedSequence = 0,
) -> KnnResult:
    """Fit k-NN (good vs poor) on standardized `factors`, k chosen by stratified CV."""
    factors = check_factors(factors or labels.factors, labels.factors)
    cv_folds = check_integer("cv_folds", cv_folds, minimum=2)
    rng = np.random.default_rng(seed)
    good_all = labels.good
    idx = stratified_subsample(good_all, max_runs, rng)
    x = labels.values(factors)[idx]
    y = good_all[idx]
    smallest = int(min(y.sum(), (~y).sum()))
    if smallest < cv_folds:
        raise must_be("the smaller class (good or poor runs)", f"at least cv_folds={cv_folds} runs", smallest)
    mean, scale = x.mean(axis=0), x.std(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    z = (x - mean) / scale
    n_fold_train = len(z) - int(np.ceil(len(z) / cv_folds))
    ks = tuple(sorted({int(k) for k in k_values if 1 <= int(k) <= n_fold_train and int(k) % 2 == 1}))
    if not ks:
        raise must_be("k_values", f"odd integers between 1 and {n_fold_train}", k_values)
    cv_seed = int(rng.integers(2**31 - 1))
    table = _cv_balanced_accuracy(z, y, ks, cv_folds, cv_seed)
    best = table.loc[table["balanced_accuracy"].idxmax()]
    k = int(best["k"])
    model = KNeighborsClassifier(n_neighbors=k).fit(z, y)
    log.info("k-NN on %s: k=%d, CV balanced accuracy %.3f", factors, k, best["balanced_accuracy"])
    return KnnResult(
        factors, k, float(best["balanced_accuracy"]), cv_folds, table, len(z), len(good_all),
        mean, scale, x, y, float(y.mean()), model,
    )


@dataclass(frozen=True)
class KnnMap:
    """A 2-D k-NN map (Figs 6-7): P(good) on a regular grid of two factors, masked far from the runs."""

    knn: KnnResult
    """The classifier of the two factors."""
    grid_x: np.ndarray = field(repr=False)
    """Grid of the first factor. [its unit]"""
    grid_y: np.ndarray = field(repr=False)
    """Grid of the second factor. [its unit]"""
    probability_good: np.ndarray = field(repr=False)
    """Share of good neighbours, shape (len(grid_y), len(grid_x))."""
    near_data: np.ndarray | None = field(default=None, repr=False)
    """True where a grid point's k-th nearest run is no farther than `radius` (same shape)."""
    radius: float = float("inf")
    """The k-th neighbour distance of `near_quantile` of the training runs (their own k-th nearest
    other run), in standardized units: beyond it the map is extrapolation. [1]"""
    near_quantile: float = 0.95
    k_chosen_on: tuple[str, ...] = ()
    """The factors whose cross-validation chose k (the pair itself where k was not given)."""

    @property
    def factors(self) -> tuple[str, str]:
        return self.knn.factors  # type: ignore[return-value]

    @property
    def masked_probability(self) -> np.ndarray:
        """P(good) with NaN where no run is near (see `near_data`)."""
        if self.near_data is None:
            return self.probability_good
        return np.where(self.near_data, self.probability_good, np.nan)

    def to_frame(self) -> pd.DataFrame:
        gx, gy = np.meshgrid(self.grid_x, self.grid_y)
        fx, fy = self.factors
        near = self.near_data if self.near_data is not None else np.ones_like(gx, bool)
        return pd.DataFrame({fx: gx.ravel(), fy: gy.ravel(), "probability_good": self.probability_good.ravel(),
                             "near_data": near.ravel()})


def knn_map(
    labels: Labels,
    factors: tuple[str, str],
    *,
    k: int | None = None,
    k_chosen_on: tuple[str, ...] | None = None,
    grid_points: int = 120,
    coverage: float = 0.998,
    near_quantile: float = 0.95,
    k_values: tuple[int, ...] = K_CANDIDATES,
    cv_folds: int = 5,
    max_runs: int = DEFAULT_MAX_RUNS,
    seed: int | np.random.SeedSequence = 0,
) -> KnnMap:
    """k-NN map of a pair of factors, evaluated on a grid.

    With `k` given (one k for every map, e.g. the k that CV chose on the top three factors, named
    by `k_chosen_on`), the pair's classifier uses it and its CV balanced accuracy is at that k;
    otherwise k is chosen by CV on the pair. The grid spans the central `coverage` of each factor's
    runs (clipped to its support). Grid points whose k-th nearest run (standardized distance) is
    farther than the k-th neighbour distance of `near_quantile` of the runs are marked not near
    the data (`KnnMap.near_data`): there the vote is extrapolation and the figures mask it.
    """
    factors = check_factors(factors, labels.factors)
    if len(factors) != 2:
        raise must_be("factors", "a pair of factor names", factors)
    grid_points = check_integer("grid_points", grid_points, minimum=10)
    near_quantile = check_number("near_quantile", near_quantile, low=0.0, high=1.0, low_open=True)
    coverage = check_number("coverage", coverage, low=0.0, high=1.0, low_open=True)
    if k is not None:
        k = check_integer("k", k, minimum=1)
        if k % 2 == 0:
            raise must_be("k", "an odd integer >= 1", k)
        k_values = (k,)
    knn = fit_knn(labels, factors=factors, k_values=k_values, cv_folds=cv_folds, max_runs=max_runs, seed=seed)
    tail = (1.0 - coverage) / 2
    axes = []
    for j, name in enumerate(factors):
        lo, hi = np.quantile(knn.train_values[:, j], [tail, 1 - tail])
        s_lo, s_hi = labels.dataset.supports.get(name, (-np.inf, np.inf))
        axes.append(np.linspace(max(lo, s_lo), min(hi, s_hi), grid_points))
    gx, gy = np.meshgrid(*axes)
    points = np.column_stack([gx.ravel(), gy.ravel()])
    p = knn.probability_good(points).reshape(gx.shape)
    own = knn.model.kneighbors(None, n_neighbors=knn.k, return_distance=True)[0][:, -1]
    radius = float(np.quantile(own, near_quantile))
    grid_z = (points - knn.mean) / knn.scale
    dist = knn.model.kneighbors(grid_z, n_neighbors=knn.k, return_distance=True)[0][:, -1]
    near = (dist <= radius).reshape(gx.shape)
    chosen_on = tuple(k_chosen_on) if k_chosen_on is not None else (tuple(factors) if k is None else ())
    return KnnMap(knn, axes[0], axes[1], p, near, radius, float(near_quantile), chosen_on)
