"""The one Gaussian process of hfsim: Matern 5/2 regression and Laplace classification.

The boundary study (its FPI model and departure classifier), AK subset (its FPI model) and the
region file's predictor (:mod:`hfsim.analysis.surrogate_predictor`) all use
:class:`GaussianProcess`; nothing else in hfsim builds a kernel matrix or factorizes one.

**Model.** The kernel is ``constant * Matern(nu = 5/2, one length scale per axis) + bias``
(:func:`matern52`). A regression (Gaussian likelihood) works on its targets minus a prior mean
(``mean``), divided by their root mean square about it, with a white-noise variance ``noise``
that enters the training covariance only (a nugget): the predictions are those of the latent
function. A classification (logistic likelihood on 0/1 labels) uses Laplace's approximation
(Rasmussen & Williams 2006, Algorithms 3.1 and 3.2); its latent is the log-odds of a 1.

**Settings** (one choice for every user, in units of the normalized targets and of the inputs'
axes, which are u-space standard deviations for every user today):

* length scale in :data:`LENGTH_SCALE_BOUNDS`, 0.05 to 50 (practically a constant axis); the
  classifier's from 0.25 (:data:`CLASSIFIER_LENGTH_SCALE_BOUNDS`: separable labels otherwise let
  the likelihood spike at each 1);
* signal variance in :data:`CONSTANT_BOUNDS` (classifier: :data:`CLASSIFIER_CONSTANT_BOUNDS`,
  since a separable region otherwise runs the latent's scale to any bound);
* white-noise variance in :data:`NOISE_BOUNDS` (at most 1 % of the targets' mean square);
* :data:`JITTER` on the regression's diagonal.

**Fitting** (:meth:`GaussianProcess.fitted`): maximum likelihood by scikit-learn's
GaussianProcessRegressor / GaussianProcessClassifier from a start (the previous round's values)
plus seeded restarts, each an L-BFGS-B run of at most :data:`FIT_MAX_ITERATIONS` iterations:
the fitting cost is bounded. The fitted hyperparameters are all a model needs:
:meth:`GaussianProcess.fixed` rebuilds it, in any process.

**Reproducible bits.** Every prediction is bit-identical in any process, at any BLAS thread
count and for inputs at any memory address. OpenBLAS (numpy's and scipy's BLAS) does not give
that: its triangular solve with many right-hand sides (``solve_triangular(L, I)``) and its
matrix product split the work over threads, and a different split sums in a different order
(measured: ``OPENBLAS_NUM_THREADS=1`` against 2 changed 5 % of a boundary study's P(good) at
1e-9 relative, and a (20000, 300) x (300, 300) product changed with the thread count). So the
build (:func:`cholesky`, :func:`solve_lower`, :func:`solve_upper`) and the prediction use no
BLAS or LAPACK: elementwise numpy and ``numpy.einsum`` without ``optimize`` (numpy's own loops,
one thread, each sum in index order). This costs about twice the BLAS time on a prediction of
1e5 points; the hyperparameter fit itself may use BLAS (its result is stored and rebuilt).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize
from scipy.special import expit, log_expit
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessClassifier, GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

__all__ = [
    "CLASSIFIER_BIAS_BOUNDS",
    "CLASSIFIER_CONSTANT_BOUNDS",
    "CLASSIFIER_LENGTH_SCALE_BOUNDS",
    "CONSTANT_BOUNDS",
    "FIT_MAX_ITERATIONS",
    "JITTER",
    "KINDS",
    "LENGTH_SCALE_BOUNDS",
    "MATERN_NU",
    "NOISE_BOUNDS",
    "GaussianProcess",
    "cholesky",
    "laplace_mode",
    "matern52",
    "solve_lower",
    "solve_upper",
]

KINDS = ("regression", "classification")
MATERN_NU = 2.5
LENGTH_SCALE_BOUNDS = (5e-2, 5e1)
"""Length-scale bounds of a regression, in the inputs' units (u-space: standard deviations)."""
CLASSIFIER_LENGTH_SCALE_BOUNDS = (0.25, 5e1)
"""Length-scale bounds of a classifier. Labels that are separable let the likelihood prefer a
latent that spikes at each 1 and says nothing between them (measured on the boundary tests'
departure problem: length 0.05 on one axis after 146 flights, P(poor) from 0.243 to 0.222); a
region thinner than a quarter of a standard deviation cannot be learned from a few hundred
points anyway."""
CONSTANT_BOUNDS = (1e-2, 1e2)
"""Signal-variance bounds of a regression, relative to the normalized targets. [1]"""
CLASSIFIER_CONSTANT_BOUNDS = (1e-2, 1e1)
"""Latent-variance bounds of a classifier: a separable region always asks for a larger latent
scale, and with it the latent's uncertainty (measured on a half-space region in 6-D: 82-100 % of
a pool with U < 1.96 at bounds of 1e2-1e3, 9-17 % at 10). [1]"""
CLASSIFIER_BIAS_BOUNDS = (1e-2, 1e1)
"""Bounds of the variance of a classifier's constant offset (its prior sd up to sqrt(10)). [1]"""
NOISE_BOUNDS = (1e-8, 1e-2)
"""White-noise variance bounds of a regression, relative to the normalized targets. [1]"""
JITTER = 1e-10
"""Added to a regression's diagonal beside the fitted noise. [1]"""
FIT_MAX_ITERATIONS = 200
"""L-BFGS-B iterations of each start of a fit, at most."""
PREDICT_CHUNK = 1_000
"""Points per block of a prediction (memory and speed only: the bits do not depend on it). A
block of 1000 points against a few hundred training points stays in the CPU's cache: measured on
(40 000, 6) points against 174, the mean took 0.12 s against 0.18 s with blocks of 5000."""
LAPLACE_MAX_ITERATIONS = 100
LAPLACE_TOLERANCE = 1e-10
_SQRT5 = math.sqrt(5.0)


