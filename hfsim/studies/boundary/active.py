"""Active learning of the good/poor boundary (AK-MCS, Echard, Gayton & Lemaire 2011), in batches.

:func:`learn_boundary` spends a budget of flights to learn the limit state FPI = FPM of a
campaign's population and its probability of a poor flight:

1. Round 0: a Latin hypercube (:func:`hfsim.design.unit_design`) of `initial` points (default
   ``max(10, 3 * dim)``) mapped through each factor's inverse CDF.
2. Each round: fit the surrogate (:mod:`.surrogate`: in u-space, a GP of the ok flights'
   ``asinh((FPI - FPM) / FPM)`` and, once a flight has departed, a GP classifier of departures;
   poor where either says so) on every flight so far; predict it on a fixed, seeded candidate
   pool of the population (`candidates` standard-normal points in u-space); estimate P(poor) and
   its interval (below); pick the next `batch` flights.
3. Stop when min U >= `stop_u` on the pool (every candidate's label is known with
   probability Phi(stop_u)) once both classes have been flown, or when the budget is spent.
   (The rule waits for both classes: a first design of good flights only makes a confident,
   wrong surrogate.)

Learning functions: ``"U"`` (Echard et al.), ``U = |mu| / sigma``, smallest first; ``"EFF"``
(the expected feasibility function of Bichon et al. 2008 with epsilon = 2 sigma), largest first.
With a departure model, U is the series-system rule of :meth:`Posterior.learning_u` and EFF is
that of the model which sets it.
The batch rule keeps `batch` workers busy with points that are uncertain *and* spread along the
boundary: the ``max(20 batch, 200)`` best candidates by the learning function are clustered by
k-means (weighted by Phi(-U), the probability that the candidate's sign is wrong, or by EFF) into
`batch` clusters, and each cluster's best candidate is flown. Candidates already flown are
never picked again.

The estimate is the share of the pool predicted poor (posterior means). Its interval
``[ci_low, ci_high]`` adds the surrogate's uncertainty to the pool's Monte Carlo error: the
surrogate bounds are the shares of the pool surely poor (``mu - 1.96 sigma > 0`` in either
model) and possibly poor (``mu + 1.96 sigma > 0`` in either), as in Dubourg et al. (2011) and
Schöbi et al. (2017), widened by the 95 % Wilson interval of a binomial share on the pool's
size. The bounds count every uncertain candidate at once, so they are conservative (they hold
however the candidates' errors are correlated); when the U rule holds they meet and only the
Monte Carlo error is left.

Determinism (resume): every random choice comes from child streams of `seed`
(``SeedSequence(entropy, spawn_key + (stream, round))``, without spawning, so the same
SeedSequence object gives the same study twice); the GP optimizer's restarts and k-means get
fixed integer `random_state`; timings are measured and reported but never used in a decision.
Given the same evaluator answers, the same batches are asked in the same order.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np
import pandas as pd
from scipy.stats import norm
from sklearn.cluster import KMeans

from ...design import unit_design
from ...errors import check_integer, check_number, must_be, unknown_name
from ...schema import STATUS_DEPARTED, STATUS_FAILED
from ...seeds import check_seed, child, child_state
from ..batch import Evaluator
from ..transform import FactorSpace
from .settings import LEARNING_FUNCTIONS
from .surrogate import BoundarySurrogate, Posterior, fit_surrogate

__all__ = [
    "LEARNING_FUNCTIONS",
    "BoundaryResult",
    "RoundRecord",
    "balanced_accuracy",
    "default_initial",
    "learn_boundary",
    "learning_eff",
    "learning_u",
    "probability_interval",
    "rebuild_surrogate",
    "sample_good_region",
]

log = logging.getLogger(__name__)

Z95 = 1.959963984540054
"""Two-sided 95 % standard normal quantile, for the surrogate bounds and the Wilson interval."""
SHORTLIST_PER_POINT = 20
SHORTLIST_MIN = 200
KMEANS_INIT = 4
GP_RESTARTS = 2
RESTART_EVERY = 4
"""Random restarts of the hyperparameter search in rounds 0, 4, 8, ...; other rounds start from
the previous round's values only (a restart costs ten times a warm start)."""
STREAM_DESIGN, STREAM_CANDIDATES, STREAM_GP, STREAM_KMEANS = 0, 1, 2, 3
_TINY = 1e-300


def default_initial(dim: int) -> int:
    """The size of the initial Latin hypercube: ``max(10, 3 * dim)`` flights."""
    return max(10, 3 * int(dim))


