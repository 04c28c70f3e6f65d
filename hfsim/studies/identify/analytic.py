"""The discrete pilot's sampled pitch loop, exactly, without flights: ``scan_spectral_radius``.

On the identified pitch plant (hand elevator to pitch, a rational transfer function), with the
pilot's first-order neuromuscular lag, acting at every decision of the scan (the 3 attitude and
1 altimeter decisions of the paper's scan, no PCT_h gate, the altitude term off), the loop is
linear between events and each event is a linear map:

* a reading of the attitude indicator stores the pitch: ``m <- theta``;
* an action, one reaction time after its decision, sets the held command
  ``u <- (K_ptheta + K_itheta T_RT) m`` (the printed law; theta_c is the trim pitch).

One scan cycle (``5 t_d + 4 T_RT`` on the paper's scan) is then one matrix, the product of the
event maps and the flows ``expm(A dt)`` between them; its spectral radius says whether the sampled
loop grows (> 1) or decays (< 1) from one cycle to the next.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from ...pilot import PilotSettings
from ...pilots.plant import F16_PITCH_PLANT, PitchPlant
from .estimate import margins_of

__all__ = ["PitchPlant", "F16_PITCH_PLANT", "scan_spectral_radius", "scan_cycle_s"]


_DECISIONS = frozenset({"attitude", "altimeter"})


def scan_cycle_s(dwell_time_s: float, reaction_time_s: float, scan=("attitude", "altimeter", "attitude",
                                                                      "airspeed", "attitude")) -> float:
    """The length of one scan cycle acting at every decision. [s]"""
    return len(scan) * dwell_time_s + sum(1 for q in scan if q in _DECISIONS) * reaction_time_s


def scan_spectral_radius(dwell_time_s: float, reaction_time_s: float, *, settings=None,
                         plant: PitchPlant = F16_PITCH_PLANT) -> float:
    """The spectral radius of one scan cycle of the discrete pilot's sampled pitch loop."""

    s = settings or PilotSettings()
    gain = s.pitch_kp_deg_per_deg + s.pitch_ki_deg_per_deg_s * reaction_time_s
    tau_nm = s.neuromuscular_time_constant_s
    Ap, Bp, Cp = plant.state_space()
    n = Ap.shape[0]
    # z = [plant (n), lagged hand, held command u, remembered pitch m]
    N = n + 3
    A = np.zeros((N, N))
    A[:n, :n] = Ap
    A[:n, n] = Bp[:, 0]
    A[n, n] = -1.0 / tau_nm
    A[n, n + 1] = 1.0 / tau_nm
    read = np.eye(N)
    read[n + 2, :] = 0.0
    read[n + 2, :n] = Cp[0]
    act = np.eye(N)
    act[n + 1, :] = 0.0
    act[n + 1, n + 2] = gain
    # event times over one cycle; the plant's delay shifts each action's effect (not the readings)
    events, t = [], 0.0
    for indicator in s.scan_sequence:
        t += dwell_time_s
        if indicator == "attitude":
            events.append((t, 0, read))
        if indicator in _DECISIONS:
            t += reaction_time_s
            events.append((t + plant.delay_s, 1, act))
    M, now = np.eye(N), 0.0
    for when, _, event in sorted(events, key=lambda e: (e[0], e[1])):
        M = event @ expm(A * (when - now)) @ M
        now = when
    M = expm(A * (t - now)) @ M  # a delayed last action falls in the next cycle: same spectrum
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def describing_function(w_rad_s, dwell_time_s: float, reaction_time_s: float, *, settings=None,
                        plant: PitchPlant = F16_PITCH_PLANT):
    """The loop L(jw) of the discrete pilot's describing function on `plant`.

    The sampled pilot is periodic in time (one scan cycle T); its describing function is the part
    of its output at the input's own frequency: each action at a_i sets ``K theta(r_i)``, the pitch
    of the last attitude reading r_i, and holds it for h_i until the next action, so
    ``Y(jw) = (K/T) sum_i e^(-jw (a_i - r_i)) (1 - e^(-jw h_i))/(jw)``, times the first-order
    neuromuscular lag. The loop is ``L = Y Yc`` (both signs are negative: L is positive).
    """
    s = settings or PilotSettings()
    gain = s.pitch_kp_deg_per_deg + s.pitch_ki_deg_per_deg_s * reaction_time_s
    w = np.asarray(w_rad_s, dtype=float)
    actions, t, last_read = [], 0.0, None
    for indicator in s.scan_sequence:
        t += dwell_time_s
        if indicator == "attitude":
            last_read = t
        if indicator in _DECISIONS:
            t += reaction_time_s
            actions.append((t, last_read))
    cycle = t
    first_read = next(t for t, _ in actions)  # an action before any reading uses the previous cycle's
    y = np.zeros_like(w, dtype=complex)
    for i, (a, r) in enumerate(actions):
        r = r if r is not None else first_read - cycle
        nxt = actions[i + 1][0] if i + 1 < len(actions) else actions[0][0] + cycle
        y += np.exp(-1j * w * (a - r)) * (1 - np.exp(-1j * w * (nxt - a))) / (1j * w)
    y *= gain / cycle
    nm = 1.0 / (1j * w * s.neuromuscular_time_constant_s + 1.0)
    return y * nm * -plant.response(w)


def describing_function_margins(dwell_time_s: float, reaction_time_s: float, *, settings=None,
                                plant: PitchPlant = F16_PITCH_PLANT) -> dict[str, float | None]:
    """Crossover, phase margin, w_180 and gain margin of :func:`describing_function`'s loop."""
    w = np.logspace(-1.0, 1.3, 400)
    L = describing_function(w, dwell_time_s, reaction_time_s, settings=settings, plant=plant)
    return margins_of(w, L)
