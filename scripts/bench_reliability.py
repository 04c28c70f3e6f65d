"""Benchmark of ``hfsim reliability run`` on real flights (JSBSim), against Monte Carlo.

    python scripts/bench_reliability.py reference --reference /tmp/reference-4000 --runs 4000 --workers 2
    python scripts/bench_reliability.py p05  --reference /tmp/reference-4000 --out /tmp/bench-rel --workers 2
    python scripts/bench_reliability.py rare --reference /tmp/reference-4000 --out /tmp/bench-rel --workers 2 \\
        --method ak-subset --seeds 1 2 [--fpm-multiple 2] [--region FILE] [--per-level N] [--max-flights N]
    python scripts/bench_reliability.py rare ... --method subset --per-level 500 --seeds 1
    python scripts/bench_reliability.py analytic --seeds 30      # NAIS on the island problems and RP111 (no flights)

* ``reference``: flies (or resumes, or reuses) the Monte Carlo reference of the Table 1
  population, ``hfsim campaign run paper --runs N --out REF``, so that other benchmarks can
  reuse it.
* ``p05``: the FPM at which ``P(FPI > FPM or departed) = 0.05`` on the reference
  (:func:`hfsim.analysis.labels.fpm_at_poor_fraction`), then subset simulation with at most a
  third of the reference's flights (2 levels of ``--per-level`` N: at most 1.9 N flights;
  N = 700 for 4000 runs); the estimate must agree with the reference within the combined 2
  sigma, ``|p - p_mc| <= 2 sqrt((cov p)^2 + p_mc (1 - p_mc) / n)``.
* ``rare``: a small probability: ``P(FPI > k FPM or departed | region)`` with FPM the
  reference's median FPI (the paper pipeline's default margin), k = ``--fpm-multiple``, and the
  region PRIM's default box at that FPM on the reference (the "validated region" of ``hfsim
  paper``; or ``--region FILE``). Each seed is one study; with two seeds, whether each estimate
  lies in the other's interval. The reference's own count inside the region is printed as a
  rough check (it sees only probabilities above about 1 / runs inside).

* ``analytic``: NAIS on the margin score (defaults: N 1000, p0 0.1) on the island problem at
  P = 2e-3, 4e-5 and 1e-6 and on RP111 (8.0e-7), no flights: over seeds 1000 .. 1000 + S - 1,
  the mean of estimate / exact, the empirical CoV, how often the 95 % interval covers the exact
  value and the evaluations per run. With ``--oracle``, the same problems by OpenTURNS' own NAIS
  (``ot.NAIS``, quantile level 0.1, 1000 points per step, its own CoV and 95 % interval) over
  the same number of seeds: an independent implementation to compare against. OpenTURNS is not a
  dependency of hfsim (``pip install openturns``; measured with 1.27); without it the script says
  so in one line.

Each study is a normal ``hfsim reliability`` dataset under ``--out`` (resumable: run the same
command again to reuse it). Prints one line per result and writes ``--out/bench_*.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path


def _say(*parts) -> None:
    print(*parts, flush=True)


def ensure_reference(folder: Path, runs: int, workers: int) -> None:
    """Fly the reference if it is not complete (resumes a partial one)."""
    from hfsim.dataset import read_manifest

    if (folder / "manifest.json").exists():
        manifest = read_manifest(folder)
        if manifest.get("complete") and manifest.get("runs_done", 0) >= runs:
            return
    _say(f"flying the reference: hfsim campaign run paper --runs {runs} --out {folder} --workers {workers}")
    subprocess.run([sys.executable, "-m", "hfsim", "campaign", "run", "paper", "--runs", str(runs), "--out",
                    str(folder), "--workers", str(workers), "--quiet"], check=True)


def _reference(folder: Path):
    from hfsim.dataset import load_dataset

    ds = load_dataset(folder)
    runs = ds.runs
    usable = runs[runs["status"] != "failed"]
    return runs, usable


def _mc(usable, fpm_m: float, inside=None):
    """(k, n, p, se) of ``FPI > fpm_m or departed`` among the usable runs (inside a region)."""
    import numpy as np

    sel = usable if inside is None else usable[inside]
    fpi = sel["fpi_m"].to_numpy(float)
    fail = (sel["status"] == "departed").to_numpy() | (np.nan_to_num(fpi, nan=-np.inf) > fpm_m)
    n, k = len(sel), int(fail.sum())
    p = k / n if n else math.nan
    return k, n, p, math.sqrt(p * (1 - p) / n) if n else math.nan


def _executor(workers: int):
    from hfsim.campaign import LocalExecutor

    return LocalExecutor(workers)


def _line(tag: str, r, wall: float) -> str:
    extra = ""
    if r.method == "ak-subset":
        run = r.runs[0]
        extra = (f" (sampling {run.cov_sampling:.3f}, surrogate {run.cov_surrogate:.3f}, converged {run.converged}, "
                 f"{run.rounds} rounds, fit {run.fit_time_s:.0f} s, select {run.select_time_s:.0f} s)")
    return (f"{tag}: p {r.p_failure:.4g} [{r.ci_low:.3g}, {r.ci_high:.3g}] cov {r.cov:.3f}{extra}; "
            f"{r.flights} flights ({r.departed} departed, {r.failed} failed), {r.levels} levels, "
            f"thresholds {', '.join(f'{t:.3g}' for t in r.thresholds_m)} m; {wall:.0f} s")


def part_p05(args) -> dict:
    from hfsim.analysis.labels import fpm_at_poor_fraction
    from hfsim.studies.reliability import run_reliability

    ensure_reference(args.reference, args.runs, args.workers)
    runs, usable = _reference(args.reference)
    fpm = fpm_at_poor_fraction(runs, 0.05)
    k, n, p_mc, se = _mc(usable, fpm)
    departed = int((usable["status"] == "departed").sum())
    _say(f"reference {args.reference}: {n} usable runs, {departed} departed ({departed / n:.4f}); "
         f"FPM {fpm:.4g} m gives P(FPI > FPM or departed) = {k}/{n} = {p_mc:.4f} +- {se:.4f}")
    out = []
    for seed in args.seeds:
        t0 = time.perf_counter()
        with _executor(args.workers) as ex:
            r = run_reliability("paper", args.out / f"p05-seed{seed}", ex, fpm_m=fpm, method="subset",
                                per_level=args.per_level or 700, seed=seed)
        wall = time.perf_counter() - t0
        sd = math.hypot(r.cov * r.p_failure, se)
        agree = abs(r.p_failure - p_mc) <= 2 * sd
        _say(_line(f"subset seed {seed} N={r.per_level}", r, wall))
        _say(f"  against MC {p_mc:.4f}: difference {r.p_failure - p_mc:+.4f}, combined 2 sigma {2 * sd:.4f}: "
             f"{'agrees' if agree else 'DISAGREES'}; flights {r.flights} = {r.flights / n:.3f} of the reference "
             f"({'<=' if r.flights <= n / 3 else '>'} 1/3)")
        out.append({"seed": seed, "summary": r.to_dict(), "agrees": agree, "wall_s": wall,
                    "flights_fraction": r.flights / n})
    return {"fpm_m": fpm, "p_mc": p_mc, "se_mc": se, "n_mc": n, "departed_mc": departed, "studies": out}


def _region(args, runs, fpm_median: float):
    from hfsim.analysis import (
        as_region,
        label_runs,
        load_dataset,
        prim_box,
        read_region,
    )

    if args.region is not None:
        return read_region(args.region), str(args.region)
    path = args.out / "region_prim.json"
    if path.exists():
        return read_region(path), str(path)
    labels = label_runs(load_dataset(args.reference), fpm_m=fpm_median)
    prim = prim_box(labels)
    if prim.box is None:
        raise SystemExit("PRIM found no box on the reference; give --region")
    region = as_region(prim.box, name="prim")
    args.out.mkdir(parents=True, exist_ok=True)
    region.write(path)
    return region, str(path)


def part_rare(args) -> dict:
    from hfsim.analysis.labels import fpm_at_poor_fraction
    from hfsim.studies.reliability import run_reliability

    if args.fpm is None or args.region is None or not (args.reference / "manifest.json").exists():
        ensure_reference(args.reference, args.runs, args.workers)
    runs, usable = _reference(args.reference)  # with --fpm and --region: only the rough check below
    fpm_median = fpm_at_poor_fraction(runs, 0.5)
    region, where = _region(args, runs, fpm_median)
    fpm = args.fpm if args.fpm is not None else args.fpm_multiple * fpm_median
    inside = region.contains(usable)
    k, n, p_mc, _ = _mc(usable, fpm, inside)
    _say(f"median FPI of the reference {fpm_median:.4g} m; question P(FPI > {fpm:.4g} m or departed | region "
         f"{region.name}: {region.restrictions()}) from {where}")
    from hfsim.analysis.intervals import wilson_interval

    w_lo, w_hi = wilson_interval(k, n)
    _say(f"  the reference inside the region: {k} of {n} fail ({p_mc:.3g}, Wilson 95 % [{w_lo:.3g}, {w_hi:.3g}]; "
         f"{int(inside.sum())} of {len(usable)} runs inside: a rough check, blind below about 1/{n})")
    out, results = [], []
    for seed in args.seeds:
        t0 = time.perf_counter()
        with _executor(args.workers) as ex:
            name = (f"rare-{region.name}-{args.method}-N{args.per_level or 'default'}"
                    + (f"-b{args.batch}" if args.batch else ""))
            r = run_reliability("paper", args.out / f"{name}-seed{seed}", ex,
                                fpm_m=fpm, method=args.method, region=region, per_level=args.per_level,
                                target_cov=args.target_cov, max_flights=args.max_flights, batch_size=args.batch,
                                seed=seed)
        wall = time.perf_counter() - t0
        _say(_line(f"{args.method} seed {seed}", r, wall))
        results.append(r)
        out.append({"seed": seed, "summary": r.to_dict(), "wall_s": wall})
    agree = None
    if len(results) >= 2:
        a, b = results[:2]
        agree = bool(a.ci_low <= b.p_failure <= a.ci_high and b.ci_low <= a.p_failure <= b.ci_high)
        _say(f"  seeds {args.seeds[0]} and {args.seeds[1]}: each estimate in the other's interval: {agree}")
    return {"fpm_m": fpm, "fpm_median_m": fpm_median, "region": region.to_dict(), "mc_inside": [k, n],
            "studies": out, "seeds_agree": agree}


def part_analytic(seeds: int) -> list[str]:
    """NAIS on the island problems and RP111 over `seeds` seeds (see the module)."""
    import numpy as np

    from hfsim.studies.batch import FunctionEvaluator
    from hfsim.studies.reliability.nais import nais
    from hfsim.studies.reliability.problems import ISLAND_ENVELOPE, island_problem, rp111_problem
    from hfsim.studies.reliability.score import margin_scorer

    lines = []
    for name, problem in (("island 2e-3", island_problem(2e-3)), ("island 4e-5", island_problem(4e-5)),
                          ("island 1e-6", island_problem(1e-6)), ("RP111", rp111_problem())):
        ratio, cover, flights = [], [], []
        for seed in range(1000, 1000 + seeds):
            run = nais(FunctionEvaluator(problem.fpi_m), problem.space, problem.fpm_m, seed=seed,
                       score=margin_scorer(ISLAND_ENVELOPE, problem.fpm_m))
            ratio.append(run.p_failure / problem.p_failure)
            cover.append(run.ci_low <= problem.p_failure <= run.ci_high)
            flights.append(run.flights)
        r = np.array(ratio)
        lines.append(f"{name}: {seeds} seeds, mean/exact {r.mean():.3f}, empirical CoV {r.std() / r.mean():.3f}, "
                     f"95 % coverage {np.mean(cover):.2f}, evaluations {np.mean(flights):.0f} (max {max(flights)})")
    return lines


def _ot_limit(name: str, problem) -> str:
    """The analytic problem's ``y / fpm`` in u-space, as an OpenTURNS symbolic formula."""
    if name == "RP111":
        return "abs(x0 * x1) / 12.5"
    b, c = problem.constants
    return f"max(abs(x0 + x1) / ({math.sqrt(2.0) * b!r}), min(x2, x3) / {c!r})"


