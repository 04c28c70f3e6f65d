"""`hfsim aircraft check`: trim an airframe at its scenario's point, fly open-loop elevator steps and
the open-loop pitch disturbance task, and estimate its pitch response.

How each number is estimated (docs/guide/aircraft.md says the same):

* ``trimmed``, ``trim_elevator_deg``, ``trim_pitch_rad``: JSBSim's trim at the scenario's A, in the
  aircraft file's ``[trim] mode``;
* ``short_period_frequency_rad_s`` and ``short_period_damping_ratio``: after the altitude hold has
  flown 5 s, the hand is held and a step of ``step_deg`` is added to it (through the interface's
  after-lag input), nose up and nose down in two flights; the angle of attack over the first
  ``fit_window_s`` seconds is fitted by least squares with ``K w^2/(s^2 + 2 zeta w s + w^2)``
  plus a straight line (the start of the phugoid); the two flights' estimates are averaged;
* ``pitch_bandwidth_rad_s``: the plant theta/delta_hand = Theta/(U + D) at the bins of the pitch
  disturbance task's multisine (hfsim identify's 10, with two more at 19.7 and 31.5 rad/s, at a
  third of its amplitudes), flown by a *holding pilot* that keeps the aircraft near its trim
  (crossover, K = 1 deg/deg, tau = 0.2 s, no errors: closed loop, D is the instrument, so the
  phugoid and the drift of a held hand stay out of the bins; hand held where that loop
  diverges), phase unwrapped and interpolated
  linearly in log w: the lower of the frequency where its phase is -135 deg and the frequency
  where its gain is 6 dB above the gain at the -180 deg frequency (the bandwidth criterion;
  where the phase stays above -180 deg over the bins, the phase bandwidth alone);
* ``nz_per_hand_g_per_deg``: the mean real part of nz/delta_hand at the bins below 1 rad/s;
* ``pitch_plant``: ``gain (s - z) e^(-delay s)/(s (s^2 + a s + b))`` fitted to theta/delta_hand at the bins
  from 0.5 to 12.5 rad/s (the pilot's band; log magnitude and phase), the form of the aircraft file's ``[pitch_plant]``
  that ``gain_rule = "phase_margin"`` uses.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...aircraft import AircraftSpec, load_aircraft, tuning_warnings
from ...errors import TrimError
from ...scenario import Scenario, load_scenario
from ...units import DEG_PER_RAD
from ..identify.estimate import PRIMES, Multisine

__all__ = ["StepResponse", "fly_step", "fit_short_period", "pitch_bandwidth", "fit_pitch_plant",
           "elevator_warning", "check_aircraft"]

log = logging.getLogger(__name__)

CHECK_MULTISINE = Multisine(harmonics=(*PRIMES, 251, 401), amplitude_scale_deg=0.1)
"""The pitch disturbance task's multisine with two more primes (19.7 and 31.5 rad/s), so that the
bandwidth criterion's -135 deg and -180 deg are inside the bins on a stiff airframe too."""

HOLDING_GAIN_DEG_PER_DEG = 1.0
"""The holding pilot's K: crossover, no errors, tau = 0.2 s, H_nm at its defaults."""
HOLDING_FACTORS = {"dwell_time_s": 0.2, "pitch_observation_error_rad": 0.0, "altitude_observation_error_m": 0.0,
                   "altitude_threshold_m": 0.0, "reaction_time_s": 0.2, "elevator_motor_error_deg": 0.0}


def _holding_pilot():
    from ...pilots import settings_from_mapping

    return settings_from_mapping({"model": "crossover", "pitch_gain_deg_per_deg": HOLDING_GAIN_DEG_PER_DEG})




@dataclass(frozen=True)
class StepResponse:
    """One open-loop elevator step, from `lead_s` before the step on. [s, deg, deg/s, g]"""

    step_deg: float
    time_s: np.ndarray
    alpha_deg: np.ndarray
    pitch_deg: np.ndarray
    pitch_rate_deg_s: np.ndarray
    nz_g: np.ndarray
    elevator_deg: np.ndarray


