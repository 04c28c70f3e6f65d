"""The Gaussian-process surrogate of the limit state: targets, kernel, fit, JSON round trip.

**Space.** Both GPs work in u-space (:class:`hfsim.studies.transform.FactorSpace`: each random
factor mapped to an independent standard normal through its own CDF). There the population is a
standard normal cloud, every axis has the same scale, the Rayleigh tails (reaction time, dwell
time, threshold) are no longer skewed, and the candidate pool is a plain normal sample. The
Normal factors (the two biases whose diagonal band makes the good region) are mapped linearly,
so the band stays a straight band.

**The FPI model** is a GP of the ok flights' sign-preserving squash of the margin::

    y = asinh((fpi_m - fpm_m) / fpm_m)        y <= 0 good, y > 0 poor

Its sign is the label, so U = |mu| / sigma and the boundary y = 0 are those of FPI = FPM. FPI is
right-skewed (on the paper's flights the median is about 22 m, the 90th percentile about 50 m,
with a tail far above): asinh grows like a logarithm there, so a few very poor flights do not set
the GP's variance and length scales, while near the boundary (|FPI - FPM| < FPM) it is nearly
linear. Unlike log FPI it is defined for any FPI (the analytic limit states of the tests,
FPI = FPM - g(u), go negative) and it does not stretch FPI -> 0 to minus infinity.

**Departed flights** (no FPI, the worst outcome) get a model of their own, fitted once a
departure has been seen: a GP classifier (logistic likelihood, Laplace's approximation) of
departed against ok flights, whose latent is > 0 where a departure is more likely than not. A
flight is predicted poor when either model says so (a series system, as in AK-SYS), its U is the
series rule's (:meth:`Posterior.learning_u`) and P(good) the product of the two models'.

Why not one GP with the departed flights' FPI capped or imputed: on the paper's flights the
departures come with a long reaction time (all ten of 500 above 0.41 s) whatever the biases,
some next to good flights, so a departure is a step in the FPI surface, which one stationary GP
smooths away. Measured on the tests' departure problem (a linear limit state with P = 0.2 in
6-D where flights with u_RT > 1.5 depart; exact P = 0.2448), 150 flights:

==================================================  ===============  ====================  =====
departed flights as                                 P(poor)          95 % interval         BA
==================================================  ===============  ====================  =====
imputed: the ok flights' GP there, >= 0.5 RMS       0.2340           [0.2061, 0.2603]      0.977
imputed, >= 0.2 RMS                                 0.2064           [0.1923, 0.2214]      0.927
a +-1 indicator, GP regression                      0.2428           [0.2159, 0.7662]      0.994
GP classifier (chosen), seeds 1-5 (1e5 candidates)  0.2425-0.2447    upper end 0.50-0.96   >= .999
==================================================  ===============  ====================  =====

The classifier puts the boundary of the departure region where it is, but says honestly that
one bit per flight tells little about where departures are not: the latent of a logistic GP
stays uncertain among confidently ok flights (their Laplace weight pi (1 - pi) is small), so
wherever the FPI model says good the interval's upper end counts candidates as possibly
departed. Where departures fall among poor flights, as on the paper's flights (FPI rises with
the reaction time), this costs little: on a synthetic stand-in for them (a diagonal band in the
two biases, departures at u_RT > 1.85) P(poor) is within 0.005 of a 2e6-run reference and the
interval is +-0.05 at 100-150 flights. Failed runs (program errors) are left out of both fits and
counted by the caller.

**Kernels** (:class:`hfsim.gp.GaussianProcess`, whose bounds are those of every hfsim GP).
``constant * Matern(nu=2.5, one length scale per axis)``, hyperparameters by maximum likelihood
(scikit-learn, L-BFGS-B, seeded restarts). The FPI model adds a white-noise
term (at most 1 % of the targets' mean square) that absorbs small roughness of real flights and
keeps the Cholesky factor well conditioned, and works on targets divided by their root mean
square with prior mean 0: the threshold, so that far from every flight the label is unknown
rather than that of the average flight (with the targets' mean as prior mean, a first design of
ten good flights gave P(poor) = 0 with an interval [0, 4e-5] on the four-branch problem, whose
P is 4.5e-3; with 0 the interval is [0, 0.035]). The classifier adds a constant (a learned
offset of the latent). Predictions are latent: once the hyperparameters are fitted, the model is
rebuilt with a fixed kernel and the white level as nugget, so sigma is the uncertainty of the
limit state, not of a noise term. The same rebuild from :meth:`BoundarySurrogate.to_dict` and the
training rows gives bit-identical predictions (no pickle), in any process and at any BLAS
thread count.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ...analysis.surrogate_predictor import probability_good
from ...dataset import dataset_error
from ...errors import must_be
from ...factors import FACTOR_NAMES, parse_distribution
from ...gp import GaussianProcess
from ...schema import STATUS_FAILED, STATUS_OK
from ..transform import FactorSpace

__all__ = [
    "MODEL_FORMAT",
    "TARGET_TRANSFORM",
    "BoundarySurrogate",
    "Posterior",
    "fit_surrogate",
    "margin_target",
]

MODEL_FORMAT = "hfsim-boundary-model"
MODEL_FORMAT_VERSION = 1
TARGET_TRANSFORM = "asinh((fpi_m - fpm_m) / fpm_m) of the ok flights; > 0 is poor"
DEPARTURE_TARGET = "logistic GP classifier (Laplace) of departed (1) against ok (0); latent > 0 is departed"
KERNEL_FORM = (
    "constant * Matern(nu=2.5, one length scale per u-space axis), hyperparameters by maximum "
    "likelihood (scikit-learn); the FPI model adds a WhiteKernel whose level is the nugget of its "
    "predictions, on targets divided by their root mean square, prior mean 0"
)
_TINY = 1e-300


def margin_target(fpi_m: np.ndarray, fpm_m: float) -> np.ndarray:
    """The FPI model's target: ``asinh((fpi_m - fpm_m) / fpm_m)``; > 0 is poor. [1]"""
    return np.arcsinh((np.asarray(fpi_m, float) - fpm_m) / fpm_m)


