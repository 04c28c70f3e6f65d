"""Global sensitivity indices of the FPI: Sobol', Morris, and four methods that work on any sample.

Every estimator is SALib's (1.6); this module prepares the output vector, calls SALib, gives every
index an interval, and returns a :class:`GsaResult` whose :meth:`~GsaResult.to_frame` is the
table written to ``indices.csv`` (:data:`INDICES_COLUMNS`: ``factor``, ``method``, ``index``,
``value``, ``conf_low``, ``conf_high``). Intervals are at `confidence` (default 95 %) and always
hold ``conf_low <= value <= conf_high``:

==========  ===================  ===================================================================
method      indices (main)       interval
==========  ===================  ===================================================================
sobol       S1, **ST**, S2       SALib: value +- z * std of a bootstrap over base points (Saltelli
                                 et al. 2010 estimators; S2 with ``second_order``)
morris      **mu_star**, sigma,  mu_star: SALib's bootstrap of the elementary effects, value +-
            mu                   z * std, cut at 0 below (mu_star >= 0). sigma, mu: bootstrap over
                                 trajectories, bias-shifted percentile interval (below)
delta       **delta**, S1        SALib (Plischke et al. 2013, bias-reduced, ``delta_raw``: the
                                 sample as drawn): value +- z * std of its bootstrap
pawn        **pawn_median**,     SALib gives none: bootstrap over runs (SALib's slices and KS
            pawn_max             distances, 10 slices, recomputed in one pass per resample and
                                 checked against SALib's), bias-shifted percentile interval (below)
rbd-fast    **S1**               SALib (Tissot & Prieur 2012 bias correction): value +- z * std of
                                 its bootstrap
hdmr        S1, **ST**, S2       SALib ``enhanced_hdmr`` (order 2): mean over its bootstrap
                                 subsamples +- z * std
==========  ===================  ===================================================================

The bias-shifted percentile interval (:func:`_bootstrap_interval`) is the percentile interval of
the resamples moved by the bootstrap's estimate of the bias, ``mean(resamples) - estimate``, and
widened to contain the estimate where it still does not. PAWN and delta have a positive floor: an
inert factor scores about ``0.87 sqrt(1/m - 1/n)`` in PAWN (slices of m of n runs: 0.08 at 1000
runs), and delta about as much, not 0; so read them as a ranking (the inert factor last), not
against 0. The first-order variance-based indices of an inert factor are 0 within their
intervals (HDMR's ST of an inert factor is not: it adds the small positive fits of
its pair terms, about 0.01 at 1000 runs).

**Rankings** (:meth:`GsaResult.ranking`, the last line of every summary, ``ranking`` in
indices.json): the factors by the main index with bootstrap rank intervals and ties, by the KDE
ranking's own code (:func:`hfsim.analysis.kde_ranking.rank_intervals`). Each factor's index gets
`RANKING_BOOTSTRAP` replicates from its interval (a two-piece normal: median the value, the
``(1-c)/2`` and ``(1+c)/2`` quantiles conf_low and conf_high), the factors independently; factors
whose rank intervals overlap are tied, and :meth:`GsaResult.ranking_line` says ``not resolved``
when every factor is in one tie group. Measured on null data (200 runs): PAWN and RBD-FAST read
``unresolved`` in 60 of 60 datasets (seeds 1000..1059); delta's SALib interval is too narrow at 200
runs (null deltas spread 0.02 to 0.17 with half-widths near 0.04) and read partly ordered in 2 of
10 (seeds 0..9).

Minimum sample sizes (checked, one-line errors): a Sobol' base sample of 64 (a power of two;
:data:`~hfsim.studies.gsa.designs.SOBOL_MIN_N`), 10 Morris trajectories, and for the given-data
methods :data:`MIN_RUNS` usable runs: delta 100 (its bins hold >= 10 runs), PAWN 100 (10 slices of
>= 10), RBD-FAST 100, HDMR 300 (SALib's floor). These are floors, not targets: the intervals say
whether a sample was enough (SALib's maintainers aim at a half-width near 10 % of the index).

**Departed runs** (FPI NaN: the flight left its envelope, the worst outcome) are kept, never
dropped: departures happen where the factors that matter are extreme, so dropping them conditions
the sample on "did not depart" and shrinks exactly the effects the study looks for (and breaks the
block structure of a Sobol' or Morris design). Rule ``departed="cap"`` (default) gives a departed
run the largest FPI flown among the ok runs of the same sample, the smallest value that still
ranks it with the worst: the moment-independent indices (delta, PAWN) depend on the FPI only
through its ranks (exactly for PAWN's Kolmogorov-Smirnov distances, in theory for delta, whose
KDE estimate moves a little), so any value above the worst gives them the same answer; the
variance-based ones (Sobol', RBD-FAST, HDMR, Morris) get the least variance a departure can add. Rule ``"rank"`` replaces every FPI by its
rank in (0, 1] (departures tied above every flight): the variance-based indices are then those of
the FPI's CDF value, insensitive to a heavy tail of the RMSE. With no departures, ``"cap"`` is the
FPI as flown (the known-answer tests need that).

**Failed runs** (a program error, no flight) are left out and counted: in a Sobol' design the
whole block of its base point (the ``D + 2`` rows the estimators use together), in a Morris design
its whole trajectory, so the estimators see fewer, complete blocks; in the given-data methods the
run alone. A run whose status is ``ok`` but whose FPI is not finite is counted as failed.

**Given data** means a draw of the population with independent factors: a Monte Carlo, LHS or
Sobol' *campaign*. A Saltelli or Morris design flown as a dataset is not one (its rows share
coordinates by construction, and Morris's sit on a grid): analyse it with :func:`sobol_indices` or
:func:`morris_indices`.

SALib's delta, PAWN and HDMR seed numpy's *global* generator and SALib's delta changes the
warnings module's filters; each call here restores both, runs with one BLAS thread (scipy's KDE
solves are 10x slower with OpenBLAS threads on a busy machine) and logs SALib's warnings at debug
level.
"""

