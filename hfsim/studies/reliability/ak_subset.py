"""AK subset: subset simulation on a Gaussian-process surrogate that flies only what it must.

The question is the one of :func:`~hfsim.studies.reliability.subset.subset_simulation`,
``P(FPI > fpm_m or departed)`` over a population (or a region of it), with far fewer flights.
A Gaussian process of the flights seen (:class:`hfsim.gp.GaussianProcess`: a latent GP of ``z =
asinh((FPI - FPM) / FPM)`` in u-space, prior mean the targets' mean, departed flights capped as
the worst seen; see :func:`_targets`) stands in for the flights, and
subset simulation runs on its mean with large samples per level (`per_level`, tens of
thousands: the surrogate is cheap). Each round:

1. refit the GP on all flights so far (hyperparameters warm-started from the last round, a fixed
   number of restarts, a fixed ``random_state``);
2. run subset simulation on the GP mean, from the same seed every round (common random numbers:
   the level-0 sample is the same, and the chains differ only where the surrogate changed);
3. measure how much of the estimate the surrogate could have wrong (below);
4. stop if that is at most `surrogate_cov` of the estimate, or if the budget is spent; else fly
   a batch of the points that carry most of it, and go to 1.

What the surrogate must get right. The intermediate domains ``{mu > t_i}`` are defined by the
surrogate itself, so their conditional probabilities need no flights: the nested product is exact
for whatever the surrogate says. Two things do involve the true FPI:

* the final level's classification against the margin: a sample with ``mu > 0`` may truly be
  safe (a false failure), one with ``mu <= 0`` may truly fail;
* the failures outside the last intermediate domain: a sample that some level left behind
  (``mu <= t_{i+1}``) may still truly fail.

Each sample stands for a probability mass ``w = P(level's domain) / N``; the GP gives its
probability of being on the other side of the margin, ``Phi(-|mu| / sigma)`` (the U function of
AK-MCS, ``U = |mu| / sigma``, measured against the margin). The expected misclassified mass is
``E = sum w Phi(-U)`` over those samples (false failures and missed failures counted alike, not
netted), and the surrogate's share of the CoV is ``cov_surrogate = E / P``. It is added to the
sampling CoV of the surrogate run in quadrature, so the reported CoV and interval account for
misclassification, not only for sampling. (This replaces AK-SS's "U >= 2 at every level's
threshold": refining the intermediate boundaries buys nothing, as they are the surrogate's own;
what matters is the margin, weighted by the mass each sample stands for.)

Which points are flown. The candidates are the samples of all levels, ranked by their share
``w Phi(-U)`` of ``E``; a batch of `batch_size` is picked greedily, each pick conditioning the
GP's variance on the points picked before it (fixed hyperparameters, "kriging believer": the
variance of a GP does not depend on the values observed), so that one batch does not fly the
same neighbourhood twice. A flown point carries the study columns ``round`` (1, 2, ...; 0 for
the initial design), ``level`` (the surrogate level whose sample it was) and ``chain`` (its chain
in that level, -1 at level 0).

The initial design is the first `n_initial` points of the level-0 sample (a random sample of the
population, inside the region if one is given).

Measured (defaults: per_level 150 000, batches of 10; 3 seeds each, every interval covering
the exact answer): linear limit state in 6-D at P = 1e-4, 3.4e-6 and 1e-6, CoV 0.06, 0.086 and
0.095 with 24-34 flights; the four-branch system (2.2e-3), CoV 0.04 with 70-80 flights. The
sampling CoV falls as ``1 / sqrt(per_level)``. The surrogate's misclassified probability was
checked against the truth on the four-branch system: estimated 2.5-2.9 % of P, true 1.1-2.5 %.

Times. The GP fits (``fit_time_s``) and the surrogate runs with the batch selection
(``select_time_s``) are timed and reported apart from the flights; the times never enter a
decision, so the study stays deterministic given what the evaluator returns.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.special import ndtr
from threadpoolctl import threadpool_limits

from ...errors import check_integer, check_number, must_be
from ...files import json_safe
from ...gp import GaussianProcess
from ...seeds import check_seed, child
from ..batch import Evaluator
from ..transform import FactorSpace
from .levels import Estimate, LevelTables, draw_population, estimate, interval, run_levels
from . import settings
from .subset import DEFAULT_P0, DEFAULT_SPREAD, check_common, level_rows, region_test, response_of

__all__ = ["DEFAULT_AK_PER_LEVEL", "AKSubsetResult", "ak_subset"]

log = logging.getLogger(__name__)

DEFAULT_AK_PER_LEVEL = settings.DEFAULT_PER_LEVEL["ak-subset"]
"""Surrogate samples per level: CoV about 0.09 at P = 1e-6, 0.06 at 1e-4 (sampling only)."""
DEFAULT_BATCH = 10
DEFAULT_MAX_FLIGHTS = 1000
DEFAULT_SURROGATE_COV = 0.03
CANDIDATES_PER_PICK = 50
"""The greedy batch choice looks at this many top candidates per point of the batch."""
GP_RESTARTS = 2
"""Optimizer restarts of the GP fit in rounds 1, 2 and every GP_FULL_EVERY-th; the other rounds
start only from the previous round's hyperparameters."""
GP_FULL_EVERY = 5
GP_RANDOM_STATE = 0
INTERVAL_METHOD = "lognormal from the CoV (sampling and surrogate in quadrature), 95 %"


