"""The engine of subset simulation, shared by the flown and the surrogate variants.

It works on a *response* ``y(u)`` in u-space (FPI for the flights, the surrogate's mean for AK
subset) and a failure limit: a point fails when ``y > limit``. Departed flights carry
``y = +inf`` (worse than any finite FPI) and failed runs ``y = NaN`` (left out, never counted
as safe).

Levels (Au & Beck 2001). Level 0 is a sample of the population. At every level the next
threshold ``t`` is chosen so that about ``p0 * N`` of the level's samples lie above it; the
conditional probability ``P(y > t | y > t_previous)`` is estimated as the fraction of samples
above ``t`` (counted, never assumed to be ``p0``), and the samples above it seed the Markov
chains of the next level. The chains are run by the modified (component-wise) Metropolis
algorithm in u-space with a Gaussian proposal, advanced in lockstep: one step of every chain
is one call of the response. Once ``p0 * N`` samples or more fail (``y > limit``), or at the
last allowed level, the level is the final one and its failure fraction closes the product.

Ties. With ``y`` sorted from worst to best and ``v`` the ``Nc``-th worst value (``Nc = p0 N``),
the threshold is the midpoint between ``v`` and the next better distinct value, so that the whole
tie group at ``v`` is above it (more than ``Nc`` seeds: ``Nc`` of them are drawn at random,
each a valid draw from the conditional distribution). If no better value exists (the tie group
holds the level's best samples, so the threshold would not move), the threshold is ``v`` itself
and fewer than ``Nc`` samples are above it; then fewer, longer chains are run so that the level
still holds about ``N`` samples. A level whose samples are all equal has nowhere to go: the
level is final (its failure fraction, possibly zero, closes the product). Many departed flights
share ``y = +inf``: they are failures, so they only ever make a level final sooner.

Chain correlation (Au & Beck 2001, Eq. 29): with ``I`` the indicator of the level's next
threshold over ``Nc`` chains of length ``L`` and ``R(k)`` its lag-``k`` autocovariance pooled
over the chains, ``gamma = 2 sum_{k=1}^{L-1} (1 - k/L) R(k)/R(0)``; ``gamma`` is 0 at level 0
(independent draws) and clipped at 0 below (a negative estimate is noise: the chains of the
modified Metropolis algorithm are positively correlated). The level's CoV is
``delta_i = sqrt((1 - p_i) / (p_i N) (1 + gamma_i))``.

The estimate's CoV. Au & Beck bound it between the levels taken as uncorrelated,
``sqrt(sum delta_i^2)``, and fully correlated, ``sum delta_i``. The levels are far from
uncorrelated: the seeds of a level are its predecessor's best samples, clustered on a few
lineages, so a lucky or unlucky lineage carries through every level after it. Measured over
100-400 seeds per case (linear limit state at P = 1.3e-3 to 3.4e-6 with N = 500 to 1e5, and the
four-branch system), the ratio of the empirical CoV to the reported one was 0.63-1.08 (typically
0.7-0.8) for the fully correlated sum and 1.2-2.5 for the uncorrelated one. So the reported
``cov`` is the fully correlated sum, which errs on the safe side by about 1.3, and
``cov_uncorrelated`` is kept for reference. The interval is lognormal from ``cov``,
``p exp(+-1.96 sqrt(ln(1 + cov^2)))``: the estimate is a product of ratios, positive and skewed
to the right (it covered the exact answer in 96-100 % of seeds).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ...errors import must_be
from ...seeds import child

__all__ = [
    "CI_LEVEL",
    "Estimate",
    "Level",
    "LevelTables",
    "summary_head",
    "chain_gamma",
    "draw_population",
    "estimate",
    "estimate_parts",
    "level0_failure_share",
    "next_threshold",
    "run_levels",
]

CI_LEVEL = 0.95
"""Two-sided level of the reported intervals."""
_Z = 1.959963984540054  # Phi^-1(0.975)
MAX_REJECTION_DRAWS = 1000
"""Level 0 draws at most this many times N population points to find N inside the region."""

Response = Callable[[np.ndarray, int, np.ndarray, int], np.ndarray]
"""``respond(u (n, d), level, chain (n,), step) -> y (n,)``: +inf departed, NaN failed; or
``(y, departed (n,) bool)`` where a departed sample may have a finite margin score."""


def _split(answer, n: int) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(answer, tuple):
        y, dep = answer
        return np.asarray(y, dtype=float), np.asarray(dep, dtype=bool)
    y = np.asarray(answer, dtype=float)
    return y, y == math.inf


@dataclass(frozen=True)
class LevelTables:
    """What the results of subset simulation and AK subset share: the estimate, its per-level
    and convergence tables and the head of its summary."""

    p_failure: float
    """Estimated failure probability (in the region, if one was given). [1]"""
    cov: float
    """Its coefficient of variation (AK subset: sampling and surrogate in quadrature). [1]"""
    ci_low: float
    """Lower end of the 95 % interval. [1]"""
    ci_high: float
    """Upper end of the 95 % interval. [1]"""
    flights: int
    """Flights asked of the evaluator (AK subset: initial design included)."""
    levels: int
    """Levels run, level 0 included (AK subset: of its final surrogate run)."""
    thresholds_m: tuple[float, ...]
    """The intermediate FPI thresholds, level 1 to the last (the final one is `fpm_m`). [m]"""
    fpm_m: float
    """The flight performance margin: failure is FPI above it. [m]"""
    p0: float
    """Conditional probability of each intermediate level. [1]"""
    per_level: int
    """Samples per level."""
    reason: str
    """Why the last level (AK subset: of its final surrogate run) is the last: ``failures`` (it
    held >= p0 N failures), ``max_levels`` or ``stalled`` (all its samples shared one FPI)."""
    departed: int
    """Departed flights (the worst outcome: a failure)."""
    failed: int
    """Failed runs (program errors), left out."""

    def to_frame(self):
        """One row per level (of the final surrogate run for AK subset; ``flights``: points flown
        from it): thresholds, flights, conditional probability, ..."""
        return pd.DataFrame(list(self.level_rows))

    def convergence_frame(self):
        """The estimate (and its interval) after each level or round, against the flights so far."""
        return pd.DataFrame(list(self.convergence_rows))

    def summary_head(self, interval: str) -> dict:
        """The first keys of the summary (summary.json): the estimate and how it was made."""
        return summary_head(self, interval)


def summary_head(result, interval: str) -> dict:
    """The keys that begin every reliability summary (summary.json), of a result with the
    fields of :class:`LevelTables` and a ``method``: the estimate, its interval, the levels."""
    return {
        "method": result.method,
        "p_failure": result.p_failure,
        "cov": result.cov,
        "ci_low": result.ci_low,
        "ci_high": result.ci_high,
        "ci_level": CI_LEVEL,
        "interval": interval,
        "flights": result.flights,
        "levels": result.levels,
        "thresholds": list(result.thresholds_m),
        "fpm_m": result.fpm_m,
    }


@dataclass
class Level:
    """One level of a run (mutable while the run builds it)."""

    index: int
    u: np.ndarray
    """Samples, shape (chains, length, dim): chain-major, step 0 is the seed."""
    y: np.ndarray
    """Response of each sample, shape (chains, length)."""
    threshold_in: float
    """The threshold the level's samples are above (-inf at level 0)."""
    flights: int
    """Responses computed for this level."""
    moves: int = 0
    """Candidates accepted by the chains (new states)."""
    proposals: int = 0
    """Candidate moves proposed (chains x steps)."""
    outside: int = 0
    """Candidates rejected because they left the region, without a response."""
    departed: int = 0
    failed: int = 0
    threshold_out: float = math.nan
    """The next threshold, or the failure limit at the final level."""
    final: bool = False
    n_above: int = 0
    """Samples above `threshold_out`."""
    n_fail: int = 0
    """Samples above the failure limit."""
    gamma: float = 0.0
    """Chain correlation factor of the indicator of `threshold_out`."""
    reason: str = ""
    """Why the level is final: ``failures``, ``max_levels``, ``stalled`` or ``""``."""
    dep: np.ndarray | None = None
    """Whether each sample departed, shape (chains, length), where the response says (else None)."""
    root: np.ndarray | None = None
    """The level-0 sample each sample descends from (its index there), shape (chains, length)."""

    @property
    def n(self) -> int:
        return int(self.y.size)

    @property
    def p(self) -> float:
        """Conditional probability of exceeding `threshold_out`."""
        return self.n_above / self.n if self.n else math.nan

    @property
    def cov2(self) -> float:
        """Squared CoV of the conditional probability."""
        return _cov2(self.n_above, self.n, self.gamma)


