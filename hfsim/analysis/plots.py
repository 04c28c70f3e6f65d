"""Figures of the analysis (the paper's Figs 4-8). Each takes result objects and never recomputes.

Figures are built with ``matplotlib.figure.Figure`` (no pyplot, no GUI backend), so they work in
headless jobs; `save` writes a PNG. Every axis carries its unit. Scatter plots show at most
`MAX_POINTS` runs (a random subset, drawn with a fixed seed) so that a million-run dataset stays
readable; the subset is only for display.

Good regions are drawn where they restrict the pair of factors a panel shows: a box's restricted
sides as lines (a rectangle where both factors are restricted on both sides), a half-space over
the pair as its boundary line; restrictions of other factors are named in the legend as not drawn.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

from ..factors import FACTOR_NAMES, FACTORS
from .boxes import Box, PrimResult
from .kde_ranking import METRIC_LABELS, SCORE_LABELS, RankingResult, format_p_value
from .knn_boundary import KnnMap
from .labels import Labels
from .regions import Region, as_region
from .validation import RegionValidation

__all__ = [
    "plot_kde", "plot_top3", "plot_knn_map", "plot_prim_trajectory", "plot_validations", "save",
]

MAX_POINTS = 3000
GOOD_STYLE = dict(marker=".", color="tab:blue", label="good")
POOR_STYLE = dict(marker="o", facecolors="none", edgecolors="tab:red", label="poor")
REGION_STYLES = {
    "prim": dict(color="darkorange", lw=2.2, ls="-"),
    "oblique": dict(color="tab:green", lw=2.2, ls="--"),
    "paper": dict(color="magenta", lw=1.8, ls=":"),
}
_OTHER_STYLE = dict(color="k", lw=1.8, ls="-.")
_TEX = {"t_d": "$t_d$", "e_theta": r"$e_\theta$", "e_h": "$e_h$", "PCT_h": "$PCT_h$", "T_RT": "$T_{RT}$",
        "e_de": r"$e_{\delta e}$"}
REGION_TITLES = {"prim": "PRIM box", "oblique": "oblique region", "paper": "the paper's box"}


def _label(name: str) -> str:
    return FACTORS[name].axis_label if name in FACTORS else name


def _unit(name: str) -> str:
    return FACTORS[name].unit if name in FACTORS else "1"


def _sym(name: str) -> str:
    """The factor's symbol in mathtext, with its unit: ``$e_\\theta$ [rad]``."""
    if name not in FACTORS:
        return name
    return f"{_TEX.get(FACTORS[name].symbol, FACTORS[name].symbol)} [{FACTORS[name].unit}]"


def _display_subset(n: int, seed: int = 0) -> np.ndarray:
    if n <= MAX_POINTS:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, MAX_POINTS, replace=False))