@dataclass(frozen=True)
class AKSubsetResult(LevelTables):
    """The estimate of ``P(FPI > fpm_m or departed)`` by AK subset."""

    cov_sampling: float
    """CoV of the subset simulation on the surrogate (levels fully correlated). [1]"""
    cov_surrogate: float
    """Expected misclassified probability over the estimate. [1]"""
    converged: bool
    """True when `cov_surrogate` reached the tolerance before the flight budget ran out."""
    rounds: int
    fit_time_s: float
    """Time spent fitting the GP. [s]"""
    select_time_s: float
    """Time spent running subset simulation on the surrogate and choosing batches. [s]"""
    level_rows: tuple[Mapping[str, object], ...] = field(repr=False)
    convergence_rows: tuple[Mapping[str, object], ...] = field(repr=False)
    length_scales: tuple[float, ...] = ()
    """The GP's fitted length scales, one per u axis. [1]"""
    method: str = "ak-subset"

    def to_dict(self) -> dict:
        """The summary (summary.json): NaN as null."""
        return json_safe({
            **self.summary_head(INTERVAL_METHOD),
            "cov_sampling": self.cov_sampling,
            "cov_surrogate": self.cov_surrogate,
            "converged": self.converged,
            "rounds": self.rounds,
            "p0": self.p0,
            "per_level": self.per_level,
            "reason": self.reason,
            "departed": self.departed,
            "failed": self.failed,
            "fit_time_s": self.fit_time_s,
            "select_time_s": self.select_time_s,
            "length_scales": list(self.length_scales),
            "per_level_table": [dict(r) for r in self.level_rows],
            "rounds_table": [dict(r) for r in self.convergence_rows],
        })


@dataclass
class _Training:
    u: list[np.ndarray] = field(default_factory=list)
    y: list[np.ndarray] = field(default_factory=list)
    level: list[np.ndarray] = field(default_factory=list)

    def add(self, u, y, level):
        self.u.append(u)
        self.y.append(y)
        self.level.append(level)

    def arrays(self):
        return np.concatenate(self.u), np.concatenate(self.y), np.concatenate(self.level)


DEPARTED_MIN_Z = math.asinh(1.0)


def _targets(fpi_m: np.ndarray, fpm_m: float) -> np.ndarray:
    """GP targets of flights (FPI [m], +inf departed; no failed rows): ``z = asinh((FPI - fpm_m) /
    fpm_m)``, > 0 a failure. Any FPI threshold maps to a z threshold monotonically, z is nearly
    linear near the margin and grows like a logarithm in FPI's right tail, so a few very poor
    flights do not set the variance and length scales. A departed flight (the worst outcome) gets
    ``max(asinh(1), the largest z of the ok flights)``: as poor as the worst flight seen and at
    least FPI = 2 FPM, a failure against the margin and every lower threshold. [1]"""
    z = np.arcsinh((np.asarray(fpi_m, dtype=float) - fpm_m) / fpm_m)
    finite = np.isfinite(z)
    cap = max(DEPARTED_MIN_Z, float(z[finite].max()) if finite.any() else DEPARTED_MIN_Z)
    return np.where(finite, z, cap)


def unsquash(z, fpm_m: float):
    """The FPI of a target value: ``fpm_m (1 + sinh z)``. [m]"""
    return fpm_m * (1.0 + np.sinh(z))


def _phi_tail(x: np.ndarray) -> np.ndarray:
    return ndtr(-x)


