"""One run of a campaign: the function every executor maps over the design.

:func:`fly_task` takes a :class:`RunTask` (picklable: the run's factor values, its seed and the
flight's settings) and returns a :class:`RunOutcome` (its row of the runs table and its decimated
trajectory). It is pure in the sense that matters: the outcome depends on the task only, so the
same task gives the same row in any process, on any executor, in any order.

The flight itself comes from a *flyer factory*, ``factory(scenario, aircraft, pilot) -> flyer``
with ``flyer.fly(factors, seed) -> FlightResult``. The default builds ``hfsim.flight.Flyer``. A
result may carry ``columns``, a dict of the study's own columns it measured: they go into the row
(and are written where the dataset's spec declares them). A
flyer holds a JSBSim instance, which cannot be pickled, so each worker process (and thread)
builds its own and keeps it for the next runs. Tests name their own factories by import path
(:attr:`FlightSpec.flyer`, from the config's ``flyer`` key).
"""

from __future__ import annotations

import ast
import importlib
import json
import logging
import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, is_dataclass

import numpy as np

from ..aircraft import load_aircraft
from ..factors import FACTOR_NAMES
from ..errors import ConfigError, must_be
from ..flight import Flyer
from ..pilots import settings_for
from ..schema import MARGIN_COLUMNS, RUN_COLUMNS, STATUSES, STATUS_FAILED, STATUS_OK, trajectory_columns

__all__ = [
    "FlightSpec",
    "RunTask",
    "RunOutcome",
    "fly_task",
    "prepare_flyer",
    "failed_outcome",
    "jsbsim_flyer",
    "load_flyer",
    "flyer_path",
    "decimate",
]

logger = logging.getLogger(__name__)

FlyerFactory = Callable[[str, str, "Mapping[str, object] | None"], object]


def load_flyer(path: str, *, field: str = "flyer") -> FlyerFactory:
    """The flyer factory an import path names: ``"module:name"`` (a callable of the module) or
    ``"module:Name(key=value, ...)"`` (``Name`` called with those literal keywords)."""
    module, _, call = path.partition(":")
    try:
        expr = ast.parse(call, mode="eval").body
        if isinstance(expr, ast.Call):
            if expr.args or not isinstance(expr.func, ast.Name):
                raise ValueError("only keyword arguments after a plain name")
            kwargs = {k.arg: ast.literal_eval(k.value) for k in expr.keywords}
            return getattr(importlib.import_module(module), expr.func.id)(**kwargs)
        if not isinstance(expr, ast.Name):
            raise ValueError("not a name")
        return getattr(importlib.import_module(module), expr.id)
    except (ImportError, AttributeError, ValueError, SyntaxError, TypeError) as exc:
        raise must_be(field, f"an importable 'module:callable' or 'module:Callable(key=literal, ...)' ({exc})",
                      path) from None


def flyer_path(factory: FlyerFactory) -> str:
    """The import path :func:`load_flyer` reads back to `factory`: a module-level callable's
    ``"module:name"``, a module-level dataclass instance's ``"module:Name(field=value, ...)"``
    (its fields literals)."""
    kind = type(factory)
    if is_dataclass(factory) and not isinstance(factory, type):
        args = ", ".join(f"{f.name}={getattr(factory, f.name)!r}" for f in fields(factory) if f.init)
        path = f"{kind.__module__}:{kind.__qualname__}({args})"
    else:
        module, name = getattr(factory, "__module__", kind.__module__), getattr(factory, "__qualname__", "")
        path = f"{module}:{name}"
    try:
        same = load_flyer(path) == factory
    except ConfigError:
        same = False
    if not same:
        raise must_be("flyer", "a module-level callable or a dataclass instance with literal fields", factory)
    return path


def jsbsim_flyer(scenario: str, aircraft: str, pilot: Mapping[str, object] | None, *, signals=None):
    """The default flyer factory: ``hfsim.flight.Flyer`` with the campaign's pilot settings."""
    spec = load_aircraft(aircraft)
    settings = settings_for(spec, pilot, field="campaign.pilot")
    return Flyer(scenario=scenario, aircraft=spec, pilot=settings, signals=signals)