def _cov2(count: int, n: int, gamma: float) -> float:
    if count <= 0 or n <= 0:
        return math.inf
    p = count / n
    return (1.0 - p) / (p * n) * (1.0 + gamma)


@dataclass(frozen=True)
class Estimate:
    p: float
    cov: float
    """Au & Beck's CoV with the levels fully correlated: the sum of the levels' CoVs."""
    ci_low: float
    ci_high: float
    cov_uncorrelated: float
    """Au & Beck's CoV with the levels uncorrelated: the root of the sum of their squares."""


def interval(p: float, cov: float, upper_if_zero: float, cov_uncorrelated: float = math.nan) -> Estimate:
    """Lognormal interval ``p exp(+-1.96 sqrt(ln(1 + cov^2)))``; an upper bound if p is 0."""
    if p <= 0.0:
        return Estimate(0.0, math.nan, 0.0, upper_if_zero, math.nan)
    s = math.sqrt(math.log1p(cov * cov))
    return Estimate(p, cov, p * math.exp(-_Z * s), p * math.exp(_Z * s), cov_uncorrelated)


def zero_count_upper(n: int) -> float:
    """Two-sided 95 % Clopper-Pearson upper bound of a proportion with 0 successes in n."""
    return 1.0 - ((1.0 - CI_LEVEL) / 2.0) ** (1.0 / n) if n > 0 else 1.0


