"""Flight performance index and level (Eqs 11-12 of Yang et al. 2014)."""

from __future__ import annotations

import math

import numpy as np

from .errors import must_be, unknown_name

__all__ = ["flight_performance_index", "flight_performance_level", "FPI_FORMULAS"]

FPI_FORMULAS = ("rmse", "as_printed")


def flight_performance_index(altitude_m, reference_m, formula: str = "rmse") -> float:
    """FPI of the altitude samples against the reference. [m]

    ``rmse`` is the root mean square error the paper's text describes,
    ``sqrt(sum((h - h_ref)^2) / N)``. ``as_printed`` is Eq 11 as printed,
    ``sqrt(sum((h - h_ref)^2)) / N``, which is RMSE / sqrt(N).
    """
    h = np.asarray(altitude_m, dtype=float)
    r = np.asarray(reference_m, dtype=float)
    if h.shape != r.shape or h.size == 0:
        raise must_be("altitude_m", f"a non-empty array shaped like reference_m {r.shape}", h.shape)
    sum_sq = float(np.sum((h - r) ** 2))
    if formula == "rmse":
        return math.sqrt(sum_sq / h.size)
    if formula == "as_printed":
        return math.sqrt(sum_sq) / h.size
    raise unknown_name("FPI formula", formula, FPI_FORMULAS)


def flight_performance_level(fpi_m, fpm_m: float):
    """Eq 12: True (good) where 0 <= FPI <= FPM, False (poor) otherwise, NaN FPI included."""
    if not (isinstance(fpm_m, (int, float)) and math.isfinite(fpm_m) and fpm_m >= 0):
        raise must_be("fpm_m", "a finite number >= 0", fpm_m)
    fpi = np.asarray(fpi_m, dtype=float)
    with np.errstate(invalid="ignore"):
        good = (fpi >= 0) & (fpi <= fpm_m)
    return bool(good) if good.ndim == 0 else good
