"""The global sensitivity studies as datasets: what the ``hfsim gsa`` verbs call.

* :func:`run_sobol` and :func:`run_morris` build the design of a campaign config's population
  (:mod:`.designs`: SALib's unit points mapped through hfsim's own inverse CDFs, so a Rayleigh
  factor keeps its Table 1 form), fly it as a dataset of kind ``gsa`` in `out_dir` (design row k
  is run k, seed ``SeedSequence(seed, spawn_key=(k,))``, with its ``design_row`` and
  ``design_block`` columns), and analyse the flown FPI in design-row order (:mod:`.indices`).
  The manifest pins the population, the flight and the design settings (method, n or
  trajectories, levels, second order, seed): a study killed part way resumes by calling the same
  function again, which flies only the rows not on disk; a resume with another N (or another
  population, seed, ...) is refused with the setting that changed. Calling it on a complete
  dataset flies nothing and recomputes the indices.
* :func:`indices_from_data` reads an existing dataset (never writes it) and gives the indices of a
  given-data method (delta, PAWN, RBD-FAST, HDMR). It refuses a dataset that is not a random
  sample of a population: a flown Saltelli or Morris design (kind ``gsa``; the error names the
  verb that analyses it), a tornado or an adaptive study.
* :func:`write_gsa` writes ``indices.csv``, ``indices.json`` and ``indices.png``.

The flights keep no trajectories (as the tornado's): a design is thousands of flights that the
indices read only through their FPI; ``hfsim fly --from DIR --run-id K`` replays any of them.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path

from ...campaign.config import as_campaign, campaign_names, check_names
from ...dataset import load_dataset, read_manifest
from ...errors import ConfigError, must_be, unknown_name
from ...seeds import check_seed_value
from ..flights import open_study, study_config, study_dataset_spec
from .designs import DESIGN_METHODS, morris_design, sobol_design
from .indices import (
    DEPARTED_RULES,
    FROM_DATA_METHODS,
    from_data_indices,
    morris_indices,
    sobol_indices,
    write_indices,
)

__all__ = [
    "GSA_KIND",
    "STUDY_COLUMNS",
    "GIVEN_DATA_KINDS",
    "gsa_config",
    "gsa_spec",
    "load_population",
    "make_design",
    "run_sobol",
    "run_morris",
    "run_design",
    "check_given_data",
    "indices_from_data",
    "write_gsa",
    "verb_of",
]

log = logging.getLogger(__name__)

GSA_KIND = "gsa"
"""The manifest kind of a flown Sobol' or Morris design."""
STUDY_COLUMNS = {"design_row": "int64", "design_block": "int64"}
"""The study columns of a GSA dataset's runs table (see :meth:`GsaDesign.columns`)."""
GIVEN_DATA_KINDS = ("campaign",)
"""Manifest kinds whose runs are a draw of a population (a campaign: mc, lhs, sobol or a design
file; a validation campaign too). A dataset without a kind (an old or synthetic one) counts as a
campaign."""
_DESIGN_NAMES = {"sobol": "a Saltelli (Sobol') design", "morris": "a Morris design"}


def load_population(config):
    """A campaign config (a :class:`~hfsim.campaign.config.CampaignConfig`, a TOML path or a
    shipped name such as ``paper``) as a CampaignConfig."""
    return as_campaign(config)


def _seed(config, seed) -> int:
    return config.seed if seed is None else check_seed_value("seed", seed)


def make_design(config, method: str, *, seed: int | None = None, **settings):
    """The design of `method` (``sobol``: `n`, `second_order`; ``morris``: `trajectories`,
    `levels`) over the population of the campaign `config`, with `seed` (default the campaign's).
    Cheap (no flight): the verbs build it first, so that a bad N is refused before anything starts."""
    config = load_population(config)
    seed = _seed(config, seed)
    if method == "sobol":
        return sobol_design(config.factors, settings.pop("n"), second_order=settings.pop("second_order", False),
                            seed=seed)
    if method == "morris":
        return morris_design(config.factors, settings.pop("trajectories"), levels=settings.pop("levels", 4),
                             seed=seed)
    raise unknown_name("design method", str(method), DESIGN_METHODS)


