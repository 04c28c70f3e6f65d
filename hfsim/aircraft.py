"""Aircraft definitions and the composition of their JSBSim models.

An aircraft is a TOML file (``aircraft/f16.toml``): which stock JSBSim airframe to use, which of
hfsim's XML systems to add, the properties to set before the trim, and the map between hfsim's
SI names and JSBSim's properties. No stock file is copied into the repository: at run time
:func:`compose` reads the airframe from the installed ``jsbsim`` package, strips its top-level
``<input>`` and ``<output>`` elements (sockets and data logs) and the stock elements the TOML's
``remove_from_stock`` names (flight-control channels or components, or ``<system>`` files, that
hfsim's path bypasses), inserts hfsim's ``<system>`` elements before ``<flight_control>``, and
writes the result to a cache folder keyed by the hash
of everything that went into it, so that a flight never rewrites XML.
"""

from __future__ import annotations

import difflib
import hashlib
import logging
import os
import shutil
import tempfile
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib.util import find_spec
from pathlib import Path

from .config_keys import REQUIRED, key_names, section, section_names
from .errors import (
    ConfigError,
    UnknownNameError,
    check_file_name,
    check_number,
    check_table,
    must_be,
    unknown_name,
)
from .pilots import MODELS, settings_from_mapping
from .resources import read_toml, resolve, shipped_folder

__all__ = ["Signal", "AircraftSpec", "ComposedModel", "load_aircraft", "compose", "cache_dir", "input_files",
           "stock_models", "default_scenario_of", "SYSTEM_SETTINGS", "TRIM_MODES", "tuning_warnings",
           "warn_if_untuned", "TuningWarning"]

log = logging.getLogger(__name__)

_REQUIRED_SIGNALS = (
    "altitude_m", "climb_rate_mps", "pitch_rad", "roll_rad", "alpha_rad", "airspeed_mps",
    "elevator_deg", "pilot_elevator_command_deg", "throttle_norm", "nz_min_g", "nz_max_g",
)
_REQUIRED_COMMANDS = (
    "pilot_elevator_command_deg", "elevator_motor_error_deg", "neuromuscular_bandwidth_rad_s",
    "altitude_hold_engaged", "altitude_hold_target_m", "altitude_hold_pitch_trim_deg",
    "autothrottle_engaged", "autothrottle_speed_target_mps", "autothrottle_throttle_trim_norm",
    "altitude_hold_elevator_command_deg", "nz_min_g", "nz_max_g",
)
_ENVELOPE_KEYS = tuple(k.name for k in section("aircraft", "envelope").keys if k.default == REQUIRED)
_OPTIONAL_ENVELOPE_KEYS = tuple(k for k in key_names("aircraft", "envelope") if k not in _ENVELOPE_KEYS)
# Airframe settings of hfsim's shipped systems: TOML section -> key -> (JSBSim property, factor from
# the key's SI unit to the property's unit, system file that declares it). A key left out keeps the
# value its system file declares (the F-16's; docs/guide/aircraft.md lists them).
SYSTEM_SETTINGS: dict[str, dict[str, tuple[str, float, str]]] = {
    "sas": {
        "alpha_gain_deg_per_deg": ("hfsim/sas/alpha-gain-deg_deg", 1.0, "hfsim_pitch_sas"),
        "pitch_rate_gain_deg_per_deg_s": ("hfsim/sas/pitch-rate-gain-deg_degps", 1.0, "hfsim_pitch_sas"),
        "elevator_rate_limit_deg_s": ("hfsim/sas/elevator-rate-limit-deg_sec", 1.0, "hfsim_pitch_sas"),
    },
    "wing_leveler": {
        "bank_gain_norm_per_deg": ("hfsim/wl/bank-gain-per-deg", 1.0, "hfsim_wing_leveler"),
        "roll_rate_gain_norm_per_deg_s": ("hfsim/wl/roll-rate-gain-per-degps", 1.0, "hfsim_wing_leveler"),
    },
    "altitude_hold": {
        "altitude_gain_deg_per_m": ("hfsim/ap/altitude-gain-deg_ft", 0.3048, "hfsim_altitude_hold"),
        "climb_rate_gain_deg_per_m_s": ("hfsim/ap/climb-rate-gain-deg_fps", 0.3048, "hfsim_altitude_hold"),
        "pitch_kp_deg_per_deg": ("hfsim/ap/pitch-kp-deg_deg", 1.0, "hfsim_altitude_hold"),
        "pitch_ki_deg_per_deg_s": ("hfsim/ap/pitch-ki-deg_degs", 1.0, "hfsim_altitude_hold"),
    },
    "autothrottle": {
        "kp_norm_per_m_s": ("hfsim/at/kp-per-fps", 0.3048, "hfsim_autothrottle"),
        "ki_norm_per_m": ("hfsim/at/ki-per-ft", 0.3048, "hfsim_autothrottle"),
    },
}
_ELEVATOR_KEYS = key_names("aircraft", "sas")
TRIM_MODES = {"full": 1, "longitudinal": 0}
"""``[trim] mode`` -> JSBSim's trim type (do_trim)."""
_TRIM_KEYS = key_names("aircraft", "trim")
_TUNED_FOR_KEYS = key_names("aircraft", "aircraft.tuned_for")
_PLANT_KEYS = key_names("aircraft", "pitch_plant")
_SECTIONS = section_names("aircraft")
"""The sections of an aircraft file (hfsim.config_keys: docs/reference/config.md); the systems'
sections there are those of SYSTEM_SETTINGS (tests/test_config_doc.py)."""
_AIRCRAFT_KEYS = key_names("aircraft", "aircraft")
_SIGNAL_KEYS = key_names("aircraft", "signals")


