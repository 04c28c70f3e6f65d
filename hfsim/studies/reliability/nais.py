"""Nonparametric adaptive importance sampling (NAIS) of a rare failure (Zhang 1996; Morio 2011).

The response ``y`` (the margin score times the FPM, or the FPI with a departure at +inf) fails
above ``fpm_m``. Iteration ``k`` flies one batch of ``N = per_level`` points drawn from the
proposal ``q_k`` (iteration 0: the population). Its threshold ``gamma_k`` is the level above
which ``p0 N`` of its samples lie (:func:`.levels.next_threshold`), or ``fpm_m`` if that is
lower. The next proposal is a weighted Gaussian kernel density (``scipy.stats.gaussian_kde``,
Scott's bandwidth on the weighted sample) of every sample so far above ``gamma_k``, each weighted
by ``phi(u) / q_j(u)`` of the proposal it was drawn from, mixed with a defensive share
``alpha = 0.1`` of the population: ``q = (1 - alpha) kde + alpha phi``. Once ``gamma_k`` reaches
``fpm_m`` that iteration's batch is the estimate::

    P = (1/N) sum_i w_i 1{y_i > fpm_m},  w_i = phi(u_i) / q_k(u_i),
    cov = sqrt(var(w 1) / N) / P.

A region is taken by rejection without flying: each iteration draws from ``q_k`` until ``N``
points lie inside, and the proposal is ``q_k`` truncated to the region, ``q_k 1_R / Z_k``, with
``Z_k`` the share of its draws inside (binomial, with its error). The target is the population
truncated to the region, ``phi 1_R / P(R)``, with ``P(R)`` the study's region mass (its error
given). So ``w = Z_k phi / (P(R) q_k)``, and the CoVs of ``Z_k`` and ``P(R)`` add in quadrature.

Each iteration is one batch on the evaluator (study column ``iteration``), and the method is
deterministic given its flights: a resumed study asks for the same batches.

Diagnostics: the ESS of the failure weights and the largest weight's share of the estimate
(:mod:`.diagnostics`); the failure clusters by DBSCAN in u-space. The samples and their weights
are kept (:attr:`NAISResult.samples`) for reweighting (``--screen``, return levels).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import gaussian_kde

from ...errors import check_number, must_be
from ...files import json_safe
from ...seeds import check_seed, child
from ..transform import FactorSpace
from .diagnostics import ess, failure_clusters, largest_weight_share, verdict
from .levels import LevelTables, MAX_REJECTION_DRAWS, interval, next_threshold, zero_count_upper
from .subset import DEFAULT_P0, check_common, region_test, response_of, run_summary

__all__ = ["DEFAULT_DEFENSIVE", "DEFAULT_NAIS_PER_LEVEL", "NAISResult", "nais"]

log = logging.getLogger(__name__)

DEFAULT_DEFENSIVE = 0.1
"""The population's share of every proposal after the first (the defensive mixture)."""
DEFAULT_NAIS_PER_LEVEL = 1000
"""N, the flights of each iteration."""
INTERVAL_METHOD = "lognormal from the CoV of the last iteration's weights, 95 %"


@dataclass(frozen=True)
class Samples:
    """Every flown point (failed runs left out) and its importance weight."""

    u: np.ndarray
    y: np.ndarray
    departed: np.ndarray
    w: np.ndarray
    """The importance weight over the number of samples: ``sum(w 1{A})`` estimates ``P(A)``."""
    iteration: np.ndarray
    factors: np.ndarray
    """Factor values (n, 6), ``FACTOR_NAMES`` order."""
    fpi_m: np.ndarray
    """The FPI (NaN where departed). [m]"""


@dataclass(frozen=True)
class NAISResult(LevelTables):
    """The estimate of ``P(y > fpm_m)`` by NAIS."""

    level_rows: tuple[Mapping[str, object], ...] = field(repr=False)
    convergence_rows: tuple[Mapping[str, object], ...] = field(repr=False)
    parts: Mapping[str, tuple[float, float, float, float]] = field(default_factory=dict)
    diagnostics: Mapping[str, object] = field(default_factory=dict)
    samples: Samples | None = field(default=None, repr=False)
    """The last iteration's samples and their weights (the estimate's; ``--screen``)."""
    pooled: Samples | None = field(default=None, repr=False)
    """Every iteration's samples, weighted for the equal mixture of the proposals (the balance
    heuristic; consistent, not unbiased): the FPI's return levels."""
    method: str = "nais"

    def to_dict(self) -> dict:
        """The summary (summary.json): NaN as null."""
        return json_safe(run_summary(self, INTERVAL_METHOD, {}))


def _log_phi(u: np.ndarray) -> np.ndarray:
    return -0.5 * np.sum(u * u, axis=1) - 0.5 * u.shape[1] * math.log(2.0 * math.pi)


