"""One flight from A to D: :class:`Flyer` and :func:`fly`.

The flight loop steps JSBSim in runs of plain ``run()`` calls between the moments Python has
something to do: the hand-over at B, each pilot event (the end of a dwell, the end of a reaction
time) and each sample of the trajectory (``fpi_sample_rate_hz``). Pilot events keep their exact
times on the pilot's clock; the aircraft is read at the first JSBSim step at or after them.

A departure (a non-finite state, |pitch| or |roll| past the envelope, alpha out of the
aerodynamic tables, the normal load factor past the airframe's structural limits, altitude below
the floor, JSBSim stopping) ends the flight with status ``departed``: it is an outcome, never an
exception. The load factor's extremes are tracked every JSBSim step by the aircraft's
``hfsim_load_factor`` system, from B on, so a peak between two samples is not missed; the flight
records them as ``nz_min_g`` and ``nz_max_g``.

The other extremes that define a departure (``alpha_min_rad``, ``alpha_max_rad``,
``max_abs_pitch_rad``, ``max_abs_roll_rad``, ``airspeed_min_mps``, ``altitude_min_m``) are taken
at the samples where the envelope is checked, from A to the end of the flight (the departing
sample included): they see exactly what the departure test sees and add no per-step cost. The
margin score of :mod:`hfsim.analysis.margin` is built from them.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from . import package_versions
from .aircraft import AircraftSpec, ComposedModel, compose, input_files, load_aircraft
from .errors import check_number, unknown_name
from .factors import validate_factor_values
from .performance import flight_performance_index
from .pilot import PilotEvent, PilotSettings
from .pilots import is_continuous, make_agent, settings_for
from .pilots.plant import identified_pitch_plant
from .pilots.sampled import run_scan_spectral_radius
from .resources import resolve
from .scenario import Scenario, load_scenario
from .schema import MARGIN_COLUMNS, STATUS_DEPARTED, STATUS_OK
from .seeds import child_state
from .sim import Sim, TrimPoint
from .studies.identify.estimate import Multisine
from .studies.identify.task import fly_identification
from .tasks import compute_metrics
from .units import DEG_PER_RAD

__all__ = ["FlightResult", "Flyer", "fly", "flight_inputs", "TRAJECTORY_SIGNALS"]

TRAJECTORY_SIGNALS = (
    "altitude_m", "pitch_rad", "elevator_deg", "pilot_elevator_command_deg",
    "throttle_norm", "airspeed_mps",
)
"""Signals sampled into the trajectory, besides time_s and reference_altitude_m."""


@dataclass(frozen=True)
class FlightResult:
    """The outcome of one flight."""

    status: str
    """``ok`` or ``departed``."""
    reason: str | None
    """Why the flight departed (None when ok)."""
    fpi_m: float
    """Flight performance index from B to D (NaN when departed). [m]"""
    max_abs_altitude_error_m: float
    """Largest |altitude - reference| from B to the end of the flight. [m]"""
    nz_min_g: float
    """Smallest normal load factor from B to the end of the flight (+1 level, positive up). [g]"""
    nz_max_g: float
    """Largest normal load factor from B to the end of the flight. [g]"""
    flight_time_s: float
    """Simulated time flown. [s]"""
    n_readings: int
    n_actions: int
    factors: Mapping[str, float]
    trim: TrimPoint
    trajectory: Mapping[str, np.ndarray]
    """time_s, reference_altitude_m and the flight's signals (default TRAJECTORY_SIGNALS),
    sampled at fpi_sample_rate_hz."""
    events: tuple[PilotEvent, ...] = field(repr=False)
    wall_time_s: float = 0.0
    metrics: Mapping[str, float] = field(default_factory=dict)
    """The scenario's extra per-run metrics (``[metrics]``), by column name."""
    scan_spectral_radius: float | None = None
    """The discrete pilot's per-scan-cycle spectral radius at this run's t_d and T_RT, computed
    without flying (:func:`hfsim.pilots.sampled.run_scan_spectral_radius`); None where it does
    not apply (a continuous pilot, ``law = "integral"``, an airframe with no identified plant)."""
    alpha_min_rad: float = math.nan
    """Smallest angle of attack at the envelope's samples (A to the end, finite values). [rad]"""
    alpha_max_rad: float = math.nan
    """Largest angle of attack at the envelope's samples. [rad]"""
    max_abs_pitch_rad: float = math.nan
    """Largest |pitch| at the envelope's samples. [rad]"""
    max_abs_roll_rad: float = math.nan
    """Largest |roll| at the envelope's samples. [rad]"""
    airspeed_min_mps: float = math.nan
    """Smallest true airspeed at the envelope's samples. [m/s]"""
    altitude_min_m: float = math.nan
    """Lowest altitude at the envelope's samples. [m]"""

    def trajectory_frame(self):
        return pd.DataFrame(dict(self.trajectory))

    def events_frame(self):
        return pd.DataFrame(list(self.events), columns=list(PilotEvent._fields))


