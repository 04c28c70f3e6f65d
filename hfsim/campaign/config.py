"""The campaign configuration: one TOML file, one frozen dataclass, validated here and only here.

The file (``data/campaigns/paper.toml`` is the paper's)::

    [campaign]
    name = "paper"
    scenario = "paper"
    aircraft = "f16"
    runs = 500
    seed = 2014
    design = "mc"        # mc | lhs | sobol | file (with design_file = "points.parquet" or .csv)

    [output]
    trajectories = true
    trajectory_rate_hz = 2.0

    [factors.dwell_time_s]           # one table per factor; a missing one is Table 1's
    distribution = "shifted_rayleigh"
    shift = 0.05
    sigma = 0.2

    [pilot]                          # optional: pilot settings, passed to the flight
    ...

Errors name the key with the ``campaign.`` prefix for the whole file, e.g.
``campaign.factors.dwell_time_s.sigma must be > 0; got -0.2``.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .. import pilots
from ..config_keys import key_names, section_names
from ..design import DESIGNS, read_design_file
from ..errors import ConfigError, check_integer, check_name, check_number, check_table, must_be, unknown_name
from ..factors import DistributionSpec, FACTORS, FACTOR_NAMES, parse_distribution, table1_population
from ..resources import known_names, read_toml, resolve
from ..seeds import check_seed_value

__all__ = [
    "DESIGNS",
    "EXTENSIBLE_DESIGNS",
    "config_path",
    "OutputConfig",
    "CampaignConfig",
    "load_campaign",
    "as_campaign",
    "campaign_names",
    "check_flyer",
    "check_names",
    "to_toml",
]

ROOT = "campaign"
"""Prefix of every field name in errors: the file is the ``campaign``."""

_CAMPAIGN_DEFAULTS = {"aircraft": "f16", "design": "mc"}
"""A campaign without ``scenario`` flies its aircraft's ``default_scenario``."""
_CAMPAIGN_KEYS = key_names("campaign", "campaign")
MAX_RUNS = 10_000_000
"""The most runs a campaign may ask for (a design is held in memory: 10^7 runs is 480 MB)."""
_SECTIONS = section_names("campaign")
EXTENSIBLE_DESIGNS = ("mc", "file")
"""Designs whose first N rows do not depend on the number of runs: a campaign of one of them is
extended by a larger ``runs`` (lhs and sobol spread their points over all the runs)."""
_PATH_KEYS = ("scenario", "aircraft", "design_file")


def config_path(value: str, base_dir: str | Path | None, *, always_path: bool = False) -> str:
    """A file named in a config file, read relative to that file's folder `base_dir`.

    A value that is a path (it ends in ``.toml`` or holds a slash, the rule of
    :func:`hfsim.resources.resolve`; any value where `always_path`) and is relative becomes
    ``base_dir/value``, absolute; an absolute path, and a shipped name (``"paper"``, ``"f16"``),
    are returned as they are. Without `base_dir` a relative path is left as it is (read from
    the current folder where it is used).
    """
    text = str(value)
    is_path = always_path or text.endswith(".toml") or "/" in text or "\\" in text
    if not is_path:
        return text
    path = Path(text).expanduser()
    if path.is_absolute() or base_dir is None:
        return str(path) if path.is_absolute() else text
    return str((Path(base_dir) / path).resolve())


@dataclass(frozen=True)
class OutputConfig:
    """What the dataset holds besides the runs table."""

    trajectories: bool = True
    """Write ``trajectories/part-*.parquet``."""
    trajectory_rate_hz: float = 2.0
    """Sample rate of the stored trajectories (decimated from the scenario's rate). [Hz]"""
    trajectory_signals: tuple[str, ...] | None = None
    """Signals of the aircraft's signal map to store (None: the standard set of
    ``hfsim.schema.TRAJECTORY_COLUMNS``)."""

    def to_dict(self) -> dict[str, object]:
        out: dict[str, object] = {"trajectories": self.trajectories, "trajectory_rate_hz": self.trajectory_rate_hz}
        if self.trajectory_signals is not None:
            out["trajectory_signals"] = list(self.trajectory_signals)
        return out


def head_table(data: Mapping, root: str, keys, defaults: Mapping) -> dict:
    """The table ``[root]`` of a config file's `data`: its keys among `keys`, with `defaults`
    for those it does not give, and the aircraft's own scenario unless it names one."""
    head = check_table(root, data.get(root, {}))
    for key in head:
        if key not in keys:
            raise unknown_name(f"key in [{root}]", str(key), keys)
    given = set(head)
    head = {**defaults, **head}
    if "scenario" not in given:  # the aircraft's own scenario (paper for the f16)
        from ..aircraft import default_scenario_of

        head["scenario"] = default_scenario_of(check_name(f"{root}.aircraft", head["aircraft"]))
    return head