class _Proposal:
    """``(1 - alpha) kde + alpha phi`` (alpha = 1: the population)."""

    def __init__(self, points: np.ndarray | None, weights: np.ndarray | None, alpha: float):
        self.kde = None
        self.alpha = 1.0 if points is None else alpha
        if points is not None:
            try:
                self.kde = gaussian_kde(points.T, weights=weights)
            except (np.linalg.LinAlgError, ValueError):  # too few distinct points: a unit Gaussian about them
                self.kde = None
                self.center = np.average(points, axis=0, weights=weights)
                self.alpha = alpha

    def draw(self, n: int, rng: np.random.Generator, dim: int) -> np.ndarray:
        prior = rng.random(n) < self.alpha
        out = rng.standard_normal((n, dim))
        k = int(np.count_nonzero(~prior))
        if k:
            if self.kde is not None:
                out[~prior] = self.kde.resample(k, seed=rng).T
            else:
                out[~prior] += self.center
        return out

    def log_pdf(self, u: np.ndarray) -> np.ndarray:
        lp = _log_phi(u)
        if self.alpha >= 1.0:
            return lp
        if self.kde is not None:
            lk = self.kde.logpdf(u.T)
        else:
            lk = _log_phi(u - self.center)
        return np.logaddexp(math.log1p(-self.alpha) + lk, math.log(self.alpha) + lp)


def _draw_inside(prop: _Proposal, n: int, rng, dim: int, inside_u) -> tuple[np.ndarray, int]:
    """`n` draws of the proposal inside the region, and how many draws that took."""
    if inside_u is None:
        return prop.draw(n, rng, dim), n
    parts, have, drawn = [], 0, 0
    chunk = max(2 * n, 256)
    while have < n:
        if drawn >= MAX_REJECTION_DRAWS * n:
            raise must_be("inside", f"true for at least 1 in {MAX_REJECTION_DRAWS} draws of the proposal",
                          f"{have} of {drawn}")
        u = prop.draw(chunk, rng, dim)
        keep = np.asarray(inside_u(u), dtype=bool)
        for i in np.flatnonzero(keep):  # count the draws up to the n-th inside
            if have == n:
                break
            parts.append(u[i])
            have += 1
            last = i
        drawn += chunk if have < n else last + 1
    return np.array(parts), drawn


