"""`hfsim identify --runs N` on an executor: one identification is one run of a dataset.

The flyer factories here (named by import path in the :class:`~hfsim.campaign.worker.FlightSpec`,
so every worker builds the same one) fly the pitch disturbance task of :mod:`.task` (or, with
``analytic``, compute the discrete pilot's scan analysis) for a run's factors and seed, and return
the identify.json fields as the run's own columns (``result.columns``, which
:func:`hfsim.campaign.worker.fly_task` copies into the row where the dataset declares them). A
diverged loop is a ``departed`` run.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

from .estimate import SUMMARY_FIELDS

__all__ = ["COLUMNS", "FLYER", "ANALYTIC_FLYER", "identification_flyer", "analytic_identification_flyer"]

COLUMNS = {name: "float64" for name in SUMMARY_FIELDS}
"""The identification's columns of the dataset's runs table (besides ``scan_spectral_radius``)."""
FLYER = "hfsim.studies.identify.flyer:identification_flyer"
ANALYTIC_FLYER = "hfsim.studies.identify.flyer:analytic_identification_flyer"


class IdentificationFlyer:
    """Identifies one pilot per ``fly(factors, seed)``: the family of `pilot`, on `scenario`/`aircraft`."""

    def __init__(self, scenario: str, aircraft: str, pilot, analytic: bool):
        from ...aircraft import load_aircraft
        from ...pilots import settings_for

        self.where = SimpleNamespace(scenario=scenario, aircraft=aircraft)
        self.settings = settings_for(load_aircraft(aircraft), pilot, field="pilot")  # the airframe's gains
        self.model = getattr(self.settings, "model", "discrete")
        self.analytic = analytic

    def fly(self, factors, seed=None):
        from .one import identify_one

        summary = identify_one(self.where, self.settings, self.model, dict(factors), None, self.analytic,
                               figure=False, seed=seed)
        diverged = bool(summary.get("diverged", False))
        columns = {name: _number(summary.get(name)) for name in COLUMNS}
        return SimpleNamespace(
            status="departed" if diverged else "ok",
            reason="the pitch loop diverged (|pitch| > 60 deg)" if diverged else None,
            fpi_m=math.nan, n_actions=0, n_readings=0, flight_time_s=0.0 if self.analytic else 105.0,
            max_abs_altitude_error_m=math.nan, nz_min_g=math.nan, nz_max_g=math.nan, trajectory={},
            scan_spectral_radius=summary.get("scan_spectral_radius"), columns=columns)


def _number(x) -> float:
    return float(x) if x is not None and math.isfinite(x) else math.nan


def identification_flyer(scenario, aircraft, pilot):
    return IdentificationFlyer(scenario, aircraft, pilot, analytic=False)


def analytic_identification_flyer(scenario, aircraft, pilot):
    return IdentificationFlyer(scenario, aircraft, pilot, analytic=True)
