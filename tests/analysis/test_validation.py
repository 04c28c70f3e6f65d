"""Wilson intervals, and validate_region, which judges a region's validation campaign against the
region's claimed densities."""

import numpy as np
import pytest

from hfsim.analysis.boxes import Box
from hfsim.analysis.synthetic import PLANTED_BOX
from hfsim.analysis.validation import wilson_interval
from hfsim.errors import ConfigError
from hfsim.factors import table1_population

PAPER = {
    "campaign": {"name": "paper", "scenario": "paper", "aircraft": "f16", "runs": 500, "seed": 2014, "design": "mc"},
    "output": {"trajectories": True, "trajectory_rate_hz": 2.0},
    "factors": {name: spec.to_dict() for name, spec in table1_population().items()},
}
# the paper's validation box (section 4.3, with e_theta in [0, 0.02] rad; see NOTES.md)
PAPER_BOX = Box({
    "pitch_observation_error_rad": (0.0, 0.02),
    "dwell_time_s": (0.0, 0.45),
    "elevator_motor_error_deg": (-0.08, 0.08),
})


def test_wilson_interval():
    lo, hi = wilson_interval(494, 500)
    assert lo < 494 / 500 < hi and hi < 1
    assert wilson_interval(0, 10)[0] == 0.0


# --- validate_region: one row of validations.csv per region ---------------------------------------


def _planted_region(labels):
    from hfsim.analysis.regions import as_region, held_out_stats

    box = Box({k: PLANTED_BOX[k] for k in ("pitch_observation_error_rad", "dwell_time_s", "elevator_motor_error_deg")},
              method="manual", fpm_m=2.0)
    held = held_out_stats(labels, lambda lab: box, folds=5, seed=0)  # a fixed box: held out = in sample
    return as_region(box, name="planted").with_stats(labels, held_out=held)


def test_validate_region_compares_with_the_claimed_densities(tmp_path, planted_labels):
    import pandas as pd

    from hfsim.analysis.regions import sample_region
    from hfsim.analysis.validation import VALIDATION_COLUMNS, validate_region, validation_table, write_validations

    region = _planted_region(planted_labels)
    from hfsim.analysis.synthetic import planted_fpi_m

    factors = sample_region(region, table1_population(), 400, np.random.default_rng(5))
    # the validation runs: the sampled factors, the planted model's FPI
    runs = factors.assign(run_id=np.arange(400), fpi_m=planted_fpi_m(factors, np.random.default_rng(6)), status="ok")
    v = validate_region(region, runs)
    assert v.runs == 400 and v.runs_outside == 0 and v.fpm_m == 2.0
    assert v.ci_low < v.good_ratio < v.ci_high
    # drawn from the population inside the box, the campaign's good ratio is the box's density
    assert v.good_ratio == pytest.approx(region.density_held_out, abs=0.05)
    assert v.p_value_held_out > 0.01
    row = v.row()
    assert row["region"] == "planted" and row["restrictions"].startswith("t_d in [0.05, 0.35] s; e_theta in")
    table = validation_table([v, v])
    assert list(table.columns[:10]) == VALIDATION_COLUMNS
    path = write_validations([v], tmp_path)
    assert path.name == "validations.csv"
    back = pd.read_csv(path)
    assert list(back.columns[:10]) == VALIDATION_COLUMNS and back.loc[0, "runs"] == 400
    assert {"p_value_in_sample", "p_value_held_out", "runs_outside", "interval"} <= set(back.columns)


def test_validate_region_detects_a_claim_the_campaign_does_not_bear_out(planted_labels):
    from hfsim.analysis.regions import Region
    from hfsim.analysis.validation import validate_region

    region = Region("claims", {"pitch_observation_error_rad": (-0.012, 0.012)}, fpm_m=2.0,
                    stats={"density": 0.99, "coverage": 0.9}, held_out={"density": 0.99})
    v = validate_region(region, planted_labels)  # the original runs inside: about 40 % good
    assert v.good_ratio < 0.6 and v.p_value_held_out < 1e-10 and v.p_value_in_sample < 1e-10
    assert v.runs_outside == int((~region.contains(planted_labels.runs)).sum()) > 0


def test_binomial_test_error_rate_under_the_null():
    # a two-sided exact test at 5 %: under the null it rejects at most 5 % of the time
    from hfsim.analysis.validation import binomial_p_value

    rng = np.random.default_rng(0)
    k = rng.binomial(200, 0.9, size=2000)
    rate = np.mean([binomial_p_value(int(x), 200, 0.9) < 0.05 for x in k])
    assert rate <= 0.05 + 2 * np.sqrt(0.05 * 0.95 / 2000)


def test_validate_region_needs_an_fpm(planted_dir):
    from hfsim.analysis.regions import paper_region
    from hfsim.analysis.validation import validate_region

    with pytest.raises(ConfigError, match=r"^fpm_m must be given \(region 'paper' carries no FPM\); got None$"):
        validate_region(paper_region(), planted_dir)
