"""Benchmark: one paper-scenario flight, the composed model and the stock F-16, side by side.

    python scripts/bench_flight.py [--repeats 15] [--parts] [--instructions]

Three timings, interleaved in one process (the best of --repeats, CPU time of this process, so
that other processes on a shared machine count less):

* ``hfsim flight``: ``Flyer.fly`` of the paper scenario at Table 2's baseline;
* ``bare loop, composed``: an FGFDMExec of the composed F-16 (the stock airframe as the aircraft
  TOML composes it, hfsim's systems included), trimmed at A and stepped as many steps as the
  flight, with nothing else;
* ``bare loop, stock f16``: the same with the stock F-16 of the jsbsim package, without hfsim's
  systems and with nothing removed.

Ratios: flight / bare composed (target <= 1.15), and composed / stock, what hfsim's model costs
per step beyond the stock airframe (target <= 1.03, issue 25).

``--parts`` adds the share of a step of each hfsim system and of each stock element the aircraft
TOML may leave out (``remove_from_stock``): the bare loop of the composed model without that one
part, against the full one, interleaved. Without the pitch SAS the airframe diverges in the bare
loop, so its row measures a different flight and is shown for scale only.

``--instructions`` counts, instead of timing, the machine instructions of JSBSim's steps
(``FGFDMExec::Run``, under ``valgrind --tool=callgrind``): of the hfsim flight, and of the bare
loops of the composed model and the stock F-16 of the same 8400 steps; with ``--parts``, of each
variant's bare loop of 1200 steps. A count that other processes on a shared machine do not
disturb. Needs valgrind; about a minute per model.

    python scripts/bench_flight.py --pilot-models [--repeats 15]   # continuous / discrete pilot
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

os.environ.setdefault("JSBSIM_DEBUG", "0")

import jsbsim  # noqa: E402

from hfsim.aircraft import compose, load_aircraft  # noqa: E402
from hfsim.factors import table2_baseline  # noqa: E402
from hfsim.flight import Flyer  # noqa: E402
from hfsim.units import FT_PER_M  # noqa: E402

PITCH_BYPASSED = (
    "fcs/n-pilot-z-correction", "fcs/g-load-corrected", "fcs/elevator-scheduler", "fcs/alpha-limiter-norm",
    "fcs/pitch-rate-norm", "fcs/g-load-norm", "fcs/pitch-trim-error", "fcs/elevator-pid-trigger",
    "fcs/g-load-pid", "fcs/pitch-scheduler",
)
"""The stock pitch channel's g-command path, which fcs/fbw-override = 1 bypasses."""

STOCK_PARTS = {
    "stock pitch g-command path (10 components)": PITCH_BYPASSED,
    "stock system pushback": ("pushback",),
    "stock system hook": ("hook",),
    "stock channel Hook": ("Hook",),
    "stock channel Canopy": ("Canopy",),
    "stock channel Speedbrake": ("Speedbrake",),
    "stock channel Landing Gear": ("Landing Gear",),
}
"""Stock elements a flight of hfsim may not need, each removable with remove_from_stock (a row
"put back" is one the aircraft file removes: its share is then negative, what it would cost)."""


def bare_loop(root_dir, model, n_steps: int, dt_s: float, properties) -> float:
    """CPU seconds to build, trim and step one executive `n_steps` times."""
    t0 = time.process_time()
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
    return time.process_time() - t0


def stub_system(system: Path, folder: Path) -> Path:
    """A system file of the same name that only declares `system`'s properties, at their
    initial values: the system without its per-step work, for the other systems that read it."""
    root = ET.parse(system).getroot()
    stub = ET.Element("system", {"name": root.get("name", system.stem)})
    names = {e.text.strip(): e.get("value", "0") for e in root.iter("property") if e.text and e.get("value")}
    for element in root.iter():
        if element.get("name") and "/" in element.get("name"):
            names.setdefault(element.get("name"), "0")
    for name, value in names.items():
        ET.SubElement(stub, "property", {"value": value}).text = name
    path = folder / system.name
    ET.ElementTree(stub).write(path, encoding="utf-8", xml_declaration=True)
    return path


PART_STEPS = 1200


