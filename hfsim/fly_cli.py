"""`hfsim fly`: one flight, its trajectory as Parquet, a plot, and its FPI."""

from __future__ import annotations

import json
import math
from pathlib import Path

from dataclasses import asdict, dataclass, make_dataclass

from .cli_args import integer, real, refuse_unused, seed_type
from .errors import check_integer, check_number, must_be
from .factors import FACTORS, FACTOR_NAMES, check_factor_value, table2_baseline, validate_factor_values
from .seeds import check_seed_value
from .settings import Settings, add_command, flag_of, from_args, out_setting, setting

__all__ = ["register", "write_flight", "FactorSettings", "FlySettings"]


def _factor_setting(name: str):
    factor = FACTORS[name]
    return setting(None, type=real, metavar=factor.unit.upper(),
                   check=lambda f, v: check_factor_value(factor, check_number(f, v), f),
                   help=f"{factor.label} {factor.symbol} [{factor.unit}] (default {factor.baseline:g})")


FactorSettings = make_dataclass("FactorSettings", [(name, "float | None", _factor_setting(name)) for name in FACTORS],
                                bases=(Settings,), frozen=True, kw_only=True)
FactorSettings.__module__ = __name__
FactorSettings.__doc__ = """The factor values of one flight (``--reaction-time-s``, ...): one field per factor of
:data:`hfsim.factors.FACTORS`, each None for its Table 2 baseline."""


@dataclass(frozen=True, kw_only=True)
class FlySettings(Settings):
    """``hfsim fly``: where and with which pilot one flight is flown (or which run is flown again)."""

    scenario: str | None = setting(None, help="scenario name or TOML path (default the aircraft's "
                                   "default_scenario: paper for the f16)")
    aircraft: str = setting("f16", help="aircraft name or TOML path (default {default})")
    pilot_model: str | None = setting(None, choices=("discrete", "crossover", "precision"),
                                      help="pilot family (default discrete, the paper's; see docs/pilots.md)")
    error_mode: str | None = setting(None, choices=("bias", "noise"),
                                     help="errors as a constant bias of the flight (default) or per-reading noise")
    law: str | None = setting(None, choices=("as_printed", "integral"),
                              help="pilot control law: Eqs 7-8 as printed (default) or true integrals")
    seed: int = setting(0, type=seed_type(), metavar="S", check=check_seed_value,
                        help="seed of the per-reading noise (default {default})")
    from_dir: str | None = setting(None, flag="--from", metavar="DIR",
                                   help="fly again run --run-id of the campaign dataset DIR")
    run_id: int | None = setting(None, type=integer(0), metavar="N", check=lambda f, v: check_integer(f, v, minimum=0),
                                 help="with --from: the run to fly")
    out: str = out_setting("out/fly", help="output folder (default {default})")
    jsbsim_messages: bool = setting(switch=True, help="let JSBSim's console messages through")
    verbose: bool = setting(switch=True, help="log what the flight does")


def register(sub) -> None:
    add_command(sub, "fly", help="fly one flight of the scenario and write its trajectory",
                description="Fly one flight from A to D. Factor values default to the paper's Table 2 "
                "baseline. Writes trajectory.parquet, events.parquet, flight.png and flight.json.",
                flags=(FactorSettings, FlySettings), func=run)


def write_flight(result, out_dir: Path, scenario, title: str) -> dict:
    """Write trajectory.parquet, events.parquet, flight.png and flight.json; return the summary."""
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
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
    given = {name: value for name, value in asdict(from_args(FactorSettings, args)).items() if value is not None}
    return validate_factor_values({**table2_baseline(), **given}, name_of=lambda name: flag_of(FactorSettings, name))


def run(args) -> int:
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from .aircraft import load_aircraft, warn_if_untuned
    from .flight import Flyer
    from .pilots import settings_for

    settings = from_args(FlySettings, args)  # every flag checked before anything is loaded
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
    aircraft = load_aircraft(settings.aircraft)
    pilot = settings_for(aircraft, overrides, field="pilot")
    flyer = Flyer(settings.scenario or aircraft.default_scenario, aircraft, pilot, verbose=settings.jsbsim_messages)
    warn_if_untuned(aircraft, flyer.scenario)
    result = flyer.fly(factors, seed=settings.seed)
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
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from .campaign.worker import jsbsim_flyer
    from .dataset import load_run, row_seed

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
