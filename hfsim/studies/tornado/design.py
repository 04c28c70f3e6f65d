"""The tornado's design: one at a time. The baseline point, then each factor alone at its low and at
its high value, the others at the baseline: 13 points, R replicates each (one with bias errors)."""

from __future__ import annotations

from dataclasses import dataclass

from ...campaign.worker import FlightSpec, RunTask
from ...factors import FACTOR_NAMES
from .config import TornadoConfig

__all__ = ["TornadoPoint", "tornado_points", "tornado_tasks", "tornado_flight", "STUDY_COLUMNS"]

STUDY_COLUMNS = {"point": "int64", "replicate": "int64"}
"""The tornado's own columns of its runs table: the point (0 the baseline, then 2i+1 and 2i+2
factor i at its low and high value, in canonical factor order) and the replicate."""


@dataclass(frozen=True)
class TornadoPoint:
    """One point of the tornado: a factor at a level (``baseline`` has factor None)."""

    factor: str | None
    level: str
    factors: dict[str, float]
    """All six factor values of the point. [see glossary]"""


def tornado_points(config: TornadoConfig) -> list[TornadoPoint]:
    """The baseline, then each factor at its low and at its high value (the others at baseline)."""
    points = [TornadoPoint(None, "baseline", dict(config.baseline))]
    for name in FACTOR_NAMES:
        values = config.values(name)
        for level in ("low", "high"):
            points.append(TornadoPoint(name, level, {**config.baseline, name: values[level]}))
    return points


def tornado_flight(config: TornadoConfig):
    """What every flight of the tornado shares (no trajectories are kept)."""
    return FlightSpec(scenario=config.scenario, aircraft=config.aircraft, pilot=config.pilot,
                      trajectories=False, flyer=config.flyer)


def tornado_tasks(config: TornadoConfig) -> list:
    """The flights of the tornado as runs: point p, replicate r is run ``p * R + r``.

    Replicate r has the seed ``SeedSequence(config.seed, spawn_key=(r,))`` at every point
    (common random numbers). Each run carries its ``point`` and ``replicate`` columns.
    """
    spec = tornado_flight(config)
    r_count = config.flights_per_point
    tasks = []
    for p, point in enumerate(tornado_points(config)):
        values = tuple(float(point.factors[n]) for n in FACTOR_NAMES)
        for r in range(r_count):
            tasks.append(RunTask(run_id=p * r_count + r, factors=values, seed_entropy=config.seed,
                                 spawn_key=(r,), spec=spec, columns=(("point", p), ("replicate", r))))
    return tasks