def save(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    return path


def _ranking_value(row, name, default=np.nan):
    return getattr(row, name) if hasattr(row, name) else default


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
    adjusted = "p_adjusted" in table.columns
    for ax, row in zip(axes.ravel(), table.itertuples()):
        d = ranking.densities[row.factor]
        ax.plot(d.grid, d.density_good, color="tab:blue", lw=1.8, label=f"good (n={ranking.n_good})")
        ax.plot(d.grid, d.density_poor, color="tab:red", lw=1.8, ls="--", label=f"poor (n={ranking.n_poor})")
        ax.fill_between(d.grid, d.density_good, d.density_poor, color="0.85", lw=0)
        ax.set_xlabel(_label(row.factor))
        ax.set_ylabel(f"density [1/{_unit(row.factor)}]")
        p_text = format_p_value(float(row.p_value), ranking.n_permutations)
        holm = f", Holm {float(_ranking_value(row, 'p_adjusted')):.2g}" if adjusted else ""
        sig = "" if bool(_ranking_value(row, "significant", True)) else ", n.s."
        tied = "=" if _tie_size(table, row) > 1 else ""
        ax.set_title(
            f"#{row.rank}{tied}: {row.score:+.3f} [{row.score_low:.3f}, {row.score_high:.3f}], "
            f"p {p_text if p_text.startswith('<') else '= ' + p_text}{holm}{sig}",
            fontsize=9,
        )
        ax.set_ylim(bottom=0)
        ax.xaxis.set_major_locator(MaxNLocator(6))
        ax.legend(fontsize=8, loc="best")
    labels = SCORE_LABELS if "score_raw" in table.columns else METRIC_LABELS
    fig.suptitle(
        f"Kernel density of each factor, good vs poor (FPM = {ranking.fpm_m:.3g} m); "
        f"score = {labels[ranking.metric]} with {100 * ranking.confidence:.0f} % bootstrap interval\n"
        + ("p: permutation test of the distance; Holm: adjusted over the factors; " if adjusted else "")
        + "'=' marks ranks whose 95 % rank intervals overlap (tied)",
        fontsize=10,
    )
    return fig


def _tie_size(table, row) -> int:
    """How many factors share this row's tie group (1 without rank intervals)."""
    if "tie_group" not in table.columns:
        return 1
    return int((table["tie_group"] == row.tie_group).sum())


def _scatter_classes(ax, values: np.ndarray, good: np.ndarray, three_d: bool = False, small: bool = False):
    idx = _display_subset(len(good))
    v, g = values[idx], good[idx]
    args = (lambda m: (v[m, 0], v[m, 1], v[m, 2])) if three_d else (lambda m: (v[m, 0], v[m, 1]))
    ax.scatter(*args(g), s=8 if three_d else 6, **GOOD_STYLE)
    faint = (three_d or small) and np.count_nonzero(~g) > 300  # a cloud of circles would hide the good dots
    ax.scatter(*args(~g), s=10 if faint else 16, linewidths=0.5 if faint else 0.9, alpha=0.45 if faint else 0.9,
               **POOR_STYLE)
    return len(idx)


def _restriction_text(region: Region, names) -> str:
    """The restrictions of `region` on factors not in `names` (those a panel cannot draw)."""
    drawn = set(names)
    parts = []
    for name in region.limits:
        if name not in drawn:
            sub = Region(region.name, {name: region.limits[name]},
                         {name: region.restricted.get(name, (True, True))})
            parts.append(sub.restrictions())
    for h in region.halfspaces:
        if not set(h.factors) <= drawn:
            parts.append(Region(region.name, halfspaces=(h,)).restrictions())
    return "; ".join(dict.fromkeys(parts))


def _draw_box_3d(ax, box: Box | Region, factors, values):
    region = as_region(box)
    lows, highs = [], []
    for j, name in enumerate(factors):
        lo, hi = region.limits.get(name, (values[:, j].min(), values[:, j].max()))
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
                ax.plot(*zip(p0, p1), color="darkorange", lw=1.4)


def _tidy_3d(ax) -> None:
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax.tick_params(labelsize=7)


def plot_top3(labels: Labels, ranking: RankingResult, box: Box | Region | None = None) -> Figure:
    """Fig 5: the runs in the space of the top three factors, good dots and poor circles, and the
    PRIM box (its restrictions of other factors named in the title, since a cuboid cannot show them)."""
    factors = ranking.top(3)
    fig = Figure(figsize=(7.5, 6.8), layout="constrained")
    if len(factors) < 3:
        ax = fig.add_subplot()
        ax.text(0.5, 0.5, "fewer than three varying factors", ha="center", transform=ax.transAxes)
        ax.set_axis_off()
        return fig
    ax = fig.add_subplot(projection="3d")
    values = labels.values(factors)
    shown = _scatter_classes(ax, values, labels.good, three_d=True)
    region = as_region(box) if box is not None else None
    if region is not None and region.halfspaces:
        region = None  # an oblique region has no cuboid: the k-NN maps draw it
    if region is not None and set(region.limits) & set(factors):
        _draw_box_3d(ax, region, factors, values)
    ax.set_xlabel(_label(factors[0]), fontsize=8)
    ax.set_ylabel(_label(factors[1]), fontsize=8)
    ax.set_zlabel(_label(factors[2]), fontsize=8)
    _tidy_3d(ax)
    handles, names = ax.get_legend_handles_labels()
    title = f"Top three factors, FPM = {labels.fpm_m:.3g} m ({shown} of {len(labels.good)} runs shown)"
    if box is None:
        title += "\nno PRIM box found"
    elif region is not None:
        handles.append(Line2D([], [], color="darkorange", lw=1.4))
        names.append(f"{REGION_TITLES.get(region.name, region.name)} (coverage {region.coverage:.2f}, "
                      f"density {region.density_in_sample:.2f})")
        hidden = _restriction_text(region, factors)
        if hidden:
            title += f"\nthe box also restricts {hidden} (not drawn)"
    ax.legend(handles, names, loc="upper left", fontsize=8)
    ax.set_title(title, fontsize=9)
    return fig


def _as_regions(regions) -> list[Region]:
    if regions is None:
        return []
    if isinstance(regions, (Box, Region)):
        regions = [regions]
    return [as_region(r) for r in regions if r is not None]


def _draw_region_2d(ax, region: Region, fx: str, fy: str, style: dict) -> bool:
    """Draw what `region` restricts in the (fx, fy) plane; True if anything was drawn."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    drawn = False
    spans = {fx: (x0, x1), fy: (y0, y1)}
    for name, other in ((fx, fy), (fy, fx)):
        if name not in region.limits:
            continue
        lo_r, hi_r = region.restricted.get(name, (True, True))
        o_lo, o_hi = region.limits.get(other, spans[other])
        o_lr, o_hr = region.restricted.get(other, (True, True)) if other in region.limits else (False, False)
        o_lo = o_lo if o_lr else spans[other][0]
        o_hi = o_hi if o_hr else spans[other][1]
        for side, value in (("low", region.limits[name][0]), ("high", region.limits[name][1])):
            if not (lo_r if side == "low" else hi_r):
                continue
            xs, ys = ((value, value), (o_lo, o_hi)) if name == fx else ((o_lo, o_hi), (value, value))
            ax.plot(xs, ys, **style)
            drawn = True
    xs = np.linspace(x0, x1, 200)
    for h in region.halfspaces:
        if not set(h.factors) <= {fx, fy}:
            continue
        ax_, ay_ = h.coefficients.get(fx, 0.0), h.coefficients.get(fy, 0.0)
        if ay_ != 0:
            ax.plot(xs, (h.bound - ax_ * xs) / ay_, **style)
        else:
            ax.plot([h.bound / ax_] * 2, [y0, y1], **style)
        drawn = True
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    return drawn


def _region_handle(region: Region, fx: str, fy: str, drawn: bool, style: dict) -> Line2D:
    title = REGION_TITLES.get(region.name, region.name)
    text = f"{title} ({region.method}; coverage {region.coverage:.2f}, density {region.density_in_sample:.2f})"
    hidden = _restriction_text(region, (fx, fy))
    if not drawn:
        text += ": restricts neither factor of this pair"
    elif hidden:
        text += f"\n   also {hidden} (not drawn)"
    return Line2D([], [], label=text, **style)


def plot_knn_map(kmap: KnnMap, regions=None) -> Figure:
    """Figs 6-7: (a) the Monte Carlo runs of a pair of factors, (b) the k-NN map with its 0.5
    boundary, grey where no run is near (beyond the runs' k-th neighbour distance), and the good
    regions (`regions`: a Box, a Region or a list of them) where they restrict the pair."""
    fx, fy = kmap.factors
    fig = Figure(figsize=(12, 5.4), layout="constrained")
    ax_a, ax_b = fig.subplots(1, 2, sharex=True, sharey=True)
    knn = kmap.knn
    _scatter_classes(ax_a, knn.train_values, knn.train_good)
    ax_a.set_title(f"(a) Monte Carlo runs ({len(knn.train_good)} used)", fontsize=10)
    ax_a.legend(loc="upper right", fontsize=8)
    ax_b.set_facecolor("0.88")
    mesh = ax_b.pcolormesh(kmap.grid_x, kmap.grid_y, kmap.masked_probability, cmap="RdBu", vmin=0, vmax=1,
                           shading="auto")
    prob = kmap.masked_probability
    if np.isfinite(prob).any() and np.nanmin(prob) < 0.5 < np.nanmax(prob):
        ax_b.contour(kmap.grid_x, kmap.grid_y, prob, levels=[0.5], colors="k", linewidths=1.4)
    ax_a.set_xlim(kmap.grid_x[0], kmap.grid_x[-1])
    ax_a.set_ylim(kmap.grid_y[0], kmap.grid_y[-1])
    handles = [Line2D([], [], color="k", lw=1.4, label="k-NN boundary P(good) = 0.5")]
    if kmap.near_data is not None and not kmap.near_data.all():
        handles.append(Patch(color="0.88", label=f"no run near: k-th neighbour farther than for "
                                                 f"{100 * kmap.near_quantile:.0f} % of runs"))
    for region in _as_regions(regions):
        style = REGION_STYLES.get(region.name, _OTHER_STYLE)
        drawn = _draw_region_2d(ax_b, region, fx, fy, style)
        handles.append(_region_handle(region, fx, fy, drawn, style))
    fig.legend(handles=handles, loc="outside lower center", fontsize=8, ncols=2, frameon=False)
    ba = knn.cv_balanced_accuracy
    how = (f"one k for every map, chosen by {knn.cv_folds}-fold CV on "
           + ", ".join(_TEX.get(FACTORS[f].symbol, f) for f in kmap.k_chosen_on)
           if kmap.k_chosen_on and tuple(kmap.k_chosen_on) != (fx, fy) else "chosen by CV on this pair")
    weak = "; weak: near chance (0.5)" if ba < 0.65 else "; chance = 0.5"
    ax_b.set_title(f"(b) k-NN map, k = {knn.k} ({how})\nCV balanced accuracy of this pair at k = {knn.k}: "
                   f"{ba:.2f}{weak}", fontsize=9)
    cbar = fig.colorbar(mesh, ax=ax_b)
    cbar.set_label("share of good neighbours P(good) [1]")
    for ax in (ax_a, ax_b):
        ax.set_xlabel(_label(fx))
        ax.set_ylabel(_label(fy))
        ax.xaxis.set_major_locator(MaxNLocator(6))
    fig.suptitle(f"k-NN map of {_sym(fx)} against {_sym(fy)}", fontsize=11)
    return fig


def plot_prim_trajectory(prim: PrimResult) -> Figure:
    """PRIM's peeling trajectory: density against coverage, coloured by restricted dimensions."""
    t = prim.trajectory
    fig = Figure(figsize=(6.6, 5.0), layout="constrained")
    ax = fig.add_subplot()
    sc = ax.scatter(t["coverage"], t["density"], c=t["n_restricted"], cmap="viridis", s=18)
    if prim.threshold:
        ax.axhline(prim.threshold, color="0.5", ls="--", lw=1, label=f"density floor {prim.threshold:g}")
    sel = t.iloc[prim.selected_step]
    ax.scatter([sel["coverage"]], [sel["density"]], s=120, facecolors="none", edgecolors="k",
               label=f"selected step {prim.selected_step} (before pasting)")
    if prim.box is not None:
        st = prim.box.stats
        ax.scatter([st["coverage"]], [st["density"]], marker="*", s=160, color="tab:red",
                   label="final box (all runs)")
        title = f"PRIM peeling trajectory (alpha = {prim.alpha})"
    else:
        title = f"PRIM peeling trajectory (alpha = {prim.alpha}): no box found"
    ax.set_xlabel("coverage: share of good runs inside [1]")
    ax.set_ylabel("density: share of runs inside that are good [1]")
    ax.set_title(title, fontsize=10)
    cbar = fig.colorbar(sc, ax=ax)
    cbar.set_label("restricted factors [count]")
    ax.legend(fontsize=8, loc="lower left")
    return fig


def _common_pair(regions: Sequence[Region]) -> tuple[str, str]:
    counts = {n: 0 for n in FACTOR_NAMES}
    for r in regions:
        for n in r.factors:
            counts[n] += 1
    ranked = sorted(FACTOR_NAMES, key=lambda n: (-counts[n], FACTOR_NAMES.index(n)))
    return ranked[0], ranked[1]


def plot_validations(validations: Sequence[RegionValidation], *, pair: tuple[str, str] | None = None) -> Figure:
    """Fig 8: each region's validation good ratio (Wilson interval) beside the densities it claims
    (in sample, and the claim for new pilots with its interval: the in-sample density less the optimism measured by cross-validation), and each campaign's runs in one pair of factors
    (default: the pair most regions restrict) with its region drawn."""
    validations = list(validations)
    regions = [v.region for v in validations]
    pair = tuple(pair) if pair else _common_pair(regions)
    n = len(validations)
    # two rows, legible at a page's width: (a) the ratios across the top, one scatter per region below
    fig = Figure(figsize=(max(7.0, 3.7 * n), 9.0), layout="constrained")
    grid = fig.add_gridspec(2, max(n, 1), height_ratios=[1.0, 1.15])
    ax = fig.add_subplot(grid[0, :])
    axes = [ax] + [fig.add_subplot(grid[1, k]) for k in range(n)]
    xs = np.arange(n)
    for i, v in enumerate(validations):
        r = v.region
        ax.errorbar([i], [v.good_ratio], yerr=[[v.good_ratio - v.ci_low], [v.ci_high - v.good_ratio]],
                    fmt="o", color="tab:blue", ms=8, capsize=6, lw=2, label="validation good ratio" if i == 0 else None)
        ax.plot([i - 0.22], [r.density_in_sample], "x", color="0.3", ms=9, mew=2,
                label="density in sample" if i == 0 else None)
        lo, hi = r.held_out.get("ci_low"), r.held_out.get("ci_high")
        d = r.density_held_out
        if np.isfinite(d):
            err = [[d - lo], [hi - d]] if lo is not None and hi is not None and np.isfinite(lo) else None
            ax.errorbar([i + 0.22], [d], yerr=err, fmt="D", color="tab:orange", ms=7, capsize=4,
                        label="claimed density for new pilots (in sample less the CV optimism; all runs for a box not fit on them)" if i == 0 else None)
        ax.annotate(f"{v.good}/{v.runs}", (i, v.ci_low), xytext=(0, -15), textcoords="offset points",
                    ha="center", fontsize=10)
    ax.set_xticks(xs, [f"{v.region.name}\n(n = {v.runs})" for v in validations], fontsize=10)
    ax.set_xlim(-0.6, n - 0.4)
    low = min([v.ci_low for v in validations if np.isfinite(v.ci_low)] + [r.density_in_sample for r in regions
              if np.isfinite(r.density_in_sample)] + [0.5])
    ax.set_ylim(max(0.0, low - 0.08), 1.02)
    ax.set_ylabel("share of good runs [1]")
    ax.grid(axis="y", color="0.9")
    ax.legend(fontsize=9.5, loc="lower left")
    fpm = validations[0].fpm_m if validations else float("nan")
    ax.set_title(f"(a) good ratio at FPM = {fpm:.3g} m, {100 * (validations[0].confidence if n else .95):.0f} % "
                 "Wilson intervals", fontsize=11)
    fx, fy = pair
    for k, (v, axk) in enumerate(zip(validations, axes[1:])):
        lab = v.labels
        if fx in lab.runs.columns and fy in lab.runs.columns:
            _scatter_classes(axk, lab.values([fx, fy]), lab.good, small=True)
        style = REGION_STYLES.get(v.region.name, _OTHER_STYLE)
        axk.set_xlabel(_label(fx))
        axk.set_ylabel(_label(fy))
        axk.xaxis.set_major_locator(MaxNLocator(4))
        axk.yaxis.set_major_locator(MaxNLocator(5))
        axk.ticklabel_format(axis="both", style="plain", useOffset=False)  # no offset text over the label
        axk.margins(0.08)
        drawn = _draw_region_2d(axk, v.region, fx, fy, style)
        title = f"({chr(ord('b') + k)}) {REGION_TITLES.get(v.region.name, v.region.name)}: {v.good} good of {v.runs}"
        hidden = _restriction_text(v.region, pair)
        if hidden:
            title += f"\nalso {hidden}"
        elif not drawn:
            title += "\n(restricts neither factor of this pair)"
        axk.set_title(title, fontsize=9.5)
        axk.legend(fontsize=8.5, loc="upper right")
    return fig
