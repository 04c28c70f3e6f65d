"""The analysis's reader at scale (issue 25): row group by row group, only the columns it uses,
and the same analysis as the whole runs table read into memory."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from hfsim.analysis import kde_ranking as kr
from hfsim.analysis import label_runs, prim_box, rank_factors
from hfsim.analysis.boxes import subset_labels
from hfsim.analysis.synthetic import synthetic_runs, write_synthetic_dataset
from hfsim.dataset import Dataset, load_dataset, read_manifest, read_runs
from hfsim.errors import DatasetError, HfsimError

RUNS = 100_000


@pytest.fixture(scope="module")
def scattered(tmp_path_factory):
    """1e5 planted runs in 3 shards of many row groups, the shards' run ids out of order."""
    folder = tmp_path_factory.mktemp("scattered")
    frame = synthetic_runs(RUNS, seed=3, failed_fraction=0.01)
    write_synthetic_dataset(folder, frame.iloc[:10], seed=3)  # the manifest and the layout
    for old in (folder / "runs").glob("*.parquet"):
        old.unlink()
    cuts = [(60_000, RUNS), (0, 25_000), (25_000, 60_000)]
    for i, (a, b) in enumerate(cuts):
        part = frame.iloc[a:b].sample(frac=1.0, random_state=i)  # rows out of order within a shard too
        pq.write_table(pa.Table.from_pandas(part, preserve_index=False), folder / "runs" / f"part-{i:05d}.parquet",
                       row_group_size=7_000)
    return folder


def _in_memory(folder) -> Dataset:
    """The whole runs table read at once (every column), as the analysis read it before."""
    return Dataset.from_frame(read_runs(folder).to_pandas(), path=folder, manifest=read_manifest(folder))


def test_the_reader_reads_the_analysis_columns_only_and_no_strings_but_status(scattered):
    assert pq.ParquetFile(scattered / "runs" / "part-00000.parquet").metadata.num_row_groups == 6
    ds = load_dataset(scattered)
    assert "error" not in ds.runs.columns and "seed_entropy" not in ds.runs.columns
    assert isinstance(ds.runs["status"].dtype, pd.CategoricalDtype)
    assert list(ds.runs["run_id"]) == list(range(RUNS))
    assert load_dataset(scattered, columns=("error",)).runs["error"].notna().sum() > 0


def test_streamed_and_in_memory_analyses_are_equal_on_1e5_runs(scattered):
    """Equal, not within a tolerance: the same runs in the same order give the same numbers."""
    streamed, whole = load_dataset(scattered), _in_memory(scattered)
    columns = [c for c in streamed.runs.columns if c != "status"]
    pd.testing.assert_frame_equal(streamed.runs[columns], whole.runs[columns], check_exact=True)
    assert list(streamed.runs["status"].astype(str)) == list(whole.runs["status"])
    assert streamed.factors == whole.factors and streamed.manifest["counts"] == {
        s: int((whole.runs["status"] == s).sum()) for s in ("ok", "departed", "failed")}
    a, b = label_runs(streamed), label_runs(whole)
    assert a.fpm_m == b.fpm_m and np.array_equal(a.good, b.good)
    ra = rank_factors(a, n_bootstrap=20, n_permutations=20, seed=1).to_frame()
    rb = rank_factors(b, n_bootstrap=20, n_permutations=20, seed=1).to_frame()
    pd.testing.assert_frame_equal(ra, rb, check_exact=True)
    pa_, pb = prim_box(a, seed=2, max_runs=20_000), prim_box(b, seed=2, max_runs=20_000)  # stats over all runs
    assert pa_.box.limits == pb.box.limits and pa_.box.stats == pb.box.stats


def test_a_run_in_two_row_groups_of_one_shard_is_named_as_before(tmp_path):
    frame = synthetic_runs(40, seed=1)
    frame.loc[30, "run_id"] = 5
    write_synthetic_dataset(tmp_path, frame, shards=1)
    shard = tmp_path / "runs" / "part-00000.parquet"
    pq.write_table(pa.Table.from_pandas(frame, preserve_index=False), shard, row_group_size=10)
    message = f"run 5 of {str(tmp_path)!r} is twice in part-00000.parquet; the dataset is damaged: move one of them out of the folder"
    for read in (load_dataset, read_runs):
        with pytest.raises(DatasetError) as info:
            read(tmp_path)
        assert str(info.value) == message


