"""`hfsim identify --analytic`: the discrete pilot's sampled pitch loop without flights.

The exact per-scan-cycle spectral radius and the describing function live in
:mod:`hfsim.pilots.sampled` (campaigns use the same code for their per-run
``scan_spectral_radius`` column); this module adds the describing function's margins.
"""

from __future__ import annotations

import numpy as np

from ...pilots.plant import F16_PITCH_PLANT, PitchPlant
from ...pilots.sampled import describing_function, scan_cycle_s, scan_spectral_radius

__all__ = ["PitchPlant", "F16_PITCH_PLANT", "scan_spectral_radius", "scan_cycle_s", "describing_function",
           "describing_function_margins"]


def describing_function_margins(dwell_time_s: float, reaction_time_s: float, *, settings=None,
                                plant: PitchPlant = F16_PITCH_PLANT) -> dict[str, float | None]:
    """Crossover, phase margin, w_180 and gain margin of :func:`describing_function`'s loop."""
    from .estimate import margins_of

    w = np.logspace(-1.0, 1.3, 400)
    L = describing_function(w, dwell_time_s, reaction_time_s, settings=settings, plant=plant)
    return margins_of(w, L)
