"""Binomial intervals and tests that the region statistics and the validation table use."""

from __future__ import annotations

import math

from scipy.stats import binomtest

__all__ = ["binomial_p_value", "wilson_interval"]


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n (NaN, NaN for n = 0)."""
    if n == 0:
        return (float("nan"), float("nan"))
    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def binomial_p_value(k: int, n: int, p: float | None) -> float:
    """Two-sided exact binomial test of k successes in n against the proportion p (NaN if undefined).

    Under the null (the true proportion is p) it rejects at level a at most a of the time.
    """
    if n == 0 or p is None or not math.isfinite(p) or not 0 <= p <= 1:
        return float("nan")
    return float(binomtest(int(k), int(n), float(p), alternative="two-sided").pvalue)
