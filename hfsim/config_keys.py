"""The keys of hfsim's TOML files, as one declarative table that the readers use.

Each reader (the campaign, scenario, aircraft and variants readers) takes the keys it accepts
from here (:func:`key_names`, :func:`section_names`), and refuses any other with a did-you-mean;
``docs/reference/config.md`` is generated from the same table (``python scripts/config_doc.py``)
and a test keeps the page equal to it. So a key added to a reader without its row here is an
unknown key, and a row added here without the page regenerated fails the docs test.

To add a key: one :class:`Key` row in its :class:`Section` below (name, type, default, unit,
allowed values, what it means), then the reader's code that uses it, then
``python scripts/config_doc.py``. A new section: one :class:`Section` in its file's tuple.

This module is the standard library only: reading a config loads it before anything heavy.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Key", "Section", "FILES", "REQUIRED", "key_names", "section_names", "section", "key"]

REQUIRED = "required"
"""The default of a key that must be given."""


@dataclass(frozen=True)
class Key:
    """One key of a TOML table."""

    name: str
    type: str
    """``number``, ``integer``, ``string``, ``boolean``, ``table``, ``list of strings``, ..."""
    default: object
    """The value when the key is absent (``REQUIRED``: it must be given; None: none)."""
    help: str
    unit: str = ""
    allowed: str = ""
    """The allowed values or range, as the docs show them."""


@dataclass(frozen=True)
class Section:
    """One table (``[trim]``) of a file, or a table of named tables (``[signals.NAME]``)."""

    name: str
    help: str
    keys: tuple[Key, ...] = ()
    named: bool = False
    """True: the section holds named tables (``[signals.pitch_rad]``), each with these keys."""
    generated_from: str = ""
    """Where the keys are declared instead (the pilot families' settings, the distributions)."""

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(k.name for k in self.keys)


_CAMPAIGN = (
    Section("campaign", "what is flown: the population's file, the flight's files, the design and its size", (
        Key("name", "string", "the file's stem", "the campaign's name, in the dataset's manifest"),
        Key("scenario", "string", "the aircraft's default_scenario", "scenario TOML file (beside the config) or a "
            "shipped name (`paper` for the `f16`)"),
        Key("aircraft", "string", "f16", "aircraft TOML file (beside the config) or a shipped name"),
        Key("runs", "integer", REQUIRED, "number of runs (flights); with design = \"file\": the file's rows by "
            "default", allowed=">= 1 and <= 10000000"),
        Key("seed", "integer", REQUIRED, "the campaign's seed: run k flies with SeedSequence(seed, spawn_key=(k,))",
            allowed="0 to 2^63 - 1"),
        Key("design", "string", "mc", "how the factor values are drawn", allowed="mc, lhs, sobol, file"),
        Key("design_file", "string", None, "Parquet or CSV file of factor values (beside the config), one run a "
            "row; only with design = \"file\""),
        Key("flyer", "string", None, "a flyer factory by import path flying instead of JSBSim (tests and crash "
            "harnesses name a fake flight here)", allowed="module:callable or module:Callable(key=literal, ...)"),
    )),
    Section("output", "what the dataset holds besides the runs table", (
        Key("trajectories", "boolean", True, "write trajectories/part-*.parquet"),
        Key("trajectory_rate_hz", "number", 2.0, "sample rate of the stored trajectories", unit="Hz",
            allowed="> 0 and <= 120"),
        Key("trajectory_signals", "list of strings", None, "signals of the aircraft's signal map to store "
            "(default: the standard set)"),
    )),
    Section("factors", "one table per factor (by canonical name): its distribution", named=True,
            generated_from="hfsim.factors.DISTRIBUTIONS"),
    Section("pilot", "the pilot family and its settings", generated_from="hfsim.pilots (each family's SETTING_NAMES)"),
    Section("tornado", "the tornado of `hfsim study` and `hfsim tornado CONFIG` (without it: `hfsim study` "
            "takes the population's medians and 25 %/75 % quantiles, `hfsim tornado` Table 2 and +-20 %)", (
        Key("baseline", "table", "Table 2", "each factor's baseline value (a factor left out is Table 2's)"),
        Key("fraction", "number", 0.2, "low and high values at baseline x (1 -+ fraction)", allowed="> 0 and < 1"),
        Key("replicates", "integer", 20, "flights per point with pilot.error_mode = \"noise\"",
            allowed=">= 1 and <= 100000"),
    )),
)

_SCENARIO = (
    Section("scenario", "the scenario's name", (
        Key("name", "string", "the file's stem", "the scenario's name"),
        Key("description", "string", "", "one line on what the task is"),
    )),
    Section("task", "the kind of task flown", (
        Key("kind", "string", "altitude_change", "the task: the paper's altitude change ([timeline], "
            "[reference]), an ILS-style approach ([glideslope]) or the compensatory pitch task ([disturbance]); "
            "lateral tasks are out of scope (a pitch-only pilot)", allowed="altitude_change, glideslope, "
            "pitch_disturbance"),
    )),
    Section("trim", "the trimmed flight at A", (
        Key("altitude_m", "number", 3000.0, "trim altitude at A (mean sea level); with a glideslope the path's "
            "height at A (refused: the path sets it)", unit="m", allowed="> 0 and <= 20000"),
        Key("airspeed_mps", "number", 263.0, "trim and autothrottle true airspeed", unit="m/s", allowed="> 0 and <= 700"),
        Key("heading_deg", "number", 0.0, "heading", unit="deg", allowed="-360 to 360"),
    )),
    Section("timeline", "the phases A-B (hold), B-C (climb), C-D (level), in seconds from A", (
        Key("handover_time_s", "number", 10.0, "B: the pilot takes over (default 2 s on a glideslope, 5 s for "
            "the pitch disturbance)", unit="s", allowed="0 to 3600"),
        Key("climb_duration_s", "number", 30.0, "B to C: the reference's altitude change", unit="s",
            allowed="> 0 and <= 3600"),
        Key("level_duration_s", "number", 30.0, "C to D: the level flight after it", unit="s", allowed="0 to 3600"),
    )),
    Section("reference", "the reference altitude from B to C", (
        Key("shape", "string", "cosine", "the reference's shape", allowed="cosine, ramp"),
        Key("climb_m", "number", 100.0, "altitude gained from B to C (negative: a descent)", unit="m",
            allowed="-10000 to 10000"),
    )),
    Section("performance", "the flight performance index (FPI)", (
        Key("fpi_sample_rate_hz", "number", 10.0, "sample rate of the FPI's altitude error", unit="Hz",
            allowed="> 0 and <= 120"),
        Key("fpi_formula", "string", "rmse", "how the altitude errors make the FPI", allowed="see hfsim.performance"),
        Key("fpi_worse", "string", "higher", "which way the FPI is worse", allowed="higher, lower"),
        Key("fpi_window_start_s", "number", "B", "start of the FPI's window (altitude change)", unit="s",
            allowed="B to D"),
        Key("fpi_window_end_s", "number", "D", "end of the FPI's window (altitude change)", unit="s",
            allowed="after its start, by D"),
        Key("fpi_window_start_height_m", "number", 300.0, "start of the FPI's window, height above the threshold "
            "(glideslope)", unit="m", allowed="0 to the path's height at A"),
        Key("fpi_window_end_height_m", "number", 60.0, "end of the FPI's window (glideslope)", unit="m",
            allowed="0 to its start height"),
    )),
    Section("glideslope", "the approach of task.kind = \"glideslope\" (longitudinal only; no flare or touchdown)", (
        Key("threshold_distance_m", "number", REQUIRED, "along-track distance from A to the runway threshold",
            unit="m", allowed="100 to 200000"),
        Key("threshold_elevation_m", "number", 0.0, "the threshold's elevation", unit="m", allowed="-500 to 5000"),
        Key("path_angle_deg", "number", 3.0, "the glide path angle", unit="deg", allowed="> 0 and <= 10"),
        Key("time_limit_s", "number", 600.0, "the longest the approach may last", unit="s", allowed="1 to 3600"),
    )),
    Section("disturbance", "the forcing of task.kind = \"pitch_disturbance\" (sum of sines at the hand)", (
        Key("run_in_s", "number", 20.0, "run-in after the hand-over", unit="s", allowed="0 to 600"),
        Key("window_s", "number", 80.0, "the recorded window", unit="s", allowed="10 to 1200"),
    )),
    Section("atmosphere", "wind and turbulence, by JSBSim's own models; seeded from the run's seed", (
        Key("head_wind_mps", "number", 0.0, "steady wind along the track from ahead, the same at every height "
            "(negative: a tail wind); the flight trims in it at the scenario's airspeed", unit="m/s",
            allowed="-30 to 30, and at most 0.4 times trim.airspeed_mps in size"),
        Key("turbulence", "string", "none", "JSBSim's turbulence model", allowed="none, milspec, tustin"),
        Key("severity", "string or integer", 0, "turbulence severity: light, moderate, severe, or JSBSim's "
            "probability-of-exceedance index", allowed="light, moderate, severe, 0 to 7"),
        Key("wind_at_20ft_mps", "number", 0.0, "mean wind 20 ft above the ground that sets the turbulence's "
            "intensity below 1000 ft (no steady wind: that is head_wind_mps)", unit="m/s",
            allowed="0 to 50"),
        Key("crosswind_mps", "number", 0.0, "refused unless 0: a pitch-only pilot cannot correct the drift",
            unit="m/s", allowed="0"),
        Key("gust_up_mps", "number", 0.0, "a vertical gust's speed", unit="m/s", allowed="-30 to 30"),
        Key("gust_start_s", "number", 0.0, "when the gust starts", unit="s", allowed="0 to 3600"),
        Key("gust_ramp_s", "number", 1.0, "the gust's rise time", unit="s", allowed="> 0 and <= 600"),
        Key("gust_hold_s", "number", 0.0, "how long the gust holds", unit="s", allowed="0 to 600"),
    )),
    Section("metrics", "extra per-run metrics, one [metrics.NAME] table each (a column of the runs table)",
            named=True, generated_from="hfsim.tasks.METRICS"),
)

_SIGNAL_KEYS = (
    Key("property", "string", REQUIRED, "the JSBSim property (a bare string is this key alone)"),
    Key("scale", "number", 1.0, "factor from the property's unit to the signal's SI unit", allowed="non-zero"),
)

_AIRCRAFT = (
    Section("aircraft", "the JSBSim model and how hfsim loads it", (
        Key("name", "string", "the file's stem", "the aircraft's name (it names a cache folder)"),
        Key("description", "string", "", "one line on the airframe"),
        Key("jsbsim_model", "string", REQUIRED, "the JSBSim aircraft (its folder under aircraft/)"),
        Key("systems", "list of strings", [], "XML systems of aircraft/systems/ loaded with the model"),
        Key("remove_from_stock", "list of strings", [], "stock elements removed from the JSBSim model"),
        Key("dt_s", "number", 1.0 / 120.0, "JSBSim's integration step", unit="s", allowed="> 0 and <= 0.05"),
        Key("properties", "table", {}, "JSBSim properties set at load (name = value)"),
        Key("default_scenario", "string", "paper", "the scenario a campaign of this aircraft flies when it names "
            "none (a shipped name or a TOML path beside the aircraft file)"),
        Key("tuned_for", "table or string", "f16", "the airframe its gains were tuned for ({jsbsim_model, "
            "altitude_m, airspeed_mps}); another model warns that the airframe is untuned"),
        Key("reuse_executive", "boolean", True, "reuse JSBSim's executive between flights (false where an engine's "
            "state outlives the reset)"),
    )),
    Section("aircraft.tuned_for", "the flight condition the airframe's gains were tuned at", (
        Key("jsbsim_model", "string", REQUIRED, "the JSBSim model tuned"),
        Key("altitude_m", "number", None, "altitude of the tuning", unit="m"),
        Key("airspeed_mps", "number", None, "airspeed of the tuning", unit="m/s"),
    )),
    Section("signals", "the aircraft's signal map: SI name -> JSBSim property", _SIGNAL_KEYS, named=True),
    Section("commands", "the pilot's commands: SI name -> JSBSim property", _SIGNAL_KEYS, named=True),
    Section("tunables", "tunable properties of the systems: SI name -> JSBSim property", _SIGNAL_KEYS, named=True),
    Section("envelope", "the flight envelope: a flight outside it has departed", (
        Key("alpha_min_deg", "number", REQUIRED, "least angle of attack", unit="deg"),
        Key("alpha_max_deg", "number", REQUIRED, "largest angle of attack", unit="deg"),
        Key("max_abs_pitch_deg", "number", REQUIRED, "largest |pitch|", unit="deg"),
        Key("max_abs_roll_deg", "number", REQUIRED, "largest |roll|", unit="deg"),
        Key("min_altitude_m", "number", REQUIRED, "least altitude", unit="m"),
        Key("nz_min_g", "number", REQUIRED, "least load factor", unit="g"),
        Key("nz_max_g", "number", REQUIRED, "largest load factor", unit="g"),
        Key("min_airspeed_mps", "number", None, "least airspeed (none: not checked)", unit="m/s"),
    )),
    Section("trim", "how the aircraft is trimmed", (
        Key("mode", "string", "full", "JSBSim's trim", allowed="full, longitudinal"),
        Key("elevator_warning_fraction", "number", 0.8, "warn when the trim elevator passes this share of its range"),
    )),
    Section("pilot", "the airframe's pilot gains: one [pilot.MODEL] table per pilot family, its settings",
            named=True, generated_from="hfsim.pilots (each family's SETTING_NAMES)"),
    Section("pitch_plant", "the airframe's pitch transfer function (identify's describing function)", (
        Key("gain", "number", REQUIRED, "gain of the transfer function"),
        Key("zeros", "list of numbers", [], "zeros", unit="rad/s"),
        Key("poles", "list of numbers", [], "poles", unit="rad/s"),
        Key("delay_s", "number", 0.0, "pure delay", unit="s", allowed=">= 0"),
    )),
    Section("sas", "the pitch SAS's gains (properties of hfsim_pitch_sas) and the elevator's range", (
        Key("elevator_range_deg", "number or list of 2 numbers", 25.0, "the elevator's travel (r: -r to r)",
            unit="deg"),
        Key("elevator_scale_deg", "list of 2 numbers", "elevator_range_deg", "the elevator command's scale", unit="deg"),
    ), generated_from="hfsim.aircraft.SYSTEM_SETTINGS"),
    Section("wing_leveler", "the wing leveler's gains", generated_from="hfsim.aircraft.SYSTEM_SETTINGS"),
    Section("altitude_hold", "the altitude hold's gains (before B)", generated_from="hfsim.aircraft.SYSTEM_SETTINGS"),
    Section("autothrottle", "the autothrottle's gains", generated_from="hfsim.aircraft.SYSTEM_SETTINGS"),
)

_VARIANTS = (
    Section("variants", "one table per variant ([variants.NAME]): a named reading of the paper", (
        Key("description", "string", "", "one line: what the reading changes"),
        Key("why", "string", "", "the physics of the reading: why it moves (or keeps) the findings"),
        Key("numerical_check_of", "string", None, "the variant this one is a numerical check of (same "
            "physics, another step or rate)"),
        Key("pilot", "table", {}, "settings of the campaign's [pilot] table that the variant replaces"),
        Key("scenario", "table", {}, "scenario keys that the variant replaces, by section ({trim = {...}})"),
        Key("aircraft", "table", {}, "aircraft keys that the variant replaces"),
        Key("tornado", "table", {}, "tornado settings that the variant replaces"),
    ), named=True),
    Section("variants.NAME.aircraft", "what a variant may change of the aircraft", (
        Key("dt_s", "number", "the aircraft's", "JSBSim's integration step", unit="s"),
    )),
    Section("variants.NAME.tornado", "what a variant may change of the tornado", (
        Key("replicates", "integer", "the tornado's", "flights per point"),
        Key("fraction", "number", "the tornado's", "low and high values at (1 -+ fraction) x baseline"),
    )),
)

FILES: dict[str, tuple[Section, ...]] = {
    "campaign": _CAMPAIGN,
    "scenario": _SCENARIO,
    "aircraft": _AIRCRAFT,
    "variants": _VARIANTS,
}
"""Every file's sections, in the order the docs show them."""


def section(file: str, name: str) -> Section:
    """The section `name` of `file`."""
    for s in FILES[file]:
        if s.name == name:
            return s
    raise KeyError(f"{file}: {name}")


def section_names(file: str) -> tuple[str, ...]:
    """The top-level sections a file may hold (``variants.NAME.x`` sub-tables are not)."""
    return tuple(s.name for s in FILES[file] if "." not in s.name)


def key_names(file: str, name: str) -> tuple[str, ...]:
    """The keys section `name` of `file` accepts."""
    return section(file, name).names


def key(file: str, section_name: str, name: str) -> Key:
    """One key's row."""
    for k in section(file, section_name).keys:
        if k.name == name:
            return k
    raise KeyError(f"{file}: {section_name}.{name}")