def engage_autopilots(sim, sc: Scenario, trim) -> None:
    """The altitude hold and autothrottle as a flight engages them at A."""
    for name, value in (("altitude_hold_target_m", sc.altitude_m), ("altitude_hold_engaged", 1.0),
                        ("altitude_hold_pitch_trim_deg", trim.pitch_rad * DEG_PER_RAD),
                        ("autothrottle_speed_target_mps", sc.airspeed_mps),
                        ("autothrottle_throttle_trim_norm", trim.throttle_norm), ("autothrottle_engaged", 1.0)):
        sim.write(name, value)


def fly_step(spec: AircraftSpec, sc: Scenario, step_deg: float, *, duration_s: float = 10.0,
             hold_s: float = 5.0, lead_s: float = 1.0, tunables=None) -> StepResponse:
    """Trim, fly the altitude hold for `hold_s`, hold the hand, and add `step_deg` to it `lead_s`
    later; record every JSBSim step from the hand-over to `duration_s` after the step."""
    from ...sim import Sim

    sim = Sim(spec, tunables)
    trim = sim.trim(sc.altitude_m, sc.airspeed_mps, sc.heading_deg)
    engage_autopilots(sim, sc, trim)
    dt = sim.dt_s
    sim.run_steps(round(hold_s / dt))
    sim.write("pilot_elevator_command_deg", sim.read("pilot_elevator_command_deg"))
    sim.write("altitude_hold_engaged", 0.0)
    sim.write("elevator_motor_error_deg", 0.0)
    n_lead, n = round(lead_s / dt), round((lead_s + duration_s) / dt)
    names = ("alpha_rad", "pitch_rad", "pitch_rate_rad_s", "nz_g", "elevator_deg")
    readers = [sim.reader(name) for name in names]
    rec = np.full((n, len(names)), np.nan)
    for k in range(n):
        if k == n_lead:
            sim.write("elevator_motor_error_deg", step_deg)
        rec[k] = [read() for read in readers]
        if not sim.run_steps(1):
            break
    t = (np.arange(n) - n_lead) * dt
    to_deg = np.array([DEG_PER_RAD, DEG_PER_RAD, DEG_PER_RAD, 1.0, 1.0])
    rec = rec * to_deg
    return StepResponse(step_deg, t, *(rec[:, i] for i in range(len(names))))


def _second_order_step(t: np.ndarray, w: float, zeta: float) -> np.ndarray:
    """The unit step response of w^2/(s^2 + 2 zeta w s + w^2) at t >= 0."""
    t = np.maximum(t, 0.0)
    if abs(zeta - 1.0) < 1e-6:
        return 1.0 - np.exp(-w * t) * (1.0 + w * t)
    if zeta < 1.0:
        wd = w * math.sqrt(1.0 - zeta * zeta)
        return 1.0 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t))
    r = w * math.sqrt(zeta * zeta - 1.0)
    p1, p2 = -zeta * w + r, -zeta * w - r
    return 1.0 + (p2 * np.exp(p1 * t) - p1 * np.exp(p2 * t)) / (p1 - p2)


def fit_short_period(step: StepResponse, fit_window_s: float = 4.0) -> tuple[float, float]:
    """(w_sp [rad/s], zeta_sp [-]) of a step's angle of attack (see the module's docstring)."""
    from scipy.optimize import least_squares

    before = step.time_s < 0.0
    use = (step.time_s >= 0.0) & (step.time_s <= fit_window_s) & np.isfinite(step.alpha_deg)
    t, y = step.time_s[use], step.alpha_deg[use] - np.nanmean(step.alpha_deg[before])
    if t.size < 10:
        return math.nan, math.nan

    def residual(p):
        gain, logw, logz, slope = p
        return gain * _second_order_step(t, math.exp(logw), math.exp(logz)) + slope * t - y

    best = None
    for w0 in (1.0, 3.0, 8.0):
        for z0 in (0.3, 0.7, 1.5):
            r = least_squares(residual, [y[-1], math.log(w0), math.log(z0), 0.0],
                              bounds=([-np.inf, math.log(0.2), math.log(0.03), -np.inf],
                                      [np.inf, math.log(40.0), math.log(5.0), np.inf]))
            if best is None or r.cost < best.cost:
                best = r
    return float(math.exp(best.x[1])), float(math.exp(best.x[2]))