from __future__ import annotations

import logging
import math
import warnings
from collections.abc import Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from SALib.analyze import (
    delta as salib_delta,
    enhanced_hdmr,
    morris as salib_morris,
    pawn as salib_pawn,
    rbd_fast as salib_rbd,
    sobol as salib_sobol,
)
from scipy.stats import norm, rankdata

from ... import files
from ...analysis.kde_ranking import rank_intervals
from ...dataset import Dataset, dataset_error
from ...errors import check_integer, check_number, must_be, unknown_name
from ...factors import FACTORS, FACTOR_NAMES
from ...files import INDICES_CSV, write_failed, write_json_atomic, write_text_atomic
from ...plots import save
from ...schema import STATUSES, STATUS_DEPARTED, STATUS_FAILED, STATUS_OK
from .designs import GsaDesign, child_seed
from .plots import plot_indices
from .settings import DEPARTED_RULES, FROM_DATA_METHODS
from .units import index_unit

__all__ = [
    "METHODS",
    "FROM_DATA_METHODS",
    "MAIN_INDEX",
    "MIN_RUNS",
    "DEFAULT_RESAMPLES",
    "DEPARTED_RULES",
    "INDICES_COLUMNS",
    "RANKING_COLUMNS",
    "INDICES_CSV",
    "INDICES_FIGURE",
    "INDICES_JSON",
    "GsaResult",
    "design_indices",
    "sobol_indices",
    "morris_indices",
    "from_data_indices",
    "write_indices",
    "index_unit",
]

log = logging.getLogger(__name__)

METHODS = ("sobol", "morris", "delta", "pawn", "rbd-fast", "hdmr")
MAIN_INDEX = {"sobol": "ST", "morris": "mu_star", "delta": "delta", "pawn": "pawn_median",
              "rbd-fast": "S1", "hdmr": "ST"}
"""The index each method ranks factors by (:meth:`GsaResult.top`)."""
MIN_RUNS = {"delta": 100, "pawn": 100, "rbd-fast": 100, "hdmr": 300}
"""Fewest usable (ok or departed) runs for each given-data method."""
DEFAULT_RESAMPLES = {"delta": 50, "pawn": 100, "rbd-fast": 100, "hdmr": 20, "sobol": 100, "morris": 1000}
"""Bootstrap size of each method when `n_resamples` is not given: delta costs one KDE per bin per
resample (50 give the std behind its interval to about 10 %), HDMR refits its expansion on each
subsample (20 is SALib's default); sobol resamples base points, morris trajectories."""
INDICES_COLUMNS = ["factor", "method", "index", "value", "conf_low", "conf_high"]
"""The columns of ``indices.csv``, in order."""
INDICES_FIGURE = files.INDICES_PNG
INDICES_JSON = files.INDICES_JSON
PAWN_SLICES = 10
RBD_FAST_HARMONICS = 10
HDMR_MAX_ORDER = 2
RANKING_COLUMNS = ["rank", "factor", "index", "value", "conf_low", "conf_high", "rank_low", "rank_high",
                   "tied_with", "tie_group"]
"""The columns of :meth:`GsaResult.ranking` (``ranking`` in indices.json)."""
RANKING_BOOTSTRAP = 2000
_RANKING_STREAM = 0x72616E6B
"""Second entropy word of the rank intervals' replicates (ASCII 'rank')."""
INTERACTION_SEPARATOR = ":"
"""Second-order rows name their pair ``a:b`` in the ``factor`` column."""

# --- the result -----------------------------------------------------------------------------------


def _json_float(x) -> float | None:
    return None if x is None or not math.isfinite(float(x)) else float(x)


