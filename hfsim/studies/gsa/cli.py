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

from ...cli_args import (
    SIZE_LIMITS,
    add_executor_arguments,
    executor_from_args,
    output_folder,
    refuse_inside,
    seed_type,
    size,
)

__all__ = ["register"]

# Shown in the help without importing the library (tests check they match it).
_SOBOL_MIN_N = 64
_MORRIS_MIN_TRAJECTORIES = 10
_FROM_DATA_METHODS = ("delta", "pawn", "rbd-fast", "hdmr")
DEFAULT_FROM_DATA_METHOD = "hdmr"
DEFAULT_FROM_DATA_DEPARTED = "rank"
"""The given-data method and departed rule when not given: HDMR's total indices of the FPI's
ranks (variance-based, so an inert factor's interval contains 0; insensitive to the heavy tail
of the RMSE; under a second per 500 runs). The designs keep ``cap``: Morris's effects stay in
metres."""


def _checked(check, flag: str, limit: str, minimum: int):
    """An argparse type that checks the size bound `limit` (cli_args.SIZE_LIMITS), then calls a
    library check (imported on use), and words its error as argparse does (``argument --n: must
    be a power of two ...; got 100``)."""
    bounded = size(limit, minimum)

    def parse(text: str):
        from ...errors import ConfigError

        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer; got {text!r}") from None
        if value > SIZE_LIMITS[limit].maximum:
            bounded(text)  # the bound's own message
        try:
            return check(value)
        except ConfigError as exc:
            message = str(exc)
            head = message.split(" must be ", 1)
            raise argparse.ArgumentTypeError(f"must be {head[1]}" if len(head) == 2 else message) from None

    parse.__name__ = flag.lstrip("-")  # argparse names the type in "invalid <name> value"
    parse.minimum, parse.maximum, parse.size_limit = bounded.minimum, bounded.maximum, limit
    return parse


def _sobol_n(value: int) -> int:
    from .designs import check_sobol_n

    return check_sobol_n(value)


def _trajectories(value: int) -> int:
    from ...errors import check_integer
    from .designs import MORRIS_MIN_TRAJECTORIES

    return check_integer("trajectories", value, minimum=MORRIS_MIN_TRAJECTORIES)


def _common(parser: argparse.ArgumentParser, *, flies: bool) -> None:
    parser.add_argument("--seed", type=seed_type(), metavar="S",
                        help=("seed of the design, of every run and of the intervals' bootstrap "
                              "(default: the campaign's seed)") if flies else
                        "seed of the intervals' bootstrap (default 0)")
    default = "cap" if flies else DEFAULT_FROM_DATA_DEPARTED
    parser.add_argument("--departed", default=default, metavar="RULE",
                        help="how departed runs (FPI NaN, the worst outcome) enter: cap = at the largest "
                        "FPI of the ok runs, rank = every FPI replaced by its rank in (0, 1], departures "
                        f"above all (default {default})")
    add_executor_arguments(parser)
    parser.add_argument("--verbose", action="store_true", help="log what the study does")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "gsa",
        help="global sensitivity indices of the FPI (Sobol', Morris, given data)",
        description="Global sensitivity analysis of the FPI: a Saltelli (Sobol') or Morris design "
        "flown as a dataset, or indices of an existing campaign dataset. Each writes "
        "DIR/indices.csv (factor, method, index, value, conf_low, conf_high), indices.json and "
        "the bar chart indices.png.",
    )
    sub = parser.add_subparsers(dest="gsa_command", metavar="SUBCOMMAND", parser_class=type(parser))
    sub.required = True

    sobol = sub.add_parser(
        "sobol",
        help="Sobol' indices (S1, ST) of a Saltelli design flown into --out DIR",
        description="Fly a Saltelli design over the campaign's population (each factor through its "
        "own inverse CDF, so Rayleigh factors keep their Table 1 form) into the dataset folder DIR, "
        "and write its first- and total-order Sobol' indices with 95 % intervals. N (D + 2) "
        "flights for D random factors (8 N for Table 1), N (2 D + 2) with --second-order. Running "
        "it again on DIR flies only the missing runs; another N on DIR is refused.",
    )
    sobol.add_argument("config", nargs="?", default="paper", metavar="CONFIG",
                       help="campaign TOML file or a shipped name: its population, scenario, aircraft "
                       "and pilot (default: paper)")
    sobol.add_argument("--n", required=True, type=_checked(_sobol_n, "--n", "sobol-n", _SOBOL_MIN_N), metavar="N",
                       help=f"base sample: a power of two >= {_SOBOL_MIN_N} (1024 or more for intervals "
                       "near 10 %% of the indices)")
    sobol.add_argument("--second-order", action="store_true",
                       help="also the second-order indices S2 (14 N flights instead of 8 N)")
    sobol.add_argument("--out", required=True, metavar="DIR", type=output_folder("--out"),
                       help="dataset folder of the design's flights, with indices.csv, indices.json, indices.png")
    _common(sobol, flies=True)
    sobol.set_defaults(func=_sobol)

    morris = sub.add_parser(
        "morris",
        help="Morris screening (mu_star, sigma) of trajectories flown into --out DIR",
        description="Fly R Morris trajectories over the campaign's population into the dataset "
        "folder DIR (R (D + 1) flights, 7 R for Table 1), and write mu_star, sigma and mu with 95 % "
        "intervals. A step moves one factor by half of its population in probability; the effects "
        "are in metres of FPI per unit probability. Running it again on DIR flies only the missing runs.",
    )
    morris.add_argument("config", nargs="?", default="paper", metavar="CONFIG",
                        help="campaign TOML file or a shipped name (default: paper)")
    morris.add_argument("--trajectories", required=True, type=_checked(_trajectories, "--trajectories", "trajectories", _MORRIS_MIN_TRAJECTORIES),
                        metavar="R", help=f"number of trajectories, >= {_MORRIS_MIN_TRAJECTORIES} (10 to 50 are usual)")
    morris.add_argument("--levels", type=size("levels", 2), default=4, metavar="P",
                        help="probability levels of the grid, even (default 4: probabilities 0.125, "
                        "0.375, 0.625, 0.875)")
    morris.add_argument("--out", required=True, metavar="DIR", type=output_folder("--out"),
                        help="dataset folder of the trajectories' flights, with indices.csv, indices.json, indices.png")
    _common(morris, flies=True)
    morris.set_defaults(func=_morris)

    data = sub.add_parser(
        "from-data",
        help="indices of an existing campaign dataset (delta, PAWN, RBD-FAST, HDMR)",
        description="Compute given-data sensitivity indices from the runs of a campaign dataset "
        "(a random sample of the population: mc, lhs or sobol design). The dataset is read, never "
        "written; --out DIR receives indices.csv, indices.json and indices.png. Nothing is flown "
        "(the executor flags are accepted, and unused).",
    )
    data.add_argument("dataset", metavar="DIR", help="dataset folder of a campaign (read, never written)")
    data.add_argument("--method", default=DEFAULT_FROM_DATA_METHOD, metavar="M",
                      help=f"one of {', '.join(_FROM_DATA_METHODS)} (default {DEFAULT_FROM_DATA_METHOD}); "
                      "delta needs >= 100 usable runs, pawn and rbd-fast 100, hdmr 300")
    data.add_argument("--out", required=True, metavar="DIR", type=output_folder("--out"),
                      help="folder for indices.csv, indices.json and indices.png")
    data.add_argument("--allow-nonrandom", action="store_true",
                      help="read a dataset that is not a random sample (a file design, another study's "
                      "runs); its indices then describe those runs, not the population")
    _common(data, flies=False)
    data.set_defaults(func=_from_data)


