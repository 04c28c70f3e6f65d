"""Figures of a robustness study: the heat map of factor ranks by variant, the tornado swings by
variant, and a numerical check's FPI differences. Each returns a Figure; none recomputes."""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from ...factors import FACTORS, FACTOR_NAMES

__all__ = ["plot_numerical_check", "plot_rank_heatmap", "plot_swings"]

METHOD_TITLES = {
    "tornado": "tornado (swing; ties within 1 m share a rank;\n'departed': a point departed; grey: no baseline)",
    "kde": "KDE ranking (score; * = significant after Holm)",
    "gsa": "from-data indices (HDMR ST, or RBD-FAST S1)",
}


def plot_rank_heatmap(ranks, variants, *, checks=()):
    """Factor ranks by variant: one panel per method (tornado, KDE, from-data indices), a row per
    variant (in `variants` order; the numerical `checks` marked), a column per factor; rank 1
    darkest. A KDE rank is starred when significant; a missing rank (no indices) is grey."""
    methods = [m for m in ("tornado", "kde", "gsa") if (ranks["method"] == m).any()]
    variants = list(variants)
    symbols = [FACTORS[n].symbol for n in FACTOR_NAMES]
    fig = Figure(figsize=(4.2 * max(len(methods), 1) + 1.4, 0.42 * len(variants) + 2.2), layout="constrained")
    axes = fig.subplots(1, max(len(methods), 1), sharey=True, squeeze=False)[0]
    image = None
    for ax, method in zip(axes, methods):
        grid = np.full((len(variants), len(FACTOR_NAMES)), np.nan)
        starred = np.zeros_like(grid, dtype=bool)
        lost = np.zeros_like(grid, dtype=bool)
        part = ranks[ranks["method"] == method]
        for r in part.itertuples():
            if r.variant in variants and r.factor in FACTOR_NAMES:
                i, j = variants.index(r.variant), FACTOR_NAMES.index(r.factor)
                grid[i, j] = r.rank
                starred[i, j] = bool(r.significant)
                lost[i, j] = method == "tornado" and not np.isfinite(r.value)  # a point departed
        cmap = _cmap()
        image = ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, vmin=1, vmax=len(FACTOR_NAMES), aspect="auto")
        for i in range(grid.shape[0]):
            for j in range(grid.shape[1]):
                if np.isfinite(grid[i, j]):
                    text = f"{int(grid[i, j])}" + ("*" if method == "kde" and starred[i, j] else "") + (
                        "\ndeparted" if lost[i, j] else "")
                    ax.text(j, i, text, ha="center", va="center", fontsize=8 if not lost[i, j] else 6.5,
                            color="white" if grid[i, j] <= 3 else "black")
        ax.set_xticks(range(len(symbols)), symbols, fontsize=8, rotation=30)
        ax.set_xlabel("factor (paper symbol) [-]")
        ax.set_title(METHOD_TITLES.get(method, method), fontsize=9)
    labels = [v + (" (numerical check)" if v in set(checks) else "") for v in variants]
    axes[0].set_yticks(range(len(variants)), labels, fontsize=8)
    axes[0].set_ylabel("variant [-]")
    if image is not None:
        bar = fig.colorbar(image, ax=list(axes), shrink=0.8, ticks=range(1, len(FACTOR_NAMES) + 1))
        bar.set_label("rank (1 = most influential) [-]")
    fig.suptitle("Factor ranks by variant", fontsize=10)
    return fig


def _cmap():
    return colormaps["viridis"].with_extremes(bad="0.85")


def plot_swings(ranks, variants):
    """Each factor's tornado swing by variant: a row per factor, a marker per variant. [m]"""
    part = ranks[ranks["method"] == "tornado"]
    variants = list(variants)
    fig = Figure(figsize=(9, 4.6), layout="constrained")
    ax = fig.add_subplot()
    markers = "os^vD<>pPX*h"
    offsets = np.linspace(-0.3, 0.3, max(len(variants), 1))
    for k, v in enumerate(variants):
        sub = part[part["variant"] == v].set_index("factor")
        x = [float(sub.loc[n, "value"]) if n in sub.index else np.nan for n in FACTOR_NAMES]
        ax.plot(x, np.arange(len(FACTOR_NAMES)) + offsets[k], ls="none", marker=markers[k % len(markers)],
                color=f"C{k % 10}", label=v, ms=6, alpha=0.9)
    ax.set_yticks(range(len(FACTOR_NAMES)), [FACTORS[n].axis_label for n in FACTOR_NAMES], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("tornado swing: range of the FPI over low, baseline and high [m]")
    ax.set_ylabel("factor [-]")
    ax.grid(axis="x", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right", ncol=2)
    ax.set_title("Tornado swings (+-20 % of Table 2) by variant", fontsize=10)
    return fig


def plot_numerical_check(pairs, *, name: str, reference: str, fpm_m: float, reference_fpm_m: float):
    """A numerical check run by run: FPI of `name` against `reference`'s on the same pilots
    (`pairs` from :func:`~.findings.paired_fpis`), and the histogram of the differences. [m]"""
    ok = (pairs["status"] == "ok") & (pairs["reference_status"] == "ok")
    a = pairs.loc[ok, "fpi_m"].to_numpy(float)
    b = pairs.loc[ok, "reference_fpi_m"].to_numpy(float)
    fig = Figure(figsize=(10, 4.2), layout="constrained")
    ax, hx = fig.subplots(1, 2)
    ax.plot(b, a - b, ".", ms=3, alpha=0.6, color="C0")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.axvline(reference_fpm_m, color="C3", lw=1.0, ls="--", label=f"FPM of {reference} {reference_fpm_m:.2f} m")
    ax.set_xlabel(f"FPI of {reference} [m]")
    ax.set_ylabel(f"FPI of {name} - FPI of {reference} [m]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    hx.hist(np.abs(a - b), bins=40, color="C0", alpha=0.8)
    hx.set_xlabel(f"|FPI difference| [m]  (FPM {fpm_m:.2f} m against {reference_fpm_m:.2f} m)")
    hx.set_ylabel("runs [-]")
    hx.set_yscale("log")
    hx.grid(alpha=0.3)
    n_dep = int((pairs["status"] != pairs["reference_status"]).sum())
    fig.suptitle(f"Numerical check {name} against {reference}: {int(ok.sum())} runs ok in both, "
                 f"{n_dep} changed status", fontsize=10)
    return fig