@dataclass(frozen=True)
class Signal:
    """A JSBSim property and the factor that converts between it and hfsim's SI value.

    For a signal (read): ``si = property * scale``. For a command (written):
    ``property = si * scale``.
    """

    property: str
    scale: float = 1.0


@dataclass(frozen=True)
class AircraftSpec:
    """A validated aircraft definition."""

    name: str
    description: str
    jsbsim_model: str
    systems: tuple[Path, ...]
    remove_from_stock: tuple[str, ...]
    """Stock elements left out of the composed model: names of ``<flight_control>`` channels or
    components, or of ``<system file=...>`` elements (see :func:`compose`)."""
    dt_s: float
    properties: tuple[tuple[str, float], ...]
    signals: Mapping[str, Signal]
    commands: Mapping[str, Signal]
    tunables: Mapping[str, str]
    envelope: Mapping[str, float]
    source: Path
    default_scenario: str = "paper"
    """The scenario a campaign, fly, tornado or identify that names this aircraft and no scenario
    flies: a shipped name, or an absolute path (resolved relative to the aircraft file)."""
    tuned_for: Mapping[str, object] = field(default_factory=lambda: {"jsbsim_model": "f16"})
    """What the SAS and the pilot gains were tuned on: ``jsbsim_model`` and, where given, the
    trim point (``altitude_m``, ``airspeed_mps``). Absent: ``{"jsbsim_model": "f16"}``."""
    settings: tuple[tuple[str, float], ...] = ()
    """JSBSim properties of hfsim's systems set when the model loads (the [sas], [wing_leveler],
    [altitude_hold], [autothrottle] and elevator keys), in the property's unit."""
    elevator_range_deg: tuple[float, float] = (-25.0, 25.0)
    """The elevator's travel, trailing edge up (nose up, negative) to down; the SAS clips to it. [deg]"""
    elevator_scale_deg: tuple[float, float] = (-25.0, 25.0)
    """The deflection the stock model gives a normalised elevator command of -1 and of +1. [deg]"""
    trim_mode: str = "full"
    elevator_warning_fraction: float = 0.8
    """A trim elevator beyond this fraction of its side of elevator_range_deg warns."""
    pilot_defaults: Mapping[str, Mapping[str, object]] = field(default_factory=dict)
    """Each pilot family's default settings on this airframe (``[pilot.<model>]``)."""
    pitch_plant: Mapping[str, object] | None = None
    """The identified hand-elevator-to-pitch plant (``[pitch_plant]``), for ``gain_rule =
    "phase_margin"``; None: the F-16's."""
    system_sources: tuple[tuple[str, str], ...] = ()
    """(system name, where it was found: ``shipped`` or the user's folder)."""
    reuse_executive: bool = True
    """A Flyer resets one JSBSim executive between flights (bit for bit a new one on the F-16, the
    737: tested); false loads the model afresh for each flight, where JSBSim's reset leaves a state
    behind (the C172P's piston engine)."""

    @property
    def untuned(self) -> bool:
        """The gains and SAS were tuned on another JSBSim airframe."""
        return self.tuned_for.get("jsbsim_model") != self.jsbsim_model


