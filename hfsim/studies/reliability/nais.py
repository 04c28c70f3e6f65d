"""Nonparametric adaptive importance sampling (NAIS) of a rare failure (Zhang 1996; Morio 2011).

The response ``y`` (the margin score times the FPM, or the FPI with a departure at +inf) fails
above ``fpm_m``. Iteration ``k`` flies one batch of ``N = per_level`` points drawn from the
proposal ``q_k`` (iteration 0: the population). Its threshold ``gamma_k`` is the level above
which ``p0 N`` of its samples lie (:func:`.levels.next_threshold`), or ``fpm_m`` if that is
lower. The next proposal is a weighted Gaussian kernel density of this batch's samples above
``gamma_k``, each weighted by ``phi / q_k`` (Zhang 1996; Morio 2011), mixed with a defensive
share ``alpha`` of the population: ``q = (1 - alpha) kde + alpha phi``. The kernel is diagonal,
Silverman's rule per component, ``h_j = sd_j (4 / ((d + 2) n))^(1 / (d + 4))`` with ``sd_j`` the
points' standard deviation and ``n`` their count (:class:`_Proposal`).

Once ``gamma_k`` reaches ``fpm_m``, one more (closing) batch is drawn from a density fitted to
that batch's failures. The estimate is the mean of the two batches' estimates, each weighted for
its own proposal::

    P_j = (1/N) sum_i w_i 1{y_i > fpm_m},  w_i = phi(u_i) / q_j(u_i),   P = (P_k + P_{k+1}) / 2,
    cov^2 = (var(w 1)_k / N + var(w 1)_{k+1} / N) / (4 P^2).

``q_k`` was fitted before batch ``k`` was drawn and ``q_{k+1}`` before ``k + 1``, so each is
unbiased given its proposal and the two are uncorrelated (``E[P_{k+1} - P | batch k] = 0``):
``P`` is unbiased and the variance adds. If the iterations stall or run out, the last batch
alone is the estimate. The interval is lognormal from that CoV.

What was measured before this design (N 1000, p0 0.1; 30-100 seeds on the island problems and
RP111, :mod:`.bench`): Scott's full-covariance bandwidth on the weighted sample (scipy's
``gaussian_kde``, already on Kish's ESS) fitted to every iteration's samples gave single-run
CoVs of 0.43-0.72 (heavy-tailed: RP111 1.75 over 100 seeds) and 95 % coverage of 0.68-0.88.
Recycling every iteration with balance-heuristic weights into the estimate was biased low,
0.55-0.65 of the exact answer: a kernel density evaluated at its own centre is its peak, so the
samples that were centres got too small weights; leaving each centre's own kernel out gave
0.84-0.91, still biased, so the estimate is not recycled. A 1.5-2x wider or 0.5-0.7x narrower
bandwidth, and p0 0.2, were no better.

A region is taken by rejection without flying: each iteration draws from ``q_k`` until ``N``
points lie inside, and the proposal is ``q_k`` truncated to the region, ``q_k 1_R / Z_k``, with
``Z_k`` the share of its draws inside (binomial, with its error). The target is the population
truncated to the region, ``phi 1_R / P(R)``, with ``P(R)`` the study's region mass (its error
given). So ``w = Z_k phi / (P(R) q_k)``, and the CoVs of ``Z_k`` and ``P(R)`` add in quadrature.

Each iteration is one batch on the evaluator (study column ``iteration``), and the method is
deterministic given its flights: a resumed study asks for the same batches.

Diagnostics: the ESS of the failure weights and the largest weight's share of the estimate
(:mod:`.diagnostics`); the failure clusters by DBSCAN in u-space. The estimate's samples and
their weights are kept (:attr:`NAISResult.samples`) for reweighting (``--screen``); every
iteration's, with balance-heuristic weights (each centre's own kernel left out), for the return
levels (:attr:`NAISResult.pooled`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.special import logsumexp

from ...errors import check_number, must_be
from ...files import json_safe
from ...seeds import check_seed, child
from ..transform import FactorSpace
from . import settings
from .diagnostics import ess, failure_clusters, largest_weight_share, verdict
from .levels import LevelTables, MAX_REJECTION_DRAWS, interval, next_threshold, zero_count_upper
from .subset import DEFAULT_P0, check_common, region_test, response_of, run_summary

__all__ = ["DEFAULT_DEFENSIVE", "DEFAULT_NAIS_PER_LEVEL", "NAISResult", "nais"]

log = logging.getLogger(__name__)

DEFAULT_DEFENSIVE = 0.1
"""The population's share of every proposal after the first (the defensive mixture)."""
DEFAULT_NAIS_PER_LEVEL = settings.DEFAULT_PER_LEVEL["nais"]
"""N, the flights of each iteration."""
INTERVAL_METHOD = "lognormal from the CoV of the two last batches' weights (or the last batch's), 95 %"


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
    """The estimate's samples (the two last batches, or the last) and their weights (``--screen``)."""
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
    """``(1 - alpha) kde + alpha phi`` (alpha = 1: the population): the kernel density is a
    weighted mixture of Gaussians ``N(c_i, H)`` about the points ``c_i``, with the diagonal
    bandwidth ``H`` of Silverman's rule per component (see the module).

    ``rows``: the indices, in the pooled sample, of the kernel centres, so that a centre's own
    kernel can be left out when its pooled weight is computed (:meth:`log_pdf_pooled`)."""

    def __init__(self, points: np.ndarray | None, weights: np.ndarray | None, alpha: float,
                 rows: np.ndarray | None = None):
        self.alpha = 1.0 if points is None else alpha
        self.rows = rows
        self._pooled = np.empty(0)  # log_pdf(leave_out) of the pooled sample's first points, cached
        if points is None:
            return
        n, dim = points.shape
        sd = points.std(axis=0, ddof=1) if n > 1 else np.zeros(dim)
        if not np.all(sd > 0):  # too few distinct points: unit kernels about them
            sd = np.ones(dim)
        self.bandwidth = sd * (4.0 / ((dim + 2) * n)) ** (1.0 / (dim + 4))
        self.centres = points
        self.weights = np.asarray(weights, dtype=float) / np.sum(weights)
        self._log_w = np.log(self.weights)
        self.log_peak = -float(np.sum(np.log(self.bandwidth))) - 0.5 * dim * math.log(2.0 * math.pi)
        self._scaled = points / self.bandwidth

    def draw(self, n: int, rng: np.random.Generator, dim: int) -> np.ndarray:
        prior = rng.random(n) < self.alpha
        out = rng.standard_normal((n, dim))
        k = int(np.count_nonzero(~prior))
        if k:
            pick = rng.choice(len(self.centres), size=k, p=self.weights)
            out[~prior] = self.centres[pick] + out[~prior] * self.bandwidth
        return out

    def _kde_log_pdf(self, u: np.ndarray) -> np.ndarray:
        """The kernel density's log, by one matrix product per chunk of rows."""
        c = self._scaled
        cn = np.sum(c * c, axis=1)
        out = np.empty(len(u))
        for a in range(0, len(u), 2048):
            x = u[a:a + 2048] / self.bandwidth
            d2 = np.maximum(np.sum(x * x, axis=1)[:, None] + cn[None, :] - 2.0 * (x @ c.T), 0.0)
            out[a:a + 2048] = logsumexp(self._log_w[None, :] - 0.5 * d2, axis=1)
        return out + self.log_peak

    def log_pdf_pooled(self, u: np.ndarray) -> np.ndarray:
        """:meth:`log_pdf` with `leave_out` of the pooled sample `u`, which only grows: the rows
        already seen are cached (the centres are all among the first call's rows)."""
        n = len(self._pooled)
        if len(u) > n:
            new = self.log_pdf(u, True) if n == 0 else self.log_pdf(u[n:])
            self._pooled = new if n == 0 else np.concatenate([self._pooled, new])
        return self._pooled[:len(u)]

    def log_pdf(self, u: np.ndarray, leave_out: bool = False) -> np.ndarray:
        """The log density at the pooled sample's first ``len(u)`` points `u`; with `leave_out`
        the kernel of each centre among them is left out of its own density (renormalised)."""
        lp = _log_phi(u)
        if self.alpha >= 1.0:
            return lp
        lk = self._kde_log_pdf(u)
        if leave_out and self.rows is not None:
            own = self.rows < len(u)
            r, w = self.rows[own], self.weights[own]
            share = np.minimum(np.exp(np.log(w) + self.log_peak - lk[r]), 1.0 - 1e-12)
            lk[r] = lk[r] + np.log1p(-share) - np.log1p(-np.minimum(w, 1.0 - 1e-12))
        if self.alpha <= 0.0:
            return lk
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
    reach = None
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
        all_u = np.concatenate(us)
        t, count = next_threshold(ys[-1], min(n_above, len(ys[-1])))
        if closing:
            final, t = True, fpm_m
        elif t >= fpm_m or count == 0:  # one more batch, from a proposal fitted to the failures
            reason = "failures" if t >= fpm_m else "stalled"
            reach = k
            t, closing, final = fpm_m, True, k == max_levels - 1 or count == 0
        else:
            final = k == max_levels - 1
            t = fpm_m if final else t
        w_k = _weights(us[-1], props[-1:], mass)  # this batch for its own proposal
        est = _estimate([(w_k, ys[-1] > t)], z_cov2s[-1], mass_cov)
        fin = _estimate([(w_k, ys[-1] > fpm_m)], z_cov2s[-1], mass_cov)
        rows.append({"level": k, "threshold_m": t, "final": final, "samples": len(ys[-1]), "flights": len(u),
                     "above": int(np.count_nonzero(ys[-1] > t)), "probability": est.p, "cov_level": est.cov,
                     "ess": ess(w_k * (ys[-1] > t)), "region_draws": drawn, "departed": int(np.count_nonzero(dep)),
                     "failed": int(np.count_nonzero(~good))})
        conv.append({"level": k, "flights": flights, "p_failure": fin.p, "cov": fin.cov, "ci_low": fin.ci_low,
                     "ci_high": fin.ci_high, "p_threshold": est.p})
        log.info("nais iteration %d: threshold %.4g, %d above, P(above) = %.4g", k, t, rows[-1]["above"], est.p)
        if final:
            break
        above = ys[-1] > t  # this batch above the threshold, weighted for its own proposal
        rows_k = len(all_u) - len(ys[-1]) + np.flatnonzero(above)
        prop = _Proposal(us[-1][above], w_k[above] / w_k[above].sum(), defensive, rows=rows_k)
    # the estimate: the mean of the batch whose quantile reached the margin and the closing batch
    # (or the last batch alone), each weighted for its own proposal (unbiased given it; see the module)
    last = len(us) - 1
    batches = [reach, last] if reason == "failures" and reach is not None and reach == last - 1 else [last]
    ws = [_weights(us[j], props[j:j + 1], mass) for j in batches]
    fails = [ys[j] > fpm_m for j in batches]
    z_cov2 = float(np.mean([z_cov2s[j] for j in batches]))
    est = _estimate([(w, f) for w, f in zip(ws, fails)], z_cov2, mass_cov)
    parts = {}
    for name, dep_is in (("departure", True), ("poor_no_departure", False)):
        e = _estimate([(w, f & (deps[j] == dep_is)) for j, w, f in zip(batches, ws, fails)], z_cov2, mass_cov)
        parts[name] = (e.p, e.cov, e.ci_low, e.ci_high)
    share = np.concatenate([w / (len(w) * len(batches)) for w in ws])  # each sample's share of the mean
    fail = np.concatenate(fails)
    all_u = np.concatenate([us[j] for j in batches])
    diag = {"ess": ess(share * fail), "largest_weight_share": largest_weight_share(share * fail),
            "failure_clusters": failure_clusters(all_u[fail]),
            "cluster_method": "DBSCAN in u-space, eps 1.0, min_samples 5, on the estimate's failures"}
    diag["poor"] = verdict(diag)
    samples = Samples(all_u, np.concatenate([ys[j] for j in batches]), np.concatenate([deps[j] for j in batches]),
                      share, np.concatenate([iters[j] for j in batches]), np.concatenate([xs[j] for j in batches]),
                      np.concatenate([fpis[j] for j in batches]))
    pu = np.concatenate(us)
    pooled = Samples(pu, np.concatenate(ys), np.concatenate(deps), _weights(pu, props, mass, True) / len(pu),
                     np.concatenate(iters), np.concatenate(xs), np.concatenate(fpis))
    return NAISResult(
        p_failure=est.p, cov=est.cov, ci_low=est.ci_low, ci_high=est.ci_high, flights=flights,
        levels=len(props), thresholds_m=tuple(float(r["threshold_m"]) for r in rows[:-1]), fpm_m=fpm_m,
        p0=p0, per_level=per_level, reason=reason, departed=departed, failed=failed,
        level_rows=tuple(rows), convergence_rows=tuple(conv), parts=parts, diagnostics=diag,
        samples=samples, pooled=pooled,
    )