def estimate(levels: list[Level], upto: int | None = None, limit: float | None = None) -> Estimate:
    """The failure probability from levels 0..`upto` (default: all), the last one closing it
    with its fraction above `limit` (default: the final level's threshold)."""
    last = len(levels) - 1 if upto is None else upto
    lv = levels[last]
    limit = lv.threshold_out if limit is None else limit
    prior, cov2, cov_sum = 1.0, 0.0, 0.0
    for prev in levels[:last]:
        prior *= prev.p
        cov2 += prev.cov2
        cov_sum += math.sqrt(prev.cov2)
    ind = lv.y > limit
    n_fail = int(np.count_nonzero(ind))
    if n_fail == 0:
        return interval(0.0, math.nan, prior * zero_count_upper(lv.n))
    closing = _cov2(n_fail, lv.n, chain_gamma(ind) if lv.index else 0.0)

    return interval(prior * n_fail / lv.n, cov_sum + math.sqrt(closing), math.nan, math.sqrt(cov2 + closing))


def estimate_parts(levels: list[Level], limit: float | None = None) -> dict[str, Estimate]:
    """The estimate split into its two disjoint parts, ``departure`` (failures that departed) and
    ``poor_no_departure`` (the others): the product of the levels before the last times each
    part's fraction of the last one, with the CoV of :func:`estimate` (its closing term from the
    part's own count and chain correlation). The two ``p`` add up to :func:`estimate`'s."""
    lv = levels[-1]
    limit = lv.threshold_out if limit is None else limit
    prior, cov_sum = 1.0, 0.0
    for prev in levels[:-1]:
        prior *= prev.p
        cov_sum += math.sqrt(prev.cov2)
    fail = lv.y > limit
    dep = lv.dep if lv.dep is not None else lv.y == math.inf
    out = {}
    for name, ind in (("departure", fail & dep), ("poor_no_departure", fail & ~dep)):
        k = int(np.count_nonzero(ind))
        if k == 0:
            out[name] = interval(0.0, math.nan, prior * zero_count_upper(lv.n))
            continue
        closing = _cov2(k, lv.n, chain_gamma(ind) if lv.index else 0.0)
        out[name] = interval(prior * k / lv.n, cov_sum + math.sqrt(closing), math.nan)
    return out