@dataclass(frozen=True, eq=False)
class GsaResult:
    """Sensitivity indices of one method, with their intervals."""

    method: str
    main_index: str
    """The index :meth:`top` ranks by (ST, mu_star, delta, pawn_median, S1)."""
    factors: tuple[str, ...]
    """The factors analysed (the SALib problem's variables), canonical order."""
    rows: tuple[Mapping[str, object], ...] = field(repr=False)
    """One mapping per row of indices.csv."""
    confidence: float
    n_runs: int
    """Runs the estimators used (ok and departed)."""
    n_ok: int
    """Ok runs among those used."""
    n_departed: int
    """Departed runs among those used."""
    n_failed: int
    """Failed runs (given data: and runs with a non-finite factor value)."""
    n_left_out: int
    """Runs left out: the failed ones and, in a design, the rest of their blocks."""
    departed: str
    """The rule for departed runs: ``cap`` or ``rank``."""
    departed_fpi_m: float | None
    """The FPI given to departed runs under ``cap`` (the largest ok FPI). [m]"""
    settings: Mapping[str, object] = field(default_factory=dict)

    def to_frame(self):
        """The rows of indices.csv: factor, method, index, value, conf_low, conf_high."""
        return pd.DataFrame(list(self.rows), columns=INDICES_COLUMNS)

    def values(self, index: str | None = None) -> dict[str, float]:
        """Factor -> value of `index` (default the main index), single factors only."""
        index = index or self.main_index
        return {r["factor"]: float(r["value"]) for r in self.rows
                if r["index"] == index and r["factor"] in self.factors}

    @property
    def ranked_factors(self) -> tuple[str, ...]:
        """Factors by the main index, largest first (ties in canonical order)."""
        vals = self.values()
        return tuple(sorted(self.factors, key=lambda f: -vals.get(f, -math.inf)))

    def top(self, n: int) -> tuple[str, ...]:
        """The `n` factors with the largest main index."""
        return self.ranked_factors[: check_integer("n", n, minimum=0)]

    def ranking(self, *, n_bootstrap: int = RANKING_BOOTSTRAP, seed: int = 0):
        """The factors ranked by the main index, with bootstrap rank intervals and ties: a frame
        of :data:`RANKING_COLUMNS`, largest first (see the module doc, "Rankings").

        Each factor's index gets `n_bootstrap` replicates drawn from its own interval (a two-piece
        normal whose ``(1-c)/2`` and ``(1+c)/2`` quantiles are conf_low and conf_high, its median the
        value), independently per factor; the ranks, rank intervals and tie groups are then those of
        :func:`hfsim.analysis.kde_ranking.rank_intervals`, the KDE ranking's. Deterministic given
        `seed`.
        """

        n_bootstrap = check_integer("n_bootstrap", n_bootstrap, minimum=100)
        main = {r["factor"]: r for r in self.rows if r["index"] == self.main_index and r["factor"] in self.factors}
        names = [f for f in self.factors if f in main]
        value = np.array([float(main[f]["value"]) for f in names])
        low = np.array([float(main[f]["conf_low"]) for f in names])
        high = np.array([float(main[f]["conf_high"]) for f in names])
        q = float(norm.ppf(0.5 + self.confidence / 2))
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), _RANKING_STREAM]))
        z = rng.standard_normal((len(names), n_bootstrap))
        replicates = value[:, None] + np.where(z < 0, (value - low)[:, None], (high - value)[:, None]) * z / q
        ranked = rank_intervals(names, value, replicates, self.confidence)
        order = ranked["order"]
        return pd.DataFrame({
            "rank": ranked["rank"], "factor": ranked["factor"], "index": self.main_index, "value": value[order],
            "conf_low": low[order], "conf_high": high[order], "rank_low": ranked["rank_low"],
            "rank_high": ranked["rank_high"], "tied_with": ranked["tied_with"], "tie_group": ranked["tie_group"],
        }, columns=RANKING_COLUMNS)

    def ranking_resolution(self, ranking=None) -> str:
        """``resolved`` (no two factors tied), ``partly`` (some tie groups), ``top unresolved`` (the
        first place is shared) or ``unresolved`` (every factor tied with the rest)."""
        table = self.ranking() if ranking is None else ranking
        groups = table["tie_group"].to_numpy()
        if len(groups) < 2 or groups.max() == len(groups):
            return "resolved"
        if groups.max() == 1:
            return "unresolved"
        return "top unresolved" if (groups == 1).sum() > 1 else "partly"

    def ranking_line(self, ranking=None) -> str:
        """One line that says the order and whether the data resolve it (ties as ``=``)."""
        table = self.ranking() if ranking is None else ranking
        state = self.ranking_resolution(table)
        symbol = {f: (FACTORS[f].symbol if f in FACTORS else f) for f in table["factor"]}
        c = round(100 * self.confidence)
        if state == "unresolved":
            ranks = ", ".join(f"{symbol[r.factor]} {r.rank_low}-{r.rank_high}" for r in table.itertuples())
            return (f"ranking by {self.main_index} not resolved: all {len(table)} factors are tied (their {c} % "
                    f"bootstrap rank intervals chain: {ranks}; {self.main_index} {table['value'].min():.3g} to "
                    f"{table['value'].max():.3g}), so the data do not say which factor matters most")
        groups = [" = ".join(symbol[f] for f in table["factor"][table["tie_group"] == g])
                  for g in sorted(set(table["tie_group"]))]
        note = {"resolved": "resolved", "partly": "resolved except where '=' (tied)",
                "top unresolved": "the first place is not resolved ('=': tied)"}[state]
        return f"ranking by {self.main_index} ({c} % bootstrap rank intervals): {' > '.join(groups)}; {note}"

    def to_dict(self) -> dict:
        """Plain JSON-ready data (NaN as null)."""
        ranking = self.ranking()
        return {
            "method": self.method,
            "main_index": self.main_index,
            "factors": list(self.factors),
            "ranked_factors": list(self.ranked_factors),
            "confidence": self.confidence,
            "n_runs": self.n_runs,
            "n_ok": self.n_ok,
            "n_departed": self.n_departed,
            "n_failed": self.n_failed,
            "n_left_out": self.n_left_out,
            "departed": self.departed,
            "departed_fpi_m": _json_float(self.departed_fpi_m),
            "settings": dict(self.settings),
            "indices": [
                {k: (_json_float(v) if k in ("value", "conf_low", "conf_high") else v) for k, v in r.items()}
                for r in self.rows
            ],
            "ranking_resolution": self.ranking_resolution(ranking),
            "ranking_summary": self.ranking_line(ranking),
            "ranking": [{k: (v.item() if hasattr(v, "item") else v) for k, v in row.items()}
                        for row in ranking.to_dict("records")],
        }


