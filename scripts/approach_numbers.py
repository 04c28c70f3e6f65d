"""The approach campaign's numbers for docs/results.md: its FPI distribution and departures, and
what light turbulence or a head wind does to the paired FPI.

    hfsim campaign run approach --out out/approach
    hfsim campaign run approach_turbulent.toml --out out/approach-turbulent   # the same campaign, scenario approach_turbulent
    python scripts/approach_numbers.py out/approach out/approach-turbulent
    hfsim campaign run approach --runs 100 --out out/approach-100
    hfsim campaign run approach_head_wind --runs 100 --out out/approach-head-wind   # the same runs, 10 m/s head wind
    python scripts/approach_numbers.py out/approach-100 out/approach-head-wind "head wind"
"""

from __future__ import annotations

import sys

import numpy as np

from hfsim.dataset import read_runs


def main(still_dir: str, turbulent_dir: str | None = None, label: str = "turbulent") -> None:
    still = read_runs(still_dir).to_pandas().set_index("run_id").sort_index()
    ok = still[still["status"] == "ok"]
    q = np.percentile(ok["fpi_m"], [5, 25, 50, 75, 95])
    print(f"runs {len(still)}: ok {len(ok)}, departed {(still['status'] == 'departed').sum()}, "
          f"failed {(still['status'] == 'failed').sum()}")
    print("FPI [m] 5/25/50/75/95 %: " + ", ".join(f"{v:.1f}" for v in q))
    dots = np.percentile(ok["glideslope_rms_dots"], [5, 25, 50, 75, 95])
    print("glideslope_rms_dots 5/25/50/75/95 %: " + ", ".join(f"{v:.2f}" for v in dots))
    print(f"time outside 1 dot, median {ok['time_outside_band_s'].median():.1f} s; "
          f"within 1 dot all the window: {(ok['time_outside_band_s'] == 0).mean():.1%}")
    for rid, row in still[still["status"] == "departed"].iterrows():
        print(f"departed run {rid}: {row['error']}")
    if turbulent_dir is None:
        return
    turb = read_runs(turbulent_dir).to_pandas().set_index("run_id").sort_index()
    both = (still["status"] == "ok") & (turb["status"] == "ok")
    diff = (turb["fpi_m"] - still["fpi_m"])[both]
    rng = np.random.default_rng(0)
    boot = [np.median(rng.choice(diff.to_numpy(), diff.size)) for _ in range(2000)]
    lo, hi = np.percentile(boot, [2.5, 97.5])
    print(f"{label}: ok {(turb['status'] == 'ok').sum()}, departed {(turb['status'] == 'departed').sum()}")
    print(f"paired FPI change ({label} - still) over {both.sum()} pairs: median {np.median(diff):+.2f} m "
          f"[{lo:+.2f}, {hi:+.2f}] (95 % bootstrap), mean {diff.mean():+.2f} m, "
          f"worse in {(diff > 0).mean():.0%} of the pairs; median FPI {still['fpi_m'][both].median():.1f} -> "
          f"{turb['fpi_m'][both].median():.1f} m")


if __name__ == "__main__":
    main(*sys.argv[1:4])