def gsa_config(config, design) -> dict:
    """What the manifest of a GSA dataset pins (its ``config``): the design's method and settings,
    the flight (scenario, aircraft, pilot) and the population, as plain data."""
    return study_config("gsa", {"method": design.method, "name": config.name, "scenario": config.scenario,
                                "aircraft": config.aircraft, **design.settings, "runs": design.n_runs}, config)


def gsa_spec(config, design):
    """The :class:`~hfsim.campaign.store.DatasetSpec` of a flown design: kind ``gsa``, the
    config of :func:`gsa_config`, ``runs_total`` the design's rows, the design's seed."""
    seed = design.settings["seed"]
    if not isinstance(seed, int):
        raise must_be("seed", "an integer >= 0 for a flown design (the runs' seeds derive from it)", seed)
    return study_dataset_spec(GSA_KIND, config, gsa_config(config, design),
                              runs_total=design.n_runs, seed=seed, columns=dict(STUDY_COLUMNS))


def run_design(
    config,
    design,
    out_dir: str | Path,
    executor=None,
    *,
    quiet: bool = True,
    progress=None,
):
    """Fly `design` (or the rows of it not on disk yet) into the dataset folder `out_dir`;
    return ``(status, fpi_m)`` in design-row order (FPI NaN unless ok) [m].

    `executor` None starts local processes, one per core, and stops them after. `progress` is a
    caller's bar, else one of its own unless `quiet`. The config's `flyer` replaces the JSBSim
    flight (tests).
    """
    config = load_population(config)
    if config.flyer is None:
        check_names(config)
    spec = gsa_spec(config, design)
    with open_study(Path(out_dir), spec, executor, quiet=quiet, progress=progress, total=design.n_runs) as (evaluate, _):
        out = evaluate(design.factors, design.columns())
    counts = {s: int((out.status == s).sum()) for s in ("departed", "failed")}
    if counts["failed"]:
        log.warning("%d of %d %s flights failed (program errors); their %s are left out of the indices",
                    counts["failed"], design.n_runs, design.method,
                    "base points" if design.method == "sobol" else "trajectories")
    if counts["departed"]:
        log.info("%d of %d %s flights departed", counts["departed"], design.n_runs, design.method)
    return out.status, out.fpi_m


def run_sobol(
    config,
    out_dir: str | Path,
    executor=None,
    *,
    n: int,
    second_order: bool = False,
    seed: int | None = None,
    departed: str = "cap",
    quiet: bool = True,
    progress=None,
):
    """Fly a Saltelli design of base sample `n` over the population of `config` into the
    dataset `out_dir` (or resume it) and return its Sobol' indices (S1, ST; S2 with
    `second_order`) with their intervals.

    `n` is a power of two >= 64: ``n (D + 2)`` flights for D random factors (``8 n`` for Table 1),
    ``n (2 D + 2)`` with `second_order`. `seed` (default the campaign's) draws the design's
    scrambling and every run's seed, and the bootstrap of the intervals. `departed` is the rule
    for departed runs (``cap`` or ``rank``: :mod:`hfsim.studies.gsa.indices`). Everything is
    checked before any flight.
    """
    return _fly_indices(config, "sobol", out_dir, executor, seed=seed, departed=departed, quiet=quiet,
                        progress=progress, n=n, second_order=second_order)


def run_morris(
    config,
    out_dir: str | Path,
    executor=None,
    *,
    trajectories: int,
    levels: int = 4,
    seed: int | None = None,
    departed: str = "cap",
    quiet: bool = True,
    progress=None,
):
    """Fly `trajectories` Morris trajectories on `levels` probability levels over the population
    of `config` into the dataset `out_dir` (or resume it) and return mu_star, sigma and mu with
    their intervals, per unit probability of each factor [m].

    ``trajectories (D + 1)`` flights (``7 r`` for Table 1); `trajectories` >= 10, `levels` even
    (default 4). `seed`, `departed`, `executor`, `quiet`, `progress` as for
    :func:`run_sobol`.
    """
    return _fly_indices(config, "morris", out_dir, executor, seed=seed, departed=departed, quiet=quiet,
                        progress=progress, trajectories=trajectories, levels=levels)


