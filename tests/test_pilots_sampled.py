"""hfsim.pilots.sampled: the discrete pilot's scan-cycle spectral radius, and the per-run
``scan_spectral_radius`` column of campaigns (real JSBSim flights, real Parquet)."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from hfsim.campaign import InlineExecutor, load_campaign, run_campaign
from hfsim.dataset import read_runs
from hfsim.pilot import PilotSettings
from hfsim.pilots import settings_from_mapping
from hfsim.pilots.plant import F16_PITCH_PLANT, identified_pitch_plant
from hfsim.pilots.sampled import _radius_by_expm, run_scan_spectral_radius, scan_spectral_radius


def test_the_modal_form_equals_the_state_space_form_with_expm():
    rng = np.random.default_rng(7)
    for _ in range(100):
        td, rt = rng.uniform(0.05, 1.0), rng.uniform(0.05, 1.2)
        s = PilotSettings(pitch_kp_deg_per_deg=rng.uniform(0.5, 4.0), pitch_ki_deg_per_deg_s=rng.uniform(0, 2),
                          neuromuscular_time_constant_s=rng.uniform(0.05, 0.6))
        assert scan_spectral_radius(td, rt, settings=s) == pytest.approx(
            _radius_by_expm(td, rt, s, F16_PITCH_PLANT), rel=1e-9)
    # a lag on a plant pole (1/5.23 s) takes the expm form: still the same number
    s = PilotSettings(neuromuscular_time_constant_s=1 / 5.23)
    assert scan_spectral_radius(0.3, 0.3, settings=s) == _radius_by_expm(0.3, 0.3, s, F16_PITCH_PLANT)


def test_the_per_run_radius_applies_to_the_printed_discrete_law_on_an_identified_plant():
    factors = {"dwell_time_s": 0.5, "reaction_time_s": 0.4}
    assert run_scan_spectral_radius(PilotSettings(), factors, F16_PITCH_PLANT) == scan_spectral_radius(0.5, 0.4)
    assert run_scan_spectral_radius(PilotSettings(law="integral"), factors, F16_PITCH_PLANT) is None
    assert run_scan_spectral_radius(settings_from_mapping({"model": "crossover"}), factors, F16_PITCH_PLANT) is None
    assert run_scan_spectral_radius(PilotSettings(), factors, None) is None
    assert identified_pitch_plant("f16") is F16_PITCH_PLANT
    assert identified_pitch_plant("f16", {"pitch_sas_gain": 1.0}) is None and identified_pitch_plant("c172") is None


def _campaign(tmp_path, pilot: str = ""):
    path = tmp_path / "c.toml"
    path.write_text(f'[campaign]\nname = "c"\nruns = 3\nseed = 5\n[output]\ntrajectories = false\n{pilot}')
    return load_campaign(path)


@pytest.mark.slow
@pytest.mark.jsbsim
def test_a_discrete_campaign_records_each_runs_radius_and_a_continuous_one_null(tmp_path):
    with InlineExecutor() as ex:
        out = run_campaign(_campaign(tmp_path), tmp_path / "d", ex, quiet=True)
        runs = read_runs(out).to_pandas()
        assert runs.status.eq("ok").all()
        for row in runs.itertuples():
            assert row.scan_spectral_radius == scan_spectral_radius(row.dwell_time_s, row.reaction_time_s)
        out = run_campaign(_campaign(tmp_path, '[pilot]\nmodel = "crossover"\n'), tmp_path / "x", ex, quiet=True)
        assert read_runs(out).column("scan_spectral_radius").null_count == 3


def test_a_dataset_flown_before_the_column_stays_readable(tmp_path):
    """Shards without ``scan_spectral_radius`` (an older dataset) read; mixed with newer shards
    the column is null for their rows."""
    import pyarrow as pa

    from campaign.fakes import FAKE

    config = _campaign(tmp_path).replace(flyer=FAKE)
    with InlineExecutor() as ex:
        out = run_campaign(config, tmp_path / "d", ex, quiet=True, shard_runs=1, merge=False)
    parts = sorted((out / "runs").glob("part-*.parquet"))
    assert len(parts) == 3
    first = pq.read_table(parts[0])
    pq.write_table(first.drop(["scan_spectral_radius"]).replace_schema_metadata(first.schema.metadata), parts[0])
    runs = read_runs(out)
    assert runs.num_rows == 3 and runs.column("scan_spectral_radius").type == pa.float64()
    for part in parts[1:]:
        table = pq.read_table(part)
        pq.write_table(table.drop(["scan_spectral_radius"]).replace_schema_metadata(table.schema.metadata), part)
    assert "scan_spectral_radius" not in read_runs(out).column_names
