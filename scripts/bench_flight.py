"""Benchmark: one paper-scenario flight against a bare JSBSim loop of the same work.

Both sides build an FGFDMExec, load the same composed F-16 (stock airframe plus hfsim's
systems), trim it at A, and call run() the same number of times at the same time step, in the
same process. The bare loop does nothing else; the flight also runs the pilot agent, samples the
trajectory, checks the envelope and computes the FPI. Reported: medians over repetitions, and
the ratio flight / bare (target <= 1.15). A bare loop of the stock f16 (without hfsim's systems)
is shown too, for what the systems themselves cost per step.

    python scripts/bench_flight.py [--repeats 15]
    python scripts/bench_flight.py --pilot-models [--repeats 15]   # continuous / discrete pilot
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("JSBSIM_DEBUG", "0")

import jsbsim  # noqa: E402

from hfsim.aircraft import compose, load_aircraft  # noqa: E402
from hfsim.factors import table2_baseline  # noqa: E402
from hfsim.flight import Flyer  # noqa: E402
from hfsim.units import FT_PER_M  # noqa: E402


def bare_loop(root_dir, model, n_steps: int, dt_s: float, properties) -> float:
    t0 = time.perf_counter()
    fdm = jsbsim.FGFDMExec(root_dir, None)
    fdm.set_debug_level(0)
    fdm.load_model(model)
    fdm.set_dt(dt_s)
    fdm["ic/h-sl-ft"] = 3000.0 * FT_PER_M
    fdm["ic/vt-fps"] = 263.0 * FT_PER_M
    for prop, value in properties:
        fdm[prop] = value
    fdm.run_ic()
    fdm.do_trim(1)
    run = fdm.run
    for _ in range(n_steps):
        run()
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--pilot-models", action="store_true", help="continuous against discrete pilot")
    args = parser.parse_args()
    if args.pilot_models:
        return pilot_models(args.repeats)

    spec = load_aircraft("f16")
    composed = compose(spec)
    flyer = Flyer()
    n_steps = round(flyer.scenario.end_time_s / spec.dt_s)
    factors = table2_baseline()
    flyer.fly(factors)  # warm up: imports, model cache, page cache

    flight_s, bare_s, stock_s = [], [], []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        result = flyer.fly(factors)
        flight_s.append(time.perf_counter() - t0)
        bare_s.append(bare_loop(str(composed.root_dir), composed.model, n_steps, spec.dt_s, spec.properties))
        stock_s.append(bare_loop(None, "f16", n_steps, spec.dt_s, spec.properties))

    flight, bare, stock = (statistics.median(x) for x in (flight_s, bare_s, stock_s))
    print(f"paper scenario: {flyer.scenario.end_time_s:g} s simulated, {n_steps} JSBSim steps at "
          f"dt = {spec.dt_s:.6f} s; {result.n_readings} readings, {result.n_actions} actions; "
          f"median of {args.repeats}")
    print(f"  hfsim flight                         {flight * 1e3:8.1f} ms  "
          f"({flight / n_steps * 1e6:5.1f} us/step)")
    print(f"  bare loop, same composed model       {bare * 1e3:8.1f} ms  "
          f"({bare / n_steps * 1e6:5.1f} us/step)")
    print(f"  bare loop, stock f16 (no hfsim XML)  {stock * 1e3:8.1f} ms  "
          f"({stock / n_steps * 1e6:5.1f} us/step)")
    ratio = flight / bare
    print(f"  flight / bare = {ratio:.3f}  (target <= 1.15: {'met' if ratio <= 1.15 else 'NOT met'})")


def pilot_models(repeats: int) -> None:
    """Each continuous pilot family against the discrete pilot on the same flight (Table 1
    medians, no errors), interleaved; medians over repetitions (target: ratio <= 1.3)."""
    from hfsim.factors import table1_population
    from hfsim.pilots import MODELS, settings_from_mapping

    factors = {name: float(spec.ppf(0.5)) for name, spec in table1_population().items()}
    factors.update(pitch_observation_error_rad=0.0, altitude_observation_error_m=0.0, elevator_motor_error_deg=0.0)
    flyers = {m: Flyer(pilot=settings_from_mapping({"model": m})) for m in MODELS}
    times: dict[str, list[float]] = {m: [] for m in MODELS}
    for flyer in flyers.values():
        flyer.fly(factors)  # warm up
    for _ in range(repeats):
        for model, flyer in flyers.items():
            t0 = time.perf_counter()
            flyer.fly(factors)
            times[model].append(time.perf_counter() - t0)
    base = statistics.median(times["discrete"])
    for model in MODELS:
        med = statistics.median(times[model])
        print(f"  pilot {model:10s} {med * 1e3:8.1f} ms  ratio to discrete {med / base:.3f}"
              f"{'' if model == 'discrete' else '  (target <= 1.3: ' + ('met)' if med / base <= 1.3 else 'NOT met)')}")


if __name__ == "__main__":
    main()