def matern52(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Matern nu = 5/2 correlation of points already divided by their length scales, (n, d) and
    (m, d) -> (n, m): ``(1 + s + s^2 / 3) exp(-s)``, ``s = sqrt(5) |a - b|``. [1]"""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    s = np.zeros((len(a), len(b)))
    diff = np.empty_like(s)
    for axis in range(a.shape[1]):  # elementwise, in axis order: the same bits anywhere
        # the first axis straight into s (0 + x is x: the bits of a sum from zero)
        out = s if axis == 0 else diff
        np.subtract(a[:, axis, None], b[None, :, axis], out=out)
        out *= out
        if axis:
            s += diff
    np.sqrt(s, out=s)
    s *= _SQRT5
    k = s * s
    k /= 3.0
    k += s
    k += 1.0
    np.negative(s, out=s)
    np.exp(s, out=s)
    k *= s
    return k


def cholesky(a: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor of a symmetric positive definite matrix, without LAPACK (see the
    module doc). Raises ``numpy.linalg.LinAlgError`` where it is not positive definite."""
    a = np.asarray(a, float)
    n = len(a)
    low = np.zeros((n, n))
    for j in range(n):
        row = low[j, :j]
        d = a[j, j] - np.einsum("i,i->", row, row)
        if not d > 0:
            raise np.linalg.LinAlgError(f"the matrix is not positive definite (pivot {j})")
        low[j, j] = math.sqrt(d)
        if j + 1 < n:
            low[j + 1:, j] = (a[j + 1:, j] - np.einsum("ik,k->i", low[j + 1:, :j], row)) / low[j, j]
    return low


def solve_lower(low: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``x`` with ``low @ x = b`` (forward substitution; `b` a vector or a matrix), no BLAS."""
    x = np.array(b, dtype=float)
    for i in range(len(low)):
        x[i] -= np.einsum("k,k...->...", low[i, :i], x[:i])
        x[i] /= low[i, i]
    return x


def solve_upper(low: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``x`` with ``low.T @ x = b`` (back substitution with the transpose of a lower factor)."""
    x = np.array(b, dtype=float)
    for i in range(len(low) - 1, -1, -1):
        x[i] -= np.einsum("k,k...->...", low[i + 1:, i], x[i + 1:])
        x[i] /= low[i, i]
    return x


def _matvec(k: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.einsum("ij,j->i", k, x)


def laplace_mode(k: np.ndarray, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Laplace's approximation of a logistic GP classifier (Rasmussen & Williams, Algorithm 3.1):
    Newton steps to the posterior mode of the latent, prior covariance `k`, 0/1 `labels`.
    Returns (labels - pi at the mode, sqrt(W), the lower Cholesky factor of B)."""
    n = len(labels)
    f = np.zeros(n)
    sign = 2.0 * labels - 1.0
    objective = -np.inf
    for _ in range(LAPLACE_MAX_ITERATIONS):
        pi = expit(f)
        w = pi * (1.0 - pi)
        root_w = np.sqrt(w)
        low = cholesky(np.eye(n) + root_w[:, None] * k * root_w[None, :])
        b = w * f + (labels - pi)
        a = b - root_w * solve_upper(low, solve_lower(low, root_w * _matvec(k, b)))
        f = _matvec(k, a)
        new = -0.5 * np.einsum("i,i->", a, f) + float(np.sum(log_expit(sign * f)))
        if new - objective < LAPLACE_TOLERANCE:
            break
        objective = new
    pi = expit(f)
    root_w = np.sqrt(pi * (1.0 - pi))
    return labels - pi, root_w, cholesky(np.eye(n) + root_w[:, None] * k * root_w[None, :])


def _optimizer(obj_func, initial_theta, bounds):
    """scikit-learn's optimizer hook: L-BFGS-B with at most FIT_MAX_ITERATIONS iterations."""
    result = minimize(obj_func, initial_theta, method="L-BFGS-B", jac=True, bounds=bounds,
                      options={"maxiter": FIT_MAX_ITERATIONS})
    return result.x, result.fun


@dataclass(frozen=True)
class GaussianProcess:
    """One Gaussian process with fixed hyperparameters on training points `u` (n, d), predicting
    a latent mean and standard deviation (see the module doc).

    Build it with :meth:`fixed` (given hyperparameters) or :meth:`fitted` (maximum likelihood).
    """

    kind: str
    """``"regression"`` or ``"classification"``."""
    constant: float
    """Signal variance of the latent (of the normalized targets for a regression). [1]"""
    length_scale: tuple[float, ...]
    """Matern length scale of each input axis. [input units]"""
    noise: float
    """White-noise variance relative to the normalized targets (a nugget; 0 for a classifier). [1]"""
    bias: float
    """Variance of a constant added to the kernel (a classifier's learned offset; 0 for a
    regression). [1]"""
    mean: float
    """Prior mean of a regression's targets (0 for a classifier). [target units]"""
    log_marginal_likelihood: float
    """Of the fitted hyperparameters (NaN for a rebuilt model). [1]"""
    _state: tuple = field(repr=False, compare=False)

    @classmethod
    def fixed(cls, kind: str, u, y, constant: float, length_scale, noise: float = 0.0, bias: float = 0.0,
              mean: float = 0.0, lml: float = math.nan) -> GaussianProcess:
        """The process with these hyperparameters on (u, y): the one way one is built. `y`: the
        regression's targets, or the classifier's 0/1 labels."""
        length = np.asarray(length_scale, float)
        y = np.asarray(y, float)
        scaled = np.asarray(u, float) / length
        k = matern52(scaled, scaled)
        k *= constant
        k += bias
        if kind == "regression":
            centred = y - mean
            scale = float(np.sqrt(np.mean(centred * centred)))
            scale = scale if scale > 0 else 1.0
            k[np.diag_indices_from(k)] += noise + JITTER
            low = cholesky(k)
            alpha = solve_upper(low, solve_lower(low, centred / scale))
            project = solve_lower(low, np.eye(len(y))).T.copy()
        elif kind == "classification":
            scale, mean = 1.0, 0.0
            alpha, root_w, low = laplace_mode(k, y)
            project = (solve_lower(low, np.eye(len(y))) * root_w[None, :]).T.copy()
        else:
            raise ValueError(f"kind must be one of {KINDS}; got {kind!r}")
        state = (scaled, alpha, project, scale, length)
        return cls(kind, float(constant), tuple(float(v) for v in length), float(noise), float(bias), float(mean),
                   float(lml), state)

    @classmethod
    def fitted(cls, kind: str, u, y, start: GaussianProcess | None = None, random_state: int = 0,
               restarts: int = 2, mean: float = 0.0) -> GaussianProcess:
        """Hyperparameters by maximum likelihood (from `start`'s values, or unit values, plus
        `restarts` random starts drawn with `random_state`; see the module doc), then
        :meth:`fixed`. `mean`: a regression's prior mean."""
        # scikit-learn is imported here, not at the top: the analysis imports this module to
        # rebuild a stored model (:meth:`fixed`) and must not load scikit-learn for it

        u = np.asarray(u, float)
        y = np.asarray(y, float)
        regression = kind == "regression"
        bounds = CONSTANT_BOUNDS if regression else CLASSIFIER_CONSTANT_BOUNDS
        length_bounds = LENGTH_SCALE_BOUNDS if regression else CLASSIFIER_LENGTH_SCALE_BOUNDS
        if start is None:
            constant, length, noise, bias = 1.0, np.ones(u.shape[1]), 1e-6, 1.0
        else:
            constant = float(np.clip(start.constant, *bounds))
            length = np.clip(np.asarray(start.length_scale, float), *length_bounds)
            noise = float(np.clip(start.noise, *NOISE_BOUNDS))
            bias = float(np.clip(start.bias, *CLASSIFIER_BIAS_BOUNDS))
        kernel = ConstantKernel(constant, bounds) * Matern(length, length_bounds, nu=MATERN_NU)
        with warnings.catch_warnings():
            # a hyperparameter at its bound (a flat axis, no noise) is expected here, not a fault
            warnings.simplefilter("ignore", ConvergenceWarning)
            if regression:
                centred = y - mean
                scale = float(np.sqrt(np.mean(centred * centred))) or 1.0
                gp = GaussianProcessRegressor(
                    kernel=kernel + WhiteKernel(noise, NOISE_BOUNDS), alpha=JITTER, normalize_y=False,
                    optimizer=_optimizer, n_restarts_optimizer=restarts, random_state=random_state,
                ).fit(u, centred / scale)
                k = gp.kernel_
                return cls.fixed(kind, u, y, float(k.k1.k1.constant_value), np.atleast_1d(k.k1.k2.length_scale),
                                 float(k.k2.noise_level), 0.0, mean, float(gp.log_marginal_likelihood_value_))
            if kind != "classification":
                raise ValueError(f"kind must be one of {KINDS}; got {kind!r}")
            gp = GaussianProcessClassifier(
                kernel=kernel + ConstantKernel(bias, CLASSIFIER_BIAS_BOUNDS), optimizer=_optimizer,
                n_restarts_optimizer=restarts, random_state=random_state,
            ).fit(u, y.astype(int))
            k = gp.kernel_
            return cls.fixed(kind, u, y, float(k.k1.k1.constant_value), np.atleast_1d(k.k1.k2.length_scale), 0.0,
                             float(k.k2.constant_value), 0.0, float(gp.log_marginal_likelihood_value_))

    @property
    def scale(self) -> float:
        """The regression's target scale: the root mean square of its targets about `mean`. [target units]"""
        return self._state[3]

    @property
    def prior_sd(self) -> float:
        """Prior standard deviation of the latent: no posterior one exceeds it. [target units]"""
        return math.sqrt(self.constant + self.bias) * self.scale

    @property
    def n_train(self) -> int:
        return len(self._state[0])

    def covariance(self, a, b) -> np.ndarray:
        """The prior covariance (``constant * Matern + bias``, no noise) between the rows of `a`
        (n, d) and `b` (m, d), in normalized units. [1]"""
        length = self._state[4]
        k = matern52(np.asarray(a, float) / length, np.asarray(b, float) / length)
        k *= self.constant
        k += self.bias
        return k

    def _cross(self, u: np.ndarray) -> np.ndarray:
        scaled, length = self._state[0], self._state[4]
        k = matern52(u / length, scaled)
        k *= self.constant
        k += self.bias
        return k

    def latent_mean(self, u) -> np.ndarray:
        """Posterior mean of the latent at points (n, d) (cheaper than :meth:`latent`). [target units]"""
        u = np.atleast_2d(np.asarray(u, float))
        alpha = self._state[1]
        mu = np.empty(len(u))
        for start in range(0, len(u), PREDICT_CHUNK):
            part = slice(start, start + PREDICT_CHUNK)
            mu[part] = _matvec(self._cross(u[part]), alpha)
        return mu * self.scale + self.mean

    def latent(self, u) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and standard deviation of the latent at points (n, d): a regression's
        target [target units], or a classifier's log-odds of a 1 [1]."""
        u = np.atleast_2d(np.asarray(u, float))
        _, alpha, project, scale, _ = self._state
        mu = np.empty(len(u))
        var = np.empty(len(u))
        for start in range(0, len(u), PREDICT_CHUNK):
            part = slice(start, start + PREDICT_CHUNK)
            k = self._cross(u[part])
            mu[part] = _matvec(k, alpha)
            v = np.einsum("ij,jk->ik", k, project)
            var[part] = self.constant + self.bias - np.einsum("ij,ij->i", v, v)
        np.maximum(var, 0.0, out=var)
        return mu * scale + self.mean, np.sqrt(var) * scale

    def whitened(self, u) -> np.ndarray:
        """``L^-1 k(X, u)`` (n_train, n) of a regression (``L`` the factor of the training
        covariance), in normalized units: the posterior covariance of points ``a`` and ``b`` is
        ``covariance(a, b) - whitened(a).T @ whitened(b)``."""
        u = np.atleast_2d(np.asarray(u, float))
        return np.einsum("ij,jk->ki", self._cross(u), self._state[2])

    def to_dict(self) -> dict:
        """The hyperparameters as JSON-ready data (with the training rows, :meth:`fixed` rebuilds
        the process from them)."""
        lml = self.log_marginal_likelihood
        return {
            "kind": self.kind,
            "constant": self.constant,
            "length_scale": list(self.length_scale),
            "noise": self.noise,
            "bias": self.bias,
            "nu": MATERN_NU,
            "jitter": JITTER if self.kind == "regression" else 0.0,
            "log_marginal_likelihood": lml if math.isfinite(lml) else None,
        }