# --- the commands ----------------------------------------------------------------------------------


def _check_departed(rule: str) -> None:
    from ...errors import unknown_name
    from .indices import DEPARTED_RULES

    if rule not in DEPARTED_RULES:
        raise unknown_name("departed rule", rule, DEPARTED_RULES)


def _label(name: str) -> str:
    from ...factors import FACTORS

    factor = FACTORS.get(name)
    return f"{factor.label} {factor.symbol}" if factor else name


def _summary(result, where: str, seconds: float) -> str:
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
    import time

    from ...campaign.config import check_names
    from .study import load_population, make_design, run_morris, run_sobol, write_gsa

    _check_departed(args.departed)
    config = load_population(args.config)
    if method == "sobol":
        settings = {"n": args.n, "second_order": args.second_order}
    else:
        settings = {"trajectories": args.trajectories, "levels": args.levels}
    design = make_design(config, method, seed=args.seed, **settings)  # every check before any flight
    check_names(config)
    start = time.perf_counter()
    run = run_sobol if method == "sobol" else run_morris
    with executor_from_args(args) as executor:
        result = run(config, args.out, executor, seed=args.seed, departed=args.departed, quiet=args.quiet,
                     **settings)
    print(_summary(result, f"{config.name!r}, {design.n_runs} flights in {args.out}", time.perf_counter() - start))
    _print_written(write_gsa(result, args.out))
    return 0


def _sobol(args: argparse.Namespace) -> int:
    return _fly(args, "sobol")


def _morris(args: argparse.Namespace) -> int:
    return _fly(args, "morris")


def _from_data(args: argparse.Namespace) -> int:
    import time

    from ...errors import ConfigError, unknown_name
    from .indices import FROM_DATA_METHODS
    from .study import indices_from_data, write_gsa

    refuse_inside("--out", args.out, args.dataset)
    if args.method in ("sobol", "morris"):
        raise ConfigError(f"--method {args.method} is not a given-data method: fly its design with "
                          f"`hfsim gsa {args.method} CONFIG --out DIR`; from-data takes one of "
                          + ", ".join(FROM_DATA_METHODS))
    if args.method not in FROM_DATA_METHODS:
        raise unknown_name("method", args.method, FROM_DATA_METHODS)
    _check_departed(args.departed)
    from ...dataset import check_random_sample, read_manifest
    from .study import check_given_data

    manifest = read_manifest(args.dataset)
    if not args.allow_nonrandom:
        check_given_data(manifest, args.dataset)  # names the verb that reads a gsa design
    note = check_random_sample(manifest, args.dataset, "hfsim gsa from-data", allow_nonrandom=args.allow_nonrandom)
    start = time.perf_counter()
    result = indices_from_data(args.dataset, args.method, seed=0 if args.seed is None else args.seed,
                               departed=args.departed, allow_nonrandom=args.allow_nonrandom)
    if note:
        print(f"note: {note}")
    print(_summary(result, args.dataset, time.perf_counter() - start))
    _print_written(write_gsa(result, args.out))
    return 0