GROUND_CONTACT_HEIGHT_M = 5.0
"""On an approach, the altitude floor is this far above the terrain (the threshold's elevation):
the aircraft's reference point is within it when its wheels are on the ground (the gear holds
it 2-4 m up, so a flight into the ground short of the threshold would otherwise end "ok"). [m]"""


def _departure(state: Mapping[str, float], envelope: Mapping[str, float]) -> str | None:
    for name, value in state.items():
        if not math.isfinite(value):
            return f"{name} is not finite"
    pitch_deg = abs(state["pitch_rad"]) * DEG_PER_RAD
    if pitch_deg > envelope["max_abs_pitch_deg"]:
        return f"|pitch| {pitch_deg:.1f} deg > {envelope['max_abs_pitch_deg']:g} deg"
    roll_deg = abs(state["roll_rad"]) * DEG_PER_RAD
    if roll_deg > envelope["max_abs_roll_deg"]:
        return f"|roll| {roll_deg:.1f} deg > {envelope['max_abs_roll_deg']:g} deg"
    alpha_deg = state["alpha_rad"] * DEG_PER_RAD
    if not envelope["alpha_min_deg"] <= alpha_deg <= envelope["alpha_max_deg"]:
        return (f"alpha {alpha_deg:.1f} deg outside the tables "
                f"[{envelope['alpha_min_deg']:g}, {envelope['alpha_max_deg']:g}] deg")
    if state["nz_max_g"] > envelope["nz_max_g"]:
        return f"load factor {state['nz_max_g']:+.1f} g > {envelope['nz_max_g']:+g} g (structural limit)"
    if state["nz_min_g"] < envelope["nz_min_g"]:
        return f"load factor {state['nz_min_g']:+.1f} g < {envelope['nz_min_g']:+g} g (structural limit)"
    if state["altitude_m"] < envelope["min_altitude_m"]:
        return f"altitude {state['altitude_m']:.1f} m < floor {envelope['min_altitude_m']:g} m"
    if "min_airspeed_mps" in envelope and state["airspeed_mps"] < envelope["min_airspeed_mps"]:
        return f"airspeed {state['airspeed_mps']:.1f} m/s < {envelope['min_airspeed_mps']:g} m/s"
    return None


def turbulence_seed(seed) -> int:
    """JSBSim's turbulence seed of a run: a stream of the run's seed of its own, so the pilot's
    noise draws stay as they were. [1]"""
    return child_state(0 if seed is None else seed, 1) % 2**31


class _GlideslopePlant:
    """What the pilot reads on an approach: the aircraft, plus the glideslope indicator."""

    def __init__(self, sim: Sim, glide, along):
        self.sim, self.glide, self.along = sim, glide, along

    def read(self, name: str) -> float:
        if name == "glideslope_deviation_m":
            return float(self.glide.deviation_m(self.sim.read("altitude_m"), self.along()))
        return self.sim.read(name)

    def write(self, name: str, value: float) -> None:
        self.sim.write(name, value)


