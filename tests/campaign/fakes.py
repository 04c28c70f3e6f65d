"""Stand-ins for the JSBSim flight, for unit tests of code that does not need a real flight.

They are module-level, so that a campaign names them by import path (its config's ``flyer``:
``FAKE``, or :func:`hfsim.campaign.worker.flyer_path` of a factory) and worker processes import
them (``tests/`` is on pytest's ``pythonpath``, which spawned workers inherit). A fake's result is a
pure function of (factors, seed), like the real flight's.
"""

from __future__ import annotations

import os
import signal
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from hfsim.campaign.worker import load_flyer
from hfsim.schema import TRAJECTORY_COLUMNS


class FakeFlyer:
    """A 'flight' of 20 s at 10 Hz whose numbers come from the seed and the factors."""

    def __init__(self, raise_on: tuple[int, ...] = ()) -> None:
        self.raise_on = raise_on
        self.flights = 0

    def fly(self, factors: dict[str, float], seed: np.random.SeedSequence):
        run_id = seed.spawn_key[-1]
        if run_id in self.raise_on:
            raise RuntimeError(f"planted failure in run {run_id}")
        self.flights += 1
        rng = np.random.default_rng(seed)
        fpi_m = abs(factors["pitch_observation_error_rad"]) * 500 + rng.random()
        departed = fpi_m > 25.0
        t = np.arange(0.0, 20.0, 0.1)
        trajectory = {k: rng.random(t.size) for k in TRAJECTORY_COLUMNS if k != "run_id"}
        trajectory["time_s"] = t
        return SimpleNamespace(
            status="departed" if departed else "ok",
            fpi_m=fpi_m,
            reason="pitch beyond limits" if departed else None,
            n_actions=int(rng.integers(10, 100)),
            n_readings=int(rng.integers(100, 400)),
            flight_time_s=float(t[-1]),
            max_abs_altitude_error_m=fpi_m * 2,
            nz_min_g=1.0 - rng.random(),
            nz_max_g=1.0 + rng.random(),
            trajectory=trajectory,
        )


def fake_flyer(scenario, aircraft, pilot):
    return FakeFlyer()


FAKE = "campaign.fakes:fake_flyer"
"""The fake flight, by import path (a config's ``flyer``)."""
JSBSIM = "hfsim.campaign.worker:jsbsim_flyer"
"""JSBSim's flight, by import path (the `inner` of a wrapper below)."""


@dataclass(frozen=True)
class RaisingFakeFactory:
    """A fake whose flight raises for the given run ids."""

    raise_on: tuple[int, ...]

    def __call__(self, scenario, aircraft, pilot):
        return FakeFlyer(self.raise_on)


@dataclass(frozen=True)
class KillingFactory:
    """Wraps a flyer factory (`inner`, by import path); its flight SIGKILLs its own process on some runs.

    ``kill_always``: every attempt dies. ``kill_once``: only the first attempt dies (a marker
    file in `marker_dir` remembers it).
    """

    inner: str
    marker_dir: str
    kill_always: tuple[int, ...] = ()
    kill_once: tuple[int, ...] = ()

    def __call__(self, scenario, aircraft, pilot):
        return _KillingFlyer(load_flyer(self.inner)(scenario, aircraft, pilot), self)


class _KillingFlyer:
    def __init__(self, inner, spec: KillingFactory) -> None:
        self.inner, self.spec = inner, spec

    def fly(self, factors, seed):
        run_id = seed.spawn_key[-1]
        marker = Path(self.spec.marker_dir) / f"killed-{run_id}"
        if run_id in self.spec.kill_always or (run_id in self.spec.kill_once and not marker.exists()):
            marker.touch()
            os.kill(os.getpid(), signal.SIGKILL)
        return self.inner.fly(factors, seed)


@dataclass(frozen=True)
class RaisingWrapper:
    """Wraps a flyer factory (`inner`, by import path); its flight raises on the given run ids,
    otherwise flies as `inner`."""

    inner: str
    raise_on: tuple[int, ...]

    def __call__(self, scenario, aircraft, pilot):
        return _RaisingFlyer(load_flyer(self.inner)(scenario, aircraft, pilot), self.raise_on)


class _RaisingFlyer:
    def __init__(self, inner, raise_on) -> None:
        self.inner, self.raise_on = inner, raise_on

    def fly(self, factors, seed):
        if seed.spawn_key[-1] in self.raise_on:
            raise RuntimeError(f"planted failure in run {seed.spawn_key[-1]}")
        return self.inner.fly(factors, seed)
