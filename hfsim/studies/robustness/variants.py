"""The variants file of `hfsim robustness`: named readings of what the paper leaves unspecified.

A variants file is TOML, one table per variant (``data/variants/default.toml`` is the shipped
one)::

    [variants.default]                     # no settings: hfsim's own readings, as `hfsim paper`
    description = "hfsim's readings"

    [variants.climb_300m]
    description = "a 300 m climb in the same 30 s"
    why = "the standing errors grow with the climb ..."   # the physics, for the report
    scenario.reference.climb_m = 300.0     # any key of the scenario file, by its section

    [variants.integral]
    pilot.law = "integral"                 # any setting of hfsim.pilots (docs/pilots.md)
    pilot.pitch_ki_deg_per_deg_s = 0.5

    [variants.dt_60]
    aircraft.dt_s = 0.016666666666666666   # the JSBSim step [s]
    numerical_check_of = "default"         # the same model, integrated otherwise: compared run
                                           # by run with "default", left out of the tally

    [variants.noise]
    pilot.error_mode = "noise"
    tornado.replicates = 20                # tornado keys: replicates, fraction

A variant's settings change the flight of the shipped study (the ``paper`` campaign, the
``tornado`` file, their scenario and aircraft); what it leaves alone stays as shipped, so a
variant without settings is `hfsim paper`'s study. Everything is checked when the file is read,
before any flight: an unknown key gets a did-you-mean, a bad value the one-line error naming
``variants.<name>.<key>``.

:func:`prepare_variant` turns a variant into its campaign and tornado configs, writing its
scenario and aircraft files (with a copy of the aircraft's ``systems/`` folder beside it, where
the aircraft file looks for them) into the variant's ``inputs/`` folder of the study.
"""

from __future__ import annotations

import copy
import difflib
import math
import re
import shutil
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ... import resources
from ...aircraft import load_aircraft
from ...campaign.config import load_campaign, to_toml
from ...config_keys import key_names
from ...errors import ConfigError, UnknownNameError, check_integer, check_number, must_be, unknown_name
from ...files import write_text_atomic
from ...pilot import PilotSettings
from ...pilots import MODELS, setting_names, settings_from_mapping
from ...resources import read_toml, resolve
from ...scenario import SCENARIO_KEYS, load_scenario, scenario_from_dict
from ..tornado.config import MAX_REPLICATES, load_tornado

__all__ = [
    "DEFAULT_VARIANTS",
    "SETTING_SECTIONS",
    "Variant",
    "VariantConfigs",
    "VariantsFile",
    "load_variants",
    "prepare_variant",
    "shipped_variants_folder",
    "variants_from_dict",
]

DEFAULT_VARIANTS = "default"
"""The shipped variants file (``data/variants/default.toml``)."""
ROOT = "variants"
SETTING_SECTIONS = ("pilot", "scenario", "aircraft", "tornado")
"""The tables a variant may set: pilot, scenario (by its file's sections), aircraft, tornado."""
_VARIANT_KEYS = key_names("variants", "variants")
_TEXT_KEYS = tuple(k for k in _VARIANT_KEYS if k not in SETTING_SECTIONS)
_AIRCRAFT_KEYS = key_names("variants", "variants.NAME.aircraft")
_TORNADO_KEYS = key_names("variants", "variants.NAME.tornado")
NUMERICAL_SCENARIO_KEYS = ("performance.fpi_sample_rate_hz",)
"""Scenario keys that a numerical check may change besides aircraft.dt_s (how the flight is
integrated and sampled, not what is flown)."""
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")
INPUTS_DIR = "inputs"
"""The folder of a variant's scenario and aircraft files (``DIR/variants/<name>/inputs``)."""


def _unknown(field: str, key: str, known) -> UnknownNameError:
    """``unknown setting 'variants.x.pilot.kp'; did you mean 'variants.x.pilot.pitch_kp...'?``"""
    known = sorted(known)
    prefixed = [k for k in known if k.startswith(key)] if key else []
    # a key written without its unit (pitch_kp) is the likeliest slip: its full name first
    close = prefixed[:1] if len(prefixed) == 1 else difflib.get_close_matches(key, known, n=1)
    if close:
        hint = f"did you mean '{field}.{close[0]}'?"
    else:
        hint = "known: " + (", ".join(repr(k) for k in known) if known else "none")
    return UnknownNameError(f"unknown setting '{field}.{key}'; {hint}")


def _scenario_keys() -> dict[str, tuple[str, ...]]:
    return SCENARIO_KEYS


