"""AK-SYS: one Gaussian process per failure mode, learned where the union of the modes is unsure.

The question is ``P(y > 1)`` with ``y`` the margin score (:mod:`hfsim.analysis.margin`): a flight
fails when any of its terms (the FPI over the FPM, a load factor, alpha, attitude, airspeed or
altitude against its envelope limit) passes 1, or it departs without a margin. AK subset models
the FPI alone with one GP and cannot see a departure island whose FPI says nothing (issue 24:
0.26x the truth with CoV 0.07). Here every term is its own mode with its own GP
(:class:`hfsim.gp.GaussianProcess`, Matern 5/2), and the system fails on the union of the
modes' failure domains (AK-MCS, Echard 2011, per mode; the system learning function of
Bichon 2011 and AK-SYS, Yun 2018).

**Targets.** Mode ``k``'s GP is fitted in u-space to ``z_k = asinh(term_k - 1)`` (failure
``z_k > 0``, nearly linear near the limit, logarithmic in the tail; as in AK subset). A term that
is NaN (the FPI of a departed flight) is missing for that mode; an infinite one, and the FPI
term of a departure without margin (``y = +inf`` with no term above 1), is capped as the worst
seen, at least ``asinh(1)``. A failed run is left out of every mode.

**Population.** Subset simulation (:func:`.levels.run_levels`) on the system's surrogate
``zeta(u) = max_k mu_k(u)`` (failure ``zeta > 0``), ``dep(u)``: some departure mode (any but the
FPI) has ``mu_k > 0``, which splits the estimate into ``p_departure`` and
``p_poor_no_departure`` (:func:`.levels.estimate_parts`). While learning, each round runs the
levels on :data:`LEARN_PER_LEVEL` samples per level from the same seed (common random numbers);
the reported estimate is one last run of `per_level` samples per level on the final surrogate.

**System learning function.** With the modes' GPs independent, a sample classified safe is
wrong with probability ``1 - prod_k Phi(-mu_k / sd_k)``, one classified failed with
``prod_k Phi(-mu_k / sd_k)``. Weighted by the probability mass the sample stands for (as in AK
subset: the final level's samples and those each earlier level left behind), this is the
expected misclassified mass ``E``; ``cov_surrogate = E / P`` is added to the sampling CoV in
quadrature. The reported ``cov_surrogate`` is the last learning run's: the same surrogate as the
final run, its share measured on :data:`LEARN_PER_LEVEL` samples per level (measuring it again on
the final run's 40 000 per level took half of a study's time on the island problem, for the same
quantity; the estimate itself is the final run's). Each candidate's critical mode is the one most likely to fail (largest
``mu_k / sd_k``); a batch's points are shared between the modes in proportion to their mass and
picked per mode by AK subset's greedy rule (:func:`.ak_subset.pick_batch`).

**Exploration quota.** A mode with no failure among its flights may be confidently wrong where
nothing was flown: far from its flights a stationary GP returns to its prior mean, with a prior
sd fitted to the few, safe targets it has (on the island problem, 14 flights gave the departure
mode a prior sd of 0.2 about a mean 5 sd below its limit: no point looked likely to fail, and
seed 1 of three missed the island, 0.50 of the answer). So while a mode has no failure, one point
per round (within :data:`EXPLORE_SHARE` of the batch, at least one point, for
:data:`EXPLORE_MAX` points at most) goes where its upper bound ``mu + 2 sd`` is largest, among
the level-0 samples (the plain Monte Carlo population) and their directions at the radius of the
current estimate, ``Phi^-1(1 - P)``: a mode that holds a share of ``P`` fails somewhere within
that radius, where a Monte Carlo sample of a few thousand points never looks. Each such flight
follows the mode's trend outwards. The study does not stop while a mode still explores.
A mode whose every target is far below its limit
(``max z + 4 prior sd < 0``: a term such as ``nz_max`` of a gentle task) is inactive: it is not
predicted and no flight is spent on it, until a flight brings it near its limit.

**Bounded GP cost.** Each mode's GP is trained on at most :data:`MAX_TRAIN` flights (the initial
design and those nearest its limit, ``|z_k|`` smallest; the prior mean stays the mean of all its
targets). Hyperparameters are fitted by maximum likelihood in rounds 1 and 2 and every
:data:`~.ak_subset.GP_FULL_EVERY`-th; the other rounds keep the last ones
(:meth:`GaussianProcess.fixed`, no optimizer). The fits and the surrogate runs are timed apart
from the flights (``fit_time_s``, ``select_time_s``); no time enters a decision.

Each round's flights are one batch of the evaluator (study columns ``round``, ``mode``: the index
in ``modes`` of the mode a point was flown for, -1 for the initial design), and the method is
deterministic given its flights, so a resumed study asks for the same batches.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.special import ndtr, ndtri
from threadpoolctl import threadpool_limits

from ...analysis.margin import margin_score
from ...errors import must_be
from ...files import json_safe
from ...gp import GaussianProcess
from ...seeds import check_seed, child
from ..batch import Evaluator
from ..transform import FactorSpace
from .ak_subset import (
    DEPARTED_MIN_Z,
    AKSubsetResult,
    GP_FULL_EVERY,
    GP_RANDOM_STATE,
    GP_RESTARTS,
    combined_estimate,
    pick_batch,
    ak_settings,
    unsquash,
)
from .diagnostics import failure_clusters, verdict
from .levels import draw_population, estimate, estimate_parts, level0_failure_share, run_levels
from .subset import level_rows, parts_dict, region_test

__all__ = ["EXPLORE_MAX", "EXPLORE_SHARE", "LEARN_PER_LEVEL", "MAX_TRAIN", "AKSysResult", "ak_sys"]

log = logging.getLogger(__name__)

LEARN_PER_LEVEL = 4000
"""Surrogate samples per level of the learning rounds' runs (the final run has `per_level`)."""
MAX_TRAIN = 400
"""Flights in one mode's GP at most."""
EXPLORE_SHARE = 0.2
"""Share of a batch (at least one point) for the modes with no failure seen."""
EXPLORE_MAX = 8
"""Exploration flights of a mode with no failure seen, at most."""
EXPLORE_MIN_RADIUS_P = 1e-9
"""The exploration shell's radius is that of the estimate, or of this probability when none is
seen (``Phi^-1(1 - 1e-9)``, 6.0)."""
INACTIVE_SD = 4.0
FPI_MODE = "fpi"


