"""``hfsim aircraft list`` and ``hfsim aircraft check NAME|PATH [--scenario S] [--out DIR] [--quiet]``."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from ...files import json_safe, write_json_atomic
from ...settings import Settings, add_command, command_group, from_args, out_setting, setting

__all__ = ["register", "CHECK_FILE", "FIGURE_FILE", "CheckSettings"]

CHECK_FILE = "aircraft_check.json"
FIGURE_FILE = "aircraft_check.png"


@dataclass(frozen=True, kw_only=True)
class CheckSettings(Settings):
    """``hfsim aircraft check``: the airframe, the scenario it is trimmed at, where the check goes."""

    aircraft: str = setting(positional=True, metavar="NAME|PATH", help="shipped aircraft name or TOML path")
    scenario: str | None = setting(None, metavar="S",
                                   help="scenario name or TOML path (default the aircraft's default_scenario)")
    out: str = out_setting("out/aircraft_check", help="output folder (default {default})")
    quiet: bool = setting(switch=True, help="print nothing but warnings and errors")


@command_group("aircraft", help="list the shipped airframes, or check one's trim and pitch response")
def register(verbs) -> None:
    """Airframes: `hfsim aircraft list` names the shipped ones; `hfsim aircraft check` trims one at its
    scenario's point and measures its pitch response. See docs/guide/aircraft.md."""
    add_command(verbs, "list", help="the shipped airframes, one line each",
                description="The shipped airframes: name, JSBSim model, default scenario, description.", func=cmd_list)
    add_command(verbs, "check", help="trim an airframe and measure its pitch response",
                description="Trim the airframe at the scenario's point, fly open-loop elevator steps (nose up and "
                "down) and the pitch disturbance task (hfsim identify's multisine), and report the trim, the short "
                "period, the pitch bandwidth, nz per degree of hand and the fitted pitch plant, with warnings. "
                "Writes DIR/aircraft_check.json and DIR/aircraft_check.png.", flags=(CheckSettings,), func=cmd_check)


def cmd_list(args) -> int:
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from ...aircraft import load_aircraft
    from ...resources import known_names

    for name in known_names("aircraft"):
        spec = load_aircraft(name)
        print(f"{name:8s} JSBSim {spec.jsbsim_model:6s} scenario {spec.default_scenario:14s} {spec.description}")
    return 0


def cmd_check(args) -> int:
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from .check import check_aircraft
    from .plots import plot_steps

    settings = from_args(CheckSettings, args)
    out_dir = Path(settings.out)
    summary, steps = check_aircraft(settings.aircraft, settings.scenario)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_json_atomic(json_safe(summary), out_dir / CHECK_FILE)
    if steps:
        plot_steps(steps, f"{summary['aircraft']} at {summary['scenario']} "
                   f"({summary['trim_altitude_m']:g} m, {summary['trim_airspeed_mps']:g} m/s)").savefig(
            out_dir / FIGURE_FILE, dpi=110)
    for line in summary["warnings"]:
        print(f"hfsim aircraft check: warning: {line}", file=sys.stderr)
    if not settings.quiet:
        for key in ("trimmed", "trim_elevator_deg", "trim_pitch_rad", "short_period_frequency_rad_s",
                    "short_period_damping_ratio", "pitch_bandwidth_rad_s", "nz_per_hand_g_per_deg"):
            if key in summary:
                value = summary[key]
                print(f"{key} {value:.4g}" if isinstance(value, float) else f"{key} {value}")
        print(f"wrote {out_dir / CHECK_FILE}" + (f", {out_dir / FIGURE_FILE}" if steps else ""))
    return 0 if summary["trimmed"] else 1