def _pilot_keys() -> tuple[str, ...]:
    return tuple(dict.fromkeys(name for model in MODELS for name in setting_names(model)))


@dataclass(frozen=True)
class Variant:
    """One named reading: what it changes in the shipped study's flight."""

    name: str
    description: str = ""
    why: str = ""
    """The physics of the reading: why it moves (or keeps) the findings; shown in the report."""
    pilot: dict[str, object] = field(default_factory=dict)
    """Pilot settings to set, of any family with its ``model`` (the campaign's and the tornado's ``[pilot]`` table)."""
    scenario: dict[str, dict[str, object]] = field(default_factory=dict)
    """Scenario file keys to set, by section (``{"reference": {"climb_m": 300.0}}``)."""
    aircraft: dict[str, object] = field(default_factory=dict)
    """Aircraft file keys to set in ``[aircraft]``: ``dt_s``. [s]"""
    tornado: dict[str, object] = field(default_factory=dict)
    """Tornado keys to set: ``replicates``, ``fraction``."""
    numerical_check_of: str | None = None
    """The variant this one checks numerically (same model, other integration): its FPIs are
    compared run by run with that variant's, and it is left out of the tally of readings."""

    @property
    def is_check(self) -> bool:
        return self.numerical_check_of is not None

    def settings(self) -> dict[str, object]:
        """What the variant changes, flat: ``{"pilot.law": "integral", ...}`` (empty: none)."""
        out: dict[str, object] = {f"pilot.{k}": v for k, v in self.pilot.items()}
        for section, table in self.scenario.items():
            out.update({f"scenario.{section}.{k}": v for k, v in table.items()})
        out.update({f"aircraft.{k}": v for k, v in self.aircraft.items()})
        out.update({f"tornado.{k}": v for k, v in self.tornado.items()})
        return out

    def settings_text(self) -> str:
        s = self.settings()
        return "; ".join(f"{k} = {v!r}" for k, v in s.items()) or "none (as shipped)"

    def to_dict(self) -> dict[str, object]:
        data: dict[str, object] = {"name": self.name, "description": self.description, "why": self.why}
        for key in SETTING_SECTIONS:
            if getattr(self, key):
                data[key] = copy.deepcopy(getattr(self, key))
        if self.numerical_check_of is not None:
            data["numerical_check_of"] = self.numerical_check_of
        return data

    def flight_dict(self) -> dict[str, object]:
        """What shapes this variant's flights (a stage key's part: no texts)."""
        return {k: v for k, v in self.to_dict().items() if k in SETTING_SECTIONS}


@dataclass(frozen=True)
class VariantsFile:
    """A validated variants file, its variants in file order."""

    source: str
    variants: tuple[Variant, ...]
    flyer: str | None = None
    """A flyer factory by import path that flies every variant instead of JSBSim (tests:
    ``dataclasses.replace(load_variants(path), flyer="module:callable")``), or None."""

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.variants)

    def get(self, name: str) -> Variant:
        for v in self.variants:
            if v.name == name:
                return v
        raise _unknown(ROOT, name, self.names)

    def to_dict(self) -> dict[str, object]:
        return {"source": self.source, "variants": [v.to_dict() for v in self.variants],
                **({"flyer": self.flyer} if self.flyer is not None else {})}


def _text(field: str, value: object) -> str:
    if not isinstance(value, str):
        raise must_be(field, "a string", value)
    return value


def _known_table(field: str, value: object, known, what: str = "a table") -> Mapping:
    """`value`, a table (`what` says of what) whose keys are all among `known`."""
    if not isinstance(value, Mapping):
        raise must_be(field, what, value)
    for key in value:
        if key not in known:
            raise _unknown(field, str(key), known)
    return value


def _pilot(field: str, value: object) -> dict[str, object]:
    _known_table(field, value, _pilot_keys(), "a table of pilot settings")
    settings_from_mapping(value, field=field)  # names a bad value as variants.<name>.pilot.<key>
    return copy.deepcopy(dict(value))


def _scenario(field: str, value: object) -> dict[str, dict[str, object]]:
    if not isinstance(value, Mapping):
        raise must_be(field, "a table of scenario sections", value)
    keys = _scenario_keys()
    for section, table in value.items():
        if section not in keys:
            raise _unknown(field, str(section), keys)
        if not isinstance(table, Mapping):
            raise must_be(f"{field}.{section}", "a table", table)
        for key in table:
            if key not in keys[section]:
                raise _unknown(f"{field}.{section}", str(key), keys[section])
    scenario_from_dict({s: dict(t) for s, t in value.items()}, field=field)  # names variants.<name>.scenario.<key>
    return {s: copy.deepcopy(dict(t)) for s, t in value.items()}