@dataclass(frozen=True)
class AKSysResult(AKSubsetResult):
    """The estimate of ``P(margin score > 1)`` by AK-SYS: AK subset's fields (`cov_surrogate`: the
    union's expected misclassified probability over the estimate; `converged`: it reached the
    tolerance, and no mode was still exploring, before the budget ran out), and per mode."""

    modes: tuple[str, ...] = ()
    """The failure modes (margin terms), in the order of the ``mode`` column."""
    mode_rows: tuple[Mapping[str, object], ...] = field(default=(), repr=False)
    """Per mode: flights picked for it, exploration flights, training size, failures seen,
    whether active, length scales (the first row: the initial design)."""
    parts: Mapping[str, tuple[float, float, float, float]] = field(default_factory=dict)
    diagnostics: Mapping[str, object] = field(default_factory=dict)
    method: str = "ak-sys"

    @property
    def evaluations_per_mode(self) -> dict[str, int]:
        """Flights picked for each mode (``initial``: the initial design)."""
        return {r["mode"]: int(r["flights"]) for r in self.mode_rows}

    def to_dict(self) -> dict:
        """The summary (summary.json): NaN as null."""
        out = super().to_dict()
        out.pop("length_scales")
        return json_safe({**out, **parts_dict(self.parts),
                          "diagnostics": dict(self.diagnostics), "evaluations_per_mode": self.evaluations_per_mode,
                          "modes_table": [dict(r) for r in self.mode_rows]})


