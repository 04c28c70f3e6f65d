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

import hashlib
import logging
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from .config_keys import key_names, section_names
from .errors import check_file_name, check_number, must_be, unknown_name
from .resources import read_toml, resolve

__all__ = ["Signal", "AircraftSpec", "ComposedModel", "load_aircraft", "compose", "cache_dir", "input_files"]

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
_ENVELOPE_KEYS = key_names("aircraft", "envelope")
_SECTIONS = section_names("aircraft")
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
    dt_s = check_number("aircraft.dt_s", head.get("dt_s", 1.0 / 120.0), low=0, low_open=True, high=0.05, unit="s")
    systems_dir = path.parent / "systems"
    systems = []
    if not isinstance(head.get("systems", []), list):
        raise must_be("aircraft.systems", "a list of system names", head.get("systems"))
    for sys_name in head.get("systems", []):
        check_file_name("aircraft.systems", sys_name)
        sys_path = systems_dir / f"{sys_name}.xml"
        if not sys_path.is_file():
            known = [p.stem for p in systems_dir.glob("*.xml")]
            raise unknown_name("system in aircraft.systems", str(sys_name), known)
        systems.append(sys_path)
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
        if key not in _ENVELOPE_KEYS:
            raise unknown_name("key in [envelope]", str(key), _ENVELOPE_KEYS)
    for key in _ENVELOPE_KEYS:
        check_number(f"envelope.{key}", envelope.get(key))
    if not envelope["nz_min_g"] < 1.0 < envelope["nz_max_g"]:
        raise must_be("envelope.nz_max_g", "> 1 > envelope.nz_min_g (level flight is +1 g)",
                      (envelope["nz_min_g"], envelope["nz_max_g"]))
    tunables = data.get("tunables", {})
    if not isinstance(tunables, Mapping) or not all(isinstance(v, str) for v in tunables.values()):
        raise must_be("tunables", "a table of name = 'jsbsim/property'", tunables)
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
        envelope={k: float(envelope[k]) for k in _ENVELOPE_KEYS},
        source=path,
    )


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
    import jsbsim  # only this module and hfsim.sim know JSBSim

    return Path(jsbsim.get_default_root_dir())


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


def input_files(spec: AircraftSpec) -> dict[str, Path]:
    """Every file the composed model is made of: the aircraft TOML, hfsim's XML systems and the
    stock JSBSim airframe. (Their contents are what a dataset's manifest hashes.)"""
    files = {f"aircraft {spec.source.name}": spec.source}
    for sys_path in spec.systems:
        files[f"system {sys_path.name}"] = sys_path
    stock_xml = _stock_root() / "aircraft" / spec.jsbsim_model / f"{spec.jsbsim_model}.xml"
    files[f"JSBSim model {spec.jsbsim_model}.xml"] = stock_xml
    return files


def compose(spec: AircraftSpec) -> ComposedModel:
    """Compose (or find in the cache) the JSBSim model of `spec`."""
    stock = _stock_root()
    stock_dir = stock / "aircraft" / spec.jsbsim_model
    stock_xml = stock_dir / f"{spec.jsbsim_model}.xml"
    if not stock_xml.is_file():
        known = [p.name for p in (stock / "aircraft").iterdir() if (p / f"{p.name}.xml").is_file()]
        raise unknown_name("JSBSim aircraft in aircraft.jsbsim_model", spec.jsbsim_model, known)
    xml = _composed_xml(stock_xml, spec.systems, spec.remove_from_stock)
    digest = hashlib.sha256(xml)
    for sys_path in spec.systems:
        digest.update(sys_path.name.encode() + b"\0" + sys_path.read_bytes())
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
        stock_systems = stock_dir / "Systems"
        if stock_systems.is_dir():
            for f in stock_systems.iterdir():
                (aircraft_dir / "Systems" / f.name).symlink_to(f)
        for sys_path in spec.systems:
            shutil.copyfile(sys_path, aircraft_dir / "Systems" / sys_path.name)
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