def _aircraft(field: str, value: object) -> dict[str, object]:
    _known_table(field, value, _AIRCRAFT_KEYS)
    out: dict[str, object] = {}
    if "dt_s" in value:  # the bounds of hfsim.aircraft's own check
        out["dt_s"] = float(check_number(f"{field}.dt_s", value["dt_s"], low=0, low_open=True, high=0.05, unit="s"))
    return out


def _tornado(field: str, value: object) -> dict[str, object]:
    _known_table(field, value, _TORNADO_KEYS)
    out: dict[str, object] = {}
    if "replicates" in value:
        out["replicates"] = check_integer(f"{field}.replicates", value["replicates"], minimum=1,
                                          maximum=MAX_REPLICATES)
    if "fraction" in value:
        out["fraction"] = float(check_number(f"{field}.fraction", value["fraction"], low=0, high=1,
                                             low_open=True, high_open=True))
    return out


_READERS = {"pilot": _pilot, "scenario": _scenario, "aircraft": _aircraft, "tornado": _tornado}


def _variant(name: str, table: object) -> Variant:
    field = f"{ROOT}.{name}"
    if not _NAME.match(name):
        raise must_be(f"variant name {name!r}", "1 to 64 letters, digits, '_' or '-', starting with a letter "
                      "or digit (it names a folder)", name)
    _known_table(field, table, _VARIANT_KEYS)
    kwargs: dict[str, object] = {"name": name}
    for key in _TEXT_KEYS:
        if key in table:
            kwargs[key] = _text(f"{field}.{key}", table[key])
    for key, reader in _READERS.items():
        if key in table:
            kwargs[key] = reader(f"{field}.{key}", table[key])
    return Variant(**kwargs)


def variants_from_dict(data: Mapping[str, object], source: str = "variants file") -> VariantsFile:
    """Validate a variants file's tables (``{"variants": {name: {...}}}``)."""
    if not isinstance(data, Mapping):
        raise must_be(ROOT, "a table", data)
    for key in data:
        if key != ROOT:
            raise UnknownNameError(f"unknown section {key!r} in the variants file {source!r}; "
                                   f"did you mean {ROOT!r}? (one [{ROOT}.<name>] table per variant)")
    table = data.get(ROOT)
    if not isinstance(table, Mapping) or not table:
        raise must_be(f"{ROOT} of {source!r}", f"at least one [{ROOT}.<name>] table", table)
    variants = tuple(_variant(str(name), t) for name, t in table.items())
    names = [v.name for v in variants]
    for v in variants:
        of = v.numerical_check_of
        if of is None:
            continue
        field = f"{ROOT}.{v.name}.numerical_check_of"
        if of == v.name:
            raise must_be(field, "another variant's name", of)
        if of not in names:
            raise unknown_name(f"variant in {field}", of, [n for n in names if n != v.name])
        if next(w for w in variants if w.name == of).is_check:
            raise must_be(field, "a variant that is not itself a numerical check", of)
        numerical = {f"aircraft.{k}" for k in _AIRCRAFT_KEYS} | {f"scenario.{k}" for k in NUMERICAL_SCENARIO_KEYS}
        other = sorted(set(v.settings()) - numerical)
        if other:
            raise must_be(field, "given only on a variant whose settings are numerical ("
                          + ", ".join(sorted(numerical)) + f"), not a reading of the model such as {other[0]}", of)
    return VariantsFile(source=source, variants=variants)


def shipped_variants_folder() -> Path:
    """``data/variants``: where the shipped variants files are."""
    return resources.shipped_folder("variants")


def load_variants(name_or_path: str | Path | None = None) -> VariantsFile:
    """Read and validate a variants file (a path, or a shipped name; None: the shipped default)."""
    path = resources.resolve("variants", DEFAULT_VARIANTS if name_or_path is None else name_or_path,
                             noun="variants file")
    return variants_from_dict(read_toml(path, "variants"), source=str(path))


# --- a variant's configs and files ----------------------------------------------------------------


@dataclass(frozen=True)
class VariantConfigs:
    """A variant's campaign and tornado configs (their scenario and aircraft are files of the
    variant's ``inputs/`` folder where the variant changes them, else the shipped names)."""

    variant: Variant
    campaign: object
    """:class:`hfsim.campaign.config.CampaignConfig`"""
    tornado: object
    """:class:`hfsim.studies.tornado.TornadoConfig`"""


