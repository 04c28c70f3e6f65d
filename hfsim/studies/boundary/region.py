"""The good region of a boundary study, {P(good) >= level}, as a region file for validation.

The good region a boundary study learns is not a box nor an intersection of half-spaces: it is
the set where the surrogate's P(good) is at least a level (0.9 by default). Its region file is an
``"hfsim-region"`` file (:mod:`hfsim.analysis.regions`) with no limits and no half-spaces and one
more restriction, ``"surrogate"``: a self-contained predictor of P(good)
(:mod:`hfsim.analysis.surrogate_predictor`: the population, the training points in u-space, their targets and the GPs'
hyperparameters, and the level), so that testing a point needs neither the study's code nor its
dataset. A validation samples it by rejection from the population: draw, keep the draws inside.

It is a plain :class:`~hfsim.analysis.regions.Region` with a surrogate restriction (the
analysis's :mod:`hfsim.analysis.surrogate_predictor` evaluates it), so
:func:`hfsim.analysis.sample_region`, :func:`hfsim.analysis.validate_region` and ``hfsim
validate --region region_good.json`` take it as they take a box.

The region carries what it claims, for a validation to judge: ``stats`` are the surrogate's own
(on `draws` population draws: ``mass``, the share inside; ``density``, the mean P(good) inside,
the share of good flights a validation campaign should find; ``coverage``, the share of the
population's good flights inside), and ``held_out`` those of a Monte Carlo reference dataset
when one is given (its runs inside: the good share with a Wilson interval), which the study never
flew: an honest held-out density.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ...analysis.intervals import wilson_interval
from ...analysis.regions import Region, as_array, read_region
from ...analysis.surrogate_predictor import (
    LABEL_FORM,
    PREDICTOR_FORMAT,
    PREDICTOR_FORMAT_VERSION,
    P_GOOD_FORM,
    SurrogatePredictor,
)
from ...dataset import dataset_error
from ...errors import check_integer, check_number
from ...factors import FACTOR_NAMES
from ...gp import JITTER
from .settings import GOOD_LEVEL
from .surrogate import margin_target

__all__ = ["GOOD_LEVEL", "REGION_METHOD", "REGION_NAME", "good_region", "predictor_data", "read_good_region"]

REGION_NAME = "boundary-good"
REGION_METHOD = "boundary-surrogate"
REGION_DRAWS = 100_000
"""Population draws on which the region's own stats (mass, density, coverage) are measured."""


def predictor_data(surrogate, runs, level: float = GOOD_LEVEL) -> dict:
    """The self-contained predictor of a :class:`~.surrogate.BoundarySurrogate` (see
    :mod:`hfsim.analysis.surrogate_predictor`), from its training rows in `runs` (a runs table with run_id, fpi_m and
    status, e.g. the study's dataset): JSON-ready data that :class:`SurrogatePredictor` reads."""
    level = check_number("level", level, low=0.0, high=1.0, low_open=True, high_open=True)
    ids = np.asarray(surrogate.run_ids, dtype=np.int64)
    table = runs.set_index("run_id")
    missing = np.setdiff1d(ids, table.index.to_numpy())
    if missing.size:
        raise dataset_error("runs table", f"one with all {ids.size} training runs of the model",
                            f"run {int(missing[0])} missing")
    fpi = table.loc[ids, "fpi_m"].to_numpy(float)
    ok = ~np.asarray(surrogate.departed, bool)
    fpi_model = surrogate.fpi_model
    data = {
        "format": PREDICTOR_FORMAT,
        "format_version": PREDICTOR_FORMAT_VERSION,
        "level": level,
        "fpm_m": float(surrogate.fpm_m),
        "space": {name: surrogate.space.specs[name].to_dict() for name in FACTOR_NAMES},
        "axes": list(surrogate.space.names),
        "kernel": "constant * Matern(nu=2.5, length_scale) + bias, in u-space (each random factor "
                  "mapped to a standard normal through its own CDF)",
        "p_good": P_GOOD_FORM,
        "label": LABEL_FORM,
        "fpi_model": {
            "kind": "regression", "target": "asinh((fpi_m - fpm_m) / fpm_m) of the ok flights; > 0 is poor",
            "constant": fpi_model.constant, "length_scale": list(fpi_model.length_scale),
            "noise": fpi_model.noise, "bias": fpi_model.bias, "jitter": JITTER,
            "u": surrogate.u[ok].tolist(), "y": margin_target(fpi[ok], surrogate.fpm_m).tolist(),
        },
        "departure_model": None,
        "training_run_ids": [int(i) for i in ids],
    }
    dep = surrogate.departure_model
    if dep is not None:
        data["departure_model"] = {
            "kind": "classification", "target": "departed (1) against ok (0), logistic, Laplace",
            "constant": dep.constant, "length_scale": list(dep.length_scale), "bias": dep.bias,
            "u": surrogate.u.tolist(), "labels": np.where(ok, 0.0, 1.0).tolist(),
        }
    return data