def level0_failure_share(levels: list[Level], limit: float | None = None) -> float:
    """The largest share, over the two kinds of failure of the last level (departed, and poor
    without departure), of its samples that descend from a sample that was already a failure at
    level 0 (NaN with one level, or no failure). Near 1, the levels never reached that kind of
    failure: they only carried level 0's plain Monte Carlo count of it forward, and the CoV they
    report understates its error (it is that of the few level-0 failures)."""
    if len(levels) < 2:
        return math.nan
    lv = levels[-1]
    limit = lv.threshold_out if limit is None else limit
    fail = lv.y > limit
    failed0 = levels[0].y.ravel() > limit
    from_level0 = failed0[lv.root]
    dep = lv.dep if lv.dep is not None else lv.y == math.inf
    shares = [float(from_level0[kind].mean()) for kind in (fail & dep, fail & ~dep) if kind.any()]
    return max(shares) if shares else math.nan


def chain_gamma(indicator: np.ndarray) -> float:
    """Au & Beck's correlation factor of an indicator over chains, shape (chains, length)."""
    ind = np.asarray(indicator, dtype=float)
    length = ind.shape[1]
    p = ind.mean() if ind.size else 0.0
    if length < 2 or p <= 0.0 or p >= 1.0:
        return 0.0
    r0 = p * (1.0 - p)
    gamma = 0.0
    for k in range(1, length):
        rk = float(np.mean(ind[:, :-k] * ind[:, k:])) - p * p
        gamma += 2.0 * (1.0 - k / length) * rk / r0
    return max(gamma, 0.0)


def next_threshold(y: np.ndarray, n_seeds: int) -> tuple[float, int]:
    """The threshold above which about `n_seeds` of `y` lie, and how many do (see module)."""
    flat = np.sort(y.ravel())[::-1]  # worst (largest) first; +inf sorts first
    v = flat[n_seeds - 1]
    better = flat[flat < v]
    if better.size:
        w = better[0]
        t = 0.5 * (v + w) if math.isfinite(v) else w
        if not w <= t < v:  # v and w adjacent floats
            t = w
        return float(t), int(np.count_nonzero(flat > t))
    return float(v), int(np.count_nonzero(flat > v))


def draw_population(
    n: int, dim: int, rng: np.random.Generator, inside_u: Callable[[np.ndarray], np.ndarray] | None
) -> np.ndarray:
    """`n` u-space points of the population, inside the region (by rejection) if one is given."""
    if inside_u is None:
        return rng.standard_normal((n, dim))
    parts, have, drawn = [], 0, 0
    chunk = max(4 * n, 1024)
    while have < n:
        if drawn >= MAX_REJECTION_DRAWS * n:
            raise must_be(
                "inside", f"true for at least 1 in {MAX_REJECTION_DRAWS} points of the population",
                f"{have} of {drawn}",
            )
        u = rng.standard_normal((chunk, dim))
        drawn += chunk
        keep = inside_u(u)
        parts.append(u[keep])
        have += int(keep.sum())
    return np.concatenate(parts)[:n]


def _mma_candidates(
    u: np.ndarray, rng: np.random.Generator, spread: float
) -> tuple[np.ndarray, np.ndarray]:
    """Modified Metropolis: each component moves with probability min(1, phi(xi)/phi(u))."""
    step = spread * rng.standard_normal(u.shape)
    cand = u + step
    accept = rng.random(u.shape) < np.exp(np.minimum(0.0, 0.5 * (u * u - cand * cand)))
    xi = np.where(accept, cand, u)
    return xi, accept.any(axis=1)


