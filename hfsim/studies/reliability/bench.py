"""Re-measure the numbers quoted in this package's docstrings (known answers, no JSBSim).

    python -m hfsim.studies.reliability.bench sus   # subset simulation, 100 seeds x 3 cases (~1 min)
    python -m hfsim.studies.reliability.bench p05   # P = 0.05 against a 4000-run Monte Carlo
    python -m hfsim.studies.reliability.bench ak    # AK subset at its defaults, 3 seeds x 4 cases (~3 min)

Prints one line per case. For speed it caches the scipy distributions that FactorSpace rebuilds
on every call (no value changes); run it as a script only.
"""

from __future__ import annotations

import functools
import math
import sys
import time

import numpy as np

from ...factors import DistributionSpec
from ..batch import FunctionEvaluator
from .ak_subset import ak_subset
from .problems import four_branch_problem, linear_problem
from .subset import subset_simulation


def _sus(name, prob, n, seeds):
    t0 = time.time()
    rs = [subset_simulation(FunctionEvaluator(prob.fpi_m), prob.space, prob.fpm_m, per_level=n, seed=1000 + s)
          for s in range(seeds)]
    p = np.array([r.p_failure for r in rs])
    ref = prob.p_failure
    rep = math.sqrt(np.mean([r.cov ** 2 for r in rs]))
    unc = math.sqrt(np.mean([r.cov_uncorrelated ** 2 for r in rs]))
    emp = p.std(ddof=1) / p.mean()
    in3 = np.mean([abs(r.p_failure - ref) <= 3 * r.cov * r.p_failure for r in rs])
    covered = np.mean([r.ci_low <= ref <= r.ci_high for r in rs])
    print(f"subset {name} N={n} seeds={seeds}: exact {ref:.4g} mean {p.mean():.4g} empirical CoV {emp:.3f} "
          f"reported {rep:.3f} (ratio {emp / rep:.2f}) uncorrelated {unc:.3f} (ratio {emp / unc:.2f}) "
          f"within 3 sigma {in3:.2f} interval covers {covered:.2f} flights {np.mean([r.flights for r in rs]):.0f} "
          f"levels {np.mean([r.levels for r in rs]):.1f} [{time.time() - t0:.0f} s]", flush=True)


def main(part: str) -> None:

    DistributionSpec.frozen = functools.lru_cache(maxsize=None)(DistributionSpec.frozen)
    if part == "sus":
        _sus("linear beta=3", linear_problem(3.0), 500, 100)
        _sus("linear beta=4.5", linear_problem(4.5), 1000, 100)
        _sus("four-branch", four_branch_problem(), 1000, 100)
    elif part == "p05":
        prob = linear_problem(1.6449)
        agree, flights = 0, []
        for s in range(50):
            r = subset_simulation(FunctionEvaluator(prob.fpi_m), prob.space, prob.fpm_m, per_level=700, seed=2000 + s)
            x = prob.space.sample(4000, np.random.default_rng(3000 + s))
            mc = float(np.mean(prob.fpi_m(x) > prob.fpm_m))
            sd = math.hypot(r.cov * r.p_failure, math.sqrt(mc * (1 - mc) / 4000))
            agree += abs(r.p_failure - mc) <= 2 * sd
            flights.append(r.flights)
        print(f"P = 0.05: subset N=700 ({np.mean(flights):.0f} flights) agrees with a 4000-run Monte Carlo "
              f"within the combined 2 sigma in {agree}/50 seeds")
    elif part == "ak":
        cases = [("linear P=1e-4", linear_problem(3.719)), ("linear P=3.4e-6", linear_problem(4.5)),
                 ("linear P=1e-6", linear_problem(4.753)), ("four-branch", four_branch_problem())]
        for name, prob in cases:
            for s in range(3):
                t0 = time.time()
                r = ak_subset(FunctionEvaluator(prob.fpi_m), prob.space, prob.fpm_m, seed=s)
                print(f"ak-subset {name} seed {s}: exact {prob.p_failure:.4g} p {r.p_failure:.4g} cov {r.cov:.3f} "
                      f"(sampling {r.cov_sampling:.3f}, surrogate {r.cov_surrogate:.3f}) "
                      f"covers {r.ci_low <= prob.p_failure <= r.ci_high} flights {r.flights} rounds {r.rounds} "
                      f"fit {r.fit_time_s:.1f} s select {r.select_time_s:.1f} s [{time.time() - t0:.0f} s]", flush=True)
    else:
        raise SystemExit("usage: python -m hfsim.studies.reliability.bench sus|p05|ak")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "")
