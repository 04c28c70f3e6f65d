"""``hfsim aircraft list`` and ``hfsim aircraft check NAME|PATH [--scenario S] [--out DIR] [--quiet]``."""

from __future__ import annotations

import argparse

from ...cli_args import output_folder

__all__ = ["register", "CHECK_FILE", "FIGURE_FILE"]

CHECK_FILE = "aircraft_check.json"
FIGURE_FILE = "aircraft_check.png"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("aircraft", help="list the shipped airframes, or check one's trim and pitch response",
                       description="Airframes: `hfsim aircraft list` names the shipped ones; `hfsim aircraft check` "
                       "trims one at its scenario's point and measures its pitch response. See docs/guide/aircraft.md.")
    verbs = p.add_subparsers(dest="aircraft_verb", metavar="VERB", parser_class=type(p))
    ls = verbs.add_parser("list", help="the shipped airframes, one line each",
                          description="The shipped airframes: name, JSBSim model, default scenario, description.")
    ls.set_defaults(func=cmd_list)
    c = verbs.add_parser("check", help="trim an airframe and measure its pitch response",
                         description="Trim the airframe at the scenario's point, fly open-loop elevator steps "
                         "(nose up and down) and the pitch disturbance task (hfsim identify's multisine), and "
                         "report the trim, the short period, the pitch bandwidth, nz per degree of hand and the "
                         "fitted pitch plant, with warnings. Writes DIR/aircraft_check.json and DIR/aircraft_check.png.")
    c.add_argument("aircraft", metavar="NAME|PATH", help="shipped aircraft name or TOML path")
    c.add_argument("--scenario", default=None, metavar="S",
                   help="scenario name or TOML path (default the aircraft's default_scenario)")
    c.add_argument("--out", default="out/aircraft_check", metavar="DIR", type=output_folder("--out"),
                   help="output folder (default out/aircraft_check)")
    c.add_argument("--quiet", action="store_true", help="print nothing but warnings and errors")
    c.set_defaults(func=cmd_check)
    p.set_defaults(func=lambda args: p.print_help() or 2)


def cmd_list(args) -> int:
    from ...aircraft import load_aircraft
    from ...resources import known_names

    for name in known_names("aircraft"):
        spec = load_aircraft(name)
        print(f"{name:8s} JSBSim {spec.jsbsim_model:6s} scenario {spec.default_scenario:14s} {spec.description}")
    return 0


def cmd_check(args) -> int:
    import sys
    from pathlib import Path

    from ...files import json_safe, write_json_atomic
    from .check import check_aircraft
    from .plots import plot_steps

    out_dir = Path(args.out)
    summary, steps = check_aircraft(args.aircraft, args.scenario)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_json_atomic(json_safe(summary), out_dir / CHECK_FILE)
    if steps:
        plot_steps(steps, f"{summary['aircraft']} at {summary['scenario']} "
                   f"({summary['trim_altitude_m']:g} m, {summary['trim_airspeed_mps']:g} m/s)").savefig(
            out_dir / FIGURE_FILE, dpi=110)
    for line in summary["warnings"]:
        print(f"hfsim aircraft check: warning: {line}", file=sys.stderr)
    if not args.quiet:
        for key in ("trimmed", "trim_elevator_deg", "trim_pitch_rad", "short_period_frequency_rad_s",
                    "short_period_damping_ratio", "pitch_bandwidth_rad_s", "nz_per_hand_g_per_deg"):
            if key in summary:
                value = summary[key]
                print(f"{key} {value:.4g}" if isinstance(value, float) else f"{key} {value}")
        print(f"wrote {out_dir / CHECK_FILE}" + (f", {out_dir / FIGURE_FILE}" if steps else ""))
    return 0 if summary["trimmed"] else 1
