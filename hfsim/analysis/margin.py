"""The margin score of a run: one number that sees every way a flight fails.

``y = nanmax(terms)``, each term the run's extreme divided by (or dividing) its limit, so that a
term is above 1 exactly where that limit is passed:

========== ============================================= =====================================
term       value                                         limit passed when
========== ============================================= =====================================
fpi        ``fpi_m / fpm_m``                             the FPI is above the margin
nz_min     ``nz_min_g / envelope nz_min_g`` (both < 0)   the load factor goes below its limit
nz_max     ``nz_max_g / envelope nz_max_g``              it goes above its limit
alpha_min  ``alpha_min_rad / envelope alpha_min`` (< 0)  alpha goes below the tables
alpha_max  ``alpha_max_rad / envelope alpha_max``        alpha goes above the tables
pitch      ``max_abs_pitch_rad / envelope max |pitch|``  |pitch| passes its limit
roll       ``max_abs_roll_rad / envelope max |roll|``    |roll| passes its limit
airspeed   ``envelope min_airspeed_mps / airspeed_min``  the airspeed falls below its floor
altitude   ``envelope min_altitude_m / altitude_min_m``  the altitude falls below the floor
========== ============================================= =====================================

A lower limit ``L`` of a quantity ``v`` gives ``v / L`` when ``L < 0`` and ``L / v`` when
``L > 0`` (``+inf`` at ``v <= 0``); an upper limit ``U > 0`` gives ``v / U`` (and the mirror for
``U < 0``). A term whose limit the envelope does not have (``min_airspeed_mps`` on the F-16
today) or whose column is NaN is left out (nanmax).

Failure is ``y > 1``. A departed run whose terms are all at most 1 departed with no margin (a
non-finite state, JSBSim stopping): it scores ``y = +inf``. A failed run (a program error) scores
NaN. The envelope's departure test and these terms use the same strict comparisons, so a run
departed for a limit has that term above 1.

Datasets flown before the margin columns (:data:`hfsim.schema.MARGIN_COLUMNS`) were recorded have
only the fpi and nz terms: :attr:`MarginScore.legacy` says so, and their departures (other than
by load factor) score ``+inf``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import check_number, must_be
from ..schema import MARGIN_COLUMNS, STATUS_DEPARTED, STATUS_FAILED

__all__ = ["MARGIN_TERMS", "MarginScore", "margin_score", "margin_terms"]

_RAD_PER_DEG = math.pi / 180.0

MARGIN_TERMS = ("fpi", "nz_min", "nz_max", "alpha_min", "alpha_max", "pitch", "roll", "airspeed", "altitude")
"""The terms of the score, in the order of the module's table."""

# term -> (run column, envelope key, kind, scale of the envelope value to the column's unit)
_TERMS = {
    "nz_min": ("nz_min_g", "nz_min_g", "lower", 1.0),
    "nz_max": ("nz_max_g", "nz_max_g", "upper", 1.0),
    "alpha_min": ("alpha_min_rad", "alpha_min_deg", "lower", _RAD_PER_DEG),
    "alpha_max": ("alpha_max_rad", "alpha_max_deg", "upper", _RAD_PER_DEG),
    "pitch": ("max_abs_pitch_rad", "max_abs_pitch_deg", "upper", _RAD_PER_DEG),
    "roll": ("max_abs_roll_rad", "max_abs_roll_deg", "upper", _RAD_PER_DEG),
    "airspeed": ("airspeed_min_mps", "min_airspeed_mps", "lower", 1.0),
    "altitude": ("altitude_min_m", "min_altitude_m", "lower", 1.0),
}


@dataclass(frozen=True)
class MarginScore:
    """The score of each run and how it was made."""

    y: np.ndarray
    """The margin score: failure is ``y > 1``; +inf departed with no margin; NaN failed. [1]"""
    terms: Mapping[str, np.ndarray]
    """Each term of :data:`MARGIN_TERMS` the envelope and the columns have. [1]"""
    departed: np.ndarray
    """The run's status is ``departed``."""
    legacy: bool
    """The runs lack the margin columns (a dataset flown before them): only the fpi and nz terms."""


def _column(runs, name: str, n: int) -> np.ndarray | None:
    try:
        values = runs[name]
    except (KeyError, IndexError):
        return None
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.shape != (n,):
        raise must_be(f"runs[{name!r}]", f"a column of {n} values", v.shape)
    return v


def _ratio(v: np.ndarray, limit: float, kind: str) -> np.ndarray:
    if kind == "lower":  # a lower limit of v is an upper limit of -v
        v, limit = -v, -limit
    with np.errstate(divide="ignore", invalid="ignore"):
        if limit > 0:
            return v / limit
        return np.where(np.isnan(v), np.nan, np.where(v < 0, limit / v, np.inf))


def margin_terms(runs, envelope: Mapping[str, float], fpm_m: float) -> dict[str, np.ndarray]:
    """The terms of the score of each run (see the module): those the envelope and the columns have.

    `runs` is a table with columns ``fpi_m``, ``nz_min_g``, ``nz_max_g`` and, for runs flown since
    they were recorded, :data:`~hfsim.schema.MARGIN_COLUMNS` (a DataFrame, a pyarrow Table's
    ``to_pydict()`` or any mapping of arrays); `envelope` the aircraft's ``[envelope]`` table.
    """
    fpm_m = check_number("fpm_m", fpm_m, low=0.0, low_open=True, unit="m")
    fpi = _column(runs, "fpi_m", len(runs["fpi_m"]))
    n = fpi.size
    out = {"fpi": fpi / fpm_m}
    for term, (col, key, kind, scale) in _TERMS.items():
        if key not in envelope:
            continue
        v = _column(runs, col, n)
        if v is None:
            continue
        limit = check_number(f"envelope.{key}", envelope[key]) * scale
        if limit == 0.0:
            raise must_be(f"envelope.{key}", "non-zero (a margin is a ratio to it)", limit)
        out[term] = _ratio(v, limit, kind)
    return out


def margin_score(runs, envelope: Mapping[str, float], fpm_m: float) -> MarginScore:
    """The margin score ``y`` of each run of `runs` (see :func:`margin_terms` and the module)."""
    terms = margin_terms(runs, envelope, fpm_m)
    n = terms["fpi"].size
    status = np.asarray(runs["status"], dtype=object).reshape(-1)
    if status.shape != (n,):
        raise must_be("runs['status']", f"a column of {n} values", status.shape)
    stack = np.vstack(list(terms.values()))
    with np.errstate(invalid="ignore"):
        have = ~np.isnan(stack).all(axis=0)
        y = np.full(n, np.nan)
        y[have] = np.nanmax(stack[:, have], axis=0)
    departed = status == STATUS_DEPARTED
    y[departed & ~(y > 1.0)] = math.inf
    y[status == STATUS_FAILED] = np.nan
    legacy = not all(_column(runs, c, n) is not None for c in MARGIN_COLUMNS)
    if not legacy:  # columns present but never filled (runs flown by an older worker)
        legacy = bool(n) and all(np.isnan(_column(runs, c, n)).all() for c in MARGIN_COLUMNS)
    return MarginScore(y=y, terms=terms, departed=departed, legacy=legacy)
