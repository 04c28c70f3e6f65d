"""Rank the factors by how far apart their good-run and poor-run densities are (Fig 4).

Method, for each factor:

* **Grid and binning.** The runs are binned to the nearest node of an equally spaced grid
  spanning the pooled sample padded by 4 bandwidths, cut at the bounds of the factor's support
  (a Rayleigh factor starts at its shift); 8 nodes per bandwidth, between `MIN_GRID_POINTS` and
  `GRID_POINTS` nodes. Every later step works on the integer bin counts, so its cost does not
  grow with the number of runs (a million runs are as fast as a thousand). Above
  `STREAM_ABOVE_RUNS` usable runs the counts are made by reading the dataset folder a row group
  at a time (`_stream_bins`): the same grid and counts, with one row group in memory.
* **Bandwidth.** Silverman's rule of thumb, per class:
  ``h = 0.9 * min(sd, IQR / 1.349) * n ** (-1/5)`` (Silverman 1986, Eq 3.31), recomputed for
  every resample.
* **Boundary.** Where the grid starts (or ends) at a finite bound of the support, the density is
  the reflection estimator ``f(x) = sum K_h(x - x_i) + K_h(x + x_i - 2a)`` for ``x >= a``, so the
  curve neither leaks mass below the bound nor dips at it. Gaussian kernel (its exact discrete
  Fourier transform), FFT convolution.
* **Distance** between the two normalized curves on the grid, ``score_raw``: total variation
  ``0.5 * integral |f_good - f_poor|`` (default), Hellinger ``sqrt(1 - integral sqrt(f g))``,
  Jensen-Shannon distance (square root of the divergence, base 2), all in [0, 1]; or the
  Kolmogorov-Smirnov statistic of the binned samples (no KDE).

Statistics (the columns of ``ranking.csv``, `RANKING_COLUMNS`, one row per factor in rank order):

* ``p_value``: **permutation test** of the raw distance. The labels are shuffled
  `n_permutations` times (a random subset of the runs made good; the bandwidths recomputed for
  each) and ``p = (1 + #{null >= score_raw}) / (1 + n_permutations)``: never below its level
  under the null, floor ``1/(n+1)``, which `format_p_value` shows as ``< 1/(n+1)``.
  ``null_mean`` and ``null_q95`` are the mean and 95th percentile of that null.
* ``p_adjusted``: **Holm's (1979) step-down adjustment** over the factors ranked, and
  ``significant = p_adjusted < alpha``: the chance that any inert factor is flagged is at most
  `alpha`, whatever the dependence between the factors' tests. A dataset where no factor matters
  gives a table with nothing significant (not an error).
* ``score``: the **bias-corrected distance**. A distance between two estimated densities is
  biased upwards: two samples of one law are about ``null_mean`` apart (0.07 to 0.10 in TV at
  250/250 runs), not 0. Subtracting ``null_mean`` is right only for an inert factor: the noise
  adds least where the densities differ most, so ``score_raw - null_mean`` understates a real
  effect by up to ``null_mean`` (0.07 low at TV 0.95 at 250/250; its intervals covered a known
  TV in 0 to 67 % of datasets with any effect). So:

  - ``tv`` (default): the **leave-one-out TV**, ``TPR - FPR`` of the rule "good where the good
    KDE is above the poor KDE" (both KDEs with the mean of the two Silverman bandwidths), each
    run judged with its own kernel left out of its class's KDE: ``2 * balanced accuracy - 1``.
    Since ``TV = 0.5 * integral sign(f - g) (f - g)``, it estimates the TV from below: 0 on
    average for an inert factor, and low only by the difference of the densities where the
    KDEs misjudge which is larger. Pointwise, with noise s and t = |f - g| / s, the raw distance
    is high by ``s (2 phi(t) - 2 t Phi(-t))``, the raw minus the null mean low by
    ``s (2 phi(0) - 2 phi(t) + 2 t Phi(-t))``, the leave-one-out TV low by ``2 s t Phi(-t)``
    (at most 0.34 s): never further off than the null-mean correction. Measured (100 datasets of
    250/250 runs per case; tests/analysis/test_kde_ranking.py checks three): normal shifts TV 0
    to 0.95, bias +0.004 to -0.023; exponential rate ratios 1 to 10 (a bounded support), +0.004
    to -0.019; normal scale ratios 1.1 to 2, -0.007 to -0.017; a tail cut (good runs only below
    2 sd, 2000/2000 runs), -0.011. It is noisier than the raw distance near 0 (sd 0.07 at 250/250
    against 0.02): the price of no bias at the null. The raw distance stays the test statistic
    (it has the power near the null).
  - ``hellinger``, ``js``, ``ks``: noise adds roughly in quadrature, so the square is corrected
    by the null's: ``score = sign(S) sqrt(|S|)``, ``S = score_raw**2 - mean(null**2)``.

  A negative score (an inert factor, by chance) means "no further apart than shuffled labels";
  it is shown as it is. The test and the score answer different questions: a weak effect can be
  significant (the raw distance detects that the densities differ) while its score interval
  still reaches 0 (the TV is too small to bound away from 0), as T_RT and e_h at a million runs.
* ``score_low``, ``score_high``: a **basic bootstrap interval** at `confidence`. Each class is
  resampled with replacement `n_bootstrap` times and the score recomputed (``D*``). A resample
  adds its own noise, so the bootstrap distribution sits above the estimate (that is why a
  percentile interval of a biased distance can miss its own estimate); only its spread is
  used, about its own mean: the replicates ``score - (D* - mean(D*))`` and their ``(1-c)/2`` and
  ``(1+c)/2`` quantiles, reflected the right way for a skewed estimate. For tv the upper end is
  at least the raw distance's own upper end (``score_raw`` plus its lower bootstrap spread),
  since the raw distance errs upwards where the leave-one-out TV errs downwards. The interval
  contains the score by construction (an end is moved to the score in the rare case it does
  not). Coverage of the true TV at 95 % (the cases above): 0.91 and 0.97 for an inert factor,
  0.95 to 1.00 for every effect.
* ``rank`` (1 = largest score), ``rank_low``, ``rank_high``: in each bootstrap replicate the
  factors are ranked by their replicate scores; the rank interval is the ``(1-c)/2`` and
  ``(1+c)/2`` quantiles of a factor's replicate ranks (widened, if needed, to contain ``rank``).
  Classes are resampled independently for each factor, i.e. the factors' score errors are
  taken as independent (the factors are independent in the population; the good region makes
  them weakly dependent within a class).
* ``tied_with``, ``tie_group``: two factors are **tied** when their rank intervals overlap (the
  data do not order them). ``tied_with`` lists the other factors a factor is tied with
  (``;``-joined, in rank order, empty when none); ``tie_group`` numbers the groups of factors
  chained by overlapping rank intervals, in rank order (an untied factor has a group of its
  own), so a figure can show ``#4=`` for every rank of a group with more than one factor.
* ``metric``, ``bandwidth_good``, ``bandwidth_poor`` (Silverman, in the factor's unit).

Cost: a permutation is two FFT convolutions of a grid row (a tv bootstrap resample four);
resamples are drawn and convolved in batches of `_BATCH_ROWS`, so memory stays bounded for any
number of runs or resamples. 1000 bootstrap resamples and 2000 permutations of six factors take
about 5 s of CPU at a million runs, 1.5 s at 2000.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import pyarrow.compute as pc

from ..dataset import is_dataset, row_groups
from ..errors import check_integer, check_number, must_be, unknown_name
from ..schema import STATUS_FAILED, STATUS_OK
from ..seeds import check_seed
from .labels import Labels
from .settings import METRICS

__all__ = [
    "DEFAULT_N_BOOTSTRAP", "DEFAULT_N_PERMUTATIONS", "METRICS", "RANKING_COLUMNS", "SCORE_LABELS", "FactorDensities",
    "RankingResult", "format_p_value", "holm_adjusted", "rank_factors", "rank_intervals", "silverman_bandwidth",
]

log = logging.getLogger(__name__)

METRIC_LABELS = {
    "tv": "total variation distance",
    "hellinger": "Hellinger distance",
    "js": "Jensen-Shannon distance",
    "ks": "Kolmogorov-Smirnov statistic",
}
SCORE_LABELS = {
    "tv": "leave-one-out total variation",
    "hellinger": "null-corrected Hellinger distance",
    "js": "null-corrected Jensen-Shannon distance",
    "ks": "null-corrected Kolmogorov-Smirnov statistic",
}
"""What ``score`` is, per metric (``score_raw`` is METRIC_LABELS')."""
RANKING_COLUMNS = [
    "factor", "score", "score_low", "score_high", "p_value", "rank", "p_adjusted", "significant",
    "rank_low", "rank_high", "tied_with", "tie_group", "score_raw", "null_mean", "null_q95", "metric",
    "bandwidth_good", "bandwidth_poor",
]
"""The columns of ``ranking.csv``, in order (see the module docstring for their meaning)."""
DEFAULT_N_PERMUTATIONS = 2000
"""Permutations of the labels per factor: the p-value floor is 1/2001 (``< 0.0005``)."""
DEFAULT_N_BOOTSTRAP = 1000
"""Bootstrap resamples per factor (score and rank intervals)."""
GRID_POINTS = 1024
"""Most grid nodes per factor (a million runs use them all)."""
MIN_GRID_POINTS = 256
_NODES_PER_BANDWIDTH = 8.0
"""Grid nodes per (smaller) class bandwidth, between MIN_GRID_POINTS and GRID_POINTS: nearest-node
binning then widens the kernel by under 0.1 %."""
_PAD_BANDWIDTHS = 4.0
_KERNEL_REACH = 6.0
"""Bandwidths beyond which the Gaussian kernel is taken as 0 (exp(-18) relative)."""
_DIRECT_RUNS = 20_000
"""Up to this many runs, resamples are drawn run by run; above, bin by bin (cheaper then)."""
_QUANTILE_BINS = 1 << 16
"""Histogram bins of a class's range in which a streamed binning finds its quartiles' order statistics."""
STREAM_ABOVE_RUNS = 2_000_000
"""Above this many usable runs (and where the labels are those of a dataset folder), the factors
are binned by streaming the folder's row groups (`_stream_bins`), not from the labels' columns:
the same bins with one row group in memory. Below, the in-memory binning (the paper's numbers)."""
_BATCH_ROWS = 128
"""Resamples convolved at once: memory about 2 * 128 rows * 2048 complex nodes per class."""


def format_p_value(p_value: float, n_permutations: int) -> str:
    """A permutation p-value as text: ``< 1/(n+1)`` at its floor (``< 0.0005`` for n = 1999),
    else two significant digits."""
    floor = 1.0 / (1.0 + n_permutations)
    if p_value <= floor * (1 + 1e-9):
        return f"< {floor:.2g}"
    return f"{p_value:.2g}"


def holm_adjusted(p_values) -> np.ndarray:
    """Holm's (1979) step-down adjusted p-values, in the order given.

    The k-th smallest p (k = 1..m) becomes ``max over j <= k of min(1, (m - j + 1) p_(j))``;
    rejecting where the adjusted p is below `alpha` keeps the familywise error rate at most alpha
    under any dependence between the tests.
    """
    p = np.asarray(p_values, float).reshape(-1)
    m = p.size
    order = np.argsort(p, kind="stable")
    adjusted = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * p[order]))
    out = np.empty(m)
    out[order] = adjusted
    return out


