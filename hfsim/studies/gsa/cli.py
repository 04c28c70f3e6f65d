"""``hfsim gsa sobol | morris | from-data``: global sensitivity indices of the FPI.

* ``hfsim gsa sobol [CONFIG] --n N --out DIR``: a Saltelli design of base sample N (a power of
  two >= 64; 8 N flights for the six Table 1 factors) over the campaign's population, flown as
  the dataset DIR (resumable), and its first- and total-order Sobol' indices (``--second-order``:
  and S2, 14 N flights);
* ``hfsim gsa morris [CONFIG] --trajectories R --out DIR``: R Morris trajectories (7 R flights),
  mu_star, sigma and mu per unit probability of each factor [m];
* ``hfsim gsa from-data DIR --method M --out DIR``: delta, PAWN, RBD-FAST or HDMR indices of
  an existing campaign dataset (read, never written; DIR holds only the results).

Each writes ``DIR/indices.csv``, ``DIR/indices.json`` and the bar chart ``DIR/indices.png`` and
prints the top three factors. A user's mistake is one line and exit 2, before any flight.
"""

from __future__ import annotations

import argparse
import time

from ...cli_args import refuse_inside
from ...errors import ConfigError, unknown_name
from ...factors import FACTORS
from ..core import ExecutorSettings, add_command, command_group, executor_from_args, from_args, out_flag, verbose_flag
from .settings import FROM_DATA_METHODS, FromDataSettings, MorrisSettings, SobolSettings

__all__ = ["register"]


def _flags(settings, out_help: str) -> tuple:
    """A subcommand's flags: its settings, --out, the executor's, --verbose."""
    return settings, out_flag(out_help), ExecutorSettings, verbose_flag("log what the study does")


@command_group("gsa", help="global sensitivity indices of the FPI (Sobol', Morris, given data)")
def register(sub) -> None:
    """Global sensitivity analysis of the FPI: a Saltelli (Sobol') or Morris design flown as a
    dataset, or indices of an existing campaign dataset. Each writes DIR/indices.csv (factor,
    method, index, value, conf_low, conf_high), indices.json and the bar chart indices.png."""
    add_command(
        sub, "sobol",
        help="Sobol' indices (S1, ST) of a Saltelli design flown into --out DIR",
        description="Fly a Saltelli design over the campaign's population (each factor through its "
        "own inverse CDF, so Rayleigh factors keep their Table 1 form) into the dataset folder DIR, "
        "and write its first- and total-order Sobol' indices with 95 % intervals. N (D + 2) "
        "flights for D random factors (8 N for Table 1), N (2 D + 2) with --second-order. Running "
        "it again on DIR flies only the missing runs; another N on DIR is refused.",
        flags=_flags(SobolSettings, "dataset folder of the design's flights, with indices.csv, indices.json, indices.png"),
        func=_sobol)
    add_command(
        sub, "morris",
        help="Morris screening (mu_star, sigma) of trajectories flown into --out DIR",
        description="Fly R Morris trajectories over the campaign's population into the dataset "
        "folder DIR (R (D + 1) flights, 7 R for Table 1), and write mu_star, sigma and mu with 95 % "
        "intervals. A step moves one factor by half of its population in probability; the effects "
        "are in metres of FPI per unit probability. Running it again on DIR flies only the missing runs.",
        flags=_flags(MorrisSettings, "dataset folder of the trajectories' flights, with indices.csv, indices.json, "
                     "indices.png"), func=_morris)
    add_command(
        sub, "from-data",
        help="indices of an existing campaign dataset (delta, PAWN, RBD-FAST, HDMR)",
        description="Compute given-data sensitivity indices from the runs of a campaign dataset "
        "(a random sample of the population: mc, lhs or sobol design). The dataset is read, never "
        "written; --out DIR receives indices.csv, indices.json and indices.png. Nothing is flown "
        "(the executor flags are accepted, and unused).",
        flags=_flags(FromDataSettings, "folder for indices.csv, indices.json and indices.png"), func=_from_data)


# --- the commands ----------------------------------------------------------------------------------


