"""`hfsim fly`: one flight, its trajectory as Parquet, a plot, and its FPI."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from .cli_args import integer, output_folder, real, refuse_unused, seed_type
from .errors import must_be
from .factors import FACTORS, table2_baseline, validate_factor_values

__all__ = ["register", "write_flight"]


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fly",
        help="fly one flight of the scenario and write its trajectory",
        description="Fly one flight from A to D. Factor values default to the paper's Table 2 "
        "baseline. Writes trajectory.parquet, events.parquet, flight.png and flight.json.",
    )
    for name, factor in FACTORS.items():
        p.add_argument(_flag(name), type=real, default=None, metavar=factor.unit.upper(),
                       help=f"{factor.label} {factor.symbol} [{factor.unit}] (default {factor.baseline:g})")
    p.add_argument("--scenario", default=None,
                   help="scenario name or TOML path (default the aircraft's default_scenario: paper for the f16)")
    p.add_argument("--aircraft", default="f16", help="aircraft name or TOML path (default f16)")
    p.add_argument("--pilot-model", choices=("discrete", "crossover", "precision"), default=None,
                   help="pilot family (default discrete, the paper's; see docs/pilots.md)")
    p.add_argument("--error-mode", choices=("bias", "noise"), default=None,
                   help="errors as a constant bias of the flight (default) or per-reading noise")
    p.add_argument("--law", choices=("as_printed", "integral"), default=None,
                   help="pilot control law: Eqs 7-8 as printed (default) or true integrals")
    p.add_argument("--seed", type=seed_type(), default=0, metavar="S", help="seed of the per-reading noise (default 0)")
    p.add_argument("--from", dest="from_dir", metavar="DIR", default=None,
                   help="fly again run --run-id of the campaign dataset DIR")
    p.add_argument("--run-id", type=integer(0), default=None, metavar="N", help="with --from: the run to fly")
    p.add_argument("--out", default="out/fly", metavar="DIR", type=output_folder("--out"),
                   help="output folder (default out/fly)")
    p.add_argument("--jsbsim-messages", action="store_true", help="let JSBSim's console messages through")
    p.add_argument("--verbose", action="store_true", help="log what the flight does")
    p.set_defaults(func=run)


def write_flight(result, out_dir: Path, scenario, title: str) -> dict:
    """Write trajectory.parquet, events.parquet, flight.png and flight.json; return the summary."""
    from .plots import plot_flight, save

    out_dir.mkdir(parents=True, exist_ok=True)
    result.trajectory_frame().to_parquet(out_dir / "trajectory.parquet", index=False)
    result.events_frame().to_parquet(out_dir / "events.parquet", index=False)
    phases = {"B": scenario.handover_time_s,
              "C": scenario.handover_time_s + scenario.climb_duration_s,
              "D": scenario.end_time_s}
    labels = {}
    if scenario.glidepath is not None:  # an approach has no C, and ends at its window's end
        phases = {"B": scenario.handover_time_s}
        labels = {"reference_label": "glide path (at the aircraft's position)",
                  "error_label": "deviation from the path [m]\n(+ above)"}
    save(plot_flight(result.trajectory, result.events, title=title, phases_s=phases, **labels),
         out_dir / "flight.png", dpi=110)
    summary = {
        "status": result.status,
        "reason": result.reason,
        "fpi_m": None if math.isnan(result.fpi_m) else result.fpi_m,
        "max_abs_altitude_error_m": result.max_abs_altitude_error_m,
        "flight_time_s": result.flight_time_s,
        "n_readings": result.n_readings,
        "n_actions": result.n_actions,
        "factors": dict(result.factors),
        "wall_time_s": result.wall_time_s,
        **dict(result.metrics),
    }
    (out_dir / "flight.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _factor_values(args) -> dict[str, float]:
    given = {name: getattr(args, name) for name in FACTORS if getattr(args, name) is not None}
    return validate_factor_values({**table2_baseline(), **given}, name_of=_flag)


def run(args) -> int:
    from .aircraft import load_aircraft, warn_if_untuned
    from .flight import Flyer
    from .pilots import settings_for

    if args.from_dir is not None or args.run_id is not None:
        for dest in (*FACTORS, "scenario", "aircraft", "pilot_model", "error_mode", "law", "seed"):
            refuse_unused(args, dest, "with --from (the run is flown with its own values)")
        return _replay(args)
    factors = _factor_values(args)
    overrides = {k: v for k, v in (("model", args.pilot_model), ("error_mode", args.error_mode),
                                   ("law", args.law)) if v}
    if args.law and args.pilot_model not in (None, "discrete"):
        raise must_be("--law", f"absent with --pilot-model {args.pilot_model} (a setting of the discrete pilot)",
                      args.law)
    aircraft = load_aircraft(args.aircraft)
    settings = settings_for(aircraft, overrides, field="pilot")
    flyer = Flyer(args.scenario or aircraft.default_scenario, aircraft, settings, verbose=args.jsbsim_messages)
    warn_if_untuned(aircraft, flyer.scenario)
    result = flyer.fly(factors, seed=args.seed)
    out = Path(args.out)
    title = ", ".join(f"{FACTORS[k].symbol}={v:g}" for k, v in factors.items())
    summary = write_flight(result, out, flyer.scenario, f"{flyer.scenario.name} / {flyer.aircraft.name}: {title}")
    _report(summary, out)
    return 0


def _report(summary: dict, out: Path) -> None:
    fpi = "n/a" if summary["fpi_m"] is None else f"{summary['fpi_m']:.3f} m"
    line = f"status {summary['status']}; FPI {fpi}; max |altitude error| {summary['max_abs_altitude_error_m']:.2f} m"
    line += f"; {summary['n_actions']} pilot actions"
    if summary["reason"]:
        line += f" ({summary['reason']})"
    print(line)
    print(f"wrote {out}/trajectory.parquet, events.parquet, flight.png, flight.json")


def _replay(args) -> int:
    if args.from_dir is None or args.run_id is None:
        raise must_be("--from and --run-id", "given together", "only one of them")
    from .campaign.worker import jsbsim_flyer
    from .dataset import load_run, row_seed
    from .factors import FACTOR_NAMES

    manifest, row = load_run(Path(args.from_dir), args.run_id)
    flight = manifest.get("flight") or (manifest.get("config") or {}).get("campaign", {})  # format 1: the campaign
    pilot = manifest.get("flight", {}).get("pilot") if "flight" in manifest else (manifest.get("config") or {}).get("pilot")
    flyer = jsbsim_flyer(flight.get("scenario", "paper"), flight.get("aircraft", "f16"), pilot)
    flyer.verbose = args.jsbsim_messages
    result = flyer.fly({name: row[name] for name in FACTOR_NAMES}, row_seed(row))
    out = Path(args.out)
    summary = write_flight(result, out, flyer.scenario, f"run {args.run_id} of {args.from_dir}")
    _report(summary, out)
    stored = float("nan") if row["fpi_m"] is None else row["fpi_m"]
    same = (math.isnan(stored) and math.isnan(result.fpi_m)) or stored == result.fpi_m
    print(f"stored FPI {stored!r}; flown again {result.fpi_m!r}: {'identical' if same else 'DIFFERENT'}")
    return 0 if same else 1
