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

from functools import lru_cache

import numpy as np

from .plant import F16_PITCH_PLANT, PitchPlant

__all__ = ["scan_spectral_radius", "scan_cycle_s", "describing_function", "run_scan_spectral_radius"]


_DECISIONS = frozenset({"attitude", "altimeter"})


def scan_cycle_s(dwell_time_s: float, reaction_time_s: float, scan=("attitude", "altimeter", "attitude",
                                                                      "airspeed", "attitude")) -> float:
    """The length of one scan cycle acting at every decision. [s]"""
    return len(scan) * dwell_time_s + sum(1 for q in scan if q in _DECISIONS) * reaction_time_s


def _events(dwell_time_s: float, reaction_time_s: float, scan, delay_s: float):
    """One cycle's events, in order: (time [s], 0 a reading of the attitude indicator or 1 an
    action), and the cycle's length. The plant's delay shifts each action's effect, not the
    readings."""
    events, t = [], 0.0
    for indicator in scan:
        t += dwell_time_s
        if indicator == "attitude":
            events.append((t, 0))
        if indicator in _DECISIONS:
            t += reaction_time_s
            events.append((t + delay_s, 1))
    return sorted(events), t


def scan_spectral_radius(dwell_time_s: float, reaction_time_s: float, *, settings=None,
                         plant: PitchPlant = F16_PITCH_PLANT) -> float:
    """The spectral radius of one scan cycle of the discrete pilot's sampled pitch loop.

    Computed in the modal form of the lagged plant ``u -> theta``, ``sum_i r_i/(s - q_i)`` (its
    poles q are the plant's and the lag's ``-1/tau_NS``, known in closed form): between events
    each mode flows exactly, ``x_i <- e^(q_i dt) x_i + (e^(q_i dt) - 1)/q_i u``, so the cycle's
    matrix needs no matrix exponential and no matrix product (element-wise arithmetic only: the
    same bits at any BLAS thread count; about 30 times faster than ``expm``). Where two poles
    nearly coincide (a lag of 1/5.23 s), the state-space form with ``expm`` is used instead.
    """
    from ..pilot import PilotSettings

    s = settings or PilotSettings()
    tau_nm = s.neuromuscular_time_constant_s
    q = np.array([*plant.poles, -1.0 / tau_nm], dtype=complex)
    gap = np.abs(q[:, None] - q[None, :])
    np.fill_diagonal(gap, np.inf)
    if np.min(gap) < 1e-3 * max(1.0, float(np.max(np.abs(q)))):
        return _radius_by_expm(dwell_time_s, reaction_time_s, s, plant)
    gain = s.pitch_kp_deg_per_deg + s.pitch_ki_deg_per_deg_s * reaction_time_s
    zeros = np.array(plant.zeros, dtype=complex)
    r = np.array([plant.gain / tau_nm * np.prod(qi - zeros) / np.prod(np.delete(qi - q, i))
                  for i, qi in enumerate(q)])
    n = q.size
    # z = [modes (n), held command u, remembered pitch m]; M's columns are the images of z's basis
    M = np.eye(n + 2, dtype=complex)
    events, cycle = _events(dwell_time_s, reaction_time_s, s.scan_sequence, plant.delay_s)
    now = 0.0
    for when, kind in (*events, (cycle, None)):
        dt = when - now
        e = np.exp(q * dt)
        phi = np.where(q == 0, dt, (e - 1.0) / np.where(q == 0, 1.0, q))
        M[:n] = e[:, None] * M[:n] + phi[:, None] * M[n]
        if kind == 0:
            M[n + 1] = np.sum(r[:, None] * M[:n], axis=0)
        elif kind == 1:
            M[n] = gain * M[n + 1]
        now = when
    # a delayed last action falls in the next cycle (the flow back to `cycle`): the same spectrum
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def _radius_by_expm(dwell_time_s: float, reaction_time_s: float, s, plant: PitchPlant) -> float:
    """:func:`scan_spectral_radius` by matrix exponentials of a state-space form (the check of
    the modal form, and its fallback where two of the loop's poles nearly coincide)."""
    from scipy.linalg import expm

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
    from ..pilot import PilotSettings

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


@lru_cache(maxsize=4096)
def _cached_radius(dwell_time_s: float, reaction_time_s: float, settings, plant: PitchPlant) -> float:
    return scan_spectral_radius(dwell_time_s, reaction_time_s, settings=settings, plant=plant)


def run_scan_spectral_radius(settings, factors, plant: PitchPlant | None) -> float | None:
    """The per-run ``scan_spectral_radius`` of a campaign's row, or None where it does not apply.

    The same code as ``hfsim identify --analytic`` (:func:`scan_spectral_radius`), on the
    run's t_d and T_RT, the discrete pilot's gains and scan, and the airframe's identified pitch
    plant. None for a continuous pilot, for ``law = "integral"`` (the map above is the printed
    law's), and where no plant is identified (`plant` None). Cached per (t_d, T_RT, settings,
    plant): designs that repeat a pilot's timing (tornado, OAT) compute it once.
    """
    if getattr(settings, "model", "discrete") != "discrete" or plant is None or settings.law != "as_printed":
        return None
    return _cached_radius(float(factors["dwell_time_s"]), float(factors["reaction_time_s"]), settings, plant)