def run_levels(
    respond: Response,
    u0: np.ndarray,
    *,
    limit: float,
    p0: float,
    per_level: int,
    max_levels: int,
    chain_seed: np.random.SeedSequence,
    inside_u: Callable[[np.ndarray], np.ndarray] | None,
    spread: float,
    on_level: Callable[[Level], None] | None = None,
) -> list[Level]:
    """Run the levels from the level-0 sample `u0` (shape (per_level, dim)); see the module."""
    n_seeds = round(p0 * per_level)
    dim = u0.shape[1]
    y0, dep0 = _split(respond(u0, 0, np.full(len(u0), -1), 0), len(u0))
    good = ~np.isnan(y0)
    level = Level(0, u0[good][:, None, :], y0[good][:, None], -math.inf, flights=len(u0),
                  proposals=len(u0), departed=int(np.count_nonzero(dep0)),
                  failed=int(np.count_nonzero(~good)), dep=dep0[good][:, None],
                  root=np.arange(int(good.sum()))[:, None])
    levels = [level]
    while True:
        y = level.y
        level.n_fail = int(np.count_nonzero(y > limit))
        last = level.index == max_levels - 1
        if level.n == 0:
            raise must_be("evaluate", "able to fly some of the level-0 points (all failed)", level.failed)
        if level.n_fail >= n_seeds or last:
            level.reason = "failures" if level.n_fail >= n_seeds else "max_levels"
        else:
            t, count = next_threshold(y, min(n_seeds, level.n))
            if t >= limit:
                level.reason = "failures"
            elif count == 0:
                level.reason = "stalled"
            else:
                level.threshold_out, level.n_above = t, count
        if level.reason:
            level.final = True
            level.threshold_out, level.n_above = limit, level.n_fail
        level.gamma = chain_gamma(y > level.threshold_out) if level.index else 0.0
        if on_level is not None:
            on_level(level)
        if level.final:
            return levels
        level = _next_level(respond, level, n_seeds, per_level, dim, chain_seed, inside_u, spread)
        levels.append(level)


def _next_level(respond, prev: Level, n_seeds, per_level, dim, chain_seed, inside_u, spread) -> Level:
    index = prev.index + 1
    rng = np.random.default_rng(child(chain_seed, index))
    flat_u = prev.u.reshape(-1, dim)
    flat_y = prev.y.ravel()
    above = np.flatnonzero(flat_y > prev.threshold_out)
    if above.size > n_seeds:
        above = np.sort(rng.choice(above, n_seeds, replace=False))
    n_chains = above.size
    length = math.ceil(per_level / n_chains)
    u = np.empty((n_chains, length, dim))
    y = np.empty((n_chains, length))
    u[:, 0], y[:, 0] = flat_u[above], flat_y[above]
    dep = np.empty((n_chains, length), dtype=bool)
    root = np.empty((n_chains, length), dtype=np.int64)
    dep[:, 0], root[:, 0] = prev.dep.ravel()[above], prev.root.ravel()[above]
    root[:] = root[:, :1]  # a chain's states all descend from its seed
    t = prev.threshold_out
    level = Level(index, u, y, t, flights=0, dep=dep, root=root)

    chains = np.arange(n_chains)
    for step in range(1, length):
        cur_u, cur_y = u[:, step - 1], y[:, step - 1]
        xi, moved = _mma_candidates(cur_u, rng, spread)
        level.proposals += n_chains
        if inside_u is not None and moved.any():
            idx = np.flatnonzero(moved)
            ok = np.asarray(inside_u(xi[idx]), dtype=bool)
            level.outside += int(np.count_nonzero(~ok))
            moved[idx[~ok]] = False
        new_u, new_y, new_dep = cur_u.copy(), cur_y.copy(), dep[:, step - 1].copy()
        if moved.any():
            idx = np.flatnonzero(moved)
            y_c, dep_c = _split(respond(xi[idx], index, chains[idx], step), idx.size)
            level.flights += idx.size
            level.departed += int(np.count_nonzero(dep_c))
            level.failed += int(np.count_nonzero(np.isnan(y_c)))
            acc = y_c > t  # NaN (failed) compares False: rejected
            new_u[idx[acc]] = xi[idx[acc]]
            new_y[idx[acc]] = y_c[acc]
            new_dep[idx[acc]] = dep_c[acc]
            level.moves += int(np.count_nonzero(acc))
        u[:, step], y[:, step], dep[:, step] = new_u, new_y, new_dep
    return level