def _task_pilot(settings, sc: Scenario):
    """The pilot's settings for the task: on a glideslope the discrete pilot's altimeter gives way
    to the glideslope indicator in its scan (unless the scan names the indicator already)."""
    if sc.glidepath is None or is_continuous(settings):
        return settings
    scan = settings.scan_sequence
    if "glideslope" in scan:
        return settings
    return dataclasses.replace(settings, scan_sequence=tuple("glideslope" if q == "altimeter" else q for q in scan))


def _metrics(sc: Scenario, trajectory: Mapping[str, np.ndarray], window: np.ndarray, trim: TrimPoint) -> dict:
    if not sc.metrics:
        return {}
    dots = None
    if sc.glidepath is not None:
        dots = sc.glidepath.deviation_dots(trajectory["altitude_m"], trajectory["along_track_m"])
    pitch_error = None
    if "pitch_rad" in trajectory:
        pitch_error = trajectory["pitch_rad"] - trim.pitch_rad - np.array(
            [sc.reference_flight_path_rad(t) for t in trajectory["time_s"]]) if sc.glidepath is None else (
            trajectory["pitch_rad"] - trim.pitch_rad)
    return compute_metrics(sc.metrics, window=window, time_s=trajectory["time_s"],
                           deviation_m=trajectory["altitude_m"] - trajectory["reference_altitude_m"],
                           deviation_dots=dots, pitch_error_rad=pitch_error, period_s=1.0 / sc.fpi_sample_rate_hz)
class _Extremes:
    """Running extremes of the envelope's quantities over the samples it is checked at; a
    non-finite value is skipped (that sample departs, and the margin score gives it +inf)."""

    __slots__ = ("alpha_min", "alpha_max", "pitch", "roll", "airspeed", "altitude")

    def __init__(self):
        self.alpha_min = self.airspeed = self.altitude = math.inf
        self.alpha_max = self.pitch = self.roll = -math.inf

    def update(self, alpha: float, pitch: float, roll: float, airspeed: float, altitude: float) -> None:
        if alpha < self.alpha_min:  # NaN compares False: skipped
            self.alpha_min = alpha
        if alpha > self.alpha_max:
            self.alpha_max = alpha
        if abs(pitch) > self.pitch:
            self.pitch = abs(pitch)
        if abs(roll) > self.roll:
            self.roll = abs(roll)
        if airspeed < self.airspeed:
            self.airspeed = airspeed
        if altitude < self.altitude:
            self.altitude = altitude

    def values(self) -> dict[str, float]:
        raw = (self.alpha_min, self.alpha_max, self.pitch, self.roll, self.airspeed, self.altitude)
        return {name: float(v) if math.isfinite(v) else math.nan for name, v in zip(MARGIN_COLUMNS, raw)}