def _weights(u: np.ndarray, props: list[tuple[_Proposal, float]], mass: float, leave_out: bool = False) -> np.ndarray:
    """``phi_R(u) / qbar(u)``: the target (the population in the region) over the equal mixture of
    every proposal so far, each truncated to the region (the balance heuristic). With
    `leave_out` (`u` the pooled sample), each point's own kernel is left out of the proposals
    fitted on it (see the module)."""
    logs = np.vstack([(p.log_pdf_pooled(u) if leave_out else p.log_pdf(u)) - math.log(z) for p, z in props])
    log_mix = np.logaddexp.reduce(logs, axis=0) - math.log(len(props))
    return np.exp(_log_phi(u) - math.log(mass) - log_mix)


def _estimate(batches, z_cov2: float, mass_cov: float):
    """The mean over `batches` (each ``(w, ind)``: weights and indicator) of their IS estimates
    ``mean(w 1)``, its CoV (the batches independent given their proposals; the truncation's and the
    region mass's in quadrature)."""
    m = len(batches)
    p = float(sum(np.sum(np.where(ind, w, 0.0)) / len(w) for w, ind in batches) / m)
    n = sum(len(w) for w, _ in batches)
    if p <= 0.0:
        return interval(0.0, math.nan, zero_count_upper(n))
    if min(len(w) for w, _ in batches) < 2:
        return interval(p, math.inf, math.nan)
    var = sum(float(np.var(np.where(ind, w, 0.0), ddof=1)) / len(w) for w, ind in batches) / (m * m)
    cov = math.sqrt(var / (p * p) + z_cov2 + mass_cov ** 2)
    return interval(p, cov, math.nan)
