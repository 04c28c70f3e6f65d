"""An oblique good region: PCA-PRIM (default) or a logistic boundary, written as half-spaces.

No axis-aligned box can fit a diagonal band: on the paper campaign the good runs lie where the
pitch observation error and the elevator motor error cancel (e_de ~ -c e_theta), and PRIM's box
reaches coverage 0.58 at density 0.91. Two methods of scenario discovery fit oblique regions:

**PCA-PRIM** (`method="pca-prim"`, Dalal et al. 2013; EMA Workbench's ``pca_preprocess``): the
factors of a group (`rotate`, e.g. e_theta and e_de) are standardized (mean and standard
deviation over all runs) and rotated onto the principal axes of the *good* runs' covariance. A
band's good runs spread along it and not across it, so its normal is the last principal axis.
PRIM (:func:`hfsim.analysis.boxes.prim_fit`: peel, select with the same density floor as the
default box, paste, release restrictions with quasi-p above `max_p_value`) then runs on the
rotated coordinates beside the other factors. A restriction ``low <= z_k <= high`` of a rotated
coordinate ``z_k = sum_j V_jk (x_j - m_j) / s_j`` is the pair of half-spaces
``sum_j (V_jk / s_j) x_j <= high + c_k`` and ``-sum_j (V_jk / s_j) x_j <= -(low + c_k)`` with
``c_k = sum_j V_jk m_j / s_j``: a band when both sides are set. Restrictions of the other factors
are interval limits. With `rotate` left to None every pair of the first three `factors` (pass
them in rank order) is tried and the one whose region has the best coverage * density among those
reaching the density floor is kept; the candidates are reported.

**Logistic** (`method="logistic"`, Quinn et al. 2018): a logistic regression of good on the
standardized `rotate` factors (all of them, the top factors); the region ``P(good) >= t`` is one
half-space, with t chosen by the same rule over the in-sample probabilities. One half-space
cannot hold a band (both sides of it are poor), so on band data it reaches a lower density
at the same coverage; it is here as the comparison that shows why PCA-PRIM is the default.

Measured on a planted diagonal band (`hfsim.analysis.synthetic.band_fpi_m`, 2000 runs) and on the
paper campaign: see tests/analysis/test_regions.py and the module's report in the commit log.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from sklearn.linear_model import LogisticRegression

from ..errors import must_be, unknown_name
from ..factors import FACTORS
from .boxes import (
    DEFAULT_BOX_DENSITY,
    DEFAULT_PRIM_MAX_RUNS,
    PrimFit,
    check_prim_settings,
    prim_fit,
    select_step,
)
from .knn_boundary import check_factors, stratified_subsample
from .labels import Labels
from .regions import HalfSpace, Region

__all__ = ["OBLIQUE_METHODS", "ObliqueResult", "oblique_region", "refit"]

log = logging.getLogger(__name__)

OBLIQUE_METHODS = ("pca-prim", "logistic")


@dataclass(frozen=True)
class ObliqueResult:
    """The oblique region (None: no region found) and how it was found."""

    region: Region | None
    method: str
    rotate: tuple[str, ...]
    """The factors rotated together (PCA-PRIM) or in the logistic model."""
    rotation: pd.DataFrame = field(repr=False)
    """PCA-PRIM: one row per rotated coordinate (pc1, pc2, ...): its loading on each factor (of the
    standardized factor), the eigenvalue; logistic: the coefficients of the standardized factors."""
    candidates: pd.DataFrame = field(repr=False)
    """One row per group tried: rotate, coverage, density, objective, reached, chosen."""
    trajectory: pd.DataFrame | None = field(default=None, repr=False)
    """PCA-PRIM's peeling trajectory (or the logistic threshold trade-off) of the chosen group."""
    n_used: int = 0

    @property
    def found(self) -> bool:
        return self.region is not None

    def to_frame(self) -> pd.DataFrame:
        return self.region.to_frame() if self.region is not None else pd.DataFrame()