def _write_if_changed(text: str, path: Path) -> None:
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        write_text_atomic(text, path)


def _scenario_file(variant: Variant, base: str, folder: Path) -> str:
    data = load_scenario(base).to_dict()
    for section, table in variant.scenario.items():
        data.setdefault(section, {}).update(table)
    data["scenario"]["name"] = f"{data['scenario']['name']}-{variant.name}"
    data["scenario"]["description"] = (f"{data['scenario'].get('description', '')} "
                                       f"[variant {variant.name}: {variant.settings_text()}]").strip()
    path = folder / "scenario.toml"
    folder.mkdir(parents=True, exist_ok=True)
    _write_if_changed("# written by hfsim robustness; do not edit (it is rewritten)\n" + to_toml(data), path)
    load_scenario(path)
    return str(path.resolve())


def _aircraft_file(variant: Variant, base: str, folder: Path) -> str:
    source = resolve("aircraft", base)
    data = read_toml(source, "aircraft")
    data.setdefault("aircraft", {}).update(variant.aircraft)
    target = folder / "aircraft"
    systems = source.parent / "systems"
    if systems.is_dir():  # the aircraft file finds its systems in systems/ beside it
        (target / "systems").mkdir(parents=True, exist_ok=True)
        for xml in sorted(systems.glob("*.xml")):
            copy_to = target / "systems" / xml.name
            if not copy_to.is_file() or copy_to.read_bytes() != xml.read_bytes():
                shutil.copyfile(xml, copy_to)
    target.mkdir(parents=True, exist_ok=True)
    path = target / source.name
    _write_if_changed("# written by hfsim robustness; do not edit (it is rewritten)\n" + to_toml(data), path)
    load_aircraft(path)
    return str(path.resolve())


def prepare_variant(
    variant: Variant,
    folder: str | Path,
    *,
    runs: int,
    seed: int | None = None,
    campaign: str = "paper",
    tornado: str = "tornado",
    flyer: str | None = None,
) -> VariantConfigs:
    """The variant's campaign config (`runs` runs; `seed` None keeps the campaign file's) and
    tornado config, writing its scenario and aircraft files under ``folder/inputs`` when it
    changes them. A variant without settings gives the shipped configs unchanged but for runs
    and name, whose flights are `hfsim paper`'s. `flyer` (an import path) flies both instead of JSBSim."""
    base = load_campaign(campaign)
    base_tornado = load_tornado(tornado)
    inputs = Path(folder) / INPUTS_DIR
    scenario = _scenario_file(variant, base.scenario, inputs) if variant.scenario else base.scenario
    aircraft = _aircraft_file(variant, base.aircraft, inputs) if variant.aircraft else base.aircraft
    changes: dict[str, object] = {"name": variant.name, "runs": runs, "scenario": scenario, "aircraft": aircraft,
                                  **({"flyer": flyer} if flyer is not None else {})}
    if seed is not None:
        changes["seed"] = seed
    if variant.pilot:
        changes["pilot"] = {**(base.pilot or {}), **variant.pilot}
    config = base.replace(**changes)
    if base_tornado.scenario != base.scenario or base_tornado.aircraft != base.aircraft:
        raise ConfigError(f"the tornado file {tornado!r} flies another scenario or aircraft than the campaign "
                          f"{campaign!r}; a variant changes both the same way")
    t_changes: dict[str, object] = {"name": variant.name, "scenario": scenario, "aircraft": aircraft,
                                    **({"flyer": flyer} if flyer is not None else {}), **variant.tornado}
    if seed is not None:
        t_changes["seed"] = seed
    if variant.pilot:
        t_changes["pilot"] = {**(base_tornado.pilot or {}), **variant.pilot}
    return VariantConfigs(variant, config, base_tornado.replace(**t_changes))


def effective_gains_deg(pilot: Mapping[str, object] | None, reaction_time_s: float = 0.30) -> dict[str, float]:
    """The printed law's effective gains ``Kp + Ki T_RT`` at a reaction time (the Table 2
    baseline, 0.30 s, by default): what a pure-delay variant (Ki = 0) must match. [deg/deg, deg/m]"""
    s = PilotSettings.from_mapping(pilot)
    if not math.isfinite(reaction_time_s):
        raise must_be("reaction_time_s", "a finite number", reaction_time_s)
    return {"pitch_deg_per_deg": s.pitch_kp_deg_per_deg + s.pitch_ki_deg_per_deg_s * reaction_time_s,
            "altitude_deg_per_m": s.altitude_kp_deg_per_m + s.altitude_ki_deg_per_m_s * reaction_time_s}