def _misclassification(gp: GaussianProcess, levels, prune_mass: float) -> tuple[dict, float]:
    """Each sample's share ``w Phi(-|mu| / sigma)`` of the misclassified mass, with its origin,
    and the total mass.

    The samples whose share is certainly tiny (bounded with the prior standard deviation, which
    no posterior one exceeds) are not predicted: their bounds, summing to at most `prune_mass`,
    are added to the total as they are (an overestimate), and they are no candidates.
    """
    parts: dict[str, list] = {k: [] for k in ("u", "mu", "weight", "level", "chain", "false_failure")}
    prior = 1.0
    for lv in levels:
        d = lv.u.shape[-1]
        mu = lv.y.ravel()
        chains = np.repeat(np.arange(lv.y.shape[0]) if lv.index else np.full(lv.y.shape[0], -1),
                           lv.y.shape[1])
        # final level: every sample; earlier levels: only the samples left behind
        keep = np.ones(mu.size, bool) if lv.final else mu <= lv.threshold_out
        n = int(keep.sum())
        parts["u"].append(lv.u.reshape(-1, d)[keep])
        parts["mu"].append(mu[keep])
        parts["weight"].append(np.full(n, prior / lv.n))
        parts["level"].append(np.full(n, lv.index))
        parts["chain"].append(chains[keep])
        parts["false_failure"].append(mu[keep] > 0)
        prior *= lv.p
    cand = {k: np.concatenate(v) for k, v in parts.items()}
    bound = cand["weight"] * _phi_tail(np.abs(cand["mu"]) / gp.prior_sd)
    order = np.argsort(bound, kind="stable")
    pruned = order[: int(np.searchsorted(np.cumsum(bound[order]), prune_mass, side="right"))]
    live = np.ones(bound.size, bool)
    live[pruned] = False
    _, sd = gp.latent(cand["u"][live])
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(sd > 0, np.abs(cand["mu"][live]) / sd, np.inf)
    share = cand["weight"][live] * _phi_tail(ratio)
    total = float(share.sum() + bound[pruned].sum())
    out = {k: v[live] for k, v in cand.items()}
    out["share"] = share
    out["false_failure_mass"] = float(share[out["false_failure"]].sum())
    return out, total


def pick_batch(gp: GaussianProcess, cand: dict, size: int, train_u: np.ndarray) -> np.ndarray:
    """Greedy batch: the largest shares, each pick conditioning the variance on the ones before."""
    share = cand["share"]
    order = np.argsort(-share, kind="stable")[: max(size * CANDIDATES_PER_PICK, size)]
    order = order[share[order] > 0]
    if order.size == 0:
        return order
    u = cand["u"][order]
    # never fly a point already flown
    d2 = ((u[:, None, :] - train_u[None, :, :]) ** 2).sum(-1).min(axis=1)
    fresh = d2 > 1e-20
    order, u = order[fresh], u[fresh]
    if order.size == 0:
        return order
    v = gp.whitened(u)  # standardized units
    base_var = np.maximum(gp.constant - np.einsum("ij,ij->j", v, v), 0.0)
    mu = cand["mu"][order]
    weight = cand["weight"][order]
    q = np.zeros((0, u.shape[0]))
    picks: list[int] = []
    for _ in range(min(size, u.shape[0])):
        var = np.maximum(base_var - np.sum(q * q, axis=0), 0.0)
        sd = np.sqrt(var) * gp.scale
        with np.errstate(divide="ignore", invalid="ignore"):
            score = weight * _phi_tail(np.where(sd > 0, np.abs(mu) / sd, np.inf))
        score[picks] = -1.0
        i = int(np.argmax(score))
        if score[i] <= 0:
            break
        picks.append(i)
        cov_i = (gp.covariance(u, u[i:i + 1])[:, 0] - np.einsum("ji,j->i", v, v[:, i])
                 - np.einsum("ji,j->i", q, q[:, i]))
        denom = math.sqrt(max(var[i], 0.0) + gp.noise + 1e-12)
        q = np.vstack([q, cov_i / denom])
    return order[np.asarray(picks, dtype=int)]