def _row(method: str, factor: str, index: str, value, low, high) -> dict:
    value, low, high = float(value), float(low), float(high)
    if not (math.isfinite(value) and math.isfinite(low) and math.isfinite(high)):
        raise dataset_error(f"{method} {index} of {factor}",
                            "a finite estimate and interval (too few or too uniform runs)", value)
    return {"factor": factor, "method": method, "index": index, "value": value,
            "conf_low": min(low, value), "conf_high": max(high, value)}


def _symmetric(method, factor, index, value, conf, *, floor: float | None = None) -> dict:
    low = value - abs(conf)
    if floor is not None:
        low = max(low, floor)
    return _row(method, factor, index, value, low, value + abs(conf))


def _bootstrap_interval(boot: np.ndarray, value: float, confidence: float) -> tuple[float, float]:
    """Percentile interval of the resamples, shifted by their bias ``mean(boot) - value``
    (Efron & Tibshirani 1993, ch. 10), then widened to contain `value` if it still does not.

    The shift matters for PAWN: a Kolmogorov-Smirnov distance of a resample (ties and all) is
    larger than the sample's on average, so the plain percentile interval sits above the estimate.
    """
    boot = np.asarray(boot, float)
    boot = boot[np.isfinite(boot)]
    if boot.size < 2:
        return (math.nan, math.nan)
    tail = 100.0 * (1.0 - confidence) / 2.0
    low, high = np.percentile(boot, [tail, 100.0 - tail])
    bias = float(boot.mean()) - float(value)
    return min(float(low) - bias, value), max(float(high) - bias, value)


# --- checks and the output vector --------------------------------------------------------------


def _check_common(departed: object, confidence: object, n_resamples: object, *, minimum_resamples: int = 10):
    if departed not in DEPARTED_RULES:
        raise unknown_name("departed rule", str(departed), DEPARTED_RULES)
    confidence = check_number("confidence", confidence, low=0.5, high=1.0, high_open=True)
    n_resamples = check_integer("n_resamples", n_resamples, minimum=minimum_resamples)
    return confidence, n_resamples


@dataclass(frozen=True)
class _Output:
    y: np.ndarray
    """The output per row (NaN where failed)."""
    failed: np.ndarray
    ok: np.ndarray
    departed: np.ndarray
    cap: float | None


def _statuses(fpi: np.ndarray, status, field_name: str) -> np.ndarray:
    if status is None:
        return np.where(np.isfinite(fpi), STATUS_OK, STATUS_DEPARTED).astype(object)
    s = np.asarray(status, dtype=object).reshape(-1)
    if s.shape != fpi.shape:
        raise must_be(field_name, f"an array of length {fpi.size} (one status per row)", s.shape)
    s = np.where([v is None or (isinstance(v, float) and math.isnan(v)) for v in s], STATUS_FAILED, s)
    unknown = sorted({str(v) for v in s} - set(STATUSES))
    if unknown:
        raise unknown_name("status", unknown[0], STATUSES)
    return s


def _output(fpi_m, status, departed: str, *, where: str, status_field: str = "status") -> _Output:
    fpi = np.asarray(fpi_m, dtype=float).reshape(-1)
    s = _statuses(fpi, status, status_field)
    finite = np.isfinite(fpi)
    is_departed = s == STATUS_DEPARTED
    failed = (s == STATUS_FAILED) | ((s == STATUS_OK) & ~finite)
    ok = (s == STATUS_OK) & finite
    if ok.sum() < 2:
        raise dataset_error(f"ok runs in {where}", "at least 2 (flights with an FPI)", int(ok.sum()))
    cap = float(fpi[ok].max())
    y = np.full(fpi.size, np.nan)
    if departed == "cap":
        y[ok] = fpi[ok]
        y[is_departed] = cap
    else:
        keyed = np.where(is_departed, np.inf, fpi)
        used = ~failed
        y[used] = rankdata(keyed[used], method="average") / used.sum()
    used = ~failed
    if np.ptp(y[used]) <= 0:
        raise dataset_error(f"fpi_m in {where}", "varying across the runs (no index of a constant)", float(y[used][0]))
    return _Output(y, failed, ok, is_departed & used, cap if departed == "cap" else None)


