"""Issue 24's reliability benchmarks on real flights (JSBSim): R0, the earlier target, R1, R2.

    python scripts/bench_flights_reliability.py r0  --data /work/bench_data --runs 3000 --workers 2
    python scripts/bench_flights_reliability.py p05 --data /work/bench_data --seeds 1 2 3 --workers 2
    python scripts/bench_flights_reliability.py subset-n --seeds 30          # analytic, no flights
    python scripts/bench_flights_reliability.py r1  --data /work/bench_data --runs 20000 --repeats 4 --workers 2
    python scripts/bench_flights_reliability.py r2  --data /work/bench_data --fpm 160 --workers 2

Every flight goes into a dataset under ``--data`` (not in git); a rerun of the same command
resumes each campaign and each reliability study where it stopped, and reuses what is done.
The numbers of the last run are in docs/benchmarks.md ("Reliability on real flights").

* ``r0``: P(departure) on Table 1 (``hfsim campaign run paper``, dt 1/120 s, the default) against
  the same campaign (same seed, so the same pilots run by run) on a copy of the F-16 file with
  ``dt_s = 1/240``, compared on the runs flown at both steps. Both with Wilson 95 % intervals; the difference with its paired standard error
  (the runs are the same pilots: ``var = (b + c - (b - c)^2 / n) / n^2`` over the b, c runs that
  depart at one step only) and, for comparison, the unpaired one.
* ``p05``: the earlier target on the defaults. The FPM at which P(FPI > FPM or departed) = 0.05 on
  the dt 1/120 s reference of ``r0`` (``--reference-runs``, default 4000), then ``hfsim
  reliability run paper --fpm FPM --seed S`` with nothing else (the defaults), for each seed:
  within 2 combined sigma of the reference, with at most a third of its flights. With
  ``--fpm-from-runs K`` the FPM is taken from the reference's first K runs only (the studies can
  start before the reference ends), and P_mc at that FPM from all of its runs.
* ``subset-n``: subset simulation on the margin score on analytic limit states (no flights) at
  ``--per-level`` 500 and 1000 over seeds 0 .. S-1: mean / exact, empirical CoV, the coverage of
  the 95 % interval, the evaluations, and the work-normalised variance CoV^2 x evaluations.
* ``r1``: fast pilots (Table 1 with t_d truncated to <= 0.5 s and T_RT to <= 0.25 s, a campaign file
  written under ``--data``), P(FPI > 120 m or departed): a Monte Carlo campaign of ``--runs`` and
  ``hfsim reliability run FILE --fpm 120 --method nais --per-level 1000 --repeats R``; each
  repeat's CoV and flights, the pooled estimate against the reference, each repeat's distance.
* ``r2``: a tighter screen (``--fpm``, the same fast pilots): NAIS and subset on the margin, each
  ``--repeats`` repeats, whether they agree within 2 sigma.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DT_FINE_S = 1.0 / 240.0


def _say(*parts) -> None:
    print(*parts, flush=True)


def _hfsim(*argv: str) -> None:
    _say("$ hfsim " + " ".join(argv))
    subprocess.run([sys.executable, "-m", "hfsim", *argv], check=True)


def _campaign(config: str, folder: Path, runs: int, workers: int) -> None:
    """Fly (or resume) ``hfsim campaign run CONFIG --runs N --out FOLDER``; nothing if complete."""
    from hfsim.dataset import read_manifest

    if (folder / "manifest.json").exists():
        m = read_manifest(folder)
        if m.get("complete") and m.get("runs_done", 0) >= runs:
            return
    _hfsim("campaign", "run", config, "--runs", str(runs), "--out", str(folder), "--workers", str(workers),
           "--quiet")


def _runs(folder: Path):
    from hfsim.dataset import load_dataset

    runs = load_dataset(folder).runs
    return runs[runs["status"] != "failed"]


def _paper_text() -> str:
    return (REPO / "data" / "campaigns" / "paper.toml").read_text()


def _write(path: Path, text: str) -> Path:
    """Write `text` unless the file holds it already (a resumed campaign reads the same file)."""
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    return path


def write_fine_step_config(folder: Path, runs: int) -> Path:
    """The paper campaign on a copy of the F-16 file with dt 1/240 s (its systems resolve to the
    shipped ones: the copy has no systems/ folder)."""
    folder.mkdir(parents=True, exist_ok=True)
    aircraft = (REPO / "aircraft" / "f16.toml").read_text()
    line = "dt_s = 0.008333333333333333   # 1/120 s, JSBSim's default rate"
    if line not in aircraft:
        raise SystemExit("aircraft/f16.toml has no dt_s line to replace")
    aircraft = aircraft.replace('name = "f16"', 'name = "f16_dt240"', 1).replace(
        line, f"dt_s = {DT_FINE_S!r}   # 1/240 s: the R0 benchmark (scripts/bench_flights_reliability.py)")
    _write(folder / "f16_dt240.toml", aircraft)
    campaign = (_paper_text().replace('name = "paper"', 'name = "paper_dt240"', 1)
                .replace('aircraft = "f16"', 'aircraft = "f16_dt240.toml"', 1).replace("runs = 500", f"runs = {runs}", 1))
    return _write(folder / "paper_dt240.toml", campaign)


def write_fast_pilots_config(folder: Path, runs: int) -> Path:
    """Table 1 with t_d truncated to [0.05, 0.5] s and T_RT to [0.05, 0.25] s (both distributions
    start at 0.05 s): the population of fast pilots, for Monte Carlo and for the studies alike."""
    folder.mkdir(parents=True, exist_ok=True)
    src = _paper_text()
    src = (src.replace('name = "paper"', 'name = "fast_pilots"', 1).replace("runs = 500", f"runs = {runs}", 1)
           .replace("seed = 2014", "seed = 2024", 1).replace("trajectories = true", "trajectories = false", 1))
    for head, bound, what in (("[factors.dwell_time_s]                 # t_d", 0.5, "t_d"),
                              ("[factors.reaction_time_s]              # T_RT", 0.25, "T_RT")):
        start = src.index(head)
        end = src.index("\n\n", start)
        src = (src[:end] + f"\ntruncate = [0.05, {bound}]" + " " * (15 if bound == 0.5 else 14)
               + f"# R1: fast pilots, {what} <= {bound} s" + src[end:])
    src = "# R1 of issue 24 (scripts/bench_flights_reliability.py): Table 1 restricted to fast pilots.\n" + src
    return _write(folder / "fast_pilots.toml", src)


def _wilson(k: int, n: int) -> tuple[float, float]:
    from hfsim.analysis.intervals import wilson_interval

    return wilson_interval(k, n)


def part_r0(args) -> dict:
    import numpy as np

    coarse, fine = args.data / "paper-dt120", args.data / "paper-dt240"
    if not args.as_is:
        _campaign("paper", coarse, max(args.runs, args.reference_runs), args.workers)
        _campaign(str(write_fine_step_config(args.data / "cfg", args.runs)), fine, args.runs, args.workers)
    a, b = _runs(coarse), _runs(fine)
    a = a[a["run_id"] < args.runs] if "run_id" in a else a.iloc[:args.runs]
    ja = a.set_index("run_id")["status"].eq("departed")
    jb = b.set_index("run_id")["status"].eq("departed")
    common = ja.index.intersection(jb.index)
    da, db = ja.loc[common].to_numpy(), jb.loc[common].to_numpy()
    n = len(common)
    out = {"runs": n}
    for tag, d in (("dt_1_120", da), ("dt_1_240", db)):
        k = int(d.sum())
        lo, hi = _wilson(k, n)
        out[tag] = {"departed": k, "p": k / n, "ci_low": lo, "ci_high": hi}
        _say(f"{tag}: P(departure) {k}/{n} = {k / n:.4f} [{lo:.4f}, {hi:.4f}]")
    only_a, only_b = int((da & ~db).sum()), int((db & ~da).sum())
    diff = (only_a - only_b) / n
    se_paired = math.sqrt(max(only_a + only_b - (only_a - only_b) ** 2 / n, 0.0)) / n
    pa, pb = da.mean(), db.mean()
    se_unpaired = math.sqrt(pa * (1 - pa) / n + pb * (1 - pb) / n)
    both = int((da & db).sum())
    out.update({"departed_both": both, "departed_only_1_120": only_a, "departed_only_1_240": only_b,
                "difference": diff, "se_paired": se_paired, "se_unpaired": se_unpaired,
                "ci_paired": [diff - 1.96 * se_paired, diff + 1.96 * se_paired],
                "z_paired": diff / se_paired if se_paired else math.nan})
    _say(f"difference (1/120 - 1/240) {diff:+.4f}, paired se {se_paired:.4f} (95 % [{diff - 1.96 * se_paired:+.4f}, "
         f"{diff + 1.96 * se_paired:+.4f}], z {out['z_paired']:+.2f}), unpaired se {se_unpaired:.4f}; "
         f"departed at both {both}, at 1/120 only {only_a}, at 1/240 only {only_b}")
    fa = a.set_index("run_id")["fpi_m"].loc[common].to_numpy(float)
    fb = b.set_index("run_id")["fpi_m"].loc[common].to_numpy(float)
    ok = ~da & ~db & np.isfinite(fa) & np.isfinite(fb)
    rel = np.abs(fb[ok] - fa[ok]) / np.maximum(fa[ok], 1e-9)
    out["fpi_rel_change_median"] = float(np.median(rel))
    out["fpi_rel_change_p95"] = float(np.quantile(rel, 0.95))
    _say(f"FPI of runs ok at both: |change| / FPI median {np.median(rel):.4f}, 95th percentile "
         f"{np.quantile(rel, 0.95):.4f} ({int(ok.sum())} runs)")
    return out


def _summary(folder: Path) -> dict:
    return json.loads((folder / "reliability" / "summary.json").read_text())


def part_p05(args) -> dict:
    from hfsim.analysis.labels import fpm_at_poor_fraction

    ref = args.data / "paper-dt120"
    if not args.as_is:
        _campaign("paper", ref, args.reference_runs, args.workers)
    runs = _runs(ref)
    runs = runs[runs["run_id"] < args.reference_runs]
    # the margin from the first --fpm-from-runs runs (so that a study can start before the
    # reference ends; a resumed study needs the same margin), P_mc at it from all of them
    fpm = fpm_at_poor_fraction(runs[runs["run_id"] < (args.fpm_from_runs or args.reference_runs)], 0.05)
    fail = (runs["status"] == "departed").to_numpy() | (runs["fpi_m"].fillna(-math.inf).to_numpy(float) > fpm)
    n, k = len(runs), int(fail.sum())
    p_mc = k / n
    se = math.sqrt(p_mc * (1 - p_mc) / n)
    departed = int((runs["status"] == "departed").sum())
    _say(f"reference {ref}: {n} runs, {departed} departed; FPM {fpm:.6g} m: P = {k}/{n} = {p_mc:.4f} +- {se:.4f}")
    out = []
    for seed in args.seeds:
        folder = args.data / f"p05-defaults-seed{seed}"
        _hfsim("reliability", "run", "paper", "--fpm", repr(fpm), "--seed", str(seed), "--out", str(folder),
               "--workers", str(args.workers), "--quiet")
        s = _summary(folder)
        p, cov = s["p_failure"], s["cov"]
        sd = math.hypot(cov * p, se)
        agree = abs(p - p_mc) <= 2 * sd
        third = s["flights"] <= n / 3
        _say(f"seed {seed}: p {p:.4f} [{s['ci_low']:.4f}, {s['ci_high']:.4f}] cov {cov:.3f}, {s['flights']} flights "
             f"({s['flights'] / n:.3f} of the reference); difference {p - p_mc:+.4f} = {(p - p_mc) / sd:+.2f} "
             f"combined sigma: {'within' if agree else 'BEYOND'} 2 sigma, {'<=' if third else '>'} a third: "
             f"{'MET' if agree and third else 'NOT MET'}")
        out.append({"seed": seed, "p": p, "cov": cov, "ci": [s["ci_low"], s["ci_high"]], "flights": s["flights"],
                    "per_level": s.get("per_level"), "sigmas": (p - p_mc) / sd, "met": bool(agree and third)})
    return {"fpm_m": fpm, "p_mc": p_mc, "se_mc": se, "n_mc": n, "departed_mc": departed, "studies": out}


def part_subset_n(args) -> list[str]:
    """Subset simulation on the margin score at two N over seeds (see the module)."""
    import functools

    import numpy as np

    from hfsim.factors import DistributionSpec
    from hfsim.studies.batch import FunctionEvaluator
    from hfsim.studies.reliability import subset_simulation
    from hfsim.studies.reliability.problems import ISLAND_ENVELOPE, island_problem, linear_problem
    from hfsim.studies.reliability.score import margin_scorer

    # the same values, ten times faster (as tests/studies/test_subset.py)
    DistributionSpec.frozen = functools.lru_cache(maxsize=None)(DistributionSpec.frozen)
    lines = []
    problems = (("linear P = 0.05", linear_problem(1.6448536269514722), None),
                ("linear Phi(-3)", linear_problem(3.0), None),
                ("island 2e-3", island_problem(2e-3), ISLAND_ENVELOPE),
                ("island 4e-5", island_problem(4e-5), ISLAND_ENVELOPE))
    for name, problem, envelope in problems:
        for n in args.per_levels:
            ratio, cover, flights = [], [], []
            for seed in range(args.nseeds):
                score = margin_scorer(envelope, problem.fpm_m) if envelope else None
                r = subset_simulation(FunctionEvaluator(problem.fpi_m), problem.space, problem.fpm_m,
                                      per_level=n, seed=seed, score=score)
                ratio.append(r.p_failure / problem.p_failure)
                cover.append(r.ci_low <= problem.p_failure <= r.ci_high)
                flights.append(r.flights)
            x = np.array(ratio)
            cov = x.std(ddof=1) / x.mean()
            line = (f"{name} N {n}: {args.nseeds} seeds, mean/exact {x.mean():.3f}, empirical CoV {cov:.3f}, "
                    f"95 % coverage {np.mean(cover):.2f}, evaluations {np.mean(flights):.0f}, "
                    f"CoV^2 x evaluations {cov * cov * np.mean(flights):.0f}")
            _say(line)
            lines.append(line)
    return lines


def _study(config: str, folder: Path, fpm: float, method: str, repeats: int, workers: int, extra=()) -> dict:
    if not (folder / "reliability" / "summary.json").exists():
        _hfsim("reliability", "run", config, "--fpm", repr(fpm), "--method", method, "--per-level", "1000",
               "--repeats", str(repeats), "--out", str(folder), "--workers", str(workers), "--quiet", *extra)
    return _summary(folder)


def _repeat_lines(tag: str, s: dict, ref: tuple[float, float] | None) -> list[dict]:
    out = []
    for r in s.get("repeat_runs", s.get("runs", [])):
        p, cov = r["p_failure"], r["cov"]
        line = f"  {tag} repeat: p {p:.4g} cov {cov:.3f}, {r['flights']} flights"
        if ref is not None:
            sigma = abs(p - ref[0]) / math.hypot(cov * p, ref[1])
            line += f", {sigma:.2f} sigma from the reference"
        _say(line)
        out.append({"p": p, "cov": cov, "flights": r["flights"]})
    return out


def part_r1(args) -> dict:
    config = write_fast_pilots_config(args.data / "cfg", args.runs)
    ref = args.data / "fast-ref"
    _campaign(str(config), ref, args.runs, args.workers)
    runs = _runs(ref)
    fail = (runs["status"] == "departed").to_numpy() | (runs["fpi_m"].fillna(-math.inf).to_numpy(float) > args.fpm)
    n, k = len(runs), int(fail.sum())
    p_mc, se = k / n, math.sqrt(k / n * (1 - k / n) / n)
    lo, hi = _wilson(k, n)
    departed = int((runs["status"] == "departed").sum())
    _say(f"reference {ref}: P(FPI > {args.fpm:g} m or departed) = {k}/{n} = {p_mc:.4g} [{lo:.3g}, {hi:.3g}] "
         f"({departed} departed)")
    s = _study(str(config), args.data / f"r1-nais-R{args.repeats}", args.fpm, "nais", args.repeats, args.workers)
    p, cov = s["p_failure"], s["cov"]
    sigma = (p - p_mc) / math.hypot(cov * p, se)
    _say(f"NAIS pooled: p {p:.4g} [{s['ci_low']:.3g}, {s['ci_high']:.3g}] cov {cov:.3f}, {s['flights']} flights; "
         f"{sigma:+.2f} combined sigma from the reference")
    reps = _repeat_lines("nais", s, (p_mc, se))
    return {"reference": {"n": n, "k": k, "p": p_mc, "se": se, "wilson": [lo, hi], "departed": departed},
            "nais": {"p": p, "cov": cov, "ci": [s["ci_low"], s["ci_high"]], "flights": s["flights"],
                     "sigmas": sigma, "repeats": reps, "diagnostics": s.get("diagnostics")}}


def part_r2(args) -> dict:
    config = write_fast_pilots_config(args.data / "cfg", args.runs)
    out = {}
    for method in ("nais", "subset"):
        s = _study(str(config), args.data / f"r2-{method}-fpm{args.fpm:g}-R{args.repeats}", args.fpm, method,
                   args.repeats, args.workers)
        _say(f"{method}: p {s['p_failure']:.4g} [{s['ci_low']:.3g}, {s['ci_high']:.3g}] cov {s['cov']:.3f}, "
             f"{s['flights']} flights")
        out[method] = {"p": s["p_failure"], "cov": s["cov"], "flights": s["flights"],
                       "repeats": _repeat_lines(method, s, None)}
    a, b = out["nais"], out["subset"]
    sigma = (a["p"] - b["p"]) / math.hypot(a["cov"] * a["p"], b["cov"] * b["p"])
    out["sigmas"] = sigma
    _say(f"nais - subset: {sigma:+.2f} combined sigma")
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("part", choices=("r0", "p05", "subset-n", "r1", "r2"))
    parser.add_argument("--data", type=Path, default=Path("/work/bench_data"), help="folder of every dataset")
    parser.add_argument("--runs", type=int, default=None,
                        help="r0: runs at each step (default 3000); r1: the reference's runs (default 20000)")
    parser.add_argument("--reference-runs", type=int, default=4000, help="p05 and r0: the dt 1/120 s reference")
    parser.add_argument("--fpm-from-runs", type=int, default=None,
                        help="p05: the FPM from the reference's first K runs (default: all of them)")
    parser.add_argument("--as-is", action="store_true",
                        help="r0 and p05: read the campaigns as they stand (another process is flying them, or "
                        "they were stopped short)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1])
    parser.add_argument("--nseeds", type=int, default=30, help="subset-n: seeds 0 .. S-1")
    parser.add_argument("--per-levels", type=int, nargs="+", default=[500, 1000], help="subset-n: the N compared")
    parser.add_argument("--repeats", type=int, default=4)
    parser.add_argument("--fpm", type=float, default=120.0, help="r1 and r2: the margin [m]")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    if args.runs is None:
        args.runs = {"r0": 3000}.get(args.part, 20000)
    if args.part == "subset-n":
        part_subset_n(args)
        return 0
    result = {"r0": part_r0, "p05": part_p05, "r1": part_r1, "r2": part_r2}[args.part](args)
    path = args.data / f"bench_{args.part}.json"
    path.write_text(json.dumps(result, indent=2, default=str) + "\n")
    _say(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