def _signal_table(table: object, field: str, required: tuple[str, ...]) -> dict[str, Signal]:
    if not isinstance(table, Mapping):
        raise must_be(field, "a table of name = { property = ..., scale = ... }", table)
    out: dict[str, Signal] = {}
    for name, entry in table.items():
        if isinstance(entry, str):
            entry = {"property": entry}
        if not isinstance(entry, Mapping) or not isinstance(entry.get("property"), str):
            raise must_be(f"{field}.{name}", "a table with a 'property' string", entry)
        for key in entry:
            if key not in _SIGNAL_KEYS:
                raise unknown_name(f"key in {field}.{name}", str(key), _SIGNAL_KEYS)
        scale = check_number(f"{field}.{name}.scale", entry.get("scale", 1.0))
        if scale == 0:
            raise must_be(f"{field}.{name}.scale", "a non-zero number", scale)
        out[name] = Signal(entry["property"], float(scale))
    for name in required:
        if name not in out:
            raise must_be(f"{field}.{name}", "given", None)
    return out


def stock_models() -> list[str]:
    """The airframes of the installed jsbsim package (folders of aircraft/ with <name>/<name>.xml)."""
    folder = _stock_root() / "aircraft"
    return sorted(p.name for p in folder.iterdir() if (p / f"{p.name}.xml").is_file())


def _check_jsbsim_model(model: str) -> None:
    if find_spec("jsbsim") is None:  # reading the file needs no JSBSim; composing it reports this
        return
    if (_stock_root() / "aircraft" / model / f"{model}.xml").is_file():
        return

    known = stock_models()
    close = difflib.get_close_matches(model, known, n=1)
    hint = f"did you mean {close[0]!r}? " if close else ""
    raise ConfigError(f"unknown JSBSim aircraft in aircraft.jsbsim_model {model!r}; {hint}"
                      f"the jsbsim package has: {', '.join(known)}")


def _resolve_systems(names: object, toml_path: Path) -> tuple[list[Path], tuple[tuple[str, str], ...]]:
    """Each system file: from the aircraft file's own ``systems/`` folder first, then hfsim's
    shipped ``aircraft/systems/``. A user's file that shadows a shipped name is logged."""
    if not isinstance(names, list):
        raise must_be("aircraft.systems", "a list of system names", names)
    own = toml_path.parent.resolve() / "systems"
    shipped = shipped_folder("aircraft").resolve() / "systems"
    places = [own] if own == shipped else [own, shipped]
    systems, sources = [], []
    for sys_name in names:
        check_file_name("aircraft.systems", sys_name)
        found = next((d / f"{sys_name}.xml" for d in places if (d / f"{sys_name}.xml").is_file()), None)
        if found is None:
            known = sorted({p.stem for d in places if d.is_dir() for p in d.glob("*.xml")})
            error = unknown_name("system in aircraft.systems", str(sys_name), known)
            raise UnknownNameError(f"{error} (searched {', '.join(str(d) for d in places)})")
        where = "shipped" if found.parent == shipped else str(found.parent)
        if where != "shipped" and (shipped / found.name).is_file():
            log.warning("aircraft %s: system %s from %s shadows the shipped one", toml_path.name, sys_name, where)
        else:
            log.info("aircraft %s: system %s from %s", toml_path.name, sys_name, found)
        systems.append(found)
        sources.append((str(sys_name), where))
    return systems, tuple(sources)


def _flag(field: str, value: object) -> bool:
    if not isinstance(value, bool):
        raise must_be(field, "true or false", value)
    return value