class Flyer:
    """Flies the flights of one scenario, aircraft and pilot model, one after another.

    Build it once per process (or thread): it holds the parsed definitions, the composed model and
    one JSBSim executive, which it resets between flights (4 % faster than building a new one, and
    bit for bit the same flight: tested). After a departure the executive is dropped and the next
    flight builds a new one, so no state of a diverged flight can reach the next.

    Parameters
    ----------
    scenario, aircraft
        Names of shipped files (``paper``, ``f16``) or paths, or parsed objects.
    pilot
        Pilot model settings (gains, law, error mode); default :class:`PilotSettings`.
    tunables
        Aircraft model settings to override, by the aircraft's tunable names.
    signals
        Signals of the aircraft's signal map to sample into the trajectory (default
        :data:`TRAJECTORY_SIGNALS`).
    verbose
        Let JSBSim's console messages through.
    """

    def __init__(
        self,
        scenario: str | Path | Scenario = "paper",
        aircraft: str | Path | AircraftSpec = "f16",
        pilot: PilotSettings | None = None,
        tunables: Mapping[str, float] | None = None,
        *,
        signals: tuple[str, ...] | None = None,
        verbose: bool = False,
    ):
        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        self.aircraft = aircraft if isinstance(aircraft, AircraftSpec) else load_aircraft(aircraft)
        self.pilot = pilot or settings_for(self.aircraft, None)
        self.tunables = dict(tunables or {})
        for key, value in self.tunables.items():
            if key not in self.aircraft.tunables:
                raise unknown_name("tunable", key, self.aircraft.tunables)
            check_number(f"tunables.{key}", value)
        self.signals = tuple(TRAJECTORY_SIGNALS if signals is None else signals)
        for name in self.signals:
            if name not in self.aircraft.signals:
                raise unknown_name(f"signal of aircraft {self.aircraft.name!r}", name, self.aircraft.signals)
        self.verbose = verbose
        self._model: ComposedModel | None = None
        self._sim: Sim | None = None
        self._plant = identified_pitch_plant(self.aircraft, self.tunables)

    def _ready_sim(self) -> Sim:
        """The executive for the next flight: the kept one, reset, or a new one."""
        if self._sim is not None and self.aircraft.reuse_executive:
            self._sim.reset()
            return self._sim
        if self._model is None:
            self._model = compose(self.aircraft)
        self._sim = Sim(self.aircraft, self.tunables, model=self._model, verbose=self.verbose)
        return self._sim

    @staticmethod
    def _reset_load_factor(sim: Sim) -> None:
        """Start the load factor's extremes afresh at its present value."""
        nz_g = sim.read("nz_g") if "nz_g" in sim.aircraft.signals else 1.0
        sim.write("nz_min_g", nz_g)
        sim.write("nz_max_g", nz_g)

    def fly(
        self, factors: Mapping[str, float], seed: int | np.random.SeedSequence | None = None
    ) -> FlightResult:
        """Fly A to D with one pilot; `seed` drives the per-reading noise (``error_mode="noise"``)."""
        wall_start = time.perf_counter()
        factors = validate_factor_values(factors)
        sim = self._ready_sim()
        try:
            return self._fly_on(sim, factors, seed, wall_start)
        except BaseException:  # a trim failure, a bug, Ctrl-C: never reuse a half-flown executive
            self._sim = None
            raise

    def _fly_disturbance(self, sim: Sim, factors: dict[str, float], seed, wall_start: float) -> FlightResult:
        """The ``pitch_disturbance`` task: hfsim identify's compensatory flight on this executive."""
        sc = self.scenario
        flight = fly_identification(self.pilot, factors, scenario=sc, aircraft=self.aircraft, seed=seed, sim=sim,
                                    multisine=Multisine(window_s=sc.disturbance_window_s),
                                    handover_s=sc.handover_time_s, run_in_s=sc.disturbance_run_in_s)
        error_rad = flight.pitch_deg / DEG_PER_RAD - flight.trim_pitch_rad
        n = len(flight.time_s)
        trajectory = {name: np.full(n, math.nan) for name in ("reference_altitude_m", *self.signals)}
        trajectory.update(time_s=flight.time_s.copy(), pitch_rad=flight.pitch_deg / DEG_PER_RAD)
        if "pilot_elevator_command_deg" in trajectory:
            trajectory["pilot_elevator_command_deg"] = flight.hand_deg.copy()
        if flight.diverged:
            self._sim = None
        ok = not flight.diverged and bool(np.all(np.isfinite(error_rad)))
        window = np.ones(n, dtype=bool)
        metrics = {m.name: math.nan for m in sc.metrics}
        if ok:
            metrics = compute_metrics(sc.metrics, window=window, time_s=flight.time_s, deviation_m=np.zeros(n),
                                      deviation_dots=None, pitch_error_rad=error_rad, period_s=sim.dt_s)
        trim = TrimPoint(sc.altitude_m, sc.airspeed_mps, flight.trim_pitch_rad, math.nan, math.nan, math.nan)
        return FlightResult(
            status=STATUS_OK if ok else STATUS_DEPARTED,
            reason=None if ok else "the pitch left +-60 deg or JSBSim stopped (the loop is unstable)",
            fpi_m=math.nan, max_abs_altitude_error_m=math.nan,
            nz_min_g=float(np.nanmin(flight.nz_g)) if n else math.nan,
            nz_max_g=float(np.nanmax(flight.nz_g)) if n else math.nan,
            flight_time_s=sc.end_time_s if ok else float(flight.time_s[-1]) if n else 0.0,
            n_readings=0, n_actions=0, factors=factors, trim=trim, trajectory=trajectory, events=(),
            wall_time_s=time.perf_counter() - wall_start, metrics=metrics,
        )

    def _fly_on(self, sim: Sim, factors: dict[str, float], seed, wall_start: float) -> FlightResult:
        sc, ac = self.scenario, self.aircraft
        if sc.kind == "pitch_disturbance":
            return self._fly_disturbance(sim, factors, seed, wall_start)
        glide = sc.glidepath
        atmosphere = sc.atmosphere
        envelope = ac.envelope
        if glide is not None:  # over the approach's terrain, touching the ground departs (no landing is flown)
            envelope = {**envelope, "min_altitude_m": max(envelope["min_altitude_m"],
                                                          glide.threshold_elevation_m + GROUND_CONTACT_HEIGHT_M)}
        if atmosphere.still and glide is None:
            trim = sim.trim(sc.altitude_m, sc.airspeed_mps, sc.heading_deg)
        else:
            sim.calm()
            trim = sim.trim(sc.altitude_m, sc.airspeed_mps, sc.heading_deg, flight_path_deg=sc.trim_flight_path_deg,
                            terrain_elevation_m=None if glide is None else glide.threshold_elevation_m,
                            head_wind_mps=atmosphere.head_wind_mps)
        if atmosphere.stochastic:
            sim.set_turbulence(atmosphere.turbulence, atmosphere.severity_index, atmosphere.wind_at_20ft_mps,
                               turbulence_seed(seed))

        continuous = is_continuous(self.pilot)  # it steps the aircraft itself (hfsim.pilots)
        if not continuous:
            sim.write("neuromuscular_bandwidth_rad_s", 1.0 / self.pilot.neuromuscular_time_constant_s)
        sim.write("altitude_hold_target_m", sc.altitude_m)
        sim.write("altitude_hold_pitch_trim_deg", trim.pitch_rad * DEG_PER_RAD)
        sim.write("altitude_hold_engaged", 1.0)
        sim.write("autothrottle_speed_target_mps", sc.airspeed_mps)
        sim.write("autothrottle_throttle_trim_norm", trim.throttle_norm)
        sim.write("autothrottle_engaged", 1.0)
        self._reset_load_factor(sim)  # the trim's iterations swing it through any value

        along = sim.along_track_reader(sc.heading_deg) if glide is not None else None
        if glide is not None:  # an approach holds its indicated (equivalent) airspeed, not its true one
            sigma = sim.density_ratio_reader()
            sigma_a = sigma()
        if glide is None:
            def expectation(t_s: float) -> tuple[float, float]:
                return sc.reference_altitude_m(t_s), trim.pitch_rad + sc.reference_flight_path_rad(t_s)
            plant = sim
        else:  # the reference is where the aircraft is, not when: the path below or above it now
            def expectation(t_s: float) -> tuple[float, float]:
                return float(glide.path_altitude_m(along())), trim.pitch_rad
            plant = _GlideslopePlant(sim, glide, along)
            x_end_m = glide.position_at_height_m(sc.fpi_window_end_height_m)
        pilot_settings = _task_pilot(self.pilot, sc)
        gust_step = math.inf

        dt = sim.dt_s
        end_step = round(sc.end_time_s / dt)
        handover_step = round(sc.handover_time_s / dt)
        every = max(1, round(1.0 / (sc.fpi_sample_rate_hz * dt)))
        n_max = end_step // every + 1
        signals = self.signals
        columns = {name: np.empty(n_max) for name in ("time_s", *signals)}
        if glide is not None:
            columns["along_track_m"] = np.empty(n_max)
        if atmosphere.gust_up_mps:
            gust_step = max(0, math.ceil(atmosphere.gust_start_s / dt - 1e-9))
        reached_end = False
        watched = ("altitude_m", "pitch_rad", "roll_rad", "alpha_rad", "nz_min_g", "nz_max_g",
                   *(("airspeed_mps",) if "min_airspeed_mps" in ac.envelope else ()))
        readers = {name: sim.reader(name) for name in dict.fromkeys((*signals, *watched))}
        read_airspeed = sim.reader("airspeed_mps")  # no departure test reads it: kept out of the state
        extremes = _Extremes()

        def ceil_step(t_s: float) -> int | float:
            return max(0, math.ceil(t_s / dt - 1e-9)) if t_s != math.inf else math.inf

        pilot = None
        step, n = 0, 0
        next_sample, next_pilot = 0, math.inf
        reason: str | None = None
        while True:
            if step == next_sample:
                state = {name: read() for name, read in readers.items()}
                columns["time_s"][n] = step * dt
                for name in signals:
                    columns[name][n] = state[name]
                if glide is not None:
                    x_m = columns["along_track_m"][n] = along()
                    sim.write("autothrottle_speed_target_mps", sc.airspeed_mps * math.sqrt(sigma_a / sigma()))
                    if pilot is None:  # the hold follows the path until B
                        sim.write("altitude_hold_target_m", float(glide.path_altitude_m(x_m)))
                n += 1
                next_sample += every
                extremes.update(state["alpha_rad"], state["pitch_rad"], state["roll_rad"],
                                read_airspeed(),
                                state["altitude_m"])
                reason = _departure(state, envelope)
                if reason:
                    break
                if glide is not None and x_m >= x_end_m:
                    reached_end = True
                    break
            if step >= gust_step:
                sim.start_gust(atmosphere.gust_up_mps, atmosphere.gust_ramp_s, atmosphere.gust_hold_s)
                gust_step = math.inf
            if step == handover_step and pilot is None:
                take_over_deg = sim.read("pilot_elevator_command_deg")
                sim.write("pilot_elevator_command_deg", take_over_deg)
                sim.write("altitude_hold_engaged", 0.0)
                if "altitude_hold_active" in ac.commands:  # nothing reads the hold from here on
                    sim.write("altitude_hold_active", 0.0)
                pilot = make_agent(pilot_settings, factors, expectation, step * dt, take_over_deg, seed,
                                   scenario=sc, dt_s=dt)
                sim.write("elevator_motor_error_deg", 0.0)  # until the pilot's first action
                self._reset_load_factor(sim)  # the extremes count from B
                next_pilot = ceil_step(pilot.next_event_time_s)
            while pilot is not None and step == next_pilot:
                pilot.handle(pilot.next_event_time_s, plant)
                next_pilot = ceil_step(pilot.next_event_time_s)
            if step >= end_step:
                break
            target = min(next_sample, next_pilot, end_step, gust_step)
            if pilot is None:
                target = min(target, handover_step)
            if not (pilot.run_steps(sim, target - step) if continuous and pilot else sim.run_steps(target - step)):
                step = sim.step_count
                reason = f"JSBSim stopped at t = {step * dt:.2f} s"
                break
            step = target

        if glide is not None and reason is None and not reached_end:
            reason = (f"did not reach {sc.fpi_window_end_height_m:g} m above the threshold within "
                      f"glideslope.time_limit_s = {glide.time_limit_s:g} s")
        time_s = columns["time_s"][:n].copy()
        if glide is None:
            trajectory = {"time_s": time_s, "reference_altitude_m": sc.reference_altitude_m(time_s)}
        else:
            x_m = columns["along_track_m"][:n].copy()
            trajectory = {"time_s": time_s, "reference_altitude_m": glide.path_altitude_m(x_m)}
        trajectory.update({name: columns[name][:n].copy() for name in signals})
        after_b = trajectory["time_s"] >= sc.handover_time_s - 1e-9
        err = trajectory["altitude_m"][after_b] - trajectory["reference_altitude_m"][after_b]
        max_err = float(np.max(np.abs(err))) if err.size else 0.0
        window = after_b
        if glide is not None:
            trajectory["along_track_m"] = x_m
            path_height_m = trajectory["reference_altitude_m"] - glide.threshold_elevation_m
            window = after_b & (path_height_m <= sc.fpi_window_start_height_m) & (
                path_height_m >= sc.fpi_window_end_height_m - 1e-9)
        elif sc.fpi_window_start_s is not None:
            window = (time_s >= sc.fpi_window_start_s - 1e-9) & (time_s <= sc.fpi_window_end_s + 1e-9)
        metrics: dict[str, float] = {}
        if reason is None:
            status = STATUS_OK
            fpi = flight_performance_index(
                trajectory["altitude_m"][window], trajectory["reference_altitude_m"][window], sc.fpi_formula
            )
            metrics = _metrics(sc, trajectory, window, trim)
        else:
            status, fpi = STATUS_DEPARTED, math.nan
            metrics = {m.name: math.nan for m in sc.metrics}
            if not math.isfinite(max_err):
                max_err = math.nan
            self._sim = None  # a diverged executive is not reused
        if atmosphere.turbulence == "tustin":
            self._sim = None  # JSBSim's Tustin filters turn NaN through a reset: a new executive next time
        if atmosphere.head_wind_mps:
            # a reset executive trims in a wind from the last flight's initial conditions and flies not
            # bit for bit as a new one: a new executive next time (tests/test_atmosphere.py)
            self._sim = None
        return FlightResult(
            status=status,
            reason=reason,
            fpi_m=fpi,
            max_abs_altitude_error_m=max_err,
            nz_min_g=sim.read("nz_min_g") if pilot else math.nan,
            nz_max_g=sim.read("nz_max_g") if pilot else math.nan,
            flight_time_s=float(trajectory["time_s"][-1]) if n else 0.0,
            n_readings=pilot.n_readings if pilot else 0,
            n_actions=pilot.n_actions if pilot else 0,
            factors=factors,
            trim=trim,
            trajectory=trajectory,
            events=tuple(pilot.events) if pilot else (),
            wall_time_s=time.perf_counter() - wall_start,
            metrics=metrics,
            scan_spectral_radius=run_scan_spectral_radius(self.pilot, factors, self._plant),
            **extremes.values(),
        )


