"""The figure of a global sensitivity result: its indices per factor, with their intervals.

Built with ``matplotlib.figure.Figure`` (no pyplot), returned, never saved here
(:func:`hfsim.studies.gsa.indices.write_indices` saves it). It draws the result's rows and
recomputes nothing.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ...factors import FACTORS
from .units import index_unit

__all__ = ["plot_indices", "METHOD_TITLES"]

METHOD_TITLES = {
    "sobol": "Sobol' indices (Saltelli design)",
    "morris": "Morris elementary effects (per unit probability of each factor)",
    "delta": "Borgonovo delta (given data)",
    "pawn": "PAWN (given data)",
    "rbd-fast": "RBD-FAST first-order index (given data)",
    "hdmr": "HDMR indices (given data)",
}
_INDEX_ORDER = ("S1", "ST", "delta", "pawn_median", "pawn_max", "mu_star", "sigma", "mu")


def _factor_label(name: str) -> str:
    f = FACTORS.get(name)
    return f"{f.label} {f.symbol}" if f else name


def plot_indices(result):
    """Horizontal bars of a :class:`~hfsim.studies.gsa.indices.GsaResult`: one group per factor
    (largest main index on top), one bar per index, with its interval [conf_low, conf_high] as
    error bars. Second-order rows are not drawn."""
    table = result.to_frame()
    table = table[table["factor"].isin(result.factors)]
    present = list(dict.fromkeys(table["index"]))
    indices = [i for i in _INDEX_ORDER if i in present] + [i for i in present if i not in _INDEX_ORDER]
    if result.method == "morris":
        indices = [i for i in indices if i != "mu"]  # signed mean: its sign is not a ranking
    factors = list(result.ranked_factors)[::-1]  # bottom to top: the top factor drawn last, on top
    n_idx = max(len(indices), 1)
    height = 0.8 / n_idx
    fig = Figure(figsize=(7.5, 0.55 * len(factors) * max(1.0, n_idx * 0.6) + 1.6), layout="constrained")
    ax = fig.subplots()
    y0 = np.arange(len(factors), dtype=float)
    for k, index in enumerate(indices):
        sub = table[table["index"] == index].set_index("factor").reindex(factors)
        value = sub["value"].to_numpy(float)
        err = np.vstack([value - sub["conf_low"].to_numpy(float), sub["conf_high"].to_numpy(float) - value])
        pos = y0 + 0.4 - height * (k + 0.5)  # the first index on top within its group
        ax.barh(pos, value, height=height * 0.9, xerr=err, capsize=3, label=index,
                error_kw={"elinewidth": 1.0, "ecolor": "0.2"})
    ax.set_yticks(y0)
    ax.set_yticklabels([_factor_label(f) for f in factors])
    ax.set_ylabel("factor")
    units = sorted({index_unit(i) for i in indices})
    unit = units[0] if len(units) == 1 else ", ".join(units)
    ax.set_xlabel(f"{', '.join(indices)} [{unit}]")
    ax.axvline(0.0, color="0.5", lw=0.8)
    ax.legend(fontsize=8, loc="best")
    pct = round(100 * result.confidence)
    if not result.n_departed:
        departed = "0 departed"
    elif result.departed == "cap":
        departed = f"{result.n_departed} departed, at the largest ok FPI {result.departed_fpi_m:.3g} m"
    else:
        departed = f"{result.n_departed} departed, ranked above every flight"
    ax.set_title(f"{METHOD_TITLES.get(result.method, result.method)}\n"
                 f"{result.n_runs} runs ({departed}; {result.n_failed} failed); "
                 f"bars: {pct} % intervals", fontsize=9)
    return fig