def learning_u(mu: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """U = |mu| / sigma (Echard et al. 2011): how many sigmas the sign is from changing. [1]"""
    return np.abs(mu) / np.maximum(sigma, _TINY)


def learning_eff(mu: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """Expected feasibility function (Bichon et al. 2008) at threshold 0, epsilon = 2 sigma. [target units]"""
    s = np.maximum(sigma, _TINY)
    eps = 2.0 * s
    t0, tl, th = -mu / s, (-eps - mu) / s, (eps - mu) / s
    return (
        mu * (2 * norm.cdf(t0) - norm.cdf(tl) - norm.cdf(th))
        - s * (2 * norm.pdf(t0) - norm.pdf(tl) - norm.pdf(th))
        + eps * (norm.cdf(th) - norm.cdf(tl))
    )


def _wilson(count: float, n: int, z: float = Z95) -> tuple[float, float]:
    p = count / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def probability_interval(poor: np.ndarray, sure: np.ndarray, possible: np.ndarray) -> dict[str, float]:
    """P(poor) on a pool with its 95 % interval, from per-candidate booleans.

    `poor`: predicted poor (the posterior mean); `sure` / `possible`: poor at mu - 1.96 sd / at
    mu + 1.96 sd (:meth:`Posterior.bounds`). Returns ``p_poor``, ``p_minus`` (share surely poor),
    ``p_plus`` (share possibly poor), and ``ci_low`` / ``ci_high``: the Wilson bounds of p_minus
    and p_plus on the pool's size. [1]
    """
    n = int(poor.size)
    k_minus, k_plus = int(np.count_nonzero(sure)), int(np.count_nonzero(possible))
    return {
        "p_poor": float(np.count_nonzero(poor)) / n,
        "p_minus": k_minus / n,
        "p_plus": k_plus / n,
        "ci_low": _wilson(k_minus, n)[0],
        "ci_high": _wilson(k_plus, n)[1],
    }


def balanced_accuracy(predicted_good: np.ndarray, good: np.ndarray) -> float:
    """Mean of the recall of good and of poor points (NaN for a class that is absent). [1]"""
    predicted_good = np.asarray(predicted_good, bool)
    good = np.asarray(good, bool)
    recall_good = float(np.mean(predicted_good[good])) if good.any() else math.nan
    recall_poor = float(np.mean(~predicted_good[~good])) if (~good).any() else math.nan
    return 0.5 * (recall_good + recall_poor)


def rebuild_surrogate(model: dict, runs) -> BoundarySurrogate:
    """The surrogate of a ``model.json`` dict (:meth:`BoundaryResult.model_dict`) from its training
    rows in `runs` (a runs table with run_id, the factors, fpi_m and status): same predictions."""
    return BoundarySurrogate.from_dict(model, runs)


@dataclass(frozen=True)
class RoundRecord:
    """The state of the study after the fit of one round (round 0: the initial design)."""

    round: int
    flights: int
    """Flights so far, failed ones included."""
    n_train: int
    """Flights in the fit (failed ones left out)."""
    n_poor: int
    """Poor flights so far (departed ones included)."""
    n_departed: int
    n_failed: int
    p_poor: float
    """Surrogate estimate of P(poor) on the candidate pool. [1]"""
    ci_low: float
    """Lower end of its 95 % interval (surrogate and Monte Carlo error). [1]"""
    ci_high: float
    """Upper end of its 95 % interval. [1]"""
    p_minus: float
    """Share of the pool surely poor (mu - 1.96 sigma > 0). [1]"""
    p_plus: float
    """Share of the pool possibly poor (mu + 1.96 sigma > 0). [1]"""
    min_u: float
    """Smallest U = |mu| / sigma on the pool. [1]"""
    n_uncertain: int
    """Candidates with U < stop_u."""


@dataclass(frozen=True)
class BoundaryResult:
    """What :func:`learn_boundary` learned: the surrogate, P(poor) and the history of rounds."""

    p_poor: float
    """P(poor flight) of the population, from the surrogate on the candidate pool. [1]"""
    ci_low: float
    """Lower end of the 95 % interval of P(poor) (surrogate uncertainty + pool error). [1]"""
    ci_high: float
    """Upper end of the 95 % interval. [1]"""
    flights: int
    """Flights used, failed ones included."""
    rounds: int
    """Rounds of flights, the initial design (round 0) included."""
    fpm_m: float
    """Flight performance margin. [m]"""
    stopped: str
    """Why the study stopped: ``"u"`` (min U >= stop_u) or ``"budget"``."""
    learning: str
    batch: int
    initial: int
    budget: int
    candidates: int
    """Size of the candidate pool."""
    stop_u: float
    seed_entropy: int
    seed_spawn_key: tuple[int, ...]
    history: tuple[RoundRecord, ...] = field(repr=False)
    fit_s: tuple[float, ...] = field(repr=False, compare=False)
    """Wall time of each round's GP fit (hyperparameters and rebuild). [s]"""
    select_s: tuple[float, ...] = field(repr=False, compare=False)
    """Wall time of each round's prediction on the pool, estimate and batch selection. [s]"""
    surrogate: BoundarySurrogate = field(repr=False, compare=False)

    @property
    def surrogate_s(self) -> float:
        """Total wall time of the surrogate: every fit and selection. [s]"""
        return float(sum(self.fit_s) + sum(self.select_s))

    @property
    def last(self) -> RoundRecord:
        return self.history[-1]

    def predict(self, factors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(p_good, label)`` per row of factor values (n, 6), in input order (see
        :meth:`BoundarySurrogate.predict`). [1]"""
        return self.surrogate.predict(factors)

    def contains(self, factors: np.ndarray, level: float = 0.9) -> np.ndarray:
        """True for each row (n, 6) inside the good region {p_good >= level}: use it to draw a
        validation campaign by rejection from the population."""
        level = check_number("level", level, low=0.0, high=1.0, low_open=True, high_open=True)
        p_good, _ = self.predict(factors)
        return p_good >= level

    def to_dict(self) -> dict:
        """summary.json: JSON-ready, NaN as null."""
        def clean(v):
            return None if isinstance(v, float) and not math.isfinite(v) else v

        last = self.last
        out = {
            "p_poor": self.p_poor,
            "ci_low": self.ci_low,
            "ci_high": self.ci_high,
            "ci_level": 0.95,
            "interval": "shares of the pool surely / possibly poor (mu -/+ 1.96 sigma > 0 in either "
            "model) widened by the Wilson interval of the pool's size",
            "p_minus": last.p_minus,
            "p_plus": last.p_plus,
            "flights": self.flights,
            "rounds": self.rounds,
            "fpm_m": self.fpm_m,
            "stopped": self.stopped,
            "min_u": last.min_u,
            "stop_u": self.stop_u,
            "n_poor": last.n_poor,
            "n_departed": last.n_departed,
            "n_failed": last.n_failed,
            "learning": self.learning,
            "batch": self.batch,
            "initial": self.initial,
            "budget": self.budget,
            "candidates": self.candidates,
            "fit_s": float(sum(self.fit_s)),
            "select_s": float(sum(self.select_s)),
        }
        return {k: clean(v) for k, v in out.items()}

    def to_frame(self):
        """The history, one row per round, with its fit and selection wall times [s]."""
        frame = pd.DataFrame([asdict(r) for r in self.history])
        frame["fit_s"] = list(self.fit_s)
        frame["select_s"] = list(self.select_s)
        return frame

    def model_dict(self) -> dict:
        """model.json: the surrogate's training run ids, kernel, hyperparameters and target
        transform, with the study's candidate settings; rebuilt by :func:`rebuild_surrogate`."""
        out = self.surrogate.to_dict()
        out["study"] = {
            "method": "AK-MCS in batches (k-means over the best candidates)",
            "learning": self.learning,
            "batch": self.batch,
            "initial": self.initial,
            "initial_design": "lhs",
            "stop_u": self.stop_u,
            "candidates": {
                "n": self.candidates,
                "distribution": "independent standard normals in u-space (the population)",
                "seed_entropy": str(self.seed_entropy),
                "seed_spawn_key": [*self.seed_spawn_key, STREAM_CANDIDATES],
            },
        }
        return out


def sample_good_region(
    result: BoundaryResult,
    n: int,
    *,
    level: float = 0.9,
    seed: int | np.random.SeedSequence = 0,
    max_draws: int | None = None,
) -> np.ndarray:
    """`n` factor vectors (n, 6) of the study's population inside its good region
    {p_good >= `level`}, by rejection: a validation campaign's design.

    Draws come from the population in batches until `n` are inside, at most `max_draws`
    (default ``max(10**6, 1000 n)``); too small a region is a one-line `ConfigError`.
    Deterministic given `seed`.
    """
    n = check_integer("n", n, minimum=1)
    level = check_number("level", level, low=0.0, high=1.0, low_open=True, high_open=True)
    cap = max(10**6, 1000 * n) if max_draws is None else check_integer("max_draws", max_draws, minimum=1)
    space = result.surrogate.space
    rng = np.random.default_rng(seed)
    kept, drawn, inside_count, acceptance = [], 0, 0, 1.0
    while inside_count < n:
        if drawn >= cap:
            raise must_be(f"the good region at p_good >= {level:g}", f"large enough to sample {n} runs in {cap} draws",
                          f"{inside_count} inside of {drawn} draws")
        size = int(min(cap - drawn, max(1000, math.ceil(1.2 * (n - inside_count) / max(acceptance, 1e-6)))))
        x = space.sample(size, rng)
        inside = result.contains(x, level)
        drawn += size
        inside_count += int(inside.sum())
        kept.append(x[inside])
        acceptance = max(inside_count / drawn, 1.0 / drawn)
    log.info("sampled %d runs in the good region (p_good >= %g): %d draws, acceptance %.3g",
             n, level, drawn, inside_count / drawn)
    return np.concatenate(kept)[:n]


def check_arguments(space, fpm_m, budget, batch, initial, candidates, learning, stop_u, seed):
    if not isinstance(space, FactorSpace):
        raise must_be("space", "a FactorSpace", type(space).__name__)
    if space.dim < 1:
        raise must_be("space", "a population with at least one random factor", space.dim)
    fpm_m = check_number("fpm_m", fpm_m, low=0.0, low_open=True, unit="m")
    batch = check_integer("batch", batch, minimum=1)
    if initial is None:
        initial = default_initial(space.dim)
    initial = check_integer("initial", initial, minimum=2)
    budget = check_integer("budget", budget, minimum=1)
    if budget < initial:
        raise must_be("budget", f">= the initial design ({initial} flights)", budget)
    candidates = check_integer("candidates", candidates, minimum=100)
    if not isinstance(learning, str) or learning not in LEARNING_FUNCTIONS:
        raise unknown_name("learning function", str(learning), LEARNING_FUNCTIONS)
    stop_u = check_number("stop_u", stop_u, low=0.0, low_open=True)
    seq = check_seed("seed", seed)
    return fpm_m, budget, batch, initial, candidates, stop_u, seq


def _scores(post: Posterior, learning: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(composite U, selection score: smaller is better, k-means weight) per candidate."""
    u_values, which = post.learning_u()
    if learning == "U":
        return u_values, u_values, norm.cdf(-u_values)
    eff = learning_eff(post.mu_fpi, post.sd_fpi)
    if post.mu_dep is not None:
        eff = np.where(which == 1, learning_eff(post.mu_dep, post.sd_dep), eff)
    return u_values, -eff, np.maximum(eff, 0.0)


def _select_batch(u_pool, score, weight, available, size, random_state) -> np.ndarray:
    """Indices into the pool of the next `size` flights (see the module docstring)."""
    idx = np.flatnonzero(available)
    m = min(idx.size, max(SHORTLIST_PER_POINT * size, SHORTLIST_MIN))
    order = np.lexsort((idx, score[idx]))[:m]  # best first, ties by pool index
    short = idx[order]
    if m <= size:
        return short
    km = KMeans(n_clusters=size, n_init=KMEANS_INIT, random_state=random_state)
    labels = km.fit(u_pool[short], sample_weight=weight[short] + 1e-12).labels_
    picks = []
    for c in range(size):
        members = np.flatnonzero(labels == c)
        if members.size:  # the first member is the cluster's best: the shortlist is sorted
            picks.append(int(short[members[0]]))
    if len(picks) < size:  # an empty cluster (duplicate points): fill with the next best
        taken = set(picks)
        picks.extend([int(i) for i in short if int(i) not in taken][: size - len(picks)])
    return np.asarray(picks, dtype=np.int64)


def learn_boundary(
    evaluate: Evaluator,
    space: FactorSpace,
    fpm_m: float,
    *,
    budget: int,
    batch: int = 8,
    initial: int | None = None,
    candidates: int = 100_000,
    learning: str = "U",
    stop_u: float = 2.0,
    seed: int | np.random.SeedSequence = 0,
) -> BoundaryResult:
    """Learn the boundary {FPI = FPM} of a population by active learning (AK-MCS in batches).

    Parameters
    ----------
    evaluate
        Flies (or computes) a batch: an :class:`hfsim.studies.batch.Evaluator`. Each call gets the
        study column ``round`` (0 for the initial design).
    space
        The campaign's population as a :class:`FactorSpace`; candidates are drawn from it.
    fpm_m
        Flight performance margin: a flight is good when ok and FPI <= FPM. [m]
    budget
        Most flights to use, the initial design included (>= `initial`).
    batch
        Flights per round after the initial design (the last round may be smaller).
    initial
        Size of the initial Latin hypercube; default ``max(10, 3 * space.dim)``.
    candidates
        Size of the candidate pool (>= 1e5 for a summary's P(poor)).
    learning
        ``"U"`` or ``"EFF"``.
    stop_u
        Stop when every candidate has U >= stop_u (and both classes have been flown). [1]
    seed
        Master seed (int or SeedSequence) of the design, the pool, the optimizer and k-means.
    """

    fpm_m, budget, batch, initial, candidates, stop_u, seq = check_arguments(
        space, fpm_m, budget, batch, initial, candidates, learning, stop_u, seed
    )
    d = space.dim
    u_pool = np.random.default_rng(child(seq, STREAM_CANDIDATES)).standard_normal((candidates, d))
    available = np.ones(candidates, dtype=bool)

    run_ids: list[np.ndarray] = []
    factors: list[np.ndarray] = []
    fpi: list[np.ndarray] = []
    status: list[np.ndarray] = []

    def fly(x: np.ndarray, rnd: int) -> None:
        out = evaluate(x, columns={"round": np.full(len(x), rnd, dtype=np.int64)})
        if len(out) != len(x):
            raise RuntimeError(f"the evaluator returned {len(out)} rows for a batch of {len(x)}")
        run_ids.append(np.asarray(out.run_id, dtype=np.int64))
        factors.append(np.asarray(x, float))
        fpi.append(np.asarray(out.fpi_m, float))
        status.append(np.asarray(out.status).astype(str))

    u0 = norm.ppf(unit_design("lhs", initial, d, child_state(seq, STREAM_DESIGN)))
    fly(space.to_factors(u0), 0)

    history: list[RoundRecord] = []
    fit_times: list[float] = []
    select_times: list[float] = []
    surrogate: BoundarySurrogate | None = None
    rnd = 0
    while True:
        ids_all, x_all = np.concatenate(run_ids), np.concatenate(factors)
        fpi_all, status_all = np.concatenate(fpi), np.concatenate(status)
        flights = int(ids_all.size)
        t0 = time.perf_counter()
        surrogate = fit_surrogate(
            space, fpm_m, ids_all, x_all, fpi_all, status_all,
            start=surrogate, random_state=child_state(seq, STREAM_GP, rnd),
            restarts=GP_RESTARTS if rnd % RESTART_EVERY == 0 else 0,
        )
        t1 = time.perf_counter()
        post = surrogate.posterior_u(u_pool)
        est = probability_interval(post.poor, *post.bounds(Z95))
        u_values, score, weight = _scores(post, learning)
        record = RoundRecord(
            rnd, flights, surrogate.n_train, surrogate.n_poor,
            int(np.count_nonzero(status_all == STATUS_DEPARTED)), int(np.count_nonzero(status_all == STATUS_FAILED)),
            est["p_poor"], est["ci_low"], est["ci_high"], est["p_minus"], est["p_plus"],
            float(u_values.min()), int(np.count_nonzero(u_values < stop_u)),
        )
        both_classes = 0 < surrogate.n_poor < surrogate.n_train
        left = budget - flights
        if record.min_u >= stop_u and both_classes:
            stopped = "u"
        elif left <= 0 or not available.any():
            stopped = "budget"
        else:
            stopped = ""
            picks = _select_batch(
                u_pool, score, weight, available, min(batch, left, int(available.sum())),
                child_state(seq, STREAM_KMEANS, rnd),
            )
            available[picks] = False
        t2 = time.perf_counter()
        history.append(record)
        fit_times.append(t1 - t0)
        select_times.append(t2 - t1)
        log.info(
            "round %d: %d flights, P(poor) %.4f [%.4f, %.4f], min U %.3g",
            rnd, flights, record.p_poor, record.ci_low, record.ci_high, record.min_u,
        )
        if stopped:
            break
        rnd += 1
        fly(space.to_factors(u_pool[picks]), rnd)

    last = history[-1]
    return BoundaryResult(
        last.p_poor, last.ci_low, last.ci_high, last.flights, rnd + 1, fpm_m, stopped, learning,
        batch, initial, budget, candidates, stop_u, int(seq.entropy), tuple(int(k) for k in seq.spawn_key),
        tuple(history), tuple(fit_times), tuple(select_times), surrogate,
    )