@dataclass(frozen=True)
class CampaignConfig:
    """A validated campaign. Build it with :func:`load_campaign` or :meth:`from_dict`."""

    name: str
    scenario: str
    aircraft: str
    runs: int
    seed: int
    design: str
    factors: dict[str, DistributionSpec]
    """One distribution per factor, in canonical order (all six are always present)."""
    output: OutputConfig = field(default_factory=OutputConfig)
    pilot: dict[str, object] | None = None
    """The ``[pilot]`` table as written (validated by ``hfsim.pilots``: its ``model`` picks the family), or None."""
    design_file: str | None = None
    """With ``design = "file"``: the Parquet or CSV file of the runs' factor values (absolute path)."""
    base_dir: str | None = field(default=None, compare=False)
    """The folder of the config file (absolute), which its relative paths are read from (the
    current folder for a config built in code)."""
    flyer: str | None = None
    """A flyer factory by import path (``"module:callable"``, :attr:`hfsim.campaign.worker.FlightSpec.flyer`)
    flying instead of JSBSim (tests, crash harnesses), or None."""
    written: dict = field(default_factory=dict, compare=False)
    """``scenario``, ``aircraft``, ``design_file`` as the file wrote them, where they differ from
    the resolved fields (relative paths): what :meth:`to_dict` writes, so the config, its hash
    and its identity do not depend on where the study folder lies."""

    def design_file_sha256(self) -> str:
        """SHA-256 of the design file's bytes (what the dataset is tied to)."""
        return hashlib.sha256(Path(self.design_file).read_bytes()).hexdigest()

    # -- construction ---------------------------------------------------------------------

    @classmethod
    def from_dict(
        cls, data: Mapping[str, object], *, default_name: str | None = None, base_dir: str | Path | None = None
    ) -> CampaignConfig:
        """Validate a mapping in the TOML layout (``{"campaign": {...}, "factors": {...}, ...}``).

        Relative ``scenario``, ``aircraft`` and ``design_file`` paths are read from `base_dir`
        (the config file's folder: :func:`config_path`), else from the current folder.
        """
        if not isinstance(data, Mapping):
            raise must_be(ROOT, "a table", data)
        if "tornado" in data and "campaign" not in data:
            raise ConfigError("this is a tornado file, not a campaign: run it with `hfsim tornado FILE`")
        for key in data:
            if key not in _SECTIONS:
                raise unknown_name("section in the campaign file", str(key), _SECTIONS)
        head = head_table(data, ROOT, _CAMPAIGN_KEYS, _CAMPAIGN_DEFAULTS)
        if "name" not in head and default_name is not None:
            head["name"] = default_name
        name = check_name(f"{ROOT}.name", head.get("name"))
        scenario = check_name(f"{ROOT}.scenario", head["scenario"])
        aircraft = check_name(f"{ROOT}.aircraft", head["aircraft"])
        base = str(Path(base_dir or ".").expanduser().resolve())
        written = {"scenario": scenario, "aircraft": aircraft}
        scenario, aircraft = config_path(scenario, base), config_path(aircraft, base)
        seed = check_seed_value(f"{ROOT}.seed", head.get("seed"))
        design = head["design"]
        if not isinstance(design, str):
            raise must_be(f"{ROOT}.design", "one of " + ", ".join(DESIGNS), design)
        if design not in DESIGNS:
            raise unknown_name(f"design in {ROOT}.design", design, DESIGNS)
        design_file = None
        if design == "file":
            written["design_file"] = check_name(f"{ROOT}.design_file", head.get("design_file"))
            path = Path(config_path(written["design_file"], base, always_path=True))
            rows = len(read_design_file(path, field=f"{ROOT}.design_file"))
            design_file = str(path.resolve())
            runs = rows if head.get("runs") is None else check_integer(
                f"{ROOT}.runs", head.get("runs"), minimum=1, maximum=rows)
        else:
            if head.get("design_file") is not None:
                raise must_be(f"{ROOT}.design_file", 'given only with design = "file"', head["design_file"])
            runs = check_integer(f"{ROOT}.runs", head.get("runs"), minimum=1, maximum=MAX_RUNS)
        resolved = {"scenario": scenario, "aircraft": aircraft, "design_file": design_file}
        return cls(
            name=name,
            scenario=scenario,
            aircraft=aircraft,
            runs=runs,
            seed=seed,
            design=design,
            factors=_factors(data.get("factors", {})),
            output=_output(data.get("output", {})),
            pilot=pilots.checked_table(data.get("pilot"), field=f"{ROOT}.pilot"),
            design_file=design_file,
            flyer=check_flyer(f"{ROOT}.flyer", head.get("flyer")),
            base_dir=base,
            written={k: v for k, v in written.items() if v != resolved[k]},
        )

    def replace(self, **fields: object) -> CampaignConfig:
        """A copy with some fields changed, validated like a file (``runs=50, seed=7``).

        ``factors`` may be given partially (``{"dwell_time_s": {"distribution": ...}}`` or
        specs); the other factors keep their distributions. ``output`` may be a mapping of the
        ``[output]`` keys to change. A relative path given here (``scenario="mine.toml"``) is
        read from the current folder, as on the command line; the config's own keep their folder.
        """
        data = self.to_dict()
        for key, value in fields.items():
            if key in _PATH_KEYS and isinstance(value, (str, Path)):
                value = config_path(str(value), Path.cwd(), always_path=key == "design_file")
            if key in _CAMPAIGN_KEYS:
                data["campaign"][key] = value
            elif key == "factors":
                if not isinstance(value, Mapping):
                    raise must_be(f"{ROOT}.factors", "a table of factor tables", value)
                for fname, spec in value.items():
                    data["factors"][fname] = spec.to_dict() if isinstance(spec, DistributionSpec) else spec
            elif key == "output":
                value = value.to_dict() if isinstance(value, OutputConfig) else value
                if not isinstance(value, Mapping):
                    raise must_be(f"{ROOT}.output", "a table", value)
                data["output"].update(value)
            elif key == "pilot":
                if value is None:
                    data.pop("pilot", None)
                else:
                    data["pilot"] = value
            else:
                raise unknown_name("campaign field", key, (*_CAMPAIGN_KEYS, "factors", "output", "pilot"))
        return CampaignConfig.from_dict(data, base_dir=self.base_dir)

    # -- serialisation --------------------------------------------------------------------

    def to_dict(self) -> dict[str, object]:
        """The TOML layout as plain data, paths as the file wrote them; ``from_dict(to_dict(),
        base_dir=config.base_dir)`` gives an equal config."""
        as_written = {**{k: getattr(self, k) for k in _PATH_KEYS}, **self.written}
        data: dict[str, object] = {
            "campaign": {
                "name": self.name,
                "scenario": as_written["scenario"],
                "aircraft": as_written["aircraft"],
                "runs": self.runs,
                "seed": self.seed,
                "design": self.design,
                **({"design_file": as_written["design_file"]} if self.design_file is not None else {}),
                **({"flyer": self.flyer} if self.flyer is not None else {}),
            },
            "output": self.output.to_dict(),
            "factors": {name: spec.to_dict() for name, spec in self.factors.items()},
        }
        if self.pilot is not None:
            data["pilot"] = copy.deepcopy(self.pilot)
        return data

    def to_toml(self) -> str:
        """The config as TOML text that :func:`load_campaign` reads back to an equal config."""
        return to_toml(self.to_dict())

    def config_hash(self) -> str:
        """SHA-256 of the canonical JSON of :meth:`to_dict` (``runs`` included)."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def identity_hash(self) -> str:
        """The config's identity: the hash of :meth:`to_dict` without ``campaign.runs``
        (:func:`hfsim.dataset.config_identity`). A dataset is tied to it: resuming compares it,
        shards carry it, so a larger ``runs`` extends an mc or file campaign."""
        # on use: reading a dataset's config needs neither the scenario files nor JSBSim
        from ..dataset import config_identity

        return config_identity(self.to_dict())


# -- validation helpers -------------------------------------------------------------------------


def check_flyer(field: str, value: object) -> str | None:
    """A ``flyer`` key: None, or an import path ``module:callable`` (imported where it flies)."""
    if value is None:
        return None
    if not isinstance(value, str) or ":" not in value:
        raise must_be(field, "an import path 'module:callable'", value)
    return value


def _factors(value: object) -> dict[str, DistributionSpec]:
    table = check_table(f"{ROOT}.factors", value)
    for key in table:
        if key not in FACTOR_NAMES:
            raise unknown_name(f"factor in {ROOT}.factors", str(key), FACTOR_NAMES)
    specs = table1_population()
    for name in FACTOR_NAMES:
        if name in table:
            specs[name] = parse_distribution(f"{ROOT}.factors.{name}", table[name], FACTORS[name])
    return specs


def _output(value: object) -> OutputConfig:
    table = check_table(f"{ROOT}.output", value)
    keys = ("trajectories", "trajectory_rate_hz", "trajectory_signals")
    for key in table:
        if key not in keys:
            raise unknown_name(f"key in [{ROOT}.output]", str(key), keys)
    defaults = OutputConfig()
    trajectories = table.get("trajectories", defaults.trajectories)
    if not isinstance(trajectories, bool):
        raise must_be(f"{ROOT}.output.trajectories", "true or false", trajectories)
    rate = check_number(f"{ROOT}.output.trajectory_rate_hz", table.get("trajectory_rate_hz", defaults.trajectory_rate_hz),
                        low=0, low_open=True, high=120, unit="Hz")
    signals = table.get("trajectory_signals")
    if signals is not None:
        if not isinstance(signals, (list, tuple)) or not signals or not all(isinstance(v, str) and v for v in signals):
            raise must_be(f"{ROOT}.output.trajectory_signals", "a non-empty list of signal names", signals)
        if len(set(signals)) != len(signals):
            raise must_be(f"{ROOT}.output.trajectory_signals", "a list without repeats", signals)
        signals = tuple(signals)
    return OutputConfig(trajectories=trajectories, trajectory_rate_hz=float(rate), trajectory_signals=signals)


def check_names(config: CampaignConfig) -> None:
    """Check that the scenario and aircraft exist (raises UnknownNameError with a suggestion).

    Kept out of :meth:`CampaignConfig.from_dict` so that reading a dataset's config needs
    neither the scenario files nor JSBSim; :func:`hfsim.campaign.run.run_campaign` calls it
    before it writes anything.
    """
    # on use: reading a dataset's config needs neither the scenario files nor JSBSim
    from ..aircraft import load_aircraft, warn_if_untuned
    from ..scenario import load_scenario

    scenario = load_scenario(config.scenario)
    aircraft = load_aircraft(config.aircraft)
    warn_if_untuned(aircraft, scenario)
    for name in config.output.trajectory_signals or ():
        if name not in aircraft.signals and name != "reference_altitude_m":
            raise unknown_name(f"signal in {ROOT}.output.trajectory_signals (aircraft {aircraft.name!r})",
                               name, aircraft.signals)


# -- files ----------------------------------------------------------------------------------------


def campaign_names() -> list[str]:
    """Names of the campaigns shipped in ``data/campaigns``."""
    return known_names("campaign")


def load_campaign(path_or_name: str | Path) -> CampaignConfig:
    """Read a campaign TOML file, or a shipped campaign by name (``"paper"``)."""
    path = resolve("campaign", path_or_name)
    return CampaignConfig.from_dict(read_toml(path, "campaign"), default_name=path.stem, base_dir=path.parent)


def as_campaign(config: CampaignConfig | str | Path) -> CampaignConfig:
    """A study's population and flight: a CampaignConfig as it is, or a campaign TOML path or a
    shipped name (``"paper"``) read with :func:`load_campaign`."""
    if isinstance(config, CampaignConfig):
        return config
    if isinstance(config, (str, Path)):
        return load_campaign(config)
    raise must_be("config", "a CampaignConfig, a campaign TOML file or a shipped name", type(config).__name__)


# -- a small TOML writer for the config layout (tables of scalars, arrays and sub-tables) -----------


def _toml_value(value: object, key: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise must_be(key, "a finite number", value)
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v, key) for v in value) + "]"
    raise must_be(key, "a string, number, boolean or array", value)


def _toml_key(key: str) -> str:
    bare = key and all(c.isalnum() or c in "_-" for c in key) and key.isascii()
    return key if bare else json.dumps(key)


def to_toml(data: Mapping[str, object], _prefix: str = "") -> str:
    """Write nested mappings as TOML: scalars first, then one ``[table]`` per sub-mapping."""
    lines: list[str] = []
    tables: list[tuple[str, Mapping[str, object]]] = []
    for key, value in data.items():
        if isinstance(value, Mapping):
            tables.append((key, value))
        else:
            lines.append(f"{_toml_key(key)} = {_toml_value(value, _prefix + key)}")
    text = "\n".join(lines) + ("\n" if lines else "")
    for key, value in tables:
        name = f"{_prefix}{_toml_key(key)}"
        body = to_toml(value, name + ".")
        if any(not isinstance(v, Mapping) for v in value.values()) or not value:
            body = f"[{name}]\n" + body
        text += ("\n" if text else "") + body
    return text