def fly(
    factors: Mapping[str, float],
    seed: int | np.random.SeedSequence | None = None,
    *,
    scenario: str | Path | Scenario = "paper",
    aircraft: str | Path | AircraftSpec = "f16",
    pilot: PilotSettings | None = None,
    tunables: Mapping[str, float] | None = None,
) -> FlightResult:
    """Fly one flight (see :class:`Flyer` to fly many with the same set-up)."""
    return Flyer(scenario, aircraft, pilot, tunables).fly(factors, seed)


def flight_inputs(
    scenario: str | Path = "paper", aircraft: str | Path = "f16", pilot: Mapping[str, object] | None = None
) -> dict[str, str]:
    """What shapes a flight besides its factors and seed, as ``name -> content hash or value``:
    the scenario file, the aircraft file, its XML systems and the stock JSBSim airframe (SHA-256
    of each file's bytes), the effective pilot settings, and the hfsim and jsbsim versions.

    A dataset's manifest keeps this; resuming it with any entry changed is refused.
    """

    def digest(path: Path) -> str:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()

    spec = load_aircraft(aircraft)
    scenario_path = resolve("scenario", scenario)
    out = {f"scenario {scenario_path.name}": digest(scenario_path)}
    for label, path in input_files(spec).items():
        out[label] = digest(path)
    settings = settings_for(spec, pilot, field="pilot").to_dict()
    out["pilot settings"] = json.dumps(settings, sort_keys=True)
    for dist, version in package_versions("jsbsim").items():
        out[dist] = version
    return out