def _rows(fpi_m, status) -> tuple[np.ndarray, np.ndarray]:
    """(kept: not failed; ok: ok with a finite FPI). A kept row that is not ok is departed (an ok
    row without a finite FPI counts as departed: poor, never safe)."""
    status = np.asarray(status).astype(str)
    fpi = np.asarray(fpi_m, float)
    return status != STATUS_FAILED, (status == STATUS_OK) & np.isfinite(fpi)




@dataclass(frozen=True)
class Posterior:
    """Both models' posterior at a set of points: the label, its certainty, its probability."""

    mu_fpi: np.ndarray
    """Mean of the FPI target (> 0 poor). [1]"""
    sd_fpi: np.ndarray
    """Standard deviation of the FPI target. [1]"""
    mu_dep: np.ndarray | None
    """Mean of the departure classifier's latent (log-odds, > 0 departed); None before any
    departure. [1]"""
    sd_dep: np.ndarray | None
    """Standard deviation of that latent. [1]"""

    @property
    def poor(self) -> np.ndarray:
        """Predicted poor: the FPI model's mean on the poor side, or the departure model's."""
        out = self.mu_fpi > 0
        if self.mu_dep is not None:
            out = out | (self.mu_dep > 0)
        return out

    def bounds(self, z: float) -> tuple[np.ndarray, np.ndarray]:
        """(surely poor, possibly poor) at `z` standard deviations: mu - z sd > 0 in either model,
        mu + z sd > 0 in either model."""
        sure = self.mu_fpi - z * self.sd_fpi > 0
        possible = self.mu_fpi + z * self.sd_fpi > 0
        if self.mu_dep is not None:
            sure = sure | (self.mu_dep - z * self.sd_dep > 0)
            possible = possible | (self.mu_dep + z * self.sd_dep > 0)
        return sure, possible

    def learning_u(self) -> tuple[np.ndarray, np.ndarray]:
        """Composite U of the label and which model sets it (0 FPI, 1 departure).

        U = |mu| / sd per model. A predicted-poor point is as certain as its most certain reason
        (the largest U among the models that say poor); a predicted-good point as its least
        certain model (the smallest U): the series-system rule. [1]
        """
        u_f = np.abs(self.mu_fpi) / np.maximum(self.sd_fpi, _TINY)
        if self.mu_dep is None:
            return u_f, np.zeros(u_f.size, dtype=np.int8)
        u_d = np.abs(self.mu_dep) / np.maximum(self.sd_dep, _TINY)
        poor_f, poor_d = self.mu_fpi > 0, self.mu_dep > 0
        # both say poor: the larger U; one says poor: that one; neither: the smaller U
        use_d = np.where(poor_f == poor_d, np.where(poor_f, u_d > u_f, u_d < u_f), poor_d)
        return np.where(use_d, u_d, u_f), use_d.astype(np.int8)

    def probability_good(self) -> np.ndarray:
        """P(good) = P(FPI target <= 0) * P(no departure), the models taken independent
        (:func:`hfsim.analysis.surrogate_predictor.probability_good`). [1]"""
        return probability_good(self.mu_fpi, self.sd_fpi, self.mu_dep, self.sd_dep)


