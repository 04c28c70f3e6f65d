"""docs/reference/config.md, generated from the key table the readers use (:mod:`hfsim.config_keys`),
the factor distributions (:data:`hfsim.factors.DISTRIBUTIONS`) and the pilot families' settings.

``python scripts/config_doc.py`` rewrites the page; tests/test_config_doc.py holds the page
equal to what this module generates.
"""

from __future__ import annotations

from . import pilots
from .aircraft import SYSTEM_SETTINGS
from .tasks import METRICS
from .config_keys import FILES, REQUIRED, Key, Section
from .factors import DISTRIBUTIONS, FACTOR_NAMES

__all__ = ["config_markdown"]

_FILES_HELP = {
    "campaign": "a campaign config (`hfsim campaign run CONFIG`; `data/campaigns/paper.toml` writes every key out). "
                "Its paths (scenario, aircraft, design file) are files beside the config or shipped names.",
    "scenario": "a scenario: the task that is flown (`data/scenarios/paper.toml`).",
    "aircraft": "an aircraft definition (`aircraft/f16.toml`): the JSBSim model, its signal map and envelope.",
    "variants": "the robustness study's variants (`hfsim robustness --variants FILE`; `data/variants/default.toml`).",
}


def _value(value: object) -> str:
    if value is None:
        return "-"
    if value == REQUIRED:
        return "**required**"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, str) and value.startswith(("the ", "a ")):
        return value
    return f"`{value!r}`" if isinstance(value, str) else f"`{value:.6g}`" if isinstance(value, float) else f"`{value}`"


def _rows(keys: tuple[Key, ...]) -> list[str]:
    lines = ["| key | type | unit | default | allowed | meaning |", "| --- | --- | --- | --- | --- | --- |"]
    lines += [f"| `{k.name}` | {k.type} | {k.unit or '-'} | {_value(k.default)} | {k.allowed or '-'} | {k.help} |"
              for k in keys]
    return lines


def _factors() -> list[str]:
    lines = ["One `[factors.NAME]` table per factor, NAME one of " + ", ".join(f"`{n}`" for n in FACTOR_NAMES)
             + " (a missing table is Table 1's). `distribution` chooses the keys; `truncate = true` truncates "
             "to the factor's value range, `truncate = [low, high]` to those bounds. The values are in the "
             "factor's unit (its name's suffix).", "",
             "| distribution | required keys | optional keys (default) |", "| --- | --- | --- |"]
    for kind, (required, optional) in DISTRIBUTIONS.items():
        opt = ", ".join(f"`{k}` ({v:g})" for k, v in optional.items()) or "-"
        lines.append(f"| `{kind}` | {', '.join(f'`{k}`' for k in required)} | {opt} |")
    return lines


def _pilot() -> list[str]:
    lines = [f"`model` chooses the pilot family ({', '.join(f'`{m}`' for m in pilots.MODELS)}; default "
             f"`{pilots.DEFAULT_MODEL}`, the paper's); each family takes its own settings (see "
             "[the pilots](../pilots.md)). Units are in the names.", "",
             "| model | key | default |", "| --- | --- | --- |"]
    for model in pilots.MODELS:
        defaults = pilots.settings_from_mapping({"model": model}).to_dict()
        for name in pilots.setting_names(model):
            if name == "model":
                continue
            lines.append(f"| `{model}` | `{name}` | {_value(defaults.get(name))} |")
    return lines


def _section(file: str, s: Section) -> list[str]:
    title = f"[{s.name}.NAME]" if s.named else f"[{s.name}]"
    lines = [f"### `{title}`", "", s.help[:1].upper() + s.help[1:] + ".", ""]
    if s.name == "factors" and file == "campaign":
        return lines + _factors() + [""]
    if s.name == "pilot":
        head = (["One `[pilot.MODEL]` table per pilot family (MODEL one of "
                 + ", ".join(f"`{m}`" for m in pilots.MODELS) + "): the airframe's defaults of that family's "
                 "settings, below; a campaign's `[pilot]` overrides them.", ""] if file == "aircraft" else [])
        return lines + head + _pilot() + [""]
    if s.generated_from == "hfsim.tasks.METRICS":
        rows = ["Each `[metrics.NAME]` table adds the column NAME to the runs table (`worse = \"higher\" | "
                "\"lower\"`, default higher; `fpi_m`, `max_abs_altitude_error_m`, `nz_min_g` and `nz_max_g` are "
                "always there). The metrics:", "", "| metric | unit | tasks | options | meaning |",
                "| --- | --- | --- | --- | --- |"]
        rows += [f"| `{name}` | {m.unit} | {', '.join(m.tasks)} | {', '.join(f'`{o}`' for o in m.options) or '-'} | "
                 f"{m.meaning} |" for name, m in METRICS.items()]
        return lines + rows + [""]
    if s.generated_from == "hfsim.aircraft.SYSTEM_SETTINGS":
        rows = ["| key | JSBSim property | system | meaning |", "| --- | --- | --- | --- |"]
        rows += [f"| `{key}` | `{prop}` | `{system}` | a gain of the system; a key left out keeps the value its "
                 "system file declares (the F-16's) |" for key, (prop, _, system) in SYSTEM_SETTINGS[s.name].items()]
        return lines + rows + ([""] + _rows(s.keys) if s.keys else []) + [""]
    return lines + _rows(s.keys) + [""]


def config_markdown() -> str:
    """The page."""
    lines = ["# Config reference", "",
             "Every key of hfsim's TOML files: its type, unit, default, allowed values and meaning.",
             "Generated by `python scripts/config_doc.py` from the key table that the readers themselves use",
             "(`hfsim/config_keys.py`): a reader refuses a key the table does not hold, with a did-you-mean,",
             "and a test keeps this page equal to the table. A bad value is one line naming the key",
             "(`campaign.factors.dwell_time_s.sigma must be > 0; got -0.2`).", ""]
    for file, sections in FILES.items():
        text = _FILES_HELP[file]
        lines += [f"## The {file} file", "", text[:1].upper() + text[1:], ""]
        for s in sections:
            lines += _section(file, s)
    return "\n".join(lines).rstrip("\n") + "\n"
