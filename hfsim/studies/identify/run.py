"""`hfsim identify`'s one-pilot run: factors, flight or analysis, identify.json and bode.png."""

from __future__ import annotations

import math
from pathlib import Path

from ...errors import check_number, must_be, unknown_name
from ...factors import FACTORS, table1_population

__all__ = ["parse_factors", "identify", "median_factors", "FACTOR_ALIASES"]

FACTOR_ALIASES = {f.symbol: name for name, f in FACTORS.items()}
"""Paper symbol -> canonical name (``T_RT`` -> ``reaction_time_s``)."""


def parse_factors(items: list[str], flag: str = "--factor") -> dict[str, float]:
    """``["T_RT=0.4", "dwell_time_s=0.5"]`` -> canonical names and values, each checked."""
    out: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep:
            raise must_be(flag, "NAME=VALUE", item)
        name = name.strip()
        canonical = FACTOR_ALIASES.get(name, name)
        if canonical not in FACTORS:
            raise unknown_name(f"factor in {flag}", name, (*FACTORS, *FACTOR_ALIASES))
        try:
            value = float(text)
        except ValueError:
            raise must_be(f"{flag} {name}", "a number", text) from None
        factor = FACTORS[canonical]
        low, high = factor.domain
        out[canonical] = check_number(f"{flag} {name}", value, low=low, high=high, unit=factor.unit)
    return out


def median_factors(population=None) -> dict[str, float]:
    """The population's medians (default Table 1). [see glossary]"""
    return {name: float(spec.ppf(0.5)) for name, spec in (population or table1_population()).items()}


def identify(config, out: Path, factors: dict[str, float], *, pilot_model: str | None = None,
             analytic: bool = False) -> dict[str, object]:
    from ...campaign.config import as_campaign
    from ...files import json_safe, write_json_atomic
    from ...pilots import settings_from_mapping
    from .analytic import describing_function_margins, scan_spectral_radius

    cfg = as_campaign(config)
    table = dict(cfg.pilot or {})
    if pilot_model is not None and pilot_model != table.get("model", "discrete"):
        table = {"model": pilot_model}
    settings = settings_from_mapping(table, field="pilot")
    model = getattr(settings, "model", "discrete")
    if analytic and model != "discrete":
        raise must_be("--analytic", "used with the discrete pilot only", f"pilot model {model!r}")
    values = {**median_factors(cfg.factors), **factors}
    summary: dict[str, object] = {"pilot_model": model, "factors": values, "pilot_settings": settings.to_dict()}
    out.mkdir(parents=True, exist_ok=True)
    if model == "discrete":
        summary["scan_spectral_radius"] = scan_spectral_radius(values["dwell_time_s"], values["reaction_time_s"],
                                                               settings=settings)
    if analytic:
        summary.update({k: _num(v) for k, v in describing_function_margins(
            values["dwell_time_s"], values["reaction_time_s"], settings=settings).items()})
        summary["method"] = "analytic (scan cycle monodromy; describing function)"
    else:
        from .plots import plot_bode
        from .task import fly_identification
        from ...plots import save

        flight = fly_identification(settings, values, scenario=cfg.scenario, aircraft=cfg.aircraft)
        summary["diverged"] = flight.diverged
        if flight.estimate is not None:
            summary.update(flight.estimate.summary())
            save(plot_bode(flight.estimate, title=f"{model} pilot"), out / "bode.png")
        summary["method"] = "multisine flight (80 s window after a 20 s run-in)"
    write_json_atomic(json_safe(summary), out / "identify.json")
    return summary


def _num(x):
    return float(x) if x is not None and math.isfinite(x) else None
