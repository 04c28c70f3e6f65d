"""Benchmark: the whole `hfsim analyze` on a synthetic dataset: time and peak memory (targets: 1,000,000 runs in <= 30 s; 10,000,000 in <= 300 s and <= 4 GB).

    python scripts/bench_analyze.py [--runs 1000000] [--workdir DIR] [--bootstrap N] [--permutations N] [--no-checks]
                                    [--nested N [--blocks]]

The peak resident memory and CPU time are those of the `hfsim analyze` process alone (os.wait4's
rusage of that child, what `/usr/bin/time -v` reports). With --workdir, a dataset already
written there with the same number of runs is reused (writing 10,000,000 runs takes minutes).

With --nested N (e.g. --runs 10000000 --nested 1000000), the first N runs (run_id < N) of the
dataset are written as a dataset of their own and analyzed the same way (timed too), and the two
analyses are compared: the same population and, for those N runs, the same draws, so the
comparison is of the analysis at two sizes, not of two unrelated samples. Each difference is
printed beside what sampling alone gives it: for a ranking score, the N-run bootstrap standard
error (the interval's width / 3.92), as sqrt(se_N^2 - se_all^2) since the N runs are part of
all; with --blocks, for every quantity (scores and the PRIM box, which peels all runs), its
standard deviation over the disjoint N-run blocks of the dataset times sqrt(1 - N / runs).

The dataset is the planted model of hfsim.analysis.synthetic written in the real layout (8
Parquet shards) to a temporary folder; writing it is not part of the timed command. The timed
command is the CLI a user runs, in a fresh process (imports and figures included):

    python -m hfsim.cli analyze DIR --out REPORT --bootstrap N --permutations N

with the KDE ranking's default resample counts (hfsim.analysis.kde_ranking.DEFAULT_N_BOOTSTRAP,
DEFAULT_N_PERMUTATIONS: 1000 and 2000) unless given.

What is subsampled at 1,000,000 runs, and the checks printed below that it does not change the
result:

* KDE ranking, bootstrap and permutations: nothing. Runs are binned once per factor onto a
  1024-node grid; the KDEs, resamples (multinomial counts) and permutations (multivariate
  hypergeometric splits) work on the bin counts. Check: binned vs exact KDE distance.
* k-NN (CV of k and the fit): a stratified subsample of 20,000 runs (max_runs). Check: k and
  balanced accuracy on other subsamples and on 100,000 runs; and the balanced accuracy of the
  20,000-run model on all the runs it did not see.
* PRIM: nothing; it peels all usable runs (each factor sorted once, a step O(runs inside)).
  Printed for comparison: PRIM on a 200,000-run stratified subsample and on all runs.
* Scatter figures draw 3,000 random runs (display only).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=1_000_000)
    ap.add_argument("--workdir", type=Path, default=None, help="keep the dataset and report here")
    ap.add_argument("--target-s", type=float, default=None, help="default 30 s up to 1,000,000 runs, else 300 s")
    ap.add_argument("--target-gb", type=float, default=4.0, help="peak resident memory target [GB]")
    ap.add_argument("--no-checks", action="store_true", help="skip the subsampling checks (slow at 10,000,000 runs)")
    ap.add_argument("--nested", type=int, default=0, metavar="N",
                    help="also analyze the first N runs as a dataset of their own, and compare (e.g. 1000000)")
    ap.add_argument("--blocks", action="store_true",
                    help="with --nested N: also the top scores and the PRIM box of every disjoint block of N runs (their spread and bias)")
    from hfsim.analysis.kde_ranking import DEFAULT_N_BOOTSTRAP, DEFAULT_N_PERMUTATIONS

    ap.add_argument("--bootstrap", type=int, default=DEFAULT_N_BOOTSTRAP, help="KDE ranking bootstrap resamples")
    ap.add_argument("--permutations", type=int, default=DEFAULT_N_PERMUTATIONS, help="KDE ranking permutations")
    args = ap.parse_args()
    if args.target_s is None:
        args.target_s = 30.0 if args.runs <= 1_000_000 else 300.0

    from hfsim.analysis.synthetic import write_synthetic_dataset

    tmp = tempfile.TemporaryDirectory(prefix="hfsim-bench-") if args.workdir is None else None
    work = Path(tmp.name) if tmp else args.workdir
    work.mkdir(parents=True, exist_ok=True)
    data, report = work / "dataset", work / "report"
    t = time.perf_counter()
    if _written(data) == args.runs:
        print(f"reusing the {args.runs:,} synthetic runs of {data}")
    else:
        write_synthetic_dataset(data, args.runs, seed=7, shards=8, failed_fraction=0.001)
        print(f"wrote {args.runs:,} synthetic runs in {time.perf_counter() - t:.1f} s (not timed)")

    ok = _timed(data, report, args, args.runs, args.target_s)
    if ok is None:
        return 1
    if args.nested:
        small = _first_runs(data, work / f"first-{args.nested}" / "dataset", args.nested)
        small_ok = _timed(small, small.parent / "report", args, args.nested, 30.0)
        if small_ok is None:
            return 1
        blocks = block_stats(data, args.nested) if args.blocks else None
        agreement(small.parent / "report", report, blocks)
    if not args.no_checks:
        checks(data)
    if tmp:
        tmp.cleanup()
    return 0 if ok else 1


def _timed(data: Path, report: Path, args, runs: int, target_s: float) -> bool | None:
    """`hfsim analyze` of `data` in a fresh process: print its wall and CPU time and peak resident
    memory (wait4's rusage of that process alone, as /usr/bin/time -v); whether both targets are
    met (None: the command failed)."""
    cmd = [sys.executable, "-m", "hfsim.cli", "analyze", str(data), "--out", str(report),
           "--bootstrap", str(args.bootstrap), "--permutations", str(args.permutations)]
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        t = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, text=True)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0), err.seek(0)
        stdout, stderr = out.read(), err.read()
    peak_gb = usage.ru_maxrss * 1024 / 1e9  # kB on Linux
    cpu_s = usage.ru_utime + usage.ru_stime
    if proc.returncode != 0:
        print(stderr)
        return None
    print(stdout.strip())
    steps = (report / "summary.md").read_text().strip().splitlines()[-1]
    ok = wall <= target_s and peak_gb <= args.target_gb
    print(f"\n`hfsim analyze` on {runs:,} runs ({args.bootstrap} bootstrap resamples, {args.permutations} "
          f"permutations): {wall:.1f} s wall, peak resident memory {peak_gb:.2f} GB "
          f"({'PASS' if ok else 'FAIL'}, targets {target_s:.0f} s and {args.target_gb:g} GB)")
    print(f"  CPU time {cpu_s:.1f} s (user + system); load average {load_before:.1f} before, "
          f"{os.getloadavg()[0]:.1f} after (on a shared machine the wall time is the CPU time stretched)")
    print(f"  {steps} (the rest is Python/library imports and the figures)")
    return ok


def _first_runs(data: Path, out: Path, n: int) -> Path:
    """The runs of `data` with run_id < n, written as a dataset of their own at `out` (reused if
    there): a 1e6-run dataset nested in the 1e7-run one, the same population and the same draws."""
    import json

    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    from hfsim.dataset import canonical_hash, shards

    if _written(out) == n:
        print(f"reusing the first {n:,} runs in {out}")
        return out
    (out / "runs").mkdir(parents=True, exist_ok=True)
    counts: dict[str, int] = {}
    for part in shards(data):
        table = pq.read_table(part)
        table = table.filter(pc.less(table.column("run_id"), n))
        if table.num_rows:
            pq.write_table(table, out / "runs" / part.name)
            for status, c in zip(*np.unique(table.column("status").to_numpy(zero_copy_only=False), return_counts=True)):
                counts[str(status)] = counts.get(str(status), 0) + int(c)
    manifest = json.loads((data / "manifest.json").read_text())
    manifest["config"]["campaign"]["runs"] = manifest["runs"] = n
    manifest["config_hash"] = canonical_hash(manifest["config"])
    manifest["status_counts"] = {s: counts.get(s, 0) for s in manifest["status_counts"]}
    manifest["nested_in"] = str(data)
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2))
    print(f"wrote the first {n:,} runs of {data} to {out} (not timed)")
    return out


PRIM_STATS = ("coverage", "density", "mass")


def agreement(small_report: Path, big_report: Path, blocks) -> None:
    """The nested analyses side by side, each difference beside the standard deviation that
    sampling alone gives it. A ranking score: the small analysis's bootstrap standard error se
    (its interval's width / 3.92) times sqrt(1 - n_small / n_all), since the small dataset is part
    of the big one (var(diff) = var_small - var_all for a variance that goes as 1/n). With
    `blocks` (the quantities on each disjoint n_small-run block of the big dataset, from
    `block_stats`), also their measured standard deviation s times the same sqrt(1 - n_small /
    n_all): the sampling sd of the difference, measured instead of bootstrapped. PRIM peels all
    runs (no subsample), so the blocks are its only sampling sd."""
    import json

    import pandas as pd

    rk = [pd.read_csv(r / "ranking.csv").set_index("factor") for r in (small_report, big_report)]
    box = [json.loads((r / "box.json").read_text()) for r in (small_report, big_report)]
    n = [b["stats"]["n_runs"] for b in box]
    shrink = np.sqrt(1 - n[0] / n[1])

    def block_sd(key: str) -> str:
        if blocks is None or key not in blocks:
            return ""
        return f"{float(blocks[key].std(ddof=1)) * shrink:.2g}"

    print(f"\n| quantity | first {n[0]:,} runs | all {n[1]:,} runs | difference | bootstrap sd of the difference "
          f"| sd of the difference from the blocks |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name in rk[0].index:
        t = rk[0].loc[name]
        se = (t["score_high"] - t["score_low"]) / (2 * 1.96) * shrink
        a, b = t["score"], rk[1].loc[name, "score"]
        print(f"| score {name} | {a:.4f} | {b:.4f} | {b - a:+.4f} | {se:.4f} | {block_sd('score ' + name)} |")
    for name in box[0]["limits"]:
        for side in ("low", "high"):
            a, b = box[0]["limits"][name][side], box[1]["limits"].get(name, {}).get(side, np.nan)
            print(f"| PRIM {name} {side} | {a:.6g} | {b:.6g} | {b - a:+.2g} | | {block_sd(f'PRIM {name} {side}')} |")
    for stat in PRIM_STATS:
        a, b = box[0]["stats"][stat], box[1]["stats"][stat]
        print(f"| PRIM {stat} | {a:.4f} | {b:.4f} | {b - a:+.4f} | | {block_sd('PRIM ' + stat)} |")


def block_stats(data: Path, n: int, factors=("pitch_observation_error_rad", "dwell_time_s",
                                               "elevator_motor_error_deg")):
    """The ranking's scores of `factors` and PRIM's default box on each disjoint block of n runs
    (run_id in [k n, (k+1) n)) of the dataset, each labelled at its own median as an n-run
    analysis is: their spread is the sampling sd of an n-run analysis, measured instead of
    bootstrapped, and their mean against the whole dataset's is the bias at n runs. Returns a
    frame of one row per block."""
    import pandas as pd

    from hfsim.analysis import label_runs, prim_box, rank_factors
    from hfsim.dataset import Dataset, load_dataset

    ds = load_dataset(data)
    runs, rows = ds.runs, []
    for k in range(len(runs) // n):
        block = runs.iloc[k * n:(k + 1) * n]
        sub = Dataset.from_frame(block.assign(status=block["status"].astype(str)), path=f"<block {k}>",
                                 manifest=ds.manifest)
        labels = label_runs(sub)
        table = rank_factors(labels, factors=list(factors), n_bootstrap=10, n_permutations=10, seed=0)
        row = {f"score {f}": v for f, v in table.to_frame().set_index("factor").loc[list(factors), "score"].items()}
        box = prim_box(labels).box
        for name, (low, high) in (box.limits.items() if box is not None else ()):
            row[f"PRIM {name} low"], row[f"PRIM {name} high"] = low, high
        row.update({f"PRIM {stat}": box.stats[stat] if box is not None else np.nan for stat in PRIM_STATS})
        rows.append(row)
    frame = pd.DataFrame(rows)
    print(f"\nthe {len(rows)} disjoint blocks of {n:,} runs:")
    with pd.option_context("display.width", 250, "display.max_columns", 30):
        print(frame.to_string(float_format=lambda v: f"{v:.6g}"))
        print("mean", frame.mean().map(lambda v: f"{v:.6g}").to_dict())
        print("sd", frame.std(ddof=1).map(lambda v: f"{v:.3g}").to_dict())
    return frame


def _written(data: Path) -> int | None:
    """The number of runs of a synthetic dataset already in `data` (None: none there)."""
    import json

    try:
        manifest = json.loads((data / "manifest.json").read_text())
    except (OSError, ValueError):
        return None
    return manifest.get("runs") if manifest.get("synthetic") else None


def checks(data: Path) -> None:
    """Show that the subsampling and binning do not change the result."""
    from scipy.stats import gaussian_kde

    from hfsim.analysis import fit_knn, label_runs, load_dataset, prim_box, rank_factors
    from hfsim.analysis.kde_ranking import _kde_from_counts
    from hfsim.analysis.knn_boundary import stratified_subsample

    labels = label_runs(load_dataset(data))
    good = labels.good
    print(f"\nChecks on {len(good):,} labelled runs (FPM {labels.fpm_m:.3f} m)")

    # 1. binning: on one 20,000-run sample per class, the binned KDE (as used) against the exact
    #    reflected Gaussian KDE with the same bandwidths; then the binned score on all runs
    ranking = rank_factors(labels, n_bootstrap=10, n_permutations=10, seed=0)
    rng = np.random.default_rng(1)
    for name in (ranking.ranked_factors[0], "altitude_threshold_m"):
        d = ranking.densities[name]
        x = labels.runs[name].to_numpy()
        dx = d.grid[1] - d.grid[0]
        exact, binned = [], []
        for cls, h in ((good, d.bandwidth_good), (~good, d.bandwidth_poor)):
            sample = rng.choice(x[cls], 20_000, replace=False)
            pts = np.concatenate([sample, 2 * d.grid[0] - sample]) if d.reflect_low else sample
            f = gaussian_kde(pts, bw_method=h / pts.std(ddof=1))(d.grid)
            exact.append(f / (f.sum() * dx))
            counts = np.bincount(np.rint((sample - d.grid[0]) / dx).astype(int).clip(0, d.grid.size - 1),
                                 minlength=d.grid.size)
            binned.append(_kde_from_counts(counts, [h], dx, d.reflect_low, d.reflect_high)[0])
        tv_exact = 0.5 * np.abs(exact[0] - exact[1]).sum() * dx
        tv_binned = 0.5 * np.abs(binned[0] - binned[1]).sum() * dx
        tv_all = float(ranking.to_frame().set_index("factor").loc[name, "score_raw"])
        print(f"  KDE TV of {name}: 20,000 runs per class exact {tv_exact:.4f} vs binned {tv_binned:.4f}; "
              f"binned on all runs {tv_all:.4f}")

    # 2. k-NN on subsamples
    top = ranking.top(3)
    rows = []
    for max_runs, seed in ((20_000, 0), (20_000, 1), (20_000, 2), (100_000, 0)):
        t = time.perf_counter()
        knn = fit_knn(labels, factors=top, max_runs=max_runs, seed=seed)
        rows.append((max_runs, seed, knn, time.perf_counter() - t))
        print(f"  k-NN on {max_runs:>7,} runs (seed {seed}): k = {knn.k:>3}, CV balanced accuracy "
              f"{knn.cv_balanced_accuracy:.4f} ({rows[-1][3]:.1f} s)")
    knn20 = rows[0][2]
    unseen = np.setdiff1d(np.arange(len(good)), stratified_subsample(good, 20_000, np.random.default_rng(np.random.SeedSequence(0).spawn(1)[0])))
    pick = np.random.default_rng(3).choice(unseen, 200_000, replace=False)
    pred = knn20.predict_good(labels.values(top)[pick])
    truth = good[pick]
    ba = 0.5 * (pred[truth].mean() + (~pred[~truth]).mean())
    print(f"  the 20,000-run k-NN on 200,000 other runs: balanced accuracy {ba:.4f}")

    # 3. PRIM on 200,000 vs all runs
    for max_runs in (200_000, len(good)):
        t = time.perf_counter()
        box = prim_box(labels, max_runs=max_runs, seed=0).box
        limits = ", ".join(f"{k} [{lo:.4g}, {hi:.4g}]" for k, (lo, hi) in box.limits.items())
        st = box.stats
        print(f"  PRIM on {max_runs:>9,} runs ({time.perf_counter() - t:.1f} s): {limits}; "
              f"coverage {st['coverage']:.4f}, density {st['density']:.4f}, mass {st['mass']:.4f}")


if __name__ == "__main__":
    sys.exit(main())