def _fly_indices(config, method: str, out_dir, executor, *, seed, departed: str, quiet: bool, progress,
                 **design_settings):
    """The design `method` (``sobol`` or ``morris``) of `design_settings` over the population of
    `config`, flown into `out_dir`, and its indices (everything checked before any flight)."""
    if departed not in DEPARTED_RULES:
        raise unknown_name("departed rule", str(departed), DEPARTED_RULES)
    config = load_population(config)
    design = make_design(config, method, seed=seed, **design_settings)
    status, fpi = run_design(config, design, out_dir, executor, quiet=quiet, progress=progress)
    indices = sobol_indices if method == "sobol" else morris_indices
    return indices(design, fpi, status=status, seed=design.settings["seed"], departed=departed)


def _shipped_campaigns() -> list[str]:
    return campaign_names()


def verb_of(manifest: Mapping, folder: str | Path = "DIR") -> str:
    """The command that analyses a flown GSA design (its own verb, with its settings)."""
    gsa = (manifest.get("config") or {}).get("gsa") or {}
    method = gsa.get("method")
    name = gsa.get("name")
    if name not in _shipped_campaigns():
        name = "CONFIG"  # a config file: its name is not a path
    if method == "sobol":
        size = f"--n {gsa.get('n', 'N')}" + (" --second-order" if gsa.get("second_order") else "")
    elif method == "morris":
        size = f"--trajectories {gsa.get('trajectories', 'R')}"
        if gsa.get("levels", 4) != 4:
            size += f" --levels {gsa['levels']}"
    else:
        return "hfsim gsa sobol|morris CONFIG --out DIR"
    seed = f" --seed {gsa['seed']}" if isinstance(gsa.get("seed"), int) else ""
    return f"hfsim gsa {method} {name} {size}{seed} --out {folder}"


def check_given_data(manifest: Mapping, folder: str | Path) -> None:
    """Refuse a dataset whose runs are not a random sample of a population (one line)."""
    kind = manifest.get("kind", "campaign")
    where = str(folder)
    if kind == GSA_KIND:
        method = ((manifest.get("config") or {}).get("gsa") or {}).get("method")
        design = _DESIGN_NAMES.get(method, "a GSA design")
        raise ConfigError(
            f"{where!r} is {design} flown by `hfsim gsa {method}`, not a random sample of the population "
            f"(its rows share coordinates by construction): analyse it with `{verb_of(manifest, where)}`, "
            "which reads its runs and flies none"
        )
    if kind not in GIVEN_DATA_KINDS:
        raise ConfigError(
            f"{where!r} holds the runs of a {kind} study, not a random sample of the population: "
            "`hfsim gsa from-data` needs a campaign (`hfsim campaign run`: an mc, lhs or sobol design)"
        )
    design = ((manifest.get("config") or {}).get("campaign") or {}).get("design")
    if design == "file":
        log.warning("%s was flown from a design file: its indices hold only if those points are a "
                    "random draw of independent factors", where)


def indices_from_data(
    dataset_dir: str | Path,
    method: str,
    *,
    seed: int = 0,
    departed: str = "cap",
    n_resamples: int | None = None,
    allow_nonrandom: bool = False,
):
    """Indices of a given-data method (``delta``, ``pawn``, ``rbd-fast``, ``hdmr``) from the
    runs of the dataset `dataset_dir`, which is read and never written.

    The factors are those that vary in the dataset. Failed runs are left out; departed runs enter
    by the rule `departed` (``cap``: the largest ok FPI; ``rank``). `seed` draws the bootstraps of
    the intervals; `n_resamples` defaults per method (:data:`~.indices.DEFAULT_RESAMPLES`). The
    method and the rule are checked before the dataset is read; the dataset must be a campaign
    (:func:`check_given_data`) with enough usable runs (:data:`~.indices.MIN_RUNS`), unless
    `allow_nonrandom` (then the indices describe the runs, not the population).
    """
    if method not in FROM_DATA_METHODS:
        raise unknown_name("method", str(method), FROM_DATA_METHODS)
    if departed not in DEPARTED_RULES:
        raise unknown_name("departed rule", str(departed), DEPARTED_RULES)
    folder = Path(dataset_dir)
    if not allow_nonrandom:
        check_given_data(read_manifest(folder), folder)
    dataset = load_dataset(folder)
    return from_data_indices(dataset, method, seed=seed, departed=departed, n_resamples=n_resamples)


def write_gsa(result, out_dir: str | Path) -> dict[str, Path]:
    """Write ``indices.csv``, ``indices.json`` and ``indices.png`` into `out_dir`; return their
    paths by kind (``csv``, ``json``, ``figure``)."""
    return write_indices(result, out_dir)