def _standardize(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mean, scale = x.mean(axis=0), x.std(axis=0)
    return mean, np.where(scale > 0, scale, 1.0)


def _pca(z_good: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal axes (columns, largest variance first; each with a positive largest loading)."""
    values, vectors = np.linalg.eigh(np.cov(z_good, rowvar=False))
    order = np.argsort(values)[::-1]
    values, vectors = values[order], vectors[:, order]
    for k in range(vectors.shape[1]):
        if vectors[np.argmax(np.abs(vectors[:, k])), k] < 0:
            vectors[:, k] = -vectors[:, k]
    return values, vectors


def _region_of(name, labels, limits, restricted, halfspaces, extent, method, settings) -> Region | None:
    if not limits and not halfspaces:
        return None
    region = Region(name, limits, restricted, tuple(halfspaces), extent, method, labels.fpm_m, settings=settings)
    return region.with_stats(labels)


def _pca_prim_group(labels, factors, group, x_all, y_all, idx, settings, name) -> tuple[Region | None, PrimFit, pd.DataFrame]:
    cols = [factors.index(f) for f in group]
    others = [j for j in range(len(factors)) if j not in cols]
    mean, scale = _standardize(x_all[:, cols])
    z_all = (x_all[:, cols] - mean) / scale
    values, vectors = _pca(z_all[y_all])
    rotated_all = z_all @ vectors
    x = np.column_stack([rotated_all[idx], x_all[idx][:, others]])
    y = y_all[idx]
    del z_all, rotated_all  # two columns a run, not held through the fit and the region's statistics
    pcs = [f"pc{k + 1}" for k in range(len(cols))]
    names = (*pcs, *[factors[j] for j in others])
    fit = prim_fit(x, y, names=names, **settings)
    halfspaces, limits, restricted, extent = [], {}, {}, {}
    for k in range(len(cols)):
        a = vectors[:, k] / scale                # coefficients on the physical factors [1/unit]
        c = float(vectors[:, k] @ (mean / scale))
        coefficients = {group[i]: float(a[i]) for i in range(len(cols))}
        if np.isfinite(fit.upper[k]):
            halfspaces.append(HalfSpace(coefficients, float(fit.upper[k]) + c))
        if np.isfinite(fit.lower[k]):
            halfspaces.append(HalfSpace({f: -v for f, v in coefficients.items()}, -(float(fit.lower[k]) + c)))
    data_min, data_max = x_all.min(axis=0), x_all.max(axis=0)
    for pos, j in enumerate(others, start=len(cols)):
        lo_r, hi_r = bool(np.isfinite(fit.lower[pos])), bool(np.isfinite(fit.upper[pos]))
        if lo_r or hi_r:
            limits[factors[j]] = (float(fit.lower[pos]) if lo_r else float(data_min[j]),
                                  float(fit.upper[pos]) if hi_r else float(data_max[j]))
            restricted[factors[j]] = (lo_r, hi_r)
    if halfspaces:
        for i, f in enumerate(group):
            if f not in limits:
                extent[f] = (float(data_min[cols[i]]), float(data_max[cols[i]]))
    rotation = pd.DataFrame(vectors.T, columns=list(group), index=pcs).assign(eigenvalue=values)
    quasi = {n: float(p) for n, p in zip(names, fit.p_values) if np.isfinite(p)}
    region_settings = {
        **settings, "rotate": list(group), "threshold_reached": fit.threshold_reached, "selected_step": fit.step,
        "quasi_p_values": quasi, "released": [names[j] for j in fit.released],
        "rotation": {"mean": mean.tolist(), "scale": scale.tolist(), "components": vectors.T.tolist(),
                     "eigenvalues": values.tolist()},
    }
    region = _region_of(name, labels, limits, restricted, halfspaces, extent, "pca-prim", region_settings)
    return region, fit, rotation


def _logistic_group(labels, factors, group, x_all, y_all, idx, threshold, min_mass, seed, name):
    cols = [factors.index(f) for f in group]
    mean, scale = _standardize(x_all[:, cols])
    z = (x_all[idx][:, cols] - mean) / scale
    y = y_all[idx]
    model = LogisticRegression(C=1.0, max_iter=1000, random_state=int(seed)).fit(z, y)
    w, b0 = model.coef_[0], float(model.intercept_[0])
    score = z @ w + b0
    order = np.sort(np.unique(score))[::-1]
    cuts = np.quantile(order, np.linspace(0, 1, min(200, order.size)))
    rows = []
    n_good = int(y.sum())
    for t in np.unique(cuts):
        inside = score >= t
        if inside.mean() < min_mass:
            continue
        k_in = int((inside & y).sum())
        cov, den = k_in / n_good, k_in / max(int(inside.sum()), 1)
        rows.append({"score": float(t), "coverage": cov, "density": den, "mass": float(inside.mean()),
                     "n_restricted": len(group), "objective": cov * den})
    table = pd.DataFrame(rows).sort_values("coverage", ascending=False, kind="stable").reset_index(drop=True)
    table.insert(0, "step", np.arange(len(table)))
    step, reached = select_step(table, threshold)
    t = float(table.loc[step, "score"])
    # w.z + b0 >= t  <=>  -sum_j (w_j / s_j) x_j <= b0 - t - sum_j w_j m_j / s_j
    a = -w / scale
    bound = b0 - t + float(a @ mean)
    bound += 1e-9 * (1.0 + abs(bound))  # the run at the cut stays inside despite rounding
    halfspaces = [HalfSpace({group[i]: float(a[i]) for i in range(len(cols))}, bound)]
    data_min, data_max = x_all.min(axis=0), x_all.max(axis=0)
    extent = {f: (float(data_min[c]), float(data_max[c])) for f, c in zip(group, cols)}
    settings = {"threshold": threshold, "threshold_reached": reached, "rotate": list(group),
                "probability_cut": float(1 / (1 + np.exp(-t))), "C": 1.0,
                "coefficients_standardized": w.tolist(), "intercept": b0, "mean": mean.tolist(), "scale": scale.tolist()}
    region = _region_of(name, labels, {}, {}, halfspaces, extent, "logistic", settings)
    rotation = pd.DataFrame([w], columns=list(group), index=["logit"]).assign(intercept=b0)
    return region, table, rotation, reached


def _objective(region: Region | None) -> float:
    if region is None:
        return -np.inf
    return float(region.stats["coverage"] * region.stats["density"])


def oblique_region(
    labels: Labels,
    *,
    factors: tuple[str, ...] | list[str] | None = None,
    rotate: tuple[str, ...] | list | None = None,
    method: str = "pca-prim",
    threshold: float | None = None,
    alpha: float = 0.05,
    paste_alpha: float = 0.01,
    min_mass: float = 0.05,
    max_p_value: float = 0.05,
    max_runs: int = DEFAULT_PRIM_MAX_RUNS,
    name: str = "oblique",
    seed: int | np.random.SeedSequence = 0,
) -> ObliqueResult:
    """Fit an oblique good region of `labels` (see the module doc).

    `factors`: the factors PRIM works on, in rank order (default: all varying factors); `rotate`:
    the group rotated together (a tuple of >= 2 factors), a list of such groups to choose from,
    or None for every pair of the first three `factors`. `threshold` is the density floor of the
    selection, as in `prim_box`. Returns an `ObliqueResult`; its region is None where nothing is found.
    """
    if method not in OBLIQUE_METHODS:
        raise unknown_name("oblique method", str(method), OBLIQUE_METHODS)
    factors = check_factors(factors or labels.factors, labels.factors)
    check_prim_settings(alpha, paste_alpha, min_mass, threshold, max_p_value)
    threshold = DEFAULT_BOX_DENSITY if threshold is None else float(threshold)
    if rotate is None:
        top = factors[:3]
        groups = list(itertools.combinations(top, 2)) if method == "pca-prim" else [tuple(top)]
    elif rotate and all(isinstance(r, str) for r in rotate):
        groups = [tuple(rotate)]
    else:
        groups = [tuple(g) for g in rotate]
    for g in groups:
        check_factors(g, factors)
        if len(g) < (2 if method == "pca-prim" else 1) or len(set(g)) != len(g):
            raise must_be("rotate", "groups of at least 2 distinct factors", g)
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    rng = np.random.default_rng(ss)
    y_all = labels.good
    idx = stratified_subsample(y_all, max_runs, rng)
    x_all = labels.values(factors)
    settings = dict(alpha=alpha, paste_alpha=paste_alpha, min_mass=min_mass, threshold=threshold,
                    max_p_value=max_p_value)
    results, rows = [], []
    for g in groups:
        if method == "pca-prim":
            region, fit, rotation = _pca_prim_group(labels, factors, g, x_all, y_all, idx, settings, name)
            table, reached = fit.table, fit.threshold_reached
        else:
            region, table, rotation, reached = _logistic_group(labels, factors, g, x_all, y_all, idx, threshold,
                                                               min_mass, rng.integers(2**31 - 1), name)
        results.append((region, rotation, table, reached))
        st = region.stats if region is not None else {}
        rows.append({"rotate": " x ".join(FACTORS[f].symbol for f in g), "factors": ", ".join(g),
                     "coverage": st.get("coverage", np.nan), "density": st.get("density", np.nan),
                     "objective": _objective(region) if region is not None else np.nan, "reached": bool(reached)})
    # the group whose region reaches the floor (where one does) with the best coverage * density
    keys = [(r[3] and r[0] is not None, _objective(r[0])) for r in results]
    best = max(range(len(results)), key=lambda i: keys[i])
    candidates = pd.DataFrame(rows).assign(chosen=[i == best for i in range(len(rows))])
    region, rotation, table, _ = results[best]
    if region is None:
        log.info("oblique region (%s): none found", method)
    else:
        log.info("oblique region (%s) on %s: %s; coverage %.3f, density %.3f", method, groups[best],
                 region.restrictions(), region.stats["coverage"], region.stats["density"])
    return ObliqueResult(region, method, groups[best], rotation, candidates, table, int(len(idx)))


def refit(labels: Labels, result: ObliqueResult, **kwargs) -> Region | None:
    """The same method and group fit anew on `labels` (for held-out statistics)."""
    return oblique_region(labels, rotate=result.rotate, method=result.method, **kwargs).region