def read_good_region(path: str | Path) -> Region:
    """Read a region file (a boundary study's ``region_good.json`` or any other): the
    analysis's :func:`~hfsim.analysis.read_region`, which knows the surrogate restriction."""
    return read_region(path)


def good_region(
    result,
    runs,
    *,
    level: float = GOOD_LEVEL,
    draws: int = REGION_DRAWS,
    seed: int | np.random.SeedSequence = 0,
    reference=None,
    settings: Mapping | None = None,
) -> Region:
    """The good region {P(good) >= `level`} of a :class:`~.active.BoundaryResult`, with its stats.

    `runs` is the study's runs table (the training rows' FPIs go into the predictor). The stats
    are measured on `draws` population draws (seeded by `seed`); `reference` (the
    :class:`~hfsim.analysis.labels.Labels` of a Monte Carlo dataset at the study's FPM) gives
    the held-out density. `settings` are recorded in the file (where the study is, ...).
    """
    draws = check_integer("draws", draws, minimum=100)
    data = predictor_data(result.surrogate, runs, level)
    predictor = SurrogatePredictor(data)
    space = result.surrogate.space
    x = space.sample(draws, np.random.default_rng(seed))
    p = predictor.probability_good(x)
    inside = p >= predictor.level
    n_in = int(inside.sum())
    stats = {
        "mass": n_in / draws,
        "density": float(p[inside].mean()) if n_in else math.nan,
        "coverage": float(p[inside].sum() / p.sum()) if p.sum() > 0 else math.nan,
        "draws": draws,
        "n_inside": n_in,
        "basis": f"the surrogate's P(good) on {draws} population draws (density: mean P(good) inside)",
    }
    extent = {}
    for name in space.names:
        column = x[inside, FACTOR_NAMES.index(name)]
        if column.size >= 2 and column.max() > column.min():
            extent[name] = (float(column.min()), float(column.max()))
    held_out: dict = {}
    if reference is not None:
        inside_ref = predictor.contains(as_array(reference.runs, tuple(space.names)))
        good = reference.good
        n_r, k_r = int(inside_ref.sum()), int((inside_ref & good).sum())
        lo, hi = wilson_interval(k_r, n_r)
        held_out = {
            "density": k_r / n_r if n_r else math.nan, "coverage": k_r / int(good.sum()) if good.any() else math.nan,
            "n_inside": n_r, "n_good_inside": k_r, "ci_low": lo, "ci_high": hi, "n_runs": int(good.size),
            "method": f"Monte Carlo reference {str(reference.dataset.path)!r}: runs the study did not fly",
        }
    return Region(
        REGION_NAME, {}, {}, (), extent, REGION_METHOD, float(result.fpm_m), stats, held_out,
        {"level": predictor.level, "flights": int(result.flights), **dict(settings or {})}, surrogate=data,
    )
