"""Region claims predict their validations: calibration on planted populations that fly nothing.

Each of 120 populations is 500 runs of the blurred band (`noisy_band_fpi_m`: the paper campaign's
shape, half the runs good, a known P(good | x)); the oblique region and the PRIM box found on it
claim a density with a 95 % interval (`held_out_stats`, as `hfsim analyze`); a 300-pilot
validation campaign is drawn inside each region (`claim_calibration`). A calibrated claim's
interval covers the region's true density, and the campaign's good ratio falls where the claim
predicts it (`claim_holds`), each in at least 95 % of populations.

Pass band: at least 108 of 120 (90 %). A method whose rate is exactly 95 % fails it with
probability P(Binomial(120, 0.95) <= 107) = 0.7 % (<= 1 %). The populations are independent
(seeds 0..119). Measured (the module note of hfsim.analysis.regions): the former claim, the pooled
held-out density of the fold regions with its Wilson interval, covers the truth in 85 % (oblique)
and 90 % (PRIM) of 60 such populations, which this band fails.
"""

from __future__ import annotations

import math

import pytest

from hfsim.analysis.validation import claim_calibration

POPULATIONS = 120
PASS = math.ceil(0.9 * POPULATIONS)  # 108


def _check(method):
    table = claim_calibration(method, populations=POPULATIONS, seed=0)
    assert len(table) >= POPULATIONS - 2  # a region is found on (nearly) every population
    covered = int(((table.claim_low <= table.truth) & (table.truth <= table.claim_high)).sum())
    holds = int(table.claim_holds.sum())
    need = PASS - (POPULATIONS - len(table))
    assert covered >= need, f"{method}: the claim covers the true density in {covered} of {len(table)}"
    assert holds >= need, f"{method}: the validation bears the claim out in {holds} of {len(table)}"
    # the claim is the region's density, not an optimistic one (PRIM's in-sample density is 0.04 high):
    # the mean error of 120 claims has a standard error near 0.002, so 0.02 fails an unbiased claim ~never
    assert abs(float((table.claim - table.truth).mean())) < 0.02


@pytest.mark.slow
def test_oblique_region_claims_are_calibrated():
    _check("oblique")


@pytest.mark.slow
def test_prim_box_claims_are_calibrated():
    _check("prim")