@dataclass(frozen=True)
class BoundarySurrogate:
    """The fitted models of a boundary study, with the rows they were trained on."""

    space: FactorSpace = field(repr=False)
    fpm_m: float
    """Flight performance margin: good is ok and FPI <= FPM. [m]"""
    run_ids: tuple[int, ...] = field(repr=False)
    """Run ids of the training rows (failed runs excluded), in training order."""
    departed: np.ndarray = field(repr=False)
    """True for each training row that departed."""
    u: np.ndarray = field(repr=False)
    """Training points in u-space, (n, dim). [1]"""
    fpi_model: GaussianProcess
    """GP regression of the margin target on the ok rows."""
    departure_model: GaussianProcess | None
    """GP classifier of departed against ok rows; None when no training row departed."""
    poor: np.ndarray = field(repr=False)
    """True for each training row that was poor (departed, or FPI > FPM)."""

    @property
    def n_train(self) -> int:
        return len(self.run_ids)

    @property
    def n_poor(self) -> int:
        """Training rows that were poor."""
        return int(np.count_nonzero(self.poor))

    def posterior_u(self, u: np.ndarray) -> Posterior:
        """Both models' posterior at u-space points (n, dim)."""
        u = np.atleast_2d(np.asarray(u, float))
        mu_f, sd_f = self.fpi_model.latent(u)
        if self.departure_model is None:
            return Posterior(mu_f, sd_f, None, None)
        mu_d, sd_d = self.departure_model.latent(u)
        return Posterior(mu_f, sd_f, mu_d, sd_d)

    def predict(self, factors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(p_good, label)`` per row of factor values (n, 6) in ``FACTOR_NAMES`` order.

        `p_good` is the posterior probability of a good flight [1]; `label` is ``"poor"`` where
        either model's mean is on the poor side, else ``"good"``.
        """
        x = np.asarray(factors, float)
        if x.ndim != 2 or x.shape[1] != len(FACTOR_NAMES):
            raise must_be("factors", f"an array of shape (n, {len(FACTOR_NAMES)})", x.shape)
        post = self.posterior_u(self.space.to_normal(x))
        return post.probability_good(), np.where(post.poor, "poor", "good").astype(object)

    def to_dict(self) -> dict:
        """The models as JSON-ready data: rebuilt by :meth:`from_dict` with the training rows."""
        return {
            "format": MODEL_FORMAT,
            "format_version": MODEL_FORMAT_VERSION,
            "fpm_m": self.fpm_m,
            "space": {name: spec.to_dict() for name, spec in self.space.specs.items()},
            "axes": list(self.space.names),
            "training_run_ids": [int(i) for i in self.run_ids],
            "departed_run_ids": [int(i) for i, d in zip(self.run_ids, self.departed) if d],
            "kernel_form": KERNEL_FORM,
            "fpi_model": {"target": TARGET_TRANSFORM, "rows": "ok", **self.fpi_model.to_dict()},
            "departure_model": None if self.departure_model is None else {
                "target": DEPARTURE_TARGET, "rows": "ok and departed", **self.departure_model.to_dict()
            },
            "label": "poor where either model's latent mean is > 0",
            "p_good": "Phi(-mu_fpi / sd_fpi) * logistic(-mu_dep / sqrt(1 + pi sd_dep^2 / 8))",
        }

    @classmethod
    def from_dict(cls, model: Mapping, runs) -> BoundarySurrogate:
        """Rebuild the surrogate of `model` (:meth:`to_dict`) from its training rows.

        `runs` is a runs table (pandas DataFrame, e.g. ``load_dataset(dir).runs``) with ``run_id``,
        the six factor columns, ``fpi_m`` [m] and ``status``; it may hold other rows. The rows of
        ``training_run_ids`` are used in that order. Raises `DatasetError` where one is missing
        or does not match the model.
        """
        if not isinstance(model, Mapping) or model.get("format") != MODEL_FORMAT:
            got = model.get("format") if isinstance(model, Mapping) else type(model).__name__
            raise must_be("model.format", repr(MODEL_FORMAT), got)
        space = FactorSpace({
            name: parse_distribution(f"model.space.{name}", table) for name, table in model["space"].items()
        })
        ids = np.asarray(model["training_run_ids"], dtype=np.int64)
        table = runs.set_index("run_id")
        missing = np.setdiff1d(ids, table.index.to_numpy())
        if missing.size:
            raise dataset_error(
                "runs table", f"one with all {ids.size} training runs of the model", f"run {int(missing[0])} missing"
            )
        rows = table.loc[ids]
        keep, ok = _rows(rows["fpi_m"].to_numpy(float), rows["status"].to_numpy())
        if not keep.all():
            raise dataset_error("training run", "not failed", f"run {int(ids[~keep][0])} failed")
        if sorted(int(i) for i in ids[~ok]) != sorted(int(i) for i in model["departed_run_ids"]):
            raise dataset_error("departed training runs", f"those of the model {model['departed_run_ids']}",
                                [int(i) for i in ids[~ok]])
        return _build(
            space, float(model["fpm_m"]), ids, rows[list(FACTOR_NAMES)].to_numpy(float),
            rows["fpi_m"].to_numpy(float), ok, _hyper(model["fpi_model"], "regression"),
            None if model.get("departure_model") is None else _hyper(model["departure_model"], "classification"),
        )


def _hyper(table: Mapping, kind: str) -> tuple[float, np.ndarray, float, float]:
    if table.get("kind") != kind:
        raise must_be("model kind", repr(kind), table.get("kind"))
    return (float(table["constant"]), np.asarray(table["length_scale"], float), float(table["noise"]),
            float(table["bias"]))


def _targets(fpi: np.ndarray, ok: np.ndarray, fpm_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(the FPI model's targets of the ok rows, the classifier's labels: 1 departed, 0 ok)."""
    return margin_target(fpi[ok], fpm_m), np.where(ok, 0.0, 1.0)


def _build(space, fpm_m, ids, factors, fpi, ok, fpi_hyper, dep_hyper) -> BoundarySurrogate:
    u = space.to_normal(factors)  # from the factor values, exactly as a rebuild reads them back
    y_fpi, labels = _targets(fpi, ok, fpm_m)
    fpi_model = GaussianProcess.fixed("regression", u[ok], y_fpi, *fpi_hyper)
    dep_model = None if dep_hyper is None else GaussianProcess.fixed("classification", u, labels, *dep_hyper)
    return _surrogate(space, fpm_m, ids, ok, u, y_fpi, fpi_model, dep_model)


def _surrogate(space, fpm_m, ids, ok, u, y_fpi, fpi_model, dep_model) -> BoundarySurrogate:
    poor = ~ok
    poor[ok] = y_fpi > 0
    return BoundarySurrogate(space, float(fpm_m), tuple(int(i) for i in ids), ~ok, u, fpi_model, dep_model, poor)


def fit_surrogate(
    space: FactorSpace,
    fpm_m: float,
    run_ids: np.ndarray,
    factors: np.ndarray,
    fpi_m: np.ndarray,
    status: np.ndarray,
    *,
    start: BoundarySurrogate | None = None,
    random_state: int = 0,
    restarts: int = 2,
) -> BoundarySurrogate:
    """Fit both models to flown rows (failed rows are left out; see the module docstring).

    Hyperparameters by maximum likelihood, from `start`'s (the previous round's) values, plus
    `restarts` random starts drawn with `random_state`; then the models are rebuilt with them
    fixed, as :meth:`BoundarySurrogate.from_dict` does. `factors` (n, 6) are in ``FACTOR_NAMES``
    order [see glossary]; `fpi_m` [m]; `status` strings. Needs at least two ok rows.
    """
    keep, ok = _rows(fpi_m, status)
    ids = np.asarray(run_ids, dtype=np.int64)[keep]
    ok = ok[keep]
    fpi = np.asarray(fpi_m, float)[keep]
    if np.count_nonzero(ok) < 2:
        raise dataset_error("ok flights", "at least 2 to fit the boundary's FPI model", int(np.count_nonzero(ok)))
    u = space.to_normal(np.asarray(factors, float)[keep])
    y_fpi, labels = _targets(fpi, ok, fpm_m)
    fpi_model = GaussianProcess.fitted(
        "regression", u[ok], y_fpi, None if start is None else start.fpi_model, random_state, restarts
    )
    dep_model = None
    if not ok.all():
        dep_start = None if start is None else start.departure_model
        dep_model = GaussianProcess.fitted("classification", u, labels, dep_start, random_state + 1, restarts)
    return _surrogate(space, fpm_m, ids, ok, u, y_fpi, fpi_model, dep_model)
