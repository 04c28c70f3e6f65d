"""The multisine forcing and the estimators of the pitch loop (pure numpy; no flight code).

The forcing is a sum of sines at integer multiples ``n_k`` of the window's base frequency
``2 pi / T`` (primes: no sine is a harmonic of another), amplitudes ``0.3 max(1, w^0.7)`` deg and
Schroeder phases (a low crest factor). Over a window of exactly ``T`` seconds in periodic steady
state, the DFT at those bins gives the loop's frequency response there with no leakage:

* ``L = -U/(U + D)``, ``Yp = -U/Theta``, ``Yc = Theta/(U + D)``, with U the pilot's output
  (excluding the disturbance D, added to the hand after the neuromuscular dynamics) and Theta the
  pitch attitude;
* crossover ``w_c``, the phase margin, ``w_180`` and the gain margin: from the measured L,
  interpolated by cubic splines in log w through its log-magnitude and unwrapped phase at the
  bins (``|L(w_c)| = 1``, ``PM = 180 deg + arg L(w_c)``, ``arg L(w_180) = -180 deg``,
  ``GM = -20 log10 |L(w_180)|``);
* the effective delay ``tau_e``: a least-squares fit of ``w_c e^(-tau_e s)/s`` to L on the log
  scale (log-magnitude and phase, one weight per bin) over the bins within a factor 3 of that
  crossover. The model's own margin ``90 deg - tau_e w_c`` is not reported as the phase margin:
  it has no phase offset, and on a plant with lead near crossover (the SAS F-16's zero at
  1.355 rad/s gives about +25 deg at 2 rad/s) it reads the margin about 9 deg low;
* the pilot's own effective delay ``pilot_effective_delay_s``: the same phase fit of ``-Yp`` as
  ``K e^(-tau s)`` (what the discrete pilot's ``T_RT + sum h^2/(2 sum h) + tau_NS`` predicts);
* the linear fraction: the power of U at the forcing bins over its total power (its mean
  removed) in the window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

__all__ = ["Multisine", "LoopEstimate", "dft_at", "estimate_loop", "PRIMES"]

PRIMES = (2, 3, 5, 7, 11, 17, 29, 47, 79, 151)


@dataclass(frozen=True)
class Multisine:
    """A sum of sines over a window of ``window_s`` seconds."""

    harmonics: tuple[int, ...] = PRIMES
    window_s: float = 80.0
    """The measurement window; every sine has a whole number of periods in it. [s]"""
    amplitude_scale_deg: float = 0.3
    """Amplitude ``a_k = scale max(1, w_k^0.7)``. [deg]"""

    @property
    def frequencies_rad_s(self) -> np.ndarray:
        return 2.0 * np.pi * np.asarray(self.harmonics, dtype=float) / self.window_s

    @property
    def amplitudes_deg(self) -> np.ndarray:
        w = self.frequencies_rad_s
        return self.amplitude_scale_deg * np.maximum(1.0, w ** 0.7)

    @property
    def phases_rad(self) -> np.ndarray:
        """Schroeder's phases, ``-pi k (k - 1) / K``: a low crest factor."""
        k = np.arange(1, len(self.harmonics) + 1)
        return -np.pi * k * (k - 1) / len(self.harmonics)

    def coefficients(self) -> tuple[tuple[float, float, float], ...]:
        """(w, a, phi) of each sine, as floats for a per-step loop."""
        return tuple(zip(self.frequencies_rad_s.tolist(), self.amplitudes_deg.tolist(), self.phases_rad.tolist()))

    def __call__(self, t_s):
        t = np.asarray(t_s, dtype=float)[..., None]
        return np.sum(self.amplitudes_deg * np.sin(self.frequencies_rad_s * t + self.phases_rad), axis=-1)


def dft_at(x: np.ndarray, t_s: np.ndarray, w_rad_s: np.ndarray) -> np.ndarray:
    """The Fourier coefficients of samples `x` at times `t_s` at the frequencies `w_rad_s`."""
    x = np.asarray(x, dtype=float)
    return np.exp(-1j * np.outer(w_rad_s, t_s)) @ x * (2.0 / x.size)


@dataclass(frozen=True)
class LoopEstimate:
    """The identified loop at the forcing bins, and its margins."""

    frequencies_rad_s: np.ndarray
    L: np.ndarray
    Yp: np.ndarray
    Yc: np.ndarray
    crossover_frequency_rad_s: float
    phase_margin_deg: float
    effective_delay_s: float
    phase_crossover_rad_s: float
    gain_margin_db: float
    linear_fraction: float
    pilot_effective_delay_s: float = math.nan
    """The pilot's own delay: ``-Yp`` fitted as ``K e^(-tau s)`` (phase only) near crossover. [s]"""

    def summary(self) -> dict[str, float | None]:
        return {k: _finite(getattr(self, k)) for k in SUMMARY_FIELDS}


