"""Analytic limit states flown as fake flights, through the real study machinery (no JSBSim).

An :class:`AnalyticFactory` is a picklable flyer factory whose "flight" maps the six factor
values to u-space through the Table 1 population's own CDFs (hfsim.studies.transform) and gives
``FPI = fpm_m - g(u)``: the flight is poor exactly where the limit state g(u) < 0. Known answers:

* ``linear``: g = beta - u_1, u_1 the pitch observation error's coordinate: P(poor) = Phi(-beta);
* ``four_branch``: the four-branch series system on (u_1, u_2), the coordinates of the pitch
  observation error and the elevator motor error (Waarts 2000), with k = 7:
  P(poor) = 2.2228e-3 (otbenchmark's reference; k = 6 gives 4.4e-3, Echard et al. 2011).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from hfsim.campaign.config import load_campaign
from hfsim.campaign.worker import flyer_path
from hfsim.factors import FACTOR_NAMES, table1_population
from hfsim.studies.transform import FactorSpace


def linear(u: np.ndarray, beta: float) -> np.ndarray:
    return beta - u[:, 0]


def four_branch(u: np.ndarray, k: float = 7.0) -> np.ndarray:
    x1, x2 = u[:, 0], u[:, 1]
    return np.minimum.reduce([
        3.0 + 0.1 * (x1 - x2) ** 2 - (x1 + x2) / math.sqrt(2.0),
        3.0 + 0.1 * (x1 - x2) ** 2 + (x1 + x2) / math.sqrt(2.0),
        (x1 - x2) + k / math.sqrt(2.0),
        (x2 - x1) + k / math.sqrt(2.0),
    ])


PROBLEMS = {"linear": linear, "four_branch": four_branch}


@dataclass(frozen=True)
class AnalyticFactory:
    problem: str
    fpm_m: float = 10.0
    beta: float = 3.0

    def __call__(self, scenario, aircraft, pilot, **_):
        return _AnalyticFlyer(self)


def paper_flown_by(factory):
    """The paper's campaign (Table 1) whose flights `factory` flies (its ``flyer``, by import path)."""
    return load_campaign("paper").replace(flyer=flyer_path(factory))


class _AnalyticFlyer:
    def __init__(self, spec: AnalyticFactory):
        self.spec = spec
        self.space = FactorSpace(table1_population())

    def g(self, factors_matrix: np.ndarray) -> np.ndarray:
        u = self.space.to_normal(factors_matrix)
        order = [self.space.names.index(n) for n in ("pitch_observation_error_rad", "elevator_motor_error_deg")]
        u = u[:, order + [j for j in range(u.shape[1]) if j not in order]]
        fn = PROBLEMS[self.spec.problem]
        return fn(u, self.spec.beta) if self.spec.problem == "linear" else fn(u)

    def fly(self, factors, seed):
        x = np.array([[factors[n] for n in FACTOR_NAMES]])
        fpi_m = float(self.spec.fpm_m - self.g(x)[0])
        return SimpleNamespace(status="ok", fpi_m=fpi_m, reason=None, n_actions=1, n_readings=1,
                               flight_time_s=1.0, max_abs_altitude_error_m=abs(fpi_m), nz_min_g=1.0,
                               nz_max_g=1.0, trajectory={})
