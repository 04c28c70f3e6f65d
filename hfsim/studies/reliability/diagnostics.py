"""Diagnostics of a rare-event estimate: is its CoV to be believed?

* ``ess``: Kish's effective sample size of the failure samples' weights, ``(sum w)^2 / sum w^2``
  (subset simulation: the last level's failures over ``1 + gamma``);
* ``largest_weight_share``: the largest failure weight over their sum (importance sampling);
* ``level0_failure_share`` (subset simulation): for the departed failures of the last level and
  for its poor ones without departure, the share that descend from a failure already seen at
  level 0; the larger of the two (:func:`.levels.level0_failure_share`). Near 1, the levels
  never reached those failures: they only carried level 0's plain Monte Carlo count forward, and
  the CoV they report understates the error. On the island problem at P = 2e-3 (seeds 0-7 where
  level 0 saw a departure) it was 0.80-0.98 on the FPI alone and 0.25-0.54 on the margin score;
* ``failure_clusters``: the number of clusters of the distinct failure points in u-space, by
  DBSCAN with a fixed ``eps = 1.0`` and ``min_samples = 5`` (points in no cluster are not
  counted); a mode with fewer than 5 distinct failure points is not seen.

A study is flagged (``diagnostics_ok`` false, and its summary line says why) when the ESS is
below :data:`MIN_ESS`, the largest weight holds more than :data:`MAX_WEIGHT_SHARE` of the
estimate, or more than :data:`MAX_LEVEL0_SHARE` of subset simulation's failures descend from
level 0's.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CLUSTER_EPS", "CLUSTER_MIN_SAMPLES", "MAX_LEVEL0_SHARE", "MAX_WEIGHT_SHARE", "MIN_ESS",
           "cluster_labels", "ess", "failure_clusters", "largest_weight_share", "verdict"]

CLUSTER_EPS = 1.0
"""DBSCAN's neighbourhood radius in u-space (standard normal units)."""
CLUSTER_MIN_SAMPLES = 5
MIN_ESS = 30.0
MAX_WEIGHT_SHARE = 0.2
MAX_LEVEL0_SHARE = 0.75


def ess(weights: np.ndarray) -> float:
    """Kish's effective sample size of `weights` (0 if they are all zero)."""
    w = np.asarray(weights, dtype=float).ravel()
    s2 = float(np.sum(w * w))
    return float(np.sum(w) ** 2 / s2) if s2 > 0 else 0.0


def largest_weight_share(weights: np.ndarray) -> float:
    """The largest weight over the sum (NaN if they are all zero)."""
    w = np.asarray(weights, dtype=float).ravel()
    total = float(np.sum(w))
    return float(np.max(w) / total) if total > 0 else math.nan


def cluster_labels(u_fail: np.ndarray) -> np.ndarray:
    """DBSCAN's cluster of each failure point (-1: in none), found on the distinct points."""
    u = np.asarray(u_fail, dtype=float).reshape(len(u_fail), -1)
    if len(u) == 0:
        return np.empty(0, dtype=int)
    distinct, inverse = np.unique(u, axis=0, return_inverse=True)
    if len(distinct) < CLUSTER_MIN_SAMPLES:
        return np.full(len(u), -1)
    # optional: scikit-learn brings threadpoolctl; loaded only where failures are clustered
    from sklearn.cluster import DBSCAN

    labels = DBSCAN(eps=CLUSTER_EPS, min_samples=CLUSTER_MIN_SAMPLES).fit(distinct).labels_
    return labels[np.ravel(inverse)]


def failure_clusters(u_fail: np.ndarray) -> int:
    """The number of DBSCAN clusters of the distinct failure points (see the module)."""
    return int(len(set(cluster_labels(u_fail).tolist()) - {-1}))


def verdict(diag: dict) -> list[str]:
    """Why the diagnostics `diag` are poor (empty when they are not)."""
    why = []
    e = diag.get("ess")
    if e is not None and math.isfinite(e) and e < MIN_ESS:
        why.append(f"ESS {e:.0f} < {MIN_ESS:g}")
    share = diag.get("largest_weight_share")
    if share is not None and math.isfinite(share) and share > MAX_WEIGHT_SHARE:
        why.append(f"the largest weight holds {100 * share:.0f} % of the estimate")
    l0 = diag.get("level0_failure_share")
    if l0 is not None and math.isfinite(l0) and l0 > MAX_LEVEL0_SHARE:
        why.append(f"{100 * l0:.0f} % of the failures were found only at level 0 (the levels did not reach them)")
    return why
