"""T9: a Table 1 campaign (the paper's, 500 runs, seed 2014) flown by each continuous pilot family
at its defaults; reports the share departed (target <= 0.5 %) and each departure's factors.

    python scripts/bench_pilot_campaign.py [--runs 500] [--workers 2] [--out out/t9]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from hfsim.campaign import LocalExecutor, load_campaign, run_campaign
from hfsim.dataset import read_runs
from hfsim.factors import FACTOR_NAMES


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=500)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="out/t9")
    parser.add_argument("--models", default="crossover,precision")
    args = parser.parse_args()
    with LocalExecutor(args.workers) as executor:
        for model in args.models.split(","):
            config = load_campaign("paper").replace(runs=args.runs, pilot={"model": model},
                                                    output={"trajectories": False})
            t0 = time.perf_counter()
            folder = run_campaign(config, Path(args.out) / model, executor, quiet=True)
            runs = read_runs(folder).to_pandas()
            departed = runs[runs.status == "departed"]
            print(f"{model}: {len(departed)} of {len(runs)} departed ({100 * len(departed) / len(runs):.2f} %; "
                  f"target <= 0.5 %), median FPI {runs.fpi_m.median():.2f} m, "
                  f"{time.perf_counter() - t0:.0f} s")
            for _, row in departed.iterrows():
                print("   run", row.run_id, {k: round(float(row[k]), 3) for k in FACTOR_NAMES}, row.error)


if __name__ == "__main__":
    main()