def _int_seed(seed, stream: int) -> int:
    """A positive int for SALib functions that only take one (they test ``if seed:``)."""
    return int(child_seed(seed, stream).generate_state(1, np.uint32)[0]) % (2**31 - 2) + 1


@contextmanager
def _salib():
    """Call SALib without letting it change numpy's global generator or the warnings module."""
    state = np.random.get_state()
    formatwarning = warnings.formatwarning
    try:
        # optional: scikit-learn brings threadpoolctl
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - scikit-learn brings threadpoolctl
        threadpool_limits = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            if threadpool_limits is None:  # pragma: no cover
                yield
            else:
                with threadpool_limits(limits=1):
                    yield
        finally:
            np.random.set_state(state)
            warnings.formatwarning = formatwarning
    for w in caught:
        log.debug("SALib: %s", w.message)


# --- design-based methods ---------------------------------------------------------------------


def _check_design(design: object, method: str) -> GsaDesign:
    if not isinstance(design, GsaDesign):
        raise must_be("design", "a GsaDesign", type(design).__name__)
    if design.method != method:
        raise must_be("design", f"a {method} design", f"a {design.method} design")
    return design


def _design_output(design: GsaDesign, fpi_m, status, departed: str):
    fpi = np.asarray(fpi_m, dtype=float).reshape(-1)
    if fpi.size != design.n_runs:
        raise must_be("fpi_m", f"an array of {design.n_runs} values (one per design row, in order)", fpi.size)
    out = _output(fpi, status, departed, where=f"the {design.method} design")
    blocks = design.columns()["design_block"]
    bad = np.unique(blocks[out.failed])
    keep = ~np.isin(blocks, bad)
    n_left = design.n_blocks - bad.size
    if n_left < 2:
        raise dataset_error(f"complete blocks of the {design.method} design",
                            "at least 2 (too many failed runs)", n_left)
    if bad.size:
        log.info("%s: %d failed runs; %d of %d blocks left out", design.method, int(out.failed.sum()),
                 bad.size, design.n_blocks)
    return out, keep


def _result(method, factors, rows, confidence, out: _Output, keep, departed, settings) -> GsaResult:
    n_runs = int(keep.sum())
    return GsaResult(
        method=method,
        main_index=MAIN_INDEX[method],
        factors=tuple(factors),
        rows=tuple(rows),
        confidence=float(confidence),
        n_runs=n_runs,
        n_ok=int((out.ok & keep).sum()),
        n_departed=int((out.departed & keep).sum()),
        n_failed=int(out.failed.sum()),
        n_left_out=int(keep.size - n_runs),
        departed=departed,
        departed_fpi_m=out.cap,
        settings=dict(settings),
    )


def design_indices(
    design: GsaDesign,
    fpi_m,
    *,
    seed: int | np.random.SeedSequence,
    status=None,
    departed: str = "cap",
    confidence: float = 0.95,
    n_resamples: int | None = None,
) -> GsaResult:
    """The indices of the FPI over a design of :func:`sobol_design` or :func:`morris_design`
    (:func:`sobol_indices`, :func:`morris_indices` by its method).

    `fpi_m` [m] has one value per design row, in design-row order; `status` (the same length,
    ``ok``/``departed``/``failed``) says which rows departed or failed; without it a NaN FPI is a
    departed run. A block of the design with a failed run is left out. `n_resamples` (default
    :data:`DEFAULT_RESAMPLES` of the method) sizes the intervals' bootstrap at `confidence`.
    """
    if not isinstance(design, GsaDesign) or design.method not in _DESIGN_ANALYSES:
        design = _check_design(design, "sobol or morris")
    method = design.method
    n_resamples = DEFAULT_RESAMPLES[method] if n_resamples is None else n_resamples
    confidence, n_resamples = _check_common(departed, confidence, n_resamples)
    out, keep = _design_output(design, fpi_m, status, departed)
    rows, settings = _DESIGN_ANALYSES[method](design, out, keep, seed, confidence, n_resamples)
    return _result(method, design.names, rows, confidence, out, keep, departed, settings)


def sobol_indices(design: GsaDesign, fpi_m, **options) -> GsaResult:
    """First-order (S1) and total (ST) Sobol' indices of the FPI over a :func:`sobol_design`
    (`options` those of :func:`design_indices`: `seed`, `status`, `departed`, `confidence`,
    `n_resamples`, default 100). S2 rows (factor ``a:b``) come with a second-order design.
    Intervals: SALib's bootstrap over base points (`n_resamples`), value +- z * std at `confidence`; being a normal
    approximation, each interval misses its index about 1 - `confidence` of the time.
    """
    return design_indices(_check_design(design, "sobol"), fpi_m, **options)


def morris_indices(design: GsaDesign, fpi_m, **options) -> GsaResult:
    """Morris screening indices mu_star, sigma and mu of the FPI over a :func:`morris_design`.

    Elementary effects are per unit of probability of each factor [m] (see
    :mod:`hfsim.studies.gsa.designs`): SALib's effects, which are per unit of its level grid, are
    multiplied by ``levels / (levels - 1)``, the grid step over the probability step. `options` as
    for :func:`design_indices` (`n_resamples` default 1000). Intervals: mu_star from SALib's
    bootstrap of the effects (value +- z * std, not below 0); sigma and mu from a
    percentile bootstrap over trajectories (`n_resamples`), widened to contain the estimate.
    """
    return design_indices(_check_design(design, "morris"), fpi_m, **options)