def _pair(field: str, value: object) -> tuple[float, float]:
    """[min, max] with min < 0 < max (a single number x stands for [-x, x]). [deg]"""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [-abs(value), abs(value)]
    if not isinstance(value, list) or len(value) != 2:
        raise must_be(field, "[min, max] in degrees, min < 0 < max", value)
    low, high = (float(check_number(field, v, unit="deg")) for v in value)
    if not low < 0.0 < high:
        raise must_be(field, "[min, max] in degrees, min < 0 < max", value)
    return low, high


def _system_settings(data: Mapping, systems: list[str]):
    """The properties the [sas], [wing_leveler], [altitude_hold], [autothrottle] sections set."""
    out: list[tuple[str, float]] = []
    sas = check_table("sas", data.get("sas", {}))
    elevator_range = _pair("sas.elevator_range_deg", sas.get("elevator_range_deg", 25.0))
    elevator_scale = _pair("sas.elevator_scale_deg", sas.get("elevator_scale_deg", list(elevator_range)))
    for section, keys in SYSTEM_SETTINGS.items():
        table = check_table(section, data.get(section, {}))
        allowed = (*keys, *_ELEVATOR_KEYS) if section == "sas" else tuple(keys)
        for key, value in table.items():
            if key not in allowed:
                raise unknown_name(f"key in [{section}]", str(key), allowed)
            if key in _ELEVATOR_KEYS:
                continue
            prop, factor, system = keys[key]
            if system not in systems:
                raise must_be(f"{section}.{key}", f"absent: the aircraft has no system {system!r}", value)
            out.append((prop, float(check_number(f"{section}.{key}", value)) * factor))
    if "hfsim_pitch_sas" in systems:
        out += [("hfsim/sas/elevator-min-deg", elevator_range[0]), ("hfsim/sas/elevator-max-deg", elevator_range[1]),
                ("hfsim/sas/elevator-norm-per-deg-up", -1.0 / elevator_scale[0]),
                ("hfsim/sas/elevator-norm-per-deg-down", 1.0 / elevator_scale[1])]
    return tuple(out), elevator_range, elevator_scale


def _default_scenario(value: object, toml_path: Path) -> str:
    """A shipped scenario's name stays a name; a path is taken from the aircraft file's folder."""
    if not isinstance(value, str) or not value.strip():
        raise must_be("aircraft.default_scenario", "a scenario name or a path to its TOML", value)
    if value.endswith(".toml") or "/" in value or "\\" in value:
        path = Path(value).expanduser()
        if not path.is_absolute():
            path = toml_path.parent / path
        return str(path.resolve())
    return value


def _tuned_for(value: object) -> dict[str, object]:
    if isinstance(value, str) and value:
        return {"jsbsim_model": value}
    table = check_table("aircraft.tuned_for", value)
    for key in table:
        if key not in _TUNED_FOR_KEYS:
            raise unknown_name("key in aircraft.tuned_for", str(key), _TUNED_FOR_KEYS)
    if not isinstance(table.get("jsbsim_model"), str):
        raise must_be("aircraft.tuned_for.jsbsim_model", "the JSBSim airframe the gains were tuned on",
                      table.get("jsbsim_model"))
    for key in ("altitude_m", "airspeed_mps"):
        if key in table:
            table[key] = float(check_number(f"aircraft.tuned_for.{key}", table[key], low=0))
    return table


def _pilot_defaults(table: object) -> dict[str, dict[str, object]]:
    """``[pilot.<model>]`` tables, each checked as that family's settings."""
    table = check_table("pilot", table)
    out = {}
    for model, settings in table.items():
        if model not in MODELS:
            raise unknown_name("pilot model in [pilot]", str(model), MODELS)
        settings = check_table(f"pilot.{model}", settings)
        if "model" in settings:
            raise must_be(f"pilot.{model}.model", "absent (the table's name is the model)", settings["model"])
        settings_from_mapping({"model": model, **settings}, field=f"pilot.{model}")
        out[model] = settings
    return out