def silverman_bandwidth(x: np.ndarray) -> float:
    """Silverman's rule of thumb ``0.9 min(sd, IQR/1.349) n^(-1/5)`` of a sample. [unit of x]"""
    x = np.asarray(x, float)
    sd = float(np.std(x, ddof=1)) if x.size > 1 else 0.0
    q75, q25 = np.percentile(x, [75, 25]) if x.size else (0.0, 0.0)
    return _silverman(x.size, sd, q25, q75)


def _silverman(n: int, sd: float, q25: float, q75: float) -> float:
    spread = min(sd, (q75 - q25) / 1.349) if q75 > q25 else sd
    return 0.9 * spread * max(n, 1) ** -0.2


def _binned_bandwidth(counts: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Silverman's rule from bin counts; `counts` has shape (R, M). [grid unit]"""
    counts = np.atleast_2d(counts).astype(float)
    n = counts.sum(axis=1)
    mean = counts @ grid / n
    var = (counts @ grid**2) / n - mean**2
    sd = np.sqrt(np.maximum(var, 0.0) * n / np.maximum(n - 1, 1))
    cdf = np.cumsum(counts, axis=1) / n[:, None]
    q25 = grid[np.argmax(cdf >= 0.25, axis=1)]
    q75 = grid[np.argmax(cdf >= 0.75, axis=1)]
    iqr = (q75 - q25) / 1.349
    spread = np.where(iqr > 0, np.minimum(sd, iqr), sd)
    return 0.9 * spread * n**-0.2


def _fft_length(n: int) -> int:
    """The smallest 2^a 3^b 5^c >= n (a fast FFT size)."""
    best = 1 << max(int(np.ceil(np.log2(max(n, 1)))), 0)
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            p = p35
            while p < n:
                p *= 2
            best = min(best, p)
            p35 *= 3
        p5 *= 5
    return best


def _gaussian_spectrum(h_nodes: np.ndarray, nfft: int) -> np.ndarray:
    """Exact real DFT (length nfft) of the unit-sum sampled Gaussian kernel, rows of widths
    `h_nodes` [nodes]: by Poisson summation ``sum_k exp(-2 pi^2 h^2 (nu - k)^2)``, normalized."""
    nu = np.arange(nfft // 2 + 1) / nfft
    a = -2.0 * np.pi**2 * h_nodes**2
    spectrum = np.exp(a[:, None] * nu[None, :] ** 2)
    small = h_nodes < 1.5  # aliased terms below exp(-11) otherwise
    if small.any():
        a_s = a[small][:, None]
        alias = sum(np.exp(a_s * (nu[None, :] - k) ** 2) for k in (-2, -1, 1, 2))
        norm = 1.0 + 2.0 * np.exp(a_s) + 2.0 * np.exp(4.0 * a_s)
        spectrum[small] = (spectrum[small] + alias) / norm
    return spectrum


def _kernel_at_zero(h_nodes: np.ndarray) -> np.ndarray:
    """Weight at offset 0 of the unit-sum sampled Gaussian kernel of width `h_nodes` [nodes]."""
    a = 2.0 * np.pi**2 * h_nodes**2
    return 1.0 / (np.sqrt(2.0 * np.pi) * h_nodes * (1.0 + 2.0 * np.exp(-a) + 2.0 * np.exp(-4.0 * a)))


def _kde_from_counts(
    counts: np.ndarray, bandwidth: np.ndarray, dx: float, reflect_low: bool, reflect_high: bool,
    *, leave_one_out: bool = False,
):
    """Gaussian KDE on the grid from bin counts (R, M), with reflection at active bounds.

    `bandwidth` has one value per row (or one for all) [grid unit]; it is floored at half a node.
    Returns (R, M) densities normalized on the grid [1/grid unit]; with `leave_one_out`, also the
    density at each node with one run of that node left out (its kernel, reflection included).
    """
    counts = np.atleast_2d(counts).astype(float)
    r, m = counts.shape
    h_nodes = np.maximum(np.asarray(bandwidth, float).reshape(-1) / dx, 0.5)
    if h_nodes.size == 1 and r > 1:
        h_nodes = np.full(r, h_nodes[0])
    reach = int(min(np.ceil(_KERNEL_REACH * h_nodes.max()), 3 * m))
    mirrored = min(reach, m - 1)  # nodes beyond `reach` from a bound add nothing inside it
    parts, start = [counts], 0
    if reflect_low:
        parts.insert(0, counts[:, 1 : mirrored + 1][:, ::-1])
        start = mirrored
    if reflect_high:
        parts.append(counts[:, m - 1 - mirrored : m - 1][:, ::-1])
    ext = np.concatenate(parts, axis=1) if len(parts) > 1 else counts
    # a bound's own node holds runs within half a node of it: their mirror images fall in it too
    if reflect_low:
        ext[:, start] += counts[:, 0]
    if reflect_high:
        ext[:, start + m - 1] += counts[:, m - 1]
    nfft = _fft_length(ext.shape[1] + reach + 1)  # no wrap-around within the kernel's reach
    conv = np.fft.irfft(np.fft.rfft(ext, nfft, axis=1) * _gaussian_spectrum(h_nodes, nfft), nfft, axis=1)
    conv = np.maximum(conv[:, start : start + m], 0.0)
    total = conv.sum(axis=1, keepdims=True)
    total = np.where(total > 0, total, 1.0)
    dens = conv / (total * dx)
    if not leave_one_out:
        return dens
    w0 = _kernel_at_zero(h_nodes)[:, None]
    own = np.broadcast_to(w0, (r, m)).copy()  # a run's own kernel at its node
    near = min(int(np.ceil(0.5 * _KERNEL_REACH * h_nodes.max())), m - 1)  # mirrors within reach
    j = np.arange(near + 1, dtype=float)[None, :]
    mirror = w0 * np.exp(-0.5 * (2.0 * j / h_nodes[:, None]) ** 2)
    if reflect_low:  # ... and its mirror image across the bound
        own[:, : near + 1] += mirror
    if reflect_high:
        own[:, m - 1 - near :] += mirror[:, ::-1]
    loo = np.maximum(conv - own, 0.0) / (np.maximum(total - 1.0, 1.0) * dx)
    return dens, loo


def _loo_tv(f: np.ndarray, g: np.ndarray, f_loo: np.ndarray, g_loo: np.ndarray,
            cf: np.ndarray, cg: np.ndarray) -> np.ndarray:
    """Leave-one-out TV of rows: ``TPR - FPR`` of the rule "good where f > g", each run scored
    with its own kernel left out of its class's density (= 2 * balanced accuracy - 1)."""
    sign_f = np.sign(f_loo - g)  # good runs: own kernel out of f
    sign_g = np.sign(f - g_loo)  # poor runs: own kernel out of g
    return 0.5 * ((cf * sign_f).sum(axis=1) / cf.sum(axis=1) - (cg * sign_g).sum(axis=1) / cg.sum(axis=1))


def _distance(metric: str, f: np.ndarray, g: np.ndarray, cf: np.ndarray, cg: np.ndarray, dx: float):
    """Distance between density rows f, g (or, for ks, between count rows cf, cg)."""
    if metric == "tv":
        return 0.5 * np.abs(f - g).sum(axis=1) * dx
    if metric == "hellinger":
        return np.sqrt(np.maximum(1.0 - np.sqrt(f * g).sum(axis=1) * dx, 0.0))
    if metric == "js":
        mix = 0.5 * (f + g)
        with np.errstate(divide="ignore", invalid="ignore"):
            kf = np.where(f > 0, f * np.log2(f / mix), 0.0).sum(axis=1) * dx
            kg = np.where(g > 0, g * np.log2(g / mix), 0.0).sum(axis=1) * dx
        return np.sqrt(np.clip(0.5 * (kf + kg), 0.0, 1.0))
    ecdf_f = np.cumsum(cf, axis=1) / cf.sum(axis=1, keepdims=True)
    ecdf_g = np.cumsum(cg, axis=1) / cg.sum(axis=1, keepdims=True)
    return np.abs(ecdf_f - ecdf_g).max(axis=1)


@dataclass(frozen=True, repr=False)
class FactorDensities:
    """The good and poor KDE curves of one factor on its grid.

    ``grid``: the grid nodes [factor unit]; ``density_good``, ``density_poor``: the two classes'
    KDEs on it [1/factor unit]; ``bandwidth_good``, ``bandwidth_poor``: their Silverman bandwidths
    [factor unit]; ``reflect_low``, ``reflect_high``: True where the grid starts (ends) at a bound
    of the support (reflection applied); ``null_scores``: the raw distances of the label
    permutations (the null of ``score_raw``); ``bootstrap_scores``: the score of each bootstrap
    resample (``D*``; for tv, the leave-one-out TV); ``score_replicates``: ``score - (D* -
    mean(D*))``, whose quantiles are the score interval and whose ranks among the factors the
    rank interval.
    """

    factor: str
    grid: np.ndarray
    density_good: np.ndarray
    density_poor: np.ndarray
    bandwidth_good: float
    bandwidth_poor: float
    reflect_low: bool
    reflect_high: bool
    null_scores: np.ndarray
    bootstrap_scores: np.ndarray
    score_replicates: np.ndarray | None = None

    def __repr__(self) -> str:  # the arrays by their sizes
        return (f"FactorDensities(factor={self.factor!r}, nodes={self.grid.size}, "
                f"bandwidth_good={self.bandwidth_good!r}, bandwidth_poor={self.bandwidth_poor!r}, "
                f"permutations={self.null_scores.size}, "
                f"bootstrap={self.bootstrap_scores.size})")

    def to_frame(self) -> pd.DataFrame:
        return pd.DataFrame(
            {self.factor: self.grid, "density_good": self.density_good, "density_poor": self.density_poor}
        )


@dataclass(frozen=True)
class RankingResult:
    """Factors ranked by the bias-corrected distance between their good and poor densities."""

    metric: str
    confidence: float
    n_bootstrap: int
    n_permutations: int
    n_good: int
    n_poor: int
    fpm_m: float
    densities: dict[str, FactorDensities] = field(repr=False)
    table: pd.DataFrame = field(repr=False)
    alpha: float = 0.05
    """Level of ``significant`` (on the Holm-adjusted p-values)."""

    @property
    def ranked_factors(self) -> tuple[str, ...]:
        """Factors from the best discriminator to the worst (by corrected score)."""
        return tuple(self.table["factor"])

    @property
    def significant_factors(self) -> tuple[str, ...]:
        """The factors significant after Holm's adjustment, in rank order (may be empty)."""
        return tuple(self.table.loc[self.table["significant"], "factor"])

    def top(self, n: int) -> tuple[str, ...]:
        return self.ranked_factors[:n]

    def to_frame(self) -> pd.DataFrame:
        """One row per factor, in rank order, with the columns `RANKING_COLUMNS`."""
        return self.table.copy()


@dataclass(frozen=True)
class _Binned:
    """One factor's runs binned on its grid."""

    grid: np.ndarray
    dx: float
    reflect_low: bool
    reflect_high: bool
    counts_good: np.ndarray
    counts_poor: np.ndarray
    nodes_good: np.ndarray = field(repr=False)
    """The grid node of each good run."""
    nodes_poor: np.ndarray = field(repr=False)


def _grid(x_min: float, x_max: float, hg: float, hp: float, support: tuple[float, float]):
    """A factor's grid (see the module docstring) from its pooled range and raw class bandwidths:
    (grid, dx, reflect_low, reflect_high)."""
    pad = _PAD_BANDWIDTHS * max(hg, hp, 1e-12)
    low_s, high_s = support
    lo, hi = float(x_min) - pad, float(x_max) + pad
    reflect_low, reflect_high = lo <= low_s, hi >= high_s
    lo, hi = max(lo, low_s), min(hi, high_s)
    wanted = _NODES_PER_BANDWIDTH * (hi - lo) / max(min(hg, hp), 1e-12)
    nodes = int(np.clip(2 ** np.ceil(np.log2(max(wanted, 2.0))), MIN_GRID_POINTS, GRID_POINTS))
    grid = np.linspace(lo, hi, nodes)
    return grid, float(grid[1] - grid[0]), bool(reflect_low), bool(reflect_high)


def _node_of(v: np.ndarray, grid: np.ndarray, dx: float) -> np.ndarray:
    """The nearest grid node of each value."""
    return np.clip(np.rint((v - grid[0]) / dx).astype(np.int64), 0, grid.size - 1)


def _bin_factor(x: np.ndarray, good: np.ndarray, support: tuple[float, float]) -> _Binned:
    xg, xp = x[good], x[~good]
    grid, dx, reflect_low, reflect_high = _grid(x.min(), x.max(), silverman_bandwidth(xg), silverman_bandwidth(xp),
                                                support)
    ig, ip = _node_of(xg, grid, dx), _node_of(xp, grid, dx)
    return _Binned(grid, dx, reflect_low, reflect_high,
                   np.bincount(ig, minlength=grid.size), np.bincount(ip, minlength=grid.size), ig, ip)


def _stream_chunks(labels: Labels, factors, with_ids: bool = False):
    """The usable runs of the labels' dataset folder, one row group at a time: ({factor: values},
    good, run ids or None)."""
    columns = dict.fromkeys([*labels.factors, labels.column, "status", *(["run_id"] if with_ids else [])])
    for table in row_groups(labels.dataset.path, list(columns)):
        status = table.column("status")
        ok, failed = (pc.fill_null(pc.equal(status, s), False).to_numpy(zero_copy_only=False)
                      for s in (STATUS_OK, STATUS_FAILED))
        x = {n: np.asarray(table.column(n).to_numpy(zero_copy_only=False), float) for n in labels.factors}
        keep, good = labels.classify(x, table.column(labels.column).to_numpy(zero_copy_only=False), ok, failed)
        ids = table.column("run_id").to_numpy()[keep] if with_ids else None
        yield {n: x[n][keep] for n in factors}, good, ids


def _quantile_bin(v: np.ndarray, low: float, high: float) -> np.ndarray:
    scale = _QUANTILE_BINS / (high - low) if high > low else 0.0
    return np.clip(((v - low) * scale).astype(np.int64), 0, _QUANTILE_BINS - 1)


def _percentile_ranks(n: int) -> list[tuple[int, int, float]]:
    """(lower rank, upper rank, weight) of numpy's linear percentiles 75 and 25 of n values."""
    out = []
    for q in (0.75, 0.25):
        virtual = (n - 1) * q
        below = float(np.floor(virtual))
        out.append((int(below), min(int(below) + 1, n - 1), virtual - below))
    return out


def _lerp(a: float, b: float, t: float) -> float:
    """numpy's linear interpolation of a percentile between two order statistics (bit for bit)."""
    diff = b - a
    return b - diff * (1 - t) if t >= 0.5 else a + diff * t


def _stream_bins(labels: Labels, factors) -> dict[str, _Binned] | None:
    """Every factor of `factors` binned as `_bin_factor` bins it, reading the labels' dataset a row
    group at a time (memory: one row group and the counts), in four passes: each class's count,
    sum and range; its squared deviations and a 65,536-bin histogram; the values of the bins that
    hold the order statistics of its quartiles (numpy's linear percentiles, exactly); then the grid
    and the bin counts (and, for a class of at most `_DIRECT_RUNS` runs, each run's node in run_id
    order, for the bootstrap). The bins are those of the in-memory binning; the only difference
    is the order of the sums of the standard deviation (rounding, about 1e-16 of it), which moves a
    run to another node only if it lies within about 1e-15 of a node's edge. None where the
    folder's usable runs are not the labels' (a subset, or a folder that changed since)."""
    keys = [(n, c) for n in factors for c in (True, False)]
    count = dict.fromkeys(keys, 0)
    total = dict.fromkeys(keys, 0.0)
    low, high = dict.fromkeys(keys, np.inf), dict.fromkeys(keys, -np.inf)
    for xs, good, _ in _stream_chunks(labels, factors):
        for n, c in keys:
            v = xs[n][good == c]
            if v.size:
                count[n, c] += v.size
                total[n, c] += float(v.sum())
                low[n, c], high[n, c] = min(low[n, c], float(v.min())), max(high[n, c], float(v.max()))
    if factors and (count[factors[0], True], count[factors[0], False]) != (labels.n_good, labels.n_poor):
        log.info("the runs on disk are not the labels' runs: binning from the labels' columns")
        return None
    mean = {k: total[k] / count[k] if count[k] else 0.0 for k in keys}
    squares = dict.fromkeys(keys, 0.0)
    hist = {k: np.zeros(_QUANTILE_BINS, np.int64) for k in keys}
    for xs, good, _ in _stream_chunks(labels, factors):
        for n, c in keys:
            v = xs[n][good == c]
            squares[n, c] += float(((v - mean[n, c]) ** 2).sum())
            hist[n, c] += np.bincount(_quantile_bin(v, low[n, c], high[n, c]), minlength=_QUANTILE_BINS)
    wanted = {}  # (factor, class) -> {bin: [(rank within the bin, rank)]}
    for k in keys:
        if count[k]:
            ends = np.cumsum(hist[k])
            for rank in {r for lo_r, hi_r, _ in _percentile_ranks(count[k]) for r in (lo_r, hi_r)}:
                b = int(np.searchsorted(ends, rank, side="right"))
                wanted.setdefault(k, {}).setdefault(b, []).append((rank - int(ends[b - 1] if b else 0), rank))
    found: dict = {k: {b: [] for b in bins} for k, bins in wanted.items()}
    for xs, good, _ in _stream_chunks(labels, factors):
        for k, bins in wanted.items():
            v = xs[k[0]][good == k[1]]
            where = _quantile_bin(v, low[k], high[k])
            for b in bins:
                found[k][b].append(v[where == b])
    bandwidth = {}
    for k in keys:
        n = count[k]
        sd = float(np.sqrt(squares[k] / (n - 1))) if n > 1 else 0.0
        q25 = q75 = 0.0
        if n:
            order_stat = {}
            for b, ranks in wanted[k].items():
                values = np.sort(np.concatenate(found[k][b]))
                order_stat.update({rank: float(values[at]) for at, rank in ranks})
            (a75, b75, t75), (a25, b25, t25) = _percentile_ranks(n)
            q75 = _lerp(order_stat[a75], order_stat[b75], t75)
            q25 = _lerp(order_stat[a25], order_stat[b25], t25)
        bandwidth[k] = _silverman(n, sd, q25, q75)
    grids = {n: _grid(min(low[n, True], low[n, False]), max(high[n, True], high[n, False]), bandwidth[n, True],
                      bandwidth[n, False], labels.dataset.supports.get(n, (-np.inf, np.inf))) for n in factors}
    counts = {k: np.zeros(grids[k[0]][0].size, np.int64) for k in keys}
    small = [k for k in keys if count[k] <= _DIRECT_RUNS]
    nodes: dict = {k: [] for k in small}
    ids: dict = {k: [] for k in small}
    for xs, good, run_ids in _stream_chunks(labels, factors, with_ids=bool(small)):
        for n, c in keys:
            grid, dx = grids[n][:2]
            at = _node_of(xs[n][good == c], grid, dx)
            counts[n, c] += np.bincount(at, minlength=grid.size)
            if (n, c) in nodes:
                nodes[n, c].append(at)
                ids[n, c].append(run_ids[good == c])
    ordered = {}
    for k in keys:
        if k in nodes and nodes[k]:
            ordered[k] = np.concatenate(nodes[k])[np.argsort(np.concatenate(ids[k]), kind="stable")]
        else:
            ordered[k] = np.empty(0, np.int64)
    return {n: _Binned(*grids[n], counts[n, True], counts[n, False], ordered[n, True], ordered[n, False])
            for n in factors}


def _raw_distance(metric: str, b: _Binned, count_g: np.ndarray, count_p: np.ndarray, hg=None, hp=None):
    """Raw distances of rows of (good, poor) counts with each class's Silverman bandwidth
    (recomputed per row unless given), and the KDE rows (None for ks without bandwidths)."""
    count_g, count_p = np.atleast_2d(count_g), np.atleast_2d(count_p)
    if metric == "ks" and hg is None:
        return _distance(metric, None, None, count_g, count_p, b.dx), None, None
    hg = _binned_bandwidth(count_g, b.grid) if hg is None else np.atleast_1d(hg)
    hp = _binned_bandwidth(count_p, b.grid) if hp is None else np.atleast_1d(hp)
    fg = _kde_from_counts(count_g, hg, b.dx, b.reflect_low, b.reflect_high)
    fp = _kde_from_counts(count_p, hp, b.dx, b.reflect_low, b.reflect_high)
    return _distance(metric, fg, fp, count_g, count_p, b.dx), fg, fp


def _loo_score(b: _Binned, count_g: np.ndarray, count_p: np.ndarray, hg=None, hp=None) -> np.ndarray:
    """Leave-one-out TV of rows of (good, poor) counts. Both KDEs take the mean of the two
    classes' Silverman bandwidths: with one kernel the expected difference of the KDEs is the
    smoothed difference of the densities, so where the densities barely differ the rule is not
    led by the two classes' different smoothing biases (which made it worse than chance)."""
    count_g, count_p = np.atleast_2d(count_g), np.atleast_2d(count_p)
    hg = _binned_bandwidth(count_g, b.grid) if hg is None else np.atleast_1d(hg)
    hp = _binned_bandwidth(count_p, b.grid) if hp is None else np.atleast_1d(hp)
    h = 0.5 * (hg + hp)
    fg, fg_loo = _kde_from_counts(count_g, h, b.dx, b.reflect_low, b.reflect_high, leave_one_out=True)
    fp, fp_loo = _kde_from_counts(count_p, h, b.dx, b.reflect_low, b.reflect_high, leave_one_out=True)
    return _loo_tv(fg, fp, fg_loo, fp_loo, count_g, count_p)


def _raw_only(metric: str, b: _Binned, count_g: np.ndarray, count_p: np.ndarray) -> np.ndarray:
    return _raw_distance(metric, b, count_g, count_p)[0]


def _loo_and_raw(b: _Binned, count_g: np.ndarray, count_p: np.ndarray) -> np.ndarray:
    """(2, rows): the leave-one-out TV and the raw TV of rows of counts."""
    return np.stack([_loo_score(b, count_g, count_p), _raw_only("tv", b, count_g, count_p)])


def _resampled(statistic: Callable, b: _Binned, n: int, draw: Callable[[int], tuple]) -> np.ndarray:
    """``statistic(b, good_counts, poor_counts)`` of `n` resamples drawn `_BATCH_ROWS` at a time
    by ``draw(rows)``: shape (n,), or (k, n) for a statistic of k values per resample."""
    parts = []
    for start in range(0, n, _BATCH_ROWS):
        parts.append(statistic(b, *draw(min(_BATCH_ROWS, n - start))))
    return np.concatenate(parts, axis=-1)


def _bootstrap_draw(b: _Binned, rng: np.random.Generator):
    """Each class resampled with replacement: run indices for small classes, multinomial bin
    counts for large ones (the same law; the cheaper draw)."""
    m = b.grid.size

    def one_class(counts, nodes, rows):
        n = int(counts.sum())
        if n > _DIRECT_RUNS:
            return rng.multinomial(n, counts / n, size=rows)
        picks = nodes[rng.integers(0, n, (rows, n), dtype=np.int32)] + (m * np.arange(rows))[:, None]
        return np.bincount(picks.ravel(), minlength=rows * m).reshape(rows, m)

    return lambda rows: (one_class(b.counts_good, b.nodes_good, rows), one_class(b.counts_poor, b.nodes_poor, rows))


def _permutation_draw(b: _Binned, rng: np.random.Generator):
    """The labels shuffled: a multivariate hypergeometric split of the pooled bin counts (a random
    subset of the runs made good), by counting for small datasets, by marginals for large ones."""
    pooled = b.counts_good + b.counts_poor
    ng = int(b.counts_good.sum())
    method = "count" if pooled.sum() <= _DIRECT_RUNS else "marginals"

    def draw(rows):
        g = rng.multivariate_hypergeometric(pooled, ng, size=rows, method=method)
        return g, pooled[None, :] - g

    return draw


def _signed_sqrt(v):
    return np.sign(v) * np.sqrt(np.abs(v))


def _rank_rows(values: np.ndarray) -> np.ndarray:
    """Ranks (1 = largest) down each column of a (factors, replicates) array."""
    order = np.argsort(-values, axis=0, kind="stable")
    ranks = np.empty_like(order)
    np.put_along_axis(ranks, order, np.arange(1, values.shape[0] + 1)[:, None], axis=0)
    return ranks


def _ties(names: list[str], low: np.ndarray, high: np.ndarray) -> tuple[list[str], np.ndarray]:
    """`tied_with` strings and `tie_group` ids of factors listed in rank order."""
    n = len(names)
    overlap = (low[:, None] <= high[None, :]) & (low[None, :] <= high[:, None])
    tied = [";".join(names[j] for j in range(n) if j != i and overlap[i, j]) for i in range(n)]
    group = np.zeros(n, dtype=np.int64)
    current = 0
    for i in range(n):  # connected components, numbered in rank order
        if group[i]:
            continue
        current += 1
        stack = [i]
        while stack:
            k = stack.pop()
            if group[k]:
                continue
            group[k] = current
            stack.extend(j for j in range(n) if overlap[k, j] and not group[j])
    return tied, group


def rank_intervals(
    names, scores, replicates, confidence: float = 0.95,
) -> dict[str, np.ndarray | list]:
    """Ranks with bootstrap rank intervals and ties, for any ranking by a score with replicates.

    `names` and `scores` (n,) in any order, `replicates` (n, B): B bootstrap replicates of each
    score. Returns, in rank order (largest score first, ties in the given order): ``order`` (the
    indices into `names`), ``factor``, ``rank``, ``rank_low`` and ``rank_high`` (the ``(1-c)/2``
    and ``(1+c)/2`` quantiles of each factor's replicate ranks, widened to contain its rank),
    ``tied_with`` and ``tie_group`` (see the module doc). The KDE ranking and the GSA rankings
    (:meth:`hfsim.studies.gsa.indices.GsaResult.ranking`) both use it.
    """
    scores = np.asarray(scores, float)
    replicates = np.asarray(replicates, float).reshape(len(scores), -1)
    tail = (1.0 - confidence) / 2.0
    order = np.argsort(-scores, kind="stable")
    rank = np.arange(1, len(scores) + 1)
    ranks = _rank_rows(replicates[order])
    low = np.minimum(np.quantile(ranks, tail, axis=1, method="lower").astype(int), rank)
    high = np.maximum(np.quantile(ranks, 1 - tail, axis=1, method="higher").astype(int), rank)
    ordered = [names[i] for i in order]
    tied, group = _ties(ordered, low, high)
    return {"order": order, "factor": ordered, "rank": rank, "rank_low": low, "rank_high": high,
            "tied_with": tied, "tie_group": group}


def _streamed(labels: Labels, factors, stream: bool | None) -> dict[str, _Binned] | None:
    on_disk = is_dataset(labels.dataset.path)
    if not (stream or (stream is None and on_disk and len(labels.runs) > STREAM_ABOVE_RUNS)):
        return None
    binned = _stream_bins(labels, factors) if on_disk else None
    if binned is None and stream:
        raise must_be("stream", "False for labels that are not those of a whole dataset folder", True)
    return binned


def rank_factors(
    labels: Labels,
    *,
    factors: tuple[str, ...] | list[str] | None = None,
    metric: str = "tv",
    n_bootstrap: int = DEFAULT_N_BOOTSTRAP,
    n_permutations: int = DEFAULT_N_PERMUTATIONS,
    confidence: float = 0.95,
    alpha: float = 0.05,
    seed: int | np.random.SeedSequence = 0,
    stream: bool | None = None,
) -> RankingResult:
    """KDE of each factor for the good and the poor runs; rank by their bias-corrected distance.

    `metric` is one of ``tv`` (total variation, default), ``hellinger``, ``js``, ``ks``. Each
    factor gets a bias-corrected ``score`` (for tv, the leave-one-out TV) with a basic bootstrap
    interval at `confidence` (`n_bootstrap` resamples per class), a permutation p-value of its
    raw distance (`n_permutations`), the Holm-adjusted p-value, and a bootstrap rank interval
    with the factors it is tied with; it is ``significant`` when the adjusted p-value is below
    `alpha`. A dataset where no factor matters gives a table with nothing significant (not an
    error). `seed` (int or SeedSequence) spawns one stream per factor of the dataset, so a
    factor's numbers do not depend on which other factors are ranked. The module docstring
    describes every column. `stream` bins the factors by reading the labels' dataset folder a row
    group at a time (True), from the labels' columns in memory (False), or the first above
    `STREAM_ABOVE_RUNS` usable runs (None): the same bins either way (see `_stream_bins`).
    """
    if metric not in METRICS:
        raise unknown_name("metric", str(metric), METRICS)
    n_bootstrap = check_integer("n_bootstrap", n_bootstrap, minimum=10)
    n_permutations = check_integer("n_permutations", n_permutations, minimum=10)
    confidence = check_number("confidence", confidence, low=0.0, high=1.0, low_open=True, high_open=True)
    alpha = check_number("alpha", alpha, low=0.0, high=1.0, low_open=True, high_open=True)
    factors = tuple(factors or labels.factors)
    for name in factors:
        if name not in labels.factors:
            raise unknown_name("factor", name, labels.factors)
    root = check_seed("seed", seed)
    streams = root.spawn(len(labels.factors))  # one per factor of the dataset: a subset draws the same
    good = labels.good
    tail = (1.0 - confidence) / 2.0
    rows, densities, replicates = [], {}, []
    binned = _streamed(labels, factors, stream)
    for name in factors:
        b = binned[name] if binned else _bin_factor(labels.runs[name].to_numpy(float), good,
                                                    labels.dataset.supports.get(name, (-np.inf, np.inf)))
        rng_boot, rng_perm = (np.random.default_rng(s) for s in streams[labels.factors.index(name)].spawn(2))
        hg, hp = (float(_binned_bandwidth(c, b.grid)[0]) for c in (b.counts_good, b.counts_poor))
        observed, fg, fp = _raw_distance(metric, b, b.counts_good, b.counts_poor, hg, hp)
        raw = float(observed[0])
        raw_of = functools.partial(_raw_only, metric)
        null = _resampled(raw_of, b, n_permutations, _permutation_draw(b, rng_perm))
        null_mean = float(null.mean())
        if metric == "tv":
            score = float(_loo_score(b, b.counts_good, b.counts_poor, hg, hp)[0])
            boot, boot_raw = _resampled(_loo_and_raw, b, n_bootstrap, _bootstrap_draw(b, rng_boot))
        else:  # noise adds in quadrature: correct the square by the null's, keep the sign
            square = float(np.mean(null**2))
            score = float(_signed_sqrt(raw**2 - square))
            boot = _signed_sqrt(_resampled(raw_of, b, n_bootstrap, _bootstrap_draw(b, rng_boot)) ** 2 - square)
        reps = score - (boot - boot.mean())
        low, high = np.quantile(reps, [tail, 1.0 - tail])
        if metric == "tv":  # the raw distance's upper end: the TV lies below it (the raw is biased up)
            high = max(high, raw + boot_raw.mean() - np.quantile(boot_raw, tail))
        p_value = (1.0 + np.count_nonzero(null >= raw - 1e-12)) / (1.0 + n_permutations)
        densities[name] = FactorDensities(name, b.grid, fg[0], fp[0], hg, hp, b.reflect_low, b.reflect_high,
                                          null, boot, reps)
        replicates.append(reps)
        rows.append({
            "factor": name, "score": score, "score_low": min(float(low), score),
            "score_high": max(float(high), score), "p_value": float(p_value), "score_raw": raw,
            "null_mean": null_mean, "null_q95": float(np.quantile(null, 0.95)),
            "bandwidth_good": hg, "bandwidth_poor": hp,
        })
        log.info("factor %s: score %.4f [%.4f, %.4f] (raw %s %.4f, null mean %.4f), p=%s", name, score,
                 rows[-1]["score_low"], rows[-1]["score_high"], metric, raw, null_mean,
                 format_p_value(p_value, n_permutations))
    table = pd.DataFrame(rows, columns=["factor", "score", "score_low", "score_high", "p_value", "score_raw",
                                        "null_mean", "null_q95", "bandwidth_good", "bandwidth_poor"])
    table["p_adjusted"] = holm_adjusted(table["p_value"].to_numpy())
    ranked = rank_intervals(list(table["factor"]), table["score"].to_numpy(),
                            np.asarray(replicates).reshape(len(table), n_bootstrap), confidence)
    table = table.iloc[ranked["order"]].reset_index(drop=True)
    for column in ("rank", "rank_low", "rank_high", "tied_with", "tie_group"):
        table[column] = ranked[column]
    table["significant"] = table["p_adjusted"] < alpha
    table["metric"] = metric
    table = table[RANKING_COLUMNS]
    if len(table) and not table["significant"].any():
        log.info("no factor is significant after Holm's adjustment at alpha %g", alpha)
    return RankingResult(
        metric, confidence, n_bootstrap, n_permutations, labels.n_good, labels.n_poor,
        labels.fpm_m, densities, table, alpha,
    )
