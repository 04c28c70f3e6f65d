"""``hfsim boundary run | predict``: learn the good/poor boundary with few flights, then use it.

``hfsim boundary run [CONFIG] --fpm M --budget N --out DIR`` learns the boundary {FPI = FPM} of
the campaign's population by active learning (AK-MCS in batches: each round a Gaussian-process
surrogate chooses the next batch of flights where the label is most uncertain). The flights are
the dataset DIR (resumable: the same command flies only what is missing; ``hfsim fly --from DIR
--run-id K`` replays a run); the estimate, the model, the figures and the good region go in
``DIR/boundary/``. ``hfsim boundary predict DIR POINTS --out PRED`` gives P(good) and the label
of every row of a Parquet or CSV file of factor values. A user's mistake is one line and exit 2,
before any flight.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict
from pathlib import Path

from ...files import SUMMARY_JSON, write_parquet_atomic, write_text_atomic
from ..core import ExecutorSettings, add_command, command_group, from_args, out_flag, verbose_flag
from .settings import BoundarySettings, GOOD_DESIGN_RUNS, GOOD_LEVEL, PredictSettings

__all__ = ["register", "summary_lines"]


@command_group("boundary", help="learn the good/poor boundary with few flights (active learning), then predict with it")
def register(sub) -> None:
    """Active learning of the boundary between good and poor flights: a Gaussian-process surrogate
    of the flights chooses each next batch where the label is most uncertain, so that P(poor) and
    the good region are learned with a hundred or so flights instead of thousands."""
    add_command(
        sub, "run",
        help="learn the boundary {FPI = FPM} with at most --budget flights, flying into --out DIR",
        description="Learn the boundary between good flights (ok and FPI <= FPM) and poor ones of the "
        "campaign's population, with at most --budget flights: a Latin hypercube of 3 flights per random "
        "factor (18 for Table 1), then rounds of --batch flights chosen by the surrogate (AK-MCS: the "
        "candidates of a 1e5-point pool of the population whose label is least certain, spread by "
        "k-means), until every candidate's label is known (U >= 2) or the budget is spent. A departed "
        "flight is poor, the worst outcome (a classifier of departures of its own); a failed run (a "
        "program error) is left out and counted. Every flight is a run of the dataset DIR with its "
        "round; running the command again on DIR flies only what is missing. Writes "
        "DIR/boundary/summary.json (P(poor) from the surrogate on the pool, its 95 % interval with the "
        "surrogate's uncertainty, flights, rounds), model.json (the surrogate: training run ids, kernel, "
        "hyperparameters), history.csv, convergence.png, boundary_map.png (beside a k-NN map), "
        f"region_good.json (the good region P(good) >= {GOOD_LEVEL:g}) and good_design.parquet "
        f"({GOOD_DESIGN_RUNS} pilots drawn inside it, a design file to validate it).",
        flags=(BoundarySettings, out_flag("dataset folder of the study's flights, with the results in DIR/boundary/"),
               ExecutorSettings, verbose_flag("log what the study does, round by round")), func=_run)
    add_command(
        sub, "predict",
        help="P(good) and the label of each row of a table of factor values, from a finished study",
        description="Predict with the surrogate of a finished boundary study: for each row of POINTS "
        "(Parquet or CSV with the six factor columns by canonical name, in their units; other columns "
        "are kept), p_good (the surrogate's probability of a good flight) and label (good or poor), in "
        "input order. The surrogate is rebuilt from DIR/boundary/model.json and the dataset's flights.",
        flags=(PredictSettings, verbose_flag("log what is read")), func=_predict)


def _fmt(p) -> str:
    return "n/a" if p is None or (isinstance(p, float) and not math.isfinite(p)) else f"{p:.4g}"


def summary_lines(summary: dict) -> list[str]:
    """What ``hfsim boundary run`` prints: the estimate, how it was reached, the reference."""
    s = summary
    head = f"{s['question']} = {_fmt(s['p_poor'])}, 95 % interval [{_fmt(s['ci_low'])}, {_fmt(s['ci_high'])}]"
    lines = [head + " (surrogate and candidate pool)",
             f"  expected share of poor flights under the surrogate {_fmt(s['p_poor_expected'])}"]
    stop = ("every candidate's label known (min U >= " + _fmt(s["stop_u"]) + ")" if s["stopped"] == "u"
            else f"budget spent (min U {_fmt(s['min_u'])})")
    lines.append(f"  {s['flights']} flights in {s['rounds']} rounds ({s['n_poor']} poor, {s['n_departed']} departed, "
                 f"{s['n_failed']} failed); stopped: {stop}")
    ref = s.get("reference")
    if ref:
        lines.append(f"  reference ({ref['runs']} runs): P(poor) {_fmt(ref['p_poor'])} [{_fmt(ref['ci_low'])}, "
                     f"{_fmt(ref['ci_high'])}]; interval covers it: {'yes' if ref['covered'] else 'no'}; "
                     f"balanced accuracy {_fmt(ref['balanced_accuracy'])}")
    g = s["good_region"]
    lines.append(f"  good region P(good) >= {g['level']:g}: {_fmt(100 * g['mass'])} % of the population, "
                 f"expected good share {_fmt(g['density'])}")
    t = s["timing"]
    flights = ""
    if t.get("flown"):
        flights = f"; {t['flown']} flights {t['flight_s']:.1f} s ({t['s_per_flight']:.3g} s per flight)"
    lines.append(f"  surrogate {t['surrogate_s']:.1f} s (fit {t['fit_s']:.1f} s, selection {t['select_s']:.1f} s)"
                 + flights)
    return lines


def _run(args: argparse.Namespace) -> int:
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from .study import RESULTS_DIR, boundary_study

    study = boundary_study(**asdict(from_args(BoundarySettings, args)))
    with from_args(ExecutorSettings, args).executor() as executor:
        study.run(args.out, executor, quiet=args.quiet)
    folder = Path(args.out) / RESULTS_DIR
    summary = json.loads((folder / SUMMARY_JSON).read_text())
    print("\n".join(summary_lines(summary)))
    print(f"wrote {folder}/: " + ", ".join(sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))))
    return 0


def _predict(args: argparse.Namespace) -> int:
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from .study import load_boundary, predict_points, read_points

    settings = from_args(PredictSettings, args)  # the output file checked before anything is read
    out = Path(settings.out)
    points = read_points(settings.points)
    result = load_boundary(settings.dir)
    pred = predict_points(result, points, where=f"POINTS {Path(settings.points).name!r}")
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() == ".parquet":
        write_parquet_atomic(pred, out)
    else:
        write_text_atomic(pred.to_csv(index=False), out)
    n_good = int((pred["label"] == "good").sum())
    print(f"{len(pred)} points: {n_good} good, {len(pred) - n_good} poor (mean p_good {pred['p_good'].mean():.3f})")
    print(f"wrote {out}")
    return 0
