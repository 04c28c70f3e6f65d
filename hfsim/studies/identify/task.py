"""The compensatory pitch-attitude disturbance task, flown on JSBSim (task kind ``pitch_disturbance``).

The aircraft is trimmed at the scenario's point A and flown by its altitude hold for
``handover_s``; then the pilot takes the elevator with the altitude term off and theta_c the trim
pitch, and the multisine D is added to the hand after the neuromuscular dynamics (through the
aircraft interface's after-lag input, which also carries the elevator motor error). After a run-in of
``run_in_s`` the window of ``multisine.window_s`` seconds is recorded every JSBSim step: pitch,
the pilot's output U (excluding D), D and the load factor.

* a continuous pilot runs as in a flight, its outer loop off;
* the discrete pilot acts at every decision of its scan (PCT_h = 0, the altitude gains 0); its U
  is its command through the interface's neuromuscular lag, computed by the same Tustin rule;
* ``open_loop``: no pilot, the hand held at the take-over value: the plant theta/D and nz/D.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ...aircraft import AircraftSpec, load_aircraft
from ...pilot import PilotAgent
from ...pilots import is_continuous
from ...pilots.continuous import ContinuousPilot
from ...pilots.gains import effective_settings
from ...scenario import Scenario, load_scenario
from ...sim import Sim
from ...units import DEG_PER_RAD
from .estimate import LoopEstimate, Multisine, dft_at, estimate_loop, linear_fraction

__all__ = ["IdentificationFlight", "fly_identification"]


@dataclass(frozen=True)
class IdentificationFlight:
    """The recorded window of one identification flight, and its estimate."""

    time_s: np.ndarray
    pitch_deg: np.ndarray
    hand_deg: np.ndarray
    """U: the pilot's output, excluding D. [deg]"""
    disturbance_deg: np.ndarray
    nz_g: np.ndarray
    diverged: bool
    """The pitch left +-60 deg or JSBSim stopped: the loop is unstable."""
    estimate: LoopEstimate | None
    multisine: Multisine
    trim_pitch_rad: float = math.nan
    """theta_c: the trim pitch the pilot holds. [rad]"""

    def plant(self) -> tuple[np.ndarray, np.ndarray]:
        """(theta/(U + D) [deg/deg], nz/(U + D) [g/deg]) at the forcing bins."""
        w, t = self.multisine.frequencies_rad_s, self.time_s
        hand = dft_at(self.hand_deg + self.disturbance_deg, t, w)
        return dft_at(self.pitch_deg, t, w) / hand, dft_at(self.nz_g, t, w) / hand


class _Hand:
    """The plant the discrete pilot writes to: its elevator motor error is kept, D is added per step."""

    def __init__(self, sim):
        self.sim, self.motor_error_deg = sim, 0.0

    def read(self, name):
        return self.sim.read(name)

    def write(self, name, value):
        if name == "elevator_motor_error_deg":
            self.motor_error_deg = value
        else:
            self.sim.write(name, value)


