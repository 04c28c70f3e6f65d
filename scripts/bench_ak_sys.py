"""AK-SYS on the analytic island problem (issue 24, target A3): no flights.

    python scripts/bench_ak_sys.py --p 4e-5 --seeds 0-19 --per-level 40000 --batch 25

One line per seed (estimate over the exact answer, the reported CoVs, the evaluations per mode,
the departure share, the time in the GP fits and on the surrogate), then the summary: how many
seeds lie within +-20 % of the exact answer, the mean and the empirical CoV of the ratio, and the
largest number of evaluations. The times are the machine's, never a test's.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hfsim.studies.batch import FunctionEvaluator
from hfsim.studies.reliability.ak_sys import ak_sys
from hfsim.studies.reliability.problems import ISLAND_ENVELOPE, island_problem


def _seeds(text: str) -> list[int]:
    if "-" in text:
        lo, hi = text.split("-")
        return list(range(int(lo), int(hi) + 1))
    return [int(s) for s in text.split(",")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--p", type=float, default=4e-5, help="exact failure probability of the island problem")
    ap.add_argument("--seeds", default="0-19")
    ap.add_argument("--per-level", type=int, default=40_000)
    ap.add_argument("--batch", type=int, default=25)
    ap.add_argument("--max-flights", type=int, default=500)
    ap.add_argument("--surrogate-cov", type=float, default=0.05)
    args = ap.parse_args()
    pr = island_problem(args.p)
    ratios, calls = [], []
    print(f"island problem, exact P = {pr.p_failure:.4g}")
    for seed in _seeds(args.seeds):
        ev = FunctionEvaluator(pr.fpi_m)
        t0 = time.perf_counter()
        run = ak_sys(ev, pr.space, pr.fpm_m, ISLAND_ENVELOPE, per_level=args.per_level, batch_size=args.batch,
                     max_flights=args.max_flights, surrogate_cov=args.surrogate_cov, seed=seed)
        ratio = run.p_failure / pr.p_failure
        ratios.append(ratio)
        calls.append(ev.calls)
        dep = run.parts["departure"][0] / run.p_failure if run.p_failure > 0 else float("nan")
        print(f"seed {seed}: {ratio:.3f} of exact, cov {run.cov:.3f} (sampling {run.cov_sampling:.3f}, surrogate "
              f"{run.cov_surrogate:.3f}), {ev.calls} evaluations {run.evaluations_per_mode}, departure share "
              f"{dep:.2f}, fits {run.fit_time_s:.1f} s, surrogate {run.select_time_s:.1f} s, "
              f"wall {time.perf_counter() - t0:.1f} s", flush=True)
    r = np.array(ratios)
    cov = r.std(ddof=1) / r.mean() if r.size > 1 else float("nan")
    print(f"within +-20 %: {int(np.count_nonzero(np.abs(r - 1) <= 0.2))} of {r.size}; mean {r.mean():.3f}, "
          f"empirical CoV {cov:.3f}, range {r.min():.3f}-{r.max():.3f}; "
          f"evaluations {min(calls)}-{max(calls)}")


if __name__ == "__main__":
    main()