def _label(name: str) -> str:
    factor = FACTORS.get(name)
    return f"{factor.label} {factor.symbol}" if factor else name


def _summary(result, where: str, seconds: float) -> str:
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from .units import index_unit

    index = result.main_index
    unit = index_unit(index)
    unit_text = "" if unit == "1" else f" {unit}"
    frame = result.to_frame()
    main = frame[frame["index"] == index].set_index("factor")
    departed = (f"{result.n_departed} departed (at the largest ok FPI, {result.departed_fpi_m:.3g} m)"
                if result.departed == "cap" and result.n_departed else f"{result.n_departed} departed")
    left = f", {result.n_left_out} left out" if result.n_left_out else ""
    head = (f"{result.method} indices of the FPI ({where}): {result.n_runs} runs used, {result.n_ok} ok, "
            f"{departed}, {result.n_failed} failed{left}; {seconds:.1f} s")
    lines = [head, f"top factors by {index}, {round(100 * result.confidence)} % interval:"]
    for rank, name in enumerate(result.top(min(3, len(result.factors))), 1):
        row = main.loc[name]
        lines.append(f"  {rank}  {_label(name):<36} {index} {row['value']:.3f}{unit_text} "
                     f"[{row['conf_low']:.3f}, {row['conf_high']:.3f}]")
    return "\n".join([*lines, result.ranking_line()])


def _print_written(paths) -> None:
    print("wrote " + ", ".join(str(p) for p in paths.values()))


def _fly(args: argparse.Namespace, method: str) -> int:
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from ...campaign.config import check_names
    from .study import load_population, make_design, run_morris, run_sobol, write_gsa

    checked = from_args(SobolSettings if method == "sobol" else MorrisSettings, args)
    config = load_population(checked.config)
    if method == "sobol":
        settings = {"n": checked.n, "second_order": checked.second_order}
    else:
        settings = {"trajectories": checked.trajectories, "levels": checked.levels}
    design = make_design(config, method, seed=checked.seed, **settings)  # every check before any flight
    check_names(config)
    start = time.perf_counter()
    run = run_sobol if method == "sobol" else run_morris
    with executor_from_args(args) as executor:
        result = run(config, args.out, executor, seed=checked.seed, departed=checked.departed, quiet=args.quiet,
                     **settings)
    print(_summary(result, f"{config.name!r}, {design.n_runs} flights in {args.out}", time.perf_counter() - start))
    _print_written(write_gsa(result, args.out))
    return 0


def _sobol(args: argparse.Namespace) -> int:
    return _fly(args, "sobol")


def _morris(args: argparse.Namespace) -> int:
    return _fly(args, "morris")


def _from_data(args: argparse.Namespace) -> int:
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from .study import indices_from_data, write_gsa

    refuse_inside("--out", args.out, args.dataset)
    if args.method in ("sobol", "morris"):
        raise ConfigError(f"--method {args.method} is not a given-data method: fly its design with "
                          f"`hfsim gsa {args.method} CONFIG --out DIR`; from-data takes one of "
                          + ", ".join(FROM_DATA_METHODS))
    if args.method not in FROM_DATA_METHODS:
        raise unknown_name("method", args.method, FROM_DATA_METHODS)
    checked = from_args(FromDataSettings, args)
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from ...dataset import check_random_sample, read_manifest
    from .study import check_given_data

    manifest = read_manifest(args.dataset)
    if not args.allow_nonrandom:
        check_given_data(manifest, args.dataset)  # names the verb that reads a gsa design
    note = check_random_sample(manifest, args.dataset, "hfsim gsa from-data", allow_nonrandom=args.allow_nonrandom)
    start = time.perf_counter()
    result = indices_from_data(checked.dataset, checked.method, seed=0 if checked.seed is None else checked.seed,
                               departed=checked.departed, allow_nonrandom=checked.allow_nonrandom)
    if note:
        print(f"note: {note}")
    print(_summary(result, args.dataset, time.perf_counter() - start))
    _print_written(write_gsa(result, args.out))
    return 0
