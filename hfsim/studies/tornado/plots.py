"""The tornado figure (the paper's Fig 3)."""

from __future__ import annotations

import math

import numpy as np

from ...factors import FACTORS
from .result import TornadoResult

__all__ = ["plot_tornado"]

def plot_tornado(result: TornadoResult, *, ax=None, title: str | None = None):
    """The tornado (the paper's Fig 3): one bar per factor from its FPI at low to its FPI at high,
    largest swing at the top, the baseline FPI as a vertical line. Noise-mode intervals are
    drawn as error bars. Draws on `ax` where given; returns the Figure."""
    from matplotlib.figure import Figure

    names = list(result.ranking())[::-1]  # matplotlib draws the first bar at the bottom
    base = result.baseline_fpi_m
    if ax is None:
        fig = Figure(figsize=(9, 0.62 * len(names) + 1.8), layout="constrained")
        ax = fig.add_subplot()
    fig = ax.figure
    y = np.arange(len(names))
    height = 0.6
    labelled: set[str] = set()
    lows_highs: list[float] = [base]
    for yi, name in zip(y, names):
        s, f = result.swing(name), FACTORS[name]
        bars = [("low", s.fpi_low_m, s.fpi_low_ci95_m, "C0"), ("high", s.fpi_high_m, s.fpi_high_ci95_m, "C3")]
        # both on one side of the baseline: the farther bar first, so the nearer one shows on top
        bars.sort(key=lambda b: -abs(b[1] - base) if math.isfinite(b[1]) else 0.0)
        for level, fpi, ci, color in bars:
            if not math.isfinite(fpi):
                continue
            left, width = min(base, fpi), abs(fpi - base)
            ax.barh(yi, width, left=left, height=height, color=color, alpha=0.85,
                    label=None if level in labelled else f"factor at its {level} value")
            labelled.add(level)
            if math.isfinite(ci):
                offset = 0.13 if level == "low" else -0.13
                ax.errorbar(fpi, yi + offset, xerr=ci, color="k", lw=0.8, capsize=3)
            lows_highs.extend([fpi - (ci if math.isfinite(ci) else 0.0), fpi + (ci if math.isfinite(ci) else 0.0)])
        value_text = f"{s.low_value:g} / {s.high_value:g} {f.unit}"
        swing_text = "departed" if math.isnan(s.swing_m) else f"swing {s.swing_m:.2f} m"
        if result.flights_per_point > 1 and (s.departed_low or s.departed_high):
            swing_text += f"\ndeparted {s.departed_low} / {s.departed_high} of {result.flights_per_point}"
        ax.annotate(f"{value_text}\n{swing_text}", (1.0, yi), xycoords=("axes fraction", "data"),
                    xytext=(6, 0), textcoords="offset points", va="center", fontsize=8, color="0.25")
    ax.axvline(base, color="k", lw=1.0, ls="--", label=f"baseline FPI {base:.2f} m")
    ax.set_yticks(y, [FACTORS[n].axis_label for n in names], fontsize=9)
    ax.set_xlabel("flight performance index FPI [m]")
    lo, hi = min(lows_highs), max(lows_highs)
    pad = 0.06 * (hi - lo) if hi > lo else 1.0
    ax.set_xlim(lo - pad, hi + pad)
    ax.grid(axis="x", alpha=0.3)
    mode = ("bias errors: one flight per point" if result.flights_per_point == 1
            else f"noise errors or turbulence: mean of {result.flights_per_point} flights, 95 % intervals")
    pct = f"{100 * result.config.fraction:g} %"
    ax.set_title(title or f"Tornado: each factor at baseline -{pct} and +{pct}, the others at baseline\n({mode})",
                 fontsize=10)
    handles, labels = ax.get_legend_handles_labels()
    order = sorted(range(len(labels)), key=lambda i: ("baseline" not in labels[i], "high" in labels[i]))
    ax.legend([handles[i] for i in order], [labels[i] for i in order], loc="upper center",
              bbox_to_anchor=(0.5, -0.13), ncol=3, fontsize=8, frameon=False)
    return fig
