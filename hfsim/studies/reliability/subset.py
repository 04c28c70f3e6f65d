"""Subset simulation of a rare failure: P(FPI > FPM or departed) for a population of pilots.

Au & Beck (2001), "Estimation of small failure probabilities in high dimensions by subset
simulation". The limit state is ``g = fpm_m - FPI``: a flight fails when ``g < 0``, i.e. when
``FPI > fpm_m``, or when it departs. A departed flight (FPI NaN in the dataset) is the worst
outcome: it is given ``FPI = +inf`` (``g = -inf``), so it fails at every threshold and lies
above every intermediate one. A failed run (a program error) is left out: at level 0 it is
dropped from the sample (the level's N is the number of flights that gave an answer), in a
chain its candidate is rejected (the chain stays where it was). Failed runs are counted, never
counted as safe.

The factors are mapped to independent standard normals u through their own CDFs
(:class:`hfsim.studies.transform.FactorSpace`), so a Rayleigh or truncated factor keeps its
exact form, and the chains run in u-space. A region (a box or half-spaces) is given as
``inside(factors (n, 6)) -> bool (n,)``: level 0 is drawn from the population by rejection, and a
Metropolis candidate outside the region is rejected without being flown, so every flight lies in
the region and the estimate is ``P(failure | region)``.

Flights. Level 0 is one batch of ``per_level`` flights. Each further level runs
``Nc = p0 * per_level`` chains of ``1/p0`` states (the seed, already flown, and ``1/p0 - 1``
steps) in lockstep: each step of every chain is one call of `evaluate` with at most ``Nc``
points (a candidate whose components were all rejected by the Metropolis rule, or that left the
region, is not flown). So a run with ``m`` levels flies at most
``per_level + (m - 1) * (per_level - Nc)`` flights: 500 + 450 per further level at the
defaults, about ``500 + 450 * ceil(log10(1/P) - 1)``. The study columns of each batch are
``level`` (0, 1, ...), ``chain`` (-1 at level 0, whose flights are independent draws; else the
chain's index 0 .. Nc-1 within its level) and ``step`` (0 at level 0; else the Metropolis step
1 .. 1/p0 - 1 of the chain). The seed of a chain is a flight of the level before.

The estimate is the product of the levels' conditional probabilities, each counted from its
samples (ties in FPI and runs of departed flights are handled as described in
:mod:`.levels`). Its coefficient of variation is Au & Beck's, with each level's chain
correlation factor ``gamma_i`` estimated from that level's chains (not assumed zero), and the
levels taken as fully correlated, ``cov = sum_i sqrt((1 - p_i) / (p_i N) (1 + gamma_i))``:
measured against the spread over many seeds this was the honest one, where the usual
sum of squares (``cov_uncorrelated``) was about half the truth (see :mod:`.levels`). The
95 % interval is lognormal from it. With no failure at all in the last level the estimate is 0
and the interval's upper end is the last level's probability times the 95 % Clopper-Pearson
bound of 0 in N.

Cost and CoV (100 seeds each; empirical CoV, then the reported one): linear limit state in 6-D
at P = 1.35e-3 with N = 500, 3.4 levels, 1580 flights, CoV 0.52 (reported 0.68); at
P = 3.4e-6 with N = 1000, 6 levels, 5540 flights, CoV 0.73 (reported 1.05); the four-branch
system (2.2e-3) with N = 1000, 3 levels, 2600 flights, CoV 0.28 (reported 0.39). The CoV falls
as ``1 / sqrt(N)``: at 1e-6 it was 0.33 with N = 1e4, so CoV 0.2 needs N of about 3e4 per level
(some 1.5e5 flights), against 2.5e7 for Monte Carlo.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from ...errors import check_integer, check_number, must_be
from ...files import json_safe
from ...seeds import check_seed, child
from ..batch import Evaluator
from ..transform import FactorSpace
from . import settings
from .diagnostics import failure_clusters, verdict
from .levels import (
    Level,
    LevelTables,
    draw_population,
    estimate,
    estimate_parts,
    level0_failure_share,
    run_levels,
)

__all__ = ["DEFAULT_P0", "DEFAULT_PER_LEVEL", "SMALLEST_P", "SubsetResult", "subset_simulation"]

log = logging.getLogger(__name__)

DEFAULT_P0 = settings.DEFAULT_P0
DEFAULT_PER_LEVEL = settings.DEFAULT_PER_LEVEL["subset"]
"""N, the flights of each level: 50 chains of 10 at p0 = 0.1. At P = 0.05 (two levels) that is
950 flights, under a third of a 4000-flight Monte Carlo (N = 1000 flew 1900). Measured on
analytic limit states over 40 seeds (``scripts/bench_flights_reliability.py subset-n``,
docs/benchmarks.md): the variance per flight (CoV^2 x flights) is the same as N = 1000's at P =
0.05 and 2e-3 and about 1.4x larger at 1.3e-3 and 4e-5, and the small-N bias a few per cent more
(mean/exact 0.92 and 0.87 against 1.00 and 0.94 at 2e-3 and 4e-5). A smaller CoV: repeats
(``--target-cov``), a larger N, or nais."""
SMALLEST_P = 1e-10
"""By default, run at most the levels that reach P = SMALLEST_P: ceil(log(1e-10) / log(p0))
(10 at p0 = 0.1)."""
DEFAULT_SPREAD = 1.0
"""Standard deviation of the Gaussian proposal of each u component (Au & Beck: about 1)."""
INTERVAL_METHOD = "lognormal from the CoV (levels fully correlated), 95 %"


@dataclass(frozen=True)
class SubsetResult(LevelTables):
    """The estimate of ``P(FPI > fpm_m or departed)`` by subset simulation."""

    level_rows: tuple[Mapping[str, object], ...] = field(repr=False)
    convergence_rows: tuple[Mapping[str, object], ...] = field(repr=False)
    cov_uncorrelated: float = math.nan
    method: str = "subset"
    parts: Mapping[str, tuple[float, float, float, float]] = field(default_factory=dict)
    """``departure`` and ``poor_no_departure``: (p, cov, ci_low, ci_high) of each disjoint part."""
    diagnostics: Mapping[str, object] = field(default_factory=dict)
    """ESS, failures found only at level 0, failure clusters (:mod:`.diagnostics`)."""

    @property
    def plain_mc(self) -> bool:
        """True when level 0 already held p0 N failures or more (then this is plain MC)."""
        return self.levels == 1

    def to_dict(self) -> dict:
        """The summary (summary.json): NaN as null."""
        return json_safe(run_summary(self, INTERVAL_METHOD, {
            "conditional_probabilities": [r["conditional_probability"] for r in self.level_rows],
            "gammas": [r["gamma"] for r in self.level_rows],
        }))


def check_chains(p0: float, per_level: int, field: str = "per_level") -> int:
    """`per_level`, refused unless ``p0 * per_level`` is a whole number of chains (>= 1)."""
    chains = p0 * per_level
    if abs(chains - round(chains)) > 1e-9 * per_level or round(chains) < 1:
        raise must_be(field, f"such that p0 * per_level is a whole number of chains (p0 = {p0:g})", per_level)
    return per_level


def check_common(space, fpm_m, p0, per_level, max_levels, inside, spread) -> tuple[float, float, int, int, float]:
    """The checks that subset simulation and AK subset share; returns the numbers."""
    if not isinstance(space, FactorSpace):
        raise must_be("space", "a FactorSpace", type(space).__name__)
    if space.dim < 1:
        raise must_be("space", "a population with at least one random factor", space.dim)
    fpm_m = check_number("fpm_m", fpm_m, low=0.0, low_open=True, unit="m")
    p0 = check_number("p0", p0, low=0.0, high=0.5, low_open=True)
    per_level = check_chains(p0, check_integer("per_level", per_level, minimum=10))
    if max_levels is None:
        max_levels = math.ceil(math.log(SMALLEST_P) / math.log(p0) - 1e-9)
    max_levels = check_integer("max_levels", max_levels, minimum=1, maximum=100)
    spread = check_number("proposal_std", spread, low=0.0, low_open=True)
    if inside is not None and not callable(inside):
        raise must_be("inside", "a callable(factors) -> bool array, or None", type(inside).__name__)
    return fpm_m, p0, per_level, max_levels, spread


def region_test(space: FactorSpace, inside) -> Callable[[np.ndarray], np.ndarray] | None:
    """`inside` as a test of u-space points, its answer checked."""
    if inside is None:
        return None

    def inside_u(u: np.ndarray) -> np.ndarray:
        ans = np.asarray(inside(space.to_factors(u)))
        if ans.shape != (len(u),):
            raise must_be("inside(factors)", f"a bool array of shape ({len(u)},)", ans.shape)
        return ans.astype(bool)

    return inside_u


def run_summary(result, interval: str, extra: Mapping[str, object]) -> dict:
    """The summary of one run of subset simulation or NAIS (its entry of summary.json's ``runs``)."""
    return {**result.summary_head(interval), "p0": result.p0, "per_level": result.per_level,
            "reason": result.reason, "departed": result.departed, "failed": result.failed, **extra,
            **parts_dict(result.parts), "diagnostics": dict(result.diagnostics),
            "per_level_table": [dict(r) for r in result.level_rows]}


def parts_dict(parts: Mapping[str, tuple[float, float, float, float]]) -> dict:
    """``p_departure``, ``p_departure_cov``, ``_ci_low``, ``_ci_high`` and the same of
    ``p_poor_no_departure`` (summary.json)."""
    out = {}
    for name, (p, cov, lo, hi) in parts.items():
        out.update({f"p_{name}": p, f"p_{name}_cov": cov, f"p_{name}_ci_low": lo, f"p_{name}_ci_high": hi})
    return out


def response_of(out, n: int) -> np.ndarray:
    """FPI of an evaluated batch, +inf where departed, NaN where failed. [m]"""
    if len(out) != n:
        raise must_be("evaluate", f"an Evaluated of {n} rows", len(out))
    fpi = np.asarray(out.fpi_m, dtype=float)
    y = np.where(out.ok & np.isfinite(fpi), fpi, np.nan)
    y[np.asarray(out.departed, dtype=bool)] = math.inf
    return y


def level_rows(levels: list[Level], to_m: Callable[[float], float] = float) -> list[dict]:
    rows, prob = [], 1.0
    for lv in levels:
        prob *= lv.p
        rows.append({
            "level": lv.index,
            "threshold_in_m": to_m(lv.threshold_in) if lv.index else math.nan,
            "threshold_m": to_m(lv.threshold_out),
            "final": lv.final,
            "samples": lv.n,
            "chains": lv.y.shape[0] if lv.index else 0,
            "steps": lv.y.shape[1] - 1 if lv.index else 0,
            "flights": lv.flights,
            "above": lv.n_above,
            "failures": lv.n_fail,
            "conditional_probability": lv.p,
            "probability": prob,
            "gamma": lv.gamma,
            "cov_level": math.sqrt(lv.cov2) if lv.n_above else math.nan,
            "acceptance": lv.moves / lv.proposals if lv.index and lv.proposals else math.nan,
            "outside": lv.outside,
            "departed": lv.departed,
            "failed": lv.failed,
        })
    return rows


def convergence_rows(levels: list[Level], limit: float, flights_before: int = 0) -> list[dict]:
    rows, flights, prob = [], flights_before, 1.0
    for j, lv in enumerate(levels):
        flights += lv.flights
        est = estimate(levels, j, limit)
        prob *= lv.p
        rows.append({"level": lv.index, "flights": flights, "p_failure": est.p, "cov": est.cov,
                     "ci_low": est.ci_low, "ci_high": est.ci_high, "p_threshold": prob})
    return rows


def subset_simulation(
    evaluate: Evaluator,
    space: FactorSpace,
    fpm_m: float,
    *,
    p0: float = DEFAULT_P0,
    per_level: int = DEFAULT_PER_LEVEL,
    max_levels: int | None = None,
    inside: Callable[[np.ndarray], np.ndarray] | None = None,
    proposal_std: float = DEFAULT_SPREAD,
    seed: int | np.random.SeedSequence = 0,
    score: Callable | None = None,
) -> SubsetResult:
    """Estimate ``P(FPI > fpm_m or departed)`` by subset simulation (see the module).

    Parameters
    ----------
    evaluate
        Flies a batch of factor values (:class:`hfsim.studies.batch.Evaluator`).
    space
        The population's factors and their u-space map.
    fpm_m
        The flight performance margin; a flight fails when its FPI is above it. [m]
    p0
        Target conditional probability of each intermediate level, in (0, 0.5]. [1]
    per_level
        Samples per level N (>= 10, ``p0 * per_level`` a whole number: the chains per level).
    max_levels
        Most levels to run, level 0 included; the last one closes the estimate however few
        failures it holds. Default: enough to reach P = 1e-10 (10 at p0 = 0.1).
    inside
        ``inside(factors (n, 6)) -> bool (n,)``: restrict the population to a region.
    proposal_std
        Standard deviation of the Gaussian proposal of each u component. [1]
    seed
        Seed of the level-0 draws and of the chains (int or SeedSequence).
    score
        ``score(evaluated) -> (y_m (n,), departed (n,))``: the response to climb, in metres, whose
        values above `fpm_m` fail (the study's margin score times the FPM); default the FPI with
        a departed flight at +inf (the formulation before the margin score).
    """
    fpm_m, p0, per_level, max_levels, spread = check_common(
        space, fpm_m, p0, per_level, max_levels, inside, proposal_std)
    if not callable(evaluate):
        raise must_be("evaluate", "an Evaluator (a callable)", type(evaluate).__name__)
    ss = check_seed("seed", seed)
    inside_u = region_test(space, inside)

    def respond(u, level, chain, step):
        n = len(u)
        cols = {"level": np.full(n, level, dtype=np.int64), "chain": np.asarray(chain, dtype=np.int64),
                "step": np.full(n, step, dtype=np.int64)}
        out = evaluate(space.to_factors(u), cols)
        if score is None:
            return response_of(out, n)
        y, dep = score(out)
        return np.asarray(y, dtype=float), np.asarray(dep, dtype=bool)

    def on_level(lv: Level) -> None:
        log.info("subset level %d: %d samples, %d flights, threshold %.4g m, p = %.4g, gamma = %.2f",
                 lv.index, lv.n, lv.flights, lv.threshold_out, lv.p, lv.gamma)

    u0 = draw_population(per_level, space.dim, np.random.default_rng(child(ss, 0)), inside_u)
    levels = run_levels(respond, u0, limit=fpm_m, p0=p0, per_level=per_level, max_levels=max_levels,
                        chain_seed=child(ss, 1), inside_u=inside_u, spread=spread, on_level=on_level)
    est = estimate(levels)
    last = levels[-1]
    fail = last.y > fpm_m
    diag = {"ess": float(np.count_nonzero(fail) / (1.0 + last.gamma)),
            "level0_failure_share": level0_failure_share(levels, fpm_m),
            "failure_clusters": failure_clusters(last.u[fail]),
            "cluster_method": "DBSCAN in u-space, eps 1.0, min_samples 5, on the last level's distinct failures"}
    diag["poor"] = verdict(diag)
    parts = {k: (e.p, e.cov, e.ci_low, e.ci_high) for k, e in estimate_parts(levels, fpm_m).items()}
    return SubsetResult(
        p_failure=est.p, cov=est.cov, ci_low=est.ci_low, ci_high=est.ci_high,
        flights=sum(lv.flights for lv in levels), levels=len(levels),
        thresholds_m=tuple(float(lv.threshold_out) for lv in levels[:-1]), fpm_m=fpm_m,
        p0=p0, per_level=per_level, reason=levels[-1].reason,
        departed=sum(lv.departed for lv in levels), failed=sum(lv.failed for lv in levels),
        level_rows=tuple(level_rows(levels)), convergence_rows=tuple(convergence_rows(levels, fpm_m)),
        cov_uncorrelated=est.cov_uncorrelated, parts=parts, diagnostics=diag,
    )
