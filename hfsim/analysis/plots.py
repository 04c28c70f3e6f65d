"""Figures of the analysis (the paper's Figs 4-8). Each takes result objects and never recomputes.

Figures are built with ``matplotlib.figure.Figure`` (no pyplot, no GUI backend), so they work in
headless jobs; `save` writes a PNG. Every axis carries its unit. Scatter plots show at most
`MAX_POINTS` runs (a random subset, drawn with a fixed seed) so that a million-run dataset stays
readable; the subset is only for display.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from ..factors import FACTORS
from .boxes import Box, PrimResult
from .kde_ranking import METRIC_LABELS, RankingResult
from .knn_boundary import KnnMap
from .labels import Labels
from .validation import ValidationResult

__all__ = [
    "plot_kde", "plot_top3", "plot_knn_map", "plot_prim_trajectory", "plot_validation", "save",
]

MAX_POINTS = 3000
GOOD_STYLE = dict(marker=".", color="tab:blue", label="good")
POOR_STYLE = dict(marker="o", facecolors="none", edgecolors="tab:red", label="poor")


def _label(name: str) -> str:
    return FACTORS[name].axis_label if name in FACTORS else name


def _unit(name: str) -> str:
    return FACTORS[name].unit if name in FACTORS else "1"


def _display_subset(n: int, seed: int = 0) -> np.ndarray:
    if n <= MAX_POINTS:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, MAX_POINTS, replace=False))


def save(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    return path


def plot_kde(ranking: RankingResult) -> Figure:
    """Fig 4: KDE of each factor for the good and the poor runs, in rank order."""
    table = ranking.to_frame()
    n = len(table)
    cols = min(3, n)
    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(4.6 * cols, 3.4 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    for ax, row in zip(axes.ravel(), table.itertuples()):
        d = ranking.densities[row.factor]
        ax.plot(d.grid, d.density_good, color="tab:blue", lw=1.8, label=f"good (n={ranking.n_good})")
        ax.plot(d.grid, d.density_poor, color="tab:red", lw=1.8, ls="--", label=f"poor (n={ranking.n_poor})")
        ax.fill_between(d.grid, d.density_good, d.density_poor, color="0.85", lw=0)
        ax.set_xlabel(_label(row.factor))
        ax.set_ylabel(f"density [1/{_unit(row.factor)}]")
        sig = "" if row.significant else ", n.s."
        ax.set_title(
            f"#{row.rank}: {row.score:.3f} [{row.score_low:.3f}, {row.score_high:.3f}], p={row.p_value:.3g}{sig}",
            fontsize=9,
        )
        ax.set_ylim(bottom=0)
        ax.xaxis.set_major_locator(MaxNLocator(6))
        ax.legend(fontsize=8, loc="best")
    fig.suptitle(
        f"Kernel density of each factor, good vs poor (FPM = {ranking.fpm_m:.3g} m); "
        f"score = {METRIC_LABELS[ranking.metric]} with {100 * ranking.confidence:.0f} % bootstrap interval",
        fontsize=10,
    )
    return fig


def _scatter_classes(ax, values: np.ndarray, good: np.ndarray, three_d: bool = False):
    idx = _display_subset(len(good))
    v, g = values[idx], good[idx]
    args = (lambda m: (v[m, 0], v[m, 1], v[m, 2])) if three_d else (lambda m: (v[m, 0], v[m, 1]))
    ax.scatter(*args(g), s=8 if three_d else 6, **GOOD_STYLE)
    faint = three_d and np.count_nonzero(~g) > 300  # a cloud of circles would hide the good dots
    ax.scatter(*args(~g), s=10 if faint else 16, linewidths=0.5 if faint else 0.9, alpha=0.45 if faint else 0.9,
               **POOR_STYLE)
    return len(idx)


def _draw_box_3d(ax, box: Box, factors, values):
    lows, highs = [], []
    for j, name in enumerate(factors):
        lo, hi = box.limits.get(name, (values[:, j].min(), values[:, j].max()))
        lows.append(lo)
        highs.append(hi)
    bounds = (lows, highs)
    for axis in range(3):  # the 12 edges of the cuboid: 4 along each axis
        u, w = [i for i in range(3) if i != axis]
        for a in (0, 1):
            for b in (0, 1):
                p0, p1 = [0.0] * 3, [0.0] * 3
                p0[u] = p1[u] = bounds[a][u]
                p0[w] = p1[w] = bounds[b][w]
                p0[axis], p1[axis] = lows[axis], highs[axis]
                ax.plot(*zip(p0, p1), color="k", lw=1.2)


def plot_top3(labels: Labels, ranking: RankingResult, box: Box | None = None) -> Figure:
    """Fig 5: the runs in the space of the top three factors, good dots and poor circles."""
    factors = ranking.top(3)
    fig = Figure(figsize=(7.5, 6.5), layout="constrained")
    if len(factors) < 3:
        ax = fig.add_subplot()
        ax.text(0.5, 0.5, "fewer than three varying factors", ha="center", transform=ax.transAxes)
        return fig
    ax = fig.add_subplot(projection="3d")
    values = labels.values(factors)
    shown = _scatter_classes(ax, values, labels.good, three_d=True)
    if box is not None:
        _draw_box_3d(ax, box, factors, values)
    ax.set_xlabel(_label(factors[0]), fontsize=8)
    ax.set_ylabel(_label(factors[1]), fontsize=8)
    ax.set_zlabel(_label(factors[2]), fontsize=8)
    handles, names = ax.get_legend_handles_labels()
    if box is not None:
        handles.append(Line2D([], [], color="k"))
        names.append(f"{box.method} box")
    ax.legend(handles, names, loc="upper left")
    ax.set_title(f"Top three factors, FPM = {labels.fpm_m:.3g} m ({shown} of {len(labels.good)} runs shown)", fontsize=10)
    return fig


def plot_knn_map(kmap: KnnMap, box: Box | None = None) -> Figure:
    """Figs 6-7: (a) the Monte Carlo runs of a pair of factors, (b) the k-NN map with its 0.5 boundary."""
    fx, fy = kmap.factors
    fig = Figure(figsize=(11, 4.6), layout="constrained")
    ax_a, ax_b = fig.subplots(1, 2, sharex=True, sharey=True)
    knn = kmap.knn
    _scatter_classes(ax_a, knn.train_values, knn.train_good)
    ax_a.set_title(f"(a) Monte Carlo runs ({len(knn.train_good)} used)", fontsize=10)
    ax_a.legend(loc="upper right", fontsize=8)
    mesh = ax_b.pcolormesh(kmap.grid_x, kmap.grid_y, kmap.probability_good, cmap="RdBu", vmin=0, vmax=1, shading="auto")
    ax_b.contour(kmap.grid_x, kmap.grid_y, kmap.probability_good, levels=[0.5], colors="k", linewidths=1.6)
    handles = [Line2D([], [], color="k", lw=1.6, label="boundary P(good) = 0.5")]
    if box is not None and fx in box.limits and fy in box.limits:
        (x0, x1), (y0, y1) = box.limits[fx], box.limits[fy]
        ax_b.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="gold", lw=2)
        handles.append(Line2D([], [], color="gold", lw=2, label=f"{box.method} box"))
    ax_b.legend(handles=handles, loc="upper right", fontsize=8)
    ax_b.set_title(f"(b) k-NN map, k = {knn.k}, CV balanced accuracy {knn.cv_balanced_accuracy:.3f}", fontsize=10)
    cbar = fig.colorbar(mesh, ax=ax_b)
    cbar.set_label("share of good neighbours P(good) [1]")
    for ax in (ax_a, ax_b):
        ax.set_xlabel(_label(fx))
        ax.set_ylabel(_label(fy))
    ax_a.set_xlim(kmap.grid_x[0], kmap.grid_x[-1])
    ax_a.set_ylim(kmap.grid_y[0], kmap.grid_y[-1])
    return fig


def plot_prim_trajectory(prim: PrimResult) -> Figure:
    """PRIM's peeling trajectory: density against coverage, coloured by restricted dimensions."""
    t = prim.trajectory
    fig = Figure(figsize=(6.4, 4.8), layout="constrained")
    ax = fig.add_subplot()
    sc = ax.scatter(t["coverage"], t["density"], c=t["n_restricted"], cmap="viridis", s=18)
    sel = t.iloc[prim.selected_step]
    ax.scatter([sel["coverage"]], [sel["density"]], s=120, facecolors="none", edgecolors="k", label="selected (before pasting)")
    st = prim.box.stats
    ax.scatter([st["coverage"]], [st["density"]], marker="*", s=160, color="tab:red", label="final box (all runs)")
    ax.set_xlabel("coverage: share of good runs inside [1]")
    ax.set_ylabel("density: share of runs inside that are good [1]")
    ax.set_title(f"PRIM peeling trajectory (alpha = {prim.alpha})", fontsize=10)
    cbar = fig.colorbar(sc, ax=ax)
    cbar.set_label("restricted factors [count]")
    ax.legend(fontsize=8, loc="lower left")
    return fig


