"""Benchmark: the per-run ``scan_spectral_radius`` column's cost, against one flight's.

    python scripts/bench_scan_radius.py [--runs 500]

CPU time of this process (other processes on a shared machine count less): the radius of
`--runs` Table 1 pilots (campaign ``paper``'s design, each (t_d, T_RT) distinct, so the cache
never hits), the same through the matrix-exponential form it replaced, and the best of 3 paper
flights of the discrete pilot at the Table 1 medians. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=500)
    args = parser.parse_args()

    from hfsim.campaign import load_campaign
    from hfsim.design import design_factors
    from hfsim.factors import FACTOR_NAMES
    from hfsim.flight import Flyer
    from hfsim.pilot import PilotSettings
    from hfsim.pilots.plant import F16_PITCH_PLANT
    from hfsim.pilots.sampled import _radius_by_expm, scan_spectral_radius
    from hfsim.studies.identify.run import median_factors

    cfg = load_campaign("paper").replace(runs=args.runs)
    rows = [dict(zip(FACTOR_NAMES, map(float, r))) for r in design_factors(cfg)]
    settings = PilotSettings()
    t = time.process_time()
    for r in rows:
        scan_spectral_radius(r["dwell_time_s"], r["reaction_time_s"], settings=settings)
    modal_ms = (time.process_time() - t) / len(rows) * 1e3
    t = time.process_time()
    for r in rows[:50]:
        _radius_by_expm(r["dwell_time_s"], r["reaction_time_s"], settings, F16_PITCH_PLANT)
    expm_ms = (time.process_time() - t) / min(50, len(rows)) * 1e3
    flyer = Flyer()
    factors = median_factors()
    flights = []
    for _ in range(3):
        t = time.process_time()
        flyer.fly(factors)
        flights.append(time.process_time() - t)
    flight_ms = min(flights) * 1e3
    print(json.dumps({"radius_ms_per_run": round(modal_ms, 3), "expm_form_ms_per_run": round(expm_ms, 3),
                      "flight_ms": round(flight_ms, 1), "share_of_a_flight": round(modal_ms / flight_ms, 5)}))


if __name__ == "__main__":
    main()