SUMMARY_FIELDS = ("crossover_frequency_rad_s", "phase_margin_deg", "gain_margin_db", "phase_crossover_rad_s",
                  "effective_delay_s", "pilot_effective_delay_s", "linear_fraction")


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _spline_crossing(logw: np.ndarray, y: np.ndarray, level: float) -> float | None:
    """log w where the cubic spline through (logw, y) first falls through `level`, or None."""
    spline = CubicSpline(logw, y)
    for i in range(len(y) - 1):
        if y[i] >= level > y[i + 1]:
            return float(brentq(lambda x: spline(x) - level, logw[i], logw[i + 1]))
    return None


def _spline_at(logw: np.ndarray, y: np.ndarray, x: float) -> float:
    return float(CubicSpline(logw, y)(x))


def unwrap_deg(H: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
    """The phase of H at sparse bins, unwrapped by prediction: each bin's phase is the 360-deg
    branch nearest to a guess, the bin before it plus half the phase slope (in w) of the two bins
    before it when that slope falls (a delay's phase falls linearly in w; half the slope, because
    it flattens where a lag saturates), else the bin before it. np.unwrap's nearest-to-previous
    rule alone fails between bins far apart. [deg]"""
    raw = np.degrees(np.angle(H))
    w = np.arange(len(raw), dtype=float) if w is None else np.asarray(w, dtype=float)
    out = raw.copy()
    for i in range(1, len(raw)):
        guess = out[i - 1]
        if i >= 2:
            slope = (out[i - 1] - out[i - 2]) / (w[i - 1] - w[i - 2])
            if slope < 0:
                guess += 0.5 * slope * (w[i] - w[i - 1])
        out[i] = raw[i] + 360.0 * np.round((guess - raw[i]) / 360.0)
    return out


def loop_phase_deg(L: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
    """The unwrapped phase of L, taken near -90 deg at the lowest bin (an integrating loop). [deg]"""
    phase = unwrap_deg(L, w)
    return phase - 360.0 * np.round((phase[0] + 90.0) / 360.0)


def fit_delay(w: np.ndarray, L: np.ndarray, wc: float, factor: float = 3.0) -> float:
    """tau_e of ``w_c e^(-tau_e s)/s`` fitted to L's phase (log scale) on the bins within
    `factor` of `wc` (the log-magnitude part of the fit only sets w_c). [s]"""
    near = (w >= wc / factor) & (w <= wc * factor)
    if near.sum() < 1 or not math.isfinite(wc):
        return math.nan
    wn, phase = w[near], np.radians(loop_phase_deg(L, w)[near])
    return float(np.sum(wn * (-phase - np.pi / 2)) / np.sum(wn * wn))  # phase = -pi/2 - tau w


def estimate_loop(w: np.ndarray, U: np.ndarray, D: np.ndarray, Theta: np.ndarray,
                  linear_fraction: float = math.nan) -> LoopEstimate:
    """The estimate from the Fourier coefficients of U, D and Theta at the forcing bins `w`."""
    L = -U / (U + D)
    Yp = -U / Theta
    Yc = Theta / (U + D)
    m = margins_of(w, L)
    tau_p = fit_delay(w, -Yp * (-1j * w), m["crossover_frequency_rad_s"])  # -Yp = K e^(-tau s)
    return LoopEstimate(w, L, Yp, Yc, m["crossover_frequency_rad_s"], m["phase_margin_deg"],
                        m["effective_delay_s"], m["phase_crossover_rad_s"], m["gain_margin_db"],
                        linear_fraction, tau_p)


def margins_of(w: np.ndarray, L: np.ndarray) -> dict[str, float]:
    """w_c, phase margin, tau_e, w_180 and gain margin of L at the frequencies `w` (NaN: none)."""
    logw, logmag, phase = np.log(w), np.log10(np.abs(L)), loop_phase_deg(L, w)
    x = _spline_crossing(logw, logmag, 0.0)
    wc = math.exp(x) if x is not None else math.nan
    pm = 180.0 + _spline_at(logw, phase, x) if x is not None else math.nan
    tau = fit_delay(w, L, wc)
    x = _spline_crossing(logw, phase, -180.0)
    w180 = math.exp(x) if x is not None else math.nan
    gm = -20.0 * _spline_at(logw, logmag, x) if x is not None else math.nan
    return {"crossover_frequency_rad_s": wc, "phase_margin_deg": pm, "effective_delay_s": tau,
            "phase_crossover_rad_s": w180, "gain_margin_db": gm}


def linear_fraction(u: np.ndarray, t_s: np.ndarray, w_rad_s: np.ndarray) -> float:
    """The power of `u` at the bins `w_rad_s` over its total power, mean removed (Parseval)."""
    u = np.asarray(u, dtype=float) - np.mean(u)
    total = float(np.mean(u * u))
    if total == 0.0:
        return math.nan
    c = dft_at(u, t_s, w_rad_s)
    return float(np.sum(np.abs(c) ** 2) / 2.0 / total)