def _pitch_plant(table: object) -> dict[str, object] | None:
    if table is None:
        return None
    table = check_table("pitch_plant", table)
    for key in table:
        if key not in _PLANT_KEYS:
            raise unknown_name("key in [pitch_plant]", str(key), _PLANT_KEYS)
    out = {"gain": float(check_number("pitch_plant.gain", table.get("gain"))),
           "delay_s": float(check_number("pitch_plant.delay_s", table.get("delay_s", 0.0), low=0, unit="s"))}
    for key in ("zeros", "poles"):
        values = table.get(key, [])
        if not isinstance(values, list):
            raise must_be(f"pitch_plant.{key}", "a list of real numbers or [re, im] pairs [rad/s]", values)
        roots: list = []
        for v in values:
            if isinstance(v, list) and len(v) == 2:  # a complex pair re +- j im
                re, im = (float(check_number(f"pitch_plant.{key}", x)) for x in v)
                roots += [complex(re, im), complex(re, -im)]
            else:
                roots.append(float(check_number(f"pitch_plant.{key}", v)))
        out[key] = tuple(roots)
    if not out["poles"]:
        raise must_be("pitch_plant.poles", "a non-empty list", [])
    return out


def load_aircraft(name_or_path: str | Path) -> AircraftSpec:
    """Read and validate an aircraft definition, by name (``f16``) or by path."""
    path = resolve("aircraft", name_or_path)
    data = read_toml(path, "aircraft")
    for key in data:
        if key not in _SECTIONS:
            raise unknown_name("section in the aircraft file", str(key), _SECTIONS)
    head = data.get("aircraft")
    if not isinstance(head, Mapping):
        raise must_be("aircraft", "a table", head)
    for key in head:
        if key not in _AIRCRAFT_KEYS:
            raise unknown_name("key in [aircraft]", str(key), _AIRCRAFT_KEYS)
    name = check_file_name("aircraft.name", head.get("name", path.stem))  # it names a cache folder
    model = head.get("jsbsim_model")
    if not isinstance(model, str) or not model:
        raise must_be("aircraft.jsbsim_model", "the name of a JSBSim aircraft", model)
    check_file_name("aircraft.jsbsim_model", model)  # a folder of JSBSim's aircraft/
    _check_jsbsim_model(model)
    dt_s = check_number("aircraft.dt_s", head.get("dt_s", 1.0 / 120.0), low=0, low_open=True, high=0.05, unit="s")
    systems, sources = _resolve_systems(head.get("systems", []), path)
    removed = head.get("remove_from_stock", [])
    if not isinstance(removed, list) or not all(isinstance(n, str) and n for n in removed):
        raise must_be("aircraft.remove_from_stock", "a list of names of stock channels, components or systems",
                      removed)
    props = head.get("properties", {})
    if not isinstance(props, Mapping):
        raise must_be("aircraft.properties", "a table of property = number", props)
    for key, value in props.items():
        check_number(f"aircraft.properties.{key!r}", value)
    envelope = data.get("envelope", {})
    if not isinstance(envelope, Mapping):
        raise must_be("envelope", "a table", envelope)
    for key in envelope:
        if key not in _ENVELOPE_KEYS + _OPTIONAL_ENVELOPE_KEYS:
            raise unknown_name("key in [envelope]", str(key), _ENVELOPE_KEYS + _OPTIONAL_ENVELOPE_KEYS)
    for key in _ENVELOPE_KEYS:
        check_number(f"envelope.{key}", envelope.get(key))
    if "min_airspeed_mps" in envelope:
        check_number("envelope.min_airspeed_mps", envelope["min_airspeed_mps"], low=0, unit="m/s")
    if not envelope["nz_min_g"] < 1.0 < envelope["nz_max_g"]:
        raise must_be("envelope.nz_max_g", "> 1 > envelope.nz_min_g (level flight is +1 g)",
                      (envelope["nz_min_g"], envelope["nz_max_g"]))
    tunables = data.get("tunables", {})
    if not isinstance(tunables, Mapping) or not all(isinstance(v, str) for v in tunables.values()):
        raise must_be("tunables", "a table of name = 'jsbsim/property'", tunables)
    settings, elevator_range, elevator_scale = _system_settings(data, [p.stem for p in systems])
    trim = check_table("trim", data.get("trim", {}))
    for key in trim:
        if key not in _TRIM_KEYS:
            raise unknown_name("key in [trim]", str(key), _TRIM_KEYS)
    trim_mode = trim.get("mode", "full")
    if trim_mode not in TRIM_MODES:
        raise unknown_name("mode in trim.mode", str(trim_mode), TRIM_MODES)
    warn_fraction = check_number("trim.elevator_warning_fraction", trim.get("elevator_warning_fraction", 0.8),
                                 low=0, high=1, low_open=True)
    return AircraftSpec(
        name=str(name),
        description=str(head.get("description", "")),
        jsbsim_model=model,
        systems=tuple(systems),
        remove_from_stock=tuple(removed),
        dt_s=float(dt_s),
        properties=tuple((str(k), float(v)) for k, v in props.items()),
        signals=_signal_table(data.get("signals"), "signals", _REQUIRED_SIGNALS),
        commands=_signal_table(data.get("commands"), "commands", _REQUIRED_COMMANDS),
        tunables=dict(tunables),
        envelope={k: float(envelope[k]) for k in (*_ENVELOPE_KEYS, *_OPTIONAL_ENVELOPE_KEYS) if k in envelope},
        source=path,
        default_scenario=_default_scenario(head.get("default_scenario", "paper"), path),
        tuned_for=_tuned_for(head.get("tuned_for", "f16")),
        settings=settings,
        elevator_range_deg=elevator_range,
        elevator_scale_deg=elevator_scale,
        trim_mode=trim_mode,
        elevator_warning_fraction=warn_fraction,
        pilot_defaults=_pilot_defaults(data.get("pilot", {})),
        pitch_plant=_pitch_plant(data.get("pitch_plant")),
        system_sources=sources,
        reuse_executive=_flag("aircraft.reuse_executive", head.get("reuse_executive", True)),
    )