def test_a_run_in_two_shards_is_named_as_before(tmp_path):
    frame = synthetic_runs(40, seed=1)
    frame.loc[30, "run_id"] = 5
    write_synthetic_dataset(tmp_path, frame, shards=2)
    with pytest.raises(DatasetError, match=r"run 5 of .* is in two shards, part-00000.parquet and part-00001.parquet"):
        load_dataset(tmp_path)


def test_an_unknown_status_in_a_row_group_is_named_as_before(tmp_path):
    frame = synthetic_runs(40, seed=1)
    frame.loc[33, "status"] = "crashed"
    write_synthetic_dataset(tmp_path, frame, shards=1)
    with pytest.raises(DatasetError, match=r"status in .*part-00000.parquet' must be one of ok, departed, failed; "
                                           r"got 'crashed'"):
        load_dataset(tmp_path)


@pytest.mark.parametrize("poor_fraction", [0.5, 0.95])
def test_the_ranking_streamed_over_row_groups_equals_the_in_memory_one_on_1e5_runs(scattered, poor_fraction):
    """Exactly, not within a tolerance: the same grids and bin counts (at 0.95 the good class has
    about 4,900 runs, so its bootstrap draws runs by their nodes, which the stream orders by run id)."""
    labels = label_runs(load_dataset(scattered), poor_fraction=poor_fraction)
    for name, b in kr._stream_bins(labels, labels.factors).items():
        a = kr._bin_factor(labels.runs[name].to_numpy(float), labels.good, labels.dataset.supports[name])
        for part in ("grid", "counts_good", "counts_poor", "nodes_good", "nodes_poor"):
            small = part.startswith("nodes") and getattr(a, part).size > kr._DIRECT_RUNS
            assert small or np.array_equal(getattr(a, part), getattr(b, part)), (name, part)
        assert (a.dx, a.reflect_low, a.reflect_high) == (b.dx, b.reflect_low, b.reflect_high)
    kw = dict(n_bootstrap=20, n_permutations=20, seed=1)
    streamed = rank_factors(labels, stream=True, **kw).to_frame()
    pd.testing.assert_frame_equal(streamed, rank_factors(labels, stream=False, **kw).to_frame(), check_exact=True)


def test_the_streamed_ranking_holds_one_row_group_and_is_chosen_above_its_size(scattered, monkeypatch):
    labels = label_runs(load_dataset(scattered))
    sizes = [good.size for _, good, _ in kr._stream_chunks(labels, labels.factors)]
    assert max(sizes) <= 7_000 and sum(sizes) == len(labels.runs)
    calls = []
    real = kr._stream_bins
    monkeypatch.setattr(kr, "_stream_bins", lambda *a: calls.append(1) or real(*a))
    rank_factors(labels, n_bootstrap=10, n_permutations=10)
    assert not calls  # 1e5 runs: in memory
    monkeypatch.setattr(kr, "STREAM_ABOVE_RUNS", 50_000)
    rank_factors(labels, n_bootstrap=10, n_permutations=10)
    assert calls == [1]


def test_labels_of_part_of_a_folder_are_not_streamed(scattered):
    labels = label_runs(load_dataset(scattered))
    part = subset_labels(labels, np.arange(0, len(labels.runs), 3))
    assert kr._stream_bins(part, part.factors) is None
    with pytest.raises(HfsimError) as info:
        rank_factors(part, stream=True, n_bootstrap=10, n_permutations=10)
    assert str(info.value) == "stream must be False for labels that are not those of a whole dataset folder; got True"
    rank_factors(part, stream=None, n_bootstrap=10, n_permutations=10)  # the auto choice reads the labels' columns


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 8, 101, 1000])
def test_the_streamed_quartiles_are_numpys_bit_for_bit(n):
    rng = np.random.default_rng(n)
    for x in (rng.normal(size=n), np.round(rng.normal(size=n), 1)):  # ties too
        s = np.sort(x)
        got = [kr._lerp(s[a], s[b], t) for a, b, t in kr._percentile_ranks(n)]
        assert got == list(np.percentile(x, [75, 25]))