def plot_validation(result: ValidationResult) -> Figure:
    """Fig 8: the validation runs with the box, and the good ratios with their intervals."""
    p_values = result.box.details.get("quasi_p_values", {})
    factors = sorted(result.box.limits, key=lambda n: p_values.get(n, 0.0))[:3]  # strongest first
    fig = Figure(figsize=(12, 5.2), layout="constrained")
    lab = result.validation
    if len(factors) == 3:
        ax3 = fig.add_subplot(1, 2, 1, projection="3d")
        values = lab.values(factors)
        _scatter_classes(ax3, values, lab.good, three_d=True)
        _draw_box_3d(ax3, result.box, factors, values)
        ax3.set_xlabel(_label(factors[0]), fontsize=8)
        ax3.set_ylabel(_label(factors[1]), fontsize=8)
        ax3.set_zlabel(_label(factors[2]), fontsize=8)
    else:
        ax3 = fig.add_subplot(1, 2, 1)
        values = lab.values(factors[:2] if len(factors) == 2 else [factors[0], lab.factors[0]])
        _scatter_classes(ax3, values, lab.good)
        ax3.set_xlabel(_label(factors[0]))
        ax3.set_ylabel(_label(factors[1] if len(factors) == 2 else lab.factors[0]))
    ax3.legend(loc="upper left", fontsize=8)
    ax3.set_title(f"(a) validation runs: {lab.n_poor} poor of {len(lab.good)}", fontsize=10)
    ax = fig.add_subplot(1, 2, 2)
    t = result.to_frame()
    y = t["good_ratio"].to_numpy()
    err = np.vstack([y - t["ci_low"].to_numpy(), t["ci_high"].to_numpy() - y])
    xs = np.arange(len(t))
    ax.bar(xs, y, color=["0.6", "0.8", "tab:blue", "tab:cyan"][: len(t)])
    ax.errorbar(xs, y, yerr=np.nan_to_num(err), fmt="none", ecolor="k", capsize=5)
    ax.set_xticks(xs, [f"{s}\n(n={n})" for s, n in zip(t["sample"], t["n_runs"])], fontsize=8)
    ax.set_ylabel("good ratio [1]")
    ax.set_ylim(0, 1.05)
    ax.set_title(
        f"(b) good ratio at FPM = {result.fpm_m:.3g} m, {100 * result.confidence:.0f} % Wilson intervals; "
        f"Fisher p = {result.p_value:.2g}",
        fontsize=10,
    )
    return fig