TRIM_POINT_TOLERANCE = {"altitude_m": 500.0, "airspeed_fraction": 0.1}
"""``tuned_for`` matches a trim point within 500 m of altitude and 10 % of airspeed."""


def tuning_warnings(spec: AircraftSpec, sc) -> list[str]:
    """Whether `spec` flies settings tuned for another airframe, or for a trim point far from the
    scenario `sc`'s (:class:`~hfsim.scenario.Scenario`), as warnings."""
    tuned = spec.tuned_for
    if tuned.get("jsbsim_model") != spec.jsbsim_model:
        return [f"aircraft {spec.name!r} (JSBSim {spec.jsbsim_model!r}) flies SAS and pilot gains tuned for "
                f"{tuned.get('jsbsim_model')!r} (tuned_for in {spec.source.name}): its numbers say little about "
                "this airframe; tune it by the rule of docs/guide/aircraft.md"]
    far = []
    if "altitude_m" in tuned and abs(tuned["altitude_m"] - sc.altitude_m) > TRIM_POINT_TOLERANCE["altitude_m"]:
        far.append(f"{tuned['altitude_m']:g} m, not {sc.altitude_m:g} m")
    if "airspeed_mps" in tuned and abs(tuned["airspeed_mps"] - sc.airspeed_mps) > (
            TRIM_POINT_TOLERANCE["airspeed_fraction"] * tuned["airspeed_mps"]):
        far.append(f"{tuned['airspeed_mps']:g} m/s, not {sc.airspeed_mps:g} m/s")
    if far:
        return [f"aircraft {spec.name!r} was tuned at another trim point ({'; '.join(far)}; scenario "
                f"{sc.name!r}): its gains may not suit this one"]
    return []




class TuningWarning(UserWarning):
    """An airframe flies settings tuned for another airframe or trim point."""


def warn_if_untuned(spec: AircraftSpec, sc) -> None:
    """Issue :func:`tuning_warnings` as a :class:`TuningWarning`: each text once per process,
    whichever stage of a command flies the airframe (one registry for every caller, so the
    campaign and the tornado of `hfsim study` do not each print it; a change of the warning
    filters, as ``pytest.warns`` makes, starts it afresh). The command line prints it on one
    line on stderr, even with --quiet."""
    for text in tuning_warnings(spec, sc):
        warnings.warn_explicit(text, TuningWarning, __file__, 0, module=__name__, registry=_TUNING_WARNED)


_TUNING_WARNED: dict = {}


