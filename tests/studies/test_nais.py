"""NAIS's kernel proposal (no flights): its density, its draws, and the leave-one-out weights."""

import math

import numpy as np
from scipy.stats import multivariate_normal, norm

from hfsim.studies.reliability.nais import _Proposal


def _direct(prop, u, skip=None):
    """The proposal's density written out term by term (centre `skip` left out, renormalised)."""
    keep = np.ones(len(prop.centres), bool)
    if skip is not None:
        keep[skip] = False
    w = prop.weights[keep] / prop.weights[keep].sum()
    cov = np.diag(prop.bandwidth ** 2)
    kde = sum(wi * multivariate_normal(c, cov).pdf(u) for wi, c in zip(w, prop.centres[keep]))
    return (1 - prop.alpha) * kde + prop.alpha * multivariate_normal(np.zeros(u.shape[1])).pdf(u)


def test_the_density_is_the_weighted_kernel_mixture_and_leaves_its_own_centre_out():
    rng = np.random.default_rng(0)
    pts = rng.standard_normal((40, 3)) + 2.0
    w = rng.random(40)
    prop = _Proposal(pts, w / w.sum(), 0.1, rows=np.arange(40))
    u = np.vstack([pts, rng.standard_normal((25, 3))])  # the pooled sample: the centres, then new points
    assert np.allclose(np.exp(prop.log_pdf(u)), _direct(prop, u), rtol=1e-10)
    pooled = np.exp(prop.log_pdf_pooled(u))
    assert np.allclose(pooled[40:], _direct(prop, u[40:]), rtol=1e-10)
    for i in (0, 7, 39):
        assert math.isclose(pooled[i], float(_direct(prop, u[i:i + 1], skip=i)), rel_tol=1e-8)


def test_the_bandwidth_is_silvermans_per_component_and_draws_follow_the_density():
    rng = np.random.default_rng(1)
    pts = rng.standard_normal((200, 2)) * [1.0, 3.0]
    prop = _Proposal(pts, np.full(200, 1 / 200), 0.2)
    factor = (4.0 / (4 * 200)) ** (1 / 6)
    assert np.allclose(prop.bandwidth, pts.std(axis=0, ddof=1) * factor)
    x = prop.draw(40_000, np.random.default_rng(2), 2)
    # the share of draws below 0 in the first component: binomial with n = 40 000, sd <= 0.0025;
    # the band of 0.01 is 4 sd, so a correct sampler fails it with probability < 1e-4
    exact = (0.8 * np.mean(norm.cdf(-pts[:, 0] / prop.bandwidth[0])) + 0.2 * 0.5)
    assert abs(np.mean(x[:, 0] < 0) - exact) < 0.01