def _crossing(logw: np.ndarray, y: np.ndarray, level: float) -> float | None:
    """The first log-w where y reaches `level`, linearly interpolated between bins."""
    for i in range(len(y) - 1):
        if (y[i] - level) * (y[i + 1] - level) <= 0.0 and y[i] != y[i + 1]:
            return float(logw[i] + (level - y[i]) * (logw[i + 1] - logw[i]) / (y[i + 1] - y[i]))
    return None


def pitch_bandwidth(w: np.ndarray, plant: np.ndarray) -> dict[str, float | None]:
    """The bandwidth criterion on theta/delta_hand at the bins `w` (see the module's docstring). [rad/s]"""
    from ..identify.estimate import unwrap_deg

    H = -np.asarray(plant)  # a positive hand is nose down: -theta/delta is the attitude response
    logw = np.log(w)
    phase = unwrap_deg(H, w)
    phase -= 360.0 * np.round((phase[0] + 90.0) / 360.0)
    gain_db = 20.0 * np.log10(np.abs(H))
    at_135 = _crossing(logw, phase, -135.0)
    at_180 = _crossing(logw, phase, -180.0)
    gain_bw = None
    if at_180 is not None:
        gain_bw = _crossing(logw, gain_db, float(np.interp(at_180, logw, gain_db)) + 6.0)
    found = [math.exp(x) for x in (at_135, gain_bw) if x is not None]

    def rad_s(x):
        return math.exp(x) if x is not None else None

    return {"pitch_bandwidth_rad_s": min(found) if found else None, "phase_bandwidth_rad_s": rad_s(at_135),
            "gain_bandwidth_rad_s": rad_s(gain_bw), "phase_crossover_rad_s": rad_s(at_180)}


def fit_pitch_plant(w: np.ndarray, plant: np.ndarray, w_min_rad_s: float = 0.5,
                    w_max_rad_s: float = 12.5) -> dict[str, object]:
    """``gain (s - z) e^(-delay s)/(s (s^2 + a s + b))`` fitted to theta/delta_hand (see the module's docstring),
    in the aircraft file's ``[pitch_plant]`` form (real poles as numbers, a complex pair as
    ``[re, im]``), with the fit's worst errors over the fitted bins."""
    from scipy.optimize import least_squares

    use = (w >= w_min_rad_s) & (w <= w_max_rad_s)
    ww, H = w[use], np.asarray(plant)[use]

    def model(p, s):
        gain, z, a, b, delay = p
        return gain * (s + z) / (s * (s * s + a * s + b)) * np.exp(-delay * s)

    def residual(p):
        e = np.log(model(p, 1j * ww) / H)
        return np.concatenate([e.real, np.angle(np.exp(1j * e.imag))])

    best = None
    for a0, b0 in ((5.0, 20.0), (2.0, 4.0), (10.0, 60.0), (1.0, 1.0)):
        g0 = float(np.real(H[0] * (1j * ww[0]) * b0))
        r = least_squares(residual, [g0, 1.0, a0, b0, 0.01],
                          bounds=([-np.inf, 0.01, 0.01, 0.01, 0.0], [np.inf, 50, 100, 2000, 0.3]))
        if best is None or r.cost < best.cost:
            best = r
    gain, z, a, b, delay = best.x
    roots = np.roots([1.0, a, b])
    if abs(roots[0].imag) > 1e-9:
        pair = roots[0] if roots[0].imag > 0 else roots[1]
        poles: list = [0.0, [float(pair.real), float(abs(pair.imag))]]
    else:
        poles = [0.0, *sorted(float(r.real) for r in roots)]
    e = np.log(model(best.x, 1j * ww) / H)
    return {"gain": float(gain), "zeros": [float(-z)], "poles": poles, "delay_s": float(delay),
            "fit_max_error_db": float(np.max(np.abs(e.real)) * 20.0 / math.log(10.0)),
            "fit_max_error_deg": float(np.max(np.abs(np.degrees(np.angle(np.exp(1j * e.imag))))))}