def instructions(root_dir, model, dt_s: float, properties, steps: int) -> int:
    """Machine instructions in FGFDMExec::Run, counted by callgrind in a child process that
    builds, trims and steps the model `steps` times (model "flight": flies the paper flight at
    Table 2's baseline instead). The trim calls Run too: subtract a count of 0 steps."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
               "--toggle-collect=JSBSim::FGFDMExec::Run()", sys.executable, __file__, "--one-loop",
               root_dir or "-", model, repr(dt_s), json.dumps(list(properties)), str(steps)]
        log = subprocess.run(cmd, capture_output=True, text=True, check=True).stderr
    collected = re.search(r"Collected : (\d+)", log)
    if collected is None:
        raise RuntimeError(f"callgrind counted nothing:\n{log}")
    return int(collected.group(1))


def part_variants(spec, folder: Path) -> dict[str, object]:
    """The aircraft without each one part: hfsim's systems (each replaced by its stub), then the
    stock elements."""
    variants = {}
    for i, system in enumerate(spec.systems):
        (folder / str(i)).mkdir()
        stub = stub_system(system, folder / str(i))
        variants[f"hfsim system {system.stem}"] = dataclasses.replace(
            spec, systems=tuple(stub if s == system else s for s in spec.systems))
    for label, names in STOCK_PARTS.items():
        if set(names) <= set(spec.remove_from_stock):  # the aircraft file leaves it out: put it back
            kept = tuple(n for n in spec.remove_from_stock if n not in names)
            variants[f"{label}, put back"] = dataclasses.replace(spec, remove_from_stock=kept)
        else:
            variants[label] = dataclasses.replace(spec, remove_from_stock=spec.remove_from_stock + names)
    return variants


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--parts", action="store_true", help="the share of a step of each part")
    parser.add_argument("--instructions", action="store_true", help="count instructions (valgrind) instead")
    parser.add_argument("--one-loop", nargs=5, help=argparse.SUPPRESS)  # ROOT MODEL DT_S PROPERTIES STEPS
    parser.add_argument("--pilot-models", action="store_true", help="continuous against discrete pilot")
    args = parser.parse_args()
    if args.pilot_models:
        return pilot_models(args.repeats)
    if args.one_loop:
        root, model, dt_s, properties, steps = args.one_loop
        if model == "flight":
            Flyer().fly(table2_baseline())
        else:
            bare_loop(None if root == "-" else root, model, int(steps), float(dt_s), json.loads(properties))
        return

    spec = load_aircraft("f16")
    composed = compose(spec)
    flyer = Flyer()
    n_steps = round(flyer.scenario.end_time_s / spec.dt_s)
    factors = table2_baseline()
    flyer.fly(factors)  # warm up: imports, model cache, page cache

    variants = part_variants(spec, Path(tempfile.mkdtemp(prefix="hfsim-bench-"))) if args.parts else {}
    models = {label: compose(v) for label, v in variants.items()}
    if args.instructions:
        count_instructions(spec, composed, models, n_steps)
        return
    flight_s, bare_s, stock_s = [], [], []
    parts_s: dict[str, list[float]] = {label: [] for label in models}
    full_s: list[float] = []
    for _ in range(args.repeats):
        t0 = time.process_time()
        result = flyer.fly(factors)
        flight_s.append(time.process_time() - t0)
        bare_s.append(bare_loop(str(composed.root_dir), composed.model, n_steps, spec.dt_s, spec.properties))
        stock_s.append(bare_loop(None, "f16", n_steps, spec.dt_s, spec.properties))
        for label, model in models.items():
            full_s.append(bare_loop(str(composed.root_dir), composed.model, n_steps, spec.dt_s, spec.properties))
            parts_s[label].append(bare_loop(str(model.root_dir), model.model, n_steps, spec.dt_s, spec.properties))

    flight, bare, stock = (min(x) for x in (flight_s, bare_s, stock_s))
    removed = ", ".join(spec.remove_from_stock) or "nothing"
    print(f"paper scenario: {flyer.scenario.end_time_s:g} s simulated, {n_steps} JSBSim steps at "
          f"dt = {spec.dt_s:.6f} s; {result.n_readings} readings, {result.n_actions} actions; "
          f"best of {args.repeats}, CPU time")
    print(f"composed model: stock f16 + {len(spec.systems)} hfsim systems, removed from the stock: {removed}")
    print(f"  hfsim flight                         {flight * 1e3:8.1f} ms  ({flight / n_steps * 1e6:5.1f} us/step)")
    print(f"  bare loop, composed model            {bare * 1e3:8.1f} ms  ({bare / n_steps * 1e6:5.1f} us/step)")
    print(f"  bare loop, stock f16 (no hfsim XML)  {stock * 1e3:8.1f} ms  ({stock / n_steps * 1e6:5.1f} us/step)")
    ratio = flight / bare
    print(f"  flight / bare composed = {ratio:.3f}  (target <= 1.15: {'met' if ratio <= 1.15 else 'NOT met'})")
    for label, value in (("bare composed / stock", bare / stock), ("flight / stock", flight / stock)):
        print(f"  {label:22} = {value:.3f}  (target <= 1.03: {'met' if value <= 1.03 else 'NOT met'})")
    if models:
        full = min(full_s)
        print(f"\nshare of a step (bare loop of the composed model without the part, against the full "
              f"one: {full / n_steps * 1e6:.1f} us/step)")
        print(f"  {'part':46} {'without it':>12} {'share':>7}")
        for label, times in parts_s.items():
            without = min(times)
            print(f"  {label:46} {without / n_steps * 1e6:8.1f} us {(full - without) / full * 100:6.1f} %")


def count_instructions(spec, composed, models, n_steps: int) -> None:
    def per_step(root, model, steps=n_steps) -> float:
        """Instructions per step: of `steps` steps, less those of the trim (0 steps)."""
        trim_model = composed.model if model == "flight" else model
        trim_root = str(composed.root_dir) if model == "flight" else root
        trim = instructions(trim_root, trim_model, spec.dt_s, spec.properties, 0)
        return (instructions(root, model, spec.dt_s, spec.properties, steps) - trim) / steps

    flight = per_step(None, "flight")
    full = per_step(str(composed.root_dir), composed.model)
    stock = per_step(None, "f16")
    print(f"machine instructions per JSBSim step (FGFDMExec::Run after the trim, callgrind, {n_steps} steps)")
    print(f"  hfsim flight (its JSBSim steps)             {flight:9.0f}")
    print(f"  bare loop, composed model                   {full:9.0f}")
    print(f"  bare loop, stock f16 (no hfsim XML)         {stock:9.0f}")
    for label, value in (("flight / stock", flight / stock), ("bare composed / stock", full / stock)):
        print(f"  {label:22} = {value:.3f}  (target <= 1.03: {'met' if value <= 1.03 else 'NOT met'})")
    if models:
        full = per_step(str(composed.root_dir), composed.model, PART_STEPS)
        print(f"\n  bare loops of {PART_STEPS} steps: the composed model {full:.0f} per step")
        print(f"  {'part':46} {'without it':>10} {'share of a composed step':>25}")
        for label, model in models.items():
            without = per_step(str(model.root_dir), model.model, PART_STEPS)
            print(f"  {label:46} {without:10.0f} {(full - without) / full * 100:10.1f} %")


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
