"""The boundary surrogate as a self-contained predictor: P(good) from plain JSON data.

A region file of the good region {p_good >= level} (:mod:`.region`) carries one, so that whoever
reads the file computes P(good) at any factor values without the boundary study's code or its
dataset. The data (format ``"hfsim-gp-predictor"``) is::

    {"format": "hfsim-gp-predictor", "format_version": 1, "level": 0.9, "fpm_m": 21.4,
     "space": {factor: distribution table, all six},  "axes": [the random factors],
     "fpi_model": {"kind": "regression", "constant": c, "length_scale": [...], "noise": s2,
                   "bias": 0.0, "jitter": 1e-10, "u": [[...], ...], "y": [...]},
     "departure_model": null or {"kind": "classification", "constant": c, "length_scale": [...],
                   "bias": b, "u": [[...], ...], "labels": [0 or 1, ...]}}

``u`` are the training points in u-space (each random factor mapped to a standard normal through
its own CDF, as :class:`hfsim.studies.transform.FactorSpace` does), ``y`` the FPI model's targets
``asinh((fpi_m - fpm_m) / fpm_m)`` of the ok flights, ``labels`` the classifier's (1 departed).
The predictor rebuilds each Gaussian process with its hyperparameters fixed
(:meth:`hfsim.gp.GaussianProcess.fixed`, as the boundary study does), so its P(good) and labels
are bit for bit those of the study's surrogate, in any process and at any BLAS thread count
(tested). ``jitter`` is :data:`hfsim.gp.JITTER` (files written before carry the same value).

This module imports numpy, scipy, :mod:`hfsim.errors`, :mod:`hfsim.factors` and :mod:`hfsim.gp` only: no study,
no dataset, no flight. So ``hfsim.analysis`` may take it over as it is (the region kind
``surrogate`` of :mod:`hfsim.analysis.regions` would call :class:`SurrogatePredictor`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.special import expit
from scipy.stats import norm

from ..errors import check_number, must_be, unknown_name
from ..factors import FACTOR_NAMES, parse_distribution
from ..gp import GaussianProcess

__all__ = ["PREDICTOR_FORMAT", "PREDICTOR_FORMAT_VERSION", "SurrogatePredictor", "probability_good"]

PREDICTOR_FORMAT = "hfsim-gp-predictor"
PREDICTOR_FORMAT_VERSION = 1
P_GOOD_FORM = "Phi(-mu_fpi / sd_fpi) * logistic(-mu_dep / sqrt(1 + pi sd_dep^2 / 8))"
LABEL_FORM = "poor where either model's latent mean is > 0"
_TINY = 1e-300


def probability_good(mu_fpi: np.ndarray, sd_fpi: np.ndarray, mu_dep: np.ndarray | None = None,
                     sd_dep: np.ndarray | None = None) -> np.ndarray:
    """P(good) from both models' latents (:data:`P_GOOD_FORM`): P(FPI target <= 0) times P(no
    departure), the models taken independent; P(no departure) is the classifier's predictive
    probability, the probit approximation of the logistic averaged over the latent. [1]"""
    p = norm.cdf(-mu_fpi / np.maximum(sd_fpi, _TINY))
    if mu_dep is not None:
        p = p * expit(-mu_dep / np.sqrt(1.0 + np.pi * sd_dep**2 / 8.0))
    return p


def _matrix(where: str, value: object, columns: int) -> np.ndarray:
    try:
        x = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise must_be(where, f"a list of rows of {columns} numbers", type(value).__name__) from None
    if x.ndim != 2 or x.shape[1] != columns or len(x) < 1 or not np.isfinite(x).all():
        raise must_be(where, f"a non-empty list of rows of {columns} finite numbers", list(x.shape))
    return x


def _process(data: Mapping, kind: str, dim: int, where: str) -> GaussianProcess:
    """One Gaussian process of predictor data, checked, rebuilt with its hyperparameters fixed."""
    if not isinstance(data, Mapping) or data.get("kind") != kind:
        got = data.get("kind") if isinstance(data, Mapping) else type(data).__name__
        raise must_be(f"{where}.kind", repr(kind), got)
    constant = check_number(f"{where}.constant", data.get("constant"), low=0.0, low_open=True)
    bias = check_number(f"{where}.bias", data.get("bias", 0.0))
    length = np.asarray(data.get("length_scale"), dtype=float)
    if length.shape != (dim,) or not np.isfinite(length).all() or (length <= 0).any():
        raise must_be(f"{where}.length_scale", f"{dim} finite numbers > 0", data.get("length_scale"))
    u = _matrix(f"{where}.u", data.get("u"), dim)
    target = "y" if kind == "regression" else "labels"
    y = np.asarray(data.get(target), dtype=float)
    if y.shape != (len(u),) or not np.isfinite(y).all():
        raise must_be(f"{where}.{target}", f"{len(u)} finite numbers (one per row of u)", np.shape(y))
    if kind == "regression":
        noise = check_number(f"{where}.noise", data.get("noise", 0.0), low=0.0)
        return GaussianProcess.fixed(kind, u, y, constant, length, noise, bias)
    if not np.isin(y, (0.0, 1.0)).all():
        raise must_be(f"{where}.labels", "0 (ok) or 1 (departed) for each row", sorted(set(y.tolist()))[:4])
    return GaussianProcess.fixed(kind, u, y, constant, length, 0.0, bias)


class SurrogatePredictor:
    """P(good) of a boundary study's surrogate, from its predictor data (see the module doc).

    Build it once (it factorizes each GP's kernel matrix) and call :meth:`predict`,
    :meth:`probability_good` or :meth:`contains` on factor values: an (n, 6) array in
    ``FACTOR_NAMES`` order, in each factor's unit [see glossary]. A malformed file is a one-line
    :class:`~hfsim.errors.ConfigError` naming the key (`where` prefixes it).
    """

    def __init__(self, data: Mapping, where: str = "surrogate"):
        if not isinstance(data, Mapping):
            raise must_be(where, "a JSON object", type(data).__name__)
        if data.get("format") != PREDICTOR_FORMAT:
            raise must_be(f"{where}.format", repr(PREDICTOR_FORMAT), data.get("format"))
        if data.get("format_version") != PREDICTOR_FORMAT_VERSION:
            raise must_be(f"{where}.format_version", str(PREDICTOR_FORMAT_VERSION), data.get("format_version"))
        self.level = check_number(f"{where}.level", data.get("level"), low=0.0, high=1.0, low_open=True, high_open=True)
        """A point is inside the good region where P(good) >= level. [1]"""
        self.fpm_m = check_number(f"{where}.fpm_m", data.get("fpm_m"), low=0.0, low_open=True)
        """The flight performance margin of the labels. [m]"""
        space = data.get("space")
        if not isinstance(space, Mapping):
            raise must_be(f"{where}.space", "an object of factor -> distribution table", type(space).__name__)
        for name in space:
            if name not in FACTOR_NAMES:
                raise unknown_name(f"factor in {where}.space", str(name), FACTOR_NAMES)
        self.specs = {name: parse_distribution(f"{where}.space.{name}", space[name]) for name in space}
        axes = data.get("axes")
        if not isinstance(axes, (list, tuple)) or not axes:
            raise must_be(f"{where}.axes", "a non-empty list of factor names", axes)
        for name in axes:
            if name not in self.specs:
                raise unknown_name(f"factor in {where}.axes (one of {where}.space)", str(name), tuple(self.specs))
        self.axes: tuple[str, ...] = tuple(str(a) for a in axes)
        """The random factors, the axes of u-space, in canonical order."""
        dim = len(self.axes)
        self.fpi_model = _process(data.get("fpi_model"), "regression", dim, f"{where}.fpi_model")
        dep = data.get("departure_model")
        self.departure_model = None if dep is None else _process(dep, "classification", dim, f"{where}.departure_model")

    def to_normal(self, factors) -> np.ndarray:
        """u-space points (n, dim) of factor values (n, 6) in ``FACTOR_NAMES`` order. [1]"""
        x = np.atleast_2d(np.asarray(factors, dtype=float))
        if x.ndim != 2 or x.shape[1] != len(FACTOR_NAMES):
            raise must_be("factors", f"an array of shape (n, {len(FACTOR_NAMES)})", x.shape)
        u = np.empty((len(x), len(self.axes)))
        for k, name in enumerate(self.axes):
            u[:, k] = self.specs[name].to_normal(x[:, FACTOR_NAMES.index(name)])
        return u

    def predict(self, factors) -> tuple[np.ndarray, np.ndarray]:
        """``(p_good, poor)``: P(good flight) [1] and the label (True where either model's mean
        is on the poor side) of each row of factor values (n, 6)."""
        u = self.to_normal(factors)
        mu_f, sd_f = self.fpi_model.latent(u)
        mu_d = sd_d = None
        poor = mu_f > 0
        if self.departure_model is not None:
            mu_d, sd_d = self.departure_model.latent(u)
            poor = poor | (mu_d > 0)
        return probability_good(mu_f, sd_f, mu_d, sd_d), poor

    def probability_good(self, factors) -> np.ndarray:
        """P(good flight) of each row of factor values (n, 6). [1]"""
        return self.predict(factors)[0]

    def contains(self, factors) -> np.ndarray:
        """True for each row (n, 6) inside the good region, P(good) >= :attr:`level`."""
        return self.probability_good(factors) >= self.level