def default_scenario_of(aircraft: str | Path) -> str:
    """The scenario a command that names `aircraft` and no scenario flies (``default_scenario``)."""
    return load_aircraft(aircraft).default_scenario


@dataclass(frozen=True)
class ComposedModel:
    """A JSBSim root folder holding the composed aircraft ``model`` (engine/ links to the stock)."""

    root_dir: Path
    model: str


def cache_dir() -> Path:
    """Where composed models are kept: ``$HFSIM_CACHE_DIR``, else the user's cache folder."""
    env = os.environ.get("HFSIM_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "hfsim"


def _stock_root() -> Path:
    """The installed jsbsim package's root folder (found without importing it: only this module
    and hfsim.sim know JSBSim)."""
    spec = find_spec("jsbsim")
    if spec is None or spec.origin is None:
        raise ConfigError("the jsbsim package is not installed: pip install 'jsbsim>=1.3.3,<1.4'")
    return Path(spec.origin).parent


def _stock_elements(root: ET.Element) -> dict[str, tuple[ET.Element, ET.Element]]:
    """The stock elements `remove_from_stock` may name, as ``name -> (parent, element)``: each
    ``<system file=...>``, each ``<flight_control>`` channel and each component of a channel."""
    found: dict[str, tuple[ET.Element, ET.Element]] = {}
    for element in root.findall("system"):
        if element.get("file"):
            found[element.get("file")] = (root, element)
    for fcs in root.findall("flight_control"):
        for channel in fcs.findall("channel"):
            if channel.get("name"):
                found[channel.get("name")] = (fcs, channel)
            for component in channel:
                if component.get("name"):
                    found[component.get("name")] = (channel, component)
    return found


def _property_names(element: ET.Element) -> set[str]:
    """The properties the components in `element` define (their ``name`` attributes)."""
    return {e.get("name") for e in element.iter() if e.get("name") and "/" in e.get("name")}


def _referenced(root: ET.Element) -> set[str]:
    """Every word of the model's text and attribute values: the properties something reads."""
    words: set[str] = set()
    for element in root.iter():
        for text in (element.text, *element.attrib.values()):
            if text:
                words.update(w.lstrip("-") for w in text.split())
    return words


def _remove_stock(root: ET.Element, names: tuple[str, ...], stock_dir: Path) -> None:
    """Leave out the stock elements `names`. A property of a removed component that something
    left still reads is declared instead, at 0 (the value JSBSim gives a property before its
    component first runs), so that the model loads; the aircraft file removes only what its
    flight never uses (hfsim's ``fcs/fbw-override`` path bypasses it)."""
    if not names:
        return
    found = _stock_elements(root)
    removed: set[str] = set()
    for name in names:
        if name not in found:
            raise unknown_name("stock element in aircraft.remove_from_stock", name, found)
        parent, element = found[name]
        if element not in list(parent):
            continue  # inside a channel removed already
        parent.remove(element)
        removed |= _property_names(element)
        if element.tag == "system":
            system_file = stock_dir / "Systems" / f"{name}.xml"
            if system_file.is_file():
                removed |= _property_names(ET.parse(system_file).getroot())
    still_read = sorted(removed & _referenced(root))
    fcs = root.find("flight_control")
    if still_read and fcs is None:
        raise must_be("aircraft.remove_from_stock", "elements nothing else reads", still_read)
    for at, prop in enumerate(still_read):
        declared = ET.Element("property", {"value": "0"})
        declared.text = prop
        declared.tail = "\n  "
        fcs.insert(at, declared)


def _composed_xml(stock_xml: Path, systems: tuple[Path, ...], removed: tuple[str, ...] = ()) -> bytes:
    tree = ET.parse(stock_xml)
    root = tree.getroot()
    for child in list(root):
        if child.tag in ("input", "output"):
            root.remove(child)
    _remove_stock(root, removed, stock_xml.parent)
    children = list(root)
    at = next((i for i, c in enumerate(children) if c.tag == "flight_control"), len(children))
    for offset, sys_path in enumerate(systems):
        element = ET.Element("system", {"file": sys_path.stem})
        element.tail = "\n "
        root.insert(at + offset, element)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


def _stock_files(stock_dir: Path, model: str) -> list[Path]:
    """Every file of the stock airframe's folder besides its model XML (tops and sub-folders:
    ``Systems/``, an autopilot file such as the c172x's ``c172ap.xml``, reset files), sorted."""
    main = stock_dir / f"{model}.xml"
    return sorted(p for p in stock_dir.rglob("*") if p.is_file() and p != main and "__pycache__" not in p.parts)


def _system_label(spec: AircraftSpec, sys_path: Path) -> str:
    """A system's input name: a user's system by its folder relative to the aircraft file (a
    moved study folder keeps its inputs' names, so it still resumes), a shipped one by its name."""
    where = dict(spec.system_sources).get(sys_path.stem, "shipped")
    if where == "shipped":
        return f"system {sys_path.name}"
    relative = os.path.relpath(where, Path(spec.source).resolve().parent)
    return f"system {sys_path.name} from " + (where if relative.startswith("..") else f"./{Path(relative).as_posix()}")


def input_files(spec: AircraftSpec) -> dict[str, Path]:
    """Every file the composed model is made of: the aircraft TOML, hfsim's XML systems (labelled
    with the folder they came from where that is not hfsim's shipped one), the stock JSBSim
    airframe and every other file of its folder. (Their contents are what a dataset's manifest
    hashes.)"""
    files = {f"aircraft {spec.source.name}": spec.source}
    for sys_path in spec.systems:
        files[_system_label(spec, sys_path)] = sys_path
    stock_dir = _stock_root() / "aircraft" / spec.jsbsim_model
    files[f"JSBSim model {spec.jsbsim_model}.xml"] = stock_dir / f"{spec.jsbsim_model}.xml"
    for path in _stock_files(stock_dir, spec.jsbsim_model):
        files[f"JSBSim file {spec.jsbsim_model}/{path.relative_to(stock_dir).as_posix()}"] = path
    return files


def compose(spec: AircraftSpec) -> ComposedModel:
    """Compose (or find in the cache) the JSBSim model of `spec`: the composed XML beside a link
    to every other file of the stock airframe's folder, hfsim's systems in its ``Systems/``."""
    stock = _stock_root()
    stock_dir = stock / "aircraft" / spec.jsbsim_model
    stock_xml = stock_dir / f"{spec.jsbsim_model}.xml"
    if not stock_xml.is_file():
        _check_jsbsim_model(spec.jsbsim_model)
    xml = _composed_xml(stock_xml, spec.systems, spec.remove_from_stock)
    stock_files = _stock_files(stock_dir, spec.jsbsim_model)
    digest = hashlib.sha256(xml)
    for sys_path in spec.systems:
        digest.update(sys_path.name.encode() + b"\0" + sys_path.read_bytes())
    for path in stock_files:
        digest.update(path.relative_to(stock_dir).as_posix().encode() + b"\0" + path.read_bytes())
    digest.update(str(stock).encode())
    model = f"hfsim_{spec.name}"
    key = f"{model}-{digest.hexdigest()[:16]}"
    root = cache_dir() / "models" / key
    if (root / "aircraft" / model / f"{model}.xml").is_file():
        return ComposedModel(root, model)

    log.info("composing JSBSim model %s in %s", model, root)
    root.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{key}-", dir=root.parent))
    try:
        aircraft_dir = tmp / "aircraft" / model
        (aircraft_dir / "Systems").mkdir(parents=True)
        (aircraft_dir / f"{model}.xml").write_bytes(xml)
        for f in stock_files:
            link = aircraft_dir / f.relative_to(stock_dir)
            link.parent.mkdir(parents=True, exist_ok=True)
            link.symlink_to(f)
        for sys_path in spec.systems:
            target = aircraft_dir / "Systems" / sys_path.name
            if target.is_symlink():  # a stock system of the same name: hfsim's is the one used
                target.unlink()
            shutil.copyfile(sys_path, target)
        for sub in ("engine", "systems"):
            (tmp / sub).symlink_to(stock / sub, target_is_directory=True)
        try:
            os.rename(tmp, root)
        except OSError:  # another process composed it first: theirs is identical
            if not (root / "aircraft" / model / f"{model}.xml").is_file():
                raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return ComposedModel(root, model)