def elevator_warning(spec: AircraftSpec, trim_elevator_deg: float) -> str | None:
    """A warning where the trim uses more than ``[trim] elevator_warning_fraction`` of the travel."""
    low, high = spec.elevator_range_deg
    used = trim_elevator_deg / (high if trim_elevator_deg >= 0 else low)
    if used > spec.elevator_warning_fraction:
        return (f"aircraft {spec.name!r}: the trim uses {100 * used:.0f} % of the elevator's travel "
                f"({trim_elevator_deg:.1f} deg of [{low:g}, {high:g}] deg, elevator_range_deg): little is left to fly")
    return None


def check_aircraft(aircraft: str | Path | AircraftSpec, scenario: str | Path | None = None, *,
                   step_deg: float = 1.0, tunables=None) -> tuple[dict[str, object], list[StepResponse]]:
    """The numbers of ``aircraft_check.json`` and the step responses of its figure."""
    from ...sim import Sim
    from ..identify.task import fly_identification

    spec = aircraft if isinstance(aircraft, AircraftSpec) else load_aircraft(aircraft)
    scenario = scenario or spec.default_scenario
    sc = load_scenario(scenario)
    warnings = tuning_warnings(spec, sc)
    out: dict[str, object] = {"aircraft": spec.name, "jsbsim_model": spec.jsbsim_model, "scenario": sc.name,
                              "trim_altitude_m": sc.altitude_m, "trim_airspeed_mps": sc.airspeed_mps,
                              "tuned_for": dict(spec.tuned_for), "systems": dict(spec.system_sources)}
    try:
        trim = Sim(spec, tunables).trim(sc.altitude_m, sc.airspeed_mps, sc.heading_deg)
    except TrimError as exc:
        out.update(trimmed=False, warnings=[*warnings, str(exc)])
        return out, []
    out.update(trimmed=True, trim_elevator_deg=trim.elevator_deg, trim_pitch_rad=trim.pitch_rad,
               trim_alpha_rad=trim.alpha_rad, trim_throttle_norm=trim.throttle_norm)
    elevator = elevator_warning(spec, trim.elevator_deg)
    if elevator:
        warnings.append(elevator)
    steps = [fly_step(spec, sc, -step_deg, tunables=tunables), fly_step(spec, sc, step_deg, tunables=tunables)]
    fits = [fit_short_period(s) for s in steps]
    out["step_deg"] = step_deg
    out["short_period_frequency_rad_s"] = float(np.mean([f[0] for f in fits]))
    out["short_period_damping_ratio"] = float(np.mean([f[1] for f in fits]))
    if tunables is None:
        flight = fly_identification(_holding_pilot(), HOLDING_FACTORS, scenario=scenario, aircraft=spec,
                                    multisine=CHECK_MULTISINE)
        out["plant_identified_with"] = "holding pilot"
        if flight.diverged:  # the holding pilot destabilises this airframe: hand held instead
            flight = fly_identification(None, {}, scenario=scenario, aircraft=spec, open_loop=True,
                                        multisine=CHECK_MULTISINE)
            out["plant_identified_with"] = "hand held"
            warnings.append(f"aircraft {spec.name!r}: the holding pilot's loop diverged; the plant was identified "
                            "open loop (hand held), where drift and the phugoid blur the low-frequency bins")
        w = flight.multisine.frequencies_rad_s
        pitch, nz = flight.plant()
        out.update(pitch_bandwidth(w, pitch))
        out["nz_per_hand_g_per_deg"] = float(np.mean(nz[w < 1.0].real))
        out["pitch_plant"] = fit_pitch_plant(w, pitch)
        out["plant_bins"] = {"frequency_rad_s": w.tolist(), "gain_db": (20 * np.log10(np.abs(pitch))).tolist(),
                             "phase_deg": np.degrees(np.angle(-pitch)).tolist()}
    out["warnings"] = warnings
    return out, steps