def ak_subset(
    evaluate: Evaluator,
    space: FactorSpace,
    fpm_m: float,
    *,
    p0: float = DEFAULT_P0,
    per_level: int = DEFAULT_AK_PER_LEVEL,
    n_initial: int | None = None,
    batch_size: int = DEFAULT_BATCH,
    max_flights: int = DEFAULT_MAX_FLIGHTS,
    surrogate_cov: float = DEFAULT_SURROGATE_COV,
    max_levels: int | None = None,
    inside: Callable[[np.ndarray], np.ndarray] | None = None,
    seed: int | np.random.SeedSequence = 0,
) -> AKSubsetResult:
    """Estimate ``P(FPI > fpm_m or departed)`` by subset simulation on a GP surrogate.

    Parameters
    ----------
    evaluate, space, fpm_m, p0, max_levels, inside, seed
        As for :func:`~hfsim.studies.reliability.subset.subset_simulation`. [fpm_m: m]
    per_level
        Surrogate samples per level (no flights). [1]
    n_initial
        Flights of the initial design (default ``max(10, 2 dim + 2)``).
    batch_size
        Flights per round: at least the number of workers, so that they all stay busy.
    max_flights
        Budget of flights, initial design included.
    surrogate_cov
        Stop when the expected misclassified probability is at most this share of the
        estimate. [1]
    """
    checked = ak_settings(evaluate, space, fpm_m, p0=p0, per_level=per_level, n_initial=n_initial,
                          batch_size=batch_size, max_flights=max_flights, surrogate_cov=surrogate_cov,
                          max_levels=max_levels, inside=inside)
    # one BLAS thread: faster on the small matrices of a GP (no oversubscription beside the
    # flights' workers), and the same floating-point sums on any machine's core count
    with threadpool_limits(limits=1, user_api="blas"):
        return _run(evaluate, space, **checked, inside=inside, seed=seed)


def ak_settings(evaluate, space: FactorSpace, fpm_m: float, *, p0: float = DEFAULT_P0,
                per_level: int = DEFAULT_AK_PER_LEVEL, n_initial: int | None = None, batch_size: int = DEFAULT_BATCH,
                max_flights: int = DEFAULT_MAX_FLIGHTS, surrogate_cov: float = DEFAULT_SURROGATE_COV,
                max_levels: int | None = None, inside=None, initial_limit: int | None = None) -> dict:
    """The checked settings of a surrogate method (AK subset, AK-SYS: see :func:`ak_subset`), with
    their defaults, and the proposal spread: a dict of ``fpm_m, p0, per_level, n_initial,
    batch_size, max_flights, surrogate_cov, max_levels, spread``. `initial_limit`: the most
    initial flights (default `per_level`)."""
    fpm_m, p0, per_level, max_levels, spread = check_common(
        space, fpm_m, p0, per_level, max_levels, inside, DEFAULT_SPREAD)
    if not callable(evaluate):
        raise must_be("evaluate", "an Evaluator (a callable)", type(evaluate).__name__)
    dim = space.dim
    n_initial = max(10, 2 * dim + 2) if n_initial is None else check_integer("n_initial", n_initial, minimum=2)
    batch_size = check_integer("batch_size", batch_size, minimum=1)
    max_flights = check_integer("max_flights", max_flights, minimum=n_initial)
    limit = per_level if initial_limit is None else min(per_level, initial_limit)
    if n_initial > limit:
        raise must_be("n_initial", f"<= per_level ({limit})", n_initial)
    surrogate_cov = check_number("surrogate_cov", surrogate_cov, low=0.0, high=1.0, low_open=True)
    return {"fpm_m": fpm_m, "p0": p0, "per_level": per_level, "n_initial": n_initial, "batch_size": batch_size,
            "max_flights": max_flights, "surrogate_cov": surrogate_cov, "max_levels": max_levels, "spread": spread}


