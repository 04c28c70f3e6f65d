"""One pilot's identification: the fields of identify.json (a flight, or the discrete pilot's
analysis without one). Shared by `hfsim identify`, its ``--runs`` flyer and the paper report."""

from __future__ import annotations

import math
from pathlib import Path

__all__ = ["identify_one"]


def identify_one(cfg, settings, model, values, out: Path | None, analytic: bool, figure: bool, seed=None,
                 figure_name: str = "bode.png"):
    """One pilot's identify.json fields: `settings` of family `model` at the factor `values`, on
    `cfg`'s scenario and aircraft; with `figure`, its Bode figure as ``out/figure_name``."""
    from ...aircraft import load_aircraft
    from ...pilots.plant import plant_of
    from .analytic import describing_function_margins, scan_spectral_radius

    plant = plant_of(load_aircraft(cfg.aircraft))  # the airframe's identified plant (the F-16's by default)
    summary: dict[str, object] = {"pilot_model": model, "factors": values, "pilot_settings": settings.to_dict()}
    if model == "discrete":
        summary["scan_spectral_radius"] = scan_spectral_radius(values["dwell_time_s"], values["reaction_time_s"],
                                                               settings=settings, plant=plant)
    if analytic:
        summary.update({k: _num(v) for k, v in describing_function_margins(
            values["dwell_time_s"], values["reaction_time_s"], settings=settings, plant=plant).items()})
        summary["method"] = "analytic (scan cycle monodromy; describing function)"
    else:
        from .plots import plot_bode
        from .task import fly_identification
        from ...plots import save

        flight = fly_identification(settings, values, scenario=cfg.scenario, aircraft=cfg.aircraft, seed=seed)
        summary["diverged"] = flight.diverged
        if flight.estimate is not None:
            summary.update(flight.estimate.summary())
            if figure:
                save(plot_bode(flight.estimate, title=f"{model} pilot"), out / figure_name)
        summary["method"] = "multisine flight (80 s window after a 20 s run-in)"
    return summary


def _num(x):
    return float(x) if x is not None and math.isfinite(x) else None