@dataclass(frozen=True)
class FlightSpec:
    """What every run of a campaign shares: the flight and what to keep of it."""

    scenario: str
    aircraft: str
    pilot: dict[str, object] | None = field(default=None, hash=False)
    trajectories: bool = True
    trajectory_rate_hz: float = 2.0
    """Rate of the stored trajectory. [Hz]"""
    signals: tuple[str, ...] | None = None
    """Signals of the stored trajectory (None: the standard ones, ``schema.TRAJECTORY_COLUMNS``)."""
    flyer: str | None = None
    """The flyer factory by import path (None: :func:`jsbsim_flyer`): ``"package.module:name"``,
    a module-level factory, or ``"package.module:Name(key=value, ...)"``, a factory built from
    literal keywords (:func:`load_flyer`). A plain string: picklable, the same in every process,
    and named in the manifest; tests and crash harnesses name a fake flight here, through the
    config's ``flyer`` key."""

    def factory(self) -> FlyerFactory:
        """The flyer factory: the one :attr:`flyer` names, else :func:`jsbsim_flyer`."""
        return jsbsim_flyer if self.flyer is None else load_flyer(self.flyer)

    @property
    def fake(self) -> bool:
        """True where the flight is not JSBSim's (a test's flyer)."""
        return self.flyer is not None

    def to_dict(self) -> dict[str, object]:
        """Plain data for the manifest (the flyer factory by name)."""
        return {
            "scenario": str(self.scenario),
            "aircraft": str(self.aircraft),
            "pilot": self.pilot,
            "trajectories": self.trajectories,
            "trajectory_rate_hz": self.trajectory_rate_hz,
            "signals": None if self.signals is None else list(self.signals),
            "flyer": self.flyer,
        }

    def cache_key(self) -> tuple:
        pilot = None if self.pilot is None else json.dumps(self.pilot, sort_keys=True, default=str)
        return (self.flyer, self.scenario, self.aircraft, pilot, self.signals)


@dataclass(frozen=True)
class RunTask:
    """One run to fly: its index, factor values, seed, study columns and the flight settings."""

    run_id: int
    factors: tuple[float, ...]
    """Factor values in ``FACTOR_NAMES`` order. [see glossary]"""
    seed_entropy: int
    """The study's master seed (the entropy of the run's SeedSequence)."""
    spawn_key: tuple[int, ...]
    spec: FlightSpec
    attempt: int = 1
    columns: tuple[tuple[str, object], ...] = ()
    """The study's own columns of this run's row (``(("round", 3),)``), copied into the row."""
    tag: int = 0
    """Which of several datasets flown at once the run belongs to (not written)."""

    def seed(self) -> np.random.SeedSequence:
        return np.random.SeedSequence(self.seed_entropy, spawn_key=self.spawn_key)

    def factor_dict(self) -> dict[str, float]:
        return dict(zip(FACTOR_NAMES, self.factors))


@dataclass(frozen=True)
class RunOutcome:
    """A flown run: its row (every ``RUN_COLUMNS`` key) and its decimated trajectory or None."""

    row: dict[str, object]
    trajectory: dict[str, np.ndarray] | None = None
    tag: int = 0
    """The task's tag: which dataset the outcome goes to."""

    @property
    def run_id(self) -> int:
        return int(self.row["run_id"])

    @property
    def status(self) -> str:
        return str(self.row["status"])


def _base_row(task: RunTask) -> dict[str, object]:
    row: dict[str, object] = dict.fromkeys(RUN_COLUMNS)
    row["run_id"] = int(task.run_id)
    row.update(task.factor_dict())
    row["seed_entropy"] = str(task.seed_entropy)
    row["seed_spawn_key"] = int(task.spawn_key[-1])
    row["attempt"] = int(task.attempt)
    row.update(task.columns)
    return row


def failed_outcome(task: RunTask, message: str, wall_time_s: float | None = None) -> RunOutcome:
    """The outcome of a run that could not be flown: status ``failed`` with its message."""
    row = _base_row(task)
    row.update(status=STATUS_FAILED, error=message, wall_time_s=wall_time_s)
    return RunOutcome(row, tag=task.tag)


