"""`hfsim identify`'s one-pilot run: factors, flight or analysis, identify.json and bode.png."""

from __future__ import annotations

import math
from pathlib import Path

from ...errors import check_number, must_be, unknown_name
from ...factors import FACTORS, table1_population

__all__ = ["parse_factors", "identify", "identify_population", "identify_one", "median_factors", "FACTOR_ALIASES"]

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


def _setup(config, pilot_model: str | None, analytic: bool):
    from ...campaign.config import as_campaign
    from ...pilots import settings_from_mapping

    cfg = as_campaign(config)
    table = dict(cfg.pilot or {})
    if pilot_model is not None and pilot_model != table.get("model", "discrete"):
        table = {"model": pilot_model}
    settings = settings_from_mapping(table, field="pilot")
    model = getattr(settings, "model", "discrete")
    if analytic and model != "discrete":
        raise must_be("--analytic", "used with the discrete pilot only", f"pilot model {model!r}")
    return cfg, settings, model


def identify(config, out: Path, factors: dict[str, float], *, pilot_model: str | None = None,
             analytic: bool = False) -> dict[str, object]:
    """One pilot (the population's medians, overridden by `factors`): identify.json, bode.png."""
    from ...files import json_safe, write_json_atomic

    cfg, settings, model = _setup(config, pilot_model, analytic)
    values = {**median_factors(cfg.factors), **factors}
    out.mkdir(parents=True, exist_ok=True)
    summary = identify_one(cfg, settings, model, values, out, analytic, figure=True)
    write_json_atomic(json_safe(summary), out / "identify.json")
    return summary


def identify_one(cfg, settings, model, values, out: Path | None, analytic: bool, figure: bool, seed=None,
                 figure_name: str = "bode.png"):
    """One pilot's identify.json fields: `settings` of family `model` at the factor `values`, on
    `cfg`'s scenario and aircraft; with `figure`, its Bode figure as ``out/figure_name``."""
    from .analytic import describing_function_margins, scan_spectral_radius

    summary: dict[str, object] = {"pilot_model": model, "factors": values, "pilot_settings": settings.to_dict()}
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

        flight = fly_identification(settings, values, scenario=cfg.scenario, aircraft=cfg.aircraft, seed=seed)
        summary["diverged"] = flight.diverged
        if flight.estimate is not None:
            summary.update(flight.estimate.summary())
            if figure:
                save(plot_bode(flight.estimate, title=f"{model} pilot"), out / figure_name)
        summary["method"] = "multisine flight (80 s window after a 20 s run-in)"
    return summary


def identify_population(config, out: Path, runs: int, *, pilot_model: str | None = None,
                        analytic: bool = False, progress=None) -> Path:
    """`runs` pilots of the config's population (its design and seed), one row each in
    DIR/identify.csv: the identify.json fields flattened, the six factors by canonical name.
    Flown one after another in this process. Resumable: rows already in the file are kept and
    their runs not flown again; a file written with other inputs is refused."""
    import hashlib
    import json

    import pandas as pd

    from ...design import design_factors, run_seed
    from ...factors import FACTOR_NAMES
    from ...files import write_text_atomic
    from .estimate import SUMMARY_FIELDS

    cfg, settings, model = _setup(config, pilot_model, analytic)
    cfg = cfg.replace(runs=runs)
    key = hashlib.sha256(json.dumps({"config": cfg.to_dict(), "pilot": settings.to_dict(), "analytic": analytic},
                                    sort_keys=True, default=str).encode()).hexdigest()
    out.mkdir(parents=True, exist_ok=True)
    path, key_path = out / "identify.csv", out / "identify-inputs.sha256"
    rows: list[dict] = []
    if path.exists():
        if not key_path.exists() or key_path.read_text().strip() != key:
            raise must_be(f"{path}", "written with the same config, pilot and --runs to resume",
                          "a file of other inputs (use another --out)")
        rows = pd.read_csv(path).to_dict("records")
    write_text_atomic(key + "\n", key_path)
    done = {int(r["run_id"]) for r in rows}
    matrix = design_factors(cfg)
    columns = ["run_id", "pilot_model", *FACTOR_NAMES, "scan_spectral_radius", "diverged", *SUMMARY_FIELDS]
    for run_id in range(runs):
        if run_id in done:
            continue
        values = dict(zip(FACTOR_NAMES, map(float, matrix[run_id])))
        summary = identify_one(cfg, settings, model, values, out, analytic, figure=False,
                                seed=run_seed(cfg.seed, run_id))
        rows.append({"run_id": run_id, **{k: v for k, v in summary.items() if k in columns}, **values})
        frame = pd.DataFrame(rows).reindex(columns=columns).sort_values("run_id")
        write_text_atomic(frame.to_csv(index=False), path)
        if progress is not None:
            progress(len(rows), runs)
    return path


def _num(x):
    return float(x) if x is not None and math.isfinite(x) else None