def _sobol_rows(design: GsaDesign, out: _Output, keep, seed, confidence: float, n_resamples: int):
    second = bool(design.settings["second_order"])

    with _salib():
        si = salib_sobol.analyze(design.problem, out.y[keep], calc_second_order=second,
                                 num_resamples=n_resamples, conf_level=confidence, seed=_int_seed(seed, 10))
    rows = []
    for index in ("S1", "ST"):
        for j, name in enumerate(design.names):
            rows.append(_symmetric("sobol", name, index, si[index][j], si[f"{index}_conf"][j]))
    if second:
        for j, a in enumerate(design.names):
            for k in range(j + 1, design.dim):
                b = design.names[k]
                rows.append(_symmetric("sobol", f"{a}{INTERACTION_SEPARATOR}{b}", "S2",
                                       si["S2"][j, k], si["S2_conf"][j, k]))
    settings = {"n": design.settings["n"], "n_used": int(keep.sum() // design.block_size),
                "second_order": second, "n_resamples": n_resamples}
    return rows, settings


def _morris_rows(design: GsaDesign, out: _Output, keep, seed, confidence: float, n_resamples: int):
    levels = int(design.settings["levels"])
    scale = levels / (levels - 1.0)
    x, y = design.unit[keep], out.y[keep]
    size = design.block_size
    n_traj = len(y) // size

    with _salib():
        si = salib_morris.analyze(design.problem, x, y, num_resamples=n_resamples, conf_level=confidence,
                                  num_levels=levels, seed=_int_seed(seed, 12))
    effects = _elementary_effects(x.reshape(n_traj, size, -1), y.reshape(n_traj, size))
    mine = {"mu_star": np.abs(effects).mean(axis=0), "mu": effects.mean(axis=0), "sigma": effects.std(axis=0, ddof=1)}
    for key, value in mine.items():
        if not np.allclose(value, scale * np.asarray(si[key], float), rtol=1e-9, atol=1e-12):
            raise RuntimeError(f"Morris elementary effects disagree with SALib's {key}")  # pragma: no cover
    rng = np.random.default_rng(child_seed(seed, 11))
    pick = rng.integers(0, n_traj, (n_resamples, n_traj))
    boot = {"mu": effects[pick].mean(axis=1), "sigma": effects[pick].std(axis=1, ddof=1)}
    rows = []
    for j, name in enumerate(design.names):
        rows.append(_symmetric("morris", name, "mu_star", scale * si["mu_star"][j],
                               scale * si["mu_star_conf"][j], floor=0.0))
    for index in ("sigma", "mu"):
        for j, name in enumerate(design.names):
            low, high = _bootstrap_interval(boot[index][:, j], float(si[index][j]) * scale, confidence)
            rows.append(_row("morris", name, index, scale * float(si[index][j]), low, high))
    settings = {"trajectories": design.settings["trajectories"], "n_used": n_traj, "levels": levels,
                "effect_unit": "m per unit probability", "n_resamples": n_resamples}
    return rows, settings


_DESIGN_ANALYSES = {"sobol": _sobol_rows, "morris": _morris_rows}


def _elementary_effects(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Elementary effects (trajectories, D) per unit probability from trajectories x (r, D+1, D)
    of probabilities and outputs y (r, D+1): ``(y_k - y_{k-1}) / (q_k - q_{k-1})`` for the one
    factor that moves at step k. SALib returns only their statistics; these feed the bootstrap
    over trajectories, and their mean, mean |.| and std are checked against SALib's on each call."""
    dx = np.diff(x, axis=1)  # (r, D, D): step k changes one factor
    dy = np.diff(y, axis=1)  # (r, D)
    moved = np.argmax(np.abs(dx), axis=2)  # (r, D): the factor of each step
    step = np.take_along_axis(dx, moved[..., None], axis=2)[..., 0]
    effects = np.empty(moved.shape)
    np.put_along_axis(effects, moved, dy / step, axis=1)
    return effects


# --- given-data methods --------------------------------------------------------------------------


def _runs_table(runs):

    if isinstance(runs, Dataset):
        runs = runs.runs
    if not isinstance(runs, pd.DataFrame):
        raise must_be("runs", "a runs table (pandas DataFrame) or a Dataset", type(runs).__name__)
    missing = [c for c in ("fpi_m", "status") if c not in runs.columns]
    if missing:
        raise dataset_error("runs table", "with columns fpi_m and status", f"missing {missing}")
    return runs


def _given_factors(runs, usable: np.ndarray, factors) -> tuple[str, ...]:
    present = [n for n in FACTOR_NAMES if n in runs.columns]
    if factors is None:
        names = []
        for n in present:
            v = runs[n].to_numpy(float)[usable]
            v = v[np.isfinite(v)]
            if v.size and np.ptp(v) > 0:
                names.append(n)
        if not names:
            raise dataset_error("runs table", "with at least 1 varying factor column", "none")
        return tuple(names)
    if isinstance(factors, str) or not isinstance(factors, Sequence):
        raise must_be("factors", "a list of factor names", factors)
    for n in factors:
        if n not in FACTOR_NAMES:
            raise unknown_name("factor", str(n), FACTOR_NAMES)
        if n not in present:
            raise dataset_error(f"factor {n!r}", "a column of the runs table", "missing")
    if not factors:
        raise must_be("factors", "a non-empty list of factor names", list(factors))
    return tuple(n for n in FACTOR_NAMES if n in factors)


def from_data_indices(
    runs,
    method: str,
    *,
    seed: int | np.random.SeedSequence,
    factors: Sequence[str] | None = None,
    departed: str = "cap",
    confidence: float = 0.95,
    n_resamples: int | None = None,
) -> GsaResult:
    """Sensitivity indices from an existing sample: ``delta``, ``pawn``, ``rbd-fast`` or ``hdmr``.

    `runs` is a runs table (``load_dataset(dir).runs``, ``synthetic_runs(...)``: the factor
    columns, ``fpi_m`` [m], ``status``) or a Dataset; `factors` defaults to the factor columns
    that vary among the usable runs. The sample must be a draw of the population (as a Monte
    Carlo, LHS or Sobol' campaign is) with independent factors. Failed runs are left out,
    departed ones enter by the rule `departed` (module docstring). `n_resamples` is the bootstrap
    size (default :data:`DEFAULT_RESAMPLES`; HDMR: its bootstrap subsamples, at most 100). Needs
    :data:`MIN_RUNS` usable runs.

    Cost, 6 factors, one core (measured at 2000 runs, default resamples): delta 13 s (0.25 s per
    resample: SALib fits a KDE per bin and computes its balanced and step variants too), PAWN
    1.2 s, HDMR 1.6 s, RBD-FAST 0.6 s; at 500 runs delta 3 s, the others under 1.1 s.
    """
    if method not in FROM_DATA_METHODS:
        raise unknown_name("given-data method", str(method), FROM_DATA_METHODS)
    if n_resamples is None:
        n_resamples = DEFAULT_RESAMPLES[method]
    confidence, n_resamples = _check_common(departed, confidence, n_resamples)
    if method == "hdmr" and n_resamples > 100:
        raise must_be("n_resamples", "an integer <= 100 for hdmr (SALib's bootstrap limit)", n_resamples)
    table = _runs_table(runs)
    status = table["status"].to_numpy(object)
    fpi = table["fpi_m"].to_numpy(float)
    base = _statuses(fpi, status, "runs.status")
    names = _given_factors(table, base != STATUS_FAILED, factors)
    x_all = table[list(names)].to_numpy(float)
    bad_x = ~np.isfinite(x_all).all(axis=1)
    status_used = np.where(bad_x, STATUS_FAILED, base)
    out = _output(fpi, status_used, departed, where="the runs table")
    keep = ~out.failed
    n_usable = int(keep.sum())
    if n_usable < MIN_RUNS[method]:
        raise dataset_error(f"usable runs for {method}", f"at least {MIN_RUNS[method]}", n_usable)
    if method == "hdmr" and len(names) < 2:
        raise dataset_error("factors for hdmr", "at least 2 varying factors", len(names))
    x, y = x_all[keep], out.y[keep]
    problem = {"num_vars": len(names), "names": list(names),
               "bounds": [[float(c.min()), float(c.max())] for c in x.T]}
    rows = _GIVEN_DATA[method](problem, x, y, seed=seed, confidence=confidence, n_resamples=n_resamples)
    settings = {"n_resamples": n_resamples}
    if method == "pawn":
        settings["slices"] = PAWN_SLICES
    if method == "rbd-fast":
        settings["harmonics"] = RBD_FAST_HARMONICS
    if method == "hdmr":
        settings["max_order"] = HDMR_MAX_ORDER
    return _result(method, names, rows, confidence, out, keep, departed, settings)


def _fresh(problem: dict) -> dict:
    return {k: (list(v) if isinstance(v, list) else v) for k, v in problem.items()}


def _delta(problem, x, y, *, seed, confidence, n_resamples) -> list[dict]:
    with _salib():
        si = salib_delta.analyze(_fresh(problem), x, y, num_resamples=n_resamples, conf_level=confidence,
                                 seed=_int_seed(seed, 20), method="all")
    rows = []
    for j, name in enumerate(problem["names"]):
        rows.append(_symmetric("delta", name, "delta", si["delta_raw"][j], si["delta_raw_conf"][j]))
    for j, name in enumerate(problem["names"]):
        rows.append(_symmetric("delta", name, "S1", si["S1"][j], si["S1_conf"][j]))
    return rows


def _pawn_ks(x: np.ndarray, y: np.ndarray, slices: int) -> np.ndarray:
    """Kolmogorov-Smirnov distances (slices, factors) between the FPI of each slice of a factor
    and all the FPI, as SALib's PAWN slices them (``nanquantile`` edges, ``lo <= x < hi``; NaN for
    an empty slice). SALib calls ``scipy.stats.ks_2samp`` per slice, 2 ms of overhead each; this
    gives the same statistics in one pass over the sorted FPI, for the bootstrap (checked against
    SALib's on every call). Both ECDFs are right-continuous steps at the FPI values, so the
    largest gap is at the last run of a group of equal FPI values."""
    order = np.argsort(y, kind="stable")
    ys = y[order]
    n = y.size
    last = np.r_[ys[1:] != ys[:-1], True]
    cdf_all = (np.arange(1, n + 1) / n)[last]
    edges_at = np.arange(0, 1 + 1.0 / slices, 1.0 / slices)
    out = np.full((slices, x.shape[1]), np.nan)
    for j in range(x.shape[1]):
        xj = x[order, j]
        edges = np.nanquantile(x[:, j], edges_at)
        label = np.searchsorted(edges, xj, side="right") - 1  # the s with edges[s] <= x < edges[s+1]
        for s in range(slices):
            member = label == s
            size = int(member.sum())
            if size:
                out[s, j] = np.abs(np.cumsum(member)[last] / size - cdf_all).max()
    return out


def _pawn(problem, x, y, *, seed, confidence, n_resamples) -> list[dict]:
    with _salib():
        si = salib_pawn.analyze(_fresh(problem), x, y, S=PAWN_SLICES, seed=_int_seed(seed, 22))
    ks = _pawn_ks(x, y, PAWN_SLICES)
    for key, mine in (("median", np.nanmedian(ks, axis=0)), ("maximum", np.nanmax(ks, axis=0))):
        if not np.allclose(mine, np.asarray(si[key], float), rtol=1e-9, atol=1e-12):
            raise RuntimeError(f"PAWN statistics disagree with SALib's {key}")  # pragma: no cover
    rng = np.random.default_rng(child_seed(seed, 21))
    n = len(y)
    boot = {"median": np.empty((n_resamples, x.shape[1])), "maximum": np.empty((n_resamples, x.shape[1]))}
    for b in range(n_resamples):
        pick = rng.integers(0, n, n)
        ks = _pawn_ks(x[pick], y[pick], PAWN_SLICES)
        boot["median"][b] = np.nanmedian(ks, axis=0)
        boot["maximum"][b] = np.nanmax(ks, axis=0)
    rows = []
    for key, index in (("median", "pawn_median"), ("maximum", "pawn_max")):
        for j, name in enumerate(problem["names"]):
            low, high = _bootstrap_interval(boot[key][:, j], float(si[key][j]), confidence)
            rows.append(_row("pawn", name, index, si[key][j], low, high))
    return rows


def _rbd_fast(problem, x, y, *, seed, confidence, n_resamples) -> list[dict]:
    with _salib():
        si = salib_rbd.analyze(_fresh(problem), x, y, M=RBD_FAST_HARMONICS, num_resamples=n_resamples,
                               conf_level=confidence, seed=np.random.default_rng(child_seed(seed, 23)))
    return [_symmetric("rbd-fast", name, "S1", si["S1"][j], si["S1_conf"][j])
            for j, name in enumerate(problem["names"])]


def _hdmr(problem, x, y, *, seed, confidence, n_resamples) -> list[dict]:
    d = len(problem["names"])
    with _salib():
        si = enhanced_hdmr.analyze(_fresh(problem), x, y, max_order=HDMR_MAX_ORDER, bootstrap=n_resamples,
                                   alpha=confidence, seed=_int_seed(seed, 24))
    terms = list(si["Term"])
    rows = []
    for j, name in enumerate(problem["names"]):
        rows.append(_symmetric("hdmr", name, "S1", si["S"][j], si["S_conf"][j]))
    for j, name in enumerate(problem["names"]):
        rows.append(_symmetric("hdmr", name, "ST", si["ST"][j], si["ST_conf"][j]))
    for t in range(d, len(terms)):
        pair = str(terms[t]).split("/")
        if len(pair) == 2:
            rows.append(_symmetric("hdmr", INTERACTION_SEPARATOR.join(pair), "S2", si["S"][t], si["S_conf"][t]))
    return rows


_GIVEN_DATA = {"delta": _delta, "pawn": _pawn, "rbd-fast": _rbd_fast, "hdmr": _hdmr}


# --- output ----------------------------------------------------------------------------------------


def write_indices(result: GsaResult, out_dir: str | Path) -> dict[str, Path]:
    """Write ``indices.csv``, ``indices.json`` (:meth:`GsaResult.to_dict`) and the bar chart
    ``indices.png`` into `out_dir` (created); return their paths by kind."""
    if not isinstance(result, GsaResult):
        raise must_be("result", "a GsaResult", type(result).__name__)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_failed(out, exc) from None
    paths = {"csv": out / INDICES_CSV, "json": out / INDICES_JSON, "figure": out / INDICES_FIGURE}
    write_text_atomic(result.to_frame().to_csv(index=False), paths["csv"])
    write_json_atomic(result.to_dict(), paths["json"])
    try:
        save(plot_indices(result), paths["figure"])
    except OSError as exc:
        raise write_failed(paths["figure"], exc) from None
    return paths
