"""The sorted-column peel of PRIM against the direct one: every step's bounds and counts equal."""

import numpy as np
import pytest

from hfsim.analysis.boxes import _peel


def _direct_peel(x, y, alpha, min_mass):
    """PRIM's peel as written before the sorted columns: numpy's quantiles and means of the runs
    still inside, recomputed at every step."""
    n, d = x.shape
    lower, upper = np.full(d, -np.inf), np.full(d, np.inf)
    idx = np.arange(n)
    trajectory, counts = [(lower.copy(), upper.copy())], [(n, int(y.sum()))]
    while True:
        xi, yi = x[idx], y[idx]
        best = None
        bounds = np.quantile(xi, (alpha, 1.0 - alpha), axis=0, method="linear")
        for j in range(d):
            for side, bound in (("low", float(bounds[0, j])), ("high", float(bounds[1, j]))):
                keep = xi[:, j] >= bound if side == "low" else xi[:, j] <= bound
                kept = int(keep.sum())
                if kept == idx.size or kept < min_mass * n or kept == 0:
                    continue
                dens = float(yi[keep].mean())
                if best is None or (dens, kept) > (best[0], best[1]):
                    best = (dens, kept, j, side, bound, keep)
        if best is None:
            return trajectory, counts
        _, _, j, side, bound, keep = best
        (lower if side == "low" else upper)[j] = bound
        idx = idx[keep]
        trajectory.append((lower.copy(), upper.copy()))
        counts.append((idx.size, int(y[idx].sum())))


@pytest.mark.parametrize("n, ties, alpha, min_mass", [
    (500, False, 0.05, 0.05), (3000, False, 0.1, 0.02), (2000, True, 0.05, 0.05), (777, True, 0.2, 0.1),
    (40, False, 0.05, 0.05),
])
def test_sorted_peel_equals_direct_peel(n, ties, alpha, min_mass):
    rng = np.random.default_rng(n)
    x = rng.uniform(-1, 1, (n, 4))
    if ties:  # discrete levels: many equal values at the quantiles
        x[:, :2] = np.round(x[:, :2] * 4) / 4
    y = (np.abs(x[:, 0]) < 0.5) & (x[:, 1] > -0.6) | (rng.random(n) < 0.1)
    got, got_counts = _peel(x, y, alpha, min_mass)
    want, want_counts = _direct_peel(x, y, alpha, min_mass)
    assert len(got) == len(want) > 2
    for (lo, hi), (wlo, whi) in zip(got, want):
        assert np.array_equal(lo, wlo) and np.array_equal(hi, whi)  # bit for bit, not approximately
    assert got_counts == want_counts