def part_oracle(seeds: int) -> list[str]:
    """OpenTURNS' NAIS (``ot.NAIS``) on the problems of :func:`part_analytic` (see the module)."""
    try:
        import openturns as ot
    except ImportError:
        return ["--oracle: openturns is not installed (pip install openturns; it is not a dependency of hfsim)"]
    import numpy as np

    from hfsim.studies.reliability.problems import island_problem, rp111_problem

    lines = []
    for name, problem in (("island 2e-3", island_problem(2e-3)), ("island 4e-5", island_problem(4e-5)),
                          ("island 1e-6", island_problem(1e-6)), ("RP111", rp111_problem())):
        formula = _ot_limit(name, problem)
        ratio, cover, calls, cov = [], [], [], []
        for seed in range(1000, 1000 + seeds):
            ot.RandomGenerator.SetSeed(seed)
            g = ot.MemoizeFunction(ot.SymbolicFunction([f"x{i}" for i in range(6)], [formula]))
            event = ot.ThresholdEvent(ot.CompositeRandomVector(g, ot.RandomVector(ot.Normal(6))), ot.Greater(), 1.0)
            algo = ot.NAIS(event, 0.1)
            algo.setMaximumOuterSampling(1000)
            algo.run()
            res = algo.getResult()
            p = res.getProbabilityEstimate()
            sd = math.sqrt(max(res.getVarianceEstimate(), 0.0))
            ratio.append(p / problem.p_failure)
            cover.append(abs(p - problem.p_failure) <= 1.96 * sd)
            calls.append(g.getInputHistory().getSize())
            cov.append(res.getCoefficientOfVariation())
        r = np.array(ratio)
        lines.append(f"ot.NAIS {ot.__version__} {name}: {seeds} seeds, mean/exact {r.mean():.3f}, median {np.median(r):.3f}, "
                     f"empirical CoV {r.std(ddof=1) / r.mean():.3f}, reported {math.sqrt(np.mean(np.square(cov))):.3f}, "
                     f"95 % coverage {np.mean(cover):.2f}, evaluations {np.mean(calls):.0f} (max {max(calls)})")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("part", choices=("reference", "p05", "rare", "analytic"))
    parser.add_argument("--reference", type=Path, default=Path("/tmp/reference-4000"),
                        help="Monte Carlo reference dataset folder (flown if missing; default /tmp/reference-4000)")
    parser.add_argument("--runs", type=int, default=4000, help="runs of the reference (default 4000)")
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench-rel"), help="folder of the studies")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1])
    parser.add_argument("--method", default="ak-subset", choices=("subset", "ak-subset"))
    parser.add_argument("--per-level", type=int, default=None)
    parser.add_argument("--max-flights", type=int, default=None)
    parser.add_argument("--target-cov", type=float, default=None)
    parser.add_argument("--batch", type=int, default=None, help="ak-subset: flights per round (default 10)")
    parser.add_argument("--fpm", type=float, default=None, help="rare: the margin [m] (default k x median FPI)")
    parser.add_argument("--fpm-multiple", type=float, default=2.0, help="rare: k (default 2)")
    parser.add_argument("--region", type=Path, default=None, help="rare: a region file (default: PRIM's box)")
    parser.add_argument("--verbose", action="store_true", help="log the studies' levels and rounds")
    parser.add_argument("--oracle", action="store_true",
                        help="analytic: also run OpenTURNS' NAIS (ot.NAIS) on the same problems, if installed")
    args = parser.parse_args(argv)
    if args.verbose:
        import logging

        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
        for noisy in ("hfsim.campaign", "distributed"):
            logging.getLogger(noisy).setLevel(logging.WARNING)
    t0 = time.perf_counter()
    if args.part == "analytic":
        seeds = len(args.seeds) if len(args.seeds) > 1 else args.seeds[0]
        for line in part_analytic(seeds):
            _say(line)
        if args.oracle:
            for line in part_oracle(seeds):
                _say(line)
        return 0
    if args.part == "reference":
        ensure_reference(args.reference, args.runs, args.workers)
        runs, usable = _reference(args.reference)
        _say(f"reference {args.reference}: {len(runs)} runs, {int((usable['status'] == 'departed').sum())} departed")
        return 0
    result = part_p05(args) if args.part == "p05" else part_rare(args)
    result["wall_s"] = time.perf_counter() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    name = f"bench_{args.part}" + (f"_{result['region']['name']}_{args.method}_N{args.per_level or 'default'}"
                                   if args.part == "rare" else "") + ".json"
    (args.out / name).write_text(json.dumps(result, indent=2, default=str) + "\n")
    _say(f"wrote {args.out / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
