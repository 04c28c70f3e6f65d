"""The Bode figure of an identified loop (a Figure built without pyplot)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["plot_bode"]


def _label_side(x: float, w: np.ndarray) -> dict[str, object]:
    """Annotation offsets that keep a label at `x` inside the axes: to the right of the mark in
    the left half of the (log) frequency range, to its left in the right half."""
    lo, hi = math.log(float(np.min(w))), math.log(float(np.max(w)))
    right = math.log(x) <= (lo + hi) / 2
    return {"xytext": (5 if right else -5, 8), "textcoords": "offset points", "ha": "left" if right else "right",
            "bbox": {"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1.0}}


def plot_bode(est, title: str = ""):
    from matplotlib.figure import Figure

    from .estimate import loop_phase_deg, unwrap_deg

    fig = Figure(figsize=(7.5, 6.0))
    mag, ph = fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2, sharex=None)
    w = est.frequencies_rad_s
    for label, H, style in (("L = Yp Yc", est.L, "o-"), ("Yp (pilot)", -est.Yp, "s--"), ("Yc (aircraft)", -est.Yc, "^:")):
        mag.semilogx(w, 20 * np.log10(np.abs(H)), style, label=label, ms=4)
        phase = loop_phase_deg(H, w) if H is est.L else unwrap_deg(H, w)
        ph.semilogx(w, phase, style, label=label, ms=4)
    mag.axhline(0.0, color="0.5", lw=0.8)
    ph.axhline(-180.0, color="0.5", lw=0.8)
    wc = est.crossover_frequency_rad_s
    if math.isfinite(wc):
        for ax in (mag, ph):
            ax.axvline(wc, color="tab:red", lw=1.0, ls="--")
        mag.annotate(f"w_c {wc:.2f} rad/s, PM {est.phase_margin_deg:.0f} deg", (wc, 0.0),
                     color="tab:red", fontsize=8, **_label_side(wc, w))
    if math.isfinite(est.phase_crossover_rad_s):
        ph.axvline(est.phase_crossover_rad_s, color="tab:purple", lw=1.0, ls=":")
        ph.annotate(f"w_180 {est.phase_crossover_rad_s:.2f} rad/s, GM {est.gain_margin_db:.1f} dB",
                    (est.phase_crossover_rad_s, -180.0), color="tab:purple", fontsize=8,
                    **_label_side(est.phase_crossover_rad_s, w))
    mag.set_ylabel("magnitude [dB]")
    ph.set_ylabel("phase [deg]")
    ph.set_xlabel("frequency [rad/s]")
    mag.legend(fontsize=8)
    mag.set_title(title + " (Yp and Yc shown with their sign removed)")
    for ax in (mag, ph):
        ax.grid(True, which="both", alpha=0.3)
    return fig
