"""Answers from one importance-sampling run, by reweighting it (no new flights).

* :func:`screen_rows`: ``P(departure | FACTOR <= x)`` over x, for a pilot-selection screen that
  admits the pilots whose factor is at most x. The estimate is the run's last-iteration weights
  of the departed samples with the factor at most x, over the population's share at most x
  (exact: the factor's CDF, ``Phi(u)``); its effective sample size (Kish) at each x says how many
  samples carry it. With repeats, the weights of every repeat are pooled (each given 1/R).
* :func:`return_levels`: the FPI exceeded with probability 1e-2 and 1e-3 among the flights that
  do not depart, from every iteration's samples with the balance-heuristic weights (the last
  iteration alone lies at the failures, beyond these levels), with the ESS of the tail beyond.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure
from scipy.stats import norm

from ...factors import FACTOR_NAMES
from .diagnostics import ess

__all__ = ["RETURN_PROBABILITIES", "plot_screen", "return_levels", "screen_rows"]

RETURN_PROBABILITIES = (1e-2, 1e-3)
SCREEN_QUANTILES = np.linspace(0.02, 1.0, 50)
"""The population shares at most x at which the screen is evaluated."""


def _pooled(runs, attr: str):
    parts = [getattr(r, attr) for r in runs if getattr(r, attr, None) is not None]
    if not parts:
        return None
    r = len(parts)
    return (np.concatenate([p.u for p in parts]), np.concatenate([p.departed for p in parts]),
            np.concatenate([p.w for p in parts]) / r, np.concatenate([p.fpi_m for p in parts]),
            np.concatenate([p.factors for p in parts]))


def screen_rows(runs, space, factor: str) -> list[dict]:
    """One row per screen x: ``P(departure | factor <= x)``, its ESS and what carries it."""
    pooled = _pooled(runs, "samples")
    j = space.names.index(factor)
    u_grid = norm.ppf(SCREEN_QUANTILES)
    probe = np.zeros((len(u_grid), space.dim))
    probe[:, j] = np.where(np.isfinite(u_grid), u_grid, 8.0)  # the last x: the population's 1 - 6e-16 quantile
    x_grid = space.to_factors(probe)[:, FACTOR_NAMES.index(factor)]
    u, dep, w, _, _ = pooled
    rows = []
    for q, ux, x in zip(SCREEN_QUANTILES, u_grid, x_grid):
        inside = u[:, j] <= ux
        wd = np.where(dep & inside, w, 0.0)
        rows.append({f"{factor}_max": float(x), "population_share": float(q),
                     "p_departure_given_screen": float(wd.sum() / q), "ess": ess(wd),
                     "departures_seen": int(np.count_nonzero(dep & inside))})
    return rows


def return_levels(runs) -> dict:
    """``{"1e-02": {"fpi_m": z, "ess": e}, ...}``: the FPI exceeded with each probability given no
    departure (NaN where the samples do not reach it)."""
    pooled = _pooled(runs, "pooled")
    if pooled is None:
        return {}
    _, dep, w, fpi, _ = pooled
    ok = ~dep & np.isfinite(fpi)
    f, wk = fpi[ok], w[ok]
    order = np.argsort(f)[::-1]
    f, wk = f[order], wk[order]
    tail = np.cumsum(wk) / wk.sum() if wk.sum() > 0 else np.zeros_like(wk)
    out = {}
    for p in RETURN_PROBABILITIES:
        k = int(np.searchsorted(tail, p))
        if k == 0 or k >= len(f):
            out[f"{p:.0e}"] = {"fpi_m": math.nan, "ess": 0.0}
            continue
        out[f"{p:.0e}"] = {"fpi_m": float(f[k]), "ess": ess(wk[:k])}
    return out


def plot_screen(rows: list[dict], factor: str, title: str):
    """P(departure | factor <= x) against x, with its ESS (log scale) beneath."""
    x = np.array([r[f"{factor}_max"] for r in rows])
    p = np.array([r["p_departure_given_screen"] for r in rows])
    e = np.array([r["ess"] for r in rows])
    fig = Figure(figsize=(6.4, 5.2), layout="constrained")
    ax, ax_e = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    seen = p > 0
    ax.semilogy(x[seen], p[seen], "o-", color="tab:red", ms=3, label="P(departure | screen)")
    ax.set_ylabel("P(departure | factor <= x) [1]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=9)
    ax_e.plot(x, e, "s-", color="tab:blue", ms=3)
    ax_e.axhline(30, color="tab:gray", ls="--", lw=1, label="ESS 30")
    ax_e.set_ylabel("ESS [1]")
    ax_e.set_xlabel(f"screen: {factor} <= x")
    ax_e.legend(fontsize=8)
    return fig
