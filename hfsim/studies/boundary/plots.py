"""Figures of the boundary study: convergence of P(poor), and the learned map beside the k-NN map.

Built with ``matplotlib.figure.Figure`` (no pyplot, no backend choice), so they work headless;
every axis carries its unit. Save one with ``fig.savefig(path, dpi=120, bbox_inches="tight")``.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ...errors import must_be
from ...factors import FACTORS, FACTOR_NAMES
from .maps import BoundaryMap, boundary_map

__all__ = ["plot_boundary_map", "plot_convergence"]


def _label(name: str) -> str:
    return FACTORS[name].axis_label if name in FACTORS else name


def plot_convergence(result, reference: float | None = None) -> Figure:
    """P(poor) and its 95 % interval against flights, round by round, with min U below.

    `reference`: a known or Monte Carlo P(poor) to draw as a line [1].
    """
    frame = result.to_frame()
    fig = Figure(figsize=(7.2, 5.6), layout="constrained")
    ax, ax_u = fig.subplots(2, 1, sharex=True, height_ratios=(2.2, 1))
    flights = frame["flights"].to_numpy()
    ax.fill_between(flights, frame["ci_low"], frame["ci_high"], color="tab:blue", alpha=0.2, lw=0,
                    label="95 % interval (surrogate + candidate pool)")
    ax.plot(flights, frame["p_poor"], "o-", color="tab:blue", ms=4, label="P(poor), surrogate on the pool")
    if reference is not None:
        ax.axhline(reference, color="k", ls="--", lw=1.2, label=f"reference {reference:.4g}")
    ax.set_ylabel("P(poor flight) [1]")
    ax.set_title(
        f"Active learning (learning function {result.learning}, batch {result.batch}): "
        f"P(poor) = {result.p_poor:.4g} [{result.ci_low:.4g}, {result.ci_high:.4g}] "
        f"after {result.flights} flights, FPM = {result.fpm_m:.3g} m",
        fontsize=9,
    )
    ax.legend(fontsize=8, loc="best")
    min_u = np.maximum(frame["min_u"].to_numpy(float), 1e-6)
    ax_u.semilogy(flights, min_u, "s-", color="tab:gray", ms=3, label="min U on the pool")
    ax_u.axhline(result.stop_u, color="tab:red", ls=":", lw=1.2, label=f"stop at U = {result.stop_u:g}")
    ax_u.set_xlabel("flights [count]")
    ax_u.set_ylabel("min U [1]")
    ax_u.legend(fontsize=8, loc="lower right")
    return fig


def _training_points(ax, surrogate, factors) -> None:
    x = surrogate.space.to_factors(surrogate.u)
    ix, iy = FACTOR_NAMES.index(factors[0]), FACTOR_NAMES.index(factors[1])
    poor, dep = surrogate.poor, surrogate.departed
    ax.scatter(x[~poor, ix], x[~poor, iy], s=14, marker="o", color="tab:blue", edgecolors="k",
               linewidths=0.4, label="flown: good")
    ax.scatter(x[poor & ~dep, ix], x[poor & ~dep, iy], s=16, marker="o", facecolors="none",
               edgecolors="tab:red", linewidths=1.0, label="flown: poor")
    if dep.any():
        ax.scatter(x[dep, ix], x[dep, iy], s=22, marker="x", color="k", linewidths=1.0, label="flown: departed")


def plot_boundary_map(result, factors: tuple[str, str], knn_map=None, *, others: str = "average",
                      boundary: BoundaryMap | None = None, knn_title: str | None = None) -> Figure:
    """The learned P(good) on a grid of two `factors`, its 0.5 and 0.9 contours and the flights,
    beside the Monte Carlo runs' k-NN map (`knn_map`, a :class:`hfsim.analysis.KnnMap` of the same
    pair) when given, on the same axes and colour scale.

    `others`: how the other factors are set (``"average"``: P(good) averaged over the population,
    the quantity a k-NN map estimates, and beside one re-weighted to its equal class priors, so
    that the two 0.5 contours are the same boundary; ``"median"``: a slice at their medians); see
    :mod:`hfsim.studies.boundary.maps`. `boundary`: a map already computed by
    :func:`boundary_map` (then `others` is its own). `knn_title`: the k-NN panel's title
    (default: a map of Monte Carlo runs; say so when its runs are not a Monte Carlo sample).
    """
    factors = (factors[0], factors[1])
    if knn_map is not None and tuple(knn_map.factors) != factors:
        raise must_be("knn_map.factors", f"the map's factors {factors}", tuple(knn_map.factors))
    if boundary is None:
        grid = {}
        if knn_map is not None:
            grid = {"grid_x": knn_map.grid_x, "grid_y": knn_map.grid_y}
            if others == "average":
                grid["prior_good"] = knn_map.knn.prior_good
        boundary = boundary_map(result, factors, others=others, **grid)
    surrogate = getattr(result, "surrogate", result)
    panels = 2 if knn_map is not None else 1
    fig = Figure(figsize=(5.6 * panels + 0.8, 4.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, panels, sharex=True, sharey=True))
    ax = axes[0]
    mesh = ax.pcolormesh(boundary.grid_x, boundary.grid_y, boundary.probability_good, cmap="RdBu",
                         vmin=0, vmax=1, shading="auto")
    ax.contour(boundary.grid_x, boundary.grid_y, boundary.probability_good, levels=[0.5], colors="k",
               linewidths=1.6)
    ax.contour(boundary.grid_x, boundary.grid_y, boundary.probability_good, levels=[0.9], colors="gold",
               linewidths=1.6, linestyles="--")
    _training_points(ax, surrogate, factors)
    handles, _ = ax.get_legend_handles_labels()
    handles = [Line2D([], [], color="k", lw=1.6, label="P(good) = 0.5"),
               Line2D([], [], color="gold", lw=1.6, ls="--", label="P(good) = 0.9"), *handles]
    ax.legend(handles=handles, fontsize=7, loc="upper right")
    how = ("averaged over the other factors" if boundary.others == "average"
           else "other factors at their medians")
    if boundary.prior_good is not None:
        how += ", equal class priors"
    flights = getattr(result, "flights", surrogate.n_train)
    ax.set_title(f"(a) surrogate after {flights} flights, {how}", fontsize=9)
    if knn_map is not None:
        ax_k = axes[1]
        ax_k.pcolormesh(knn_map.grid_x, knn_map.grid_y, knn_map.probability_good, cmap="RdBu", vmin=0, vmax=1,
                        shading="auto")
        ax_k.contour(knn_map.grid_x, knn_map.grid_y, knn_map.probability_good, levels=[0.5], colors="k",
                     linewidths=1.6)
        ax_k.contour(boundary.grid_x, boundary.grid_y, boundary.probability_good, levels=[0.5], colors="k",
                     linewidths=1.0, linestyles=":")
        ax_k.legend(handles=[Line2D([], [], color="k", lw=1.6, label="k-NN P(good) = 0.5"),
                             Line2D([], [], color="k", lw=1.0, ls=":", label="surrogate P(good) = 0.5")],
                    fontsize=7, loc="upper right")
        knn = knn_map.knn
        ax_k.set_title(knn_title or f"(b) k-NN map of {knn.n_train} Monte Carlo runs, k = {knn.k}", fontsize=9)
    for a in axes:
        a.set_xlabel(_label(factors[0]))
        a.set_ylabel(_label(factors[1]))
    ax.set_xlim(boundary.grid_x[0], boundary.grid_x[-1])
    ax.set_ylim(boundary.grid_y[0], boundary.grid_y[-1])
    cbar = fig.colorbar(mesh, ax=list(axes))
    cbar.set_label("P(good) [1]")
    return fig