def _run(evaluate, space, fpm_m, p0, per_level, n_initial, batch_size, max_flights, surrogate_cov,
         max_levels, spread, inside, seed) -> AKSubsetResult:
    dim = space.dim
    ss = check_seed("seed", seed)
    inside_u = region_test(space, inside)
    u0 = draw_population(per_level, dim, np.random.default_rng(child(ss, 0)), inside_u)
    chain_seed = child(ss, 1)
    train = _Training()
    counts = {"flights": 0, "departed": 0, "failed": 0}

    def fly(u, round_, level, chain):
        n = len(u)
        cols = {"round": np.full(n, round_, dtype=np.int64), "level": np.asarray(level, dtype=np.int64),
                "chain": np.asarray(chain, dtype=np.int64)}
        y = response_of(evaluate(space.to_factors(u), cols), n)
        counts["flights"] += n
        counts["departed"] += int(np.count_nonzero(y == math.inf))
        counts["failed"] += int(np.count_nonzero(np.isnan(y)))
        train.add(u, y, np.asarray(level, dtype=np.int64))

    fly(u0[:n_initial], 0, np.zeros(n_initial, np.int64), np.full(n_initial, -1))
    fit_time = select_time = 0.0
    gp = None
    rows: list[dict] = []
    round_ = 0
    while True:
        round_ += 1
        tu, ty, _ = train.arrays()
        ok = ~np.isnan(ty)
        if ok.sum() < 2:
            raise must_be("evaluate", "able to fly at least 2 points of the initial design", int(ok.sum()))
        t0 = time.perf_counter()
        restarts = GP_RESTARTS if (round_ <= 2 or round_ % GP_FULL_EVERY == 0) else 0
        z = _targets(ty[ok], fpm_m)
        gp = GaussianProcess.fitted("regression", tu[ok], z, start=gp, random_state=GP_RANDOM_STATE,
                                    restarts=restarts, mean=float(z.mean()))
        t1 = time.perf_counter()
        fit_time += t1 - t0
        levels = run_levels(lambda u, *_, gp=gp: gp.latent_mean(u), u0, limit=0.0, p0=p0, per_level=per_level,
                            max_levels=max_levels, chain_seed=chain_seed, inside_u=inside_u, spread=spread)
        sampling = estimate(levels)
        cand, mass = _misclassification(
            gp, levels, 0.01 * surrogate_cov * sampling.p if sampling.p > 0 else 0.0)
        if sampling.p > 0:
            cov_sur = mass / sampling.p
        else:
            cov_sur = math.inf if mass > 0 else 0.0
        est = combined_estimate(sampling, cov_sur)
        converged = cov_sur <= surrogate_cov
        rows.append({"round": round_, "flights": counts["flights"], "training": int(ok.sum()),
                     "p_failure": est.p, "cov": est.cov, "ci_low": est.ci_low, "ci_high": est.ci_high,
                     "cov_sampling": sampling.cov, "cov_surrogate": cov_sur,
                     "false_failures": cand["false_failure_mass"],
                     "missed_failures": mass - cand["false_failure_mass"],
                     "levels": len(levels)})
        log.info("ak-subset round %d: %d flights, p = %.4g, cov sampling %.3f, surrogate %.3f",
                 round_, counts["flights"], est.p, sampling.cov, cov_sur)
        room = max_flights - counts["flights"]
        if converged or room <= 0:
            select_time += time.perf_counter() - t1
            break
        picks = pick_batch(gp, cand, min(batch_size, room), tu)
        select_time += time.perf_counter() - t1
        if picks.size == 0:
            break
        fly(cand["u"][picks], round_, cand["level"][picks], cand["chain"][picks])

    _, _, flown_level = train.arrays()
    table = level_rows(levels, to_m=lambda z: float(unsquash(z, fpm_m)))
    for row in table:
        row["surrogate_samples"] = row.pop("flights")
        row["flights"] = int(np.count_nonzero(flown_level == row["level"]))
        for key in ("outside", "departed", "failed"):
            row.pop(key, None)
    return AKSubsetResult(
        p_failure=est.p, cov=est.cov, ci_low=est.ci_low, ci_high=est.ci_high,
        flights=counts["flights"], levels=len(levels),
        thresholds_m=tuple(float(unsquash(lv.threshold_out, fpm_m)) for lv in levels[:-1]),
        fpm_m=fpm_m, cov_sampling=sampling.cov, cov_surrogate=cov_sur, converged=converged,
        rounds=round_, p0=p0, per_level=per_level, reason=levels[-1].reason,
        departed=counts["departed"], failed=counts["failed"], fit_time_s=fit_time,
        select_time_s=select_time, level_rows=tuple(table), convergence_rows=tuple(rows),
        length_scales=gp.length_scale,
    )


def combined_estimate(sampling: Estimate, cov_sur: float) -> Estimate:
    """The sampling estimate with the surrogate's CoV added in quadrature."""
    if sampling.p <= 0:  # no failure on the surrogate: a bound only if the surrogate is sure
        return Estimate(0.0, math.nan, 0.0, sampling.ci_high if cov_sur == 0 else math.inf, math.nan)
    if not math.isfinite(cov_sur):
        return Estimate(sampling.p, math.inf, 0.0, math.inf, sampling.cov_uncorrelated)
    return interval(sampling.p, math.hypot(sampling.cov, cov_sur), math.nan, sampling.cov_uncorrelated)