def nais(
    evaluate,
    space: FactorSpace,
    fpm_m: float,
    *,
    p0: float = DEFAULT_P0,
    per_level: int = DEFAULT_NAIS_PER_LEVEL,
    max_levels: int | None = None,
    inside: Callable[[np.ndarray], np.ndarray] | None = None,
    region_mass: tuple[float, float] | None = None,
    defensive: float = DEFAULT_DEFENSIVE,
    seed: int | np.random.SeedSequence = 0,
    score: Callable | None = None,
) -> NAISResult:
    """Estimate ``P(y > fpm_m)`` by NAIS (see the module).

    `evaluate`, `space`, `fpm_m`, `p0`, `per_level` (N per iteration), `max_levels` (most
    iterations), `inside`, `seed` and `score` are as for
    :func:`~.subset.subset_simulation`; `region_mass` is ``(P(R), its CoV)`` of the region
    `inside` (default ``(1, 0)``); `defensive` the population's share of each proposal.
    """
    fpm_m, p0, per_level, max_levels, _ = check_common(space, fpm_m, p0, per_level, max_levels, inside, 1.0)
    defensive = check_number("defensive", defensive, low=0.0, high=1.0, low_open=True, high_open=True)
    if not callable(evaluate):
        raise must_be("evaluate", "an Evaluator (a callable)", type(evaluate).__name__)
    ss = check_seed("seed", seed)
    inside_u = region_test(space, inside)
    mass, mass_cov = region_mass if region_mass is not None else (1.0, 0.0)
    dim = space.dim
    n_above = round(p0 * per_level)

    xs, fpis = [], []

    def respond(u, k):
        x = space.to_factors(u)
        out = evaluate(x, {"iteration": np.full(len(u), k, dtype=np.int64)})
        xs.append(x)
        fpis.append(np.asarray(out.fpi_m, dtype=float))
        if score is None:
            y = response_of(out, len(u))
            return y, y == math.inf
        y, dep = score(out)
        return np.asarray(y, dtype=float), np.asarray(dep, dtype=bool)

    props: list[tuple[_Proposal, float]] = []  # each proposal and its share inside the region
    us, ys, deps, iters = [], [], [], []
    rows, conv = [], []
    flights = departed = failed = 0
    reason = "max_levels"
    closing = False
    prop = _Proposal(None, None, defensive)
    z_cov2s: list[float] = []
    for k in range(max_levels):
        rng = np.random.default_rng(child(ss, k))
        u, drawn = _draw_inside(prop, per_level, rng, dim, inside_u)
        z = per_level / drawn
        props.append((prop, z))
        z_cov2s.append((1.0 - z) / (z * drawn) if drawn > per_level else 0.0)
        y, dep = respond(u, k)
        flights += len(u)
        departed += int(np.count_nonzero(dep))
        good = ~np.isnan(y)
        failed += int(np.count_nonzero(~good))
        if not good.any():
            raise must_be("evaluate", "able to fly some of the points (all failed)", failed)
        us.append(u[good]), ys.append(y[good]), deps.append(dep[good]), iters.append(np.full(int(good.sum()), k))
        xs[-1], fpis[-1] = xs[-1][good], fpis[-1][good]
        all_u, all_y = np.concatenate(us), np.concatenate(ys)
        w = _weights(all_u, props, mass)
        n_all = len(all_y)
        t, count = next_threshold(ys[-1], min(n_above, len(ys[-1])))
        if closing:
            final, t = True, fpm_m
        elif t >= fpm_m or count == 0:  # one more batch, from a proposal fitted to the failures
            reason = "failures" if t >= fpm_m else "stalled"
            t, closing, final = fpm_m, True, k == max_levels - 1 or count == 0
        else:
            final = k == max_levels - 1
            t = fpm_m if final else t
        w_k = _weights(us[-1], props[-1:], mass)  # this batch for its own proposal
        est = _estimate(w_k, ys[-1] > t, len(ys[-1]), z_cov2s[-1], mass_cov)
        fin = _estimate(w_k, ys[-1] > fpm_m, len(ys[-1]), z_cov2s[-1], mass_cov)
        rows.append({"level": k, "threshold_m": t, "final": final, "samples": len(ys[-1]), "flights": len(u),
                     "above": int(np.count_nonzero(ys[-1] > t)), "probability": est.p, "cov_level": est.cov,
                     "ess": ess(w_k * (ys[-1] > t)), "region_draws": drawn, "departed": int(np.count_nonzero(dep)),
                     "failed": int(np.count_nonzero(~good))})
        conv.append({"level": k, "flights": flights, "p_failure": fin.p, "cov": fin.cov, "ci_low": fin.ci_low,
                     "ci_high": fin.ci_high, "p_threshold": est.p})
        log.info("nais iteration %d: threshold %.4g, %d above, P(above) = %.4g", k, t, rows[-1]["above"], est.p)
        if final:
            break
        above = all_y > t  # every sample so far above the threshold, with its mixture weight
        prop = _Proposal(all_u[above], w[above] / w[above].sum(), defensive)
    # the estimate: the last batch, weighted for its own proposal (unbiased given that proposal)
    all_u, all_y, all_dep = us[-1], ys[-1], deps[-1]
    w = _weights(all_u, props[-1:], mass)
    n_all = len(all_y)
    fail = all_y > fpm_m
    z_cov2 = z_cov2s[-1]
    est = _estimate(w, fail, n_all, z_cov2, mass_cov)
    parts = {}
    for name, ind in (("departure", fail & all_dep), ("poor_no_departure", fail & ~all_dep)):
        e = _estimate(w, ind, n_all, z_cov2, mass_cov)
        parts[name] = (e.p, e.cov, e.ci_low, e.ci_high)
    diag = {"ess": ess(w * fail), "largest_weight_share": largest_weight_share(w * fail),
            "failure_clusters": failure_clusters(all_u[fail]),
            "cluster_method": "DBSCAN in u-space, eps 1.0, min_samples 5, on the last iteration's failures"}
    diag["poor"] = verdict(diag)
    samples = Samples(all_u, all_y, all_dep, w / n_all, iters[-1], xs[-1], fpis[-1])
    pu = np.concatenate(us)
    pooled = Samples(pu, np.concatenate(ys), np.concatenate(deps), _weights(pu, props, mass) / len(pu),
                     np.concatenate(iters), np.concatenate(xs), np.concatenate(fpis))
    return NAISResult(
        p_failure=est.p, cov=est.cov, ci_low=est.ci_low, ci_high=est.ci_high, flights=flights,
        levels=len(props), thresholds_m=tuple(float(r["threshold_m"]) for r in rows[:-1]), fpm_m=fpm_m,
        p0=p0, per_level=per_level, reason=reason, departed=departed, failed=failed,
        level_rows=tuple(rows), convergence_rows=tuple(conv), parts=parts, diagnostics=diag,
        samples=samples, pooled=pooled,
    )


def _weights(u: np.ndarray, props: list[tuple[_Proposal, float]], mass: float) -> np.ndarray:
    """``phi_R(u) / qbar(u)``: the target (the population in the region) over the equal mixture of
    every proposal so far, each truncated to the region (the balance heuristic)."""
    logs = np.vstack([p.log_pdf(u) - math.log(z) for p, z in props])
    log_mix = np.logaddexp.reduce(logs, axis=0) - math.log(len(props))
    return np.exp(_log_phi(u) - math.log(mass) - log_mix)


def _estimate(w: np.ndarray, ind: np.ndarray, n: int, z_cov2: float, mass_cov: float):
    """The IS estimate of ``E[w 1]`` over `n` samples, its CoV (the truncation's in quadrature)."""
    wi = np.where(ind, w, 0.0)
    p = float(wi.sum() / n)
    if p <= 0.0:
        return interval(0.0, math.nan, zero_count_upper(n))
    var = float(np.var(wi, ddof=1) / n) if n > 1 else math.inf
    cov = math.sqrt(var / (p * p) + z_cov2 + mass_cov ** 2)
    return interval(p, cov, math.nan)