def decimate(trajectory: Mapping[str, np.ndarray], rate_hz: float) -> dict[str, np.ndarray]:
    """Keep the first sample at or after each multiple of ``1/rate_hz`` (and the last sample).

    A rate at or above the trajectory's own keeps every sample. [Hz]
    """
    t = np.asarray(trajectory["time_s"], dtype=float)
    if t.size == 0:
        return {k: np.asarray(v) for k, v in trajectory.items()}
    period = 1.0 / rate_hz
    grid = t[0] + period * np.arange(math.floor((t[-1] - t[0]) / period + 1e-9) + 1)
    idx = np.searchsorted(t, grid - 1e-9 * period)
    idx = np.unique(np.append(idx[idx < t.size], t.size - 1))
    return {k: np.asarray(v)[idx] for k, v in trajectory.items()}


_local = threading.local()


def _flyer(spec: FlightSpec):
    cache = getattr(_local, "flyers", None)
    if cache is None:
        cache = _local.flyers = {}
    key = spec.cache_key()
    flyer = cache.get(key)
    if flyer is None:
        factory = spec.factory()
        extra = {} if spec.signals is None else {"signals": spec.signals}
        flyer = cache[key] = factory(spec.scenario, spec.aircraft, spec.pilot, **extra)
    return flyer


def prepare_flyer(spec: FlightSpec) -> None:
    """Build (and keep) the flyer of `spec` in this process now; a failure waits for a run."""
    try:
        _flyer(spec)
    except Exception:  # the first run of this spec raises it again and records it as failed
        logger.debug("preparing the flyer failed", exc_info=True)
        _forget_flyer(spec)


def _forget_flyer(spec: FlightSpec) -> None:
    getattr(_local, "flyers", {}).pop(spec.cache_key(), None)


def _optional_float(x) -> float | None:
    return None if x is None else float(x)


def fly_task(task: RunTask) -> RunOutcome:
    """Fly one run. An exception in the flight is a ``failed`` outcome, never a raise."""
    start = time.perf_counter()
    try:
        flyer = _flyer(task.spec)
        start = time.perf_counter()
        result = flyer.fly(task.factor_dict(), task.seed())
        wall_time_s = time.perf_counter() - start
        row = _base_row(task)
        status = str(result.status)
        if status not in STATUSES or status == STATUS_FAILED:
            raise ValueError(f"flight returned status {status!r}")
        row.update(
            fpi_m=float(result.fpi_m),
            status=status,
            error=None if status == STATUS_OK else (result.reason or status),
            n_actions=int(result.n_actions),
            n_readings=int(result.n_readings),
            flight_time_s=float(result.flight_time_s),
            max_abs_altitude_error_m=float(result.max_abs_altitude_error_m),
            nz_min_g=float(getattr(result, "nz_min_g", math.nan)),
            nz_max_g=float(getattr(result, "nz_max_g", math.nan)),
            **{name: _optional_float(getattr(result, name, None)) for name in MARGIN_COLUMNS},
            wall_time_s=wall_time_s,
            scan_spectral_radius=_optional_float(getattr(result, "scan_spectral_radius", None)),
        )
        row.update({name: float(value) for name, value in getattr(result, "metrics", {}).items()})
        # a study's flyer may measure its own columns (hfsim identify --runs): kept where declared
        row.update({k: v for k, v in (getattr(result, "columns", None) or {}).items() if k not in RUN_COLUMNS})
        trajectory = None
        if task.spec.trajectories:
            kept = {k: result.trajectory[k] for k in trajectory_columns(task.spec.signals) if k != "run_id"}
            trajectory = decimate(kept, task.spec.trajectory_rate_hz)
        return RunOutcome(row, trajectory, tag=task.tag)
    except Exception as exc:  # a broken flight is data: the campaign goes on
        logger.debug("run %d failed", task.run_id, exc_info=True)
        _forget_flyer(task.spec)  # do not reuse a simulation left in an unknown state
        message = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
        return failed_outcome(task, message, time.perf_counter() - start)