def mode_targets(out, envelope: Mapping[str, float], fpm_m: float) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Each mode's GP target ``z = asinh(term - 1)`` of an evaluated batch (NaN: missing for the
    mode; inf: capped later), and which rows failed (a program error: left out). [1]"""
    runs = {"fpi_m": out.fpi_m, "status": out.status, **(out.extremes or {})}
    score = margin_score(runs, envelope, fpm_m)
    failed = np.isnan(score.y)
    z = {k: np.arcsinh(np.asarray(v, float) - 1.0) for k, v in score.terms.items()}
    # a departure without margin: no term above 1; its FPI (none) is the worst seen
    no_margin = (score.y == math.inf) & ~np.any(np.vstack(list(score.terms.values())) > 1.0, axis=0)
    z[FPI_MODE] = np.where(no_margin, math.inf, z[FPI_MODE])
    for v in z.values():
        v[failed] = np.nan
    return z, failed


def _capped(z: np.ndarray) -> np.ndarray:
    finite = np.isfinite(z)
    cap = max(DEPARTED_MIN_Z, float(z[finite].max()) if finite.any() else DEPARTED_MIN_Z)
    return np.where(z == math.inf, cap, z)


@dataclass
class _Mode:
    name: str
    gp: GaussianProcess | None = None
    active: bool = False
    picked: int = 0
    explored: int = 0
    failures: int = 0
    train: int = 0


def _fit_mode(mode: _Mode, u: np.ndarray, z: np.ndarray, n_initial: int, full: bool) -> None:
    """Refit (or rebuild) one mode's GP on its flights (see the module's bounded cost)."""
    have = ~np.isnan(z)
    z = _capped(z)
    mode.failures = int(np.count_nonzero(z[have] > 0))
    idx = np.flatnonzero(have)
    if idx.size < 2:
        mode.gp, mode.active, mode.train = None, False, int(idx.size)
        return
    mean = float(z[idx].mean())
    if idx.size > MAX_TRAIN:
        first = idx[idx < n_initial]
        rest = idx[idx >= n_initial]
        rest = rest[np.argsort(np.abs(z[rest]), kind="stable")[: max(MAX_TRAIN - first.size, 0)]]
        idx = np.sort(np.concatenate([first, rest]))
    mode.train = int(idx.size)
    if full or mode.gp is None:
        mode.gp = GaussianProcess.fitted("regression", u[idx], z[idx], start=mode.gp, random_state=GP_RANDOM_STATE,
                                         restarts=GP_RESTARTS, mean=mean)
    else:
        g = mode.gp
        mode.gp = GaussianProcess.fixed("regression", u[idx], z[idx], g.constant, g.length_scale, g.noise,
                                        mean=mean)
    mode.active = bool(z[idx].max() + INACTIVE_SD * mode.gp.prior_sd >= 0.0)


def ak_sys(evaluate: Evaluator, space: FactorSpace, fpm_m: float, envelope: Mapping[str, float], *,
           inside: Callable[[np.ndarray], np.ndarray] | None = None, seed: int | np.random.SeedSequence = 0,
           **settings) -> AKSysResult:
    """Estimate ``P(margin score > 1)`` with one GP per failure mode (see the module).

    `evaluate`, `space`, `fpm_m` [m], `inside`, `seed` and the `settings` (``p0``, ``per_level``:
    surrogate samples per level of the final run, ``n_initial``, ``batch_size``,
    ``max_flights``, ``surrogate_cov``, ``max_levels``) are those of
    :func:`~hfsim.studies.reliability.ak_subset.ak_subset`, checked alike
    (:func:`~hfsim.studies.reliability.ak_subset.ak_settings`); `envelope` is the aircraft's
    ``[envelope]`` table, the limits of the margin terms.
    """
    checked = ak_settings(evaluate, space, fpm_m, inside=inside, initial_limit=LEARN_PER_LEVEL, **settings)
    if not isinstance(envelope, Mapping):
        raise must_be("envelope", "a mapping of envelope limits", type(envelope).__name__)
    with threadpool_limits(limits=1, user_api="blas"):  # as AK subset: the same bits on any machine
        return _Run(evaluate, space, dict(envelope), checked, inside, seed).run()


class _Run:
    def __init__(self, evaluate, space, envelope, checked: dict, inside, seed):
        self.evaluate, self.space, self.envelope = evaluate, space, envelope
        for name in ("fpm_m", "p0", "per_level", "n_initial", "batch_size", "max_flights", "surrogate_cov",
                     "max_levels", "spread"):
            setattr(self, name, checked[name])
        ss = check_seed("seed", seed)
        self.inside_u = region_test(space, inside)
        self.pop_seed, self.chain_seed = child(ss, 0), child(ss, 1)
        self.u: list[np.ndarray] = []
        self.z: dict[str, list[np.ndarray]] = {}
        self.modes: dict[str, _Mode] = {}
        self.counts = {"flights": 0, "departed": 0, "failed": 0}
        self.fit_time = self.select_time = 0.0

    # --- flights and fits -------------------------------------------------------------------
    def fly(self, u: np.ndarray, round_: int, mode_index: np.ndarray) -> None:
        n = len(u)
        cols = {"round": np.full(n, round_, dtype=np.int64), "mode": np.asarray(mode_index, dtype=np.int64)}
        out = self.evaluate(self.space.to_factors(u), cols)
        if len(out) != n:
            raise must_be("evaluate", f"an Evaluated of {n} rows", len(out))
        z, failed = mode_targets(out, self.envelope, self.fpm_m)
        if not self.modes:
            self.modes = {k: _Mode(k) for k in z}
            self.z = {k: [] for k in z}
        for k in self.modes:
            self.z[k].append(z[k])
        self.u.append(u)
        self.counts["flights"] += n
        self.counts["departed"] += int(np.count_nonzero(np.asarray(out.departed, bool)))
        self.counts["failed"] += int(np.count_nonzero(failed))

    def fit(self, round_: int) -> None:
        t0 = time.perf_counter()
        u = np.concatenate(self.u)
        full = round_ <= 2 or round_ % GP_FULL_EVERY == 0
        for k, mode in self.modes.items():
            _fit_mode(mode, u, np.concatenate(self.z[k]), self.n_initial, full)
        if not any(m.gp is not None for m in self.modes.values()):
            raise must_be("evaluate", "able to fly at least 2 points of the initial design", 0)
        self.fit_time += time.perf_counter() - t0

    def active(self) -> list[_Mode]:
        live = [m for m in self.modes.values() if m.active]
        return live or [m for m in self.modes.values() if m.gp is not None][:1]

    # --- the surrogate ----------------------------------------------------------------------
    def levels(self, per_level: int):
        modes = self.active()

        def respond(u, *_):
            mus = np.vstack([m.gp.latent_mean(u) for m in modes])
            dep = np.array([m.name != FPI_MODE for m in modes])
            zeta = mus.max(axis=0)
            return zeta, (mus[dep] > 0).any(axis=0) if dep.any() else np.zeros(len(u), bool)

        u0 = draw_population(per_level, self.space.dim, np.random.default_rng(self.pop_seed), self.inside_u)
        return run_levels(respond, u0, limit=0.0, p0=self.p0, per_level=per_level, max_levels=self.max_levels,
                          chain_seed=self.chain_seed, inside_u=self.inside_u, spread=self.spread)

    def candidates(self, levels, prune_mass: float) -> tuple[dict, float]:
        """Each sample's misclassified mass by the system learning function (see the module);
        samples whose bound (with the largest prior sd) is tiny are not predicted, their bounds
        summing to at most `prune_mass` added to the total."""
        modes = self.active()
        us, zs, ws, prior = [], [], [], 1.0
        for lv in levels:
            zeta = lv.y.ravel()
            keep = np.ones(zeta.size, bool) if lv.final else zeta <= lv.threshold_out
            us.append(lv.u.reshape(-1, lv.u.shape[-1])[keep])
            zs.append(zeta[keep])
            ws.append(np.full(int(keep.sum()), prior / lv.n))
            prior *= lv.p
        u, zeta, w = np.concatenate(us), np.concatenate(zs), np.concatenate(ws)
        sd_max = max(m.gp.prior_sd for m in modes)
        bound = w * ndtr(-np.abs(zeta) / sd_max) * np.where(zeta > 0, 1.0, len(modes))
        order = np.argsort(bound, kind="stable")
        pruned = order[: int(np.searchsorted(np.cumsum(bound[order]), prune_mass, side="right"))]
        live = np.ones(bound.size, bool)
        live[pruned] = False
        mu = np.empty((len(modes), int(live.sum())))
        sd = np.empty_like(mu)
        for i, m in enumerate(modes):
            mu[i], sd[i] = m.gp.latent(u[live])
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(sd > 0, mu / sd, np.where(mu > 0, np.inf, -np.inf))
        all_safe = np.prod(ndtr(-ratio), axis=0)
        wrong = np.where(zeta[live] > 0, all_safe, 1.0 - all_safe)
        share = w[live] * wrong
        cand = {"u": u[live], "weight": w[live], "share": share, "critical": np.argmax(ratio, axis=0),
                "mu": mu, "sd": sd}
        return cand, float(share.sum() + bound[pruned].sum())

    def explore(self, levels, p_ref: float, room: int) -> list[tuple[np.ndarray, int]]:
        """For each active mode with no failure seen and fewer than :data:`EXPLORE_MAX`
        exploration flights, the candidate of the largest upper bound ``mu + 2 sd`` (see the
        module): the level-0 samples, and their directions at the radius ``Phi^-1(1 - p_ref)``."""
        names = list(self.modes)
        unseen = [i for i, m in enumerate(self.modes.values())
                  if m.failures == 0 and m.active and m.explored < EXPLORE_MAX]
        if not unseen or room <= 0:
            return []
        u0 = levels[0].u.reshape(-1, levels[0].u.shape[-1])
        radius = float(ndtri(1.0 - min(max(p_ref, EXPLORE_MIN_RADIUS_P), 0.5)))
        norm = np.sqrt(np.einsum("ij,ij->i", u0, u0))
        shell = u0 * (radius / np.where(norm > 0, norm, 1.0))[:, None]
        if self.inside_u is not None:
            shell = shell[np.asarray(self.inside_u(shell), dtype=bool)]
        u0 = np.concatenate([u0, shell])
        picks = []
        for i in unseen:
            mu, sd = self.modes[names[i]].gp.latent(u0)
            upper = mu + 2.0 * sd
            j = int(np.argmax(upper))
            picks.append((float(upper[j]), u0[j], i))
        picks.sort(key=lambda t: -t[0])
        return [(u, i) for _, u, i in picks[:room]]

    def pick(self, cand: dict, size: int, train_u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The batch's system points: shared between the critical modes by their mass."""
        modes = self.active()
        names = list(self.modes)
        mass = np.array([cand["share"][cand["critical"] == i].sum() for i in range(len(modes))])
        if size <= 0 or mass.sum() <= 0:
            return np.zeros((0, train_u.shape[1])), np.zeros(0, np.int64)
        raw = size * mass / mass.sum()
        slots = np.floor(raw).astype(int)
        for i in np.argsort(-(raw - slots), kind="stable")[: size - int(slots.sum())]:
            slots[i] += 1
        us, idx = [], []
        for i, m in enumerate(modes):
            sel = np.flatnonzero(cand["critical"] == i)
            if slots[i] == 0 or sel.size == 0:
                continue
            sub = {"u": cand["u"][sel], "mu": cand["mu"][i, sel], "weight": cand["weight"][sel],
                   "share": cand["share"][sel]}
            got = pick_batch(m.gp, sub, int(slots[i]), train_u)
            us.append(sub["u"][got])
            idx.append(np.full(got.size, names.index(m.name), dtype=np.int64))
        if not us:
            return np.zeros((0, train_u.shape[1])), np.zeros(0, np.int64)
        return np.concatenate(us), np.concatenate(idx)

    # --- the loop ---------------------------------------------------------------------------
    def run(self) -> AKSysResult:
        u0 = draw_population(self.n_initial, self.space.dim, np.random.default_rng(child(self.pop_seed, 1)),
                             self.inside_u)
        self.fly(u0, 0, np.full(self.n_initial, -1))
        rows: list[dict] = []
        round_ = 0
        learn = min(self.per_level, LEARN_PER_LEVEL)
        while True:
            round_ += 1
            self.fit(round_)
            t1 = time.perf_counter()
            levels = self.levels(learn)
            est, cov_sur, cand = self.assess(levels)
            room = self.max_flights - self.counts["flights"]
            quota = max(1, round(EXPLORE_SHARE * min(self.batch_size, max(room, 0))))
            explore = self.explore(levels, est.p, min(quota, room))
            converged = cov_sur <= self.surrogate_cov and not explore
            rows.append(self.row(round_, est, cov_sur, len(levels), len(explore)))
            log.info("ak-sys round %d: %d flights, p = %.4g, cov surrogate %.3f, %d exploring",
                     round_, self.counts["flights"], est.p, cov_sur, len(explore))
            if converged or room <= 0:
                self.select_time += time.perf_counter() - t1
                break
            train_u = np.concatenate(self.u)
            su, si = self.pick(cand, min(self.batch_size, room) - len(explore), train_u)
            eu = np.array([u for u, _ in explore]).reshape(-1, self.space.dim)
            ei = np.array([i for _, i in explore], dtype=np.int64)
            batch_u, batch_i = np.concatenate([su, eu]), np.concatenate([si, ei])
            if len(batch_u):  # never the same point twice in a batch
                _, first = np.unique(batch_u, axis=0, return_index=True)
                keep = np.sort(first)
                batch_u, batch_i = batch_u[keep], batch_i[keep]
            self.select_time += time.perf_counter() - t1
            if len(batch_u) == 0:
                break
            names = list(self.modes)
            for i in batch_i:
                self.modes[names[i]].picked += 1
            for _, i in explore:
                self.modes[names[i]].explored += 1
            self.fly(batch_u, round_, batch_i)
        return self.result(round_, rows, converged, levels, cov_sur)

    def assess(self, levels):
        sampling = estimate(levels)
        ref = sampling.p if sampling.p > 0 else 0.0
        cand, mass = self.candidates(levels, 0.01 * self.surrogate_cov * ref)
        cov_sur = mass / sampling.p if sampling.p > 0 else (math.inf if mass > 0 else 0.0)
        return combined_estimate(sampling, cov_sur), cov_sur, cand

    def row(self, round_, est, cov_sur, n_levels, n_explore) -> dict:
        return {"round": round_, "flights": self.counts["flights"], "p_failure": est.p, "cov": est.cov,
                "ci_low": est.ci_low, "ci_high": est.ci_high, "cov_surrogate": cov_sur, "levels": n_levels,
                "exploring": n_explore, "active_modes": ",".join(m.name for m in self.active())}

    def result(self, round_, rows, converged, learned, cov_sur) -> AKSysResult:
        """The reported estimate: the final surrogate's subset run on `per_level` samples per level
        (the last learning run itself when it had as many), with the last learning run's
        `cov_sur` (the same surrogate's misclassified share: see the module)."""
        t0 = time.perf_counter()
        levels = learned if self.per_level <= LEARN_PER_LEVEL else self.levels(self.per_level)
        sampling = estimate(levels)
        est = combined_estimate(sampling, cov_sur)
        self.select_time += time.perf_counter() - t0
        parts = {}
        for name, e in estimate_parts(levels, 0.0).items():
            sur = cov_sur * est.p / e.p if e.p > 0 else cov_sur  # all misclassified mass on this part
            c = combined_estimate(e, sur)
            parts[name] = (c.p, c.cov, c.ci_low, c.ci_high)
        last = levels[-1]
        fail = last.y > 0
        diag = {"ess": float(np.count_nonzero(fail) / (1.0 + last.gamma)),
                "level0_failure_share": level0_failure_share(levels, 0.0),
                "failure_clusters": failure_clusters(last.u[fail]),
                "cluster_method": "DBSCAN in u-space, eps 1.0, min_samples 5, on the surrogate's last-level failures"}
        diag["poor"] = verdict(diag)
        if not converged:
            diag["poor"].append("the flight budget was spent before the surrogates converged")
        initial = {"mode": "initial", "flights": self.n_initial, "explored": 0, "training": None, "failures": None,
                   "active": None, "length_scales": None}
        mode_rows = (initial,) + tuple(
            {"mode": m.name, "flights": m.picked, "explored": m.explored, "training": m.train, "failures": m.failures,
             "active": m.active, "length_scales": list(m.gp.length_scale) if m.gp is not None else None}
            for m in self.modes.values())
        table = level_rows(levels, to_m=lambda z: float(unsquash(z, self.fpm_m)))
        for r in table:
            r["surrogate_samples"] = r.pop("flights")
            for key in ("outside", "departed", "failed"):
                r.pop(key, None)
        return AKSysResult(
            p_failure=est.p, cov=est.cov, ci_low=est.ci_low, ci_high=est.ci_high, flights=self.counts["flights"],
            levels=len(levels), thresholds_m=tuple(float(unsquash(lv.threshold_out, self.fpm_m)) for lv in levels[:-1]),
            fpm_m=self.fpm_m, p0=self.p0, per_level=self.per_level, reason=last.reason,
            departed=self.counts["departed"], failed=self.counts["failed"], cov_sampling=sampling.cov,
            cov_surrogate=cov_sur, converged=converged, rounds=round_, fit_time_s=self.fit_time,
            select_time_s=self.select_time, modes=tuple(self.modes), mode_rows=mode_rows, level_rows=tuple(table),
            convergence_rows=tuple(rows), parts=parts, diagnostics=diag)
