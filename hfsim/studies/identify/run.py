"""`hfsim identify`'s one-pilot run: factors, flight or analysis, identify.json and bode.png."""

from __future__ import annotations

from pathlib import Path

from ...errors import check_number, must_be, unknown_name
from ...factors import FACTORS, table1_population
from .one import identify_one

__all__ = ["parse_factors", "identify", "identify_population", "identify_one", "check_setup", "median_factors",
           "FACTOR_ALIASES"]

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


def check_setup(config, pilot_model: str | None, analytic: bool) -> None:
    """Refuse, in one line, a config, pilot model or --analytic that cannot be identified."""
    _setup(config, pilot_model, analytic)


def _setup(config, pilot_model: str | None, analytic: bool):
    from ...aircraft import load_aircraft, warn_if_untuned
    from ...scenario import load_scenario
    from ...campaign.config import as_campaign
    from ...pilots import settings_for

    cfg = as_campaign(config)
    table = dict(cfg.pilot or {})
    if pilot_model is not None and pilot_model != table.get("model", "discrete"):
        table = {"model": pilot_model}
    aircraft = load_aircraft(cfg.aircraft)
    warn_if_untuned(aircraft, load_scenario(cfg.scenario))
    settings = settings_for(aircraft, table, field="pilot")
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


def identify_population(config, out: Path, runs: int, *, pilot_model: str | None = None,
                        analytic: bool = False, executor=None, quiet: bool = True, progress=None) -> Path:
    """`runs` pilots of the config's population (its design and seed), one row each in
    DIR/identify.csv: the identify.json fields flattened, the six factors by canonical name.

    DIR is a dataset like any other (manifest, ``runs/`` shards; kind ``identify``): each
    identification is one run, flown by `executor` (default: local processes, one per core,
    started and stopped here), so the rows are the same on any executor and worker count, and
    calling it again resumes (a dataset of other inputs is refused in one line). `progress` is a
    :class:`~hfsim.campaign.progress.CampaignProgress` to count on, else one of its own (hidden
    with `quiet`). identify.csv is written from the dataset at the end."""
    import contextlib
    from dataclasses import replace

    from ...campaign import LocalExecutor
    from ...campaign.fly import fly_tasks
    from ...campaign.progress import CampaignProgress
    from ...campaign.run import campaign_tasks
    from ...campaign.store import DatasetSpec, DatasetWriter
    from ...campaign.worker import FlightSpec
    from ...dataset import read_runs
    from ...factors import FACTOR_NAMES
    from ...files import write_text_atomic
    from ...flight import flight_inputs
    from .estimate import SUMMARY_FIELDS
    from .flyer import ANALYTIC_FLYER, COLUMNS, FLYER

    cfg, settings, model = _setup(config, pilot_model, analytic)
    pilot = {"model": model} if pilot_model is not None and pilot_model != (cfg.pilot or {}).get("model", "discrete") \
        else cfg.pilot
    cfg = cfg.replace(runs=runs, pilot=pilot)
    flyer = ANALYTIC_FLYER if analytic else FLYER
    flight = FlightSpec(cfg.scenario, cfg.aircraft, pilot, trajectories=False, flyer=flyer)
    inputs = {**flight_inputs(cfg.scenario, cfg.aircraft, pilot), "flyer": flyer}
    spec = DatasetSpec("identify", cfg.name, cfg.to_dict(), flight, inputs, runs_total=runs, seed=cfg.seed,
                       columns=COLUMNS)
    tasks = [replace(t, spec=flight) for t in campaign_tasks(cfg)]
    with contextlib.ExitStack() as stack:
        if executor is None:
            executor = stack.enter_context(LocalExecutor())
        bar = progress or stack.enter_context(CampaignProgress("identify", runs, quiet=quiet))
        store = stack.enter_context(DatasetWriter(Path(out), spec))
        fly_tasks(tasks, store, executor, progress=bar)
    frame = read_runs(out).to_pandas()
    frame["pilot_model"] = model
    frame["diverged"] = frame["status"] == "departed"
    columns = ["run_id", "pilot_model", *FACTOR_NAMES, "scan_spectral_radius", "diverged", *SUMMARY_FIELDS,
               "status", "error"]
    path = Path(out) / "identify.csv"
    write_text_atomic(frame.reindex(columns=columns).sort_values("run_id").to_csv(index=False), path)
    return path