def fly_identification(settings, factors, *, scenario="paper", aircraft: str | AircraftSpec = "f16",
                       multisine: Multisine | None = None, handover_s: float = 5.0, run_in_s: float = 20.0,
                       seed=None, open_loop: bool = False, sim: Sim | None = None) -> IdentificationFlight:
    """Fly the pitch disturbance task once with the pilot `settings` and `factors` (on `sim`, a
    fresh or reset executive of the aircraft, where given: the campaign task ``pitch_disturbance``)."""
    ms = multisine or Multisine()
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    spec = aircraft if isinstance(aircraft, AircraftSpec) else load_aircraft(aircraft)
    sim = sim if sim is not None else Sim(spec)
    trim = sim.trim(sc.altitude_m, sc.airspeed_mps, sc.heading_deg)
    discrete = not open_loop and not is_continuous(settings)
    if discrete:
        sim.write("neuromuscular_bandwidth_rad_s", 1.0 / settings.neuromuscular_time_constant_s)
    for name, value in (("altitude_hold_target_m", sc.altitude_m), ("altitude_hold_engaged", 1.0),
                        ("altitude_hold_pitch_trim_deg", trim.pitch_rad * DEG_PER_RAD),
                        ("autothrottle_speed_target_mps", sc.airspeed_mps),
                        ("autothrottle_throttle_trim_norm", trim.throttle_norm), ("autothrottle_engaged", 1.0)):
        sim.write(name, value)
    dt = sim.dt_s
    sim.run_steps(round(handover_s / dt))
    take_over_deg = sim.read("pilot_elevator_command_deg")
    sim.write("pilot_elevator_command_deg", take_over_deg)
    sim.write("altitude_hold_engaged", 0.0)
    sim.write("elevator_motor_error_deg", 0.0)
    t0 = sim.step_count * dt
    first = sim.step_count + round(run_in_s / dt)
    n_window = round(ms.window_s / dt)
    last = first + n_window + 1  # one sample more: the pitch and nz of step k+1 go with the hand of step k
    rec = np.full((n_window + 1, 5), np.nan)
    sines = ms.coefficients()

    def forcing(t_s: float) -> float:
        x = t_s - t0
        return sum(a * math.sin(w * x + p) for w, a, p in sines)

    read_pitch, read_nz = sim.reader("pitch_rad"), sim.reader("nz_g")

    def record(t_s, pitch_rad, hand_deg, d_deg):
        k = sim.step_count - first
        if 0 <= k <= n_window:
            rec[k] = (t_s, pitch_rad * DEG_PER_RAD, hand_deg, d_deg, read_nz())

    diverged = False
    reference = (lambda t_s: (sc.altitude_m, trim.pitch_rad))
    if open_loop or discrete:
        write = sim.writer("elevator_motor_error_deg")
        read_cmd = sim.reader("pilot_elevator_command_deg")
        if discrete:
            s = replace(settings, altitude_kp_deg_per_m=0.0, altitude_ki_deg_per_m_s=0.0)
            pilot = PilotAgent(s, {**factors, "altitude_threshold_m": 0.0}, reference, t0, take_over_deg, seed)
            hand = _Hand(sim)
            c = dt / s.neuromuscular_time_constant_s
            ca, cb = c / (2.0 + c), (2.0 - c) / (2.0 + c)
        lagged, prev_cmd = 0.0, 0.0
        next_event = math.ceil(pilot.next_event_time_s / dt - 1e-9) if discrete else math.inf
        while sim.step_count < last:
            step = sim.step_count
            while step == next_event:
                pilot.handle(pilot.next_event_time_s, hand)
                next_event = math.ceil(pilot.next_event_time_s / dt - 1e-9)
            d = forcing(step * dt)
            motor = 0.0
            if discrete:
                cmd = read_cmd() - take_over_deg
                lagged = ca * (cmd + prev_cmd) + cb * lagged
                prev_cmd, motor = cmd, hand.motor_error_deg
            write(motor + d)
            pitch = read_pitch()
            record(step * dt, pitch, lagged + motor, d)
            if not sim.run_steps(1) or not abs(pitch) * DEG_PER_RAD < 60.0:
                diverged = True
                break
    else:
        s = replace(settings, altitude_gain_deg_per_m=0.0, climb_rate_gain_deg_per_m_s=0.0,
                    altitude_gate="outer_loop")

        pilot = ContinuousPilot(effective_settings(s, factors), factors, reference, lambda t_s: 0.0, t0,
                                take_over_deg, dt, seed)
        pilot.forcing, pilot.recorder = forcing, record
        chunk = round(1.0 / dt)
        while sim.step_count < last:
            if not pilot.run_steps(sim, min(chunk, last - sim.step_count)) or not abs(read_pitch()) * DEG_PER_RAD < 60.0:
                diverged = True
                break
    # JSBSim's step k flies the hand written before it: the pitch read after it (at k+1) is the
    # first that responds. Pairing them keeps the recording's own one-step latency (5.7 deg at
    # 11.9 rad/s) out of Yp and Yc; L = -U/(U + D) does not depend on it.
    t, u, d = rec[:-1, 0], rec[:-1, 2], rec[:-1, 3]
    pitch, nz = rec[1:, 1], rec[1:, 4]
    estimate = None
    if not diverged:
        w = ms.frequencies_rad_s
        U, D, TH = dft_at(u, t, w), dft_at(d, t, w), dft_at(pitch, t, w)
        estimate = None if open_loop else estimate_loop(w, U, D, TH, linear_fraction(u, t, w))
    return IdentificationFlight(t, pitch, u, d, nz, diverged, estimate, ms, trim.pitch_rad)

